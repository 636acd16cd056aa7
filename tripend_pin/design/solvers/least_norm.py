"""Least-norm multiple shooting: damped Gauss-Newton for boundary value problems with spare unknowns.

The transitions (:mod:`.transitions`) and any design with more series coefficients than
boundary conditions solve the multiple-shooting equations ``R(z) = 0`` (segment ends
continuous, goal met) for the interior node states and the coefficients together; the
unknowns outnumber the equations, and each step is the *smallest* weighted change that
reduces the residual.

:func:`least_norm_solve` returns a :class:`LeastNormResult`: the iteration history, a polish
at a tighter integration tolerance (chord steps with the last Jacobian) and the
*amplification* of the converged trajectory, ``max_i ||Phi(T, t_i)||`` (:func:`amplification`):
how much one forward integration from the start magnifies an error made at a node.  Through
unstable equilibria it is the condition number of the open-loop feedforward: a forward
integration in double precision (``Maneuver.verify``) misses the goal by roughly
``1e-16 .. 1e-15`` times it, so a design with an amplification of ``1e11`` cannot be confirmed
to 1e-6 by any integrator, however small its shooting residual.  :func:`least_norm_shooting`
is the same iteration returning the plain triple ``(z, residual, steps)``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable

import numpy as np

from ..._validate import positive
from ...errors import ArgumentError, DesignError
from ..results.maneuver import Maneuver
from .bvp_problem import BVPProblem
from .shooting import shooting_nodes, shooting_residual

__all__ = ["least_norm_shooting", "least_norm_solve", "LeastNormResult", "amplification", "maneuver_amplification",
           "damped_step", "SCHEDULE"]


@dataclasses.dataclass
class LeastNormResult:
    """Outcome of :func:`least_norm_solve`.

    Attributes
    ----------
    z : numpy.ndarray, shape ((m - 1) * 2 n + k,)
        The last iterate (interior node states, then the series parameters).
    residual : float
        Its max-norm residual (at ``polish_rtol`` when polished).
    steps : int
        Accepted Gauss-Newton / Levenberg-Marquardt steps.
    history : list of float
        Max-norm residual before the first step and after each accepted one.
    polish_steps : int
        Accepted chord steps of the polish (0 without one).
    amplification : float
        :func:`amplification` of the converged (or polished) iterate, else NaN.
    """

    z: np.ndarray
    residual: float
    steps: int
    history: list[float]
    polish_steps: int = 0
    amplification: float = math.nan


def amplification(prob: BVPProblem, nodes: np.ndarray, z: np.ndarray, jacobian: np.ndarray, *,
                  rtol: float = 1e-9) -> float:
    """``max_i ||Phi(T, t_i)||_2`` over the nodes: the largest growth of a state error from a node to the end.

    ``Phi(T, t_i) = Phi_{m-1} ... Phi_i`` is the product of the segment transition matrices
    ``Phi_j = d y(t_{j+1}) / d y(t_j)``; those of the segments after the first are blocks of the
    multiple-shooting Jacobian, the first one (from the fixed start state) is integrated here.

    Parameters
    ----------
    prob : BVPProblem
        The links' boundary value problem (``ya`` the start state).
    nodes : numpy.ndarray, shape (m + 1,)
        Shooting nodes [s].
    z : numpy.ndarray, shape ((m - 1) * 2 n + k,)
        The iterate (interior node states, then the ``k`` series parameters).
    jacobian : numpy.ndarray, shape (m * 2 n, (m - 1) * 2 n + k)
        Multiple-shooting Jacobian at ``z`` (:func:`~tripend_pin.design.bvp.shooting_residual`).
    rtol : float, optional
        Tolerance of the first segment's variational integration (default 1e-9).

    Returns
    -------
    float
        The amplification [-] (inf when an integration fails or overflows).

    Notes
    -----
    Unchecked, like the other kernels: the caller passes consistent ``prob``, ``nodes``, ``z`` and
    ``jacobian``.
    """
    N, m = 2 * prob.n, nodes.size - 1
    o = (m - 1) * N
    try:
        _, first, _ = prob.flow(nodes[0], nodes[1], prob.ya, z[o:], rtol=rtol)
    except DesignError:  # the integration failed: no finite amplification
        return math.inf
    return _largest_growth([first] + [jacobian[i * N:(i + 1) * N, (i - 1) * N:i * N] for i in range(1, m)])


def _largest_growth(blocks: list[np.ndarray]) -> float:
    """``max_i ||Phi_{m-1} ... Phi_i||_2`` of the segment transition matrices ``blocks`` (in time order)."""
    P = np.eye(blocks[0].shape[0])
    out = 0.0
    with np.errstate(all="ignore"):
        for Phi in reversed(blocks):
            P = P @ Phi
            out = max(out, float(np.linalg.norm(P, 2)) if np.all(np.isfinite(P)) else math.inf)
    return out


def maneuver_amplification(m: Maneuver, segment: float = 0.1, rtol: float = 1e-9) -> float:
    """The amplification of a designed manoeuvre: ``max_t ||Phi(T, t)||_2`` of its links along the reference.

    As :func:`amplification`, with the segment transition matrices integrated (variational
    equations) from the reference states at nodes ``segment`` apart.  A forward integration of
    the feedforward in double precision misses the end state by about 1e-16 to 1e-15 times
    this (measured: 2.5e-16 on the benchmarks' quadruple orbit, 9e-16 on its 1.3 s entry), so
    above about 1e9 no design can pass a 1e-6 check by :meth:`Maneuver.verify`
    (:meth:`Maneuver.verify_two_sided` is the check there).

    Parameters
    ----------
    m : Maneuver
        A designed manoeuvre.
    segment : float, optional
        Largest segment [s] (default 0.1).
    rtol : float, optional
        Tolerance of the variational integrations (default 1e-9).

    Returns
    -------
    float
        The amplification [-] (inf when an integration fails or overflows).

    Raises
    ------
    ArgumentError
        ``m`` is not a Maneuver.
    ParameterError
        ``segment`` or ``rtol`` not > 0.
    """
    if not isinstance(m, Maneuver):
        raise ArgumentError(f"m must be a Maneuver, got {type(m).__name__}")
    nodes = shooting_nodes(m.duration, positive("segment", segment))
    tol = positive("rtol", rtol)
    nq = m.robot.nq

    def links(t: float) -> np.ndarray:
        x = m.state(t)
        return np.r_[x[1:nq], x[nq + 1:]]

    prob = BVPProblem(m.robot, m.series, links(0.0), links(m.duration))
    p = np.asarray(m.p, float)
    try:
        blocks = [prob.flow(nodes[i], nodes[i + 1], links(nodes[i]), p, rtol=tol)[1] for i in range(nodes.size - 1)]
    except DesignError:
        return math.inf
    return _largest_growth(blocks)


#: Levenberg-Marquardt schedule of :func:`damped_step`: (mu relative to the mean of diag(J_s J_s^T), step lengths).
SCHEDULE = ((1e-12, (1.0, 0.5, 0.25, 0.125)), (1e-4, (1.0,)), (1e-2, (1.0,)), (1.0, (1.0,)), (1e2, (1.0,)))


def _norm(R: np.ndarray) -> float:
    return float(np.linalg.norm(R)) if np.all(np.isfinite(R)) else math.inf


def damped_step(z: np.ndarray, R: np.ndarray, J: np.ndarray, scale: np.ndarray,
                residual: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
    """The first weighted least-norm step of :data:`SCHEDULE` that lowers ``|R|``: ``(z_new, R_new)``, or None.

    ``dz = -D J_s^T (J_s J_s^T + mu I)^-1 R`` with ``J_s = J D``, ``D = diag(scale)``; the
    Gauss-Newton step (``mu`` tiny) with a backtracking line search first, then
    Levenberg-Marquardt steps of growing ``mu``.  A step is accepted when
    ``|R_new| < (1 - 1e-4 alpha) |R|`` (2-norm; a non-finite residual never is).

    Parameters
    ----------
    z : numpy.ndarray, shape (N,)
        The iterate.
    R : numpy.ndarray, shape (M,)
        Its residual.
    J : numpy.ndarray, shape (M, N)
        Its Jacobian.
    scale : numpy.ndarray, shape (N,)
        The weights ``D``.
    residual : callable
        ``residual(z) -> R`` of a trial iterate.

    Returns
    -------
    tuple of numpy.ndarray or None
        The accepted iterate and its residual, or None when no step of the schedule lowers ``|R|``.

    Notes
    -----
    Unchecked, like the other kernels.
    """
    Js = J * scale
    M = Js @ Js.T
    level = max(float(np.trace(M)) / M.shape[0], 1e-12)
    r0 = _norm(R)
    for mu, alphas in SCHEDULE:
        try:
            dz = -scale * (Js.T @ np.linalg.solve(M + mu * level * np.eye(M.shape[0]), R))
        except np.linalg.LinAlgError:
            continue
        for alpha in alphas:
            z_new = z + alpha * dz
            R_new = residual(z_new)
            if _norm(R_new) < (1.0 - 1e-4 * alpha) * r0:
                return z_new, R_new
    return None


def _residual_only(residual: Callable[..., tuple[np.ndarray, np.ndarray | None]], z: np.ndarray, *,
                   tol_: float) -> np.ndarray:
    return residual(z, False, tol_)[0]


def least_norm_solve(prob: BVPProblem, nodes: np.ndarray, z: np.ndarray, scale: np.ndarray, *,
                     tol: float = 1e-10, max_iter: int = 40, stall_iter: int = 20, rtol: float = 1e-9,
                     coarse_rtol: float | None = None, polish_rtol: float | None = None,
                     polish_tol: float = 1e-11, polish_iter: int = 4, polish_below: float = 1e-6,
                     amplify: bool = True) -> LeastNormResult:
    """Damped Gauss-Newton with weighted least-norm steps on the multiple-shooting equations.

    The step is ``dz = -D J_s^T (J_s J_s^T + mu I)^-1 R`` with ``J_s = J D``, ``D = diag(scale)``:
    first the Gauss-Newton step (``mu`` tiny) with a backtracking line search, then, when no
    step length lowers ``|R|``, Levenberg-Marquardt steps of growing ``mu``.  Stops at
    ``tol``, after ``max_iter`` steps, or when six steps have not halved the
    residual while it is still above 1e-3, or after ``stall_iter`` steps still above 1e-4 (a
    start that does not converge; converging starts meet 1e-10 in about 10 steps).

    With ``coarse_rtol`` the integrations of a step run at ``min(coarse_rtol, max(rtol, 1e-4 |R|))``
    (inexact Newton: far from the solution a cheap integration gives the same step), reaching
    ``rtol`` as the residual falls.  With ``polish_rtol`` a converged iterate (or one that stopped
    below ``polish_below``) is then polished by chord steps (the last Jacobian, residuals
    integrated at ``polish_rtol``) until ``polish_tol``.

    Parameters
    ----------
    prob : BVPProblem
        The links' boundary value problem (``ya`` is the first node's state).
    nodes : numpy.ndarray, shape (m + 1,)
        Shooting nodes from 0 to the duration [s].
    z : numpy.ndarray, shape ((m - 1) * 2 n + k,)
        Initial iterate: the link states at the interior nodes, then the ``k`` series parameters.
    scale : numpy.ndarray, shape like ``z``
        Weights ``D`` of the least-norm step (e.g. ``1 / omega_k^2`` on the coefficients).
    tol : float, optional
        Max-norm residual at which the iteration stops (default 1e-10).
    max_iter : int, optional
        Accepted steps at most (default 40).
    stall_iter : int, optional
        Steps after which a residual still above 1e-4 abandons the start (default 20).
    rtol : float, optional
        Relative (and absolute) tolerance of the segment integrations (DOP853) near the
        solution (default 1e-9).
    coarse_rtol : float, optional
        Loosest tolerance far from the solution (default None: ``rtol`` throughout).
    polish_rtol : float, optional
        Tolerance of the polish (default None: no polish).
    polish_tol : float, optional
        Max-norm residual at which the polish stops (default 1e-11).
    polish_iter : int, optional
        Chord steps at most (default 4); one that does not lower the residual ends the polish.
    polish_below : float, optional
        An iterate that stopped above ``tol`` is polished when its residual is below this
        (default 1e-6).
    amplify : bool, optional
        Measure the :func:`amplification` of a converged iterate (default True; one extra
        variational integration of the first segment).

    Returns
    -------
    LeastNormResult
        The last iterate, its residual, the history and the amplification.

    Notes
    -----
    Unchecked, like the other kernels: the caller builds ``prob``, ``nodes`` and ``z`` consistently.
    """
    N, m = 2 * prob.n, nodes.size - 1
    o = (m - 1) * N

    def residual(z: np.ndarray, jac: bool, tol_: float) -> tuple[np.ndarray, np.ndarray | None]:
        S = [prob.ya] + [z[i * N:(i + 1) * N] for i in range(m - 1)]
        with np.errstate(all="ignore"):
            return shooting_residual(prob, nodes, S, z[o:], rtol=tol_, jacobian=jac)

    def tolerance(res: float) -> float:
        return rtol if coarse_rtol is None else min(max(coarse_rtol, rtol), max(rtol, 1e-4 * res))

    step_tol = tolerance(math.inf)
    R, J = residual(z, True, step_tol)
    history = [float(np.max(np.abs(R)))]
    it = 0
    while history[-1] > tol and it < max_iter:
        assert J is not None
        accepted = damped_step(z, R, J, scale, functools.partial(_residual_only, residual, tol_=step_tol))
        if accepted is None:
            break
        z = accepted[0]
        step_tol = tolerance(float(np.max(np.abs(accepted[1]))))
        R, J = residual(z, True, step_tol)
        history.append(float(np.max(np.abs(R))))
        it += 1
        if it >= 6 and history[-1] > 1e-3 and history[-1] > 0.5 * history[-7]:
            break  # stalled far from a solution
        if it >= stall_iter and history[-1] > 1e-4:
            break  # still far after the steps a converging start needs
    err = history[-1]
    if not (err <= tol or (polish_rtol is not None and err < polish_below)) or J is None:
        return LeastNormResult(z, err, it, history)
    amp = amplification(prob, nodes, z, J, rtol=rtol) if amplify else math.nan
    polished = 0
    if polish_rtol is not None:
        Js = J * scale
        M = Js @ Js.T
        R, _ = residual(z, False, polish_rtol)
        err = float(np.max(np.abs(R))) if np.all(np.isfinite(R)) else math.inf
        for _ in range(polish_iter):
            if err <= polish_tol:
                break
            try:
                z_new = z - scale * (Js.T @ np.linalg.solve(M, R))
            except np.linalg.LinAlgError:
                break
            R_new, _ = residual(z_new, False, polish_rtol)
            err_new = float(np.max(np.abs(R_new))) if np.all(np.isfinite(R_new)) else math.inf
            if not err_new < err:
                break
            z, R, err = z_new, R_new, err_new
            polished += 1
    return LeastNormResult(z, err, it, history, polished, amp)


def least_norm_shooting(prob: BVPProblem, nodes: np.ndarray, z: np.ndarray, scale: np.ndarray, *,
                        tol: float = 1e-10, max_iter: int = 40, stall_iter: int = 20,
                        rtol: float = 1e-9) -> tuple[np.ndarray, float, int]:
    """:func:`least_norm_solve` at one integration tolerance, without polish: the triple ``(z, residual, steps)``.

    Parameters
    ----------
    prob : BVPProblem
        The links' boundary value problem (``ya`` is the first node's state).
    nodes : numpy.ndarray, shape (m + 1,)
        Shooting nodes from 0 to the duration [s].
    z : numpy.ndarray, shape ((m - 1) * 2 n + k,)
        Initial iterate: the link states at the interior nodes, then the ``k`` series parameters.
    scale : numpy.ndarray, shape like ``z``
        Weights ``D`` of the least-norm step (e.g. ``1 / omega_k^2`` on the coefficients).
    tol : float, optional
        Max-norm residual at which the iteration stops (default 1e-10).
    max_iter : int, optional
        Accepted steps at most (default 40).
    stall_iter : int, optional
        Steps after which a residual still above 1e-4 abandons the start (default 20).
    rtol : float, optional
        Relative tolerance of the segment integrations (default 1e-9).

    Returns
    -------
    z : numpy.ndarray
        The last iterate.
    residual : float
        Its max-norm residual.
    steps : int
        Accepted steps.

    Notes
    -----
    Unchecked, like the other kernels: the caller builds ``prob``, ``nodes`` and ``z`` consistently.
    """
    out = least_norm_solve(prob, nodes, z, scale, tol=tol, max_iter=max_iter, stall_iter=stall_iter, rtol=rtol,
                           amplify=False)
    return out.z, out.residual, out.steps
