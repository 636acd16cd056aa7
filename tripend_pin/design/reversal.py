"""Re-exports of the names first published here (``tripend_pin.design.reversal``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.search.reversal`
"""

from .search.reversal import REVERSED, reversed_design, reversed_spare

__all__ = ["REVERSED", "reversed_design", "reversed_spare"]
