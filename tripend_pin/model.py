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
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ._validate import as_array, as_scalar, as_vector, fast_number as _num, fast_vector as _vec
from .errors import ArgumentError, ShapeError, URDFError
from .kernels import CoordinateMaps, Kernels
from .loader import PlanarChain, load_chain
from .parameters import Parameters
from .urdf import generate_urdf, urdf_hash

__all__ = ["CartPendulum", "DEFAULT_URDF", "check_robot"]

DEFAULT_URDF = Path(__file__).resolve().parent.parent / "urdf" / "triple_pendulum_cart.urdf"
_KINDS = ("position", "velocity", "acceleration", "force")
_WORLD = pin.Convention.WORLD  # the faster ABA convention (same accelerations)


class _Workspaces(threading.local):
    """One :class:`Kernels` workspace per thread, made on the thread's first access."""

    def __init__(self, model: pin.Model, maps: CoordinateMaps) -> None:
        self.ws = Kernels(model, maps)


class CartPendulum:
    """An n-link pendulum on a cart, in absolute angles from the upward vertical.

    Build it with :meth:`default`, :meth:`from_parameters` or :meth:`from_urdf`.
    Generalised coordinates are ``q = [x_c, theta_1, ..., theta_n]`` (shape
    ``(nq,)``, ``nq = n_links + 1``), velocities ``v = dq/dt`` and the state
    ``x = [q; v]`` (shape ``(nx,)``, ``nx = 2 nq``).  The input is either the cart
    force ``tau`` [N] (eq. 1.6) or the cart acceleration ``u`` [m/s^2] (eq. 2.4).

    The validated methods below use a workspace (:class:`~tripend_pin.kernels.Kernels`:
    a Pinocchio ``Data`` and work arrays) per calling thread, so one robot can be
    shared between threads.  Loops that call the dynamics many times use
    :meth:`kernels` directly: the same computations, unchecked.

    Parameters
    ----------
    chain : PlanarChain
        The validated Pinocchio model and planar geometry
        (:func:`tripend_pin.loader.load_chain`); use the constructors above
        rather than calling the class directly.
    urdf : str
        The URDF text the model was built from (hashed into ``urdf_hash``).
    source : str
        Where the URDF came from (a path, or ``"generated:<preset>"``).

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
        self.urdf: str = urdf
        self.urdf_hash: str = urdf_hash(urdf)
        self.source: str = source
        n = len(chain.signs)
        self.n_links: int = n
        self.nq: int = n + 1
        self.nx: int = 2 * (n + 1)
        #: constant coordinate maps (read-only, shared by every workspace; see :mod:`tripend_pin.kernels`)
        self.maps: CoordinateMaps = CoordinateMaps(chain.signs, chain.phi, np.asarray(chain.model.damping, float),
                                                   np.asarray(chain.model.friction, float))
        self._local = _Workspaces(self.model, self.maps)
        self._square = (n + 1, n + 1)

    def kernels(self) -> Kernels:
        """A new workspace of this robot's unchecked kernels (own Pinocchio ``Data`` and work arrays).

        Returns
        -------
        Kernels
            See :mod:`tripend_pin.kernels` for the kernels and their contract.  Use
            one workspace per thread; the robot itself is shareable between threads.
        """
        return Kernels(self.model, self.maps)

    def workspace(self) -> Kernels:
        """The calling thread's workspace: the :class:`~tripend_pin.kernels.Kernels` the validated methods use.

        Created on a thread's first call and kept for that thread; use it only from
        that thread.  A controller that calls the unchecked kernels through it is as
        shareable between threads as the robot.
        """
        return self._local.ws

    @property
    def data(self) -> pin.Data:
        """The calling thread's Pinocchio ``Data`` (scratch of the validated methods)."""
        return self._local.ws.data

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "_local"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._local = _Workspaces(self.model, self.maps)

    # ------------------------------------------------------------------ construction
    @classmethod
    def default(cls) -> CartPendulum:
        """The bundled triple pendulum (``urdf/triple_pendulum_cart.urdf``, "adjusted" set)."""
        return cls.from_parameters(Parameters.preset("adjusted"))

    @classmethod
    def from_parameters(cls, params: Parameters, name: str = "triple_pendulum_cart") -> CartPendulum:
        """Generate the URDF of ``params`` (any ``n >= 1``) and load it.

        Parameters
        ----------
        params : Parameters
            Physical parameters; the robot's :attr:`parameters` are read back
            from the generated model and carry over ``params.name``.
        name : str, optional
            Name of the ``<robot>`` in the generated URDF.

        Returns
        -------
        CartPendulum
            A robot whose ``source`` is ``"generated:<params.name>"``.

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
    def from_urdf(cls, path: str | Path) -> CartPendulum:
        """Load any planar pendulum URDF (see :func:`tripend_pin.urdf.normalize_urdf`).

        A cart (prismatic joint) followed by a serial chain of revolute or
        continuous joints with parallel horizontal axes perpendicular to the
        cart axis; fixed joints, joint offsets along the axis, either axis sign
        and any link frame orientation are accepted.  A chain without a
        prismatic base is mounted on a default cart moving along ``z x n`` (``n``
        the first joint axis).

        Parameters
        ----------
        path : str or Path
            The URDF file (read as UTF-8).

        Returns
        -------
        CartPendulum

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
    def from_urdf_text(cls, text: str, source: str = "URDF text") -> CartPendulum:
        """Like :meth:`from_urdf` for URDF XML given as a string.

        Parameters
        ----------
        text : str
            URDF XML.
        source : str, optional
            Name of the text in error messages, kept as the robot's ``source``.

        Returns
        -------
        CartPendulum

        Raises
        ------
        URDFError
            ``text`` is not a string, or is not a planar cart-pendulum URDF.
        """
        if not isinstance(text, str):
            raise URDFError(f"{source}: URDF text must be a string, got {type(text).__name__}")
        return cls(load_chain(text, source), text, source)

    def with_parameters(self, **changes: Any) -> CartPendulum:
        """Return a new robot built from a regenerated URDF with some parameters changed.

        Keyword names are the fields of :class:`Parameters` (``l, a, m, J, d, m0,
        d0, g, x_max, v_max, u_max, f_max, c, c0``).  This robot is left untouched.

        Parameters
        ----------
        **changes : float or tuple of float
            New values of :class:`Parameters` fields (see :meth:`Parameters.replace`).

        Returns
        -------
        CartPendulum
            A robot generated by :meth:`from_parameters` (also for a robot loaded
            from a URDF: only the parameters read back from it carry over).

        Raises
        ------
        ParameterError
            An unknown field name or a non-physical value.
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
        m = self.maps
        if kind == "position":
            return m.Tinv @ (x - m.phi)
        if kind in ("velocity", "acceleration"):
            return m.Tinv @ x
        if kind == "force":
            return m.TT @ x
        raise ArgumentError(f"kind must be one of {_KINDS}, got {kind!r}")

    def to_absolute(self, value: Sequence[float] | np.ndarray, kind: str = "position") -> np.ndarray:
        """Inverse of :meth:`to_relative` (URDF joint coordinates -> report convention).

        Parameters
        ----------
        value : array_like, shape (nq,)
            Relative positions, velocities, accelerations or generalised forces.
        kind : {"position", "velocity", "acceleration", "force"}
            Positions apply ``T`` then add ``phi``; rates apply ``T``; forces apply ``T^-T``.

        Returns
        -------
        ndarray, shape (nq,)

        Raises
        ------
        ArgumentError
            Unknown ``kind``.
        """
        x = as_vector("value", value, self.nq)
        m = self.maps
        if kind == "position":
            return m.T @ x + m.phi
        if kind in ("velocity", "acceleration"):
            return m.T @ x
        if kind == "force":
            return m.TinvT @ x
        raise ArgumentError(f"kind must be one of {_KINDS}, got {kind!r}")

    # ------------------------------------------------------------------ dynamics terms
    def mass_matrix(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Inertia matrix ``M(q)``, shape (nq, nq) (eq. 1.7 for n = 3)."""
        k = self._local.ws
        # T^-T M T^-1 as one product with the Kronecker matrix on the row-major M
        M = pin.crba(k.model, k.data, k.checked_q(q)).ravel().dot(self.maps.Kmass)
        M.shape = self._square
        return M

    def coriolis_matrix(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> np.ndarray:
        """Coriolis matrix ``C(q, v)`` in Christoffel form, shape (nq, nq) (eq. 1.8).

        ``dM/dt - 2 C`` is skew-symmetric and ``C v`` is the velocity-product term.
        """
        k = self._local.ws
        qr, vr, _ = k.checked_qv(q, v)
        return self.maps.TinvT @ pin.computeCoriolisMatrix(k.model, k.data, qr, vr) @ self.maps.Tinv

    def gravity(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Gravity vector ``g(q) = dU/dq``, shape (nq,) (eq. 1.10)."""
        k = self._local.ws
        return self.maps.TinvT.dot(pin.computeGeneralizedGravity(k.model, k.data, k.checked_q(q)))

    def damping_matrix(self) -> np.ndarray:
        """Viscous damping matrix ``D``, shape (nq, nq) (eq. 1.9 for n = 3)."""
        return self.maps.D_abs.copy()

    def nonlinear_effects(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> np.ndarray:
        """``h(q, v) = C(q, v) v + D v + g(q)`` (plus the Coulomb friction, if any), shape (nq,)."""
        k = self._local.ws
        qr, vr, tr = k.checked_qv(q, v)
        return self.maps.TinvT.dot(pin.nonLinearEffects(k.model, k.data, qr, vr) - tr)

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
        k = self._local.ws
        qr, vr, tr = k.checked_qv(q, v)
        tr[0] = tr.item(0) + _num("tau", tau)
        if tau_ext is not None:
            tr += self.maps.TT.dot(_vec("tau_ext", tau_ext, self.nq))
        return self.maps.T.dot(pin.aba(k.model, k.data, qr, vr, tr, _WORLD))

    def inverse_dynamics(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray,
                         a: Sequence[float] | np.ndarray) -> np.ndarray:
        """Generalised forces ``M a + C v + D v + g`` (plus the Coulomb friction, if any), absolute, shape (nq,).

        The first component is the cart force; the others are the joint
        torques that would be needed (zero along a feasible motion).
        """
        k = self._local.ws
        qr, vr, tr = k.checked_qv(q, v)
        ar = self.maps.Tinv.dot(_vec("a", a, self.nq))
        return self.maps.TinvT.dot(pin.rnea(k.model, k.data, qr, vr, ar) - tr)

    def energy(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> float:
        """Total mechanical energy (kinetic + potential, zero height at the cart axis) [J]."""
        k = self._local.ws
        qr, vr, _ = k.checked_qv(q, v)
        kin = pin.computeKineticEnergy(k.model, k.data, qr, vr)
        pot = pin.computePotentialEnergy(k.model, k.data, qr)
        return float(kin + pot)

    # ------------------------------------------------------------------ cart-acceleration input
    def internal_dynamics(self, eta: Sequence[float] | np.ndarray, eta_dot: Sequence[float] | np.ndarray,
                          u: float) -> np.ndarray:
        """Link accelerations for a cart acceleration ``u`` (eqs. 2.4-2.7), shape (n_links,).

        ``eta'' = beta_f(eta, eta') + beta_g(eta) u``; the cart position does not enter.

        Parameters
        ----------
        eta : array_like, shape (n_links,)
            Absolute link angles [rad].
        eta_dot : array_like, shape (n_links,)
            Link angular velocities [rad/s].
        """
        k = self._local.ws
        qr, vr, tr = k.checked_eta(eta, eta_dot)
        a, m0, f = k.affine_in_force(qr, vr, tr, _num("u", u))
        return self.maps.LP0.dot(a + f * m0)  # [0 | L] drops the cart entry

    def dynamics(self, x: Sequence[float] | np.ndarray, u: float) -> np.ndarray:
        """State derivative for the cart-acceleration input, ``x' = f(x) + g(x) u`` (eq. 2.12), shape (nx,)."""
        nq, T = self.nq, self.maps.T
        k = self._local.ws
        qr, vr, tr = k.checked_x(x)
        u = _num("u", u)
        a, m0, f = k.affine_in_force(qr, vr, tr, u)
        out = np.empty(self.nx)
        T.dot(vr, out[:nq])
        T.dot(a + f * m0, out[nq:])
        out[nq] = u  # exact (the cart row of T is e_0)
        return out

    def linearize(self, x: Sequence[float] | np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians of :meth:`dynamics` from Pinocchio's analytic ABA derivatives (eqs. 2.14-2.16).

        Returns
        -------
        A : ndarray, shape (nx, nx)
        B : ndarray, shape (nx, 1)
        """
        k = self._local.ws
        qr, vr, tr = k.checked_x(x)
        return k.linearize_rel(qr, vr, tr, _num("u", u))

    def dynamics_force(self, x: Sequence[float] | np.ndarray, tau: float) -> np.ndarray:
        """State derivative for the cart-force input (eq. 1.6), shape (nx,)."""
        nq, T = self.nq, self.maps.T
        k = self._local.ws
        qr, vr, tr = k.checked_x(x)
        tr[0] = tr.item(0) + _num("tau", tau)
        out = np.empty(self.nx)
        T.dot(vr, out[:nq])
        T.dot(pin.aba(k.model, k.data, qr, vr, tr, _WORLD), out[nq:])
        return out

    def linearize_force(self, x: Sequence[float] | np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians of :meth:`dynamics_force` from Pinocchio's analytic ABA derivatives.

        Returns
        -------
        A : ndarray, shape (nx, nx)
        B : ndarray, shape (nx, 1)
        """
        k = self._local.ws
        qr, vr, tr = k.checked_x(x)
        tr[0] = tr.item(0) + _num("tau", tau)
        return k.linearize_force_rel(qr, vr, tr)

    def cart_force(self, x: Sequence[float] | np.ndarray, u: float) -> float:
        """Cart force that produces cart acceleration ``u`` in state ``x`` (partial feedback linearisation)."""
        k = self._local.ws
        qr, vr, tr = k.checked_x(x)
        return k.affine_in_force(qr, vr, tr, _num("u", u))[2]

    # ------------------------------------------------------------------ equilibria
    def upright_state(self, x_c: float = 0.0) -> np.ndarray:
        """State of the upright equilibrium (all theta = 0, at rest), shape (nx,).

        Parameters
        ----------
        x_c : float, optional
            Cart position [m].
        """
        x = np.zeros(self.nx)
        x[0] = as_scalar("x_c", x_c)
        return x

    def hanging_state(self, x_c: float = 0.0) -> np.ndarray:
        """State of the hanging equilibrium (all theta = -pi, at rest), shape (nx,).

        Parameters
        ----------
        x_c : float, optional
            Cart position [m].
        """
        x = self.upright_state(x_c)
        x[1:self.nq] = -np.pi
        return x

    def check_state(self, x: Any, name: str = "x") -> np.ndarray:
        """Validate a state: returns a float array of shape (nx,) or raises ShapeError/NonFiniteError.

        Parameters
        ----------
        name : str, optional
            Name of the argument in error messages.
        """
        return as_vector(name, x, self.nx)

    def check_states(self, X: Any, name: str = "X") -> np.ndarray:
        """Validate stacked states of shape (N, nx).

        Parameters
        ----------
        X : array_like, shape (N, nx)
            States, one per row.
        name : str, optional
            Name of the argument in error messages.

        Returns
        -------
        ndarray, shape (N, nx)

        Raises
        ------
        ShapeError
            ``X`` is not two-dimensional with ``nx`` columns.
        NonFiniteError
            ``X`` contains NaN or inf.
        """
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
