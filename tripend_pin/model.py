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
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pinocchio as pin

from ._validate import as_array, as_scalar, as_vector
from .errors import ShapeError, URDFError
from .loader import PlanarChain, load_chain
from .parameters import Parameters
from .state import join_state, split_state
from .urdf import generate_urdf, urdf_hash

__all__ = ["CartPendulum", "DEFAULT_URDF"]

DEFAULT_URDF = Path(__file__).resolve().parent.parent / "urdf" / "triple_pendulum_cart.urdf"
_KINDS = ("position", "velocity", "acceleration", "force")


class CartPendulum:
    """An n-link pendulum on a cart, in absolute angles from the upward vertical.

    Build it with :meth:`default`, :meth:`from_parameters` or :meth:`from_urdf`.
    Generalised coordinates are ``q = [x_c, theta_1, ..., theta_n]`` (shape
    ``(nq,)``, ``nq = n_links + 1``), velocities ``v = dq/dt`` and the state
    ``x = [q; v]`` (shape ``(nx,)``, ``nx = 2 nq``).  The input is either the cart
    force ``tau`` [N] (eq. 1.6) or the cart acceleration ``u`` [m/s^2] (eq. 2.4).

    The object owns one Pinocchio ``Data`` as scratch space: use one robot per
    thread (process pools are fine).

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
        self._phi = np.concatenate([[0.0], chain.phi])
        self._D_rel = np.diag(np.asarray(chain.model.damping, float))
        self._D_abs = self._TinvT @ self._D_rel @ self._Tinv
        self._zeros_nq = np.zeros(self.nq)

    # ------------------------------------------------------------------ construction
    @classmethod
    def default(cls) -> "CartPendulum":
        """The bundled triple pendulum (``urdf/triple_pendulum_cart.urdf``, "adjusted" set)."""
        return cls.from_parameters(Parameters.preset("adjusted"))

    @classmethod
    def from_parameters(cls, params: Parameters, name: str = "triple_pendulum_cart") -> "CartPendulum":
        """Generate the URDF of ``params`` (any ``n >= 1``) and load it."""
        if not isinstance(params, Parameters):
            raise TypeError(f"params must be a Parameters instance, got {type(params).__name__}")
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
        return self._Tinv @ (q - self._phi)

    def to_relative(self, value: Sequence[float] | np.ndarray, kind: str = "position") -> np.ndarray:
        """Map a vector from the report's absolute convention to URDF joint coordinates.

        Parameters
        ----------
        value : array_like, shape (nq,)
            Positions ``[x_c, theta]``, velocities, accelerations or generalised forces.
        kind : {"position", "velocity", "acceleration", "force"}
            Positions subtract ``phi`` then apply ``T^-1``; rates apply ``T^-1``;
            forces apply ``T^T`` (power is invariant: ``tau_rel . v_rel = tau_abs . v_abs``).
        """
        x = as_vector("value", value, self.nq)
        if kind == "position":
            return self._pin_q(x)
        if kind in ("velocity", "acceleration"):
            return self._Tinv @ x
        if kind == "force":
            return self._T.T @ x
        raise ValueError(f"kind must be one of {_KINDS}, got {kind!r}")

    def to_absolute(self, value: Sequence[float] | np.ndarray, kind: str = "position") -> np.ndarray:
        """Inverse of :meth:`to_relative` (URDF joint coordinates -> report convention)."""
        x = as_vector("value", value, self.nq)
        if kind == "position":
            return self._T @ x + self._phi
        if kind in ("velocity", "acceleration"):
            return self._T @ x
        if kind == "force":
            return self._TinvT @ x
        raise ValueError(f"kind must be one of {_KINDS}, got {kind!r}")

    def _qv(self, q: Any, v: Any) -> tuple[np.ndarray, np.ndarray]:
        return self._pin_q(as_vector("q", q, self.nq)), self._Tinv @ as_vector("v", v, self.nq)

    # ------------------------------------------------------------------ dynamics terms
    def mass_matrix(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Inertia matrix ``M(q)``, shape (nq, nq) (eq. 1.7 for n = 3)."""
        qr = self._pin_q(as_vector("q", q, self.nq))
        return self._TinvT @ pin.crba(self.model, self.data, qr) @ self._Tinv

    def coriolis_matrix(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> np.ndarray:
        """Coriolis matrix ``C(q, v)`` in Christoffel form, shape (nq, nq) (eq. 1.8).

        ``dM/dt - 2 C`` is skew-symmetric and ``C v`` is the velocity-product term.
        """
        qr, vr = self._qv(q, v)
        return self._TinvT @ pin.computeCoriolisMatrix(self.model, self.data, qr, vr) @ self._Tinv

    def gravity(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Gravity vector ``g(q) = dU/dq``, shape (nq,) (eq. 1.10)."""
        qr = self._pin_q(as_vector("q", q, self.nq))
        return self._TinvT @ pin.computeGeneralizedGravity(self.model, self.data, qr)

    def damping_matrix(self) -> np.ndarray:
        """Viscous damping matrix ``D``, shape (nq, nq) (eq. 1.9 for n = 3)."""
        return self._D_abs.copy()

    def nonlinear_effects(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> np.ndarray:
        """``h(q, v) = C(q, v) v + D v + g(q)``, shape (nq,)."""
        qr, vr = self._qv(q, v)
        return self._TinvT @ (pin.nonLinearEffects(self.model, self.data, qr, vr) + self._D_rel @ vr)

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
        qr, vr = self._qv(q, v)
        tr = -self._D_rel @ vr
        tr[0] += as_scalar("tau", tau)
        if tau_ext is not None:
            tr += self._T.T @ as_vector("tau_ext", tau_ext, self.nq)
        return self._T @ pin.aba(self.model, self.data, qr, vr, tr)

    def inverse_dynamics(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray,
                         a: Sequence[float] | np.ndarray) -> np.ndarray:
        """Generalised forces ``M a + C v + D v + g`` in absolute coordinates, shape (nq,).

        The first component is the cart force; the others are the joint
        torques that would be needed (zero along a feasible motion).
        """
        qr, vr = self._qv(q, v)
        ar = self._Tinv @ as_vector("a", a, self.nq)
        return self._TinvT @ (pin.rnea(self.model, self.data, qr, vr, ar) + self._D_rel @ vr)

    def energy(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> float:
        """Total mechanical energy (kinetic + potential, zero height at the cart axis) [J]."""
        qr, vr = self._qv(q, v)
        kin = pin.computeKineticEnergy(self.model, self.data, qr, vr)
        pot = pin.computePotentialEnergy(self.model, self.data, qr)
        return float(kin + pot)

    # ------------------------------------------------------------------ cart-acceleration input
    def _internal(self, qr: np.ndarray, vr: np.ndarray, u: float, derivatives: bool):
        """Link accelerations (relative coordinates) for cart acceleration u; optional derivatives."""
        a = self._zeros_nq.copy()
        a[0] = u
        M = pin.crba(self.model, self.data, qr)
        h = pin.rnea(self.model, self.data, qr, vr, a) + self._D_rel @ vr
        Muu = M[1:, 1:]
        ar = -np.linalg.solve(Muu, h[1:])
        if not derivatives:
            return ar, None
        a[1:] = ar
        dq, dv, _ = pin.computeRNEADerivatives(self.model, self.data, qr, vr, a)
        dv = dv + self._D_rel
        rhs = np.column_stack([dq[1:], dv[1:], M[1:, 0]])
        return ar, -np.linalg.solve(Muu, rhs)

    def internal_dynamics(self, eta: Sequence[float] | np.ndarray, eta_dot: Sequence[float] | np.ndarray,
                          u: float) -> np.ndarray:
        """Link accelerations for a cart acceleration ``u`` (eqs. 2.4-2.7), shape (n_links,).

        ``eta'' = beta_f(eta, eta') + beta_g(eta) u``; the cart position does not enter.
        """
        n = self.n_links
        q = np.zeros(self.nq)
        v = np.zeros(self.nq)
        q[1:] = as_vector("eta", eta, n)
        v[1:] = as_vector("eta_dot", eta_dot, n)
        ar, _ = self._internal(self._pin_q(q), self._Tinv @ v, as_scalar("u", u), False)
        return self._T[1:, 1:] @ ar

    def dynamics(self, x: Sequence[float] | np.ndarray, u: float) -> np.ndarray:
        """State derivative for the cart-acceleration input, ``x' = f(x) + g(x) u`` (eq. 2.12), shape (nx,)."""
        q, v = split_state(as_vector("x", x, self.nx))
        ar, _ = self._internal(self._pin_q(q), self._Tinv @ v, as_scalar("u", u), False)
        acc = np.empty(self.nq)
        acc[0] = u
        acc[1:] = self._T[1:, 1:] @ ar
        return join_state(v, acc)

    def linearize(self, x: Sequence[float] | np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians of :meth:`dynamics` from Pinocchio's analytic RNEA derivatives (eqs. 2.14-2.16).

        Returns
        -------
        A : ndarray, shape (nx, nx)
        B : ndarray, shape (nx, 1)
        """
        q, v = split_state(as_vector("x", x, self.nx))
        return self._linearize_acc(q, v, as_scalar("u", u))

    def _internal_jac(self, q: np.ndarray, v: np.ndarray, u: float):
        """Link accelerations and their Jacobians in absolute coordinates (no validation).

        Returns ``(eta_dd (n,), d/dq (n, nq), d/dv (n, nq), d/du (n,))``.
        """
        ar, d = self._internal(self._pin_q(q), self._Tinv @ v, u, True)
        L = self._T[1:, 1:]
        nq = self.nq
        return L @ ar, L @ d[:, :nq] @ self._Tinv, L @ d[:, nq:2 * nq] @ self._Tinv, L @ d[:, 2 * nq]

    def _linearize_acc(self, q: np.ndarray, v: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        nq = self.nq
        _, dq, dv, du = self._internal_jac(q, v, u)
        A = np.zeros((self.nx, self.nx))
        A[:nq, nq:] = np.eye(nq)
        A[nq + 1:, :nq] = dq
        A[nq + 1:, nq:] = dv
        B = np.zeros((self.nx, 1))
        B[nq, 0] = 1.0
        B[nq + 1:, 0] = du
        return A, B

    def dynamics_force(self, x: Sequence[float] | np.ndarray, tau: float) -> np.ndarray:
        """State derivative for the cart-force input (eq. 1.6), shape (nx,)."""
        q, v = split_state(as_vector("x", x, self.nx))
        return join_state(v, self.forward_dynamics(q, v, tau))

    def linearize_force(self, x: Sequence[float] | np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians of :meth:`dynamics_force` from Pinocchio's analytic ABA derivatives.

        Returns
        -------
        A : ndarray, shape (nx, nx)
        B : ndarray, shape (nx, 1)
        """
        q, v = split_state(as_vector("x", x, self.nx))
        qr, vr = self._pin_q(q), self._Tinv @ v
        tr = -self._D_rel @ vr
        tr[0] += as_scalar("tau", tau)
        ddq_dq, ddq_dv, Minv = pin.computeABADerivatives(self.model, self.data, qr, vr, tr)
        Minv = np.triu(Minv) + np.triu(Minv, 1).T
        nq = self.nq
        A = np.zeros((self.nx, self.nx))
        A[:nq, nq:] = np.eye(nq)
        A[nq:, :nq] = self._T @ ddq_dq @ self._Tinv
        A[nq:, nq:] = self._T @ (ddq_dv - Minv @ self._D_rel) @ self._Tinv
        B = np.zeros((self.nx, 1))
        B[nq:, 0] = self._T @ Minv[:, 0]
        return A, B

    def cart_force(self, x: Sequence[float] | np.ndarray, u: float) -> float:
        """Cart force that produces cart acceleration ``u`` in state ``x`` (partial feedback linearisation)."""
        q, v = split_state(as_vector("x", x, self.nx))
        qr, vr = self._pin_q(q), self._Tinv @ v
        ar, _ = self._internal(qr, vr, as_scalar("u", u), False)
        a = np.concatenate([[u], ar])
        return float(pin.rnea(self.model, self.data, qr, vr, a)[0] + self._D_rel[0] @ vr)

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
