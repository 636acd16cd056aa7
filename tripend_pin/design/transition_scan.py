"""Re-exports of the names first published here (``tripend_pin.design.transition_scan``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.search.transition_scan`
"""

from .search.transition_scan import TransitionOptions, boundary_error, scan

__all__ = ["TransitionOptions", "scan", "boundary_error"]
