"""The rig pipeline: excite the plant, identify it, redesign on the identified model, stabilise with the EKF.

:func:`commission` is the one call that takes a plant (the real rig, here a simulated
:class:`~tripend_pin.model.CartPendulum` that is *not* the model) and a nominal model to
a stabilised periodic orbit:

1. **Excite.**  The excitation (:func:`~tripend_pin.identification.excitation`) is designed
   on the nominal ``robot`` and played on the *plant* through the ideal cart servo
   (``input="acceleration"``); the record is what the rig's sensors read
   (``settings.sensors``, default :data:`~tripend_pin.sensors.RIG_SENSORS`: 4096 counts,
   10 um, one-sample delay) next to the applied command.
2. **Identify** (:func:`~tripend_pin.identification.identification`).  The link rows see
   the base parameters up to one scale only; the link **masses** and the anchor's centre
   of mass come from outside: ``settings.identification.masses`` (a user *weighs* the
   links) or, when None, the nominal robot's.  The plant's true masses differ from the
   nominal ones by the spread, so the identified ``m, a, J`` are wrong along the
   unobservable directions; the link accelerations, and with the acceleration input the
   whole closed loop, depend only on the observable ratios, which the record fixes.  The
   given values can still make the estimate physically impossible (most often ``J_1 <= 0``,
   the difference of larger regrouped terms): then the anchor's ``a`` is scaled by
   ``settings.anchor_factors`` in turn (this moves only the unobservable overall scale)
   and the first consistent set is kept (``RigResult.anchor_com``).
3. **Redesign** the report's periodic orbit (period 1.096 s, top rate 1.89 rad/s) on the
   identified model (:meth:`CartPendulum.from_parameters`); if it does not converge or is
   beyond a limit, the automatic design ``periodic_orbit(identified, "auto", "auto")``
   (``settings.auto``).
4. **Stabilise**: the periodic TV-LQR (:func:`~tripend_pin.control.tvlqr.tvlqr`) on the
   identified model, and the closed loop on the plant from the orbit start for
   ``periods`` periods, through the same sensors and an
   :class:`~tripend_pin.estimation.EKF` on the identified model.

Success is the robustness study's test of an orbit
(:func:`~tripend_pin.robustness.orbit_verdict`: every period completed without a slipped
turn, no terminal event, over the last period angle error < 0.2 rad and cart error
< 0.25 m).  :func:`nominal_loop` is the comparison: the same closed loop with the orbit,
TV-LQR and EKF of the nominal robot.  :func:`monte_carlo` runs both on seeded plants
(:func:`study_plants`) through any :class:`concurrent.futures.Executor`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from ._validate import as_count, positive
from .control.tvlqr import TVLQR, tvlqr
from .design.auto import AutoOptions
from .design.catalog import periodic_orbit
from .design.maneuver import Maneuver
from .errors import ArgumentError, DesignError, IdentificationError, ParameterError, TripendError
from .estimation import EKF
from .identification import (
    Excitation,
    ExcitationSettings,
    Identification,
    IdentificationSettings,
    Record,
    excitation,
    identification,
)
from .model import CartPendulum, check_robot
from .robustness import (
    SIGMA_MAX,
    GuardedController,
    GuardedEstimator,
    OrbitVerdict,
    orbit_verdict,
    perturbed_parameters,
    plant_draws,
)
from .sensors import RIG_SENSORS, Sensors
from .simulate import SimulationResult, simulate

__all__ = ["RigSettings", "RigResult", "LoopResult", "commission", "nominal_loop", "closed_loop",
           "record_on", "identify_plant", "redesign", "monte_carlo", "study_plants", "RigOutcome", "RigStudy"]


@dataclasses.dataclass(frozen=True)
class RigSettings:
    """Settings of :func:`commission` (checked when created).

    Attributes
    ----------
    sensors : Sensors
        The rig's sensors, in the record and in the loop (default :data:`RIG_SENSORS`).
    duration : float
        Excitation length [s] (default 20).
    excitation : ExcitationSettings or None
        Settings of the excitation design (default :class:`ExcitationSettings` ``()``).
    identification : IdentificationSettings or None
        Scale convention and differentiator; ``masses=None`` takes the nominal robot's
        (module docstring).
    anchor_factors : tuple of float
        Factors of the anchor's ``a`` tried in turn while the estimate is physically
        impossible; the first must be 1 (all > 0).
    auto : bool
        Fall back to the automatic design when the report's orbit fails or is infeasible.
    auto_options : AutoOptions or None
        Its grids; None: a small grid around the report's orbit (period factors 0.9, 1,
        1.15, top-rate factors 0.85, 1; one guess), serial, no cache, no progress bar.
        The full default grid (:class:`AutoOptions` ``()``) takes minutes per plant.
    periods : int
        Simulated periods of the closed loop (>= 2).
    rate : float
        Control and sample rate [Hz] (> 0).
    angle_tolerance, cart_tolerance : float
        Success thresholds over the last period [rad, m].

    Raises
    ------
    ArgumentError
        ``sensors``, ``excitation`` or ``identification`` of the wrong kind.
    ParameterError
        A non-positive number, ``periods < 2``, factors not > 0 or not starting at 1.
    """

    sensors: Sensors = RIG_SENSORS
    duration: float = 20.0
    excitation: ExcitationSettings | None = None
    identification: IdentificationSettings | None = None
    anchor_factors: tuple[float, ...] = (1.0, 0.95, 1.05, 0.9, 1.1, 0.85, 1.15, 0.8, 1.2)
    auto: bool = True
    auto_options: AutoOptions | None = None
    periods: int = 5
    rate: float = 1000.0
    angle_tolerance: float = 0.2
    cart_tolerance: float = 0.25

    def __post_init__(self) -> None:
        for name, kind in (("sensors", Sensors), ("excitation", ExcitationSettings),
                           ("identification", IdentificationSettings), ("auto_options", AutoOptions)):
            value = getattr(self, name)
            if not (isinstance(value, kind) or (value is None and name != "sensors")):
                raise ArgumentError(f"{name} must be a {kind.__name__}, got {type(value).__name__}")
        for name in ("duration", "rate", "angle_tolerance", "cart_tolerance"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        object.__setattr__(self, "periods", as_count("periods", self.periods, 2))
        try:
            factors = tuple(positive("anchor_factors", f) for f in self.anchor_factors)
        except TypeError as exc:
            raise ArgumentError(f"anchor_factors must be a sequence of numbers, got {self.anchor_factors!r:.60}") \
                from exc
        if not factors or factors[0] != 1.0:
            raise ParameterError(f"anchor_factors must start with 1.0, got {factors}")
        object.__setattr__(self, "anchor_factors", factors)
        object.__setattr__(self, "auto", bool(self.auto))


@dataclasses.dataclass(frozen=True)
class LoopResult:
    """One closed loop along an orbit on the plant (:func:`closed_loop`).

    Attributes
    ----------
    simulation : SimulationResult
        The run (true state, estimates ``x_hat``, reference).
    verdict : OrbitVerdict
        The study's test of the run (:func:`~tripend_pin.robustness.orbit_verdict`).
    error : str
        A controller or estimator error that ended the run ("" when none).
    """

    simulation: SimulationResult
    verdict: OrbitVerdict
    error: str = ""

    @property
    def success(self) -> bool:
        """The orbit was kept (no error, the verdict's success)."""
        return self.verdict.success and not self.error

    @property
    def end_error(self) -> float:
        """Largest wrapped link-angle error over the last simulated period [rad]."""
        return self.verdict.angle_error


@dataclasses.dataclass(frozen=True)
class RigResult:
    """Result of :func:`commission`.

    Attributes
    ----------
    record : Record
        The excitation record as the sensors read it.
    identification : Identification
        The identification (parameters, intervals, residual).
    anchor_com : float
        The anchor's ``a`` used [m] (the given one times the first consistent factor).
    model : CartPendulum
        The identified robot.
    orbit : Maneuver
        The redesigned orbit.
    design : str
        ``"report"`` (period and rate of the report) or ``"auto"``.
    controller : TVLQR
        The TV-LQR on the identified model.
    loop : LoopResult
        The closed loop on the plant.
    """

    record: Record
    identification: Identification
    anchor_com: float
    model: CartPendulum
    orbit: Maneuver
    design: str
    controller: TVLQR
    loop: LoopResult

    @property
    def parameters(self) -> Any:
        """The identified :class:`~tripend_pin.parameters.Parameters`."""
        return self.identification.parameters

    @property
    def success(self) -> bool:
        """The plant kept the redesigned orbit."""
        return self.loop.success

    @property
    def end_error(self) -> float:
        """Largest link-angle error over the last period [rad]."""
        return self.loop.end_error

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary (what ``tripend commission`` writes).

        Returns
        -------
        dict
        """
        v, p, ide = self.loop.verdict, self.parameters, self.identification
        return {"success": self.success, "reason": v.reason if not self.loop.error else "controller_error",
                "detail": self.loop.error or v.detail, "design": self.design, "period": self.orbit.duration,
                "theta_dot0": [float(r) for r in self.orbit.state(0.0)[self.model.nq + 1:]],
                "feasible": self.orbit.feasibility().ok, "turns": v.turns, "end_angle_error": v.angle_error,
                "end_cart_error": v.cart_error, "anchor_com": self.anchor_com,
                "identification": {"residual": ide.residual, "condition": ide.condition,
                                   "adjusted": list(ide.adjusted),
                                   "a": list(p.a), "J": list(p.J), "d": list(p.d), "m": list(p.m)}}


# ---------------------------------------------------------------------------- the stages
def record_on(plant: CartPendulum, exc: Excitation, settings: RigSettings | None = None) -> Record:
    """Play an excitation on the plant through the ideal cart servo and log what the sensors read.

    Parameters
    ----------
    plant : CartPendulum
        The simulated rig.
    exc : Excitation
        From :func:`~tripend_pin.identification.excitation` (on the nominal model).
    settings : RigSettings, optional
        Sensors and rate.

    Returns
    -------
    Record
        ``t``, the applied ``u`` and the readings ``y`` (quantised, delayed as set).

    Raises
    ------
    ArgumentError
        ``plant`` not a robot, ``exc`` not an Excitation.
    IdentificationError
        The excitation left the track or ran away on the plant.
    """
    check_robot(plant)
    s = RigSettings() if settings is None else settings
    if not isinstance(exc, Excitation):
        raise ArgumentError(f"exc must be an Excitation, got {type(exc).__name__}")
    res = simulate(plant, exc, plant.hanging_state(), exc.duration, rate=s.rate, input="acceleration")
    if not res.success:
        raise IdentificationError(f"the excitation failed on the plant: {res.message}")
    channel = s.sensors.channel(plant)
    y = np.array([channel.read(x) for x in res.x])
    return Record(t=res.t.copy(), u=res.u.copy(), y=y)


def identify_plant(robot: CartPendulum, record: Record,
                   settings: RigSettings | None = None) -> tuple[Identification, float]:
    """Identify the plant from a record; rescale the anchor while the estimate is impossible (module docstring).

    Parameters
    ----------
    robot : CartPendulum
        The nominal robot (lengths, masses and anchor unless the settings give them).
    record : Record
        The record.
    settings : RigSettings, optional
        Identification settings and ``anchor_factors``.

    Returns
    -------
    (Identification, float)
        The identification and the anchor's ``a`` used [m].

    Raises
    ------
    ArgumentError
        ``robot`` not a robot.
    IdentificationError
        Every factor gives an impossible estimate (the message is the first factor's), or
        the record is unusable.
    """
    check_robot(robot)
    s = RigSettings() if settings is None else settings
    ids = IdentificationSettings() if s.identification is None else s.identification
    k = ids.anchor_link % robot.n_links
    a0 = robot.parameters.a[k] if ids.anchor_com is None else float(ids.anchor_com)
    first: IdentificationError | None = None
    for f in s.anchor_factors:
        try:
            out = identification(robot, record.t, record.y, record.u,
                                 dataclasses.replace(ids, anchor_com=min(f * a0, robot.parameters.l[k])))
            return out, min(f * a0, robot.parameters.l[k])
        except IdentificationError as exc:
            if "physically impossible" not in str(exc):
                raise
            first = first or exc
    assert first is not None
    raise IdentificationError(f"{first} (also with the anchor's a scaled by {s.anchor_factors[1:]})") from first


def redesign(model: CartPendulum, settings: RigSettings | None = None) -> tuple[Maneuver, str]:
    """The report's periodic orbit on ``model``, or the automatic design when it fails or is infeasible.

    Parameters
    ----------
    model : CartPendulum
        The identified robot.
    settings : RigSettings, optional
        ``auto`` switches the fallback on.

    Returns
    -------
    (Maneuver, str)
        The orbit and ``"report"`` or ``"auto"``.

    Raises
    ------
    ArgumentError
        ``model`` not a robot.
    DesignError
        The report's orbit failed or is infeasible and the fallback is off or failed too.
    """
    check_robot(model)
    s = RigSettings() if settings is None else settings
    reason = ""
    try:
        orbit = periodic_orbit(model)
        if orbit.feasibility().ok:
            return orbit, "report"
        reason = "beyond a limit: " + "; ".join(orbit.feasibility().violations)
    except DesignError as exc:
        reason = str(exc).splitlines()[0]
    if not s.auto:
        raise DesignError(f"the report's orbit on the identified model {reason} (automatic design off)")
    if s.auto_options is not None and s.auto_options.executor is not None:
        return periodic_orbit(model, "auto", "auto", auto=s.auto_options), "auto"
    with ThreadPoolExecutor(max_workers=1) as pool:  # serial: commission may itself run in a worker
        opts = (AutoOptions(duration_factors=(1.0, 0.9, 1.15), rate_factors=(1.0, 0.85), guesses=(0.01,), rescue=1,
                            executor=pool, progress=False, cache=False) if s.auto_options is None
                else dataclasses.replace(s.auto_options, executor=pool))
        orbit = periodic_orbit(model, "auto", "auto", auto=opts)
    return orbit, "auto"


def closed_loop(plant: CartPendulum, model: CartPendulum, orbit: Maneuver, controller: Any,
                settings: RigSettings | None = None) -> LoopResult:
    """Run ``controller`` along ``orbit`` on the plant through the sensors and an EKF on ``model``.

    Parameters
    ----------
    plant : CartPendulum
        The simulated rig.
    model : CartPendulum
        The controller's model (the EKF's too).
    orbit : Maneuver
        The periodic orbit (the run starts at its start state).
    controller : object
        Its controller (``acceleration(t, x)``, ``reference_state(t)``), e.g. a TVLQR.
    settings : RigSettings, optional
        Sensors, rate, periods, tolerances.

    Returns
    -------
    LoopResult

    Raises
    ------
    ArgumentError
        ``plant`` or ``model`` not a robot.
    """
    check_robot(plant)
    check_robot(model)
    s = RigSettings() if settings is None else settings
    guarded = GuardedController(controller)
    est = GuardedEstimator(EKF(model, 1.0 / s.rate, input="acceleration", sensors=s.sensors))
    res = simulate(plant, guarded, orbit.state(0.0), s.periods * orbit.duration, rate=s.rate, input="acceleration",
                   sensors=s.sensors, estimator=est)
    verdict = orbit_verdict(res, orbit.duration, s.periods, s.rate, s.angle_tolerance, s.cart_tolerance)
    error = est.error or guarded.error
    return LoopResult(res, verdict, error)


def nominal_loop(plant: CartPendulum, robot: CartPendulum, settings: RigSettings | None = None, *,
                 orbit: Maneuver | None = None, controller: Any = None) -> LoopResult:
    """The comparison: the report's orbit, TV-LQR and EKF of the nominal robot on the plant.

    Parameters
    ----------
    plant : CartPendulum
        The simulated rig.
    robot : CartPendulum
        The nominal robot.
    settings : RigSettings, optional
        Sensors, rate, periods, tolerances.
    orbit : Maneuver, optional
        The nominal orbit (default ``periodic_orbit(robot)``).
    controller : object, optional
        Its controller (default ``tvlqr(robot, orbit)``).

    Returns
    -------
    LoopResult

    Raises
    ------
    ArgumentError
        ``plant`` or ``robot`` not a robot.
    DesignError, ControlError
        The nominal design failed.
    """
    check_robot(robot)
    orbit = periodic_orbit(robot) if orbit is None else orbit
    controller = tvlqr(robot, orbit) if controller is None else controller
    return closed_loop(plant, robot, orbit, controller, settings)


def commission(plant: CartPendulum, robot: CartPendulum, settings: RigSettings | None = None, *,
               exc: Excitation | None = None) -> RigResult:
    """Excite, identify, redesign and stabilise: the whole rig pipeline (module docstring).

    Parameters
    ----------
    plant : CartPendulum
        The rig (simulated; it is only excited, read through the sensors and controlled).
    robot : CartPendulum
        The nominal model (excitation design, lengths, masses and anchor unless given).
    settings : RigSettings, optional
        Default :class:`RigSettings` ``()``.
    exc : Excitation, optional
        A ready excitation (default designed on ``robot``, 15-35 s).

    Returns
    -------
    RigResult
        With ``success`` and ``end_error`` of the closed loop.

    Raises
    ------
    ArgumentError
        ``plant`` or ``robot`` not a robot, ``settings`` not a RigSettings.
    IdentificationError
        The excitation failed on the plant or the record gave no consistent model.
    DesignError
        No orbit on the identified model (report's and automatic).
    ControlError
        The TV-LQR's Riccati iteration failed.
    """
    check_robot(plant)
    check_robot(robot)
    s = RigSettings() if settings is None else settings
    if not isinstance(s, RigSettings):
        raise ArgumentError(f"settings must be a RigSettings, got {type(s).__name__}")
    if plant.n_links != robot.n_links:
        raise ArgumentError(f"plant has {plant.n_links} links, the robot {robot.n_links}")
    if exc is None:
        exc = excitation(robot, s.duration, s.excitation)
    record = record_on(plant, exc, s)
    ide, anchor = identify_plant(robot, record, s)
    model = CartPendulum.from_parameters(ide.parameters)
    orbit, design = redesign(model, s)
    ctl = tvlqr(model, orbit)
    loop = closed_loop(plant, model, orbit, ctl, s)
    return RigResult(record, ide, anchor, model, orbit, design, ctl, loop)


# ---------------------------------------------------------------------------- Monte Carlo
@dataclasses.dataclass(frozen=True)
class RigOutcome:
    """One plant of :func:`monte_carlo`: the pipeline's outcome next to the nominal controller's.

    Attributes
    ----------
    sigma : float
        Relative spread of the plant's ``a, m, J, d``.
    index : int
        Plant number (the same plant draw at every spread).
    success : bool
        The pipeline kept the orbit.
    reason : str
        ``"ok"``, the stage that raised (``"identification"``, ``"design"``, ``"control"``)
        or the verdict's reason (``"track_end"``, ``"lost_turn"``, ``"angle"``, ...).
    design : str
        ``"report"``, ``"auto"`` or "" (no design).
    end_error : float
        Pipeline: largest link-angle error over the last period [rad] (NaN without a loop).
    nominal_success : bool
        The nominal controller kept the orbit on the same plant.
    nominal_reason : str
        Its reason.
    detail : str
        The pipeline's error message or verdict detail.
    """

    sigma: float
    index: int
    success: bool
    reason: str
    design: str
    end_error: float
    nominal_success: bool
    nominal_reason: str
    detail: str = ""


@dataclasses.dataclass(frozen=True)
class RigStudy:
    """Result of :func:`monte_carlo`.

    Attributes
    ----------
    outcomes : list of RigOutcome
        Sorted by spread and plant.
    seed : int
        Root seed of the plant draws.
    """

    outcomes: list[RigOutcome]
    seed: int

    def table(self) -> str:
        """A markdown table: success rates of the pipeline and of the nominal controller per spread.

        Returns
        -------
        str
        """
        lines = ["| spread | plants | pipeline success | nominal success | pipeline failures | auto designs |",
                 "|---|---|---|---|---|---|"]
        for sigma in sorted({o.sigma for o in self.outcomes}):
            rows = [o for o in self.outcomes if o.sigma == sigma]
            ok, nom = sum(o.success for o in rows), sum(o.nominal_success for o in rows)
            fails: dict[str, int] = {}
            for o in rows:
                if not o.success:
                    fails[o.reason] = fails.get(o.reason, 0) + 1
            fail_text = ", ".join(f"{k} {v}" for k, v in sorted(fails.items())) or "-"
            lines.append(f"| {sigma:.0%} | {len(rows)} | {ok} ({ok / len(rows):.0%}) | {nom} ({nom / len(rows):.0%}) "
                         f"| {fail_text} | {sum(o.design == 'auto' for o in rows)} |")
        return "\n".join(lines)


@functools.lru_cache(maxsize=1)
def _nominal_design(urdf: str) -> tuple[CartPendulum, Maneuver, TVLQR]:
    robot = CartPendulum.from_urdf_text(urdf, "rig study nominal robot")
    orbit = periodic_orbit(robot)
    return robot, orbit, tvlqr(robot, orbit)


def _evaluate(task: tuple[str, RigSettings, Excitation, float, int, dict[str, Any]]) -> RigOutcome:
    urdf, s, exc, sigma, index, fields = task
    robot, orbit0, ctl0 = _nominal_design(urdf)
    plant = robot.with_parameters(**fields)
    nominal = nominal_loop(plant, robot, s, orbit=orbit0, controller=ctl0)
    nom_reason = "controller_error" if nominal.error else nominal.verdict.reason
    stage, design = "identification", ""
    try:
        record = record_on(plant, exc, s)
        ide, _ = identify_plant(robot, record, s)
        model = CartPendulum.from_parameters(ide.parameters)
        stage = "design"
        orbit, design = redesign(model, s)
        stage = "control"
        loop = closed_loop(plant, model, orbit, tvlqr(model, orbit), s)
    except TripendError as exc_:
        return RigOutcome(sigma, index, False, stage, design, math.nan, nominal.success, nom_reason,
                          str(exc_).splitlines()[0][:200])
    reason = "controller_error" if loop.error else loop.verdict.reason
    return RigOutcome(sigma, index, loop.success, reason, design, loop.end_error, nominal.success, nom_reason,
                      loop.error or loop.verdict.detail)


def study_plants(robot: CartPendulum, sigma: float, plants: int, seed: int = 0) -> list[dict[str, Any]]:
    """The plants of a rig study: ``a, m, J, d`` of every link times ``1 + sigma z`` (robustness draws).

    The draws are the robustness study's (:func:`~tripend_pin.robustness.plant_draws`, plant
    ``k`` the same at every spread); ``l`` and the cart values are kept (measured; the cart
    does not enter with the acceleration input).

    Parameters
    ----------
    robot : CartPendulum
        The nominal robot.
    sigma : float
        Relative spread, ``0 <= sigma <= 0.3``.
    plants : int
        Number of plants (>= 1).
    seed : int
        Root seed (>= 0).

    Returns
    -------
    list of dict
        Keyword arguments of :meth:`CartPendulum.with_parameters`, one per plant.

    Raises
    ------
    ArgumentError
        ``robot`` not a robot.
    ParameterError
        ``sigma`` outside ``[0, 0.3]``, ``plants < 1``, ``seed < 0``.
    """
    check_robot(robot)
    sigma = positive("sigma", sigma, strict=False)
    if sigma > SIGMA_MAX:
        raise ParameterError(f"sigma must be in [0, {SIGMA_MAX}], got {sigma}")
    out = []
    for d in plant_draws(seed, plants, robot.parameters):
        z = {k: (v if k in ("a", "m", "J", "d") else tuple(0.0 for _ in v)) for k, v in d.z.items()}
        out.append(perturbed_parameters(robot.parameters, z, sigma))
    return out


def monte_carlo(robot: CartPendulum | None = None, sigmas: Sequence[float] = (0.02, 0.05, 0.10),
                plants: int | Sequence[int] = 100, settings: RigSettings | None = None, *, seed: int = 0,
                exc: Excitation | None = None, executor: Executor | None = None, max_workers: int | None = None,
                progress: bool = True) -> RigStudy:
    """The pipeline and the nominal controller on seeded plants per spread (:func:`study_plants`).

    Parameters
    ----------
    robot : CartPendulum, optional
        The nominal robot (default :meth:`CartPendulum.default`).
    sigmas : sequence of float
        Relative spreads of ``a, m, J, d``.
    plants : int or sequence of int
        Plants per spread: one number for all, or one per spread.
    settings : RigSettings, optional
        Pipeline settings (default :class:`RigSettings` ``()``).
    seed : int
        Root seed of the plants.
    exc : Excitation, optional
        The excitation (default designed on ``robot`` here, once).
    executor : concurrent.futures.Executor, optional
        Where the plants run (default a process pool of ``max_workers``, one per core).
    max_workers : int, optional
        Workers of the default pool.
    progress : bool
        tqdm progress bar.

    Returns
    -------
    RigStudy

    Raises
    ------
    ArgumentError
        ``robot`` not a robot, ``settings`` not a RigSettings, ``plants`` of another length
        than ``sigmas``.
    ParameterError
        A spread outside ``[0, 0.3]``, a plant count < 1, ``seed`` < 0.
    """
    robot = CartPendulum.default() if robot is None else check_robot(robot)
    s = RigSettings() if settings is None else settings
    if not isinstance(s, RigSettings):
        raise ArgumentError(f"settings must be a RigSettings, got {type(s).__name__}")
    sig = [positive("sigmas", v, strict=False) for v in sigmas]
    counts = [plants] * len(sig) if isinstance(plants, (int, np.integer)) else list(plants)
    if len(counts) != len(sig):
        raise ArgumentError(f"plants must be one count or one per spread ({len(sig)}), got {plants!r}")
    tasks_fields = [(v, k, f) for v, c in zip(sig, counts) for k, f in enumerate(study_plants(robot, v, c, seed))]
    if exc is None:
        exc = excitation(robot, s.duration, s.excitation)
    tasks = [(robot.urdf, s, exc, v, k, f) for v, k, f in tasks_fields]
    own = executor is None
    pool = ProcessPoolExecutor(max_workers=max_workers or os.cpu_count() or 1) if executor is None else executor
    out: list[RigOutcome] = []
    try:
        futures = [pool.submit(_evaluate, t) for t in tasks]
        with tqdm(total=len(tasks), desc="rig study", disable=not progress, leave=False) as bar:
            for fut in as_completed(futures):
                out.append(fut.result())
                bar.update()
    finally:
        if own:
            pool.shutdown(cancel_futures=True)
    return RigStudy(sorted(out, key=lambda o: (o.sigma, o.index)), int(seed))
