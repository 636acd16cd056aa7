"""Constant maps between the report's absolute angles and the URDF's relative joint coordinates.

Coordinates
-----------
With the constant matrix ``T = blockdiag(1, L)``, ``L[i, j] = s_j`` for ``j <= i``
(``s_j = +-1`` the joint-axis signs) and the zero-configuration angles ``phi``
(shape (nq,), ``phi[0] = 0``)::

    q_abs = phi + T q_rel,   v_abs = T v_rel,   a_abs = T a_rel,
    tau_abs = T^-T tau_rel,  M_abs = T^-T M_rel T^-1.

Suffix-free names below are absolute (report) coordinates; ``qr, vr, ar, tr`` are
relative (URDF, Pinocchio) positions, velocities, accelerations and generalised
forces.  ``T`` leaves the cart coordinate alone, so the cart force is ``tr[0]``.
URDF joint damping is viscous and diagonal in relative coordinates:
``tr_damping = negd * vr`` (``pin.aba`` ignores URDF damping; every kernel adds it).
The URDF's joint ``friction`` is Coulomb friction on the same relative velocities,
smoothed (:mod:`tripend_pin.parameters`): ``tr_coulomb = -coulomb * tanh(vr / v_eps)``,
added by every kernel that adds the damping when :attr:`CoordinateMaps.has_coulomb`.
"""

from __future__ import annotations

import numpy as np

from .parameters import COULOMB_SMOOTHING

__all__ = ["CoordinateMaps"]


class CoordinateMaps:
    """Constant maps between absolute and relative coordinates of one robot (read-only arrays).

    Parameters
    ----------
    signs : ndarray, shape (n,)
        Joint axis signs ``s_j``.
    phi_links : ndarray, shape (n,)
        Absolute link angles at zero URDF joint angles.
    damping : ndarray, shape (nq,)
        Viscous damping coefficients of the joints (relative coordinates, cart first).
    coulomb : ndarray, shape (nq,), optional
        Coulomb friction of the joints (relative coordinates, cart first); zeros by default.

    Attributes
    ----------
    n_links, nq, nx : int
    T, Tinv : ndarray, shape (nq, nq)
        ``v_abs = T v_rel``; ``T^-1`` is lower bidiagonal.
    TT, TinvT : ndarray, shape (nq, nq)
        ``T^T`` and ``T^-T`` (C-contiguous).
    L : ndarray, shape (n, n)
        The link block of ``T``.
    phi : ndarray, shape (nq,)
        ``[0, phi_links]``.
    phi_zero : bool
        ``phi`` is all zeros (then position maps skip the offset).
    damping : ndarray, shape (nq,)
        Joint damping (relative coordinates); ``negd = -damping``.
    D_abs : ndarray, shape (nq, nq)
        Damping matrix in absolute coordinates, ``T^-T diag(damping) T^-1``.
    coulomb : ndarray, shape (nq,)
        Coulomb friction (relative coordinates).
    has_coulomb : bool
        Some joint has Coulomb friction (otherwise the kernels skip the term).
    v_eps : float
        Smoothing velocity of the Coulomb friction.
    """

    def __init__(self, signs: np.ndarray, phi_links: np.ndarray, damping: np.ndarray,
                 coulomb: np.ndarray | None = None) -> None:
        n = len(signs)
        nq = n + 1
        self.n_links, self.nq, self.nx = n, nq, 2 * nq
        T = np.eye(nq)
        T[1:, 1:] = np.tril(np.ones((n, n))) * np.asarray(signs, float)[None, :]
        self.T = T
        self.Tinv = np.linalg.inv(T)
        self.TT = np.ascontiguousarray(T.T)
        self.TinvT = np.ascontiguousarray(self.Tinv.T)
        self.L = np.ascontiguousarray(T[1:, 1:])
        self.phi = np.concatenate([[0.0], np.asarray(phi_links, float)])
        self.phi_zero = not np.any(self.phi)
        self.damping = np.asarray(damping, float).copy()
        self.negd = -self.damping
        self.D_abs = self.TinvT @ np.diag(self.damping) @ self.Tinv
        self.coulomb = np.zeros(nq) if coulomb is None else np.asarray(coulomb, float).copy()
        self.has_coulomb = bool(np.any(self.coulomb))
        self.v_eps = COULOMB_SMOOTHING
        self._c_neg, self._inv_eps = -self.coulomb, 1.0 / COULOMB_SMOOTHING
        # templates of the kernels below
        z, eye, ones, Ti = np.zeros((nq, nq)), np.eye(nq), np.ones((1, nq)), self.Tinv
        negdTinv = np.diag(self.negd) @ Ti
        #: ``[0 | L]``: absolute link accelerations from relative accelerations (drops the cart entry)
        self.LP0 = np.hstack([np.zeros((n, 1)), self.L])
        self.nLP0 = -self.LP0
        #: ``vec_row(T^-T M T^-1) = vec_row(M) kron(T^-1, T^-1)``
        self.Kmass = np.kron(Ti, Ti)
        self.Ti_links = np.ascontiguousarray(Ti[:, 1:])
        self.q_off = Ti.dot(self.phi)
        Tinv2 = np.kron(np.eye(2), Ti)
        links = np.r_[1:nq, nq + 1:self.nx]
        # right factors of the ABA-derivative products [dq | dv | M^-1] (damping folded in)
        self.right_all = np.vstack([Tinv2, np.diag(self.negd) @ Tinv2[nq:]])
        tl = Tinv2[:, links]
        self.right_links = np.vstack([tl, np.diag(self.negd) @ tl[nq:]])
        # fused validating maps (last row all ones: the last output is the sum, i.e. the finiteness test)
        self.Mq, self.Mv = np.vstack([Ti, ones]), np.vstack([Ti, negdTinv, ones])
        self.Mx = np.block([[Ti, z], [z, Ti], [z, negdTinv], [ones, ones]])
        Tl, ones_l = self.Ti_links, np.ones((1, n))
        self.Meq, self.Mev = np.vstack([Tl, ones_l]), np.vstack([Tl, np.diag(self.negd) @ Tl, ones_l])
        self.x_off = None if self.phi_zero else np.concatenate([self.phi, np.zeros(nq)])
        # the images of the position offsets under the validating maps (None when phi = 0)
        self.Mq_off = None if self.phi_zero else self.Mq @ self.phi
        self.Mx_off = None if self.phi_zero else self.Mx @ self.x_off
        self.Meq_off = None if self.phi_zero else self.Meq @ self.phi[1:]
        # left factors of the linearisations: A = [[0, I], [T, 0]] [G; 0 I] (force input), B = [0; T] w
        self.Af, self.Tpad = np.block([[z, eye], [T, z]]), np.vstack([z, T])
        for value in vars(self).values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False

    # ------------------------------------------------------------------ friction (relative coordinates)
    def friction(self, vr: np.ndarray) -> np.ndarray:
        """Joint friction forces ``negd * vr`` (plus the Coulomb friction, if any), a new array.

        Parameters
        ----------
        vr : ndarray, shape (nq,) or (m, nq)
            Relative velocities.

        Returns
        -------
        ndarray, same shape as ``vr``
        """
        tr = vr * self.negd
        if self.has_coulomb:
            self.add_coulomb(tr, vr)
        return tr

    def add_coulomb(self, tr: np.ndarray, vr: np.ndarray) -> None:
        """Add the Coulomb forces ``-coulomb * tanh(vr / v_eps)`` to ``tr`` in place.

        Parameters
        ----------
        tr : ndarray, shape (nq,) or (m, nq)
            Generalised forces (relative coordinates), updated.
        vr : ndarray, same shape
            Relative velocities.
        """
        tr += self._c_neg * np.tanh(vr * self._inv_eps)

    def coulomb_slope(self, vr: np.ndarray) -> np.ndarray:
        """Derivative of the Coulomb forces in the relative velocities (diagonal), same shape as ``vr``.

        Parameters
        ----------
        vr : ndarray, shape (nq,) or (m, nq)
            Relative velocities.

        Returns
        -------
        ndarray
            ``-coulomb / v_eps * (1 - tanh(vr / v_eps)^2)``.
        """
        t = np.tanh(vr * self._inv_eps)
        return (self._c_neg * self._inv_eps) * (1.0 - t * t)
