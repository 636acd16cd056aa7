"""Re-exports of the names first published here (``tripend_pin.design.transition_table``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.assemblies.transition_table`
"""

from .assemblies.transition_table import TransitionRow, TransitionTable, hold, tour, tour_order, transitions

__all__ = ["transitions", "TransitionRow", "TransitionTable", "hold", "tour", "tour_order"]
