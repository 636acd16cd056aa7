"""Balancing LQR at any equilibrium of the pendulum (each link up or down), and the plain LQR.

:class:`BalancingLQR` linearises the model at an equilibrium (``"uuu"`` upright by
default, any ``u``/``d`` string such as ``"udu"``, or a rest state) and holds it with
the infinite-horizon LQR ``u = u*(t) - K (x - x*(t))`` on the cart acceleration
(angle errors on the circle); ``force(t, x)`` realises it through the controller's
own model (eq. 2.4).  The hanging equilibrium is stable without feedback; its LQR
also brings the cart back.  :func:`lqr` is the validated continuous-time LQR.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .._validate import as_scalar, as_vector
from ..errors import ArgumentError, NonFiniteError
from ..model import CartPendulum, check_robot
from .riccati import care, check_weights
from .schedule import feedback
from .tvlqr import default_weights

__all__ = ["lqr", "LQRSolution", "BalancingLQR", "equilibrium_state"]


def _time(t: Any) -> float:
    """``t`` as a finite float (controller time), else ShapeError / NonFiniteError naming ``t``."""
    try:
        out = float(t)
    except (TypeError, ValueError):
        return as_scalar("t", t)  # raises the package error naming t
    if not math.isfinite(out):
        raise NonFiniteError(f"t must be finite, got {out}")
    return out


def _weights(robot: CartPendulum, Q: Any, R: Any) -> tuple[np.ndarray, np.ndarray]:
    Q0, R0 = default_weights(robot.n_links)
    return check_weights(Q0 if Q is None else Q, R0 if R is None else R, robot.nx, 1)


def equilibrium_state(robot: CartPendulum, equilibrium: str | Any = "u") -> np.ndarray:
    """The rest state of an equilibrium, shape (nx,).

    Parameters
    ----------
    robot : CartPendulum
        The model.
    equilibrium : str or array_like, shape (nx,)
        ``u`` (upright, theta = 0) or ``d`` (hanging, theta = pi) per link, base link first
        (a single letter means every link); or a state, which must be at rest at an
        equilibrium (link angles multiples of pi, zero velocities; the cart anywhere).

    Returns
    -------
    ndarray, shape (nx,)
        ``[x_c, theta, 0, ..., 0]`` (the cart at 0 for a name).

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, a bad name, or a state that is not an equilibrium.
    ShapeError, NonFiniteError
        A state of the wrong shape or not finite.
    """
    check_robot(robot)
    n = robot.n_links
    if isinstance(equilibrium, str):
        name = equilibrium * n if len(equilibrium) == 1 else equilibrium
        if len(name) != n or not set(name) <= {"u", "d"}:
            raise ArgumentError(f"equilibrium must be a string of {n} letters 'u'/'d' (base link first) or a "
                                f"state, got {equilibrium!r:.40}")
        x = np.zeros(robot.nx)
        x[1:robot.nq] = [np.pi if c == "d" else 0.0 for c in name]
        return x
    x = robot.check_state(equilibrium, "equilibrium")
    angles = x[1:robot.nq]
    if np.max(np.abs(angles - np.pi * np.round(angles / np.pi))) > 1e-9 or np.max(np.abs(x[robot.nq:])) > 1e-9:
        raise ArgumentError("equilibrium state must be at rest with link angles at multiples of pi, got "
                            f"{np.array2string(x, precision=4)}")
    return x.copy()


@dataclasses.dataclass(frozen=True)
class LQRSolution:
    """Infinite-horizon LQR.

    Attributes
    ----------
    K : ndarray, shape (m, nx)
        Gain of ``u = -K x``, ``K = R^-1 B^T X``.
    X : ndarray, shape (nx, nx)
        Stabilising CARE solution.
    eigenvalues : ndarray, shape (nx,), complex
        Eigenvalues of ``A - B K``.
    """

    K: np.ndarray
    X: np.ndarray
    eigenvalues: np.ndarray


def lqr(A: Any, B: Any, Q: Any, R: Any) -> LQRSolution:
    """Continuous-time LQR through scipy's CARE, validated (see :func:`~.riccati.care`).

    Parameters
    ----------
    A : array_like, shape (nx, nx)
        State matrix.
    B : array_like, shape (nx, m) or (nx,)
        Input matrix (a vector is taken as a single column).
    Q : array_like, shape (nx, nx) or (nx,)
        State weight, symmetric positive semidefinite (a vector is the diagonal).
    R : float or array_like, shape (m, m)
        Input weight, symmetric positive definite.

    Returns
    -------
    LQRSolution
        Gain ``K = R^-1 B^T X``, CARE solution ``X`` and closed-loop eigenvalues.

    Raises
    ------
    ArgumentError, ShapeError, NonFiniteError
        ``A``, ``B``, ``Q`` or ``R`` not numeric, of the wrong shape, or holding NaN or inf.
    ParameterError
        ``Q`` not symmetric PSD or ``R`` not symmetric PD.
    ControlError
        No stabilising solution.
    """
    X = care(A, B, Q, R)  # validates A, B and the weights first
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    _, Ra = check_weights(Q, R, A.shape[0], B.shape[1])
    K = np.linalg.solve(Ra, B.T @ X)
    return LQRSolution(K=K, X=X, eigenvalues=np.linalg.eigvals(A - B @ K))



class BalancingLQR:
    """Time-invariant LQR at an equilibrium (upright by default), with an optional cart reference.

    Parameters
    ----------
    robot : CartPendulum
        Controller model (linearised at the equilibrium; the cart position
        does not enter the dynamics).
    Q : array_like, shape (nx, nx) or (nx,), optional
        State weight, symmetric PSD.  Default :func:`default_weights`.
    R : float or array_like, shape (1, 1), optional
        Input weight on the cart acceleration, PD.  Default :func:`default_weights`.
    reference : callable, optional
        ``t -> (x_d, xdot_d, xddot_d)`` cart position, speed and acceleration;
        ``x*(t) = [x_d, 0, .., xdot_d, 0, ..]``, ``u*(t) = xddot_d``.
        Default: the cart at rest at ``x_c = 0`` (or at the cart position of an equilibrium state).
    equilibrium : str or array_like, shape (nx,), optional
        The equilibrium to hold (:func:`equilibrium_state`): ``"uuu"``, ``"udu"``, ... or a
        rest state; default upright.  The reference state is the equilibrium (angles as
        given: they may differ from the name's by multiples of 2 pi) plus the cart reference.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, ``reference`` is not callable (or, when
        called by the evaluation methods, does not return three numbers),
        non-numeric weights, or a bad ``equilibrium``.
    ParameterError, ShapeError, NonFiniteError
        Bad weights (see :func:`~.riccati.check_weights`).
    ControlError
        No stabilising LQR solution.

    Attributes
    ----------
    K : ndarray, shape (1, nx)
        Gain ``K = R^-1 B^T X``.
    X : ndarray, shape (nx, nx)
        Stabilising CARE solution.
    eigenvalues : ndarray, shape (nx,)
        Closed-loop eigenvalues of the linearisation.
    A, B : ndarray, shapes (nx, nx), (nx, 1)
        Linearisation at the equilibrium (input: cart acceleration).
    equilibrium : ndarray, shape (nx,)
        The equilibrium state held (without the cart reference).
    Q, R : ndarray, shapes (nx, nx), (1, 1)
        The validated weights.
    reference : callable or None
        The cart reference (None: the equilibrium itself).
    """

    periodic = False

    def __init__(self, robot: CartPendulum, Q: Any = None, R: Any = None,
                 reference: Callable[[float], tuple[float, float, float]] | None = None, *,
                 equilibrium: str | Any = "u") -> None:
        check_robot(robot)
        if reference is not None and not callable(reference):
            raise ArgumentError("reference must be a callable t -> (x_d, xdot_d, xddot_d), "
                                f"got {type(reference).__name__}")
        self.robot = robot
        self.Q, self.R = _weights(robot, Q, R)
        self.equilibrium = equilibrium_state(robot, equilibrium)
        A, B = robot.linearize(self.equilibrium, 0.0)
        sol = lqr(A, B, self.Q, self.R)
        self.A, self.B = A, B
        self.K, self.X, self.eigenvalues = sol.K, sol.X, sol.eigenvalues
        self._k_list = sol.K[0].tolist()
        self.reference = reference
        self._workspace = robot.workspace  # the calling thread's kernels: the controller is shareable

    def _ref(self, t: float) -> tuple[np.ndarray, float]:
        xs = self.equilibrium.copy()
        if self.reference is None:
            return xs, 0.0
        ref = self.reference(t)
        try:
            xd, vd, ad = (float(r) for r in ref)
        except (TypeError, ValueError) as exc:
            raise ArgumentError(f"reference(t) must return three numbers (x_d, xdot_d, xddot_d), "
                                f"got {ref!r:.80}") from exc
        if not math.isfinite(xd + vd + ad):
            raise NonFiniteError(f"reference(t) must return finite numbers, got {(xd, vd, ad)}")
        xs[0] += xd
        xs[self.robot.nq] = vd
        return xs, ad

    def reference_state(self, t: float) -> np.ndarray:
        """Reference state ``x*(t)``, shape (nx,).

        Parameters
        ----------
        t : float
            Controller time [s].

        Returns
        -------
        ndarray, shape (nx,)
            ``[x_d(t), theta_eq, xdot_d(t), 0, ..]`` (the equilibrium without a reference).

        Raises
        ------
        ShapeError, NonFiniteError
            ``t`` is not a finite number.
        ArgumentError
            ``reference(t)`` does not return three values.
        """
        return self._ref(_time(t))[0]

    def reference_states(self, ts: Any) -> np.ndarray:
        """Reference states ``x*(t)`` for many times, shape (len(ts), nx).

        Parameters
        ----------
        ts : array_like, shape (M,)
            Controller times [s] (a scalar gives M = 1).

        Returns
        -------
        ndarray, shape (M, nx)
            :meth:`reference_state` at each time.

        Raises
        ------
        ShapeError, NonFiniteError
            A time is not a finite number.
        ArgumentError
            ``reference(t)`` does not return three values.
        """
        ts = np.atleast_1d(np.asarray(ts, dtype=float))
        return np.array([self.reference_state(t) for t in ts]).reshape(ts.size, self.robot.nx)

    def gain(self, t: float) -> np.ndarray:
        """Constant gain ``K``, shape (1, nx).

        Parameters
        ----------
        t : float
            Controller time [s] (unused: the gain is time-invariant).

        Returns
        -------
        ndarray, shape (1, nx)
            A copy of :attr:`K`.
        """
        return self.K.copy()

    def acceleration(self, t: float, x: Any) -> float:
        """Cart acceleration ``u*(t) - K (x - x*(t))`` [m/s^2], angle errors wrapped.

        Parameters
        ----------
        t : float
            Controller time [s].
        x : array_like, shape (nx,)
            State ``[q; v]`` (report order, absolute angles).

        Returns
        -------
        float
            Commanded cart acceleration ``u`` [m/s^2].

        Raises
        ------
        ShapeError, NonFiniteError
            ``x`` of the wrong shape or ``t``/``x`` not finite numbers.
        ArgumentError
            ``reference(t)`` does not return three numbers.
        """
        x = as_vector("x", x, self.robot.nx)
        xs, us = self._ref(_time(t))
        return feedback(us, self._k_list, x.tolist(), xs.tolist(), self.robot.n_links)

    def force(self, t: float, x: Any) -> float:
        """Cart force [N] realising :meth:`acceleration` on the controller's model.

        Parameters
        ----------
        t : float
            Controller time [s].
        x : array_like, shape (nx,)
            State ``[q; v]`` (report order, absolute angles).

        Returns
        -------
        float
            Cart force [N] (partial feedback linearisation, eq. 2.4).

        Raises
        ------
        ShapeError, NonFiniteError, ArgumentError
            As :meth:`acceleration`.
        """
        x = as_vector("x", x, self.robot.nx)
        return self._workspace().cart_force(x, self.acceleration(t, x))


