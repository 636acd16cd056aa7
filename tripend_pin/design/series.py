"""Re-exports of the names first published here (``tripend_pin.design.series``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.results.series`
"""

from .results.series import BASES, CartSeries

__all__ = ["CartSeries", "BASES"]
