"""Settings of the rig pipeline (:func:`tripend_pin.rig.commission`): sensors, excitation, identification, design."""

from __future__ import annotations

import dataclasses

from ._validate import as_count, positive
from .design.search.options import AutoOptions
from .errors import ArgumentError, ParameterError
from .identification import ExcitationSettings, IdentificationSettings
from .sensors import RIG_SENSORS, Sensors

__all__ = ["RigSettings"]


@dataclasses.dataclass(frozen=True)
class RigSettings:
    """Settings of :func:`commission` (checked when created).

    Attributes
    ----------
    sensors : Sensors
        The rig's sensors, in the record and in the loop (default :data:`RIG_SENSORS`).
    duration : float
        Excitation length [s] (default 40: with quantised readings a 20 s record leaves
        0.35-0.8 % link-acceleration error, which the orbit does not survive; docs/rig.md).
    excitation : ExcitationSettings or None
        Settings of the excitation design (default :class:`ExcitationSettings` ``()``).
    identification : IdentificationSettings or None
        Scale convention and filters; ``masses=None`` takes the nominal robot's (module
        docstring).  None: :class:`IdentificationSettings` ``()`` (the momentum form).
    anchor_factors : tuple of float
        Factors of the anchor's ``a`` tried in turn while the estimate is physically
        impossible; the first must be 1 (all > 0).
    auto : {"infeasible", "failed", "off"}
        When to fall back to the automatic design: the report's orbit failed or is beyond
        a limit (default), only when it failed (an orbit slightly beyond ``u_max`` is
        flown saturated; its design is then ``"report-infeasible"``), never.
    auto_options : AutoOptions or None
        Its grids; None: a small grid around the report's orbit (period factors 0.9, 1,
        1.15, top-rate factors 0.85, 1; one guess), serial, no cache, no progress bar.
        The full default grid (:class:`AutoOptions` ``()``) takes minutes per plant.
    stretch : tuple of float
        Period factors of the report's orbit tried in turn (same top rate, a fail-fast BVP
        of at most 5000 nodes, ~1 s each) when the report's orbit fails or is beyond a
        limit, before the automatic design; ``()``: none.  The BVP of this orbit is
        sensitive: 2.5 % longer or shorter periods converge, and within the limits, on
        most plants where the report's does not (docs/rig.md).
    ekf_accel_std : tuple of float or None
        ``(cart, links)`` std [m/s^2, rad/s^2] of the process accelerations of the EKF on
        the identified model (:class:`~tripend_pin.estimation.EKF` ``accel_std``); None the
        EKF's default (0.05, 3), tuned for model errors of a few percent.  An identified
        model is good to ~0.1 %: (0.05, 1) halves the estimates' noise and with it the
        feedback's share of the cart acceleration.
    input_weight : float
        Multiple of the TV-LQR's default input weight ``R`` (:func:`~tripend_pin.control.tvlqr.default_weights`)
        on the identified model (> 0); 3 keeps the closed loop's peak cart acceleration
        clear of ``u_max`` on plants whose orbits come close to it.
    periods : int
        Simulated periods of the closed loop (>= 2).
    rate : float
        Control and sample rate [Hz] (> 0).
    angle_tolerance, cart_tolerance : float
        Success thresholds over the last period [rad, m].

    Raises
    ------
    ArgumentError
        ``sensors``, ``excitation``, ``identification`` or ``auto_options`` of the wrong kind,
        an unknown ``auto``.
    ParameterError
        A non-positive number, ``periods < 2``, factors not > 0 or not starting at 1.
    """

    sensors: Sensors = RIG_SENSORS
    duration: float = 40.0
    excitation: ExcitationSettings | None = None
    identification: IdentificationSettings | None = None
    anchor_factors: tuple[float, ...] = (1.0, 0.95, 1.05, 0.9, 1.1, 0.85, 1.15, 0.8, 1.2)
    auto: str = "infeasible"
    auto_options: AutoOptions | None = None
    stretch: tuple[float, ...] = (1.025, 0.975, 1.05, 0.95, 1.0125, 0.9875, 1.075, 0.925)
    ekf_accel_std: tuple[float, float] | None = (0.05, 1.0)
    input_weight: float = 3.0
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
        for name in ("duration", "rate", "angle_tolerance", "cart_tolerance", "input_weight"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        try:
            object.__setattr__(self, "stretch", tuple(positive("stretch", f) for f in self.stretch))
            if self.ekf_accel_std is not None:
                std = tuple(positive("ekf_accel_std", v, strict=False) for v in self.ekf_accel_std)
                if len(std) != 2:
                    raise ParameterError(f"ekf_accel_std must be two numbers (cart, links), got {std}")
                object.__setattr__(self, "ekf_accel_std", std)
        except TypeError as exc:
            raise ArgumentError(f"stretch and ekf_accel_std must be sequences of numbers, got {self.stretch!r:.60}, "
                                f"{self.ekf_accel_std!r:.60}") from exc
        object.__setattr__(self, "periods", as_count("periods", self.periods, 2))
        try:
            factors = tuple(positive("anchor_factors", f) for f in self.anchor_factors)
        except TypeError as exc:
            raise ArgumentError(f"anchor_factors must be a sequence of numbers, got {self.anchor_factors!r:.60}") \
                from exc
        if not factors or factors[0] != 1.0:
            raise ParameterError(f"anchor_factors must start with 1.0, got {factors}")
        object.__setattr__(self, "anchor_factors", factors)
        if self.auto not in ("infeasible", "failed", "off"):
            raise ArgumentError(f"auto must be 'infeasible', 'failed' or 'off', got {self.auto!r:.40}")
