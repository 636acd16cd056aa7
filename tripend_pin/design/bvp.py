"""Manoeuvre design by a two-point boundary value problem (report section 2.1).

The links' internal dynamics (eq. 2.9), ``eta'' = beta_f(eta, eta') + beta_g(eta) u(t, p)``
with the cart acceleration ``u`` of a :class:`~tripend_pin.design.series.CartSeries`, is
solved by :func:`scipy.integrate.solve_bvp` for the free series parameters ``p``
with the analytic Jacobian (``fun_jac`` including d/dp) from Pinocchio's RNEA
derivatives.  The solution is then polished by Newton's method on multiple
shooting (variational equations, same analytic Jacobians) so that the
feedforward ``u*(t)`` drives the full model onto the end state to near machine
precision (eq. 2.11, :meth:`Maneuver.verify`).  docs/design.md has the details.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.integrate import solve_bvp, solve_ivp

from .._validate import as_array, as_count, as_scalar, as_vector, positive
from ..errors import ArgumentError, DesignError, ParameterError
from ..kernels import Kernels
from ..model import CartPendulum, check_robot
from .maneuver import Maneuver
from .series import BASES, CartSeries

__all__ = ["design", "BVPOptions", "continuation_step", "BVPProblem", "initial_mesh", "shooting_nodes",
           "shooting_residual", "shooting_newton", "two_sided_reference", "segment_path", "dense_reference"]


def _node_terms(kernels: Kernels, y: np.ndarray, u: np.ndarray, jac: bool):
    """Link accelerations (and Jacobians) at every mesh node; y (2n, m), u (m,).

    Returns ``acc (n, m)``, ``dy (n, 2n, m)`` and ``du (n, m)`` (None without ``jac``);
    one Pinocchio pass per node (:meth:`Kernels.link_accelerations`), the rest vectorised.
    """
    n, nq = kernels.n_links, kernels.nq
    m = y.shape[1]
    Q = np.zeros((m, nq))
    V = np.zeros((m, nq))
    Q[:, 1:] = y[:n].T
    V[:, 1:] = y[n:].T
    acc, dq, dv, du = kernels.link_accelerations(Q, V, np.asarray(u, float), jac)
    if not jac:
        return acc.T, None, None
    dy = np.empty((n, 2 * n, m))
    dy[:, :n] = np.moveaxis(dq[:, :, 1:], 0, 2)
    dy[:, n:] = np.moveaxis(dv[:, :, 1:], 0, 2)
    return acc.T, dy, du.T


@dataclasses.dataclass(frozen=True)
class BVPOptions:
    """Settings of the BVP solver of :func:`design` (validated on construction).

    Attributes
    ----------
    nodes : int
        Initial number of mesh nodes (linear interpolation of the boundary states), >= 3.
    tol : float
        :func:`scipy.integrate.solve_bvp` relative residual tolerance, > 0.
    max_nodes : int
        :func:`scipy.integrate.solve_bvp` mesh limit, >= ``nodes``.
    polish : bool
        Refine ``p`` by Newton's method on multiple shooting so that the forward
        simulation meets the end state (recommended).
    allow_unconverged : bool
        Return the unconverged result (``success=False``) instead of raising.

    Raises
    ------
    ParameterError
        A count or tolerance out of range.
    """

    nodes: int = 51
    tol: float = 1e-6
    max_nodes: int = 50000
    polish: bool = True
    allow_unconverged: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", as_count("nodes", self.nodes, 3))
        object.__setattr__(self, "tol", positive("tol", self.tol))
        object.__setattr__(self, "max_nodes", as_count("max_nodes", self.max_nodes, self.nodes))
        object.__setattr__(self, "polish", bool(self.polish))
        object.__setattr__(self, "allow_unconverged", bool(self.allow_unconverged))


class BVPProblem:
    """The BVP of one design in :func:`scipy.integrate.solve_bvp`'s form.

    The state is ``y = [eta; eta_dot]`` (shape (2n,), absolute link angles and
    rates); the unknown parameters ``p`` are the free coefficients of ``series``.

    Parameters
    ----------
    robot : CartPendulum
        Model of the internal dynamics.
    series : CartSeries
        Cart-acceleration series ``u(t, p)``.
    ya, yb : ndarray, shape (2n,)
        Boundary states at ``t = 0`` and ``t = series.duration``.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.

    Notes
    -----
    :meth:`fun` / :meth:`fun_jac` / :meth:`bc` / :meth:`bc_jac` take mesh arrays
    (``t`` (m,), ``y`` (2n, m)); :meth:`rhs` and :meth:`flow` integrate one trajectory
    for fixed ``p``.  The Jacobians are analytic (Pinocchio's ABA derivatives through
    :meth:`tripend_pin.kernels.Kernels.link_accelerations`).
    """

    def __init__(self, robot: CartPendulum, series: CartSeries, ya: np.ndarray, yb: np.ndarray) -> None:
        check_robot(robot)
        self.robot, self.series, self.ya, self.yb = robot, series, ya, yb
        self.n = robot.n_links
        self.kernels = robot.kernels()  # this problem's own workspace

    def fun(self, t: np.ndarray, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Right-hand side ``dy/dt = [eta_dot; eta'']`` at the mesh nodes (eq. 2.9).

        Parameters
        ----------
        t : ndarray, shape (m,)
            Mesh times [s].
        y : ndarray, shape (2n, m)
            Link states at the nodes.
        p : ndarray, shape (k,)
            Free series parameters.

        Returns
        -------
        ndarray, shape (2n, m)
            ``dy/dt`` at the nodes.
        """
        u = self.series.evaluate(t, p, 2)
        acc, _, _ = _node_terms(self.kernels, y, u, False)
        return np.vstack([y[self.n:], acc])

    def fun_jac(self, t: np.ndarray, y: np.ndarray, p: np.ndarray):
        """Analytic Jacobians of :meth:`fun` in ``y`` and ``p``.

        Parameters
        ----------
        t : ndarray, shape (m,)
            Mesh times [s].
        y : ndarray, shape (2n, m)
            Link states at the nodes.
        p : ndarray, shape (k,)
            Free series parameters.

        Returns
        -------
        df_dy : ndarray, shape (2n, 2n, m)
            ``d fun / d y`` at each node.
        df_dp : ndarray, shape (2n, k, m)
            ``d fun / d p`` at each node.
        """
        n, m, k = self.n, y.shape[1], len(p)
        u = self.series.evaluate(t, p, 2)
        _, dy, du = _node_terms(self.kernels, y, u, True)
        df_dy = np.zeros((2 * n, 2 * n, m))
        df_dy[:n, n:, :] = np.eye(n)[:, :, None]
        df_dy[n:] = dy
        G = self.series.acceleration_jacobian(t)  # (m, k)
        df_dp = np.zeros((2 * n, k, m))
        df_dp[n:] = du[:, None, :] * G.T[None, :, :]
        return df_dy, df_dp

    def bc(self, ya: np.ndarray, yb: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Boundary residuals ``[ya - self.ya; yb - self.yb]``.

        Parameters
        ----------
        ya, yb : ndarray, shape (2n,)
            Link states at ``t = 0`` and ``t = T``.
        p : ndarray, shape (k,)
            Free series parameters (unused: the cart's conditions hold by construction).

        Returns
        -------
        ndarray, shape (4n,)
            The residuals.
        """
        return np.concatenate([ya - self.ya, yb - self.yb])

    def bc_jac(self, ya: np.ndarray, yb: np.ndarray, p: np.ndarray):
        """Jacobians of :meth:`bc` (constant).

        Parameters
        ----------
        ya, yb : ndarray, shape (2n,)
            Link states at ``t = 0`` and ``t = T``.
        p : ndarray, shape (k,)
            Free series parameters.

        Returns
        -------
        dbc_dya, dbc_dyb : ndarray, shape (4n, 2n)
            ``[I; 0]`` and ``[0; I]``.
        dbc_dp : ndarray, shape (4n, k)
            Zero.
        """
        N = 2 * self.n
        I, Z = np.eye(N), np.zeros((N, N))
        return np.vstack([I, Z]), np.vstack([Z, I]), np.zeros((2 * N, len(p)))

    # ---- scalar right-hand sides for the integrators (one point per call)
    def rhs(self, p: np.ndarray):
        """``(t, y) -> dy/dt`` for fixed ``p`` (y of shape (2n,)), for :func:`scipy.integrate.solve_ivp`.

        Parameters
        ----------
        p : ndarray, shape (k,)
            Free series parameters.

        Returns
        -------
        callable
            ``f(t, y)`` returning ``dy/dt``, shape (2n,).
        """
        w, a, _, sine = self.series.acceleration_kernel(p)
        link_acc, n = self.kernels.link_acceleration, self.n
        trig = np.sin if sine else np.cos

        def f(t: float, y: np.ndarray) -> np.ndarray:
            return np.concatenate((y[n:], link_acc(y[:n], y[n:], float(a.dot(trig(w * t))))))

        return f

    # ---- shooting with variational equations (polish)
    def flow(self, t0: float, t1: float, y0: np.ndarray, p: np.ndarray, rtol: float = 1e-12):
        """State at t1 from y0 at t0, with sensitivities d/dy0 (2n, 2n) and d/dp (2n, k).

        Parameters
        ----------
        t0, t1 : float
            Start and end times [s].
        y0 : ndarray, shape (2n,)
            Link state at ``t0``.
        p : ndarray, shape (k,)
            Free series parameters.
        rtol : float, optional
            Relative and absolute tolerance of the DOP853 integration (default 1e-12).

        Returns
        -------
        y1 : ndarray, shape (2n,)
            Link state at ``t1``.
        Phi : ndarray, shape (2n, 2n)
            ``d y1 / d y0``.
        Psi : ndarray, shape (2n, k)
            ``d y1 / d p``.

        Raises
        ------
        DesignError
            The integration failed.
        """
        N, k = 2 * self.n, len(p)
        W0 = np.zeros((N, N + k))
        W0[:, :N] = np.eye(N)
        z0 = np.concatenate([y0, W0.ravel()])
        sol = solve_ivp(self._augmented(p), (t0, t1), z0, method="DOP853", rtol=rtol, atol=rtol)
        if not sol.success:
            raise DesignError(f"shooting integration failed: {sol.message}")
        z = sol.y[:, -1]
        W = z[N:].reshape(N, N + k)
        return z[:N], W[:, :N].copy(), W[:, N:].copy()

    def _augmented(self, p: np.ndarray):
        """Right-hand side of the state and its variational equations ``W' = F_y W + [0 | F_p]``.

        ``z = [y (N); W (N, N + k) row-major]``, ``W = [dy/dy0 | dy/dp]``.
        """
        w, a, G, sine = self.series.acceleration_kernel(p)
        link_jac, n, N, k = self.kernels.link_jacobian, self.n, 2 * self.n, len(p)
        trig = np.sin if sine else np.cos

        def f(t: float, z: np.ndarray) -> np.ndarray:
            s = trig(w * t)
            J, acc, du = link_jac(z[:n], z[n:N], float(a.dot(s)))
            W = z[N:].reshape(N, N + k)
            dW = np.empty((N, N + k))
            dW[:n] = W[n:]
            dW[n:] = J.dot(W)
            dW[n:, N:] += np.outer(du, s.dot(G))
            out = np.empty(z.size)
            out[:n] = z[n:N]
            out[n:N] = acc
            out[N:] = dW.ravel()
            return out

        return f


_BLOWUP = 1e4  #: link angles [rad] or rates [rad/s] at which a shooting integration is stopped as diverged


def shooting_nodes(duration: float, segment: float = 0.25) -> np.ndarray:
    """Segment boundaries of multiple shooting on ``[0, duration]``: ``ceil(duration / segment)`` equal segments.

    Parameters
    ----------
    duration : float
        T [s].
    segment : float, optional
        Largest segment length [s] (0.25 s keeps the unstable internal dynamics, growth
        rates of about 12 1/s, well conditioned).

    Returns
    -------
    ndarray, shape (m + 1,)
        ``0 = t_0 < ... < t_m = T``.
    """
    m = max(1, int(np.ceil(duration / segment)))
    return np.linspace(0.0, duration, m + 1)


def shooting_residual(prob: BVPProblem, nodes: np.ndarray, S: Sequence[np.ndarray], p: np.ndarray,
                      rtol: float = 1e-12, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """Continuity and end conditions of multiple shooting, and their Jacobian.

    Parameters
    ----------
    prob : BVPProblem
    nodes : ndarray, shape (m + 1,)
        Segment boundaries (:func:`shooting_nodes`).
    S : sequence of m ndarrays, shape (2n,)
        Link states at the segment starts; ``S[0]`` is the (fixed) start state.
    p : ndarray, shape (k,)
        Series coefficients.
    rtol : float, optional
        Relative (and absolute) tolerance of the integrations (DOP853).
    jacobian : bool, optional
        Also integrate the variational equations for ``J`` (default); False integrates
        the states alone (a fraction of the cost) and returns ``J = None``.

    Returns
    -------
    R : ndarray, shape (m * 2n,)
        ``y(t_{i+1}; S_i, p) - S_{i+1}`` for each segment (``S_m = yb``).
    J : ndarray, shape (m * 2n, (m - 1) * 2n + k), or None
        Jacobian with respect to ``[S_1, ..., S_{m-1}, p]`` (variational equations).
    """
    N, k, m = 2 * prob.n, len(p), len(nodes) - 1
    R = np.zeros(m * N)
    if not jacobian:
        rhs = prob.rhs(p)

        def blown_up(t: float, y: np.ndarray) -> float:  # a far-off iterate diverges: stop, R is large anyway
            return _BLOWUP - float(np.max(np.abs(y)))

        blown_up.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads the event's attributes
        for i in range(m):
            sol = solve_ivp(rhs, (nodes[i], nodes[i + 1]), S[i], method="DOP853", rtol=rtol, atol=rtol,
                            events=blown_up)
            target = prob.yb if i == m - 1 else S[i + 1]
            R[i * N:(i + 1) * N] = (sol.y[:, -1] if sol.y.shape[1] else np.full(N, np.nan)) - target
        return R, None
    J = np.zeros((m * N, (m - 1) * N + k))
    for i in range(m):
        yT, Phi, Psi = prob.flow(nodes[i], nodes[i + 1], S[i], p, rtol=rtol)
        target = prob.yb if i == m - 1 else S[i + 1]
        R[i * N:(i + 1) * N] = yT - target
        if i > 0:
            J[i * N:(i + 1) * N, (i - 1) * N:i * N] = Phi
        if i < m - 1:
            J[i * N:(i + 1) * N, i * N:(i + 1) * N] = -np.eye(N)
        J[i * N:(i + 1) * N, (m - 1) * N:] = Psi
    return R, J


def shooting_newton(prob: BVPProblem, nodes: np.ndarray, z: np.ndarray, *,
                    linear: tuple[np.ndarray, np.ndarray] | None = None, tol: float = 1e-10,
                    max_iter: int = 8) -> tuple[np.ndarray, float, int]:
    """Newton's method with least-squares (least-norm) steps on the multiple-shooting equations.

    Multiple shooting keeps the steps well conditioned although the internal dynamics
    are strongly unstable (growth rates of about 12 1/s).  With more unknowns than
    equations (spare series terms) the least-norm steps are the smallest changes that
    meet them.

    Parameters
    ----------
    prob : BVPProblem
    nodes : ndarray, shape (m + 1,)
        Segment boundaries (:func:`shooting_nodes`).
    z : ndarray, shape ((m - 1) * 2n + k,)
        Initial iterate ``[S_1, ..., S_{m-1}, p]`` (interior segment-start states, then the coefficients).
    linear : tuple (A, b), optional
        Extra linear equalities ``A z + b = 0``.
    tol : float, optional
        Stop when ``max |R| <= tol``.
    max_iter : int, optional
        Newton steps at most; a step that does not lower ``max |R|`` ends the iteration.

    Returns
    -------
    z : ndarray
        The last accepted iterate.
    residual : float
        Its ``max |R|``.
    iterations : int
        Steps tried.
    """
    N = 2 * prob.n
    m = nodes.size - 1
    o = (m - 1) * N

    def residual(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        R, J = shooting_residual(prob, nodes, [prob.ya] + [z[i * N:(i + 1) * N] for i in range(m - 1)], z[o:])
        assert J is not None
        if linear is not None:
            R, J = np.r_[R, linear[0] @ z + linear[1]], np.vstack([J, linear[0]])
        return R, J

    R, J = residual(z)
    err = float(np.max(np.abs(R)))
    it = 0
    while err > tol and it < max_iter:
        z_new = z - np.linalg.lstsq(J, R, rcond=None)[0]
        R_new, J_new = residual(z_new)
        err_new = float(np.max(np.abs(R_new)))
        it += 1
        if not err_new < err:
            break
        z, R, J, err = z_new, R_new, J_new, err_new
    return z, err, it


def _polish(prob: BVPProblem, p: np.ndarray, sol, max_iter: int = 8,
            segment: float = 0.25) -> tuple[np.ndarray, float, int]:
    """:func:`shooting_newton` from the collocation solution ``sol``; returns (p, residual, iterations)."""
    nodes = shooting_nodes(prob.series.duration, segment)
    z0 = np.concatenate([np.asarray(sol(t), float) for t in nodes[1:-1]] + [p])
    z, err, it = shooting_newton(prob, nodes, z0, max_iter=max_iter)
    return z[(nodes.size - 2) * 2 * prob.n:], err, it


def two_sided_reference(prob: BVPProblem, p: np.ndarray, t_grid: np.ndarray,
                        fallback: np.ndarray) -> tuple[np.ndarray, float]:
    """Dense link states meeting both boundary states exactly: forward and backward integrations blended.

    The forward integration from ``ya`` and the backward one from ``yb`` (DOP853,
    rtol 1e-12) are blended with the smoothstep weight ``3 s^2 - 2 s^3``, ``s = t / T``.

    Parameters
    ----------
    prob : BVPProblem
    p : ndarray, shape (k,)
        Series coefficients.
    t_grid : ndarray, shape (M,)
        Times on ``[0, T]`` [s].
    fallback : ndarray, shape (2n, M)
        Returned when an integration fails.

    Returns
    -------
    y : ndarray, shape (2n, M)
    gap : float
        Largest difference between the two integrations (NaN when one failed).
    """
    T = prob.series.duration
    rhs = prob.rhs(p)
    fwd = solve_ivp(rhs, (0.0, T), prob.ya, method="DOP853", t_eval=t_grid, rtol=1e-12, atol=1e-12)
    bwd = solve_ivp(rhs, (T, 0.0), prob.yb, method="DOP853", t_eval=t_grid[::-1], rtol=1e-12, atol=1e-12)
    if not (fwd.success and bwd.success and fwd.y.shape == fallback.shape and bwd.y.shape == fallback.shape):
        return fallback, float("nan")
    yf, yb = fwd.y, bwd.y[:, ::-1]
    s = t_grid / T
    w = s * s * (3.0 - 2.0 * s)
    return (1.0 - w) * yf + w * yb, float(np.max(np.abs(yf - yb)))


def dense_reference(prob: BVPProblem, p: np.ndarray, t_grid: np.ndarray, success: bool,
                    nodes: np.ndarray | None = None, S: Sequence[np.ndarray] | None = None) -> tuple[np.ndarray, float]:
    """Dense link states of a design: :func:`two_sided_reference` when it converged, else :func:`segment_path`.

    The segment-by-segment states (from the shooting node states ``S``) are integrated only
    when they are returned: the design did not converge, or an integration of the two-sided
    reference failed; without ``S`` they are zeros then.

    Parameters
    ----------
    prob : BVPProblem
    p : ndarray, shape (k,)
        Series coefficients.
    t_grid : ndarray, shape (M,)
        Times on ``[0, T]`` [s].
    success : bool
        Whether the design converged.
    nodes : ndarray, shape (m + 1,), optional
        Shooting node times [s].
    S : sequence of ndarray, shape (2n,), optional
        The state at the start of each segment.

    Returns
    -------
    y : ndarray, shape (2n, M)
    gap : float
        Largest difference between the two integrations (NaN when not converged or one failed).
    """
    y = np.zeros((2 * prob.n, t_grid.size))
    gap = float("nan")
    if success:
        y, gap = two_sided_reference(prob, p, t_grid, y)
    if not math.isfinite(gap) and S is not None and nodes is not None:
        y = segment_path(prob, nodes, S, p, t_grid)
    return y, gap


def segment_path(prob: BVPProblem, nodes: np.ndarray, S: Sequence[np.ndarray], p: np.ndarray,
                 t_grid: np.ndarray) -> np.ndarray:
    """Link states on ``t_grid`` integrated segment by segment from the shooting node states.

    Parameters
    ----------
    prob : BVPProblem
        The problem (its :meth:`BVPProblem.rhs`).
    nodes : ndarray, shape (m + 1,)
        Shooting node times [s].
    S : sequence of ndarray, shape (2n,)
        The state at the start of each of the ``m`` segments.
    p : ndarray, shape (k,)
        Series parameters.
    t_grid : ndarray, shape (M,)
        Output times in ``[nodes[0], nodes[-1]]`` [s].

    Returns
    -------
    ndarray, shape (2n, M)
        The states (DOP853, rtol = atol = 1e-12); NaN on a segment whose integration failed.
    """
    rhs = prob.rhs(p)
    out = np.full((2 * prob.n, t_grid.size), np.nan)
    for i in range(nodes.size - 1):
        sel = (t_grid >= nodes[i]) & ((t_grid < nodes[i + 1]) | (i == nodes.size - 2))
        sol = solve_ivp(rhs, (nodes[i], nodes[i + 1]), S[i], method="DOP853", t_eval=t_grid[sel],
                        rtol=1e-12, atol=1e-12)
        if sol.success and sol.y.shape[1] == sel.sum():
            out[:, sel] = sol.y
    return out


def initial_mesh(ya: np.ndarray, yb: np.ndarray, T: float, nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Straight-line initial guess: ``nodes`` times on ``[0, T]`` (m,) and states (2n, m) from ``ya`` to ``yb``.

    Parameters
    ----------
    ya, yb : ndarray, shape (2n,)
        Boundary link states at ``t = 0`` and ``t = T``.
    T : float
        Duration [s].
    nodes : int
        Number of mesh nodes ``m``.

    Returns
    -------
    t : ndarray, shape (m,)
        Equally spaced times [s].
    y : ndarray, shape (2n, m)
        Linear interpolation from ``ya`` to ``yb``.
    """
    t = np.linspace(0.0, T, nodes)
    s = t / T
    return t, ya[:, None] * (1 - s) + yb[:, None] * s


def _rescaled(t: np.ndarray, y: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """A link trajectory on ``[0, t[-1]]`` stretched in time to ``[0, duration]`` (rates scaled)."""
    n = y.shape[0] // 2
    scale = t[-1] / duration
    y = y.copy()
    y[n:] *= scale
    t = t / scale
    t[-1] = duration  # exactly: solve_bvp imposes the boundary conditions at the mesh ends
    return t, y


def continuation_step(robot: CartPendulum, duration: float, ya: np.ndarray, yb: np.ndarray,
                       initial: tuple[np.ndarray, np.ndarray, np.ndarray], *, tol: float, max_nodes: int,
                       nodes: int = 51, basis: str = "sine") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One BVP solve of a continuation (no polish, no dense result).

    ``initial = (t, y, p)`` is a previous solution sampled on any duration
    (stretched to ``duration``); cart at rest at 0 at both ends.  Returns the
    solution sampled on ``nodes`` equally spaced times (the next step's
    initial guess: the mesh is rebuilt by ``solve_bvp`` at every step, as with
    a :class:`Maneuver` initial guess).  Raises :class:`DesignError` when it does not converge.

    Parameters
    ----------
    robot : CartPendulum
        Model of the internal dynamics.
    duration : float
        T [s], > 0.
    ya, yb : ndarray, shape (2n,)
        Boundary link states ``[eta; eta_dot]`` at ``t = 0`` and ``t = T``.
    initial : tuple (t, y, p)
        Previous solution: ``t`` (m,) [s], ``y`` (2n, m), ``p`` (k,).
    tol : float
        :func:`scipy.integrate.solve_bvp` tolerance.
    max_nodes : int
        :func:`scipy.integrate.solve_bvp` mesh limit.
    nodes : int, optional
        Number of samples of the returned solution (default 51).
    basis : {"sine", "cosine"}, optional
        Cart series (default ``"sine"``).

    Returns
    -------
    t : ndarray, shape (nodes,)
        Equally spaced times on ``[0, duration]`` [s].
    y : ndarray, shape (2n, nodes)
        Link states there.
    p : ndarray, shape (k,)
        Free series parameters.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, or an unknown ``basis``.
    ParameterError
        ``duration`` not > 0.
    DesignError
        The BVP did not converge (or ``solve_bvp`` failed).
    """
    check_robot(robot)
    t0, y0 = _rescaled(np.asarray(initial[0], float), np.asarray(initial[1], float), duration)
    series = CartSeries(basis, duration, len(initial[2]))
    prob = BVPProblem(robot, series, ya, yb)
    try:
        with np.errstate(all="ignore"):
            res = solve_bvp(prob.fun, prob.bc, t0, y0, p=np.asarray(initial[2], float), fun_jac=prob.fun_jac,
                            bc_jac=prob.bc_jac, tol=tol, max_nodes=max_nodes)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"solve_bvp failed: {exc}") from exc
    if not (res.success and np.all(np.isfinite(res.p))):
        raise DesignError(f"continuation step did not converge: {res.message}")
    t = np.linspace(0.0, duration, nodes)
    return t, res.sol(t), np.asarray(res.p, float)


def design(
    robot: CartPendulum,
    duration: float,
    eta0: Sequence[float] | np.ndarray,
    eta_dot0: Sequence[float] | np.ndarray,
    eta_T: Sequence[float] | np.ndarray,
    eta_dot_T: Sequence[float] | np.ndarray,
    *,
    cart: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
    basis: str = "sine",
    n_params: int | None = None,
    guess: float | Sequence[float] | np.ndarray = 0.01,
    periodic: bool | None = None,
    initial: Maneuver | tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    name: str = "custom",
    options: BVPOptions | None = None,
) -> Maneuver:
    """Design a manoeuvre of the links by solving the two-point BVP of eq. 2.9.

    Parameters
    ----------
    robot : CartPendulum
        Model used for the internal dynamics.
    duration : float
        T [s].
    eta0, eta_dot0, eta_T, eta_dot_T : array_like, shape (n_links,)
        Absolute link angles [rad] and rates [rad/s] at t = 0 and t = T.
    cart : sequence of 4 float
        Cart boundary conditions ``(x_c(0), x_c'(0), x_c(T), x_c'(T))``.
    basis : {"sine", "cosine"}
        Cart series (see :mod:`tripend_pin.design.series`).
    n_params : int, optional
        Number of free series coefficients; default ``2 n_links`` (as many as
        boundary conditions minus states).
    guess : float or array_like, shape (n_params,)
        Initial guess of the free parameters.
    periodic : bool, optional
        Mark the manoeuvre as periodic (default: detected from the boundary
        conditions, angles modulo 2 pi).
    initial : Maneuver or tuple (t, y, p), optional
        A previous solution used as the initial guess instead of ``guess`` and
        the linear mesh: a Maneuver (its link trajectory rescaled in time to
        ``duration``, and its parameters) or arrays ``t`` (m,), ``y`` (2 n_links, m)
        on ``[0, duration]`` and ``p`` (n_params,).  The building block of
        continuation (see :mod:`tripend_pin.design.catalog`).
    name : str
        Label stored with the result.
    options : BVPOptions, optional
        Solver settings (mesh, tolerance, polish); default ``BVPOptions()``.

    Returns
    -------
    Maneuver
        The designed manoeuvre (``success=False`` only with ``options.allow_unconverged``).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, an unknown ``basis``, ``options`` not a
        :class:`BVPOptions`, or ``initial`` not a Maneuver / ``(t, y, p)`` for this
        number of links and parameters.
    ParameterError
        ``duration`` not > 0, ``n_params`` other than ``2 n_links``.
    ShapeError, NonFiniteError
        A boundary condition, ``cart``, ``guess`` or ``initial`` array of the wrong
        shape or with NaN/inf.
    DesignError
        If the BVP does not converge (``.result`` holds the unconverged manoeuvre).
    """
    check_robot(robot)
    opts = BVPOptions() if options is None else options
    if not isinstance(opts, BVPOptions):
        raise ArgumentError(f"options must be a BVPOptions, got {type(opts).__name__}")
    nodes, tol, max_nodes, polish = opts.nodes, opts.tol, opts.max_nodes, opts.polish
    n = robot.n_links
    T = positive("duration", duration)
    if basis not in BASES:
        raise ArgumentError(f"basis must be one of {BASES}, got {basis!r}")
    ya = np.concatenate([as_vector("eta0", eta0, n), as_vector("eta_dot0", eta_dot0, n)])
    yb = np.concatenate([as_vector("eta_T", eta_T, n), as_vector("eta_dot_T", eta_dot_T, n)])
    cart_bc = as_vector("cart", cart, 4)  # x0, v0, xT, vT of the cart
    k = 2 * n if n_params is None else as_count("n_params", n_params, 1)
    if k != 2 * n:
        raise ParameterError(f"n_params must equal 2 * n_links = {2 * n} (boundary conditions minus states), got {k}")
    if isinstance(initial, Maneuver):
        if initial.robot.n_links != n or initial.p.size != k:
            raise ArgumentError("initial manoeuvre has another number of links or parameters")
        t_init = np.linspace(0.0, T, max(int(nodes), 3))
        X = initial.states(t_init * initial.duration / T)
        scale = initial.duration / T
        initial = (t_init, np.vstack([X[:, 1:n + 1].T, X[:, n + 2:].T * scale]), initial.p)
    elif initial is not None and not (isinstance(initial, (tuple, list)) and len(initial) == 3):
        raise ArgumentError(f"initial must be a Maneuver or a tuple (t, y, p), got {type(initial).__name__}")
    if initial is not None:
        t_init = np.asarray(initial[0], float)
        y_init = as_array("initial y", initial[1], (2 * n, t_init.size))
        p0 = as_vector("initial p", initial[2], k)
    else:
        p0 = as_vector("guess", np.full(k, as_scalar("guess", guess)) if np.ndim(guess) == 0 else guess, k)
    series = CartSeries(basis, T, k, *map(float, cart_bc))
    prob = BVPProblem(robot, series, ya, yb)
    t_mesh, y_mesh = initial_mesh(ya, yb, T, int(nodes)) if initial is None else (t_init, y_init)
    t_start = time.perf_counter()
    try:
        with np.errstate(all="ignore"):
            res = solve_bvp(prob.fun, prob.bc, t_mesh, y_mesh, p=p0, fun_jac=prob.fun_jac, bc_jac=prob.bc_jac,
                            tol=tol, max_nodes=max_nodes)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"solve_bvp failed: {exc}") from exc
    t_bvp = time.perf_counter() - t_start
    p = np.asarray(res.p, float)
    bc_res = prob.bc(res.sol(0.0), res.sol(T), p)
    stats: dict[str, Any] = {
        "status": int(res.status), "niter": int(res.niter), "nodes": int(res.x.size),
        "max_rms_residual": float(np.max(res.rms_residuals)), "bc_residual": float(np.max(np.abs(bc_res))),
        "bvp_time": t_bvp, "polish_iterations": 0, "shooting_residual": float("nan"),
    }
    success = bool(res.success) and bool(np.all(np.isfinite(p)))
    message = str(res.message)
    if success and polish:
        t0 = time.perf_counter()
        try:
            p_pol, err, it = _polish(prob, p, res.sol)
        except DesignError as exc:
            p_pol, err, it = p, float("inf"), 0
            message += f"; polish failed ({exc})"
        stats.update(polish_iterations=it, shooting_residual=err, polish_time=time.perf_counter() - t0)
        if err < 1e-6:
            p = p_pol
        else:
            message += f"; polish did not converge (shooting residual {err:.3g})"
    settings = {
        "duration": T, "eta0": ya[:n].tolist(), "eta_dot0": ya[n:].tolist(), "eta_T": yb[:n].tolist(),
        "eta_dot_T": yb[n:].tolist(), "cart": cart_bc.tolist(), "basis": basis, "n_params": k,
        "guess": p0.tolist(), "nodes": int(nodes), "tol": tol, "max_nodes": max_nodes, "polish": polish,
    }
    if periodic is None:
        d = yb - ya
        periodic = bool(np.allclose(np.mod(d[:n] + np.pi, 2 * np.pi) - np.pi, 0, atol=1e-12)
                        and np.allclose(d[n:], 0) and cart_bc[0] == cart_bc[2] and cart_bc[1] == cart_bc[3])
    # Dense reference: forward integration from the start blended smoothly with backward integration from the
    # end (both with the final p), so that the stored trajectory meets both boundary states exactly.
    t_grid = np.linspace(0.0, T, max(int(np.ceil(T / 1e-3)) + 1, 3))
    y_grid = res.sol(t_grid)
    if success:
        y_grid, gap = two_sided_reference(prob, p, t_grid, y_grid)
        stats["two_sided_gap"] = gap
    man = Maneuver(robot, series, p, t_grid, y_grid.T, settings=settings, stats=stats, success=success,
                   status=int(res.status), message=message, periodic=periodic, name=name)
    if not success and not opts.allow_unconverged:
        raise DesignError(
            f"BVP for {name!r} did not converge: {message} (max rms residual {stats['max_rms_residual']:.3g}, "
            f"boundary residual {stats['bc_residual']:.3g}, {stats['nodes']} nodes)", result=man)
    return man
