"""Continuation of a design: in a path parameter ``lam`` and in its duration.

:func:`continue_path` is a natural-parameter continuation through ``(lam, T)`` steps (a
failed step is halved), :func:`sweep_durations` stretches a solution through several
durations in one pass, :func:`stretch_design` does that for a designed manoeuvre.  Entry and
defuse are continued from the orbit this way (:func:`~tripend_pin.design.catalog.sweep_from_orbit`),
and the automatic design uses :func:`stretch_design` to reach grid durations that do not
converge from scratch (:mod:`tripend_pin.design.auto`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..._validate import positive
from ...errors import ArgumentError, DesignError
from ...model import CartPendulum, check_robot
from ..results.maneuver import Maneuver
from .bvp import continuation_step, design
from .bvp_problem import BVPOptions

__all__ = ["continue_path", "sweep_durations", "stretch_design", "solution_mesh", "reversed_mesh"]


def solution_mesh(maneuver: Maneuver, nodes: int = 51,
                  shift: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A design as a continuation's starting solution ``(t, y, p)``: link states on equally spaced times.

    Parameters
    ----------
    maneuver : Maneuver
        The design.
    nodes : int, optional
        Number of samples (default 51).
    shift : float or ndarray, shape (n,), optional
        Added to the link angles (e.g. whole turns) [rad].

    Returns
    -------
    t : ndarray, shape (nodes,)
        Times on ``[0, duration]`` [s].
    y : ndarray, shape (2n, nodes)
        ``[eta; eta_dot]`` without the manoeuvre's offset, plus ``shift`` on the angles.
    p : ndarray, shape (k,)
        The series parameters.
    """
    n = maneuver.robot.n_links
    t = np.linspace(0.0, maneuver.duration, nodes)
    X = maneuver.states(t)
    y = np.vstack([(X[:, 1:n + 1] - maneuver.offset[1:] + shift).T, X[:, n + 2:].T])
    return t, y, np.asarray(maneuver.p)


def reversed_mesh(maneuver: Maneuver, nodes: int = 51,
                  mirror: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The time reversal of a design as a starting solution ``(t, y, p)`` of the opposite one.

    ``eta(t) = eta_m(T - t)``, ``eta_dot(t) = -eta_dot_m(T - t)``, ``x_c(t) = x_m(T - t)``;
    with ``mirror`` also ``eta -> -eta`` and ``x_c -> -x_c`` (the reflection in the vertical
    through the track's origin).  On the coefficients that is exact: ``c_k -> (-1)^k c_k``
    for the cosine series ``sum c_k cos(k pi t / T)`` and ``c_k -> -(-1)^k c_k`` for the sine
    series ``sum c_k sin(k pi t / T)``, times -1 when mirrored.  Both maps are
    symmetries of the frictionless dynamics: the swing-down with the same directions is the
    reversed swing-up, and the defuse of an orbit is the mirrored reversed entry (both start
    or end at the orbit's state ``eta = 0 mod 2 pi, eta_dot = (0, ..., 0, w)`` with the cart
    at rest at 0).  With the robots' small joint damping they are close initial guesses.

    Parameters
    ----------
    maneuver : Maneuver
        A design whose cart starts and ends at ``x_c = 0``.
    nodes : int, optional
        Number of samples (default 51).
    mirror : bool, optional
        Also reflect it (default False).

    Returns
    -------
    t : ndarray, shape (nodes,)
        Times on ``[0, duration]`` [s].
    y : ndarray, shape (2n, nodes)
        Reversed (reflected) ``[eta; eta_dot]`` (without the manoeuvre's offset).
    p : ndarray, shape (k,)
        Reversed (reflected) series parameters.

    Raises
    ------
    ArgumentError
        ``maneuver`` is not a Maneuver, or its cart does not start and end at 0.
    """
    if not isinstance(maneuver, Maneuver):
        raise ArgumentError(f"maneuver must be a Maneuver, got {type(maneuver).__name__}")
    s = maneuver.series
    ends = s.evaluate(np.array([0.0, s.duration]), np.asarray(maneuver.p))
    if np.max(np.abs(ends)) > 1e-12:
        raise ArgumentError(f"reversed_mesh needs a cart at x_c = 0 at both ends, got {ends.tolist()}")
    t, y, p = solution_mesh(maneuver, nodes)
    n = maneuver.robot.n_links
    y = y[:, ::-1].copy()
    y[:n] *= -1.0 if mirror else 1.0
    y[n:] *= 1.0 if mirror else -1.0
    k = np.rint(s.omegas * s.duration / np.pi)[-p.size:]  # the free coefficients are the last ones
    sign = (-1.0) ** k * (1.0 if s.basis == "cosine" else -1.0) * (-1.0 if mirror else 1.0)
    return t, y, p * sign


def continue_path(robot: CartPendulum, start: tuple[np.ndarray, np.ndarray, np.ndarray],
              steps: Sequence[tuple[float, float]], bcs, name: str,
              min_step: float = 1.0 / 64, lam0: float = 0.0,
              basis: str = "sine") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Natural-parameter continuation from the mesh solution ``start = (t, y, p)`` through ``steps`` of (lambda, T).

    ``bcs(lam)`` returns the four boundary arrays of :func:`~tripend_pin.design.bvp.design`.
    Intermediate solves use a loose tolerance, no polish and no dense result (only the
    collocation mesh is carried to the next step); a failed step is halved (between the
    last converged ``(lam, T)``, starting at ``(lam0, start's duration)``, and the step's).

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    start : tuple (t, y, p)
        A solution: times (m,) [s], link states (2n, m), series parameters (k,).
    steps : sequence of (float, float)
        The ``(lam, T)`` to reach in turn.
    bcs : callable
        ``lam -> (eta0, eta_dot0, eta_T, eta_dot_T)``, each (n,).
    name : str
        Manoeuvre name for the error message.
    min_step : float, optional
        Smallest step in ``lam`` and ``T`` before giving up.
    lam0 : float, optional
        ``lam`` of ``start``.
    basis : {"sine", "cosine"}, optional
        Cart series.

    Returns
    -------
    tuple (t, y, p)
        The solution at the last step.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    DesignError
        A step did not converge even when halved below ``min_step``.
    """
    check_robot(robot)
    prev, lam_prev, T_prev = start, lam0, float(start[0][-1])
    queue = list(steps)
    while queue:
        lam, T = queue[0]
        eta0, eta_dot0, eta_T, eta_dot_T = bcs(lam)
        try:
            prev = continuation_step(robot, T, np.concatenate([eta0, eta_dot0]), np.concatenate([eta_T, eta_dot_T]),
                                      prev, tol=2e-3, max_nodes=3000, basis=basis)
            lam_prev, T_prev = lam, T
            queue.pop(0)
        except DesignError as exc:
            if abs(lam - lam_prev) < min_step and abs(T - T_prev) < min_step:
                raise DesignError(f"continuation for {name!r} stalled at lambda={lam:.4g}, T={T:.4g}: {exc}") from exc
            queue.insert(0, ((lam + lam_prev) / 2, (T + T_prev) / 2))
    return prev


def sweep_durations(robot: CartPendulum, name: str, start: tuple[np.ndarray, np.ndarray, np.ndarray], T0: float,
           Ts: list[float], bcs, basis: str, bvp: BVPOptions | None) -> list[Maneuver | DesignError]:
    """From the solution ``start`` at ``T0``: the duration stretched up through ``Ts >= T0``, then down.

    Steps of at most 0.05 s (:func:`continue_path` at ``lam = 1``); each duration reached is
    designed in full; once a step fails, the remaining durations on that side fail with it.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    name : str
        Manoeuvre name.
    start : tuple (t, y, p)
        The solution at ``T0`` (``lam = 1`` of ``bcs``).
    T0 : float
        Its duration [s].
    Ts : list of float
        Durations to reach [s].
    bcs : callable
        ``lam -> (eta0, eta_dot0, eta_T, eta_dot_T)``.
    basis : {"sine", "cosine"}
        Cart series.
    bvp : BVPOptions or None
        Settings of the full designs.

    Returns
    -------
    list of Maneuver or DesignError
        Per duration of ``Ts``, the design or why it failed.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    found: dict[float, Maneuver | DesignError] = {}
    for side in (sorted(T for T in set(Ts) if T >= T0), sorted((T for T in set(Ts) if T < T0), reverse=True)):
        seed, T_now = start, T0
        for T in side:
            count = max(int(np.ceil(abs(T - T_now) / 0.05)), 1)
            steps = [(1.0, float(t)) for t in np.linspace(T_now, T, count + 1)[1:]]
            try:
                seed = continue_path(robot, seed, steps, bcs, name, lam0=1.0, basis=basis)
            except DesignError as exc:
                found.update({later: exc for later in side if later not in found})
                break
            T_now = T
            try:
                found[T] = design(robot, T, *bcs(1.0), basis=basis, initial=seed, name=name, options=bvp)
            except DesignError as exc:
                found[T] = exc
    return [found[T] for T in Ts]


def stretch_design(maneuver: Maneuver, durations: Sequence[float],
                   bvp: BVPOptions | None = None) -> list[Maneuver | DesignError]:
    """A converged design continued in its duration to other durations (same boundary states and series).

    The duration is stretched in steps of at most 0.05 s up through the longer durations
    and, from the start again, down through the shorter ones (a failed step is halved);
    each duration reached is designed in full.  The automatic design uses it when a grid
    point converged but others did not (:mod:`tripend_pin.design.auto`).

    Parameters
    ----------
    maneuver : Maneuver
        A converged design with the cart at rest at 0 at both ends.
    durations : sequence of float
        Durations [s], each > 0.
    bvp : BVPOptions, optional
        Settings of the full designs.

    Returns
    -------
    list of Maneuver or DesignError
        Per duration (in the given order), the design or why it failed.

    Raises
    ------
    ArgumentError
        ``maneuver`` not a converged Maneuver with the cart at rest at 0 at both ends.
    ParameterError
        A duration not > 0.
    """
    if not isinstance(maneuver, Maneuver) or not maneuver.success:
        raise ArgumentError(f"maneuver must be a converged Maneuver, got {type(maneuver).__name__}")
    s = maneuver.settings
    if any(float(c) != 0.0 for c in s.get("cart", (1.0,))):
        raise ArgumentError("stretch_design handles manoeuvres with the cart at rest at 0 at both ends")
    robot, T0 = maneuver.robot, float(maneuver.duration)
    Ts = [positive("durations", d) for d in durations]
    ends = tuple(np.asarray(s[k], float) for k in ("eta0", "eta_dot0", "eta_T", "eta_dot_T"))

    def bcs(lam: float):
        return ends

    return sweep_durations(robot, maneuver.name, solution_mesh(maneuver), T0, Ts, bcs, maneuver.series.basis, bvp)
