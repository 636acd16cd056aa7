"""Re-exports of the names first published here (``tripend_pin.design.maneuver``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.results.maneuver`
"""

from .results.maneuver import Feasibility, Maneuver, Verification

__all__ = ["Maneuver", "Feasibility", "Verification"]
