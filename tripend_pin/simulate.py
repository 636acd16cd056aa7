"""Closed-loop simulation of a controller on a (possibly mismatched) cart-pendulum plant.

The plant is a :class:`~tripend_pin.model.CartPendulum`; the controller follows
the package protocol (``force(t, x)`` and/or ``acceleration(t, x)``, see
:mod:`tripend_pin.control`).  The controller is sampled at ``rate`` Hz and its
output held constant over each sample interval (zero-order hold), which is
integrated with ``ceil(1 / (rate * max_step))`` fixed RK4 steps.  With
``rate=None`` the controller is evaluated at every RK4 stage (continuous
feedback, step ``max_step``).

Input paths
-----------
``input="force"``
    The controller's cart force is applied to the plant's full dynamics
    (eq. 1.6).  A TV-LQR designed in acceleration turns its command into a
    force through *its own* model (partial feedback linearisation, eq. 2.4),
    so a plant with other parameters sees the model mismatch.
``input="acceleration"``
    The controller's cart acceleration is imposed as an ideal cart motion
    (the rig's underlying velocity servo); only the links' internal dynamics
    (eqs. 2.4-2.7) of the plant are integrated.

Disturbances
------------
* process noise: a generalised force (absolute coordinates, N on the cart,
  N m on the links), Gaussian, drawn once per hold interval (per step with
  ``rate=None``) and held; standard deviation ``process_noise`` (scalar or
  shape (nq,)).  With the acceleration input the cart component has no effect
  (the cart motion is imposed).
* measurement noise: Gaussian, added to the state given to the controller
  (never to the recorded state), std ``measurement_noise`` (scalar or (nx,)).
* impulses: ``(time, p)`` pairs, ``p`` a generalised impulse (shape (nq,),
  absolute coordinates); the velocity jumps by ``M(q)^-1 p`` at ``time``.

Both noises come from one ``np.random.default_rng(seed)``.

Guards
------
A non-finite state (``"nonfinite"``), a velocity component above
``runaway_speed`` (``"runaway"``) and, with ``limits=True``, the cart leaving
``[-x_max, x_max]`` (``"track_end"``) stop the run; the result then has
``success=False`` and ends at the last good sample.  Non-terminal events:
``"saturation"`` (start of each stretch where the command was clipped),
``"speed_limit"`` (first time the cart speed exceeds ``v_max``) and
``"impulse"``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np
import pinocchio as pin

from ._validate import as_array, as_scalar, as_vector, positive
from .errors import SimulationError
from .model import CartPendulum
from .state import wrap_angle_error

_WORLD = pin.Convention.WORLD  # the faster ABA convention, as in CartPendulum.forward_dynamics

__all__ = ["simulate", "SimulationResult", "SimulationEvent", "TERMINAL_EVENTS", "MAX_SAMPLES"]

TERMINAL_EVENTS = ("nonfinite", "runaway", "track_end")
#: Largest number of hold intervals a run may have (memory guard: the result keeps every sample).
MAX_SAMPLES = 20_000_000


@dataclasses.dataclass(frozen=True)
class SimulationEvent:
    """Something that happened during a simulation.

    Attributes
    ----------
    time : float
        Simulation time [s].
    kind : str
        One of ``"nonfinite", "runaway", "track_end"`` (terminal) or
        ``"saturation", "speed_limit", "impulse"``.
    detail : str
        Human-readable detail (value and limit).
    """

    time: float
    kind: str
    detail: str = ""

    @property
    def terminal(self) -> bool:
        """True when the event stopped the simulation."""
        return self.kind in TERMINAL_EVENTS


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Sampled closed-loop trajectory.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s] (every hold instant, plus the final time).
    x : ndarray, shape (N, nx)
        Plant state at ``t`` (true state, without measurement noise).
    u : ndarray, shape (N,)
        Cart acceleration [m/s^2] applied at ``t``: the (saturated) command with
        ``input="acceleration"``, the plant's resulting cart acceleration with
        ``input="force"``.
    force : ndarray, shape (N,)
        Cart force [N] at ``t``: the applied (saturated) force with
        ``input="force"``, the plant force needed for ``u`` otherwise.
    saturated : ndarray of bool, shape (N,)
        The command was clipped to the plant's limit at this sample.
    reference : ndarray, shape (N, nx)
        Controller reference ``x*(t)`` when the controller has
        ``reference_state(t)``, else all NaN (see ``has_reference``).
    error : ndarray, shape (N, nx)
        ``x - x*`` with angle errors wrapped to (-pi, pi] (NaN without reference).
        The reference comes from ``controller.reference_states(ts)`` (vectorised) or
        ``controller.reference_state(t)``.
    events : list of SimulationEvent
    success : bool
        True when the run reached ``duration`` without a terminal event.
    message : str
    input : str
        ``"force"`` or ``"acceleration"``.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    force: np.ndarray
    saturated: np.ndarray
    reference: np.ndarray
    error: np.ndarray
    events: list[SimulationEvent]
    success: bool
    message: str
    input: str
    n_links: int

    @property
    def has_reference(self) -> bool:
        """True when tracking errors were computed."""
        return bool(np.all(np.isfinite(self.reference)))

    @property
    def final_state(self) -> np.ndarray:
        """Last recorded state, shape (nx,)."""
        return self.x[-1].copy()

    @property
    def final_error(self) -> np.ndarray:
        """Wrapped tracking error at the last sample, shape (nx,) (NaN without reference)."""
        return self.error[-1].copy()

    @property
    def max_angle_error(self) -> float:
        """Largest wrapped link-angle tracking error over the run [rad] (NaN without reference)."""
        if not self.has_reference:
            return float("nan")
        return float(np.max(np.abs(self.error[:, 1:1 + self.n_links])))

    @property
    def max_cart_error(self) -> float:
        """Largest cart-position tracking error [m] (NaN without reference)."""
        if not self.has_reference:
            return float("nan")
        return float(np.max(np.abs(self.error[:, 0])))

    def events_of(self, kind: str) -> list[SimulationEvent]:
        """The events of one kind."""
        return [e for e in self.events if e.kind == kind]


# ---------------------------------------------------------------------------- plant kernels
class _Kernels:
    """Fast plant functions in Pinocchio (relative) coordinates ``y = [q_rel; v_rel]`` (no validation).

    RK4 is affine-invariant, so integrating ``y`` is the same as integrating
    the absolute state, and saves two coordinate maps per stage.
    ``ext`` is a generalised force in relative coordinates (``T^T tau_abs``) or None.
    """

    def __init__(self, plant: CartPendulum) -> None:
        self.model, self.data = plant.model, plant.data
        self.nq, self.nx = plant.nq, plant.nx
        self.T, self.Tinv = plant._T, plant._Tinv
        self.TT = np.ascontiguousarray(plant._T.T)
        self.phi = plant._phi
        self.D = plant._D_rel
        self.negd = plant._negd  # D is diagonal: -D v = negd * v (same floats, no matrix product)

    def to_rel(self, x: np.ndarray) -> np.ndarray:
        nq = self.nq
        return np.concatenate([self.Tinv @ (x[:nq] - self.phi), self.Tinv @ x[nq:]])

    def to_abs(self, y: np.ndarray) -> np.ndarray:
        nq = self.nq
        return np.concatenate([self.T @ y[:nq] + self.phi, self.T @ y[nq:]])

    def rhs_force(self, y: np.ndarray, tau: float, ext: np.ndarray | None) -> np.ndarray:
        nq = self.nq
        vr = y[nq:]
        tr = vr * self.negd
        tr[0] += tau
        if ext is not None:
            tr += ext
        out = np.empty(self.nx)
        out[:nq] = vr
        out[nq:] = pin.aba(self.model, self.data, y[:nq], vr, tr, _WORLD)
        return out

    def _free_and_column(self, y: np.ndarray, ext: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Accelerations at zero cart force and ``M^-1 e_0``; ``a(tau) = a_free + tau col`` is affine."""
        nq = self.nq
        qr, vr = y[:nq], y[nq:]
        tr = vr * self.negd
        if ext is not None:
            tr += ext
        a_free = pin.aba(self.model, self.data, qr, vr, tr, _WORLD).copy()
        tr[0] += 1.0
        col = pin.aba(self.model, self.data, qr, vr, tr, _WORLD) - a_free
        return a_free, col

    def rhs_acc(self, y: np.ndarray, u: float, ext: np.ndarray | None) -> np.ndarray:
        return self.rhs_acc_force(y, u, ext)[0]

    def rhs_acc_force(self, y: np.ndarray, u: float, ext: np.ndarray | None) -> tuple[np.ndarray, float]:
        """State derivative for cart acceleration ``u`` and the cart force that produces it."""
        nq = self.nq
        a_free, col = self._free_and_column(y, ext)
        tau = (u - a_free[0]) / col[0]
        out = np.empty(self.nx)
        out[:nq] = y[nq:]
        out[nq:] = a_free + tau * col
        out[nq] = u
        return out, float(tau)

    def force_for(self, y: np.ndarray, u: float) -> float:
        """Cart force giving cart acceleration ``u`` (relative coordinates leave the cart alone)."""
        a_free, col = self._free_and_column(y, None)
        return float((u - a_free[0]) / col[0])

    def velocity_jump(self, y: np.ndarray, p_abs: np.ndarray) -> np.ndarray:
        """``y`` after a generalised impulse ``p_abs`` (absolute coordinates): ``dv = M^-1 p``."""
        nq = self.nq
        M = pin.crba(self.model, self.data, y[:nq])
        out = y.copy()
        out[nq:] += np.linalg.solve(M, self.TT @ p_abs)
        return out


def _noise_std(name: str, value: Any, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    arr = as_vector(name, arr, n)
    if np.any(arr < 0):
        raise SimulationError(f"{name} must be >= 0, got {arr}")
    return arr


def _impulses(impulses: Sequence[Any], nq: int, t0: float, t_end: float) -> list[tuple[float, np.ndarray]]:
    out = []
    for k, item in enumerate(impulses):
        try:
            time, p = item
        except (TypeError, ValueError) as exc:
            raise SimulationError(f"impulses[{k}] must be a (time, impulse vector) pair, got {item!r:.80}") from exc
        time = as_scalar(f"impulses[{k}] time", time)
        p = as_vector(f"impulses[{k}] impulse", p, nq)
        if t0 <= time <= t_end:
            out.append((time, p))
    return sorted(out, key=lambda item: item[0])


# ---------------------------------------------------------------------------- simulator
def simulate(plant: CartPendulum, controller: Any, x0: Sequence[float] | np.ndarray, duration: float, *,
             rate: float | None = 1000.0, input: str = "force", limits: bool = True,
             process_noise: float | Sequence[float] = 0.0, measurement_noise: float | Sequence[float] = 0.0,
             seed: int | None = None, impulses: Sequence[tuple[float, Sequence[float]]] = (),
             t0: float = 0.0, max_step: float = 1e-3, runaway_speed: float = 100.0) -> SimulationResult:
    """Simulate ``controller`` on ``plant`` from ``x0`` for ``duration`` seconds.

    Parameters
    ----------
    plant : CartPendulum
        The simulated robot (may differ from the controller's model).
    controller : object
        Has ``force(t, x) -> float`` (``input="force"``) or
        ``acceleration(t, x) -> float`` (``input="acceleration"``); ``t`` is the
        simulation time (starting at ``t0``).  Optional
        ``reference_state(t) -> ndarray (nx,)`` enables tracking errors.
    x0 : array_like, shape (nx,)
        Initial plant state.
    duration : float
        Simulated time [s], > 0.
    rate : float or None
        Control rate [Hz] (sample and hold); None evaluates the controller at
        every integration stage.
    input : {"force", "acceleration"}
    limits : bool
        Saturate the command to ``f_max`` (force) or ``u_max`` (acceleration)
        and stop at the track end ``|x_c| > x_max``; all taken from ``plant.parameters``.
    process_noise : float or array_like, shape (nq,)
        Std of the generalised-force noise [N, N m].
    measurement_noise : float or array_like, shape (nx,)
        Std of the additive state measurement noise.
    seed : int, numpy.random.SeedSequence or None
        Seed of ``np.random.default_rng`` for both noises (a non-negative integer).
    impulses : sequence of (float, array_like (nq,))
        Impulse disturbances (time [s], generalised impulse [N s, N m s]).
    t0 : float
        Initial simulation time [s].
    max_step : float
        Largest RK4 step [s].
    runaway_speed : float
        Any velocity component above this [m/s, rad/s] stops the run.

    Returns
    -------
    SimulationResult
        Samples ``N = number of hold intervals completed + 1``.

    Raises
    ------
    SimulationError
        Bad settings (unknown input, controller without the needed method, an
        invalid seed, more than :data:`MAX_SAMPLES` hold intervals, a controller
        that returns something other than a real number, ...).
    ParameterError
        ``duration``, ``rate``, ``max_step`` or ``runaway_speed`` not > 0.
    ShapeError, NonFiniteError
        ``x0`` or an impulse of the wrong shape.
    """
    if not isinstance(plant, CartPendulum):
        raise SimulationError(f"plant must be a CartPendulum, got {type(plant).__name__}")
    if input not in ("force", "acceleration"):
        raise SimulationError(f"input must be 'force' or 'acceleration', got {input!r}")
    method = getattr(controller, input, None)
    if not callable(method):
        raise SimulationError(f"controller {type(controller).__name__} has no {input}(t, x) method "
                              f"needed for input={input!r}")
    nq, nx, n = plant.nq, plant.nx, plant.n_links
    x = as_vector("x0", x0, nx).copy()
    duration = positive("duration", duration)
    t0 = as_scalar("t0", t0)
    max_step = positive("max_step", max_step)
    runaway_speed = positive("runaway_speed", runaway_speed)
    if rate is None:
        h_hold, sub = max_step, 1
        n_int = int(math.ceil(duration / max_step - 1e-9))
    else:
        rate = positive("rate", rate)
        h_hold = 1.0 / rate
        sub = max(1, int(math.ceil(h_hold / max_step - 1e-9)))
        n_int = int(math.ceil(duration / h_hold - 1e-9))
    if n_int > MAX_SAMPLES:
        raise SimulationError(f"duration = {duration:.6g} s at a hold interval of {h_hold:.3g} s needs {n_int} samples "
                              f"(more than MAX_SAMPLES = {MAX_SAMPLES}); shorten the run or lower the rate")
    t_end = t0 + duration
    w_std = _noise_std("process_noise", process_noise, nq)
    v_std = _noise_std("measurement_noise", measurement_noise, nx)
    use_w, use_v = bool(np.any(w_std > 0)), bool(np.any(v_std > 0))
    if seed is not None and not isinstance(seed, np.random.SeedSequence):
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise SimulationError(f"seed must be None or a non-negative integer, got {seed!r:.80}")
    rng = np.random.default_rng(seed)
    kicks = _impulses(impulses, nq, t0, t_end)
    ref_fn = getattr(controller, "reference_state", None)
    ref_fn = ref_fn if callable(ref_fn) else None
    refs_fn = getattr(controller, "reference_states", None)
    refs_fn = refs_fn if callable(refs_fn) else None

    prm = plant.parameters
    lim = (prm.f_max if input == "force" else prm.u_max) if limits else math.inf
    ker = _Kernels(plant)
    rhs = ker.rhs_force if input == "force" else ker.rhs_acc

    events: list[SimulationEvent] = []
    ts, xs, us, fs, sats = [], [], [], [], []
    was_saturated = speed_flagged = False
    continuous = rate is None
    k_kick = 0

    def command(t: float, xm: np.ndarray) -> tuple[float, bool]:
        raw = method(t, xm)
        try:
            c = float(raw)
        except (TypeError, ValueError) as exc:
            raise SimulationError(f"controller.{input}(t, x) must return a real number, got {raw!r:.80}") from exc
        if not math.isfinite(c):
            return c, False
        if abs(c) > lim:
            return math.copysign(lim, c), True
        return c, False

    def measure(xt: np.ndarray) -> np.ndarray:
        return xt + v_std * rng.standard_normal(nx) if use_v else xt

    def check(t: float, xt: np.ndarray) -> SimulationEvent | None:
        if not math.isfinite(float(xt @ xt)):  # NaN and inf propagate into the sum of squares
            return SimulationEvent(t, "nonfinite", "state contains NaN or inf")
        vmax = float(np.max(np.abs(xt[nq:])))
        if vmax > runaway_speed:
            return SimulationEvent(t, "runaway", f"velocity {vmax:.3g} > {runaway_speed:.3g}")
        if limits and abs(xt[0]) > prm.x_max:
            return SimulationEvent(t, "track_end", f"|x_c| = {abs(xt[0]):.4g} m > x_max = {prm.x_max:.4g} m")
        return None

    def stage(t: float, yt: np.ndarray, c_hold: float, ext: np.ndarray | None) -> np.ndarray:
        if continuous:
            c_hold = command(t, measure(ker.to_abs(yt)))[0]
        return rhs(yt, c_hold, ext)

    def integrate(ta: float, tb: float, ya: np.ndarray, c: float, ext: np.ndarray | None, steps: int,
                  k1: np.ndarray | None = None) -> np.ndarray:
        h = (tb - ta) / steps
        yt = ya
        for i in range(steps):
            t = ta + i * h
            if k1 is None or i > 0:
                k1 = stage(t, yt, c, ext)
            k2 = stage(t + 0.5 * h, yt + 0.5 * h * k1, c, ext)
            k3 = stage(t + 0.5 * h, yt + 0.5 * h * k2, c, ext)
            k4 = stage(t + h, yt + h * k3, c, ext)
            yt = yt + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return yt

    y = ker.to_rel(x)
    # impulses at the very start act before the first sample
    while k_kick < len(kicks) and kicks[k_kick][0] <= t0:
        y = ker.velocity_jump(y, kicks[k_kick][1])
        events.append(SimulationEvent(t0, "impulse", f"p = {np.round(kicks[k_kick][1], 6).tolist()}"))
        k_kick += 1
    x = ker.to_abs(y)

    stop: SimulationEvent | None = check(t0, x)
    t = t0
    k = 0
    while stop is None:
        c, sat = command(t, measure(x))
        if not math.isfinite(c):
            stop = SimulationEvent(t, "nonfinite", f"controller returned {c}")
            break
        ext = ker.TT @ (w_std * rng.standard_normal(nq)) if use_w else None
        if input == "force":
            ydot = rhs(y, c, ext)
            u_rec, f_rec = float(ydot[nq]), c
        else:
            ydot, f_rec = ker.rhs_acc_force(y, c, ext)
            u_rec = c
        ts.append(t)
        xs.append(x)
        us.append(u_rec)
        fs.append(f_rec)
        sats.append(sat)
        if sat and not was_saturated:
            events.append(SimulationEvent(t, "saturation", f"command clipped to +-{lim:.4g}"))
        was_saturated = sat
        if limits and not speed_flagged and abs(x[nq]) > prm.v_max:
            events.append(SimulationEvent(t, "speed_limit", f"|x_c'| = {abs(x[nq]):.4g} > v_max = {prm.v_max:.4g}"))
            speed_flagged = True
        if k >= n_int:
            break
        tb = t0 + (k + 1) * h_hold if k + 1 < n_int else t_end
        ta, ya, k1 = t, y, (None if continuous else ydot)
        while k_kick < len(kicks) and kicks[k_kick][0] <= tb:
            ti, p = kicks[k_kick]
            if ti > ta:
                ya = integrate(ta, ti, ya, c, ext, sub, k1)
                ta = ti
            k1 = None
            ya = ker.velocity_jump(ya, p)
            events.append(SimulationEvent(ti, "impulse", f"p = {np.round(p, 6).tolist()}"))
            k_kick += 1
        if tb > ta:
            ya = integrate(ta, tb, ya, c, ext, sub, k1)
        k += 1
        xa = ker.to_abs(ya)
        stop = check(tb, xa)
        if stop is None:
            x, y, t = xa, ya, tb
    if stop is not None:
        events.append(stop)
    if not ts:  # the initial state itself failed a guard
        ts, xs, us, fs, sats = [t0], [x], [math.nan], [math.nan], [False]

    T_arr = np.asarray(ts)
    X = np.asarray(xs)
    R = np.full_like(X, np.nan)
    E = np.full_like(X, np.nan)
    if refs_fn is not None:
        R = as_array("controller.reference_states(t)", refs_fn(T_arr), X.shape)
        E = wrap_angle_error(X - R, n)
    elif ref_fn is not None:
        R = np.array([as_vector("controller.reference_state(t)", ref_fn(ti), nx) for ti in T_arr])
        E = wrap_angle_error(X - R, n)
    success = stop is None
    if success:
        message = f"reached t = {T_arr[-1]:.6g} s"
    else:
        message = f"stopped at t = {stop.time:.6g} s: {stop.kind} ({stop.detail})"
    return SimulationResult(t=T_arr, x=X, u=np.asarray(us, float), force=np.asarray(fs, float),
                            saturated=np.asarray(sats, bool), reference=R, error=E, events=events,
                            success=success, message=message, input=input, n_links=n)
