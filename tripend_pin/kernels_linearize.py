"""The linearisation kernels of a workspace: Jacobians of the dynamics, batched and per point.

:class:`LinearizationKernels` holds the methods; :class:`~tripend_pin.kernels.Kernels` inherits
them and owns the workspace they use (its Pinocchio ``Data`` and the work arrays set up in
``Kernels.__init__``).  Same contract as :mod:`tripend_pin.kernels`: nothing is checked.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from .coordinates import CoordinateMaps

__all__ = ["LinearizationKernels"]


class LinearizationKernels:
    """Linearisation kernels of one workspace (mixed into :class:`~tripend_pin.kernels.Kernels`).

    Attributes
    ----------
    model : pinocchio.Model
        The robot's model.
    data : pinocchio.Data
        The workspace's own Pinocchio data.
    maps : CoordinateMaps
        The robot's coordinate maps.
    nq, nx : int
        Sizes of the configuration and the state.
    """

    model: Any
    data: Any
    maps: CoordinateMaps
    nq: int
    nx: int
    _G: np.ndarray
    _G_top: np.ndarray
    _P: np.ndarray
    _P_col: np.ndarray
    _w: np.ndarray
    _w_flat: np.ndarray
    link_accelerations: Callable[..., Any]  # the workspace's kernels these linearise
    affine_in_force: Callable[..., Any]

    def linearize_batch(self, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians of the cart-acceleration dynamics at m points: ``X`` (m, nx), ``U`` (m,) ->
        ``A`` (m, nx, nx), ``B`` (m, nx, 1).

        Parameters
        ----------
        X : ndarray, shape (m, nx)
            Absolute states.
        U : ndarray, shape (m,)
            Cart accelerations [m/s^2].

        Returns
        -------
        A : ndarray, shape (m, nx, nx)
        B : ndarray, shape (m, nx, 1)
        """
        nq, nx = self.nq, self.nx
        m = X.shape[0]
        _, dq, dv, du = self.link_accelerations(X[:, :nq], X[:, nq:], U, True)
        A = np.zeros((m, nx, nx))
        A[:, :nq, nq:] = np.eye(nq)
        A[:, nq + 1:, :nq] = dq
        A[:, nq + 1:, nq:] = dv
        B = np.zeros((m, nx, 1))
        B[:, nq, 0] = 1.0
        B[:, nq + 1:, 0] = du
        return A, B

    # ------------------------------------------------------------------ linearisations of the validated API
    def linearize_rel(self, qr: np.ndarray, vr: np.ndarray, tr: np.ndarray,
                      u: float) -> tuple[np.ndarray, np.ndarray]:
        """``(A (nx, nx), B (nx, 1))`` of the cart-acceleration dynamics (absolute) at a relative state.

        ``tr`` the friction forces ``negd * vr`` (plus the Coulomb friction if any; overwritten).  With
        ``w = M^-1 e_0 / (M^-1)_00`` and ``G = d a_rel / d x`` at
        the force realising ``a_0 = u``, the link rows of ``A`` are ``L (G - w G_0)[1:] = P G``,
        ``P = [-L w[1:] | L]``, and ``B = [0; T w]``: ``A`` is one product of two work arrays.

        Parameters
        ----------
        qr, vr : ndarray, shape (nq,)
            Relative positions and velocities.
        tr : ndarray, shape (nq,)
            The friction forces (``negd * vr`` and the Coulomb friction if any); overwritten.
        u : float
            Cart acceleration [m/s^2].

        Returns
        -------
        A : ndarray, shape (nx, nx)
        B : ndarray, shape (nx, 1)
        """
        m = self.maps
        _, m0, f = self.affine_in_force(qr, vr, tr, u)
        m00 = m0.item(0)
        tr[0] = tr.item(0) + f
        G = self._G
        H = np.concatenate(pin.computeABADerivatives(self.model, self.data, qr, vr, tr), 1)
        H.dot(m.right_all, self._G_top)
        if m.has_coulomb:
            self._add_coulomb_slope(H, vr)
        np.divide(m0, m00, self._w_flat)
        m.nLP0.dot(self._w_flat, self._P_col)
        return self._P.dot(G), m.Tpad.dot(self._w)

    def linearize_force_rel(self, qr: np.ndarray, vr: np.ndarray, tr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(A (nx, nx), B (nx, 1))`` of the cart-force dynamics (absolute) at a relative state.

        ``tr`` are all generalised forces (friction and cart force) in relative coordinates.

        Parameters
        ----------
        qr, vr : ndarray, shape (nq,)
            Relative positions and velocities.
        tr : ndarray, shape (nq,)
            All generalised forces in relative coordinates, cart force included.

        Returns
        -------
        A : ndarray, shape (nx, nx)
        B : ndarray, shape (nx, 1)
        """
        m, nq = self.maps, self.nq
        H = np.concatenate(pin.computeABADerivatives(self.model, self.data, qr, vr, tr), 1)
        H.dot(m.right_all, self._G_top)
        if m.has_coulomb:
            self._add_coulomb_slope(H, vr)
        B = m.Tpad.dot(H[0, 2 * nq:])
        B.shape = (self.nx, 1)
        return m.Af.dot(self._G), B

    def _add_coulomb_slope(self, H: np.ndarray, vr: np.ndarray) -> None:
        """Add ``M^-1 diag(d tau_c / d vr) T^-1`` (the Coulomb friction's velocity derivative) to ``G``."""
        m, nq = self.maps, self.nq
        self._G_top[:, nq:] += (H[:, 2 * nq:] * m.coulomb_slope(vr)).dot(m.Tinv)
