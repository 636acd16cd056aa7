"""Re-exports of the names first published here (``tripend_pin.design.sequence``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.assemblies.sequence`
* :mod:`~tripend_pin.design.results.sequence`
"""

from .assemblies.sequence import PhaseSearch, auto_phases, full_sequence
from .results.sequence import ManeuverSequence, Phase

__all__ = ["Phase", "ManeuverSequence", "full_sequence", "auto_phases", "PhaseSearch"]
