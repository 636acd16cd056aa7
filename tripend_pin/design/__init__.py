"""Manoeuvre design (report section 2): cart series, the BVP, manoeuvres, sequences, search.

Modules, bottom up:

* :mod:`~tripend_pin.design.series`: the cart-acceleration series ``u(t, p)``;
* :mod:`~tripend_pin.design.maneuver`: :class:`Maneuver`, a designed manoeuvre;
* :mod:`~tripend_pin.design.bvp`: :func:`design`, the boundary value problem;
* :mod:`~tripend_pin.design.catalog`: the report's manoeuvres and the registry :data:`MANEUVERS`;
* :mod:`~tripend_pin.design.sequence`: :class:`ManeuverSequence` and :func:`full_sequence`;
* :mod:`~tripend_pin.design.search`: the parallel search over durations and initial guesses.
"""

from .bvp import BVPOptions, design
from .catalog import (
    DEFAULT_DURATIONS,
    MANEUVERS,
    ManeuverSpec,
    default_rates,
    default_turns,
    defuse,
    entry,
    periodic_orbit,
    swing_down,
    swing_up,
)
from .maneuver import Maneuver
from .optimal import OBJECTIVES, OptimalOptions, optimize
from .sequence import ManeuverSequence, Phase, full_sequence
from .series import CartSeries

__all__ = ["design", "BVPOptions", "Maneuver", "CartSeries", "periodic_orbit", "swing_up", "swing_down", "entry",
           "defuse", "default_rates", "default_turns", "ManeuverSequence", "Phase", "full_sequence", "MANEUVERS",
           "ManeuverSpec", "DEFAULT_DURATIONS", "optimize", "OptimalOptions", "OBJECTIVES"]
