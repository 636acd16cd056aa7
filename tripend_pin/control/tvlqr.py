"""Time-varying LQR along a manoeuvre (the balancing LQR is in :mod:`tripend_pin.control.balance`).

Both are designed on the cart-acceleration input ``u`` (eq. 2.12) and follow the
controller protocol of :mod:`tripend_pin.control`: ``acceleration(t, x)`` is the
law ``u = u*(t) - K(t) e``, ``e = x - x*(t)`` with the link-angle errors taken on
the circle (:func:`tripend_pin.state.wrap_angle_error`), and ``force(t, x)``
turns it into a cart force through the controller's *own* model (partial
feedback linearisation, eq. 2.4).  ``K = R^-1 B^T X`` (see
:mod:`tripend_pin.control.riccati` for the sign slip of eqs. 2.20/2.21).

Default weights are :func:`default_weights` (tuned on the report's orbit, see
docs/control.md); :func:`reference_weights` are those of the reference notebooks
(parameters-and-results.md), permuted to our state order ``[x_c, theta, x_c', theta']``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import as_array, as_count, as_scalar, fast_vector as _vec, positive
from ..errors import ArgumentError, NonFiniteError
from ..model import CartPendulum, check_robot
from ..native import engine_for
from .riccati import care, check_weights, monodromy, periodic_riccati, riccati_backward
from .schedule import CubicTable, GainSchedule

__all__ = ["default_weights", "reference_weights", "TVLQR", "tvlqr", "equilibrium_of"]


def default_weights(n_links: int) -> tuple[np.ndarray, np.ndarray]:
    """Default weights ``(Q (nx, nx), R (1, 1))`` of :func:`tvlqr` and :class:`BalancingLQR`.

    ``Q = diag(1, 1, .., 1, 30, 0.4, 0.1, .., 0.1)`` (cart 1, links 1, top link 30,
    cart speed 0.4, link rates 0.1) and ``R = 1e-4``: tuned on the report's orbit
    so that the nonlinear closed loop converges from +-0.05 rad on every link
    (docs/control.md has the scan).  In SI units: 1 rad of top-link error costs
    as much as ``sqrt(30 / 1e-4) ~ 550 m/s^2`` of cart acceleration.

    Parameters
    ----------
    n_links : int
        Number of pendulum links, >= 1.

    Returns
    -------
    Q : ndarray, shape (nx, nx)
        Diagonal state weight, ``nx = 2 (n_links + 1)``.
    R : ndarray, shape (1, 1)
        Input weight on the cart acceleration.

    Raises
    ------
    ParameterError
        ``n_links`` is not an integer >= 1.
    """
    n = as_count("n_links", n_links, 1)
    d = np.full(2 * (n + 1), 0.1)
    d[:n + 1] = 1.0
    d[n] = 30.0
    d[n + 1] = 0.4
    return np.diag(d), np.full((1, 1), 1e-4)


def reference_weights(n_links: int) -> tuple[np.ndarray, np.ndarray]:
    """Weights of the reference notebooks ``(Q (nx, nx), R (1, 1))``.

    The reference notebooks use, in their order ``(theta_1..3, theta_1..3', x_c, x_c')``,
    ``Q = 0.1 diag(0.1, 0.1, 10, 0, 0, 0, 10, 1)`` and ``R = 1``.  In our order
    that is ``Q = 0.1 diag(10, 0.1, 0.1, 10, 1, 0, 0, 0)``.  For ``n`` links the
    last link gets 10, the others 0.1, the cart 10 and the cart speed 1
    (all scaled by 0.1; the link rates get 0).

    Parameters
    ----------
    n_links : int
        Number of pendulum links, >= 1.

    Returns
    -------
    Q : ndarray, shape (nx, nx)
        Diagonal state weight, ``nx = 2 (n_links + 1)``.
    R : ndarray, shape (1, 1)
        Input weight (identity).

    Raises
    ------
    ParameterError
        ``n_links`` is not an integer >= 1.
    """
    n = as_count("n_links", n_links, 1)
    d = np.zeros(2 * (n + 1))
    d[0] = 10.0
    d[1:1 + n] = 0.1
    d[n] = 10.0
    d[n + 1] = 1.0
    return 0.1 * np.diag(d), np.eye(1)


def equilibrium_of(robot: CartPendulum, x: Any) -> np.ndarray:
    """The equilibrium nearest to the state ``x``: link angles rounded to multiples of pi, at rest.

    Parameters
    ----------
    robot : CartPendulum
        The model (its number of links).
    x : array_like, shape (nx,)
        A state ``[q; v]`` (report order, absolute angles).

    Returns
    -------
    ndarray, shape (nx,)
        ``[x_c, pi round(theta / pi), 0, ..., 0]`` (the cart position kept).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    ShapeError, NonFiniteError
        Bad ``x``.
    """
    check_robot(robot)
    x = robot.check_state(x)
    out = np.zeros(robot.nx)
    out[0] = x[0]
    out[1:robot.nq] = np.pi * np.round(x[1:robot.nq] / np.pi)
    return out


def _time(t: Any) -> float:
    """``t`` as a finite float (controller time), else ShapeError / NonFiniteError naming ``t``."""
    try:
        out = float(t)
    except (TypeError, ValueError):
        return as_scalar("t", t)  # raises the package error naming t
    if not math.isfinite(out):
        raise NonFiniteError(f"t must be finite, got {out}")
    return out


def _gains(R: np.ndarray, B: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``K = R^-1 B^T X`` on a grid: ``B`` (N, nx, 1), ``X`` (N, nx, nx) -> ``K`` (N, nx)."""
    return (np.linalg.inv(R) @ np.swapaxes(B, 1, 2) @ X)[:, 0, :]


def _weights(robot: CartPendulum, Q: Any, R: Any) -> tuple[np.ndarray, np.ndarray]:
    Q0, R0 = default_weights(robot.n_links)
    return check_weights(Q0 if Q is None else Q, R0 if R is None else R, robot.nx, 1)


class TVLQR:
    """Time-varying LQR along a manoeuvre (report section 2.2); build it with :func:`tvlqr`.

    Time ``t`` of the controller maps to manoeuvre time ``tau = t - t_start``.
    Periodic manoeuvres repeat: ``x*(tau + k T) = x*(tau) + k (x*(T) - x*(0))``
    (the extra turns of the links), gains are T-periodic.  Non-periodic
    manoeuvres hold their end values outside ``[0, T]``.

    Parameters
    ----------
    robot : CartPendulum
        Controller model.
    maneuver : object
        The manoeuvre (``duration``, ``states(ts)``, ``controls(ts)``).
    Q : ndarray, shape (nx, nx)
        Validated state weight.
    R : ndarray, shape (1, 1)
        Validated input weight.
    periodic : bool
        Periodic Riccati solution and periodic repetition of the reference.
    terminal : {"care", "equilibrium", "zero"}, ndarray, shape (nx, nx), or None
        Terminal condition ``X(T)`` (see :func:`tvlqr`).
    dt : float
        Riccati step [s], > 0.
    t_start : float
        Controller time at which the manoeuvre starts [s].
    periods : int
        Periodic case: minimum number of backward passes.
    extra_periods : int
        Periodic case: passes added after convergence.
    tol : float
        Periodic case: tolerance on the period-to-period change of ``X``.

    Attributes
    ----------
    times : ndarray, shape (N+1,)
        Riccati grid, manoeuvre time [s].
    states : ndarray, shape (N+1, nx)
        ``x*`` on the grid.
    controls : ndarray, shape (N+1,)
        ``u*`` on the grid.
    gains : ndarray, shape (N+1, nx)
        ``K(t) = R^-1 B^T X`` on the grid.
    riccati : ndarray, shape (N+1, nx, nx)
        ``X(t)`` on the grid.
    riccati_changes : ndarray, shape (n_periods,)
        Periodic case: relative period-to-period change of ``X`` after each backward pass
        (first entry NaN); non-periodic: empty.
    riccati_converged : bool
        Periodic case: the periodic Riccati iteration met ``tol``; non-periodic: True.
    Q, R : ndarray
        Weights, shapes (nx, nx) and (1, 1).
    duration : float
        Manoeuvre duration ``T`` [s].
    periodic : bool
        Whether the manoeuvre (and the gains) repeat with period ``T``.
    terminal : str
        ``"zero"``, ``"care"``, ``"equilibrium"``, ``"given"`` or (periodic) ``"periodic"``.
    schedule : GainSchedule
        The table the feedback law evaluates (reference, feedforward and gain as one
        cubic spline on half the Riccati step) and its time rule; what a code
        generator reproduces (:mod:`tripend_pin.export`).
    """

    def __init__(self, robot: CartPendulum, maneuver: Any, Q: np.ndarray, R: np.ndarray, periodic: bool,
                 terminal: Any, dt: float, t_start: float, periods: int, extra_periods: int, tol: float) -> None:
        check_robot(robot)
        self.robot = robot
        self.maneuver = maneuver
        self.Q, self.R = Q, R
        self.periodic = bool(periodic)
        self.t_start = t_start
        T = positive("maneuver.duration", maneuver.duration)
        N = max(2, int(math.ceil(T / dt - 1e-9)))
        h = T / N
        self.duration = T
        self._h = h
        nx, nq = robot.nx, robot.nq
        tj = np.linspace(0.0, T, 2 * N + 1)
        Xs = as_array("maneuver.states(ts)", maneuver.states(tj), (2 * N + 1, nx))
        us = as_array("maneuver.controls(ts)", maneuver.controls(tj), (2 * N + 1,))
        self._end_state = Xs[-1].copy()
        A, B = robot.kernels().linearize_batch(Xs, us)
        self._A, self._B = A, B
        self.riccati_changes = np.empty(0)
        self.riccati_converged = True
        if self.periodic:
            X_T = None if terminal is None else self._terminal(terminal, A, B)
            sol = periodic_riccati(A, B, Q, R, h, X_T=X_T, periods=periods, extra_periods=extra_periods, tol=tol)
            X = sol.X
            self.riccati_changes = sol.changes
            self.riccati_converged = sol.converged
            self.terminal = "periodic"
            self._offset = Xs[-1] - Xs[0]
            self._offset[nq:] = 0.0
        else:
            X = riccati_backward(A, B, Q, R, h, self._terminal("care" if terminal is None else terminal, A, B))
            self._offset = np.zeros(nx)
        K = _gains(R, B[::2], X)
        self.times = tj[::2].copy()
        self.states = Xs[::2].copy()
        self.controls = us[::2].copy()
        self.gains = K
        self.riccati = X
        K_half = CubicTable(h, K).many(tj)
        K_half[::2] = K
        # one table on the half grid: x* (nx), u* (1), K (nx); evaluated once per call
        self._table = CubicTable(h / 2.0, np.column_stack([Xs, us, K_half]))
        self.schedule = GainSchedule(self._table, robot.n_links, float(t_start), T, self.periodic,
                                     self._offset.copy())
        self._bind_law()
        self._nx = nx
        self._floquet: dict[str, np.ndarray] = {}
        self._angles = slice(1, 1 + robot.n_links)
        self._workspace = robot.workspace  # the calling thread's kernels: the controller is shareable

    def _bind_law(self) -> None:
        """The feedback law, unchecked: compiled where the native engine is available (the same result
        bit for bit), with the cart force of the controller's model where the engine serves the robot."""
        law = self.schedule.compiled(engine_for(self.robot))
        self._u = self.schedule.acceleration if law is None else law.acceleration
        self._force = None if law is None or law.engine is None else law.force

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without the bound law (rebuilt for the receiving process)."""
        state = dict(self.__dict__)
        del state["_u"], state["_force"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickled with the law of this process (compiled or Python)."""
        self.__dict__.update(state)
        self._bind_law()

    def _terminal(self, terminal: Any, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        nx = self.robot.nx
        if isinstance(terminal, str):
            if terminal == "zero":
                self.terminal = "zero"
                return np.zeros((nx, nx))
            if terminal == "care":
                self.terminal = "care"
                return care(A[-1], B[-1], self.Q, self.R)
            if terminal == "equilibrium":
                self.terminal = "equilibrium"
                Ae, Be = self.robot.linearize(equilibrium_of(self.robot, self._end_state), 0.0)
                return care(Ae, Be, self.Q, self.R)
            raise ArgumentError(f"terminal must be 'zero', 'care', 'equilibrium' or an (nx, nx) matrix, "
                                f"got {terminal!r}")
        self.terminal = "given"
        Xt, _ = check_weights(terminal, self.R, nx, 1)
        return Xt

    # ------------------------------------------------------------------ evaluation
    def reference_state(self, t: float) -> np.ndarray:
        """Reference state ``x*(t)``, shape (nx,).

        Parameters
        ----------
        t : float
            Controller time [s].

        Returns
        -------
        ndarray, shape (nx,)
            ``x*`` (spline of the manoeuvre's samples), with the extra link turns
            of past periods added in the periodic case.

        Raises
        ------
        ShapeError, NonFiniteError
            ``t`` is not a finite number.
        """
        tau, k = self.schedule.table_time(_time(t))
        return self._table(tau)[:self._nx] + k * self._offset

    def reference_states(self, ts: Any) -> np.ndarray:
        """Reference states ``x*(t)`` for many times, shape (len(ts), nx).

        Parameters
        ----------
        ts : array_like, shape (M,)
            Controller times [s] (a scalar gives M = 1).

        Returns
        -------
        ndarray, shape (M, nx)
            ``x*`` at each time, as :meth:`reference_state`.
        """
        ts = np.atleast_1d(np.asarray(ts, dtype=float)) - self.t_start
        if self.periodic:
            k = np.floor(ts / self.duration)
            taus = ts - k * self.duration
        else:
            k, taus = np.zeros_like(ts), np.clip(ts, 0.0, self.duration)
        return self._table.many(taus)[:, :self._nx] + k[:, None] * self._offset

    def reference_control(self, t: float) -> float:
        """Feedforward cart acceleration ``u*(t)`` [m/s^2].

        Parameters
        ----------
        t : float
            Controller time [s].

        Returns
        -------
        float
            ``u*`` [m/s^2].

        Raises
        ------
        ShapeError, NonFiniteError
            ``t`` is not a finite number.
        """
        return float(self._table(self.schedule.table_time(_time(t))[0])[self._nx])

    def gain(self, t: float) -> np.ndarray:
        """Gain ``K(t)``, shape (1, nx) (state order of :mod:`tripend_pin.state`).

        Parameters
        ----------
        t : float
            Controller time [s].

        Returns
        -------
        ndarray, shape (1, nx)
            ``K(t) = R^-1 B^T X(t)``, cubic-spline interpolated between grid points.

        Raises
        ------
        ShapeError, NonFiniteError
            ``t`` is not a finite number.
        """
        return self._table(self.schedule.table_time(_time(t))[0])[self._nx + 1:].reshape(1, -1).copy()

    def acceleration(self, t: float, x: Any) -> float:
        """Cart acceleration ``u*(t) - K(t) (x - x*(t))`` [m/s^2], angle errors wrapped.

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
        NonFiniteError
            ``t`` or ``x`` holds NaN or inf.
        ShapeError
            ``x`` has the wrong shape or ``t`` is not a number.
        """
        return self._u(_time(t), _vec("x", x, self._nx))

    def force(self, t: float, x: Any) -> float:
        """Cart force [N] realising :meth:`acceleration` on the controller's model (eq. 2.4).

        Parameters
        ----------
        t : float
            Controller time [s].
        x : array_like, shape (nx,)
            State ``[q; v]`` (report order, absolute angles).

        Returns
        -------
        float
            Cart force [N].

        Raises
        ------
        ShapeError, NonFiniteError
            As :meth:`acceleration`.
        """
        x = _vec("x", x, self._nx)
        if self._force is not None:
            return self._force(_time(t), x)
        return self._workspace().cart_force(x, self._u(_time(t), x))

    # ------------------------------------------------------------------ stability
    def _multipliers(self, closed: bool) -> np.ndarray:
        if not self.periodic:
            raise ArgumentError("Floquet multipliers are defined for periodic manoeuvres only")
        key = "closed" if closed else "open"
        if key not in self._floquet:
            A = self._A
            if closed:
                K = self._table.many(np.arange(A.shape[0]) * (self._h / 2.0))[:, self._nx + 1:]
                A = A - self._B @ K[:, None, :]
            ev = np.linalg.eigvals(monodromy(A, self._h))
            self._floquet[key] = ev[np.argsort(-np.abs(ev))]
        return self._floquet[key].copy()

    def floquet_multipliers(self) -> np.ndarray:
        """Floquet multipliers of the linearised closed loop, shape (nx,), sorted by decreasing modulus.

        Eigenvalues of the monodromy matrix of ``d(dx)/dt = (A(t) - B(t) K(t)) dx``
        over one period; all inside the unit circle <=> the orbit is locally
        exponentially stable.

        Returns
        -------
        ndarray, shape (nx,), complex
            The multipliers (computed once, then cached).

        Raises
        ------
        ArgumentError
            Non-periodic manoeuvre.
        """
        return self._multipliers(True)

    def periodicity_error(self) -> tuple[np.ndarray, np.ndarray]:
        """Gain change over one more period of the periodic Riccati iteration (report fig. 2.3b).

        One more backward pass of eq. 2.18 over one period, started from the
        converged ``X(0)`` at ``t = T``, gives ``K_next(t)``; for a T-periodic
        solution ``K_next == K``.

        Returns
        -------
        times : ndarray, shape (N+1,)
            The Riccati grid :attr:`times` [s].
        errors : ndarray, shape (N+1, nx)
            ``K_next(t) - K(t)`` on the grid.

        Raises
        ------
        ArgumentError
            Non-periodic manoeuvre (its gains are not a periodic solution).
        """
        if not self.periodic:
            raise ArgumentError("periodicity_error is defined for periodic manoeuvres only")
        X_next = riccati_backward(self._A, self._B, self.Q, self.R, self._h, self.riccati[0])
        K_next = _gains(self.R, self._B[::2], X_next)
        return self.times.copy(), K_next - self.gains

    def open_loop_floquet_multipliers(self) -> np.ndarray:
        """Floquet multipliers of ``d(dx)/dt = A(t) dx`` (feedforward only), shape (nx,), sorted.

        Returns
        -------
        ndarray, shape (nx,), complex
            Open-loop multipliers, by decreasing modulus.

        Raises
        ------
        ArgumentError
            Non-periodic manoeuvre.
        """
        return self._multipliers(False)


def tvlqr(robot: CartPendulum, maneuver: Any, Q: Any = None, R: Any = None, periodic: bool | None = None,
          terminal: Any = None, *, dt: float = 1e-3, t_start: float = 0.0, periods: int = 10,
          extra_periods: int = 2, tol: float = 1e-8) -> TVLQR:
    """Time-varying LQR stabilising ``maneuver`` (report eqs. 2.14-2.21).

    Parameters
    ----------
    robot : CartPendulum
        Controller model: linearised along ``(x*(t), u*(t))`` with analytic derivatives.
    maneuver : object
        Has ``duration``, ``periodic``, ``states(ts) -> (N, nx)``, ``controls(ts) -> (N,)``.
    Q : array_like, shape (nx, nx) or (nx,), optional
        State weight, PSD (default :func:`default_weights`).
    R : float or array_like (1, 1), optional
        Input weight, PD (default :func:`default_weights`).
    periodic : bool, optional
        Default ``maneuver.periodic``.  Periodic: the T-periodic Riccati
        solution by repeated backward passes (:func:`~.riccati.periodic_riccati`).
    terminal : {"care", "equilibrium", "zero"} or array_like (nx, nx), optional
        Terminal condition ``X(T)``.  Non-periodic default ``"care"`` (algebraic
        Riccati solution of the linearisation at the final point, so that the
        gain does not fade to zero at the junction); ``"equilibrium"``: the
        algebraic Riccati solution at the equilibrium nearest to the end state
        (:func:`equilibrium_of`; the balancing LQR's there, for a transition that
        ends at rest); periodic default: zero start of the backward iteration.
    dt : float, optional
        Riccati step [s] (the grid is adjusted to divide the duration; at least
        2 steps).  Default 1e-3.
    t_start : float, optional
        Controller time at which the manoeuvre starts [s].  Default 0.
    periods, extra_periods : int, optional
        Periodic iteration: at least ``periods`` passes (default 10), until the
        relative change is below ``tol``, then ``extra_periods`` more (default 2).
    tol : float, optional
        Tolerance of the periodic iteration (default 1e-8).

    Returns
    -------
    TVLQR
        The controller.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, ``maneuver`` lacks ``duration``, ``states``
        or ``controls``, an unknown ``terminal`` string, or non-numeric weights.
    ParameterError
        ``Q`` not PSD or ``R`` not PD (or not symmetric), ``dt`` or ``tol`` not > 0,
        ``periods < 1`` or ``extra_periods < 0``.
    ShapeError, NonFiniteError
        Weights of the wrong shape or with NaN/inf, or the manoeuvre returned
        arrays of the wrong shape.
    ControlError
        Riccati failure (no stabilising terminal solution, divergence).
    """
    check_robot(robot)
    for attr in ("duration", "states", "controls"):
        if not hasattr(maneuver, attr):
            raise ArgumentError(f"maneuver must have .{attr} (got {type(maneuver).__name__})")
    Qa, Ra = _weights(robot, Q, R)
    per = bool(getattr(maneuver, "periodic", False)) if periodic is None else bool(periodic)
    dt = positive("dt", dt)
    t_start = as_scalar("t_start", t_start)
    tol = positive("tol", tol)
    periods = as_count("periods", periods, 1)
    extra_periods = as_count("extra_periods", extra_periods, 0)
    return TVLQR(robot, maneuver, Qa, Ra, per, terminal, dt, t_start, periods, extra_periods, tol)
