"""Re-exports of the names first published here (``tripend_pin.design.spare``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.problems.spare`
"""

from .problems.spare import (
    SPARE_KINDS,
    SpareSettings,
    into_limits,
    limit_rows,
    shooting_segment,
    spare_design,
    spare_durations,
)

__all__ = [
    "SpareSettings",
    "spare_design",
    "into_limits",
    "limit_rows",
    "shooting_segment",
    "spare_durations",
    "SPARE_KINDS",
]
