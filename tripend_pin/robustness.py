"""Monte-Carlo robustness study: parameter mismatch, noise and impulses.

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
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from ._io import to_jsonable
from .errors import ArgumentError, TripendError
from .model import CartPendulum, check_robot
from .robustness_results import FORMAT, FORMAT_VERSION, ImpulseLimit, PlantOutcome, RobustnessStudy, SigmaSummary, load
from .robustness_settings import (
    CONTROLLERS,
    DEFAULT_TOLERANCES,
    PERTURBED,
    SENSING,
    SIGMA_MAX,
    OrbitVerdict,
    PlantDraw,
    StudySettings,
    orbit_verdict,
    perturbed_parameters,
    plant_draws,
)

__all__ = ["run", "rerun", "load", "StudySettings", "RobustnessStudy", "PlantOutcome", "ImpulseLimit", "SigmaSummary",
           "CONTROLLERS", "SENSING", "PERTURBED", "FORMAT", "FORMAT_VERSION", "perturbed_parameters", "plant_draws",
           "PlantDraw", "orbit_verdict", "GuardedController", "GuardedEstimator", "OrbitVerdict", "SIGMA_MAX",
           "DEFAULT_TOLERANCES"]

_IMPULSE_DOUBLINGS = 12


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
        from .design.assemblies.catalog import periodic_orbit

        orbit = periodic_orbit(robot)
        extra = (orbit, tvlqr(robot, orbit))
    elif robot.n_links != 3:
        from .control.ceic import tune_gains

        extra = tune_gains(robot).gains
    return robot, extra


class GuardedController:
    """Controller wrapper: a package error inside the controller ends the run as a NaN command.

    The run then stops at the next sample (a non-finite command is a ``"nonfinite"`` event)
    and the error is kept, so a study records it instead of losing the whole batch.

    Parameters
    ----------
    ctl : object
        A controller (``force(t, x)`` and/or ``acceleration(t, x)``; ``reference_state(t)``).

    Attributes
    ----------
    error : str
        First line of the first error ("" when none).
    error_time : float
        Its time [s] (NaN when none).
    """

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
        """The wrapped controller's force (NaN after an error).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (nx,)
            State.

        Returns
        -------
        float
        """
        return self._call("force", t, x)

    def acceleration(self, t: float, x: np.ndarray) -> float:
        """The wrapped controller's cart acceleration (NaN after an error).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (nx,)
            State.

        Returns
        -------
        float
        """
        return self._call("acceleration", t, x)

    def reference_state(self, t: float) -> np.ndarray:
        """The wrapped controller's reference.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        ndarray, shape (nx,)
        """
        return self.ctl.reference_state(t)


class GuardedEstimator:
    """Estimator wrapper: a package error inside the estimator ends the run (NaN estimate, recorded).

    Parameters
    ----------
    est : object
        An estimator (``reset(x0)``, ``update(y, u)``, ``input``, ``dt``, ``nx``).

    Attributes
    ----------
    error : str
        ``"estimator: "`` and the first line of the first error ("" when none).
    error_time : float
        Its time [s] after the reset (NaN when none).
    """

    def __init__(self, est: Any) -> None:
        self.est = est
        self.input, self.dt = est.input, est.dt
        self.error = ""
        self.error_time = math.nan
        self.k = 0

    def reset(self, x0: np.ndarray) -> np.ndarray:
        """Reset the wrapped estimator.

        Parameters
        ----------
        x0 : ndarray, shape (nx,)
            Initial state.

        Returns
        -------
        ndarray, shape (nx,)
        """
        self.k = 0
        return self.est.reset(x0)

    def update(self, y: np.ndarray, u: float) -> np.ndarray:
        """One update of the wrapped estimator (NaN after an error).

        Parameters
        ----------
        y : ndarray, shape (nq,)
            Reading.
        u : float
            Command held over the previous sample.

        Returns
        -------
        ndarray, shape (nx,)
        """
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
    guarded = GuardedController(ctl)
    sensors, estimator = None, None
    if s.sensing == "ekf":
        from .estimation import EKF
        from .sensors import RIG_SENSORS

        sensors, estimator = RIG_SENSORS, GuardedEstimator(EKF(robot, 1.0 / s.rate, input=s.input,
                                                                sensors=RIG_SENSORS))
    res = simulate(plant, guarded, x0, duration, rate=s.rate, input=s.input,
                   process_noise=s.process_noise, measurement_noise=s.measurement_noise,
                   seed=task.sim_seed, impulses=impulses, sensors=sensors, estimator=estimator)
    n = robot.n_links
    stop = next((e for e in res.events if e.terminal), None)
    _, _, angle_tol, cart_tol = _filled(s)
    reason, detail = "ok", ""
    if estimator is not None and estimator.error:
        reason, detail = "controller_error", f"t = {estimator.error_time:.4g} s: {estimator.error}"
    elif guarded.error:
        reason, detail = "controller_error", f"t = {guarded.error_time:.4g} s: {guarded.error}"
    t_end = float(res.t[-1])
    if s.controller == "tvlqr":
        verdict = orbit_verdict(res, orbit.duration, s.periods, s.rate, angle_tol, cart_tol)
        turns, angle, cart = verdict.turns, verdict.angle_error, verdict.cart_error
        if reason == "ok":
            reason, detail = verdict.reason, verdict.detail
    else:
        if reason == "ok" and stop is not None:
            reason, detail = stop.kind, res.message
        turns = 0
        angle = float(np.max(np.abs(res.x[:, 1:1 + n])))
        window = res.t >= 0.5 * s.horizon - 1e-9
        cart = float(np.max(np.abs(res.error[window, 0]))) if window.any() else math.nan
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
    draws = plant_draws(s.seed, s.plants, nominal)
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
