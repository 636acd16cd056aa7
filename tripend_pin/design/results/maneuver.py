"""The result of a manoeuvre design: a feedforward trajectory with its diagnostics."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline

from ..._validate import as_scalar, as_times, as_vector
from ...errors import ArgumentError, ParameterError
from ...model import CartPendulum, check_robot
from ...native import engine_for
from ...state import join_state
from .series import CartSeries

__all__ = ["Maneuver", "Feasibility", "Verification"]


@dataclass(frozen=True)
class Feasibility:
    """Peaks of a trajectory against the robot's limits (``ok`` when all are within).

    Attributes
    ----------
    peak_acceleration, peak_force, peak_cart_speed : float
        Largest ``|u|`` [m/s^2], ``|F|`` [N], ``|x_c'|`` [m/s] on the dense grid.
    cart_travel : tuple of float
        ``(min x_c, max x_c)`` [m].
    peak_link_speeds : tuple of float
        Largest ``|theta_i'|`` per link [rad/s] (no limit applies).
    limits : dict
        The limits compared against (``u_max, f_max, v_max, x_max``).
    """

    peak_acceleration: float
    peak_force: float
    peak_cart_speed: float
    cart_travel: tuple[float, float]
    peak_link_speeds: tuple[float, ...]
    limits: dict[str, float]

    @property
    def violations(self) -> list[str]:
        """Human-readable list of exceeded limits (empty when feasible)."""
        lim, out = self.limits, []
        if self.peak_acceleration > lim["u_max"]:
            out.append(f"|u| = {self.peak_acceleration:.3g} > u_max = {lim['u_max']}")
        if self.peak_force > lim["f_max"]:
            out.append(f"|F| = {self.peak_force:.3g} > f_max = {lim['f_max']}")
        if self.peak_cart_speed > lim["v_max"]:
            out.append(f"|x_c'| = {self.peak_cart_speed:.3g} > v_max = {lim['v_max']}")
        if max(abs(self.cart_travel[0]), abs(self.cart_travel[1])) > lim["x_max"]:
            out.append(f"cart travel {self.cart_travel} exceeds +-{lim['x_max']}")
        return out

    @property
    def ok(self) -> bool:
        """True when no limit is exceeded."""
        return not self.violations

    @property
    def peaks(self) -> dict[str, float]:
        """The peak against each limit, keyed by the limit's name (``max |x_c|`` for ``x_max``)."""
        travel = max(abs(self.cart_travel[0]), abs(self.cart_travel[1]))
        return {"u_max": self.peak_acceleration, "f_max": self.peak_force, "v_max": self.peak_cart_speed,
                "x_max": travel}

    @property
    def ratios(self) -> dict[str, float]:
        """Each peak over its limit (feasible when all are <= 1)."""
        return {k: v / self.limits[k] for k, v in self.peaks.items()}

    @property
    def utilisation(self) -> float:
        """The largest peak-to-limit ratio: ``max(|u|/u_max, |F|/f_max, |x_c'|/v_max, max|x_c|/x_max)``."""
        return float(max(self.ratios.values()))

    @property
    def binding(self) -> str:
        """The name of the limit with the largest ratio (``"u_max"``, ``"f_max"``, ``"v_max"`` or ``"x_max"``)."""
        r = self.ratios
        return max(r, key=lambda k: r[k])


@dataclass(frozen=True)
class Verification:
    """Forward simulation of the feedforward on the full model (eq. 2.11).

    Attributes
    ----------
    angle_error, rate_error, cart_error : float
        Largest absolute end-state error of the link angles [rad], link rates
        [rad/s] and cart position/velocity at t = T.
    max_deviation : float
        Largest deviation of the simulated link angles from the reference over the whole grid [rad].
    """

    angle_error: float
    rate_error: float
    cart_error: float
    max_deviation: float

    @property
    def boundary_error(self) -> float:
        """``max(angle_error, rate_error, cart_error)``."""
        return max(self.angle_error, self.rate_error, self.cart_error)

    @classmethod
    def of(cls, gap: np.ndarray, nq: int, max_deviation: float) -> Verification:
        """The errors of a full-state difference.

        Parameters
        ----------
        gap : numpy.ndarray, shape (2 nq,)
            Integrated minus reference state ``[x_c, theta, x_c', theta']``.
        nq : int
            Positions (the cart and the links).
        max_deviation : float
            Largest deviation of the link angles over the run [rad].

        Returns
        -------
        Verification
        """
        return cls(angle_error=float(np.max(np.abs(gap[1:nq]))), rate_error=float(np.max(np.abs(gap[nq + 1:]))),
                   cart_error=float(max(abs(gap[0]), abs(gap[nq]))), max_deviation=max_deviation)


#: The integrators of :meth:`Maneuver.verify`.
VERIFY_METHODS = ("Radau", "DOP853", "extended")


def _method(method: Any) -> str:
    if method not in VERIFY_METHODS:
        raise ArgumentError(f"method must be one of {VERIFY_METHODS}, got {method!r}")
    return str(method)


class Maneuver:
    """A designed manoeuvre: cart series, link trajectory and solver diagnostics.

    Link states are stored on a dense grid (``t``, 1 ms spacing) and
    interpolated by cubic Hermite splines using the model's accelerations, the
    cart by its analytic series; ``offset`` (shape (nq,)) is added to the
    positions (used to chain manoeuvres whose angles differ by multiples of 2 pi).

    Built by :func:`tripend_pin.design.design` (and when a trajectory file is read).

    Parameters
    ----------
    robot : CartPendulum
        The model the manoeuvre was designed on.
    series : CartSeries
        The cart series (basis, duration, boundary conditions).
    p : array_like, shape (n_params,)
        Free series parameters.
    t_grid : array_like, shape (N,)
        Dense time grid [s], increasing, from 0 to T.
    y_grid : array_like, shape (N, 2 n_links)
        Link states ``[eta, eta_dot]`` on ``t_grid`` (absolute angles [rad], rates
        [rad/s]; without ``offset``).
    settings : dict
        The design settings.
    stats : dict
        Solver statistics.
    success : bool
        Whether the design converged.
    status : int
        Solver status code.
    message : str
        Solver message.
    periodic : bool
        Whether the manoeuvre is a periodic orbit.
    name : str
        Manoeuvre name (e.g. ``"swing_up"``).
    offset : array_like, shape (nq,), optional
        Added to the positions (default zero).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    ShapeError, NonFiniteError
        Bad ``offset``.

    Attributes
    ----------
    success : bool
        As reported by the BVP solver (and the polish step).
    status : int
        Solver status (as reported by the BVP solver).
    message : str
        Solver message.
    p : ndarray, shape (n_params,)
        Free series parameters.
    coefficients : ndarray, shape (n_params + 2,)
        All series coefficients (fixed ones first).
    duration : float
        Duration T [s].
    stats : dict
        Solver statistics (iterations, nodes, residuals, times).
    settings : dict
        The design settings (boundary conditions, basis, guess, tolerances).
    periodic : bool
        Whether the manoeuvre is a periodic orbit.
    name : str
        Manoeuvre name.
    offset : ndarray, shape (nq,)
        Offset added to the positions.
    robot : CartPendulum
        The model.
    series : CartSeries
        The cart series.
    """

    def __init__(self, robot: CartPendulum, series: CartSeries, p: np.ndarray, t_grid: np.ndarray,
                 y_grid: np.ndarray, *, settings: dict[str, Any], stats: dict[str, Any], success: bool,
                 status: int, message: str, periodic: bool, name: str, offset: np.ndarray | None = None) -> None:
        self.robot = check_robot(robot)
        self.series = series
        self.p = np.asarray(p, float).copy()
        self.settings = dict(settings)
        self.stats = dict(stats)
        self.success = bool(success)
        self.status = int(status)
        self.message = str(message)
        self.periodic = bool(periodic)
        self.name = str(name)
        self.offset = np.zeros(robot.nq) if offset is None else as_vector("offset", offset, robot.nq)
        n = robot.n_links
        self._t = np.asarray(t_grid, float).copy()
        self._y = np.asarray(y_grid, float).copy()  # (N, 2n): eta, eta_dot (without offset)
        u = series.evaluate(self._t, self.p, 2)
        acc = np.full((self._t.size, n), np.nan)
        ok = np.all(np.isfinite(self._y), axis=1) & np.isfinite(u)  # an unconverged design may hold NaN
        if np.any(ok):
            Q = np.zeros((int(ok.sum()), robot.nq))
            V = np.zeros_like(Q)
            Q[:, 1:], V[:, 1:] = self._y[ok, :n], self._y[ok, n:]
            with np.errstate(over="ignore", invalid="ignore"):  # a diverged design may overflow: kept inspectable
                acc[ok] = robot.kernels().link_accelerations(Q, V, u[ok])[0]
        # Splines need finite data; an unconverged design (success False) is kept inspectable.
        y, acc = np.nan_to_num(self._y), np.nan_to_num(acc)
        with np.errstate(over="ignore", invalid="ignore"):  # diverged iterates may hold huge values
            self._eta = CubicHermiteSpline(self._t, y[:, :n], y[:, n:], axis=0)
            self._eta_dot = CubicHermiteSpline(self._t, y[:, n:], acc, axis=0)

    # --------------------------------------------------------------- evaluation
    @property
    def duration(self) -> float:
        """Duration T [s]."""
        return self.series.duration

    @property
    def coefficients(self) -> np.ndarray:
        """All cart series coefficients, shape (n_params + 2,)."""
        return self.series.coefficients(self.p)

    def states(self, ts: np.ndarray) -> np.ndarray:
        """Reference states at times ``ts`` (clipped to [0, T]), shape (len(ts), nx).

        Parameters
        ----------
        ts : array_like, shape (M,)
            Manoeuvre times [s] (a scalar gives M = 1).

        Returns
        -------
        ndarray, shape (M, nx)
            States ``x* = [q; v]`` (report order, absolute angles, ``offset`` included).

        Raises
        ------
        ShapeError
            ``ts`` has more than one dimension.
        NonFiniteError
            ``ts`` holds NaN or inf.
        """
        ts = np.clip(as_times("ts", ts), 0.0, self.duration)
        n = self.robot.n_links
        q = np.empty((ts.size, n + 1))
        v = np.empty((ts.size, n + 1))
        q[:, 0] = self.series.evaluate(ts, self.p, 0)
        v[:, 0] = self.series.evaluate(ts, self.p, 1)
        q[:, 1:] = self._eta(ts)
        v[:, 1:] = self._eta_dot(ts)
        return join_state(q + self.offset, v)

    def state(self, t: float) -> np.ndarray:
        """Reference state at time ``t``, shape (nx,) (report order).

        Parameters
        ----------
        t : float
            Manoeuvre time [s] (clipped to [0, T]).

        Returns
        -------
        ndarray, shape (nx,)
            ``x*(t) = [q; v]``.

        Raises
        ------
        ShapeError, NonFiniteError
            ``t`` is not a finite number.
        """
        return self.states(np.array([as_scalar("t", t)]))[0]

    def controls(self, ts: np.ndarray) -> np.ndarray:
        """Feedforward cart acceleration u*(t) [m/s^2], shape (len(ts),) (``ts`` as in :meth:`states`).

        Parameters
        ----------
        ts : array_like, shape (M,)
            Manoeuvre times [s] (clipped to [0, T]).

        Returns
        -------
        ndarray, shape (M,)
            ``u*`` [m/s^2].

        Raises
        ------
        ShapeError, NonFiniteError
            As :meth:`states`.
        """
        ts = np.clip(as_times("ts", ts), 0.0, self.duration)
        return self.series.evaluate(ts, self.p, 2)

    def control(self, t: float) -> float:
        """Feedforward cart acceleration u*(t) [m/s^2] (eq. 2.11).

        Parameters
        ----------
        t : float
            Manoeuvre time [s] (clipped to [0, T]).

        Returns
        -------
        float
            ``u*(t)`` [m/s^2].

        Raises
        ------
        ShapeError, NonFiniteError
            ``t`` is not a finite number.
        """
        return float(self.controls(np.array([as_scalar("t", t)]))[0])

    def forces(self, ts: np.ndarray) -> np.ndarray:
        """Cart force along the reference by inverse dynamics [N], shape (len(ts),).

        Parameters
        ----------
        ts : array_like, shape (M,)
            Manoeuvre times [s] (clipped to [0, T]).

        Returns
        -------
        ndarray, shape (M,)
            Cart force [N] realising ``u*`` along ``x*``.

        Raises
        ------
        ShapeError, NonFiniteError
            As :meth:`states` (and :class:`NonFiniteError` for a reference holding NaN).
        """
        X = self.states(ts)
        U = self.controls(ts)
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(U))):  # let cart_force name the bad value
            return np.array([self.robot.cart_force(x, u) for x, u in zip(X, U)])
        return self.robot.kernels().cart_forces(X, U)

    def force(self, t: float) -> float:
        """Cart force along the reference at time ``t`` [N].

        Parameters
        ----------
        t : float
            Manoeuvre time [s] (clipped to [0, T]).

        Returns
        -------
        float
            Cart force [N].

        Raises
        ------
        ShapeError, NonFiniteError
            ``t`` is not a finite number.
        """
        return float(self.forces(np.array([as_scalar("t", t)]))[0])

    @property
    def t(self) -> np.ndarray:
        """Dense time grid [s], shape (N,)."""
        return self._t.copy()

    @property
    def grid_states(self) -> np.ndarray:
        """The link states ``[eta, eta_dot]`` on :attr:`t` as designed (without :attr:`offset`), shape (N, 2n).

        Together with :attr:`p`, :attr:`t` and :attr:`series` they define the manoeuvre
        (what a trajectory file stores).
        """
        return self._y.copy()

    @property
    def x(self) -> np.ndarray:
        """Reference states on the dense grid, shape (N, nx)."""
        return self.states(self._t)

    @property
    def u(self) -> np.ndarray:
        """Feedforward cart acceleration on the dense grid, shape (N,)."""
        return self.controls(self._t)

    # --------------------------------------------------------------- diagnostics
    def feasibility(self) -> Feasibility:
        """Peaks on the dense grid against the robot's limits.

        Returns
        -------
        Feasibility
            Peak acceleration, force, cart speed and travel, link speeds, and the limits.
        """
        X, U, F = self.x, self.u, self.forces(self._t)
        nq = self.robot.nq
        p = self.robot.parameters
        return Feasibility(
            peak_acceleration=float(np.max(np.abs(U))), peak_force=float(np.max(np.abs(F))),
            peak_cart_speed=float(np.max(np.abs(X[:, nq]))),
            cart_travel=(float(X[:, 0].min()), float(X[:, 0].max())),
            peak_link_speeds=tuple(float(s) for s in np.max(np.abs(X[:, nq + 1:]), axis=0)),
            limits={"u_max": p.u_max, "f_max": p.f_max, "v_max": p.v_max, "x_max": p.x_max},
        )

    def _feedforward_rhs(self) -> Any:
        """``f(t, x)``: the full model (cart included) driven by u*(t), with the very operations of controls()."""
        c, w = self.series.coefficients(self.p), self.series.omegas
        w2, trig, T, dynamics = w ** 2, (np.sin if self.series.basis == "sine" else np.cos), self.duration, \
            self.robot.dynamics

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            b = -trig(w * min(max(t, 0.0), T)) * w2
            return dynamics(x, float((b[None, :] @ c)[0]))

        return rhs

    def _integrate(self, t0: float, t1: float, x0: np.ndarray, t_eval: np.ndarray, method: str,
                   rtol: float) -> tuple[np.ndarray, np.ndarray]:
        """Times and states (m, 2 nq) of the feedforward run from ``x0`` at ``t0`` to ``t1``, reported at ``t_eval``."""
        how = _method(method)
        engine = engine_for(self.robot) if how == "extended" else None
        if engine is not None:
            res = engine.integrate(self.series.acceleration_input(self.p), (t0, t1), x0, "full", rtol=rtol,
                                   t_eval=t_eval, extended=True)
            return res.t, res.y.T
        if how == "extended":  # no compiled engine for this robot: the implicit check of the Pinocchio path
            how, rtol = "Radau", max(rtol, 1e-12)
        sol = solve_ivp(self._feedforward_rhs(), (t0, t1), x0, method=how, rtol=rtol, atol=rtol, t_eval=t_eval)
        return sol.t, sol.y.T

    def verify(self, rtol: float = 1e-12, method: str = "Radau") -> Verification:
        """Inject u*(t) into the full model (cart included) and integrate from the start state (eq. 2.11).

        By default an implicit integrator (Radau) independent of the explicit one used
        in the design, on the full state with the cart-acceleration input.

        Parameters
        ----------
        rtol : float, optional
            Relative and absolute tolerance of the integrator (default 1e-12).
        method : {"Radau", "DOP853", "extended"}, optional
            The integrator (default "Radau", on Pinocchio).  "DOP853", the design's own method, is
            20-50 times faster; at rtol 1e-13 it agrees with Radau on the triples' designs but misses
            by more on the quadruple's most unstable ones (2.2e-4 against 1.2e-6 on a 1.132 s orbit).
            "extended": DOP853 in the compiled engine in extended precision (64-bit mantissa, rtol
            down to 1.1e-17; :mod:`tripend_pin.native`), the automatic design's check
            (:func:`~tripend_pin.design.search.check_settings`); Radau at ``max(rtol, 1e-12)``
            where the engine does not serve the robot.

        Returns
        -------
        Verification
            End-state errors and the largest deviation of the link angles.

        Raises
        ------
        ArgumentError
            ``method`` not one of :data:`VERIFY_METHODS`.
        """
        _, X = self._integrate(0.0, self.duration, self.state(0.0), self._t, method, rtol)
        ref = self.x
        nq = self.robot.nq
        return Verification.of(X[-1] - ref[-1], nq, float(np.max(np.abs(X[:, 1:nq] - ref[: len(X), 1:nq]))))

    def verify_two_sided(self, rtol: float = 1e-12, at: float = 0.5, method: str = "Radau") -> Verification:
        """Integrate u*(t) forward from the start state and backward from the end state; compare where they meet.

        The check for manoeuvres so unstable that no forward integration in double precision can
        meet the end state to 1e-6 (the largest growth of a state error from a time to the end,
        :func:`~tripend_pin.design.least_norm.maneuver_amplification`, above about 1e9): each
        half grows its own round-off by about the square root of the whole, so a design whose
        feedforward truly joins the two boundary states meets itself at ``at * T`` to far below
        1e-6, and one that does not (a model mismatch, an unconverged design) misses.  Same
        integrator and model as :meth:`verify`.

        Parameters
        ----------
        rtol : float, optional
            Relative and absolute tolerance of the integrator (default 1e-12).
        at : float, optional
            Where the two integrations meet, as a fraction of the duration, in (0, 1) (default 0.5).
        method : {"Radau", "DOP853", "extended"}, optional
            The integrator, as in :meth:`verify`.

        Returns
        -------
        Verification
            The errors are the two integrations' differences at the meeting time (not at the end);
            ``max_deviation`` is over both halves against the reference.

        Raises
        ------
        ParameterError
            ``at`` not in (0, 1).
        ArgumentError
            ``method`` not one of :data:`VERIFY_METHODS`.
        """
        frac = as_scalar("at", at)
        _method(method)
        if not 0.0 < frac < 1.0:
            raise ParameterError(f"at must be in (0, 1), got {frac}")
        T, nq = self.duration, self.robot.nq
        tm = frac * T
        grid = self._t
        runs = [self._integrate(0.0, tm, self.state(0.0), np.r_[grid[grid < tm], tm], method, rtol),
                self._integrate(T, tm, self.state(T), np.r_[grid[grid > tm][::-1], tm], method, rtol)]
        dev = max(float(np.max(np.abs(X[:, 1:nq] - self.states(t)[:, 1:nq]))) for t, X in runs)
        return Verification.of(runs[0][1][-1] - runs[1][1][-1], nq, dev)

    def with_offset(self, offset: np.ndarray) -> Maneuver:
        """Same manoeuvre with the positions shifted by ``offset`` (shape (nq,)).

        Parameters
        ----------
        offset : array_like, shape (nq,)
            The new :attr:`offset` [m, rad]; it replaces the current one (it is
            not added to it).

        Returns
        -------
        Maneuver
            A new manoeuvre sharing the design data.

        Raises
        ------
        ShapeError, NonFiniteError
            Bad ``offset``.
        """
        return Maneuver(self.robot, self.series, self.p, self._t, self._y, settings=self.settings, stats=self.stats,
                        success=self.success, status=self.status, message=self.message, periodic=self.periodic,
                        name=self.name, offset=as_vector("offset", offset, self.robot.nq))

    def __repr__(self) -> str:
        return (f"Maneuver({self.name!r}, T={self.duration:.4g} s, basis={self.series.basis!r}, "
                f"success={self.success}, p={np.array2string(self.p, precision=4)})")
