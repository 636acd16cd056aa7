"""Closed-form baseline for the benchmarks: the report's Lagrangian derived with sympy and lambdified.

This is the approach of the reference paper's public notebooks, written for any
number of links: the centre-of-mass positions of eq. 1.2 (generalised to n
links), kinetic energy (1.3), potential energy (1.4) and Rayleigh dissipation
(1.5, plus the cart friction ``d0``) give

    M(q) = d^2 T / dv^2,    C(q, v) (Christoffel symbols of M),    g(q) = dU/dq,    D = d^2 R / dv^2,

all derived symbolically with the numeric parameters substituted, then turned
into numpy functions by :func:`sympy.lambdify` (with common-subexpression
elimination).  Forward dynamics solves ``M a = B tau - C v - D v - g`` with
:func:`numpy.linalg.solve`.  Linearisations use the *symbolic* Jacobians of the
residual ``r(q, v, a) = M(q) a + C(q, v) v + D v + g(q)`` (lambdified as well):
``da/dz = -M^-1 dr/dz`` at the solution ``a`` (implicit-function form, which is
exact and much smaller than differentiating ``M^-1 (...)`` symbolically).

Coordinates are the report's: ``q = [x_c, theta_1..theta_n]`` (absolute angles
from the upward vertical, positive counter-clockwise), ``x = [q; v]``, input the
cart force ``tau`` or the cart acceleration ``u``.  Requires ``sympy`` (the
``bench`` extra); only the benchmarks and ``tests/test_benchmarks.py`` use it.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import sympy as sp

from tripend_pin import Parameters

__all__ = ["SympyModel"]


def _numeric(f: Callable, shape: tuple[int, ...]) -> Callable[..., np.ndarray]:
    """Wrap a lambdified matrix function so that it returns a float array of ``shape``."""

    def g(*args: np.ndarray) -> np.ndarray:
        return np.asarray(f(*args), dtype=float).reshape(shape)

    return g


class SympyModel:
    """Lagrangian model of an n-link pendulum on a cart, derived with sympy (see module docstring).

    Parameters
    ----------
    params : Parameters
        Physical parameters (substituted as numbers before lambdification).

    Attributes
    ----------
    n_links, nq, nx : int
    derivation_time : float
        Seconds spent deriving and lambdifying.
    """

    def __init__(self, params: Parameters) -> None:
        t0 = time.perf_counter()
        n = params.n_links
        self.n_links, self.nq, self.nx = n, n + 1, 2 * (n + 1)
        nq = self.nq
        q = sp.Matrix(sp.symbols(f"q0:{nq}", real=True))
        v = sp.Matrix(sp.symbols(f"v0:{nq}", real=True))
        a = sp.Matrix(sp.symbols(f"a0:{nq}", real=True))
        x_c, th = q[0], q[1:]
        xd, thd = v[0], v[1:]
        l, r, m, J, d = ([sp.Float(float(val)) for val in getattr(params, k)] for k in ("l", "a", "m", "J", "d"))
        m0, d0, g0 = sp.Float(float(params.m0)), sp.Float(float(params.d0)), sp.Float(float(params.g))
        # eq. 1.2 for n links: joint i sits at the end of links 1..i-1, the CoM at r_i along link i
        T = m0 * xd ** 2 / 2
        U = sp.Integer(0)
        px, py = x_c, sp.Integer(0)
        for i in range(n):
            cx = px - r[i] * sp.sin(th[i])
            cy = py + r[i] * sp.cos(th[i])
            cxd = sum(sp.diff(cx, qi) * vi for qi, vi in zip(q, v))
            cyd = sum(sp.diff(cy, qi) * vi for qi, vi in zip(q, v))
            T += (m[i] * (cxd ** 2 + cyd ** 2) + J[i] * thd[i] ** 2) / 2  # eq. 1.3
            U += m[i] * g0 * cy  # eq. 1.4 with G_0 = [0, -g_0]
            px, py = px - l[i] * sp.sin(th[i]), py + l[i] * sp.cos(th[i])
        R = d0 * xd ** 2 / 2 + d[0] * thd[0] ** 2 / 2  # eq. 1.5 (+ cart friction)
        for i in range(1, n):
            R += d[i] * (thd[i] - thd[i - 1]) ** 2 / 2
        M = sp.hessian(T, list(v)).applyfunc(sp.simplify)
        D = sp.hessian(R, list(v))
        G = sp.Matrix([sp.diff(U, qi) for qi in q])
        C = sp.zeros(nq, nq)
        for k in range(nq):
            for j in range(nq):
                C[k, j] = sum((sp.diff(M[k, j], q[i]) + sp.diff(M[k, i], q[j]) - sp.diff(M[i, j], q[k])) * v[i] / 2
                              for i in range(nq))
        h = C * v + D * v + G  # C v + D v + g
        res = M * a + h  # residual of eq. 1.6 without the input
        self._D = np.asarray(D.tolist(), dtype=float)
        args_q, args_qv, args_qva = (list(q),), (list(q), list(v)), (list(q), list(v), list(a))
        self._M = _numeric(sp.lambdify(args_q, M, modules="numpy", cse=True), (nq, nq))
        self._C = _numeric(sp.lambdify(args_qv, C, modules="numpy", cse=True), (nq, nq))
        self._g = _numeric(sp.lambdify(args_q, G, modules="numpy", cse=True), (nq,))
        self._h = _numeric(sp.lambdify(args_qv, h, modules="numpy", cse=True), (nq,))
        self._dr = _numeric(sp.lambdify(args_qva, res.jacobian(list(q)).row_join(h.jacobian(list(v))),
                                        modules="numpy", cse=True), (nq, 2 * nq))
        self.derivation_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ terms
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)``, shape (nq, nq)."""
        return self._M(q)

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``C(q, v)`` (Christoffel form), shape (nq, nq)."""
        return self._C(q, v)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``g(q)``, shape (nq,)."""
        return self._g(q)

    def damping_matrix(self) -> np.ndarray:
        """``D``, shape (nq, nq)."""
        return self._D.copy()

    # ------------------------------------------------------------------ dynamics
    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: float) -> np.ndarray:
        """Accelerations for the cart force ``tau`` (eq. 1.6), shape (nq,)."""
        rhs = -self._h(q, v)
        rhs[0] += tau
        return np.linalg.solve(self._M(q), rhs)

    def linearize_force(self, x: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """``(A (nx, nx), B (nx, 1))`` of ``x' = [v; a(q, v, tau)]``."""
        nq = self.nq
        q, v = x[:nq], x[nq:]
        M = self._M(q)
        rhs = -self._h(q, v)
        rhs[0] += tau
        acc = np.linalg.solve(M, rhs)
        rhs_all = np.empty((nq, 2 * nq + 1))
        rhs_all[:, :2 * nq] = -self._dr(q, v, acc)
        rhs_all[:, 2 * nq] = 0.0
        rhs_all[0, 2 * nq] = 1.0
        sol = np.linalg.solve(M, rhs_all)
        A = np.zeros((self.nx, self.nx))
        A[:nq, nq:] = np.eye(nq)
        A[nq:] = sol[:, :2 * nq]
        B = np.zeros((self.nx, 1))
        B[nq:, 0] = sol[:, 2 * nq]
        return A, B

    def internal_dynamics(self, eta: np.ndarray, eta_dot: np.ndarray, u: float) -> np.ndarray:
        """Link accelerations for the cart acceleration ``u`` (eqs. 2.4-2.7), shape (n_links,)."""
        q = np.concatenate([[0.0], eta])
        v = np.concatenate([[0.0], eta_dot])
        M = self._M(q)
        h = self._h(q, v)
        return np.linalg.solve(M[1:, 1:], -(h[1:] + M[1:, 0] * u))

    def dynamics(self, x: np.ndarray, u: float) -> np.ndarray:
        """``x' = [v; u; eta'']`` for the cart-acceleration input, shape (nx,)."""
        nq = self.nq
        acc = self.internal_dynamics(x[1:nq], x[nq + 1:], u)
        return np.concatenate([x[nq:], [u], acc])

    def linearize(self, x: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        """``(A (nx, nx), B (nx, 1))`` of :meth:`dynamics` (the TV-LQR linearisation, eqs. 2.14-2.16)."""
        nq = self.nq
        q, v = x[:nq], x[nq:]
        M = self._M(q)
        h = self._h(q, v)
        Muu = M[1:, 1:]
        acc = np.empty(nq)
        acc[0] = u
        acc[1:] = np.linalg.solve(Muu, -(h[1:] + M[1:, 0] * u))
        dr = self._dr(q, v, acc)[1:]  # link rows of dr/d[q, v] at the full acceleration
        rhs_all = np.empty((nq - 1, 2 * nq + 1))
        rhs_all[:, :2 * nq] = -dr
        rhs_all[:, 2 * nq] = -M[1:, 0]
        sol = np.linalg.solve(Muu, rhs_all)
        A = np.zeros((self.nx, self.nx))
        A[:nq, nq:] = np.eye(nq)
        A[nq + 1:] = sol[:, :2 * nq]
        B = np.zeros((self.nx, 1))
        B[nq, 0] = 1.0
        B[nq + 1:, 0] = sol[:, 2 * nq]
        return A, B
