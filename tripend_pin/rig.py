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
   and the first consistent set is kept (``RigResult.anchor_com``); when none is and the
   masses are the nominal guesses, the consistent masses nearest to them
   (:func:`identify_plant`).
3. **Redesign** the report's periodic orbit (period 1.096 s, top rate 1.89 rad/s) on the
   identified model (:meth:`CartPendulum.from_parameters`); if it does not converge or is
   beyond a limit, the same orbit with the period stretched by a few percent
   (``settings.stretch``, ~1 s per try), then the automatic design
   ``periodic_orbit(identified, "auto", "auto")`` (``settings.auto``).
4. **Stabilise**: the periodic TV-LQR (:func:`controller_for`: default weights, the input
   weight times ``settings.input_weight``) on the identified model, and the closed loop on
   the plant from the orbit start for ``periods`` periods, through the same sensors and an
   :class:`~tripend_pin.estimation.EKF` on the identified model (process noise
   ``settings.ekf_accel_std``, matched to the identified model's accuracy).

Success is the robustness study's test of an orbit
(:func:`~tripend_pin.robustness.orbit_verdict`: every period completed without a slipped
turn, no terminal event, over the last period angle error < 0.2 rad and cart error
< 0.25 m).  :func:`nominal_loop` is the comparison: the same closed loop with the orbit,
TV-LQR and EKF of the nominal robot.  :func:`tripend_pin.rig_study.monte_carlo` runs both on seeded plants
through any :class:`concurrent.futures.Executor`.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from .control.tvlqr import TVLQR, default_weights, tvlqr
from .design.assemblies.catalog import periodic_orbit
from .design.problems.defaults import DEFAULT_DURATIONS, default_rates
from .design.results.maneuver import Maneuver
from .design.search.options import AutoOptions
from .design.solvers.bvp_problem import BVPOptions
from .errors import ArgumentError, DesignError, IdentificationError
from .estimation import EKF
from .identification import (
    Excitation,
    Identification,
    IdentificationSettings,
    Record,
    base_fit,
    excitation,
)
from .model import CartPendulum, check_robot
from .rig_settings import RigSettings
from .robustness import (
    GuardedController,
    GuardedEstimator,
    OrbitVerdict,
    orbit_verdict,
)
from .simulate import SimulationResult, simulate

__all__ = ["RigSettings", "RigResult", "LoopResult", "commission", "nominal_loop", "closed_loop",
           "record_on", "identify_plant", "redesign", "controller_for"]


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
        ``"report"`` (period and rate of the report), ``"report-infeasible"`` or ``"auto"``.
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
                                   "a": list(p.a), "J": list(p.J), "d": list(p.d), "m": list(p.m), "c": list(p.c)}}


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
    check_robot(plant, "plant")
    s = RigSettings() if settings is None else settings
    if not isinstance(exc, Excitation):
        raise ArgumentError(f"exc must be an Excitation, got {type(exc).__name__}")
    res = simulate(plant, exc, plant.hanging_state(), exc.duration, rate=s.rate, input="acceleration")
    if not res.success:
        raise IdentificationError(f"the excitation failed on the plant: {res.message}")
    channel = s.sensors.channel(plant)
    y = channel.read_many(res.x)
    return Record(t=res.t.copy(), u=res.u.copy(), y=y)


def _identification(s: RigSettings) -> IdentificationSettings:
    """``s.identification``, its default (the momentum form) when None."""
    return IdentificationSettings() if s.identification is None else s.identification


def identify_plant(robot: CartPendulum, record: Record,
                   settings: RigSettings | None = None) -> tuple[Identification, float]:
    """Identify the plant from a record; rescale the anchor, then move the masses, while the estimate is impossible.

    One least-squares fit (:func:`~tripend_pin.identification.base_fit`), then the convention:
    the given (or nominal) masses with the anchor's ``a`` times each of ``anchor_factors`` in
    turn (this moves only the unobservable overall scale) until no ``a`` or ``J`` constraint of
    the consistent least squares is active; when none does and the masses are not given
    (``settings.identification.masses`` None: they are guesses), the consistent masses and
    anchor nearest to the nominal ones
    (:meth:`~tripend_pin.identification.BaseFit.nearest_consistent`).  Neither changes the
    identified link accelerations.  Weighed masses are kept: the consistent least squares of
    the first factor whose consistent set fits the record within its uncertainty.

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
    ParameterError
        A bad identification setting (:meth:`IdentificationSettings.resolve`).
    IdentificationError
        An anchor that fixes no scale, an unusable record, or no consistent convention (the
        message is the first factor's).
    """
    check_robot(robot)
    s = RigSettings() if settings is None else settings
    ids = _identification(s)
    _, k, a0 = ids.resolve(robot)
    fit = base_fit(robot, record.t, record.y, record.u, ids)
    first: IdentificationError | None = None
    constrained: tuple[Identification, float] | None = None
    for f in s.anchor_factors:
        anchor = min(f * a0, robot.parameters.l[k])
        try:
            out = fit.physical(anchor_com=anchor)
        except IdentificationError as exc:
            first = first or exc
            continue
        if not any(c.startswith(("a[", "J[")) for c in out.active):  # the record's own ratios, unbiased
            return out, anchor
        constrained = constrained or (out, anchor)
    if ids.masses is None:
        try:
            out = fit.nearest_consistent()
            return out, out.parameters.a[k]
        except IdentificationError:
            pass
    if constrained is not None:  # weighed masses: the consistent least squares of the first factor that fits
        return constrained
    assert first is not None
    raise IdentificationError(f"{first} (also with the anchor's a scaled by {s.anchor_factors[1:]}"
                              f"{'' if ids.masses is not None else ' and with the masses moved'})") from first


def redesign(model: CartPendulum, settings: RigSettings | None = None) -> tuple[Maneuver, str]:
    """The report's orbit on ``model``; if it fails or is infeasible, a stretched period, then the automatic design.

    Parameters
    ----------
    model : CartPendulum
        The identified robot.
    settings : RigSettings, optional
        ``auto`` (when to fall back), ``stretch`` (the period factors tried first) and
        ``auto_options``.

    Returns
    -------
    (Maneuver, str)
        The orbit and ``"report"``, ``"report-infeasible"`` (``auto="failed"``: an orbit
        beyond a limit flown as it is), ``"stretched x1.025"`` (the factor) or ``"auto"``.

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
        # the report's rates given explicitly: the catalogue's fallback to its automatic search (taken at
        # its bare defaults) would come before the stretched periods, out of turn and at ten times their cost
        orbit = periodic_orbit(model, theta_dot0=default_rates(model.n_links))
        if orbit.feasibility().ok:
            return orbit, "report"
        if s.auto == "failed":
            return orbit, "report-infeasible"
        reason = "is beyond a limit: " + "; ".join(orbit.feasibility().violations)
    except DesignError as exc:
        reason = "failed: " + str(exc).splitlines()[0]
    if s.auto == "off":
        raise DesignError(f"the report's orbit on the identified model {reason} (automatic design off)")
    fast = BVPOptions(max_nodes=5000)
    for f in s.stretch:
        try:
            orbit = periodic_orbit(model, f * DEFAULT_DURATIONS["periodic"], bvp=fast)
        except DesignError:
            continue
        if orbit.feasibility().ok:
            return orbit, f"stretched x{f:g}"
    if s.auto_options is not None and s.auto_options.executor is not None:
        return periodic_orbit(model, "auto", "auto", auto=s.auto_options), "auto"
    with ThreadPoolExecutor(max_workers=1) as pool:  # serial: commission may itself run in a worker
        opts = (AutoOptions(duration_factors=(1.0, 0.9, 1.15), rate_factors=(1.0, 0.85), guesses=(0.01,), rescue=1,
                            executor=pool, progress=False, cache=False) if s.auto_options is None
                else dataclasses.replace(s.auto_options, executor=pool))
        orbit = periodic_orbit(model, "auto", "auto", auto=opts)
    return orbit, "auto"


def controller_for(model: CartPendulum, orbit: Maneuver, settings: RigSettings | None = None) -> TVLQR:
    """The pipeline's periodic TV-LQR on the identified model: default weights, ``R`` times ``input_weight``.

    Parameters
    ----------
    model : CartPendulum
        The identified robot.
    orbit : Maneuver
        Its orbit (:func:`redesign`).
    settings : RigSettings, optional
        ``input_weight``.

    Returns
    -------
    TVLQR

    Raises
    ------
    ArgumentError
        ``model`` not a robot.
    ControlError
        The Riccati iteration failed.
    """
    check_robot(model, "model")
    s = RigSettings() if settings is None else settings
    Q, R = default_weights(model.n_links)
    return tvlqr(model, orbit, Q, R * s.input_weight)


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
        Sensors, rate, periods, tolerances, the EKF's ``ekf_accel_std``.

    Returns
    -------
    LoopResult

    Raises
    ------
    ArgumentError
        ``plant`` or ``model`` not a robot.
    """
    check_robot(plant, "plant")
    check_robot(model)
    s = RigSettings() if settings is None else settings
    guarded = GuardedController(controller)
    est = GuardedEstimator(EKF(model, 1.0 / s.rate, input="acceleration", sensors=s.sensors,
                               accel_std=s.ekf_accel_std))
    res = simulate(plant, guarded, orbit.state(0.0), s.periods * orbit.duration, rate=s.rate, input="acceleration",
                   sensors=s.sensors, estimator=est)
    verdict = orbit_verdict(res, orbit.duration, s.periods, s.rate, s.angle_tolerance, s.cart_tolerance)
    error = est.error or guarded.error
    return LoopResult(res, verdict, error)


def nominal_loop(plant: CartPendulum, robot: CartPendulum, settings: RigSettings | None = None, *,
                 orbit: Maneuver | None = None, controller: Any = None) -> LoopResult:
    """The comparison: the report's orbit, TV-LQR and EKF of the nominal robot (default tunings) on the plant.

    Parameters
    ----------
    plant : CartPendulum
        The simulated rig.
    robot : CartPendulum
        The nominal robot.
    settings : RigSettings, optional
        Sensors, rate, periods, tolerances (the EKF takes its default ``accel_std``, tuned
        for a model a few percent off, whatever ``ekf_accel_std`` says).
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
    check_robot(plant, "plant")
    check_robot(robot)
    orbit = periodic_orbit(robot) if orbit is None else orbit
    controller = tvlqr(robot, orbit) if controller is None else controller
    s = RigSettings() if settings is None else settings
    return closed_loop(plant, robot, orbit, controller, dataclasses.replace(s, ekf_accel_std=None))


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
    ParameterError
        A bad identification setting (checked before the excitation runs).
    IdentificationError
        An anchor that fixes no scale (checked before the excitation runs), the excitation
        failed on the plant, or the record gave no consistent model.
    DesignError
        No orbit on the identified model (report's and automatic).
    ControlError
        The TV-LQR's Riccati iteration failed.
    """
    check_robot(plant, "plant")
    check_robot(robot)
    s = RigSettings() if settings is None else settings
    if not isinstance(s, RigSettings):
        raise ArgumentError(f"settings must be a RigSettings, got {type(s).__name__}")
    if plant.n_links != robot.n_links:
        raise ArgumentError(f"plant has {plant.n_links} links, the robot {robot.n_links}")
    _identification(s).resolve(robot)  # before exciting
    if exc is None:
        exc = excitation(robot, s.duration, s.excitation)
    record = record_on(plant, exc, s)
    ide, anchor = identify_plant(robot, record, s)
    model = CartPendulum.from_parameters(ide.parameters)
    orbit, design = redesign(model, s)
    ctl = controller_for(model, orbit, s)
    loop = closed_loop(plant, model, orbit, ctl, s)
    return RigResult(record, ide, anchor, model, orbit, design, ctl, loop)
