"""Re-exports of the names first published here (``tripend_pin.design.bvp``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.solvers.bvp`
* :mod:`~tripend_pin.design.solvers.bvp_problem`
* :mod:`~tripend_pin.design.solvers.shooting`
"""

from .solvers.bvp import continuation_step, design, initial_mesh
from .solvers.bvp_problem import BVPOptions, BVPProblem
from .solvers.shooting import (
    dense_reference,
    segment_path,
    shooting_newton,
    shooting_nodes,
    shooting_residual,
    two_sided_reference,
)

__all__ = [
    "design",
    "BVPOptions",
    "continuation_step",
    "BVPProblem",
    "initial_mesh",
    "shooting_nodes",
    "shooting_residual",
    "shooting_newton",
    "two_sided_reference",
    "segment_path",
    "dense_reference",
]
