"""Least-norm multiple shooting: damped Gauss-Newton for boundary value problems with spare unknowns.

The transitions (:mod:`.transitions`) and any design with more series coefficients than
boundary conditions solve the multiple-shooting equations ``R(z) = 0`` (segment ends
continuous, goal met) for the interior node states and the coefficients together; the
unknowns outnumber the equations, and each step is the *smallest* weighted change that
reduces the residual.
"""

from __future__ import annotations

import math

import numpy as np

from .bvp import BVPProblem, shooting_residual

__all__ = ["least_norm_shooting"]


def least_norm_shooting(prob: BVPProblem, nodes: np.ndarray, z: np.ndarray, scale: np.ndarray, *,
                        tol: float = 1e-10, max_iter: int = 40, stall_iter: int = 20,
                        rtol: float = 1e-9) -> tuple[np.ndarray, float, int]:
    """Damped Gauss-Newton with weighted least-norm steps on the multiple-shooting equations.

    The step is ``dz = -D J_s^T (J_s J_s^T + mu I)^-1 R`` with ``J_s = J D``, ``D = diag(scale)``:
    first the Gauss-Newton step (``mu`` tiny) with a backtracking line search, then, when no
    step length lowers ``|R|``, Levenberg-Marquardt steps of growing ``mu``.  Stops at
    ``tol``, after ``max_iter`` steps, or when six steps have not halved the
    residual while it is still above 1e-3, or after ``stall_iter`` steps still above 1e-4 (a
    start that does not converge: the next candidate is tried; converging starts meet 1e-10 in about
    10 steps).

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
    N, m = 2 * prob.n, nodes.size - 1
    o = (m - 1) * N

    def residual(z: np.ndarray, jac: bool) -> tuple[np.ndarray, np.ndarray | None]:
        S = [prob.ya] + [z[i * N:(i + 1) * N] for i in range(m - 1)]
        with np.errstate(all="ignore"):
            return shooting_residual(prob, nodes, S, z[o:], rtol=rtol, jacobian=jac)

    def norm(R: np.ndarray) -> float:
        return float(np.linalg.norm(R)) if np.all(np.isfinite(R)) else math.inf

    R, J = residual(z, True)
    history = [float(np.max(np.abs(R)))]
    it = 0
    while history[-1] > tol and it < max_iter:
        assert J is not None
        Js = J * scale
        M = Js @ Js.T
        level = max(float(np.trace(M)) / M.shape[0], 1e-12)
        r0 = norm(R)
        accepted = None
        for mu, alphas in ((1e-12, (1.0, 0.5, 0.25, 0.125)), (1e-4, (1.0,)), (1e-2, (1.0,)), (1.0, (1.0,)),
                           (1e2, (1.0,))):
            try:
                dz = -scale * (Js.T @ np.linalg.solve(M + mu * level * np.eye(M.shape[0]), R))
            except np.linalg.LinAlgError:
                continue
            for alpha in alphas:
                z_new = z + alpha * dz
                R_new, _ = residual(z_new, False)
                if norm(R_new) < (1.0 - 1e-4 * alpha) * r0:
                    accepted = z_new
                    break
            if accepted is not None:
                break
        if accepted is None:
            break
        z = accepted
        R, J = residual(z, True)
        history.append(float(np.max(np.abs(R))))
        it += 1
        if it >= 6 and history[-1] > 1e-3 and history[-1] > 0.5 * history[-7]:
            break  # stalled far from a solution
        if it >= stall_iter and history[-1] > 1e-4:
            break  # still far after the steps a converging start needs
    return z, history[-1], it
