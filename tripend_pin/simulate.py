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

Sensors and estimator
---------------------
With ``sensors`` (a :class:`~tripend_pin.sensors.Sensors`) and ``estimator``
(the protocol of :mod:`tripend_pin.estimation`: ``reset(x0)``, ``update(y, u)``)
the controller gets no state: at every sample the sensors read the true state
(quantised, with their own noise generator and delay line,
:meth:`~tripend_pin.sensors.Sensors.channel`) and the estimator turns the reading
``y = [x_c, phi_1..phi_n]`` and the command held over the previous sample (a cart
acceleration with ``input="acceleration"``, a force with ``input="force"``; an
estimator with an ``input`` attribute must agree) into the state given to the
controller.  The estimator starts from the true initial state
(``estimator.reset(x0)`` at ``t0``; its first update is at the second sample).
The estimates are recorded (``SimulationResult.x_hat``).  Both or neither must
be given; they need a sampled controller (``rate`` not None), an estimator with
a ``dt`` attribute must have ``dt = 1 / rate``, and ``measurement_noise`` must
be 0 (the sensors have their own noise).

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
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._validate import as_array, as_scalar, as_vector, positive
from .errors import ArgumentError, ParameterError
from .model import CartPendulum, check_robot
from .sensors import Sensors
from .simulate_step import RunPlan, Samples, compiled_plant, step_loop
from .simulation_result import TERMINAL_EVENTS, SimulationEvent, SimulationResult
from .state import wrap_angle_error

__all__ = ["simulate", "SimulationResult", "SimulationEvent", "IntegrationSettings", "TERMINAL_EVENTS",
           "MAX_SAMPLES"]

#: Largest number of hold intervals a run may have (memory guard: the result keeps every sample).
MAX_SAMPLES = 20_000_000


@dataclasses.dataclass(frozen=True)
class IntegrationSettings:
    """Rarely changed settings of :func:`simulate`: start time, RK4 step, runaway guard.

    Parameters
    ----------
    t0 : float
        Initial simulation time [s].
    max_step : float
        Largest RK4 step [s] (> 0).
    runaway_speed : float
        Any velocity component above this [m/s, rad/s] stops the run (> 0).

    Raises
    ------
    ParameterError
        ``max_step`` or ``runaway_speed`` not > 0.
    ShapeError, NonFiniteError
        A value that is not a finite real number.
    """

    t0: float = 0.0
    max_step: float = 1e-3
    runaway_speed: float = 100.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "t0", as_scalar("t0", self.t0))
        object.__setattr__(self, "max_step", positive("max_step", self.max_step))
        object.__setattr__(self, "runaway_speed", positive("runaway_speed", self.runaway_speed))


_DEFAULT_INTEGRATION = IntegrationSettings()


def _noise_std(name: str, value: Any, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    arr = as_vector(name, arr, n)
    if np.any(arr < 0):
        raise ParameterError(f"{name} must be >= 0, got {arr}")
    return arr


def _impulses(impulses: Sequence[Any], nq: int, t0: float, t_end: float) -> list[tuple[float, np.ndarray]]:
    out = []
    for k, item in enumerate(impulses):
        try:
            time, p = item
        except (TypeError, ValueError) as exc:
            raise ArgumentError(f"impulses[{k}] must be a (time, impulse vector) pair, got {item!r:.80}") from exc
        time = as_scalar(f"impulses[{k}] time", time)
        p = as_vector(f"impulses[{k}] impulse", p, nq)
        if t0 <= time <= t_end:
            out.append((time, p))
    return sorted(out, key=lambda item: item[0])


# ---------------------------------------------------------------------------- simulator
def simulate(plant: CartPendulum, controller: Any, x0: Sequence[float] | np.ndarray, duration: float, *,
             rate: float | None = 1000.0, input: str = "force", limits: bool = True,
             process_noise: float | Sequence[float] = 0.0, measurement_noise: float | Sequence[float] = 0.0,
             seed: int | None = None, impulses: Sequence[tuple[float, Sequence[float] | np.ndarray]] = (),
             integration: IntegrationSettings | None = None, sensors: Sensors | None = None,
             estimator: Any = None) -> SimulationResult:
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
    integration : IntegrationSettings or None
        Start time ``t0``, RK4 step ``max_step``, ``runaway_speed``; default
        ``IntegrationSettings()`` (0 s, 1 ms, 100).
    sensors : Sensors or None
        Close the loop through these sensors (with ``estimator``; module docstring).
    estimator : object or None
        ``reset(x0)`` and ``update(y, u)`` (:mod:`tripend_pin.estimation`), e.g.
        :class:`~tripend_pin.estimation.EKF` on the controller's model.

    Returns
    -------
    SimulationResult
        Samples ``N = number of hold intervals completed + 1``.

    Raises
    ------
    ArgumentError
        ``plant`` is not a robot, an unknown ``input``, a controller without the
        needed method, an invalid seed, more than :data:`MAX_SAMPLES` hold intervals;
        ``sensors`` without ``estimator`` or the reverse, an estimator without
        ``reset``/``update``, of another ``input`` or ``dt``, sensing with ``rate=None``
        or with ``measurement_noise``; ``integration`` not an IntegrationSettings.
    ParameterError
        ``duration`` or ``rate`` not > 0, a negative noise level.
    ShapeError
        ``sensors`` with counts or noise of another length than the plant's.
    ShapeError, NonFiniteError
        ``x0`` or an impulse of the wrong shape or not finite.
    ArgumentError
        At run time: the controller returned something other than a real number.

    Notes
    -----
    Three steps, as :func:`scipy.integrate.solve_bvp` splits its work: :func:`_prepare`
    validates the settings, :func:`~tripend_pin.simulate_step.step_loop` samples and
    integrates (on the compiled plant step where the native engine serves the plant and the
    controller is sampled, else on the plant's :class:`~tripend_pin.kernels.Kernels` in
    relative coordinates: RK4 commutes with the constant map between them, so both take the
    same steps up to round-off) and :func:`_assemble` builds the result.
    """
    if integration is None:
        integration = _DEFAULT_INTEGRATION
    elif not isinstance(integration, IntegrationSettings):
        raise ArgumentError(f"integration must be an IntegrationSettings or None, got {type(integration).__name__}")
    run = _prepare(plant, controller, x0, duration, rate=rate, input=input, limits=limits,
                   process_noise=process_noise, measurement_noise=measurement_noise, seed=seed, impulses=impulses,
                   t0=integration.t0, max_step=integration.max_step, runaway_speed=integration.runaway_speed)
    if sensors is not None or estimator is not None:
        run = _sensing(plant, run, sensors, estimator, rate)
    samples = step_loop(plant.kernels(), run, compiled_plant(plant, run))
    return _assemble(samples, controller, run, plant.n_links)


def _prepare(plant: CartPendulum, controller: Any, x0: Any, duration: Any, *, rate: Any, input: Any, limits: bool,
             process_noise: Any, measurement_noise: Any, seed: Any, impulses: Any, t0: Any, max_step: Any,
             runaway_speed: Any) -> RunPlan:
    """Validate the arguments of :func:`simulate` (the checked entry; the loop checks nothing)."""
    check_robot(plant, "plant")
    if input not in ("force", "acceleration"):
        raise ArgumentError(f"input must be 'force' or 'acceleration', got {input!r}")
    method = getattr(controller, input, None)
    if not callable(method):
        raise ArgumentError(f"controller {type(controller).__name__} has no {input}(t, x) method "
                            f"needed for input={input!r}")
    nq, nx = plant.nq, plant.nx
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
        raise ArgumentError(f"duration = {duration:.6g} s at a hold interval of {h_hold:.3g} s needs {n_int} samples "
                            f"(more than MAX_SAMPLES = {MAX_SAMPLES}); shorten the run or lower the rate")
    if seed is not None and not isinstance(seed, np.random.SeedSequence):
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ArgumentError(f"seed must be None or a non-negative integer, got {seed!r:.80}")
    t_end = t0 + duration
    prm = plant.parameters
    return RunPlan(method=method, input=input, x0=x, t0=t0, t_end=t_end, h_hold=h_hold, sub=sub, n_int=n_int,
                continuous=rate is None, w_std=_noise_std("process_noise", process_noise, nq),
                v_std=_noise_std("measurement_noise", measurement_noise, nx), seed=seed,
                kicks=_impulses(impulses, nq, t0, t_end),
                lim=(prm.f_max if input == "force" else prm.u_max) if limits else math.inf,
                x_max=prm.x_max if limits else math.inf, v_max=prm.v_max if limits else math.inf,
                runaway_speed=runaway_speed)


def _sensing(plant: CartPendulum, run: RunPlan, sensors: Any, estimator: Any, rate: Any) -> RunPlan:
    """Validate ``sensors`` and ``estimator`` and add them to the run."""
    if sensors is None or estimator is None:
        missing = "estimator" if estimator is None else "sensors"
        raise ArgumentError(f"sensors and estimator go together: {missing} is missing (the controller needs a "
                            "state estimate built from the sensor readings)")
    if not isinstance(sensors, Sensors):
        raise ArgumentError(f"sensors must be a Sensors, got {type(sensors).__name__}")
    for name in ("reset", "update"):
        if not callable(getattr(estimator, name, None)):
            raise ArgumentError(f"estimator {type(estimator).__name__} has no {name}() method "
                                "(the protocol is reset(x0) and update(y, u))")
    if rate is None:
        raise ArgumentError("sensors and an estimator need a sampled controller (rate not None)")
    if np.any(run.v_std > 0):
        raise ArgumentError("measurement_noise must be 0 with sensors (give Sensors(noise=...))")
    est_input = getattr(estimator, "input", None)
    if est_input is not None and est_input != run.input:
        raise ArgumentError(f"estimator.input = {est_input!r} but the simulation's input is {run.input!r}: "
                            "the estimator is given the held command of that input")
    dt = getattr(estimator, "dt", None)
    if dt is not None and abs(float(dt) - run.h_hold) > 1e-9 * run.h_hold:
        raise ArgumentError(f"estimator.dt = {float(dt):.6g} s differs from the control period 1 / rate = "
                            f"{run.h_hold:.6g} s")
    return dataclasses.replace(run, channel=sensors.channel(plant), estimator=estimator)


def _assemble(samples: Samples, controller: Any, run: RunPlan, n_links: int) -> SimulationResult:
    """The :class:`SimulationResult` of a run, with the controller's reference and the wrapped errors."""
    T_arr = np.asarray(samples.t)
    X = np.asarray(samples.x)
    R = np.full_like(X, np.nan)
    E = np.full_like(X, np.nan)
    refs_fn = getattr(controller, "reference_states", None)
    ref_fn = getattr(controller, "reference_state", None)
    if callable(refs_fn):
        R = as_array("controller.reference_states(t)", refs_fn(T_arr), X.shape)
        E = wrap_angle_error(X - R, n_links)
    elif callable(ref_fn):
        R = np.array([as_vector("controller.reference_state(t)", ref_fn(ti), X.shape[1]) for ti in T_arr])
        E = wrap_angle_error(X - R, n_links)
    X_hat = None
    if run.estimator is not None and len(samples.x_hat) == len(samples.t):
        X_hat = np.asarray(samples.x_hat, float)
        if X_hat.shape != X.shape:
            raise ArgumentError(f"estimator returned states of shape {X_hat.shape[1:]}, expected ({X.shape[1]},)")
    stop = samples.stop
    if stop is None:
        message = f"reached t = {T_arr[-1]:.6g} s"
    else:
        message = f"stopped at t = {stop.time:.6g} s: {stop.kind} ({stop.detail})"
    return SimulationResult(t=T_arr, x=X, u=np.asarray(samples.u, float), force=np.asarray(samples.force, float),
                            saturated=np.asarray(samples.saturated, bool), reference=R, error=E,
                            events=samples.events, success=stop is None, message=message, input=run.input,
                            n_links=n_links, x_hat=X_hat)
