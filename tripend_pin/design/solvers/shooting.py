"""Multiple shooting on a :class:`~tripend_pin.design.solvers.bvp_problem.BVPProblem`.

Shooting nodes, the residual of the matching conditions with the variational
equations, Newton's method on it, and the dense reference trajectories of a
design (integrated two-sided from both ends, or segment by segment): what polishes
a collocation solution to machine precision (report eq. 2.11).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .bvp_problem import BVPProblem

__all__ = ["shooting_nodes", "shooting_residual", "shooting_newton", "two_sided_reference", "segment_path",
           "dense_reference"]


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
        for i in range(m):  # a far-off iterate diverges: stop at _BLOWUP, R is large anyway
            y, _ = prob.trajectory(nodes[i], nodes[i + 1], S[i], p, rtol=rtol, blowup=_BLOWUP)
            target = prob.yb if i == m - 1 else S[i + 1]
            R[i * N:(i + 1) * N] = y[:, -1] - target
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
    yf, ok_f = prob.trajectory(0.0, T, prob.ya, p, t_eval=t_grid)
    yb, ok_b = prob.trajectory(T, 0.0, prob.yb, p, t_eval=t_grid[::-1])
    if not (ok_f and ok_b and yf.shape == fallback.shape and yb.shape == fallback.shape):
        return fallback, float("nan")
    yb = yb[:, ::-1]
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
        The problem (its :meth:`BVPProblem.trajectory`).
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
    out = np.full((2 * prob.n, t_grid.size), np.nan)
    for i in range(nodes.size - 1):
        sel = (t_grid >= nodes[i]) & ((t_grid < nodes[i + 1]) | (i == nodes.size - 2))
        y, ok = prob.trajectory(nodes[i], nodes[i + 1], S[i], p, t_eval=t_grid[sel])
        if ok and y.shape[1] == sel.sum():
            out[:, sel] = y
    return out
