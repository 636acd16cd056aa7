"""Re-exports of the names first published here (``tripend_pin.design.spare_guess``), so old imports keep working.

They now live in:

* :mod:`~tripend_pin.design.problems.spare_guess`
"""

from .problems.spare_guess import fit_series, hermite_guess, path_guess, rotor_guess, rotor_rate

__all__ = ["hermite_guess", "rotor_rate", "rotor_guess", "path_guess", "fit_series"]
