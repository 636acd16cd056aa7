"""The step loop of :func:`tripend_pin.simulate.simulate`: sample, hold, integrate, guard, record.

:func:`step_loop` runs a validated :class:`RunPlan` and returns its :class:`Samples`.  The plant
is integrated with classical RK4 while the command is held over each hold interval, by one of
two implementations of the same method:

* the compiled :class:`~tripend_pin.native.plant.PlantStep` (absolute angles, one call per hold
  interval), which :func:`compiled_plant` builds where the native engine serves the plant and the
  controller is sampled (``rate`` not None);
* :func:`rk4` on the plant's :class:`~tripend_pin.kernels.Kernels` (Pinocchio, relative joint
  coordinates) otherwise.  The relative state is a constant linear map of the absolute one and
  RK4 commutes with such maps, so both take the same steps up to round-off.

The sample instants, the commands, the noise draws, the records and the events are the same on
both; impulses act between two RK4 segments of their hold interval on both (Pinocchio's mass
matrix, :meth:`~tripend_pin.kernels.Kernels.velocity_jump`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .errors import ArgumentError, TripendError
from .kernels import Kernels
from .model import CartPendulum, check_robot
from .native import PlantStep, engine_for
from .sensors import SensorChannel
from .simulation_result import SimulationEvent

__all__ = ["RunPlan", "Samples", "step_loop", "compiled_plant", "rk4", "rk4_weights"]


def rk4_weights(h: float) -> np.ndarray:
    """Weights ``W`` (2, 4) of :func:`rk4`: ``[dq; dv] = W [a1; a2; a3; a4]``.

    Parameters
    ----------
    h : float
        Step [s].

    Returns
    -------
    ndarray, shape (2, 4)
    """
    return np.array([[h * h / 6.0, h * h / 6.0, h * h / 6.0, 0.0], [h / 6.0, h / 3.0, h / 3.0, h / 6.0]])


def rk4(accel: Callable[[float, np.ndarray, np.ndarray], np.ndarray], t: float, q: np.ndarray, v: np.ndarray,
        h: float, a1: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of ``q' = v, v' = accel(t, q, v)`` from ``(q, v)`` with ``a1 = accel(t, q, v)``.

    Written for the second-order form: the stage velocities are substituted into the
    position updates, ``q_{k+1} = q + h v + h^2/6 (a1 + a2 + a3)`` and
    ``v_{k+1} = v + h/6 (a1 + 2 a2 + 2 a3 + a4)`` (``W = rk4_weights(h)``), which is the
    same method as RK4 on the first-order state with fewer vector operations.

    Parameters
    ----------
    accel : callable
        ``accel(t, q, v) -> ndarray (nq,)``.
    t : float
        Time at the start of the step [s].
    q, v : ndarray, shape (nq,)
        Positions and velocities at ``t``.
    h : float
        Step [s].
    a1 : ndarray, shape (nq,)
        ``accel(t, q, v)``.
    W : ndarray, shape (2, 4)
        :func:`rk4_weights` of ``h``.

    Returns
    -------
    q, v : ndarray, shape (nq,)
        At ``t + h``.
    """
    h2 = 0.5 * h
    hv2 = h2 * v
    q2 = q + hv2
    a2 = accel(t + h2, q2, v + h2 * a1)
    a3 = accel(t + h2, q2 + (h2 * h2) * a1, v + h2 * a2)
    qh = q2 + hv2
    a4 = accel(t + h, qh + (h * h2) * a2, v + h * a3)
    d = W.dot((a1, a2, a3, a4))
    return qh + d[0], v + d[1]


@dataclasses.dataclass(frozen=True)
class RunPlan:
    """The validated settings of one run (built by :func:`tripend_pin.simulate.simulate`).

    Attributes
    ----------
    method : callable
        The controller's ``force(t, x)`` or ``acceleration(t, x)``.
    input : {"force", "acceleration"}
    x0 : ndarray, shape (nx,)
        Initial state.
    t0, t_end : float
        Start and end time [s].
    h_hold : float
        Hold interval [s].
    sub : int
        RK4 steps per hold interval.
    n_int : int
        Number of hold intervals.
    continuous : bool
        ``rate=None``: the controller at every RK4 stage.
    w_std : ndarray, shape (nq,)
        Process-noise standard deviations (absolute coordinates) [N, N m].
    v_std : ndarray, shape (nx,)
        Measurement-noise standard deviations.
    seed : int, numpy.random.SeedSequence or None
        Seed of the noise generator.
    kicks : list of (float, ndarray (nq,))
        Impulses in time order.
    lim : float
        Saturation of the command (inf: none).
    x_max, v_max, runaway_speed : float
        Track end, speed limit and runaway guard.
    channel : SensorChannel or None
        The sensors' reading channel (with ``estimator``).
    estimator : object or None
        ``reset(x0)``, ``update(y, u)``.
    """

    method: Callable[[float, np.ndarray], Any]
    input: str
    x0: np.ndarray
    t0: float
    t_end: float
    h_hold: float
    sub: int
    n_int: int
    continuous: bool
    w_std: np.ndarray
    v_std: np.ndarray
    seed: Any
    kicks: list[tuple[float, np.ndarray]]
    lim: float
    x_max: float
    v_max: float
    runaway_speed: float
    channel: SensorChannel | None = None
    estimator: Any = None


@dataclasses.dataclass
class Samples:
    """What the step loop records, one entry per hold instant (N of them).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    x : ndarray, shape (N, nx)
        States at the samples.
    u : ndarray, shape (N,)
        Cart accelerations at the samples [m/s^2].
    force : ndarray, shape (N,)
        Cart forces at the samples [N].
    saturated : ndarray, shape (N,), bool
        The command was clipped.
    x_hat : list of ndarray (nx,)
        The estimator's states (empty without an estimator).
    events : list of SimulationEvent
        In time order; the terminal one last.
    stop : SimulationEvent or None
        The terminal event.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    force: np.ndarray
    saturated: np.ndarray
    x_hat: list[np.ndarray] = dataclasses.field(default_factory=list)
    events: list[SimulationEvent] = dataclasses.field(default_factory=list)
    stop: SimulationEvent | None = None


def compiled_plant(plant: CartPendulum, run: RunPlan) -> PlantStep | None:
    """The compiled plant step of ``run`` on ``plant``, or None where it cannot serve.

    None without the native engine for ``plant`` (:func:`~tripend_pin.native.engine.engine_for`)
    and for a continuous controller (``rate=None``: the command changes at every RK4 stage).

    Parameters
    ----------
    plant : CartPendulum
        The simulated robot.
    run : RunPlan

    Returns
    -------
    PlantStep or None

    Raises
    ------
    ArgumentError
        ``plant`` is not a CartPendulum.
    """
    check_robot(plant, "plant")
    if run.continuous:
        return None
    engine = engine_for(plant)
    return None if engine is None else PlantStep(engine, run.input, (run.runaway_speed, run.x_max))


class _PinocchioPlant:
    """The plant on Pinocchio in relative coordinates: RK4 in Python (:func:`rk4`)."""

    def __init__(self, ker: Kernels, run: RunPlan, X: np.ndarray, command: Callable[..., Any],
                 measure: Callable[[np.ndarray], np.ndarray]) -> None:
        self.ker, self.X, self.sub, self.continuous = ker, X, run.sub, run.continuous
        self.h_step = run.h_hold / run.sub
        self.W_step = rk4_weights(self.h_step)
        self.c, self.ext = 0.0, None
        acc_force, acc_acc, to_abs, TT = ker.acceleration_force, ker.acceleration_cart, ker.state_abs, ker.maps.TT
        self.TT = TT
        continuous, force_input = run.continuous, run.input == "force"

        def accel(t: float, qt: np.ndarray, vt: np.ndarray) -> np.ndarray:
            c = command(t, measure(to_abs(qt, vt)))[0] if continuous else self.c
            return acc_force(qt, vt, c, self.ext) if force_input else acc_acc(qt, vt, c, self.ext)[0]

        self.accel = accel
        self.force_input = force_input

    def start(self, x0: np.ndarray) -> None:
        self.q, self.v = self.ker.state_rel(x0)

    def kick(self, p: np.ndarray) -> None:
        self.v = self.ker.velocity_jump(self.q, self.v, p)

    def current(self) -> np.ndarray:
        x = self.ker.state_abs(self.q, self.v)
        self.X[0] = x
        return x

    def hold(self, c: float, w: np.ndarray | None) -> None:
        self.c, self.ext = c, (None if w is None else self.TT @ w)

    def sample_at(self, k: int) -> tuple[float, float]:
        """The recorded cart acceleration and force at the sample state (``X[k]``)."""
        return self.sample()[1:]

    def sample(self) -> tuple[np.ndarray, float, float]:
        """Accelerations at the sample state: ``(a_rel, u_rec, f_rec)``."""
        if self.force_input:
            a = self.ker.acceleration_force(self.q, self.v, self.c, self.ext)
            return a, a.item(0), self.c  # the cart coordinate is the same in both conventions
        a, f = self.ker.acceleration_cart(self.q, self.v, self.c, self.ext)
        return a, self.c, f

    def integrate(self, ta: float, tb: float, qa: np.ndarray, va: np.ndarray,
                  a1: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        steps, accel = self.sub, self.accel
        h = (tb - ta) / steps
        W = self.W_step if h == self.h_step else rk4_weights(h)
        for i in range(steps):
            t = ta + i * h
            if a1 is None or i > 0:
                a1 = accel(t, qa, va)
            qa, va = rk4(accel, t, qa, va, h, a1, W)
        return qa, va

    def interval(self, k: int, ta: float, tb: float, kicks: list[tuple[float, np.ndarray]]) -> tuple[float, float, int]:
        """Integrate ``[ta, tb]`` with the impulses ``kicks``: ``(u_rec, f_rec, -2)`` (the loop checks the guards)."""
        a_now, u_rec, f_rec = self.sample()
        qa, va, a1 = self.q, self.v, (None if self.continuous else a_now)
        for ti, p in kicks:
            if ti > ta:
                qa, va = self.integrate(ta, ti, qa, va, a1)
                ta = ti
            a1 = None
            va = self.ker.velocity_jump(qa, va, p)
        if tb > ta:
            qa, va = self.integrate(ta, tb, qa, va, a1)
        self.q, self.v = qa, va
        self.X[k + 1] = self.ker.state_abs(qa, va)
        return u_rec, f_rec, -2


class _CompiledPlant:
    """The plant on the compiled step (:class:`~tripend_pin.native.plant.PlantStep`), absolute state in ``X``."""

    def __init__(self, step: PlantStep, ker: Kernels, run: RunPlan, X: np.ndarray) -> None:
        self.step, self.ker, self.X, self.sub, self.nq = step, ker, X, run.sub, ker.nq
        self.base, self.row = X.ctypes.data, X.strides[0]
        self.c, self.ext_address = 0.0, step.ext.ctypes.data
        self.ext_addr: int | None = None
        self.run_fn, self.a_first, self.ext = step.run, step.a_first, step.ext
        self.force_input = run.input == "force"

    def start(self, x0: np.ndarray) -> None:
        self.X[0] = x0

    def kick(self, p: np.ndarray, k: int = 0) -> None:
        ker, x = self.ker, self.X[k]
        qr, vr = ker.state_rel(x)
        x[:] = ker.state_abs(qr, ker.velocity_jump(qr, vr, p))

    def current(self) -> np.ndarray:
        return self.X[0]

    def hold(self, c: float, w: np.ndarray | None) -> None:
        self.c = c
        if w is None:
            self.ext_addr = None
        else:
            self.ext[:] = w
            self.ext_addr = self.ext_address

    def records(self) -> tuple[float, float]:
        """The recorded cart acceleration and force of the last call's start state."""
        a = self.a_first
        return (a.item(0), self.c) if self.force_input else (self.c, a.item(self.nq))

    def sample_at(self, k: int) -> tuple[float, float]:
        """The recorded cart acceleration and force at the sample state ``X[k]``."""
        addr = self.base + k * self.row
        self.run_fn(addr, self.c, self.ext_addr, 0.0, 0, addr)
        return self.records()

    def interval(self, k: int, ta: float, tb: float, kicks: list[tuple[float, np.ndarray]]) -> tuple[float, float, int]:
        """Integrate ``[ta, tb]`` from ``X[k]`` into ``X[k + 1]``: ``(u_rec, f_rec, status)``.

        ``status`` is the compiled step's (its guards) without impulses, -2 with (the loop checks).
        """
        src = self.base + k * self.row
        dst = src + self.row
        c, ext, sub, fn = self.c, self.ext_addr, self.sub, self.run_fn
        if not kicks:
            status = fn(src, c, ext, (tb - ta) / sub, sub, dst)
            if status == -4:
                raise TripendError("the compiled plant step refused its arguments")
            a = self.a_first
            return (a.item(0), c, status) if self.force_input else (c, a.item(self.nq), status)
        rec = None
        for ti, p in kicks:
            if ti > ta:
                fn(src, c, ext, (ti - ta) / sub, sub, dst)
                ta = ti
            else:
                fn(src, c, ext, 0.0, 0, dst)  # no segment: the accelerations at the sample, the state copied
            src = dst
            if rec is None:
                rec = self.records()
            self.kick(p, k + 1)
        if tb > ta:
            fn(src, c, ext, (tb - ta) / sub, sub, dst)
        assert rec is not None
        return (*rec, -2)


def step_loop(ker: Kernels, run: RunPlan, plant_step: PlantStep | None = None) -> Samples:
    """Sample, hold and integrate until ``run.t_end`` or a terminal event (no validation).

    Parameters
    ----------
    ker : Kernels
        The plant's workspace (the Pinocchio path, the impulses and the coordinate maps).
    run : RunPlan
    plant_step : PlantStep, optional
        The compiled plant (:func:`compiled_plant`); None integrates on ``ker`` in Python.

    Returns
    -------
    Samples

    Raises
    ------
    ArgumentError
        The controller returned something other than a real number.
    """
    nq, nx = ker.nq, ker.nx
    method, input, lim = run.method, run.input, run.lim
    x_max, v_max, runaway_speed = run.x_max, run.v_max, run.runaway_speed
    t0, t_end, h_hold, n_int = run.t0, run.t_end, run.h_hold, run.n_int
    w_std, v_std = run.w_std, run.v_std
    use_w, use_v = bool(np.any(w_std > 0)), bool(np.any(v_std > 0))
    rng = np.random.default_rng(run.seed)
    kicks, n_kicks, k_kick = run.kicks, len(run.kicks), 0
    T, X = np.empty(n_int + 1), np.empty((n_int + 1, nx))
    U, Fo, S = np.empty(n_int + 1), np.empty(n_int + 1), np.zeros(n_int + 1, bool)
    out = Samples(T, X, U, Fo, S)
    events = out.events
    channel, estimator = run.channel, run.estimator
    was_saturated = speed_flagged = False
    c_hold = 0.0  # the command held over the previous interval (the estimator's input)

    def command(t: float, xm: np.ndarray) -> tuple[float, bool]:
        raw = method(t, xm)
        try:
            c = float(raw)
        except (TypeError, ValueError) as exc:
            raise ArgumentError(f"controller.{input}(t, x) must return a real number, got {raw!r:.80}") from exc
        if not math.isfinite(c):
            return c, False
        if abs(c) > lim:
            return math.copysign(lim, c), True
        return c, False

    def measure(xt: np.ndarray) -> np.ndarray:
        return xt + v_std * rng.standard_normal(nx) if use_v else xt

    def check(t: float, xt: np.ndarray) -> SimulationEvent | None:
        vals = xt.tolist()
        if not math.isfinite(sum(vals)) and not all(map(math.isfinite, vals)):  # NaN and inf propagate
            return SimulationEvent(t, "nonfinite", "state contains NaN or inf")
        vmax = max(map(abs, vals[nq:]))
        if vmax > runaway_speed:
            return SimulationEvent(t, "runaway", f"velocity {vmax:.3g} > {runaway_speed:.3g}")
        if abs(vals[0]) > x_max:
            return SimulationEvent(t, "track_end", f"|x_c| = {abs(vals[0]):.4g} m > x_max = {x_max:.4g} m")
        return None

    def impulse(t: float, p: np.ndarray) -> None:
        events.append(SimulationEvent(t, "impulse", f"p = {np.round(p, 6).tolist()}"))

    plant: _PinocchioPlant | _CompiledPlant
    plant = _PinocchioPlant(ker, run, X, command, measure) if plant_step is None else \
        _CompiledPlant(plant_step, ker, run, X)
    plant.start(run.x0)
    while k_kick < n_kicks and kicks[k_kick][0] <= t0:  # impulses at the very start act before the first sample
        impulse(t0, kicks[k_kick][1])
        plant.kick(kicks[k_kick][1])
        k_kick += 1
    x = plant.current()

    stop: SimulationEvent | None = check(t0, x)
    t = t0
    k = 0
    while stop is None:
        if estimator is None:
            c, sat = command(t, measure(x) if use_v else x)
        else:
            if k == 0:
                channel.read(x)  # type: ignore[union-attr]
                x_hat = np.asarray(estimator.reset(x.copy()), dtype=float)
            else:
                x_hat = np.asarray(estimator.update(channel.read(x), c_hold), dtype=float)  # type: ignore[union-attr]
            out.x_hat.append(x_hat)
            c, sat = command(t, x_hat)
        if not math.isfinite(c):
            stop = SimulationEvent(t, "nonfinite", f"controller returned {c}")
            break
        plant.hold(c, w_std * rng.standard_normal(nq) if use_w else None)
        c_hold = c
        T[k] = t
        S[k] = sat
        if sat and not was_saturated:
            events.append(SimulationEvent(t, "saturation", f"command clipped to +-{lim:.4g}"))
        was_saturated = sat
        if not speed_flagged and abs(x.item(nq)) > v_max:
            events.append(SimulationEvent(t, "speed_limit", f"|x_c'| = {abs(x[nq]):.4g} > v_max = {v_max:.4g}"))
            speed_flagged = True
        if k >= n_int:
            U[k], Fo[k] = plant.sample_at(k)
            k += 1
            break
        tb = t0 + (k + 1) * h_hold if k + 1 < n_int else t_end
        segment = []  # the impulses within this interval
        while k_kick < n_kicks and kicks[k_kick][0] <= tb:
            impulse(*kicks[k_kick])
            segment.append(kicks[k_kick])
            k_kick += 1
        U[k], Fo[k], status = plant.interval(k, t, tb, segment)
        k += 1
        if status:
            stop = check(tb, X[k])
        if stop is None:
            x, t = X[k], tb
    if stop is not None:
        events.append(stop)
    if k == 0:  # the initial state itself failed a guard
        U[0] = Fo[0] = math.nan
        T[0], S[0] = t0, False
        out.x_hat = []
        k = 1
    out.t, out.x, out.u, out.force, out.saturated = T[:k], X[:k], U[:k], Fo[:k], S[:k]
    out.stop = stop
    return out
