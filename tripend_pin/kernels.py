"""The kernel layer: unchecked fast paths of one robot, each with its own scratch workspace.

This is the model layer's public API for code that calls the dynamics in a loop
(the simulator, the BVP designer, the TV-LQR, the BEM solver of the CEIC, a
user's own integrator).  It follows Pinocchio's Model/Data split:

* :class:`CoordinateMaps` are the constant maps between the report's absolute
  angles and the URDF's relative joint coordinates (one per robot, read-only,
  shared by every workspace and every thread);
* :class:`Kernels` is one *workspace*: a Pinocchio ``Data`` and work arrays of
  its own, plus the kernels that use them.  Get one with
  :meth:`tripend_pin.model.CartPendulum.kernels`; use one per thread (a
  :class:`~tripend_pin.model.CartPendulum` itself is shareable between threads:
  its validated methods use a workspace per thread).

The maps between the two sets of coordinates are :class:`~tripend_pin.coordinates.CoordinateMaps`
(docstring of :mod:`tripend_pin.coordinates`); the linearisations are
:class:`~tripend_pin.kernels_linearize.LinearizationKernels`, which :class:`Kernels` inherits.

Contract
--------
No kernel checks its arguments: arrays must be float64 of the documented shape
and finite, scalars Python floats.  A wrong shape raises whatever numpy or
Pinocchio raises; NaN propagates.  Results are new arrays unless a docstring
says "view": a view into the workspace is valid until the next call on the same
workspace.  The ``checked_*`` maps are the one exception: they validate (as
:func:`tripend_pin._validate.as_vector` does) while they map, which is how the
validated API of :class:`~tripend_pin.model.CartPendulum` stays within a few
tenths of a microsecond of raw Pinocchio.

Examples
--------
>>> import numpy as np
>>> from tripend_pin import CartPendulum
>>> robot = CartPendulum.default()
>>> k = robot.kernels()
>>> qr, vr = k.state_rel(robot.upright_state())
>>> a, tau = k.acceleration_cart(qr, vr, 1.0)
>>> bool(np.isclose(tau, robot.cart_force(robot.upright_state(), 1.0)))
True
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from ._validate import mapped_vector
from .coordinates import CoordinateMaps
from .kernels_linearize import LinearizationKernels

__all__ = ["CoordinateMaps", "Kernels"]

_WORLD = pin.Convention.WORLD  # the faster ABA convention (same accelerations)
_isfinite = math.isfinite


class Kernels(LinearizationKernels):
    """One workspace of a robot's unchecked kernels (see the module docstring for the contract).

    Parameters
    ----------
    model : pinocchio.Model
        The robot's model (shared, never modified).
    maps : CoordinateMaps
        The robot's coordinate maps (shared).

    Attributes
    ----------
    model : pinocchio.Model
    data : pinocchio.Data
        This workspace's own Pinocchio data.
    maps : CoordinateMaps
    nq, nx, n_links : int

    Arguments shared by the kernels below (unchecked, see the module's contract;
    only the ``checked_*`` maps accept any array_like and validate it):

    q : ndarray, shape (nq,)
        Absolute positions ``[x_c, theta_1, ..., theta_n]`` [m, rad].
    v : ndarray, shape (nq,)
        Absolute velocities [m/s, rad/s].
    x : ndarray, shape (nx,)
        Absolute state ``[q; v]``.
    X : ndarray, shape (m, nx)
        m absolute states, one per row.
    eta, eta_dot : ndarray, shape (n_links,)
        Absolute link angles [rad] and their rates [rad/s] (the cart does not enter).
    qr, vr : ndarray, shape (nq,)
        Relative (URDF, Pinocchio) positions and velocities.
    tr : ndarray, shape (nq,)
        Generalised forces in relative coordinates (at least the joint friction
        ``negd * vr`` plus, when the robot has it, the Coulomb friction
        ``-coulomb * tanh(vr / v_eps)``); what else they hold is given by each kernel.
    u : float
        Cart acceleration [m/s^2].
    U : ndarray, shape (m,)
        Cart accelerations [m/s^2], one per row of ``X``.
    tau : float
        Cart force [N].
    ext : ndarray, shape (nq,) or None
        Additional generalised forces in relative coordinates (disturbances), or None.
    p : ndarray, shape (nq,)
        Generalised impulse in absolute coordinates [N s for the cart, N m s for the links].
    """

    def __init__(self, model: pin.Model, maps: CoordinateMaps) -> None:
        self.model = model
        self.data = model.createData()
        self.maps = maps
        nq, nx = maps.nq, maps.nx
        self.nq, self.nx, self.n_links = nq, nx, maps.n_links
        # work arrays of the checked maps and the views they return
        self._yq, self._yv, self._yx = np.empty(nq + 1), np.empty(2 * nq + 1), np.empty(3 * nq + 1)
        self._ye, self._yev = np.empty(nq + 1), np.empty(2 * nq + 1)
        self._q_view = self._yq[:nq]
        self._v_views = (self._yv[:nq], self._yv[nq:2 * nq])
        self._x_views = (self._yx[:nq], self._yx[nq:2 * nq], self._yx[2 * nq:3 * nq])
        self._eta_views = (self._ye[:nq], self._yev[:nq], self._yev[nq:2 * nq])
        z, eye = np.zeros((nq, nq)), np.eye(nq)
        # G = [d a_rel / d x; 0 I] (top rows rewritten per call); PT = transposed left factor of linearize
        self._G = np.block([[np.zeros((nq, nx))], [z, eye]])
        self._G_top = self._G[:nq]
        PT = np.block([[np.zeros((nq, nq + 1)), maps.LP0.T], [eye, z]])
        self._P = PT.T
        self._P_col = PT[0, nq + 1:]  # = P[:, 0], rewritten per call
        self._w = np.empty((nq, 1))
        self._w_flat = self._w[:, 0]

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as its model and maps: the copy gets a fresh workspace."""
        return (Kernels, (self.model, self.maps))

    # ------------------------------------------------------------------ checked maps (validate while mapping)
    def checked_q(self, q: Any) -> np.ndarray:
        """Validated ``q_rel`` of positions ``q`` (nq,); view.  Raises ShapeError / NonFiniteError naming ``q``.

        Parameters
        ----------
        q : array_like, shape (nq,)
            Absolute positions.

        Returns
        -------
        ndarray, shape (nq,)
            Relative positions (a view into the workspace).

        Raises
        ------
        ShapeError
            ``q`` is not numeric of shape (nq,).
        NonFiniteError
            ``q`` contains NaN or inf.
        """
        y = self._yq
        try:  # mapped_vector's fast path, inlined: this is the whole validation cost of mass_matrix
            self.maps.Mq.dot(q, y)
        except (TypeError, ValueError):
            mapped_vector("q", q, self.nq, self.maps.Mq, y, self.maps.Mq_off)
            return self._q_view
        if self.maps.Mq_off is not None:
            np.subtract(y, self.maps.Mq_off, y)
        if not _isfinite(y.item(-1)):
            mapped_vector("q", q, self.nq, self.maps.Mq, y, self.maps.Mq_off)  # raises, naming q
        return self._q_view

    def checked_qv(self, q: Any, v: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Validated ``(q_rel, v_rel, friction(v_rel))``; views.

        Parameters
        ----------
        q, v : array_like, shape (nq,)
            Absolute positions and velocities.

        Returns
        -------
        qr, vr, tr : ndarray, shape (nq,)
            Relative positions, velocities and friction forces (views into the workspace).

        Raises
        ------
        ShapeError, NonFiniteError
            As :meth:`checked_q`, naming ``q`` or ``v``.
        """
        m = self.maps
        mapped_vector("q", q, self.nq, m.Mq, self._yq, m.Mq_off)
        mapped_vector("v", v, self.nq, m.Mv, self._yv, None)
        if m.has_coulomb:
            m.add_coulomb(self._v_views[1], self._v_views[0])
        return (self._q_view,) + self._v_views

    def checked_x(self, x: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Validated ``(q_rel, v_rel, friction(v_rel))`` of a state ``x`` (nx,); views.

        Parameters
        ----------
        x : array_like, shape (nx,)
            Absolute state ``[q; v]``.

        Returns
        -------
        qr, vr, tr : ndarray, shape (nq,)
            Relative positions, velocities and friction forces (views into the workspace).

        Raises
        ------
        ShapeError, NonFiniteError
            As :meth:`checked_q`, naming ``x``.
        """
        m = self.maps
        mapped_vector("x", x, self.nx, m.Mx, self._yx, m.Mx_off)
        if m.has_coulomb:
            m.add_coulomb(self._x_views[2], self._x_views[1])
        return self._x_views

    def checked_eta(self, eta: Any, eta_dot: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Validated ``(q_rel, v_rel, friction(v_rel))`` of link angles and rates (n,) with the cart at 0; views.

        Parameters
        ----------
        eta, eta_dot : array_like, shape (n_links,)
            Absolute link angles [rad] and rates [rad/s]; the cart position and
            velocity are taken as zero.

        Returns
        -------
        qr, vr, tr : ndarray, shape (nq,)
            Relative positions, velocities and friction forces (views into the workspace).

        Raises
        ------
        ShapeError, NonFiniteError
            As :meth:`checked_q`, naming ``eta`` or ``eta_dot``.
        """
        m, n = self.maps, self.n_links
        mapped_vector("eta", eta, n, m.Meq, self._ye, m.Meq_off)
        mapped_vector("eta_dot", eta_dot, n, m.Mev, self._yev, None)
        if m.has_coulomb:
            m.add_coulomb(self._eta_views[2], self._eta_views[1])
        return self._eta_views

    # ------------------------------------------------------------------ coordinate maps
    def q_rel(self, q: np.ndarray) -> np.ndarray:
        """Relative positions of absolute positions ``q`` (nq,).

        Parameters
        ----------
        q : ndarray, shape (nq,)
            Absolute positions.

        Returns
        -------
        ndarray, shape (nq,)
            ``T^-1 (q - phi)``.
        """
        m = self.maps
        return m.Tinv.dot(q) if m.phi_zero else m.Tinv.dot(q - m.phi)

    def state_rel(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Absolute state (nx,) -> ``(q_rel, v_rel)``, each (nq,).

        Parameters
        ----------
        x : ndarray, shape (nx,)
            Absolute state ``[q; v]``.

        Returns
        -------
        qr, vr : ndarray, shape (nq,)
            Relative positions and velocities.
        """
        nq = self.nq
        return self.q_rel(x[:nq]), self.maps.Tinv.dot(x[nq:])

    def state_abs(self, qr: np.ndarray, vr: np.ndarray) -> np.ndarray:
        """``(q_rel, v_rel)`` -> absolute state, shape (nx,).

        Parameters
        ----------
        qr, vr : ndarray, shape (nq,)
            Relative positions and velocities.

        Returns
        -------
        ndarray, shape (nx,)
            Absolute state ``[phi + T qr; T vr]``.
        """
        m, nq = self.maps, self.nq
        x = np.empty(self.nx)
        m.T.dot(qr, x[:nq])
        if not m.phi_zero:
            x[:nq] += m.phi
        m.T.dot(vr, x[nq:])
        return x

    # ------------------------------------------------------------------ dynamics in relative coordinates
    def acceleration_force(self, qr: np.ndarray, vr: np.ndarray, tau: float,
                           ext: np.ndarray | None = None) -> np.ndarray:
        """Relative accelerations (nq,) for the cart force ``tau``, damping and ``ext`` (relative forces or None).

        Parameters
        ----------
        qr, vr : ndarray, shape (nq,)
            Relative positions and velocities.
        tau : float
            Cart force [N].
        ext : ndarray, shape (nq,), optional
            Additional generalised forces in relative coordinates.

        Returns
        -------
        ndarray, shape (nq,)
            Relative accelerations (Pinocchio's ABA).
        """
        tr = self.maps.friction(vr)
        tr[0] += tau
        if ext is not None:
            tr += ext
        return pin.aba(self.model, self.data, qr, vr, tr, _WORLD)

    def affine_in_force(self, qr: np.ndarray, vr: np.ndarray, tr: np.ndarray,
                        u: float) -> tuple[np.ndarray, np.ndarray, float]:
        """``(a(0), M^-1 e_0, f)``: relative accelerations at zero cart force, ``M_rel^-1 e_0``, and the
        cart force ``f`` that gives the cart acceleration ``u``.

        ``tr`` are the other generalised forces (damping, disturbances).  The
        accelerations are affine in the cart force, ``a(f) = a(0) + f M^-1 e_0``, so
        ``f = (u - a_0(0)) / (M^-1)_00``: one ABA pass and the first row of ``M^-1``
        (symmetric) from that pass, no linear solve.  ``M^-1 e_0`` is a view into ``data``.

        Parameters
        ----------
        qr, vr : ndarray, shape (nq,)
            Relative positions and velocities.
        tr : ndarray, shape (nq,)
            Relative generalised forces other than the cart force (damping, disturbances).
        u : float
            Cart acceleration [m/s^2].

        Returns
        -------
        a : ndarray, shape (nq,)
            Relative accelerations at zero cart force.
        m0 : ndarray, shape (nq,)
            ``M_rel^-1 e_0`` (a view into ``data``).
        f : float
            Cart force [N] that gives the cart acceleration ``u``.
        """
        a = pin.aba(self.model, self.data, qr, vr, tr, _WORLD)
        m0 = pin.computeMinverse(self.model, self.data)[0]
        return a, m0, (u - a.item(0)) / m0.item(0)

    def acceleration_cart(self, qr: np.ndarray, vr: np.ndarray, u: float,
                          ext: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """Relative accelerations (nq,) for the cart acceleration ``u``, and the cart force that produces it.

        Parameters
        ----------
        qr, vr : ndarray, shape (nq,)
            Relative positions and velocities.
        u : float
            Cart acceleration [m/s^2].
        ext : ndarray, shape (nq,), optional
            Additional generalised forces in relative coordinates.

        Returns
        -------
        a : ndarray, shape (nq,)
            Relative accelerations (``a[0] = u`` exactly).
        tau : float
            Cart force [N] that produces ``u``.
        """
        tr = self.maps.friction(vr)
        if ext is not None:
            tr += ext
        a, m0, tau = self.affine_in_force(qr, vr, tr, u)
        a += tau * m0
        a[0] = u
        return a, tau

    def velocity_jump(self, qr: np.ndarray, vr: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Relative velocity after the generalised impulse ``p`` (absolute coordinates): ``vr + M_rel^-1 T^T p``.

        Parameters
        ----------
        qr, vr : ndarray, shape (nq,)
            Relative positions and velocities before the impulse.
        p : ndarray, shape (nq,)
            Generalised impulse in absolute coordinates.

        Returns
        -------
        ndarray, shape (nq,)
            Relative velocities after the impulse.
        """
        return vr + np.linalg.solve(pin.crba(self.model, self.data, qr), self.maps.TT.dot(p))

    # ------------------------------------------------------------------ absolute coordinates
    def cart_force(self, x: np.ndarray, u: float) -> float:
        """Cart force giving cart acceleration ``u`` in state ``x`` (nx,).

        Parameters
        ----------
        x : ndarray, shape (nx,)
            Absolute state.
        u : float
            Cart acceleration [m/s^2].

        Returns
        -------
        float
            Cart force [N].
        """
        m = self.maps
        m.Mx.dot(x if m.x_off is None else x - m.x_off, self._yx)
        qr, vr, tr = self._x_views
        if m.has_coulomb:
            m.add_coulomb(tr, vr)
        return self.affine_in_force(qr, vr, tr, u)[2]

    def cart_forces(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """:meth:`cart_force` at m states ``X`` (m, nx) and accelerations ``U`` (m,), shape (m,).

        Parameters
        ----------
        X : ndarray, shape (m, nx)
            Absolute states.
        U : ndarray, shape (m,)
            Cart accelerations [m/s^2].

        Returns
        -------
        ndarray, shape (m,)
            Cart forces [N].
        """
        m, nq = self.maps, self.nq
        Qr = (X[:, :nq] if m.phi_zero else X[:, :nq] - m.phi).dot(m.TinvT)
        Vr = X[:, nq:].dot(m.TinvT)
        Tr = m.friction(Vr)
        return np.array([self.affine_in_force(q, v, t, u)[2] for q, v, t, u in zip(Qr, Vr, Tr, U.tolist())])

    def link_acceleration(self, eta: np.ndarray, eta_dot: np.ndarray, u: float) -> np.ndarray:
        """Absolute link accelerations (n,) for link angles and rates ``eta, eta_dot`` (n,) and cart acceleration ``u``.

        Parameters
        ----------
        eta, eta_dot : ndarray, shape (n_links,)
            Absolute link angles [rad] and rates [rad/s].
        u : float
            Cart acceleration [m/s^2].

        Returns
        -------
        ndarray, shape (n_links,)
            Absolute link accelerations [rad/s^2] (eqs. 2.4-2.7).
        """
        m = self.maps
        qr = m.Ti_links.dot(eta)
        if not m.phi_zero:
            qr -= m.q_off
        vr = m.Ti_links.dot(eta_dot)
        a, m0, f = self.affine_in_force(qr, vr, m.friction(vr), u)
        return m.LP0.dot(a + f * m0)

    def link_jacobian(self, eta: np.ndarray, eta_dot: np.ndarray,
                      u: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(J, eta_dd, d eta_dd / du)``: the Jacobian (n, 2n) of the link accelerations with respect to
        ``[eta, eta_dot]``, the accelerations (n,) and their derivative in ``u`` (n,).

        With ``w = M^-1 e_0 / (M^-1)_00`` (``w_0 = 1``), the accelerations at the force
        realising ``a_0 = u`` are ``a + (u - a_0) w``; eliminating the cart row,
        ``d a_links = (H - w H_0)[1:]`` for the ABA derivatives ``H``.

        Parameters
        ----------
        eta, eta_dot : ndarray, shape (n_links,)
            Absolute link angles [rad] and rates [rad/s].
        u : float
            Cart acceleration [m/s^2].

        Returns
        -------
        J : ndarray, shape (n_links, 2 n_links)
            Jacobian of the link accelerations with respect to ``[eta, eta_dot]``.
        eta_dd : ndarray, shape (n_links,)
            Absolute link accelerations [rad/s^2].
        d_du : ndarray, shape (n_links,)
            Derivative of ``eta_dd`` with respect to ``u``.
        """
        m = self.maps
        qr = m.Ti_links.dot(eta)
        if not m.phi_zero:
            qr -= m.q_off
        vr = m.Ti_links.dot(eta_dot)
        LP0 = m.LP0
        tr = m.friction(vr)
        a, m0, f = self.affine_in_force(qr, vr, tr, u)
        w = m0 / m0.item(0)
        acc = LP0.dot(a + f * m0)
        tr[0] += f
        # [dq | dv - M^-1 D] right = [dq | dv | M^-1] [right; -D right_v] (damping folded into one product)
        H = np.concatenate(pin.computeABADerivatives(self.model, self.data, qr, vr, tr), axis=1)
        G = H.dot(m.right_links)
        if m.has_coulomb:  # + M^-1 diag(d tau_c / d vr) d vr / d eta_dot
            G[:, self.n_links:] += (H[:, 2 * self.nq:] * m.coulomb_slope(vr)).dot(m.Ti_links)
        Lw = LP0.dot(w)
        return LP0.dot(G) - Lw[:, None] * G[0], acc, Lw

    def link_accelerations(self, Q: np.ndarray, V: np.ndarray, U: np.ndarray, derivatives: bool = False):
        """Link accelerations (and their Jacobians) at m points, absolute coordinates.

        Parameters
        ----------
        Q, V : ndarray, shape (m, nq)
            Absolute positions and velocities (the cart position does not enter).
        U : ndarray, shape (m,)
            Cart accelerations.
        derivatives : bool
            Also return the Jacobians.

        Returns
        -------
        eta_dd : ndarray, shape (m, n_links)
        d_dq, d_dv : ndarray, shape (m, n_links, nq), or None without ``derivatives``
        d_du : ndarray, shape (m, n_links), or None
        """
        model, data, mp, nq = self.model, self.data, self.maps, self.nq
        m = Q.shape[0]
        Qr = (Q if mp.phi_zero else Q - mp.phi).dot(mp.TinvT)
        Vr = V.dot(mp.TinvT)
        Tr = mp.friction(Vr)
        A = np.empty((m, nq))
        M0 = np.empty((m, nq))
        aba, minv = pin.aba, pin.computeMinverse
        if not derivatives:
            for j in range(m):
                A[j] = aba(model, data, Qr[j], Vr[j], Tr[j], _WORLD)
                M0[j] = minv(model, data)[0]
            F = (U - A[:, 0]) / M0[:, 0]
            return (A[:, 1:] + F[:, None] * M0[:, 1:]).dot(mp.L.T), None, None, None
        Dq = np.empty((m, nq, nq))
        Dv = np.empty((m, nq, nq))
        Mi = np.empty((m, nq, nq))
        abad = pin.computeABADerivatives
        for j in range(m):
            qj, vj, tj = Qr[j], Vr[j], Tr[j]
            a = aba(model, data, qj, vj, tj, _WORLD)
            m0 = minv(model, data)[0]
            A[j] = a
            M0[j] = m0
            tj[0] += (U[j] - a[0]) / m0[0]
            Dq[j], Dv[j], Mi[j] = abad(model, data, qj, vj, tj)
        F = (U - A[:, 0]) / M0[:, 0]
        L = mp.L
        acc = (A[:, 1:] + F[:, None] * M0[:, 1:]).dot(L.T)
        Dv += Mi * (mp.negd + mp.coulomb_slope(Vr)[:, None, :] if mp.has_coulomb else mp.negd)
        c = Mi[:, 1:, 0] / Mi[:, :1, 0]  # (m, n)
        dq = Dq[:, 1:] - c[:, :, None] * Dq[:, :1]
        dv = Dv[:, 1:] - c[:, :, None] * Dv[:, :1]
        return acc, L @ dq @ mp.Tinv, L @ dv @ mp.Tinv, c.dot(L.T)
