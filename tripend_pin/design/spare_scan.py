"""Re-exports of the names first published here (``tripend_pin.design.spare_scan``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.search.spare_scan`
"""

from .search.spare_scan import SpareOutcome, spare_find, spare_search

__all__ = ["SpareOutcome", "spare_search", "spare_find"]
