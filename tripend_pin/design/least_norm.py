"""Re-exports of the names first published here (``tripend_pin.design.least_norm``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.solvers.least_norm`
"""

from .solvers.least_norm import (
    SCHEDULE,
    LeastNormResult,
    amplification,
    damped_step,
    least_norm_shooting,
    least_norm_solve,
    maneuver_amplification,
)

__all__ = [
    "least_norm_shooting",
    "least_norm_solve",
    "LeastNormResult",
    "amplification",
    "maneuver_amplification",
    "damped_step",
    "SCHEDULE",
]
