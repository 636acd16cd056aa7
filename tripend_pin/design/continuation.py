"""Re-exports of the names first published here (``tripend_pin.design.continuation``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.solvers.continuation`
"""

from .solvers.continuation import continue_path, reversed_mesh, solution_mesh, stretch_design, sweep_durations

__all__ = ["continue_path", "sweep_durations", "stretch_design", "solution_mesh", "reversed_mesh"]
