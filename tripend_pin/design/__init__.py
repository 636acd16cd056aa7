"""Manoeuvre design (report section 2): cart series, the BVP, manoeuvres, sequences, search.

Modules, bottom up:

* :mod:`~tripend_pin.design.series`: the cart-acceleration series ``u(t, p)``;
* :mod:`~tripend_pin.design.maneuver`: :class:`Maneuver`, a designed manoeuvre;
* :mod:`~tripend_pin.design.bvp`: :func:`design`, the boundary value problem;
* :mod:`~tripend_pin.design.catalog`: the report's manoeuvres and the registry :data:`MANEUVERS`;
* :mod:`~tripend_pin.design.sequence`: :class:`ManeuverSequence` and :func:`full_sequence`;
* :mod:`~tripend_pin.design.cache`: the disk cache of designs;
* :mod:`~tripend_pin.design.search`: the parallel search over durations, rates, directions and guesses;
* :mod:`~tripend_pin.design.auto`: "auto" arguments: the best feasible design of a search (:data:`AUTO`);
* :mod:`~tripend_pin.design.homotopy`: a design carried to another robot along a parameter path;
* :mod:`~tripend_pin.design.transitions`: :func:`transition` between any two equilibria (issue 14);
* :mod:`~tripend_pin.design.transition_table`: all of them (``transitions``), :func:`hold`, :func:`tour`.
"""

from .auto import AUTO, AutoOptions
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
from .homotopy import HomotopyOptions, continue_design
from .maneuver import Maneuver
from .optimal import OBJECTIVES, OptimalOptions, optimize
from .sequence import ManeuverSequence, Phase, full_sequence
from .series import CartSeries
from .transition_table import TransitionTable, hold, tour
from .transitions import TransitionOptions, equilibria, transition

__all__ = ["design", "BVPOptions", "Maneuver", "CartSeries", "periodic_orbit", "swing_up", "swing_down", "entry",
           "defuse", "default_rates", "default_turns", "ManeuverSequence", "Phase", "full_sequence", "MANEUVERS",
           "ManeuverSpec", "DEFAULT_DURATIONS", "optimize", "OptimalOptions", "OBJECTIVES", "transition",
           "TransitionOptions", "TransitionTable", "equilibria", "hold", "tour", "AUTO", "AutoOptions",
           "HomotopyOptions", "continue_design"]
