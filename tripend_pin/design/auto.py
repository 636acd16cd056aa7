"""Re-exports of the names first published here (``tripend_pin.design.auto``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.problems.defaults`
* :mod:`~tripend_pin.design.search.auto`
* :mod:`~tripend_pin.design.search.candidates`
* :mod:`~tripend_pin.design.search.options`
"""

from .problems.defaults import time_scale
from .search.auto import find
from .search.candidates import AutoResult, find_error
from .search.options import AUTO, AutoOptions, direction_grid, duration_grid, is_auto, rate_grid

__all__ = [
    "AUTO",
    "AutoOptions",
    "is_auto",
    "time_scale",
    "duration_grid",
    "rate_grid",
    "direction_grid",
    "find",
    "AutoResult",
    "find_error",
]
