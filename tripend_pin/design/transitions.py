"""Re-exports of the names first published here (``tripend_pin.design.transitions``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.search.transitions`
"""

from .search.transitions import (
    boundary_angles,
    check_directions,
    check_equilibrium,
    direction_candidates,
    equilibria,
    mirror_symmetric,
    transition,
    transition_names,
)

__all__ = [
    "transition",
    "equilibria",
    "transition_names",
    "boundary_angles",
    "direction_candidates",
    "mirror_symmetric",
    "check_equilibrium",
    "check_directions",
]
