"""Initial iterates of :mod:`tripend_pin.design.spare`: smooth blends, a free rotor, designs mapped in time.

* :func:`hermite_guess`: the cubic Hermite blend of the boundary states;
* :func:`rotor_rate`, :func:`rotor_guess`: the turning link as a free compound pendulum about a
  fixed joint, time stretched to the period;
* :func:`path_guess`: a designed manoeuvre stretched to another duration;
* :func:`fit_series`: its cart motion in another series.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ...model import CartPendulum, check_robot
from ..results.maneuver import Maneuver
from ..results.series import CartSeries

__all__ = ["hermite_guess", "rotor_rate", "rotor_guess", "path_guess", "fit_series"]


def hermite_guess(ya: np.ndarray, yb: np.ndarray, nodes: np.ndarray) -> list[np.ndarray]:
    """Link states at the interior nodes: each angle the cubic Hermite curve between its boundary angles and rates.

    With zero end rates this is the smooth blend ``3 s^2 - 2 s^3`` of the transitions.

    Parameters
    ----------
    ya, yb : numpy.ndarray, shape (2n,)
        Boundary link states ``[eta, eta_dot]``.
    nodes : numpy.ndarray, shape (m + 1,)
        Shooting nodes [s].

    Returns
    -------
    list of numpy.ndarray, shape (2n,)
        The ``m - 1`` interior node states.
    """
    n, T = ya.size // 2, float(nodes[-1])
    out = []
    for t in nodes[1:-1]:
        s = t / T
        h = np.array([2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2])
        dh = np.array([6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s]) / T
        terms = np.array([ya[:n], T * ya[n:], yb[:n], T * yb[n:]])
        out.append(np.r_[h @ terms, dh @ terms])
    return out


def _rotor_constant(robot: CartPendulum, link: int) -> float:
    """``omega_0^2 = m g a / (J + m a^2)`` of ``link`` swinging about its joint held fixed [1/s^2]."""
    check_robot(robot)
    p = robot.parameters
    return p.m[link] * p.g * p.a[link] / (p.J[link] + p.m[link] * p.a[link] ** 2)


def _rotor(w0sq: float, rate: float):
    """A full turn of ``theta'' = w0sq sin(theta)`` from upright at ``rate`` > 0 (dense solution, its duration)."""
    def turned(t: float, y: np.ndarray) -> float:
        return y[0] - 2.0 * np.pi

    turned.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads the event's attributes
    sol = solve_ivp(lambda t, y: [y[1], w0sq * np.sin(y[0])], (0.0, 1e3), [0.0, rate], events=turned,
                    rtol=1e-10, atol=1e-10, dense_output=True)
    return sol, float(sol.t_events[0][0])


def rotor_rate(robot: CartPendulum, link: int, period: float) -> float:
    """The rate at the upright of ``link`` as a free compound pendulum (joint fixed) that turns once in ``period``.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    link : int
        Link index (0 = base link).
    period : float
        Time of one turn [s], > 0.

    Returns
    -------
    float
        Rate at the upright [rad/s], > 0.
    """
    check_robot(robot)
    w0sq = _rotor_constant(robot, link)
    return float(brentq(lambda w: _rotor(w0sq, w)[1] - period, 1e-3, 1e3, xtol=1e-8))


def rotor_guess(robot: CartPendulum, link: int, rate: float, nodes: np.ndarray) -> np.ndarray:
    """Angle and rate of ``link`` at the interior nodes: one turn of the free compound pendulum, stretched to the nodes.

    The pendulum starts upright at ``|rate|`` and turns once (``theta'' = omega_0^2 sin theta``,
    joint held fixed); its time is stretched to ``[0, nodes[-1]]`` (rates scaled alike) and its
    sense is that of ``rate``.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    link : int
        Link index (0 = base link).
    rate : float
        Rate at the upright [rad/s], non-zero (its magnitude at least 1e-3).
    nodes : numpy.ndarray, shape (m + 1,)
        Shooting nodes [s].

    Returns
    -------
    numpy.ndarray, shape (m - 1, 2)
        Angle [rad] and rate [rad/s] at each interior node.
    """
    sign = 1.0 if rate >= 0 else -1.0
    sol, T0 = _rotor(_rotor_constant(robot, link), max(abs(rate), 1e-3))
    T = float(nodes[-1])
    y = np.asarray(sol.sol(np.asarray(nodes[1:-1]) * T0 / T), float)
    return sign * np.column_stack([y[0], y[1] * T0 / T])


def path_guess(source: Maneuver, nodes: np.ndarray, start: np.ndarray) -> tuple[list[np.ndarray], np.ndarray,
                                                                                 np.ndarray]:
    """Link states at the interior nodes and the cart path of a designed manoeuvre stretched onto ``[0, nodes[-1]]``.

    The source's time is stretched to the nodes' duration (rates scaled alike); the angles are
    then shifted by the multiple of ``2 pi`` per link that brings the mapped start closest to
    ``start``.  (Time reversal and mirror: :func:`~tripend_pin.design.continuation.reversed_mesh`.)

    Parameters
    ----------
    source : Maneuver
        The design to map.
    nodes : numpy.ndarray, shape (m + 1,)
        Shooting nodes [s].
    start : numpy.ndarray, shape (n,)
        The target's start angles [rad].

    Returns
    -------
    states : list of numpy.ndarray, shape (2n,)
        The ``m - 1`` interior node states.
    t : numpy.ndarray, shape (M,)
        Times on ``[0, nodes[-1]]`` [s] (M = 201).
    x : numpy.ndarray, shape (M,)
        The mapped cart position there [m] (offset removed), for :func:`fit_series`.
    """
    n, T, Ts = source.robot.n_links, float(nodes[-1]), source.duration

    def mapped(t: np.ndarray) -> np.ndarray:
        X = source.states(t * Ts / T)
        X[:, 0] -= source.offset[0]
        X[:, n + 1:] *= Ts / T
        return X

    shift = 2.0 * np.pi * np.round((np.asarray(start, float) - mapped(np.zeros(1))[0, 1:n + 1]) / (2.0 * np.pi))
    X = mapped(np.asarray(nodes[1:-1], float))
    states = [np.r_[row[1:n + 1] + shift, row[n + 2:]] for row in X]
    t = np.linspace(0.0, T, 201)
    return states, t, mapped(t)[:, 0]


def fit_series(series: CartSeries, t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Free coefficients of ``series`` whose cart position fits ``x`` at ``t`` in least squares.

    Parameters
    ----------
    series : CartSeries
        The series (its fixed coefficients and boundary conditions honoured).
    t : numpy.ndarray, shape (M,)
        Times [s].
    x : numpy.ndarray, shape (M,)
        Cart positions [m].

    Returns
    -------
    numpy.ndarray, shape (series.n_params,)
        The coefficients [m].
    """
    base = series.evaluate(t, np.zeros(series.n_params))
    A = np.column_stack([series.evaluate(t, e) - base for e in np.eye(series.n_params)])
    return np.linalg.lstsq(A, x - base, rcond=None)[0]
