"""Monte-Carlo robustness study: parameter mismatch, noise and impulses (issue 7).

:func:`run` draws ``plants`` perturbed robots per relative standard deviation
``sigma`` and simulates the nominal controller on each of them (the names in
double backquotes are fields of :class:`StudySettings`):

* ``controller="tvlqr"``: the report's periodic orbit (:func:`~tripend_pin.design.catalog.periodic_orbit`)
  under its periodic TV-LQR (default weights), both designed on the *nominal*
  robot, for ``periods`` periods from the orbit start;
* ``controller="ceic"``: the cascaded EIC (shipped gains) tracking
  ``x_c^d = 0.5 sin(0.5 t)`` from upright rest for ``horizon`` seconds.

Plants
------
Every physical parameter (per link ``l, a, m, J, d``; cart ``m0, d0``) is
multiplied by ``1 + sigma z`` with ``z`` standard normal truncated to
``[-3, 3]``; ``a`` is then capped at the perturbed ``l`` (the centre of mass
stays on its link).  Gravity and the limits are not perturbed.  The plant is
built by URDF parameter swap (:meth:`CartPendulum.with_parameters`).

Seeds
-----
``np.random.SeedSequence(seed).spawn(plants)`` gives plant ``k`` its own
generator, which draws, in this order: the ``z`` of every parameter, the seed
of the simulation's noise, the impulse time (uniform in ``impulse_window``) and
the impulse sign.  Plant ``k`` has the same draws at every sigma (common random
numbers: the success-rate curve is not blurred by resampling), and results do
not depend on the executor or on the order in which tasks finish.

Sensing
-------
``sensing="state"`` (default) gives the controller the plant's true state (plus
``measurement_noise``).  ``sensing="ekf"`` closes the loop through the rig's
sensors, :data:`~tripend_pin.sensors.RIG_SENSORS` (4096-count joint encoders,
10 um cart encoder, one-sample delay), and an
:class:`~tripend_pin.estimation.EKF` on the *nominal* robot (default tuning,
``dt = 1 / rate``, the study's ``input``); an estimator failure is recorded
as a ``controller_error``.

Success
-------
``tvlqr``: the run reaches ``periods * T`` with no terminal event (track end,
runaway, NaN) and no controller error; at the end of every period the top link
is within pi of its reference *without* wrapping (it completed every turn, no
slip); over the last period the largest wrapped link-angle error is below
``angle_tolerance`` (default 0.2 rad) and the cart error below
``cart_tolerance`` (default 0.25 m).

``ceic``: the run reaches ``horizon`` with no terminal event and no controller
error (a BEM without equilibrium), ``|theta_i| < angle_tolerance`` (default
0.5 rad) for every link throughout, and ``|x_c - x_c^d| < cart_tolerance``
(default 0.15 m) over the second half of the horizon.

Impulse limit
-------------
On the nominal plant without noise, a generalised impulse of magnitude ``p``
on coordinate ``impulse_axis`` (default the top link, N m s; axis 0 is the cart,
N s) at the middle of ``impulse_window``: the magnitude is doubled from
``impulse_start`` until the run fails, then bisected ``bisection_steps`` times,
for both signs.  The reported limit is the largest magnitude survived by both
signs (the bisection assumes survival is monotone in ``p``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from ._io import to_jsonable
from ._validate import as_count, as_scalar, positive
from .errors import ArgumentError, ParameterError, TripendError
from .model import CartPendulum, check_robot
from .parameters import Parameters
from .robustness_results import FORMAT, FORMAT_VERSION, ImpulseLimit, PlantOutcome, RobustnessStudy, SigmaSummary, load

__all__ = ["run", "rerun", "load", "StudySettings", "RobustnessStudy", "PlantOutcome", "ImpulseLimit", "SigmaSummary",
           "CONTROLLERS", "SENSING", "PERTURBED", "FORMAT", "FORMAT_VERSION", "perturbed_parameters"]

CONTROLLERS = ("tvlqr", "ceic")
SENSING = ("state", "ekf")
PERTURBED = ("l", "a", "m", "J", "d", "m0", "d0")
_Z_CLIP = 3.0
_SIGMA_MAX = 0.3  # 1 - 3 sigma must stay > 0
_DEFAULT_TOL = {"tvlqr": (0.2, 0.25), "ceic": (0.5, 0.15)}
_IMPULSE_DOUBLINGS = 12


# ---------------------------------------------------------------------------- plants
@dataclasses.dataclass(frozen=True)
class _Draw:
    z: dict[str, tuple[float, ...]]
    sim_seed: int
    impulse_u: float
    impulse_sign: float


def _draw(child: np.random.SeedSequence, params: Parameters) -> _Draw:
    rng = np.random.default_rng(child)
    n = params.n_links
    z = {}
    for key in PERTURBED:
        size = n if key in ("l", "a", "m", "J", "d") else 1
        z[key] = tuple(float(v) for v in np.clip(rng.standard_normal(size), -_Z_CLIP, _Z_CLIP))
    sim_seed = int(rng.integers(0, 2**63 - 1))
    return _Draw(z, sim_seed, float(rng.uniform()), float(rng.choice((-1.0, 1.0))))


def perturbed_parameters(params: Parameters, z: Mapping[str, Sequence[float]], sigma: float) -> dict[str, Any]:
    """The perturbed fields ``v (1 + sigma z)`` of ``params`` (``a`` capped at the new ``l``).

    Parameters
    ----------
    params : Parameters
        Nominal parameters.
    z : dict
        Standard-normal draws per field of ``PERTURBED`` (length n_links, or 1 for ``m0, d0``).
    sigma : float
        Relative standard deviation (``0 <= sigma <= 0.3``).

    Returns
    -------
    dict
        Keyword arguments for :meth:`CartPendulum.with_parameters` (tuples / floats).
    """
    out: dict[str, Any] = {}
    for key in PERTURBED:
        nominal = np.atleast_1d(np.asarray(getattr(params, key), float))
        value = nominal * (1.0 + sigma * np.asarray(z[key], float))
        out[key] = tuple(float(v) for v in value) if key in ("l", "a", "m", "J", "d") else float(value[0])
    out["a"] = tuple(min(a, l) for a, l in zip(out["a"], out["l"]))
    return out


# ---------------------------------------------------------------------------- settings
@dataclasses.dataclass(frozen=True)
class StudySettings:
    """What a robustness study does (see the module docstring), checked when created.

    Attributes
    ----------
    controller : {"tvlqr", "ceic"}
        Periodic orbit under its TV-LQR, or CEIC tracking of ``0.5 sin(0.5 t)``.
    sigmas : tuple of float
        Relative standard deviations of the parameters, distinct, each in ``[0, 0.3]``.
    plants : int
        Plants per sigma (>= 1).
    seed : int
        Root seed (>= 0) of ``np.random.SeedSequence``.
    process_noise : float
        Std of the generalised-force noise [N, N m] (see :func:`tripend_pin.simulate.simulate`).
    measurement_noise : float
        Std of the state measurement noise [m, rad, m/s, rad/s].
    impulse : float
        Magnitude of one impulse per plant (random sign, random time in ``impulse_window``); 0 = none.
    impulse_axis : int or None
        Coordinate of the impulse, ``0 .. n_links``; None: ``n_links`` (the top link).
    impulse_window : (float, float) or None
        Impulse time range [s]; None: ``(T, 4 T)`` (tvlqr, T the orbit period) or
        ``(2/15, 10/15) horizon`` (ceic; ``(2, 10)`` s for the default 15 s).
    periods : int
        tvlqr: simulated periods (>= 2).
    horizon : float
        ceic: simulated time [s] (default 15 s, a bit more than one reference period 4 pi s).
    rate : float
        Control rate [Hz].
    input : {"force", "acceleration"}
    angle_tolerance, cart_tolerance : float or None
        Success thresholds [rad, m]; None: tvlqr (0.2, 0.25), ceic (0.5, 0.15).
    impulse_limit : bool
        Also find the largest impulse the nominal plant survives.
    impulse_start : float
        First magnitude of the doubling [N m s or N s].
    bisection_steps : int
        Bisection steps after the first failure (>= 0).
    sensing : {"state", "ekf"}
        The controller gets the true state, or the EKF's estimate from the rig's
        quantised, delayed sensors (module docstring).

    Raises
    ------
    ParameterError
        A setting out of range (the message names it).  ``impulse_axis`` and the
        range of ``impulse_window`` depend on the robot: :meth:`resolved` checks them.
    ArgumentError
        An unknown ``controller``, ``input`` or ``sensing``, ``sigmas`` not a sequence,
        ``impulse_window`` not a pair of times, ``measurement_noise`` with ``sensing="ekf"``.
    """

    controller: str = "tvlqr"
    sigmas: tuple[float, ...] = (0.0, 0.01, 0.02, 0.05)
    plants: int = 50
    seed: int = 0
    process_noise: float = 0.0
    measurement_noise: float = 0.0
    impulse: float = 0.0
    impulse_axis: int | None = None
    impulse_window: tuple[float, float] | None = None
    periods: int = 5
    horizon: float = 15.0
    rate: float = 1000.0
    input: str = "force"
    angle_tolerance: float | None = None
    cart_tolerance: float | None = None
    impulse_limit: bool = True
    impulse_start: float = 0.001
    bisection_steps: int = 8
    sensing: str = "state"

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ArgumentError(f"controller must be one of {CONTROLLERS}, got {self.controller!r}")
        try:
            sig = [as_scalar("sigmas", s) for s in self.sigmas]
        except TypeError as exc:
            raise ArgumentError(f"sigmas must be a sequence of numbers, got {self.sigmas!r:.60}") from exc
        if not sig or any(not 0.0 <= s <= _SIGMA_MAX for s in sig) or len(set(sig)) != len(sig):
            raise ParameterError(f"sigmas must be distinct values in [0, {_SIGMA_MAX}], got {sig}")
        checked: dict[str, Any] = {
            "sigmas": tuple(sig), "plants": as_count("plants", self.plants, 1), "seed": as_count("seed", self.seed, 0),
            "periods": as_count("periods", self.periods, 2),
            "bisection_steps": as_count("bisection_steps", self.bisection_steps, 0),
            "horizon": positive("horizon", self.horizon), "rate": positive("rate", self.rate),
            "process_noise": positive("process_noise", self.process_noise, strict=False),
            "measurement_noise": positive("measurement_noise", self.measurement_noise, strict=False),
            "impulse": positive("impulse", self.impulse, strict=False),
            "impulse_start": positive("impulse_start", self.impulse_start), "impulse_limit": bool(self.impulse_limit)}
        if self.input not in ("force", "acceleration"):
            raise ArgumentError(f"input must be 'force' or 'acceleration', got {self.input!r}")
        if self.sensing not in SENSING:
            raise ArgumentError(f"sensing must be one of {SENSING}, got {self.sensing!r:.40}")
        if self.sensing == "ekf" and checked["measurement_noise"] > 0:
            raise ArgumentError("measurement_noise must be 0 with sensing='ekf' (the sensors quantise instead)")
        if self.impulse_window is not None:
            try:
                w0, w1 = (as_scalar("impulse_window", w) for w in self.impulse_window)
            except (TypeError, ValueError) as exc:
                raise ArgumentError("impulse_window must be two times (start, end), "
                                    f"got {self.impulse_window!r:.60}") from exc
            checked["impulse_window"] = (w0, w1)
        for name in ("angle_tolerance", "cart_tolerance"):
            if getattr(self, name) is not None:
                checked[name] = positive(name, getattr(self, name))
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    def replace(self, **changes: Any) -> StudySettings:
        """A copy with ``changes`` (field names) applied, checked again.

        Parameters
        ----------
        **changes : object
            New values of settings, by field name.

        Returns
        -------
        StudySettings

        Raises
        ------
        ArgumentError
            A name that is not a setting.
        """
        names = [f.name for f in dataclasses.fields(self)]
        unknown = sorted(set(changes) - set(names))
        if unknown:
            raise ArgumentError(f"unknown study setting(s) {unknown}; the settings are {names}")
        return dataclasses.replace(self, **changes)

    def resolved(self, robot: CartPendulum) -> StudySettings:
        """These settings for ``robot``: the defaults that depend on it or on the controller filled in, and checked.

        Parameters
        ----------
        robot : CartPendulum
            The nominal robot (its number of links bounds ``impulse_axis``).

        Returns
        -------
        StudySettings
            With ``impulse_axis``, ``impulse_window``, ``angle_tolerance`` and ``cart_tolerance`` set.

        Raises
        ------
        ParameterError
            ``impulse_axis`` not an integer in ``[0, n_links]``, or ``impulse_window``
            not within the simulated time.
        """
        check_robot(robot)
        from .design.catalog import MANEUVERS

        n = robot.n_links
        try:
            axis = as_count("impulse_axis", n if self.impulse_axis is None else self.impulse_axis, 0)
        except ParameterError:
            axis = -1
        if not 0 <= axis <= n:
            raise ParameterError(f"impulse_axis must be an integer in [0, {n}], got {self.impulse_axis!r}")
        if self.controller == "tvlqr":
            T = MANEUVERS["periodic"].duration  # the nominal orbit's period (the design is not run here)
            simulated, window = self.periods * T, (T, 4.0 * T)
        else:
            simulated, window = self.horizon, (self.horizon * 2.0 / 15.0, self.horizon * 10.0 / 15.0)
        w0, w1 = window if self.impulse_window is None else self.impulse_window
        if not 0.0 <= w0 <= w1 < simulated:
            raise ParameterError(f"impulse_window must satisfy 0 <= start <= end < simulated time "
                                 f"{simulated:.4g} s, got ({w0}, {w1})")
        a_def, c_def = _DEFAULT_TOL[self.controller]
        return dataclasses.replace(self, impulse_axis=axis, impulse_window=(w0, w1),
                                   angle_tolerance=a_def if self.angle_tolerance is None else self.angle_tolerance,
                                   cart_tolerance=c_def if self.cart_tolerance is None else self.cart_tolerance)


# ---------------------------------------------------------------------------- worker side
def _filled(s: StudySettings) -> tuple[int, tuple[float, float], float, float]:
    """``(impulse_axis, impulse_window, angle_tolerance, cart_tolerance)`` of resolved settings, none of them None."""
    axis, window, angle, cart = s.impulse_axis, s.impulse_window, s.angle_tolerance, s.cart_tolerance
    if axis is None or window is None or angle is None or cart is None:
        raise ArgumentError("these StudySettings are not resolved for a robot: call .resolved(robot) first")
    return axis, window, angle, cart


@dataclasses.dataclass(frozen=True)
class _Task:
    settings: StudySettings  # resolved (StudySettings.resolved)
    urdf: str
    sigma: float
    index: int
    plant: dict[str, Any] | None  # None: the nominal robot itself
    sim_seed: int
    impulse: tuple[float, float]  # (time, signed magnitude)


@functools.lru_cache(maxsize=1)  # one study at a time: memory stays bounded
def _nominal(controller: str, urdf: str) -> tuple[CartPendulum, Any]:
    """Nominal robot and (tvlqr) its orbit and controller, built once per worker process.

    The robot and the TV-LQR are shareable between threads (each thread computes on its
    own workspace), so a thread pool shares them too.
    """
    robot = CartPendulum.from_urdf_text(urdf, "robustness nominal robot")
    extra: Any = None
    if controller == "tvlqr":
        from .control.tvlqr import tvlqr
        from .design.catalog import periodic_orbit

        orbit = periodic_orbit(robot)
        extra = (orbit, tvlqr(robot, orbit))
    elif robot.n_links != 3:
        from .control.ceic import tune_gains

        extra = tune_gains(robot).gains
    return robot, extra


class _Guarded:
    """Controller wrapper: a package error inside the controller ends the run as a NaN command."""

    def __init__(self, ctl: Any) -> None:
        self.ctl = ctl
        self.error = ""
        self.error_time = math.nan
        if hasattr(ctl, "reference_states"):
            self.reference_states = ctl.reference_states

    def _call(self, name: str, t: float, x: np.ndarray) -> float:
        if self.error:
            return math.nan
        try:
            return getattr(self.ctl, name)(t, x)
        except TripendError as exc:
            self.error, self.error_time = str(exc).splitlines()[0][:200], t
            return math.nan

    def force(self, t: float, x: np.ndarray) -> float:
        return self._call("force", t, x)

    def acceleration(self, t: float, x: np.ndarray) -> float:
        return self._call("acceleration", t, x)

    def reference_state(self, t: float) -> np.ndarray:
        return self.ctl.reference_state(t)


class _GuardedEstimator:
    """Estimator wrapper: a package error inside the estimator ends the run (NaN estimate, recorded)."""

    def __init__(self, est: Any) -> None:
        self.est = est
        self.input, self.dt = est.input, est.dt
        self.error = ""
        self.error_time = math.nan
        self.k = 0

    def reset(self, x0: np.ndarray) -> np.ndarray:
        self.k = 0
        return self.est.reset(x0)

    def update(self, y: np.ndarray, u: float) -> np.ndarray:
        self.k += 1
        if not self.error:
            try:
                return self.est.update(y, u)
            except TripendError as exc:
                self.error, self.error_time = "estimator: " + str(exc).splitlines()[0][:180], self.k * self.dt
        return np.full(self.est.nx, math.nan)


def _evaluate(task: _Task) -> PlantOutcome:
    """Simulate one plant (runs in a worker)."""
    from .simulate import simulate

    s = task.settings
    robot, extra = _nominal(s.controller, task.urdf)
    plant = robot if task.plant is None else robot.with_parameters(**task.plant)
    t_imp, p_imp = task.impulse
    impulses = []
    if p_imp != 0.0:
        p = np.zeros(robot.nq)
        p[s.impulse_axis] = p_imp
        impulses.append((t_imp, p))
    if s.controller == "tvlqr":
        orbit, ctl = extra
        x0, duration = orbit.state(0.0), s.periods * orbit.duration
    else:
        from .control.ceic import CEIC

        ctl = CEIC(robot, gains=extra)
        x0, duration = robot.upright_state(), s.horizon
    guarded = _Guarded(ctl)
    sensors, estimator = None, None
    if s.sensing == "ekf":
        from .estimation import EKF
        from .sensors import RIG_SENSORS

        sensors, estimator = RIG_SENSORS, _GuardedEstimator(EKF(robot, 1.0 / s.rate, input=s.input,
                                                                sensors=RIG_SENSORS))
    res = simulate(plant, guarded, x0, duration, rate=s.rate, input=s.input,
                   process_noise=s.process_noise, measurement_noise=s.measurement_noise,
                   seed=task.sim_seed, impulses=impulses, sensors=sensors, estimator=estimator)
    n = robot.n_links
    stop = next((e for e in res.events if e.terminal), None)
    reason, detail = "ok", ""
    if estimator is not None and estimator.error:
        reason, detail = "controller_error", f"t = {estimator.error_time:.4g} s: {estimator.error}"
    elif guarded.error:
        reason, detail = "controller_error", f"t = {guarded.error_time:.4g} s: {guarded.error}"
    elif stop is not None:
        reason, detail = stop.kind, res.message
    t_end = float(res.t[-1])
    if s.controller == "tvlqr":
        T = orbit.duration
        turns = 0
        for k in range(1, s.periods + 1):
            i = int(round(k * T * s.rate))
            if i >= res.t.size or abs(res.x[i, n] - res.reference[i, n]) >= math.pi:
                break
            turns += 1
        window = res.t >= max(0.0, t_end - T) - 1e-9  # the last (simulated) period
        angle = float(np.max(np.abs(res.error[window, 1:1 + n])))
        cart = float(np.max(np.abs(res.error[window, 0])))
        if reason == "ok" and turns < s.periods:
            reason, detail = "lost_turn", f"top link slipped a turn after {turns} periods"
    else:
        turns = 0
        angle = float(np.max(np.abs(res.x[:, 1:1 + n])))
        window = res.t >= 0.5 * s.horizon - 1e-9
        cart = float(np.max(np.abs(res.error[window, 0]))) if window.any() else math.nan
    _, _, angle_tol, cart_tol = _filled(s)
    if reason == "ok" and not angle < angle_tol:
        reason, detail = "angle", f"angle error {angle:.3g} rad >= {angle_tol:g} rad"
    if reason == "ok" and not cart < cart_tol:
        reason, detail = "cart", f"cart error {cart:.3g} m >= {cart_tol:g} m"
    peak = float(np.nanmax(np.abs(res.force))) if np.any(np.isfinite(res.force)) else math.nan
    return PlantOutcome(task.sigma, task.index, reason == "ok", reason, t_end, angle, cart, turns, peak,
                        (float(t_imp), float(p_imp)),
                        {k: list(v) if isinstance(v, tuple) else v for k, v in (task.plant or {}).items()}, detail)


# ---------------------------------------------------------------------------- driver
def _run_tasks(pool: Executor, tasks: list[_Task], bar: Any) -> list[PlantOutcome]:
    futures = {pool.submit(_evaluate, task): i for i, task in enumerate(tasks)}
    out: list[PlantOutcome | None] = [None] * len(tasks)
    for fut in as_completed(futures):
        out[futures[fut]] = fut.result()
        bar.update()
    return [o for o in out if o is not None]


@dataclasses.dataclass
class _Bracket:
    """The impulse search of one sign: largest magnitude survived, smallest failed, next to try (None: done)."""

    lo: float
    hi: float
    next: float | None
    doublings: int = 0
    bisections: int = 0


def _impulse_limit(pool: Executor, base: _Task, bar: Any) -> ImpulseLimit:
    """Doubling then bisection of the impulse magnitude for both signs, on the nominal plant (``base``)."""
    cfg = base.settings
    axis, (w0, w1), _, _ = _filled(cfg)
    time, start, steps = 0.5 * (w0 + w1), cfg.impulse_start, cfg.bisection_steps
    state = {s: _Bracket(lo=0.0, hi=math.inf, next=start) for s in (1.0, -1.0)}
    while True:
        active = [(s, st.next) for s, st in state.items() if st.next is not None]  # (sign, magnitude to try)
        if not active:
            break
        tasks = [dataclasses.replace(base, impulse=(time, s * magnitude)) for s, magnitude in active]
        bar.total += len(tasks)
        bar.refresh()
        for (s, magnitude), outcome in zip(active, _run_tasks(pool, tasks, bar)):
            st = state[s]
            bisecting = math.isfinite(st.hi)
            if outcome.success:
                st.lo = magnitude
            else:
                st.hi = magnitude
            if bisecting:
                st.bisections += 1
            if math.isinf(st.hi):  # every magnitude so far survived: keep doubling
                st.doublings += 1
                st.next = 2.0 * magnitude if st.doublings <= _IMPULSE_DOUBLINGS else None
            else:
                st.next = 0.5 * (st.lo + st.hi) if st.bisections < steps else None
    return ImpulseLimit(axis, time, state[1.0].lo, state[-1.0].lo, state[1.0].hi, state[-1.0].hi)


def run(robot: CartPendulum | None = None, settings: StudySettings | None = None, *,
        executor: Executor | None = None, max_workers: int | None = None, progress: bool = True,
        out: str | os.PathLike | None = None, **changes: Any) -> RobustnessStudy:
    """Monte-Carlo robustness study of a controller of the nominal robot (see the module docstring).

    Parameters
    ----------
    robot : CartPendulum, optional
        Nominal robot (default :meth:`CartPendulum.default`); only its URDF text goes to the workers.
    settings : StudySettings, optional
        What to study (default ``StudySettings()``).
    executor : concurrent.futures.Executor, optional
        Where the simulations run (default: a process pool with ``max_workers`` workers,
        default one per core); e.g. ``dask.distributed.Client.get_executor()``.
    max_workers : int, optional
        Workers of the default process pool (ignored with ``executor``).
    progress : bool
        tqdm progress bar.
    out : path-like, optional
        Folder for ``robustness_<controller>.json/.md/.png`` (atomic writes).
    **changes : object
        Fields of :class:`StudySettings` replacing those of ``settings``
        (``run(plants=10)`` is ``run(settings=StudySettings(plants=10))``).

    Returns
    -------
    RobustnessStudy

    Raises
    ------
    ParameterError
        A setting out of range (the message names it).
    ArgumentError
        ``robot`` is not a CartPendulum, ``settings`` not a StudySettings, an unknown setting in
        ``changes``, or an unknown ``controller`` / ``input`` (see :class:`StudySettings`).
    """
    if settings is None:
        settings = StudySettings()
    elif not isinstance(settings, StudySettings):
        raise ArgumentError(f"settings must be a StudySettings, got {type(settings).__name__}")
    if changes:
        settings = settings.replace(**changes)
    if robot is None:
        robot = CartPendulum.default()
    check_robot(robot)
    s = settings.resolved(robot)

    nominal = robot.parameters
    draws = [_draw(c, nominal) for c in np.random.SeedSequence(s.seed).spawn(s.plants)]
    _, (w0, w1), _, _ = _filled(s)
    tasks = [_Task(s, robot.urdf, sigma, k, perturbed_parameters(nominal, d.z, sigma), d.sim_seed,
                   (w0 + d.impulse_u * (w1 - w0), d.impulse_sign * s.impulse))
             for sigma in s.sigmas for k, d in enumerate(draws)]
    quiet = _Task(dataclasses.replace(s, process_noise=0.0, measurement_noise=0.0), robot.urdf, 0.0, -1, None, 0,
                  (0.0, 0.0))
    own = executor is None
    pool = ProcessPoolExecutor(max_workers=max_workers or os.cpu_count() or 1) if executor is None else executor
    try:
        with tqdm(total=len(tasks), desc=f"robustness {s.controller}", disable=not progress, leave=False) as bar:
            outcomes = _run_tasks(pool, tasks, bar)
            limit = _impulse_limit(pool, quiet, bar) if s.impulse_limit else None
    finally:
        if own:
            pool.shutdown(cancel_futures=True)
    study = RobustnessStudy(s.controller, s.seed, to_jsonable(s), outcomes, limit, robot.urdf)
    if out is not None:
        study.save(out)
    return study


def rerun(path: str | os.PathLike, *, executor: Executor | None = None, max_workers: int | None = None,
          progress: bool = True, out: str | os.PathLike | None = None) -> RobustnessStudy:
    """Repeat the study saved in ``path`` with exactly its robot, seed and settings.

    Parameters
    ----------
    path : path-like
        A results file written by :meth:`RobustnessStudy.save`.
    executor : concurrent.futures.Executor, optional
        Where the simulations run (see :func:`run`).
    max_workers : int, optional
        Workers of the default process pool (ignored with ``executor``).
    progress : bool
        tqdm progress bar.
    out : path-like, optional
        Folder for the new results files.

    Returns
    -------
    RobustnessStudy

    Raises
    ------
    TrajectoryFileError
        ``path`` is not a readable robustness results file (:func:`load`).
    URDFError
        The stored URDF cannot be loaded.
    ParameterError, ArgumentError
        Stored settings that are no longer valid (see :func:`run`).
    """
    saved = load(path)
    robot = CartPendulum.from_urdf_text(saved.urdf, f"{path} (stored URDF)")
    return run(robot, StudySettings(**saved.settings), executor=executor, max_workers=max_workers,
               progress=progress, out=out)
