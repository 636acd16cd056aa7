"""The closed form of a planar chain on a cart that compiled code evaluates (absolute angles).

For link ``i`` (0-based here) with length ``l_i``, joint-to-CoM distance ``a_i``,
mass ``m_i``, inertia about the CoM ``J_i`` and relative joint damping ``d_i``, and
``mu_i = sum_{j > i} m_j`` the mass carried beyond it, the Euler-Lagrange model of
report eqs. 1.2-1.10 in the state ``x = [x_c, theta; x_c', theta']`` is
``M(q) a + b(q, v) = e_0 F`` with::

    M_00 = m_0 + sum m,     M_0i = -k_i cos(theta_i),      k_i = m_i a_i + l_i mu_i
    M_ii = J_i + m_i a_i^2 + l_i^2 mu_i,                   M_ij = L_ij cos(theta_i - theta_j)
    L_ij = l_min(i,j) k_max(i,j)   (i != j)
    b_0 = sum_i k_i sin(theta_i) w_i^2 + d_0 v_0
    b_i = sum_{j != i} L_ij sin(theta_i - theta_j) w_j^2 - g k_i sin(theta_i)
          + d_i (w_i - w_{i-1}) - d_{i+1} (w_{i+1} - w_i)      (w_{-1} = w_n = 0 terms dropped)
          + c_i s(w_i - w_{i-1}) - c_{i+1} s(w_{i+1} - w_i),    s(v) = tanh(v / v_eps)

(``c_i``, ``c_0`` the Coulomb friction with the smoothing velocity ``v_eps`` of
:mod:`tripend_pin.parameters`; ``b_0`` gets ``c_0 s(v_0)``; zero unless the robot has it).

With the cart acceleration ``u`` given, the link rows give the link accelerations
``M_ll a_l = -(M_l0 u + b_l)`` and the cart row the force
``F = M_00 u + M_0l a_l + b_0`` (partial feedback linearisation, report eq. 2.4).

:class:`ChainConstants` holds the constants; :meth:`ChainConstants.cart_force` is
the numpy twin of the compiled cart force, :meth:`ChainConstants.vector` the packed form
the compiled engine reads, and :func:`chain_constants` refuses a robot whose Pinocchio
model the closed form does not reproduce.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import RepresentationError
from ..model import CartPendulum, check_robot
from ..parameters import COULOMB_SMOOTHING

__all__ = ["ChainConstants", "chain_constants", "REPRESENTATION_TOL"]

#: Largest relative difference between the closed form's cart force and the robot's
#: (Pinocchio's) at the probe states for the robot to count as represented.
REPRESENTATION_TOL = 1e-9


@dataclass(frozen=True)
class ChainConstants:
    """Constants of the closed form (module docstring), all SI.

    Attributes
    ----------
    n_links : int
        Number of links ``n``.
    m_total : float
        ``M_00 = m_0 + sum m`` [kg].
    k : ndarray, shape (n,)
        Cart-coupling and gravity coefficients ``k_i`` [kg m].
    diag : ndarray, shape (n,)
        ``M_ii`` [kg m^2].
    L : ndarray, shape (n, n)
        Coupling ``L_ij`` (zero diagonal) [kg m^2].
    d : ndarray, shape (n,)
        Relative joint damping ``d_i`` [N m s/rad].
    d0 : float
        Cart damping [N s/m].
    g : float
        Gravitational acceleration [m/s^2].
    c : ndarray, shape (n,)
        Relative joint Coulomb friction ``c_i`` [N m] (zeros without it).
    c0 : float
        Cart Coulomb friction [N].
    v_eps : float
        Smoothing velocity of the Coulomb friction [rad/s, m/s].
    """

    n_links: int
    m_total: float
    k: np.ndarray
    diag: np.ndarray
    L: np.ndarray
    d: np.ndarray
    d0: float
    g: float
    c: np.ndarray
    c0: float
    v_eps: float = COULOMB_SMOOTHING

    def vector(self) -> np.ndarray:
        """The constants packed for the compiled engine: ``n, m_total, g, d0, c0, v_eps, k, diag, d, c, L``.

        Returns
        -------
        ndarray, shape (6 + 4 n + n^2,)
        """
        return np.concatenate([[self.n_links, self.m_total, self.g, self.d0, self.c0, self.v_eps],
                               self.k, self.diag, self.d, self.c, self.L.ravel()]).astype(float)

    def cart_force(self, x: np.ndarray, u: float) -> float:
        """Cart force giving cart acceleration ``u`` in state ``x`` (the generated C's arithmetic).

        Parameters
        ----------
        x : ndarray, shape (2 (n + 1),)
            State, report order, absolute angles.
        u : float
            Cart acceleration [m/s^2].

        Returns
        -------
        float
            Cart force [N].
        """
        n = self.n_links
        th, w = x[1:1 + n], x[2 + n:]
        M0 = -self.k * np.cos(th)
        D = th[:, None] - th[None, :]
        Mll = self.L * np.cos(D)
        Mll[np.diag_indices(n)] = self.diag
        b_l = (self.L * np.sin(D)) @ (w * w) - self.g * self.k * np.sin(th)
        rel = np.diff(np.concatenate([[0.0], w]))  # w_i - w_{i-1}
        b_l += self.d * rel
        b_l[:-1] -= self.d[1:] * rel[1:]
        sgn = np.tanh(rel * (1.0 / self.v_eps))
        b_l += self.c * sgn
        b_l[:-1] -= self.c[1:] * sgn[1:]
        b0 = float(np.sum(self.k * np.sin(th) * w * w) + self.d0 * x[n + 1]
                   + self.c0 * math.tanh(x[n + 1] * (1.0 / self.v_eps)))
        a_l = np.linalg.solve(Mll, -(M0 * u + b_l))
        return float(self.m_total * u + M0 @ a_l + b0)


def chain_constants(robot: CartPendulum, probes: int = 16, seed: int = 0) -> ChainConstants:
    """The closed-form constants of ``robot``, checked against its Pinocchio model.

    Parameters
    ----------
    robot : CartPendulum
        The controller's model.
    probes : int, optional
        Number of random states (seeded) at which the closed form's cart force is
        compared with :meth:`~tripend_pin.model.CartPendulum.cart_force`.
    seed : int, optional
        Seed of the probe states.

    Returns
    -------
    ChainConstants

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    RepresentationError
        The closed form differs from the robot's model by more than
        :data:`REPRESENTATION_TOL` (relative) at a probe state: the robot has a
        feature the compiled code cannot represent.
    """
    check_robot(robot)
    p = robot.parameters
    n = p.n_links
    m, l, a = np.array(p.m), np.array(p.l), np.array(p.a)
    mu = np.array([m[i + 1:].sum() for i in range(n)])
    k = m * a + l * mu
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            L[i, j] = L[j, i] = l[i] * k[j]
    c = ChainConstants(n_links=n, m_total=float(p.m0 + m.sum()), k=k, diag=np.array(p.J) + m * a * a + l * l * mu,
                       L=L, d=np.array(p.d, float), d0=float(p.d0), g=float(p.g),
                       c=np.array(p.c, float), c0=float(p.c0))
    rng = np.random.default_rng(seed)
    for _ in range(probes):
        x = np.concatenate([rng.uniform(-0.5, 0.5, 1), rng.uniform(-np.pi, np.pi, n), rng.uniform(-3.0, 3.0, n + 1)])
        u = float(rng.uniform(-20.0, 20.0))
        ref, mine = robot.cart_force(x, u), c.cart_force(x, u)
        if abs(mine - ref) > REPRESENTATION_TOL * max(1.0, abs(ref)):
            raise RepresentationError(f"the robot's model is not the planar chain's closed form that compiled and "
                                      f"generated code evaluate: cart force {ref:.12g} N (Pinocchio) against "
                                      f"{mine:.12g} N at x = "
                                      f"{np.round(x, 4).tolist()}, u = {u:.4g}; the closed form covers chains "
                                      f"described by Parameters (l, a, m, J, d, c, m0, d0, c0, g) only")
    return c
