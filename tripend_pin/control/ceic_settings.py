"""The CEIC's settings: its reference trajectory of the cart and its gains.

:func:`default_reference` is the cart reference :class:`~tripend_pin.control.ceic.CEIC` follows
by default; :class:`CEICGains` are the cascade's gains, :data:`DEFAULT_GAINS` the ones shipped
for the bundled robot.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import overload

import numpy as np

from ..errors import NonFiniteError, ShapeError
from ..model import CartPendulum

__all__ = ["CEICGains", "DEFAULT_GAINS", "default_reference"]  # zero_reference, bundled_urdf_hash: for ceic.py

Reference = Callable[[float], tuple[float, float, float]]


@overload
def default_reference(t: float) -> tuple[float, float, float]: ...
@overload
def default_reference(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
def default_reference(t: float | np.ndarray) -> tuple[float, float, float] | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The report's cart reference ``x_c^d(t) = 0.5 sin(0.5 t)`` with its two derivatives [m, m/s, m/s^2].

    Parameters
    ----------
    t : float or ndarray
        Time [s] (an array is evaluated element-wise).

    Returns
    -------
    x_d, xd_d, xdd_d : float or ndarray
        Cart position [m], speed [m/s] and acceleration [m/s^2], shaped like ``t``.
    """
    if isinstance(t, (float, int)):
        s, c = math.sin(0.5 * t), math.cos(0.5 * t)
        return 0.5 * s, 0.25 * c, -0.125 * s
    sa, ca = np.sin(0.5 * t), np.cos(0.5 * t)
    return 0.5 * sa, 0.25 * ca, -0.125 * sa


def zero_reference(t: float) -> tuple[float, float, float]:
    """The reference that keeps the cart at the origin: ``(0, 0, 0)`` at every ``t``."""
    return 0.0, 0.0, 0.0


@dataclass(frozen=True)
class CEICGains:
    """Proportional and derivative gains of the levels ``0 .. n_links``.

    Attributes
    ----------
    kp, kd : tuple of float, length n_links + 1
        Level 0 acts on the cart [1/s^2, 1/s], level ``i`` on ``theta_i``.  Signs
        are free: the tuned gains of the inner levels can be negative (docs/ceic.md).

    Raises
    ------
    ShapeError
        ``kp`` and ``kd`` of different lengths, or fewer than two levels.
    NonFiniteError
        A gain is NaN or inf.
    """

    kp: tuple[float, ...]
    kd: tuple[float, ...]

    def __post_init__(self) -> None:
        kp = tuple(float(k) for k in np.atleast_1d(np.asarray(self.kp, dtype=float)))
        kd = tuple(float(k) for k in np.atleast_1d(np.asarray(self.kd, dtype=float)))
        if len(kp) != len(kd) or len(kp) < 2:
            raise ShapeError(f"kp and kd must have the same length n_links + 1 >= 2, got {len(kp)} and {len(kd)}")
        if not np.all(np.isfinite(kp + kd)):
            raise NonFiniteError(f"gains must be finite, got kp={kp}, kd={kd}")
        object.__setattr__(self, "kp", kp)
        object.__setattr__(self, "kd", kd)

    @property
    def n_levels(self) -> int:
        """Number of levels ``n_links + 1``."""
        return len(self.kp)

    def as_array(self) -> np.ndarray:
        """Gains as one array ``[kp; kd]``, shape (2, n_levels).

        Returns
        -------
        ndarray, shape (2, n_levels)
            Row 0 ``kp``, row 1 ``kd``.
        """
        return np.array([self.kp, self.kd])


#: Gains shipped for the bundled triple pendulum ("adjusted" set): ``tune_gains(CartPendulum.default())``
#: (LQR with Q = I, R = 1, degree of stability alpha = 1 1/s), rounded to 6 significant digits.
@functools.lru_cache(maxsize=1)
def bundled_urdf_hash() -> str:
    """The URDF hash of the bundled robot, the one :data:`DEFAULT_GAINS` were tuned for."""
    return CartPendulum.default().urdf_hash


DEFAULT_GAINS = CEICGains(
    kp=(0.736844, 1895.45, -109.462, -11.7032),
    kd=(1.30109, 167.056, 52.6161, 4.27753),
)
