"""What a robustness study does: its settings, the plants it draws and its success test of an orbit.

See :mod:`tripend_pin.robustness` (which re-exports every name here) for the study itself.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ._validate import as_count, as_scalar, positive
from .errors import ArgumentError, ParameterError
from .model import CartPendulum, check_robot
from .parameters import Parameters

__all__ = ["StudySettings", "CONTROLLERS", "SENSING", "PERTURBED", "SIGMA_MAX", "DEFAULT_TOLERANCES", "PlantDraw",
           "plant_draws", "perturbed_parameters", "OrbitVerdict", "orbit_verdict"]

CONTROLLERS = ("tvlqr", "ceic")
SENSING = ("state", "ekf")
PERTURBED = ("l", "a", "m", "J", "d", "m0", "d0")
_LINK_FIELDS = ("l", "a", "m", "J", "d")
_Z_CLIP = 3.0
#: Largest relative spread (``1 - 3 sigma`` must stay > 0).
SIGMA_MAX = 0.3
#: Default success thresholds ``(angle [rad], cart [m])`` per controller.
DEFAULT_TOLERANCES = {"tvlqr": (0.2, 0.25), "ceic": (0.5, 0.15)}


# ---------------------------------------------------------------------------- plants
@dataclasses.dataclass(frozen=True)
class PlantDraw:
    """The random draws of one plant of a study (see :func:`plant_draws`).

    Attributes
    ----------
    z : dict of str to tuple of float
        Standard-normal draws (truncated to ``[-3, 3]``) per field of :data:`PERTURBED`
        (``n_links`` values for a link field, 1 for ``m0``, ``d0``).
    sim_seed : int
        Seed of the simulation's noise.
    impulse_u : float
        Uniform draw in ``[0, 1)`` placing the impulse in its window.
    impulse_sign : float
        Sign of the impulse, +-1.
    """

    z: dict[str, tuple[float, ...]]
    sim_seed: int
    impulse_u: float
    impulse_sign: float


def plant_draws(seed: int, plants: int, params: Parameters) -> list[PlantDraw]:
    """The draws of plants ``0 .. plants - 1`` of a study with root ``seed`` (module docstring, "Seeds").

    ``np.random.SeedSequence(seed).spawn(plants)`` gives plant ``k`` its own generator,
    which draws, in this order, the ``z`` of every field of :data:`PERTURBED`, the
    simulation seed, the impulse time and sign.  Plant ``k`` is the same for every
    ``plants >= k + 1``.

    Parameters
    ----------
    seed : int
        Root seed (>= 0).
    plants : int
        Number of plants (>= 1).
    params : Parameters
        Nominal parameters (their number of links sizes the draws).

    Returns
    -------
    list of PlantDraw
        One per plant; :func:`perturbed_parameters` turns ``z`` into a plant at a spread.

    Raises
    ------
    ParameterError
        ``seed`` < 0 or ``plants`` < 1, or not integers.
    """
    children = np.random.SeedSequence(as_count("seed", seed, 0)).spawn(as_count("plants", plants, 1))
    n = params.n_links
    out = []
    for child in children:
        rng = np.random.default_rng(child)
        z = {}
        for key in PERTURBED:
            size = n if key in _LINK_FIELDS else 1
            z[key] = tuple(float(v) for v in np.clip(rng.standard_normal(size), -_Z_CLIP, _Z_CLIP))
        sim_seed = int(rng.integers(0, 2**63 - 1))
        out.append(PlantDraw(z, sim_seed, float(rng.uniform()), float(rng.choice((-1.0, 1.0)))))
    return out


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
        if not sig or any(not 0.0 <= s <= SIGMA_MAX for s in sig) or len(set(sig)) != len(sig):
            raise ParameterError(f"sigmas must be distinct values in [0, {SIGMA_MAX}], got {sig}")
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
        from .design.assemblies.catalog import MANEUVERS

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
        a_def, c_def = DEFAULT_TOLERANCES[self.controller]
        return dataclasses.replace(self, impulse_axis=axis, impulse_window=(w0, w1),
                                   angle_tolerance=a_def if self.angle_tolerance is None else self.angle_tolerance,
                                   cart_tolerance=c_def if self.cart_tolerance is None else self.cart_tolerance)


# ---------------------------------------------------------------------------- success of an orbit run
@dataclasses.dataclass(frozen=True)
class OrbitVerdict:
    """The study's judgement of one closed-loop run along a periodic orbit (:func:`orbit_verdict`).

    Attributes
    ----------
    success : bool
        ``reason == "ok"``.
    reason : str
        ``"ok"``, the terminal event's kind (``"track_end"``, ``"runaway"``, ``"nonfinite"``),
        ``"lost_turn"``, ``"angle"`` or ``"cart"``.
    detail : str
        Human-readable detail ("" when ok).
    turns : int
        Periods completed without the top link slipping a turn.
    angle_error : float
        Largest wrapped link-angle error over the last simulated period [rad].
    cart_error : float
        Largest cart error over the last simulated period [m].
    """

    success: bool
    reason: str
    detail: str
    turns: int
    angle_error: float
    cart_error: float


def orbit_verdict(result: Any, period: float, periods: int, rate: float, angle_tolerance: float,
                  cart_tolerance: float) -> OrbitVerdict:
    """Did a run keep a periodic orbit?  The test of ``controller="tvlqr"`` (module docstring of the study).

    The run must reach ``periods * period`` with no terminal event; at the end of every
    period the top link must be within pi of its reference *without* wrapping (no slipped
    turn); over the last simulated period the largest wrapped link-angle error must be below
    ``angle_tolerance`` and the cart error below ``cart_tolerance``.

    Parameters
    ----------
    result : SimulationResult
        The run (from the orbit start, with the orbit as reference).
    period : float
        The orbit's period [s].
    periods : int
        Periods the run was meant to last.
    rate : float
        Sample rate of the run [Hz].
    angle_tolerance, cart_tolerance : float
        Thresholds [rad, m].

    Returns
    -------
    OrbitVerdict

    Raises
    ------
    ArgumentError
        ``result`` without a reference (not a tracking run).
    """
    if not getattr(result, "has_reference", False):
        raise ArgumentError("orbit_verdict needs a run with a reference (a controller with reference_state)")
    n = result.n_links
    stop = next((e for e in result.events if e.terminal), None)
    reason, detail = ("ok", "") if stop is None else (stop.kind, result.message)
    turns = 0
    for k in range(1, periods + 1):
        i = int(round(k * period * rate))
        if i >= result.t.size or abs(result.x[i, n] - result.reference[i, n]) >= math.pi:
            break
        turns += 1
    t_end = float(result.t[-1])
    window = result.t >= max(0.0, t_end - period) - 1e-9  # the last (simulated) period
    angle = float(np.max(np.abs(result.error[window, 1:1 + n])))
    cart = float(np.max(np.abs(result.error[window, 0])))
    if reason == "ok" and turns < periods:
        reason, detail = "lost_turn", f"top link slipped a turn after {turns} periods"
    if reason == "ok" and not angle < angle_tolerance:
        reason, detail = "angle", f"angle error {angle:.3g} rad >= {angle_tolerance:g} rad"
    if reason == "ok" and not cart < cart_tolerance:
        reason, detail = "cart", f"cart error {cart:.3g} m >= {cart_tolerance:g} m"
    return OrbitVerdict(reason == "ok", reason, detail, turns, angle, cart)
