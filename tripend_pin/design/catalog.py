"""Re-exports of the names first published here (``tripend_pin.design.catalog``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.assemblies.catalog`
* :mod:`~tripend_pin.design.problems.defaults`
* :mod:`~tripend_pin.design.problems.maneuvers`
"""

from .assemblies.catalog import MANEUVERS, defuse, entry, periodic_orbit, swing_down, swing_up
from .problems.defaults import DEFAULT_DURATIONS, default_rates, default_turns
from .problems.maneuvers import ManeuverSpec, sweep_from_orbit

__all__ = [
    "periodic_orbit",
    "swing_up",
    "swing_down",
    "entry",
    "defuse",
    "default_rates",
    "default_turns",
    "sweep_from_orbit",
    "ManeuverSpec",
    "MANEUVERS",
    "DEFAULT_DURATIONS",
]
