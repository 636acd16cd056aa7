"""Re-exports of the names first published here (``tripend_pin.design.optimal``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.solvers.optimal`
"""

from .solvers.optimal import OBJECTIVES, OptimalOptions, default_spare, effort, optimize

__all__ = ["optimize", "OptimalOptions", "OBJECTIVES", "default_spare", "effort"]
