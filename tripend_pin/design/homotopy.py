"""Re-exports of the names first published here (``tripend_pin.design.homotopy``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.solvers.homotopy`
"""

from .solvers.homotopy import HomotopyOptions, continue_design, parameter_path

__all__ = ["HomotopyOptions", "continue_design", "parameter_path"]
