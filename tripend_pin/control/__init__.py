"""Feedback controllers (TV-LQR, balancing LQR, cascaded EIC).

Every controller follows one protocol: ``force(t, x)`` returns the cart force
[N] for the state ``x`` (shape (nx,), report order) at time ``t``, and, where
the law is designed in cart acceleration, ``acceleration(t, x)`` returns the
commanded cart acceleration [m/s^2].
"""

from .balance import BalancingLQR, LQRSolution, equilibrium_state, lqr
from .ceic import CEIC, DEFAULT_GAINS, CEICGains, default_reference, tune_gains
from .tvlqr import TVLQR, default_weights, equilibrium_of, reference_weights, tvlqr

__all__ = ["TVLQR", "BalancingLQR", "LQRSolution", "default_weights", "lqr", "reference_weights", "tvlqr",
           "equilibrium_state", "equilibrium_of",
           "CEIC", "CEICGains", "DEFAULT_GAINS", "default_reference", "tune_gains"]
