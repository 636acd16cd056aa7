"""Re-exports of the names first published here (``tripend_pin.design.cache``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.search.cache`
"""

from .search.cache import CACHE_VERSION, cache_dir, cache_key, read_design, read_entry, write_entry

__all__ = ["CACHE_VERSION", "cache_dir", "cache_key", "read_entry", "write_entry", "read_design"]
