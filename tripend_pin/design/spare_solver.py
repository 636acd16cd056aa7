"""Re-exports of the names first published here (``tripend_pin.design.spare_solver``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.solvers.spare_solver`
"""

from .solvers.spare_solver import FreeBoundary, boundary_continuation, effort_rows, free_least_norm, least_effort

__all__ = ["FreeBoundary", "free_least_norm", "least_effort", "effort_rows", "boundary_continuation"]
