"""The cascade of virtually actuated subsystems of the CEIC method (report eqs. 3.15-3.23).

The plant in absolute angles is ``M(q) a + h(q, v) = e_0 tau`` with
``h = C v + D v + g`` (eq. 1.6) and ``e_0 = [1, 0, ..., 0]``.  Level 0 is the
whole system, ``D^(0) = M``, ``H^(0) = h``, ``B^(0) = e_0``, acting on
``q^(0) = q``.  Each level is split into its first coordinate (the *actuated*
part ``a``, one coordinate) and the rest (the *unactuated* part ``u``); the next
level eliminates the actuated acceleration (eq. 3.15) from the unactuated rows:

    D^(i+1) = D_uu - D_ua D_aa^-1 D_au
    H^(i+1) = H_u  - D_ua D_aa^-1 H_a
    B^(i+1) = B_u  - D_ua D_aa^-1 B_a          (eqs. 3.17, 3.21, 3.23)

so that level ``i`` acts on ``q^(i) = q[i:]`` (the links ``theta_i .. theta_n``)
and ``D^(i) a[i:] + H^(i) = B^(i) tau`` holds for the accelerations the plant
produces, whatever ``a[:i]``.  Level ``n`` is scalar: the top link, fully
(virtually) actuated by the cart force.  ``D^(i)`` is the Schur complement of
the leading ``i x i`` block of ``M``, hence symmetric positive definite.

Friction: the report drops it; here the viscous damping ``D v`` of the model is
kept inside ``H`` (``h`` already contains it), so the identities hold exactly for
:meth:`tripend_pin.CartPendulum.forward_dynamics`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validate import as_scalar, as_vector
from ..errors import ArgumentError
from ..model import CartPendulum, check_robot

__all__ = ["CascadeLevel", "cascade", "cascade_arrays"]


@dataclass(frozen=True)
class CascadeLevel:
    """Subsystem ``S_i``: ``D a[i:] + H = B tau`` on the coordinates ``q[i:]``.

    Attributes
    ----------
    index : int
        Level ``i`` (0 = the full robot, ``n_links`` = the top link alone).
    D : ndarray, shape (m, m)
        Inertia of the level (``m = nq - i``), symmetric positive definite.
    H : ndarray, shape (m,)
        Nonlinear terms (Coriolis, gravity and viscous damping) of the level.
    B : ndarray, shape (m,)
        Input vector of the cart force ``tau``.
    """

    index: int
    D: np.ndarray
    H: np.ndarray
    B: np.ndarray

    @property
    def size(self) -> int:
        """Number of coordinates ``m = nq - index`` of the level."""
        return int(self.H.shape[0])

    @property
    def coordinates(self) -> np.ndarray:
        """Indices into ``q`` of the level's coordinates, shape (m,) (``index .. nq-1``)."""
        return np.arange(self.index, self.index + self.size)

    @property
    def D_aa(self) -> float:
        """Actuated-actuated inertia (scalar)."""
        return float(self.D[0, 0])

    @property
    def D_au(self) -> np.ndarray:
        """Actuated-unactuated inertia row, shape (m-1,)."""
        return self.D[0, 1:]

    @property
    def D_ua(self) -> np.ndarray:
        """Unactuated-actuated inertia column, shape (m-1,)."""
        return self.D[1:, 0]

    @property
    def D_uu(self) -> np.ndarray:
        """Unactuated inertia block, shape (m-1, m-1)."""
        return self.D[1:, 1:]

    @property
    def H_a(self) -> float:
        """Nonlinear term of the actuated row (scalar)."""
        return float(self.H[0])

    @property
    def H_u(self) -> np.ndarray:
        """Nonlinear terms of the unactuated rows, shape (m-1,)."""
        return self.H[1:]

    @property
    def B_a(self) -> float:
        """Input gain of the actuated row (scalar)."""
        return float(self.B[0])

    @property
    def B_u(self) -> np.ndarray:
        """Input gains of the unactuated rows, shape (m-1,)."""
        return self.B[1:]

    def residual(self, a: Sequence[float] | np.ndarray, tau: float) -> np.ndarray:
        """``D a[index:] + H - B tau`` for the full acceleration vector ``a`` (shape (nq,)), shape (m,).

        Zero (to round-off) when ``a`` is what the plant does under the force ``tau``.

        Parameters
        ----------
        a : array_like, shape (nq,)
            Accelerations of all coordinates (cart [m/s^2], absolute link angles
            [rad/s^2]); only ``a[index:]`` enters.
        tau : float
            Cart force [N].

        Returns
        -------
        ndarray, shape (m,)
            The residual of the level's equations of motion.

        Raises
        ------
        ShapeError, NonFiniteError
            ``a`` not of shape (nq,), or ``a``/``tau`` not finite numbers.
        """
        a = as_vector("a", a, self.index + self.size)
        return self.D @ a[self.index:] + self.H - self.B * as_scalar("tau", tau)

    def next(self) -> CascadeLevel:
        """The level ``index + 1`` obtained by eliminating the actuated acceleration (eq. 3.21).

        Returns
        -------
        CascadeLevel
            Level ``index + 1`` (Schur complement of ``D_aa``), of size ``m - 1``.

        Raises
        ------
        ArgumentError
            This is the last (fully actuated, scalar) level: there is no next one.
        """
        if self.size < 2:
            raise ArgumentError(f"level {self.index} is the last (fully actuated) level of the cascade")
        k = self.D[1:, 0] / self.D[0, 0]
        return CascadeLevel(
            index=self.index + 1,
            D=self.D[1:, 1:] - np.outer(k, self.D[0, 1:]),
            H=self.H[1:] - k * self.H[0],
            B=self.B[1:] - k * self.B[0],
        )


def cascade_arrays(M: np.ndarray, h: np.ndarray) -> tuple[CascadeLevel, ...]:
    """All levels from a mass matrix ``M`` (nq, nq) and nonlinear vector ``h`` (nq,) (no validation).

    Parameters
    ----------
    M : ndarray, shape (nq, nq)
        Mass matrix (absolute angles), symmetric positive definite.
    h : ndarray, shape (nq,)
        Nonlinear effects ``C v + D v + g`` (Coriolis, viscous damping, gravity).

    Returns
    -------
    tuple of CascadeLevel, length nq
        Levels ``0 .. nq-1``, level 0 with ``D = M``, ``H = h``, ``B = e_0``.
    """
    nq = h.shape[0]
    B = np.zeros(nq)
    B[0] = 1.0
    level = CascadeLevel(0, np.array(M, dtype=float), np.array(h, dtype=float), B)
    levels = [level]
    for _ in range(nq - 1):
        level = level.next()
        levels.append(level)
    return tuple(levels)


def cascade(robot: CartPendulum, q: Sequence[float] | np.ndarray,
            v: Sequence[float] | np.ndarray) -> tuple[CascadeLevel, ...]:
    """The CEIC cascade ``S_0 .. S_n`` of ``robot`` at the state ``(q, v)``.

    Parameters
    ----------
    robot : CartPendulum
        The model.
    q, v : array_like, shape (nq,)
        Configuration and velocity (absolute angles).

    Returns
    -------
    tuple of CascadeLevel, length nq
        Level ``i`` has ``D`` of shape (nq-i, nq-i) and ``H``, ``B`` of shape
        (nq-i,), built from ``robot.mass_matrix`` and ``robot.nonlinear_effects``
        (viscous damping included in ``H``).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    ShapeError, NonFiniteError
        Bad ``q`` or ``v``.

    Examples
    --------
    >>> from tripend_pin import CartPendulum
    >>> robot = CartPendulum.default()
    >>> levels = cascade(robot, [0.0, 0.1, -0.1, 0.2], [0.0, 0.5, 0.0, -0.3])
    >>> [lv.size for lv in levels]
    [4, 3, 2, 1]
    """
    check_robot(robot)
    q = as_vector("q", q, robot.nq)
    v = as_vector("v", v, robot.nq)
    return cascade_arrays(robot.mass_matrix(q), robot.nonlinear_effects(q, v))
