"""The :class:`Trajectory` protocol: what a manoeuvre, a sequence and a simulation record have in common.

:class:`~tripend_pin.design.Maneuver`, :class:`~tripend_pin.design.ManeuverSequence`
and :class:`~tripend_pin.trajio.SimulationRecord` all satisfy it, so code that only
plots, replays or saves a time series takes a ``Trajectory`` and does not probe
for attributes.  The protocol is ``runtime_checkable``: ``isinstance(obj,
Trajectory)`` checks that the attributes exist (not their types).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from .model import CartPendulum

__all__ = ["Trajectory"]


@runtime_checkable
class Trajectory(Protocol):
    """A time series of states of one robot.

    Attributes
    ----------
    robot : CartPendulum
        The robot the states belong to.
    t : ndarray, shape (N,)
        Sample times [s], non-decreasing.
    x : ndarray, shape (N, nx)
        States at ``t`` (absolute angles).
    u : ndarray, shape (N,)
        Cart acceleration at ``t`` [m/s^2] (NaN where unknown).
    duration : float
        Time spanned [s].
    """

    @property
    def robot(self) -> CartPendulum:
        """The robot the states belong to."""

    @property
    def t(self) -> np.ndarray:
        """Sample times [s], shape (N,), non-decreasing."""

    @property
    def x(self) -> np.ndarray:
        """States at ``t``, shape (N, nx), absolute angles."""

    @property
    def u(self) -> np.ndarray:
        """Cart acceleration at ``t`` [m/s^2], shape (N,) (NaN where unknown)."""

    @property
    def duration(self) -> float:
        """Time spanned [s]."""
