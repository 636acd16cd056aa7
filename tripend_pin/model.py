"""The cart-pendulum in the report's absolute-angle convention, computed by Pinocchio.

Pinocchio works in the URDF's relative joint coordinates ``q_rel``.  With the
constant matrix ``T = blockdiag(1, L)``, ``L[i, j] = s_j`` for ``j <= i``
(``s_j = +-1`` the joint-axis signs) and the zero-configuration angles ``phi``,

    q_abs = [x_c; phi + L q_rel],   v_abs = T v_rel,   a_abs = T a_rel,
    tau_abs = T^-T tau_rel,          M_abs = T^-T M_rel T^-1   (same for C, D),
    g_abs = T^-T g_rel.

Because ``T`` leaves the cart coordinate alone, the cart force is the first
component in both coordinate sets.  docs/conventions.md derives all of this.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pinocchio as pin

from ._validate import as_array, as_scalar, as_vector, fast_number as _num, fast_vector as _vec, mapped_vector as _rel
from .errors import ArgumentError, ShapeError, URDFError
from .loader import PlanarChain, load_chain
from .parameters import Parameters
from .urdf import generate_urdf, urdf_hash

__all__ = ["CartPendulum", "DEFAULT_URDF", "check_robot"]

DEFAULT_URDF = Path(__file__).resolve().parent.parent / "urdf" / "triple_pendulum_cart.urdf"
_KINDS = ("position", "velocity", "acceleration", "force")
_WORLD = pin.Convention.WORLD
_isfinite = math.isfinite
_aba, _crba, _minv, _abad = pin.aba, pin.crba, pin.computeMinverse, pin.computeABADerivatives
_SCRATCH = ("_qbuf", "_vbuf", "_xbuf", "_ebuf", "_lin")  # per-robot work arrays (rebuilt, not pickled)


class CartPendulum:
    """An n-link pendulum on a cart, in absolute angles from the upward vertical.

    Build it with :meth:`default`, :meth:`from_parameters` or :meth:`from_urdf`.
    Generalised coordinates are ``q = [x_c, theta_1, ..., theta_n]`` (shape
    ``(nq,)``, ``nq = n_links + 1``), velocities ``v = dq/dt`` and the state
    ``x = [q; v]`` (shape ``(nx,)``, ``nx = 2 nq``).  The input is either the cart
    force ``tau`` [N] (eq. 1.6) or the cart acceleration ``u`` [m/s^2] (eq. 2.4).

    The object owns one Pinocchio ``Data`` and a few work arrays as scratch
    space: use one robot per thread (process pools are fine).

    Arguments shared by the methods below (each validated on entry):

    q : array_like, shape (nq,)
        ``[x_c, theta_1, ..., theta_n]``: cart position [m], absolute link angles [rad].
    v, a : array_like, shape (nq,)
        Velocities [m/s, rad/s] and accelerations [m/s^2, rad/s^2] of ``q``.
    x : array_like, shape (nx,)
        State ``[q; v]`` (:mod:`tripend_pin.state`).
    u : float
        Cart acceleration [m/s^2] (input of the partially linearised model, eq. 2.4).
    tau : float
        Cart force [N] (input of eq. 1.6).

    Every method returns new float64 arrays of the documented shape and raises
    :class:`~tripend_pin.errors.ShapeError` for a wrong shape and
    :class:`~tripend_pin.errors.NonFiniteError` for NaN or inf in an argument.

    Examples
    --------
    >>> robot = CartPendulum.default()
    >>> robot.n_links, robot.nq, robot.nx
    (3, 4, 8)
    >>> M = robot.mass_matrix([0.0, 0.1, -0.2, 0.3])
    >>> M.shape
    (4, 4)
    """

    def __init__(self, chain: PlanarChain, urdf: str, source: str) -> None:
        self._chain = chain
        self.model: pin.Model = chain.model
        self.data: pin.Data = chain.model.createData()
        self.urdf: str = urdf
        self.urdf_hash: str = urdf_hash(urdf)
        self.source: str = source
        n = len(chain.signs)
        self.n_links: int = n
        self.nq: int = n + 1
        self.nx: int = 2 * (n + 1)
        L = np.tril(np.ones((n, n))) * chain.signs[None, :]
        T = np.eye(n + 1)
        T[1:, 1:] = L
        self._T = T
        self._Tinv = np.linalg.inv(T)
        self._TinvT = np.ascontiguousarray(self._Tinv.T)
        self._TT = np.ascontiguousarray(T.T)
        self._L = np.ascontiguousarray(T[1:, 1:])
        self._phi = np.concatenate([[0.0], chain.phi])
        self._phi_zero = not np.any(self._phi)
        self._D_rel = np.diag(np.asarray(chain.model.damping, float))
        self._negd = -np.asarray(chain.model.damping, float)  # D_rel is diagonal: -D_rel v = negd * v
        self._D_abs = self._TinvT @ self._D_rel @ self._Tinv
        # templates of the hot kernels (cart-acceleration input)
        self._LP0 = np.hstack([np.zeros((n, 1)), self._L])
        self._Tinv2 = np.kron(np.eye(2), self._Tinv)
        self._negdTinv = np.diag(self._negd) @ self._Tinv
        self._KmassT = np.kron(self._Tinv, self._Tinv)  # vec_row(T^-T M T^-1) = vec_row(M) (T^-1 x T^-1)
        links = np.r_[1:self.nq, self.nq + 1:self.nx]
        self._Ti_links = np.ascontiguousarray(self._Tinv[:, 1:])
        self._q_off = self._Tinv.dot(self._phi)
        nq = self.nq
        # right factors of the ABA-derivative products [dq | dv | M^-1] (all state columns / link columns only)
        self._right_all = np.vstack([self._Tinv2, np.diag(self._negd) @ self._Tinv2[nq:]])
        tl = self._Tinv2[:, links]
        self._right_links = np.vstack([tl, np.diag(self._negd) @ tl[nq:]])
        # maps of _rel: q -> [q_rel, sum q], v -> [v_rel, -D v_rel, sum v], x -> [q_rel, v_rel, -D v_rel, sum x]
        z, eye, ones, Ti = np.zeros((nq, nq)), np.eye(nq), np.ones((1, nq)), self._Tinv
        self._Tq, self._Tv = np.vstack([Ti, ones]), np.vstack([Ti, self._negdTinv, ones])
        self._Tx = np.block([[Ti, z], [z, Ti], [z, self._negdTinv], [ones, ones]])
        # the same for the link coordinates of internal_dynamics: eta -> [q_rel, sum], eta' -> [v_rel, -D v_rel, sum]
        Tl, ones_l = self._Ti_links, np.ones((1, n))
        self._Teq, self._Tev = np.vstack([Tl, ones_l]), np.vstack([Tl, np.diag(self._negd) @ Tl, ones_l])
        self._x_off = None if self._phi_zero else np.concatenate([self._phi, np.zeros(nq)])
        # left factors of the linearisations: [[0, I], [T, 0]] [G; 0 I] = A (force input), B = [0; T] w
        self._Af, self._Tpad, self._nLP0 = np.block([[z, eye], [T, z]]), np.vstack([z, T]), -self._LP0
        self._init_scratch()

    def _init_scratch(self) -> None:
        """Work arrays of the hot paths (scratch like ``data``) and the views into them."""
        nq, nx = self.nq, self.nx
        yq, yv, yx = np.empty(nq + 1), np.empty(2 * nq + 1), np.empty(3 * nq + 1)
        self._qbuf = (self._Tq, yq, yq[:nq], None if self._phi_zero else self._phi)
        self._vbuf = (self._Tv, yv, yv[:nq], yv[nq:2 * nq])
        self._xbuf = (self._Tx, yx, yx[:nq], yx[nq:2 * nq], yx[2 * nq:3 * nq], self._x_off)
        eq, ev = np.empty(nq + 1), np.empty(2 * nq + 1)
        self._ebuf = (self._Teq, eq, eq[:nq], None if self._phi_zero else self._phi[1:],
                      self._Tev, ev, ev[:nq], ev[nq:2 * nq])
        z, eye = np.zeros((nq, nq)), np.eye(nq)
        G = np.block([[np.zeros((nq, nx))], [z, eye]])  # [d a_rel / d x; 0 I]: top rows rewritten per call
        # transposed left factor [[0, I], [0, 0], [P, 0]] of linearize; P[:, 0] = -L w_links rewritten per call
        PT = np.block([[np.zeros((nq, nq + 1)), self._LP0.T], [eye, z]])
        w = np.empty((nq, 1))
        self._lin = (G, G[:nq], PT.T, PT[0, nq + 1:], w, w[:, 0])

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in _SCRATCH}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._init_scratch()

    # ------------------------------------------------------------------ construction
    @classmethod
    def default(cls) -> "CartPendulum":
        """The bundled triple pendulum (``urdf/triple_pendulum_cart.urdf``, "adjusted" set)."""
        return cls.from_parameters(Parameters.preset("adjusted"))

    @classmethod
    def from_parameters(cls, params: Parameters, name: str = "triple_pendulum_cart") -> "CartPendulum":
        """Generate the URDF of ``params`` (any ``n >= 1``) and load it.

        Raises
        ------
        ArgumentError
            ``params`` is not a :class:`Parameters` (also a ``TypeError``).
        """
        if not isinstance(params, Parameters):
            raise ArgumentError(f"params must be a Parameters instance, got {type(params).__name__}")
        text = generate_urdf(params, name=name)
        chain = load_chain(text, f"generated URDF ({params.name})")
        # Parameters are read back from the model; only the preset's name is carried over.
        chain = dataclasses.replace(chain, parameters=dataclasses.replace(chain.parameters, name=params.name))
        return cls(chain, text, f"generated:{params.name}")

    @classmethod
    def from_urdf(cls, path: str | Path) -> "CartPendulum":
        """Load any planar pendulum URDF (see :func:`tripend_pin.urdf.normalize_urdf`).

        A cart (prismatic joint) followed by a serial chain of revolute or
        continuous joints with parallel horizontal axes perpendicular to the
        cart axis; fixed joints, joint offsets along the axis, either axis sign
        and any link frame orientation are accepted.  A chain without a
        prismatic base is mounted on a default cart moving along ``z x n`` (``n``
        the first joint axis).

        Raises
        ------
        URDFError
            Missing or unreadable file, not a URDF, or a topology/inertia that is
            not a planar cart-pendulum (the message names the joint or link).
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError as exc:
            raise URDFError(f"URDF file not found: {path}") from exc
        except (OSError, UnicodeDecodeError) as exc:
            raise URDFError(f"cannot read URDF file {path}: {exc}") from exc
        return cls(load_chain(text, str(path)), text, str(path))

    @classmethod
    def from_urdf_text(cls, text: str, source: str = "URDF text") -> "CartPendulum":
        """Like :meth:`from_urdf` for URDF XML given as a string."""
        if not isinstance(text, str):
            raise URDFError(f"{source}: URDF text must be a string, got {type(text).__name__}")
        return cls(load_chain(text, source), text, source)

    def with_parameters(self, **changes: Any) -> "CartPendulum":
        """Return a new robot built from a regenerated URDF with some parameters changed.

        Keyword names are the fields of :class:`Parameters` (``l, a, m, J, d, m0,
        d0, g, x_max, v_max, u_max, f_max``).  This robot is left untouched.
        """
        return CartPendulum.from_parameters(self.parameters.replace(**changes))

    @property
    def parameters(self) -> Parameters:
        """Physical parameters read back from the Pinocchio model."""
        return self._chain.parameters

    @property
    def signs(self) -> np.ndarray:
        """Joint axis signs ``s_j`` (+1 when the URDF joint angle turns like theta)."""
        return self._chain.signs.copy()

    @property
    def phi(self) -> np.ndarray:
        """Absolute link angles at zero URDF joint angles, shape (n_links,)."""
        return self._chain.phi.copy()

    def __repr__(self) -> str:
        return f"CartPendulum(n_links={self.n_links}, parameters={self.parameters.name!r}, source={self.source!r})"

    # ------------------------------------------------------------------ conversions
    def _pin_q(self, q: np.ndarray) -> np.ndarray:
        return self._Tinv.dot(q) if self._phi_zero else self._Tinv.dot(q - self._phi)

    def to_relative(self, value: Sequence[float] | np.ndarray, kind: str = "position") -> np.ndarray:
        """Map a vector from the report's absolute convention to URDF joint coordinates.

        Parameters
        ----------
        value : array_like, shape (nq,)
            Positions ``[x_c, theta]``, velocities, accelerations or generalised forces.
        kind : {"position", "velocity", "acceleration", "force"}
            Positions subtract ``phi`` then apply ``T^-1``; rates apply ``T^-1``;
            forces apply ``T^T`` (power is invariant: ``tau_rel . v_rel = tau_abs . v_abs``).

        Returns
        -------
        ndarray, shape (nq,)

        Raises
        ------
        ArgumentError
            Unknown ``kind``.
        """
        x = as_vector("value", value, self.nq)
        if kind == "position":
            return self._pin_q(x)
        if kind in ("velocity", "acceleration"):
            return self._Tinv @ x
        if kind == "force":
            return self._T.T @ x
        raise ArgumentError(f"kind must be one of {_KINDS}, got {kind!r}")

    def to_absolute(self, value: Sequence[float] | np.ndarray, kind: str = "position") -> np.ndarray:
        """Inverse of :meth:`to_relative` (URDF joint coordinates -> report convention)."""
        x = as_vector("value", value, self.nq)
        if kind == "position":
            return self._T @ x + self._phi
        if kind in ("velocity", "acceleration"):
            return self._T @ x
        if kind == "force":
            return self._TinvT @ x
        raise ArgumentError(f"kind must be one of {_KINDS}, got {kind!r}")

    # validated maps to URDF coordinates; they return views into the work arrays, valid until the next call
    def _map_q(self, q: Any) -> np.ndarray:
        """``q_rel`` of positions ``q``."""
        Tq, y, qr, phi = self._qbuf
        _rel("q", q, self.nq, Tq, y, phi)
        return qr

    def _map_qv(self, q: Any, v: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_rel, v_rel, -D v_rel)`` of positions ``q`` and velocities ``v``."""
        Tv, y, vr, tr = self._vbuf
        qr = self._map_q(q)
        _rel("v", v, self.nq, Tv, y, None)
        return qr, vr, tr

    def _map_x(self, x: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_rel, v_rel, -D v_rel)`` of a state ``x``."""
        Tx, y, qr, vr, tr, off = self._xbuf
        _rel("x", x, self.nx, Tx, y, off)
        return qr, vr, tr

    # ------------------------------------------------------------------ dynamics terms
    def mass_matrix(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Inertia matrix ``M(q)``, shape (nq, nq) (eq. 1.7 for n = 3)."""
        nq = self.nq
        Tq, y, qr, phi = self._qbuf
        if phi is not None:  # self._map_q(q) inlined: the call costs 0.06 us of the 0.52 us crba budget
            q = _vec("q", q, nq) - phi
        try:
            Tq.dot(q, y)
        except (TypeError, ValueError):
            q = as_vector("q", q, nq)
            Tq.dot(q, y)
        if not _isfinite(y.item(nq)):
            as_vector("q", q, nq)
        # T^-T M T^-1 as one product with the Kronecker matrix on the row-major M
        M = _crba(self.model, self.data, qr).ravel().dot(self._KmassT)
        M.shape = (nq, nq)
        return M

    def coriolis_matrix(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> np.ndarray:
        """Coriolis matrix ``C(q, v)`` in Christoffel form, shape (nq, nq) (eq. 1.8).

        ``dM/dt - 2 C`` is skew-symmetric and ``C v`` is the velocity-product term.
        """
        qr, vr, _ = self._map_qv(q, v)
        return self._TinvT @ pin.computeCoriolisMatrix(self.model, self.data, qr, vr) @ self._Tinv

    def gravity(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Gravity vector ``g(q) = dU/dq``, shape (nq,) (eq. 1.10)."""
        qr = self._map_q(q)
        return self._TinvT.dot(pin.computeGeneralizedGravity(self.model, self.data, qr))

    def damping_matrix(self) -> np.ndarray:
        """Viscous damping matrix ``D``, shape (nq, nq) (eq. 1.9 for n = 3)."""
        return self._D_abs.copy()

    def nonlinear_effects(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> np.ndarray:
        """``h(q, v) = C(q, v) v + D v + g(q)``, shape (nq,)."""
        qr, vr, _ = self._map_qv(q, v)
        return self._TinvT.dot(pin.nonLinearEffects(self.model, self.data, qr, vr) - self._negd * vr)

    def forward_dynamics(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray, tau: float,
                         tau_ext: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
        """Accelerations for a cart force ``tau`` (eq. 1.6), shape (nq,).

        Parameters
        ----------
        q, v : array_like, shape (nq,)
        tau : float
            Cart force [N].
        tau_ext : array_like, shape (nq,), optional
            Additional generalised forces in absolute coordinates (disturbances).
        """
        nq = self.nq
        qr, vr, tr = self._map_qv(q, v)
        tr[0] = tr.item(0) + _num("tau", tau)
        if tau_ext is not None:
            tr += self._TT.dot(_vec("tau_ext", tau_ext, nq))
        return self._T.dot(_aba(self.model, self.data, qr, vr, tr, _WORLD))

    def inverse_dynamics(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray,
                         a: Sequence[float] | np.ndarray) -> np.ndarray:
        """Generalised forces ``M a + C v + D v + g`` in absolute coordinates, shape (nq,).

        The first component is the cart force; the others are the joint
        torques that would be needed (zero along a feasible motion).
        """
        qr, vr, _ = self._map_qv(q, v)
        ar = self._Tinv.dot(_vec("a", a, self.nq))
        return self._TinvT.dot(pin.rnea(self.model, self.data, qr, vr, ar) - self._negd * vr)

    def energy(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> float:
        """Total mechanical energy (kinetic + potential, zero height at the cart axis) [J]."""
        qr, vr, _ = self._map_qv(q, v)
        kin = pin.computeKineticEnergy(self.model, self.data, qr, vr)
        pot = pin.computePotentialEnergy(self.model, self.data, qr)
        return float(kin + pot)

    # ------------------------------------------------------------------ cart-acceleration input
    def _affine_in_force(self, qr: np.ndarray, vr: np.ndarray, tr: np.ndarray,
                         u: float) -> tuple[np.ndarray, np.ndarray, float]:
        """``(a(0), M^-1 e_0, f)`` in URDF coordinates: the cart force ``f`` that gives cart acceleration ``u``.

        ``tr`` are the other generalised forces (``-D vr``, plus disturbances).  The
        accelerations are affine in the cart force, ``a(f) = a(0) + f M^-1 e_0``, so
        ``f = (u - a_0(0)) / (M^-1)_00``: one ABA pass, the first row of ``M^-1`` (the
        first column: it is symmetric) from that pass, and no linear solve.
        """
        a = _aba(self.model, self.data, qr, vr, tr, _WORLD)
        m0 = _minv(self.model, self.data)[0]
        return a, m0, (u - a.item(0)) / m0.item(0)

    def _internal(self, qr: np.ndarray, vr: np.ndarray, u: float) -> np.ndarray:
        """Link accelerations (relative coordinates) for cart acceleration ``u`` (no validation)."""
        a, m0, f = self._affine_in_force(qr, vr, vr * self._negd, u)
        return a[1:] + f * m0[1:]

    def _internal_batch(self, Q: np.ndarray, V: np.ndarray, U: np.ndarray, derivatives: bool):
        """Link accelerations (and their Jacobians) at m points, absolute coordinates (no validation).

        Parameters
        ----------
        Q, V : ndarray, shape (m, nq)
            Absolute positions and velocities (the cart position does not enter).
        U : ndarray, shape (m,)
            Cart accelerations.

        Returns
        -------
        eta_dd : ndarray, shape (m, n_links)
        d_dq, d_dv : ndarray, shape (m, n_links, nq), or None without ``derivatives``
        d_du : ndarray, shape (m, n_links), or None
        """
        model, data, nq = self.model, self.data, self.nq
        m = Q.shape[0]
        Qr = (Q if self._phi_zero else Q - self._phi).dot(self._TinvT)
        Vr = V.dot(self._TinvT)
        Tr = Vr * self._negd
        A = np.empty((m, nq))
        M0 = np.empty((m, nq))
        aba, minv = pin.aba, pin.computeMinverse
        if not derivatives:
            for j in range(m):
                A[j] = aba(model, data, Qr[j], Vr[j], Tr[j], _WORLD)
                M0[j] = minv(model, data)[0]
            F = (U - A[:, 0]) / M0[:, 0]
            return (A[:, 1:] + F[:, None] * M0[:, 1:]).dot(self._L.T), None, None, None
        Dq = np.empty((m, nq, nq))
        Dv = np.empty((m, nq, nq))
        Mi = np.empty((m, nq, nq))
        abad = pin.computeABADerivatives
        for j in range(m):
            qj, vj, tj = Qr[j], Vr[j], Tr[j]
            a = aba(model, data, qj, vj, tj, _WORLD)
            m0 = minv(model, data)[0]
            f = (U[j] - a[0]) / m0[0]
            A[j] = a
            M0[j] = m0
            tj[0] += f
            Dq[j], Dv[j], Mi[j] = abad(model, data, qj, vj, tj)
        F = (U - A[:, 0]) / M0[:, 0]
        L = self._L
        acc = (A[:, 1:] + F[:, None] * M0[:, 1:]).dot(L.T)
        Dv += Mi * self._negd
        c = Mi[:, 1:, 0] / Mi[:, :1, 0]  # (m, n)
        dq = Dq[:, 1:] - c[:, :, None] * Dq[:, :1]
        dv = Dv[:, 1:] - c[:, :, None] * Dv[:, :1]
        return acc, L @ dq @ self._Tinv, L @ dv @ self._Tinv, c.dot(L.T)

    def internal_dynamics(self, eta: Sequence[float] | np.ndarray, eta_dot: Sequence[float] | np.ndarray,
                          u: float) -> np.ndarray:
        """Link accelerations for a cart acceleration ``u`` (eqs. 2.4-2.7), shape (n_links,).

        ``eta'' = beta_f(eta, eta') + beta_g(eta) u``; the cart position does not enter.
        """
        n = self.n_links
        Teq, yq, qr, off, Tev, yv, vr, tr = self._ebuf
        _rel("eta", eta, n, Teq, yq, off)
        _rel("eta_dot", eta_dot, n, Tev, yv, None)  # also tr = -D v_rel
        a, m0, f = self._affine_in_force(qr, vr, tr, _num("u", u))
        return self._LP0.dot(a + f * m0)  # [0 | L] drops the cart entry

    def dynamics(self, x: Sequence[float] | np.ndarray, u: float) -> np.ndarray:
        """State derivative for the cart-acceleration input, ``x' = f(x) + g(x) u`` (eq. 2.12), shape (nx,)."""
        nq = self.nq
        qr, vr, tr = self._map_x(x)
        u = _num("u", u)
        a, m0, f = self._affine_in_force(qr, vr, tr, u)
        out = np.empty(self.nx)
        self._T.dot(vr, out[:nq])
        self._T.dot(a + f * m0, out[nq:])
        out[nq] = u  # exact (the cart row of T is e_0)
        return out

    def linearize(self, x: Sequence[float] | np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians of :meth:`dynamics` from Pinocchio's analytic ABA derivatives (eqs. 2.14-2.16).

        Returns
        -------
        A : ndarray, shape (nx, nx)
        B : ndarray, shape (nx, 1)
        """
        # With w = M^-1 e_0 / (M^-1)_00 (w_0 = 1) and G = d a_rel / d x at the force realising a_0 = u,
        # the link rows of A are L (G - w G_0)[1:] = P G, P = [-L w[1:] | L], and B = [0; T w]; A is the
        # one product [[0, I], [0, 0], [P, 0]] [G; 0 I] of two work arrays (rank-one elimination of the cart row).
        model, data = self.model, self.data
        qr, vr, tr = self._map_x(x)
        _, m0, f = self._affine_in_force(qr, vr, tr, _num("u", u))
        m00 = m0.item(0)
        tr[0] = tr.item(0) + f
        G, G_top, P_left, P_col, w, w_flat = self._lin
        np.concatenate(_abad(model, data, qr, vr, tr), 1).dot(self._right_all, G_top)
        np.divide(m0, m00, w_flat)
        self._nLP0.dot(w_flat, P_col)
        return P_left.dot(G), self._Tpad.dot(w)

    def _jac_core(self, qr: np.ndarray, vr: np.ndarray, u: float, right: np.ndarray):
        """Link accelerations and their Jacobian (absolute coordinates, no validation) for :meth:`_link_jac`.

        ``right`` maps the relative state columns to the wanted absolute ones (``_right_links``).
        Returns ``(J, eta_dd, d eta_dd / du)``.

        With ``w = M^-1 e_0 / (M^-1)_00`` (so ``w_0 = 1``), the accelerations at the
        force realising ``a_0 = u`` are ``a + (u - a_0) w`` and, eliminating the
        cart row, ``d a_links = (H - w H_0)[1:]`` for the ABA derivatives ``H``.
        """
        model, data, LP0 = self.model, self.data, self._LP0
        tr = vr * self._negd
        a, m0, f = self._affine_in_force(qr, vr, tr, u)
        w = m0 / m0.item(0)
        acc = LP0.dot(a + f * m0)  # [0 | L] drops the cart entry
        tr[0] += f
        # [dq | dv - M^-1 D] right  =  [dq | dv | M^-1] [right; -D right_v]  (damping folded into one product)
        G = np.concatenate(pin.computeABADerivatives(model, data, qr, vr, tr), axis=1).dot(right)
        Lw = LP0.dot(w)  # = L c, c = w[1:]
        return LP0.dot(G) - Lw[:, None] * G[0], acc, Lw

    def _link_acc(self, eta: np.ndarray, eta_dot: np.ndarray, u: float) -> np.ndarray:
        """Link accelerations (absolute) for link angles/rates ``eta, eta_dot`` (n,) and cart acceleration u."""
        qr = self._Ti_links.dot(eta)
        if not self._phi_zero:
            qr -= self._q_off
        ar = self._internal(qr, self._Ti_links.dot(eta_dot), u)
        return self._L.dot(ar)

    def _link_jac(self, eta: np.ndarray, eta_dot: np.ndarray, u: float):
        """``(J (n, 2n), eta_dd (n,), d eta_dd/du (n,))``, J the Jacobian with respect to ``[eta, eta_dot]``."""
        qr = self._Ti_links.dot(eta)
        if not self._phi_zero:
            qr -= self._q_off
        return self._jac_core(qr, self._Ti_links.dot(eta_dot), u, self._right_links)

    def _linearize_acc(self, q: np.ndarray, v: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`linearize` at ``x = [q; v]``."""
        return self.linearize(np.concatenate((q, v)), u)

    def _linearize_acc_batch(self, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_linearize_acc` at m points: X (m, nx), U (m,) -> A (m, nx, nx), B (m, nx, 1) (no validation)."""
        nq, nx = self.nq, self.nx
        m = X.shape[0]
        _, dq, dv, du = self._internal_batch(X[:, :nq], X[:, nq:], U, True)
        A = np.zeros((m, nx, nx))
        A[:, :nq, nq:] = np.eye(nq)
        A[:, nq + 1:, :nq] = dq
        A[:, nq + 1:, nq:] = dv
        B = np.zeros((m, nx, 1))
        B[:, nq, 0] = 1.0
        B[:, nq + 1:, 0] = du
        return A, B

    def dynamics_force(self, x: Sequence[float] | np.ndarray, tau: float) -> np.ndarray:
        """State derivative for the cart-force input (eq. 1.6), shape (nx,)."""
        nq = self.nq
        qr, vr, tr = self._map_x(x)
        tr[0] = tr.item(0) + _num("tau", tau)
        out = np.empty(self.nx)
        self._T.dot(vr, out[:nq])
        self._T.dot(_aba(self.model, self.data, qr, vr, tr, _WORLD), out[nq:])
        return out

    def linearize_force(self, x: Sequence[float] | np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians of :meth:`dynamics_force` from Pinocchio's analytic ABA derivatives.

        Returns
        -------
        A : ndarray, shape (nx, nx)
        B : ndarray, shape (nx, 1)
        """
        nq, nx = self.nq, self.nx
        qr, vr, tr = self._map_x(x)
        tau = _num("tau", tau)
        tr[0] = tr.item(0) + tau
        # [dq | dv | M^-1] (Pinocchio's binding returns M^-1 symmetrised); G = d a_rel / d x with damping folded in
        H = np.concatenate(_abad(self.model, self.data, qr, vr, tr), 1)
        G, G_top = self._lin[:2]
        H.dot(self._right_all, G_top)
        B = self._Tpad.dot(H[0, 2 * nq:])
        B.shape = (nx, 1)
        return self._Af.dot(G), B  # [[0, I], [T, 0]] [G; 0 I]

    def cart_force(self, x: Sequence[float] | np.ndarray, u: float) -> float:
        """Cart force that produces cart acceleration ``u`` in state ``x`` (partial feedback linearisation)."""
        qr, vr, tr = self._map_x(x)
        return self._cart_force_rel(qr, vr, tr, _num("u", u))

    def _cart_force_rel(self, qr: np.ndarray, vr: np.ndarray, tr: np.ndarray, u: float) -> float:
        """Cart force for cart acceleration ``u`` in URDF coordinates, ``tr = -D vr`` (no validation)."""
        return self._affine_in_force(qr, vr, tr, u)[2]

    def _cart_force_fast(self, x: np.ndarray, u: float) -> float:
        """:meth:`cart_force` without validation (``x`` a float array of shape (nx,))."""
        Tx, y, qr, vr, tr, off = self._xbuf
        Tx.dot(x if off is None else x - off, y)
        return self._cart_force_rel(qr, vr, tr, u)

    def _cart_force_batch(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """:meth:`cart_force` at m states X (m, nx) and accelerations U (m,) (no validation), shape (m,)."""
        nq = self.nq
        Qr = (X[:, :nq] if self._phi_zero else X[:, :nq] - self._phi).dot(self._TinvT)
        Vr = X[:, nq:].dot(self._TinvT)
        negd = self._negd
        return np.array([self._cart_force_rel(q, v, v * negd, float(u)) for q, v, u in zip(Qr, Vr, np.asarray(U, float))])

    # ------------------------------------------------------------------ equilibria
    def upright_state(self, x_c: float = 0.0) -> np.ndarray:
        """State of the upright equilibrium (all theta = 0, at rest), shape (nx,)."""
        x = np.zeros(self.nx)
        x[0] = as_scalar("x_c", x_c)
        return x

    def hanging_state(self, x_c: float = 0.0) -> np.ndarray:
        """State of the hanging equilibrium (all theta = -pi, at rest), shape (nx,)."""
        x = self.upright_state(x_c)
        x[1:self.nq] = -np.pi
        return x

    def check_state(self, x: Any, name: str = "x") -> np.ndarray:
        """Validate a state: returns a float array of shape (nx,) or raises ShapeError/NonFiniteError."""
        return as_vector(name, x, self.nx)

    def check_states(self, X: Any, name: str = "X") -> np.ndarray:
        """Validate stacked states of shape (N, nx)."""
        X = np.asarray(X, dtype=float)
        if X.ndim != 2:
            raise ShapeError(f"{name} must have shape (N, {self.nx}), got shape {X.shape}")
        return as_array(name, X, (X.shape[0], self.nx))


def check_robot(value: Any, name: str = "robot") -> CartPendulum:
    """Return ``value`` if it is a :class:`CartPendulum`.

    Parameters
    ----------
    value : object
        The argument to check.
    name : str
        The argument's name, for the message.

    Returns
    -------
    CartPendulum
        ``value`` itself.

    Raises
    ------
    ArgumentError
        ``value`` is not a :class:`CartPendulum` (also a ``TypeError``); the
        message names the argument and the type given.  Every public entry point
        of the package raises this one class for a non-robot argument.
    """
    if not isinstance(value, CartPendulum):
        raise ArgumentError(f"{name} must be a CartPendulum, got {type(value).__name__}")
    return value
