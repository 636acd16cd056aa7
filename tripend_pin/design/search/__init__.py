"""Scans over durations, rates, directions and guesses.

The engine, ranking and exactness, the automatic design, spare-term and transition scans,
reversal and the cache.  The grid search itself is in :mod:`~tripend_pin.design.search.engine`
and :mod:`~tripend_pin.design.search.candidates`; their names are re-exported here, where they
were first published.
"""

from .candidates import (
    CHECK,
    EXTENDED_CHECK,
    KINDS,
    SEARCH_BVP,
    TWO_SIDED_AMPLIFICATION,
    Candidate,
    SearchOutcome,
    assess,
    check_settings,
    exactness,
    orbit_spec,
)
from .engine import cached_candidate, candidate_key, design_candidate, record_candidate, search, stretch_search

__all__ = [
    "search",
    "Candidate",
    "SearchOutcome",
    "KINDS",
    "SEARCH_BVP",
    "orbit_spec",
    "design_candidate",
    "stretch_search",
    "candidate_key",
    "assess",
    "record_candidate",
    "cached_candidate",
    "exactness",
    "TWO_SIDED_AMPLIFICATION",
    "CHECK",
    "EXTENDED_CHECK",
    "check_settings",
]
