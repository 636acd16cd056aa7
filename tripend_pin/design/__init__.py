"""Manoeuvre design (report section 2): cart series, the BVP, manoeuvres, sequences, search.

One folder per group, bottom up; a module imports only from its own group or a lower one:

* ``results``: :mod:`~.results.series` (the cart series ``u(t, p)``), :mod:`~.results.maneuver`
  (:class:`Maneuver`), :mod:`~.results.sequence` (:class:`ManeuverSequence`);
* ``solvers``: :mod:`~.solvers.bvp_problem` (the BVP and its Jacobians), :mod:`~.solvers.bvp`
  (:func:`design`, collocation), :mod:`~.solvers.shooting` (multiple shooting),
  :mod:`~.solvers.least_norm`, :mod:`~.solvers.spare_solver` (least norm with spare unknowns),
  :mod:`~.solvers.continuation`, :mod:`~.solvers.homotopy`, :mod:`~.solvers.optimal`;
* ``problems``: :mod:`~.problems.defaults`, :mod:`~.problems.maneuvers` (the report's manoeuvres at
  explicit arguments), :mod:`~.problems.spare_guess`, :mod:`~.problems.spare` (spare series terms);
* ``search``: :mod:`~.search.options` (:data:`AUTO`), :mod:`~.search.candidates` (ranking and
  exactness), :mod:`~.search.engine` (the grid search), :mod:`~.search.cache`, :mod:`~.search.auto`
  (the automatic design), :mod:`~.search.spare_scan`, :mod:`~.search.reversal`,
  :mod:`~.search.transition_scan`, :mod:`~.search.transitions` (:func:`transition`);
* ``assemblies``: :mod:`~.assemblies.catalog` (:func:`periodic_orbit`, :func:`swing_up`, ... with
  ``"auto"`` arguments), :mod:`~.assemblies.sequence` (:func:`full_sequence`),
  :mod:`~.assemblies.transition_table` (``transitions``, :func:`hold`, :func:`tour`).

The modules directly in this folder (``catalog``, ``bvp``, ``search``, ...) re-export the names first
published there, so that older imports keep working.  docs/architecture.md draws the layout.
"""

from .assemblies.catalog import MANEUVERS, defuse, entry, periodic_orbit, swing_down, swing_up
from .assemblies.sequence import full_sequence
from .assemblies.transition_table import TransitionTable, hold, tour
from .problems.defaults import DEFAULT_DURATIONS, default_rates, default_turns
from .problems.maneuvers import ManeuverSpec
from .results.maneuver import Maneuver
from .results.sequence import ManeuverSequence, Phase
from .results.series import CartSeries
from .search.options import AUTO, AutoOptions
from .search.transition_scan import TransitionOptions
from .search.transitions import equilibria, transition
from .solvers.bvp import design
from .solvers.bvp_problem import BVPOptions
from .solvers.homotopy import HomotopyOptions, continue_design
from .solvers.optimal import OBJECTIVES, OptimalOptions, optimize

__all__ = ["design", "BVPOptions", "Maneuver", "CartSeries", "periodic_orbit", "swing_up", "swing_down", "entry",
           "defuse", "default_rates", "default_turns", "ManeuverSequence", "Phase", "full_sequence", "MANEUVERS",
           "ManeuverSpec", "DEFAULT_DURATIONS", "optimize", "OptimalOptions", "OBJECTIVES", "transition",
           "TransitionOptions", "TransitionTable", "equilibria", "hold", "tour", "AUTO", "AutoOptions",
           "HomotopyOptions", "continue_design"]
