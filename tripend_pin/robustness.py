"""Monte-Carlo robustness study: parameter mismatch, noise and impulses (issue 7).

:func:`run` draws ``plants`` perturbed robots per relative standard deviation
``sigma`` and simulates the nominal controller on each of them:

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
import math
import os
import threading
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import Any, Sequence

import numpy as np
from tqdm.auto import tqdm

from ._validate import as_count, as_scalar, positive
from .errors import ParameterError, TripendError
from .model import CartPendulum, check_robot
from .parameters import Parameters
from .robustness_results import FORMAT, FORMAT_VERSION, ImpulseLimit, PlantOutcome, RobustnessStudy, SigmaSummary, load

__all__ = ["run", "rerun", "load", "RobustnessStudy", "PlantOutcome", "ImpulseLimit", "SigmaSummary",
           "CONTROLLERS", "PERTURBED", "FORMAT", "FORMAT_VERSION", "perturbed_parameters"]

CONTROLLERS = ("tvlqr", "ceic")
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


def perturbed_parameters(params: Parameters, z: dict[str, Sequence[float]], sigma: float) -> dict[str, Any]:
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


# ---------------------------------------------------------------------------- worker side
@dataclasses.dataclass(frozen=True)
class _Task:
    controller: str
    urdf: str
    sigma: float
    index: int
    plant: dict[str, Any] | None  # None: the nominal robot itself
    periods: int
    horizon: float
    rate: float
    input: str
    process_noise: float
    measurement_noise: float
    sim_seed: int
    impulse: tuple[float, float]  # (time, signed magnitude)
    impulse_axis: int
    angle_tolerance: float
    cart_tolerance: float


_local = threading.local()


def _nominal(controller: str, urdf: str) -> tuple[CartPendulum, Any]:
    """Nominal robot and (tvlqr) its orbit and controller, cached per thread (Pinocchio Data is not shared)."""
    cache = getattr(_local, "cache", None)
    if cache is None:
        cache = _local.cache = {}
    key = (controller, urdf)
    if key not in cache:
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
        cache.clear()  # one study at a time: keep memory bounded
        cache[key] = (robot, extra)
    return cache[key]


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


def _evaluate(task: _Task) -> PlantOutcome:
    """Simulate one plant (runs in a worker)."""
    from .simulate import simulate

    robot, extra = _nominal(task.controller, task.urdf)
    plant = robot if task.plant is None else robot.with_parameters(**task.plant)
    t_imp, p_imp = task.impulse
    impulses = []
    if p_imp != 0.0:
        p = np.zeros(robot.nq)
        p[task.impulse_axis] = p_imp
        impulses.append((t_imp, p))
    if task.controller == "tvlqr":
        orbit, ctl = extra
        x0, duration = orbit.state(0.0), task.periods * orbit.duration
    else:
        from .control.ceic import CEIC

        ctl = CEIC(robot, gains=extra)
        x0, duration = robot.upright_state(), task.horizon
    guarded = _Guarded(ctl)
    res = simulate(plant, guarded, x0, duration, rate=task.rate, input=task.input,
                   process_noise=task.process_noise, measurement_noise=task.measurement_noise,
                   seed=task.sim_seed, impulses=impulses)
    n = robot.n_links
    stop = next((e for e in res.events if e.terminal), None)
    reason, detail = "ok", ""
    if guarded.error:
        reason, detail = "controller_error", f"t = {guarded.error_time:.4g} s: {guarded.error}"
    elif stop is not None:
        reason, detail = stop.kind, res.message
    t_end = float(res.t[-1])
    if task.controller == "tvlqr":
        T = orbit.duration
        turns = 0
        for k in range(1, task.periods + 1):
            i = int(round(k * T * task.rate))
            if i >= res.t.size or abs(res.x[i, n] - res.reference[i, n]) >= math.pi:
                break
            turns += 1
        window = res.t >= max(0.0, t_end - T) - 1e-9  # the last (simulated) period
        angle = float(np.max(np.abs(res.error[window, 1:1 + n])))
        cart = float(np.max(np.abs(res.error[window, 0])))
        if reason == "ok" and turns < task.periods:
            reason, detail = "lost_turn", f"top link slipped a turn after {turns} periods"
    else:
        turns = 0
        angle = float(np.max(np.abs(res.x[:, 1:1 + n])))
        window = res.t >= 0.5 * task.horizon - 1e-9
        cart = float(np.max(np.abs(res.error[window, 0]))) if window.any() else math.nan
    if reason == "ok" and not angle < task.angle_tolerance:
        reason, detail = "angle", f"angle error {angle:.3g} rad >= {task.angle_tolerance:g} rad"
    if reason == "ok" and not cart < task.cart_tolerance:
        reason, detail = "cart", f"cart error {cart:.3g} m >= {task.cart_tolerance:g} m"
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


def _impulse_limit(pool: Executor, base: _Task, time: float, start: float, steps: int, bar: Any) -> ImpulseLimit:
    """Doubling then bisection of the impulse magnitude for both signs, on the nominal plant without noise."""
    state = {s: {"lo": 0.0, "hi": math.inf, "next": start, "doublings": 0, "bisections": 0} for s in (1.0, -1.0)}
    while True:
        active = [s for s, st in state.items() if st["next"] is not None]
        if not active:
            break
        tasks = [dataclasses.replace(base, impulse=(time, s * state[s]["next"])) for s in active]
        bar.total += len(tasks)
        bar.refresh()
        for s, outcome in zip(active, _run_tasks(pool, tasks, bar)):
            st = state[s]
            bisecting = math.isfinite(st["hi"])
            if outcome.success:
                st["lo"] = st["next"]
            else:
                st["hi"] = st["next"]
            if bisecting:
                st["bisections"] += 1
            if math.isinf(st["hi"]):  # every magnitude so far survived: keep doubling
                st["doublings"] += 1
                st["next"] = 2.0 * st["next"] if st["doublings"] <= _IMPULSE_DOUBLINGS else None
            else:
                st["next"] = 0.5 * (st["lo"] + st["hi"]) if st["bisections"] < steps else None
    return ImpulseLimit(base.impulse_axis, time, state[1.0]["lo"], state[-1.0]["lo"], state[1.0]["hi"],
                        state[-1.0]["hi"])


def run(*, controller: str = "tvlqr", robot: CartPendulum | None = None,
        sigmas: Sequence[float] = (0.0, 0.01, 0.02, 0.05), plants: int = 50, seed: int = 0,
        process_noise: float = 0.0, measurement_noise: float = 0.0, impulse: float = 0.0,
        impulse_axis: int | None = None, impulse_window: tuple[float, float] | None = None,
        periods: int = 5, horizon: float = 15.0, rate: float = 1000.0, input: str = "force",
        angle_tolerance: float | None = None, cart_tolerance: float | None = None,
        impulse_limit: bool = True, impulse_start: float = 0.001, bisection_steps: int = 8,
        executor: Executor | None = None, max_workers: int | None = None, progress: bool = True,
        out: str | os.PathLike | None = None) -> RobustnessStudy:
    """Monte-Carlo robustness study of a controller of the nominal robot (see the module docstring).

    Parameters
    ----------
    controller : {"tvlqr", "ceic"}
        Periodic orbit under its TV-LQR, or CEIC tracking of ``0.5 sin(0.5 t)``.
    robot : CartPendulum, optional
        Nominal robot (default :meth:`CartPendulum.default`); only its URDF text goes to the workers.
    sigmas : sequence of float
        Relative standard deviations of the parameters, each in ``[0, 0.3]``.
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
    impulse_axis : int, optional
        Coordinate of the impulse, ``0 .. n_links`` (default ``n_links``, the top link).
    impulse_window : (float, float), optional
        Impulse time range [s]; default ``(T, 4 T)`` (tvlqr, T the orbit period) or
        ``(2/15, 10/15) horizon`` (ceic; ``(2, 10)`` s for the default 15 s).
    periods : int
        tvlqr: simulated periods (>= 2).
    horizon : float
        ceic: simulated time [s] (default 15 s, a bit more than one reference period 4 pi s).
    rate : float
        Control rate [Hz].
    input : {"force", "acceleration"}
    angle_tolerance, cart_tolerance : float, optional
        Success thresholds [rad, m]; defaults tvlqr (0.2, 0.25), ceic (0.5, 0.15).
    impulse_limit : bool
        Also find the largest impulse the nominal plant survives.
    impulse_start : float
        First magnitude of the doubling [N m s or N s].
    bisection_steps : int
        Bisection steps after the first failure (>= 0).
    executor : concurrent.futures.Executor, optional
        Where the simulations run (default: a process pool with ``max_workers`` workers,
        default one per core); e.g. ``dask.distributed.Client.get_executor()``.
    max_workers : int, optional
    progress : bool
        tqdm progress bar.
    out : path-like, optional
        Folder for ``robustness_<controller>.json/.md/.png`` (atomic writes).

    Returns
    -------
    RobustnessStudy

    Raises
    ------
    ParameterError
        An argument out of range (the message names it).
    """
    if controller not in CONTROLLERS:
        raise ParameterError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
    if robot is None:
        robot = CartPendulum.default()
    check_robot(robot)
    try:
        sig = [as_scalar("sigmas", s) for s in sigmas]
    except TypeError as exc:
        raise ParameterError(f"sigmas must be a sequence of numbers, got {sigmas!r:.60}") from exc
    if not sig or any(not 0.0 <= s <= _SIGMA_MAX for s in sig) or len(set(sig)) != len(sig):
        raise ParameterError(f"sigmas must be distinct values in [0, {_SIGMA_MAX}], got {sig}")
    plants = as_count("plants", plants, 1)
    seed = as_count("seed", seed, 0)
    periods = as_count("periods", periods, 2)
    bisection_steps = as_count("bisection_steps", bisection_steps, 0)
    horizon = positive("horizon", horizon)
    rate = positive("rate", rate)
    process_noise = positive("process_noise", process_noise, strict=False)
    measurement_noise = positive("measurement_noise", measurement_noise, strict=False)
    impulse = positive("impulse", impulse, strict=False)
    impulse_start = positive("impulse_start", impulse_start)
    if input not in ("force", "acceleration"):
        raise ParameterError(f"input must be 'force' or 'acceleration', got {input!r}")
    n = robot.n_links
    axis = n if impulse_axis is None else impulse_axis
    if isinstance(axis, bool) or not isinstance(axis, (int, np.integer)) or not 0 <= axis <= n:
        raise ParameterError(f"impulse_axis must be an integer in [0, {n}], got {impulse_axis!r}")
    if controller == "tvlqr":
        T = _nominal_period(robot)
        horizon_used = periods * T
        window = (T, 4.0 * T) if impulse_window is None else impulse_window
    else:
        horizon_used = horizon
        window = (horizon * 2.0 / 15.0, horizon * 10.0 / 15.0) if impulse_window is None else impulse_window
    try:
        w0, w1 = (as_scalar("impulse_window", w) for w in window)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"impulse_window must be two times (start, end), got {window!r:.60}") from exc
    if not 0.0 <= w0 <= w1 < horizon_used:
        raise ParameterError(f"impulse_window must satisfy 0 <= start <= end < simulated time "
                             f"{horizon_used:.4g} s, got ({w0}, {w1})")
    a_def, c_def = _DEFAULT_TOL[controller]
    angle_tolerance = positive("angle_tolerance", a_def if angle_tolerance is None else angle_tolerance)
    cart_tolerance = positive("cart_tolerance", c_def if cart_tolerance is None else cart_tolerance)
    settings = {"controller": controller, "sigmas": sig, "plants": plants, "seed": seed,
                "process_noise": process_noise, "measurement_noise": measurement_noise, "impulse": impulse,
                "impulse_axis": int(axis), "impulse_window": [w0, w1], "periods": periods, "horizon": horizon,
                "rate": rate, "input": input, "angle_tolerance": angle_tolerance, "cart_tolerance": cart_tolerance,
                "impulse_limit": bool(impulse_limit), "impulse_start": impulse_start,
                "bisection_steps": bisection_steps}

    nominal = robot.parameters
    draws = [_draw(c, nominal) for c in np.random.SeedSequence(seed).spawn(plants)]
    base = _Task(controller, robot.urdf, 0.0, -1, None, periods, horizon, rate, input, 0.0, 0.0, 0,
                 (0.0, 0.0), int(axis), angle_tolerance, cart_tolerance)
    tasks = []
    for s in sig:
        for k, d in enumerate(draws):
            t_imp = w0 + d.impulse_u * (w1 - w0)
            tasks.append(dataclasses.replace(
                base, sigma=s, index=k, plant=perturbed_parameters(nominal, d.z, s),
                process_noise=process_noise, measurement_noise=measurement_noise, sim_seed=d.sim_seed,
                impulse=(t_imp, d.impulse_sign * impulse)))
    own = executor is None
    pool = ProcessPoolExecutor(max_workers=max_workers or os.cpu_count() or 1) if own else executor
    try:
        with tqdm(total=len(tasks), desc=f"robustness {controller}", disable=not progress, leave=False) as bar:
            outcomes = _run_tasks(pool, tasks, bar)
            limit = (_impulse_limit(pool, base, 0.5 * (w0 + w1), impulse_start, bisection_steps, bar)
                     if impulse_limit else None)
    finally:
        if own:
            pool.shutdown(cancel_futures=True)
    study = RobustnessStudy(controller, seed, settings, outcomes, limit, robot.urdf)
    if out is not None:
        study.save(out)
    return study


def _nominal_period(robot: CartPendulum) -> float:
    """Period of :func:`periodic_orbit` with its default arguments (the design is not run here)."""
    import inspect

    from .design.catalog import periodic_orbit

    return float(inspect.signature(periodic_orbit).parameters["period"].default)


def rerun(path: str | os.PathLike, *, executor: Executor | None = None, max_workers: int | None = None,
          progress: bool = True, out: str | os.PathLike | None = None) -> RobustnessStudy:
    """Repeat the study saved in ``path`` with exactly its robot, seed and settings."""
    saved = load(path)
    robot = CartPendulum.from_urdf_text(saved.urdf, f"{path} (stored URDF)")
    s = dict(saved.settings)
    s["impulse_window"] = tuple(s["impulse_window"])
    return run(robot=robot, executor=executor, max_workers=max_workers, progress=progress, out=out, **s)
