"""Building blocks of :mod:`tripend_pin.design.spare`: free boundary parameters, least-effort steps, initial guesses.

* :class:`FreeBoundary`: the links' multiple-shooting equations with boundary states that
  are affine in free parameters ``beta`` (``ya = ya0 + Aa beta``, ``yb = yb0 + Ab beta``): the
  periodic orbit's top-link rate is such a parameter, chosen by the solver;
* :func:`free_least_norm`: the damped least-norm Gauss-Newton iteration of
  :func:`~tripend_pin.design.least_norm.least_norm_shooting` (which it calls when there is no
  free parameter), extended by the parameters' Jacobian columns, restarted while each call
  still halves the residual;
* :func:`least_effort`: minimum-norm steps that pull the free series coefficients toward zero
  on the linearised equations, each followed by a restoration with :func:`free_least_norm`
  (a Gauss-Newton method for ``min sum (omega_k^2 p_k)^2`` subject to the shooting
  equations): the least-norm solution of a smooth initial guess can need several times the
  cart acceleration of the nearest low-effort one;
* the initial guesses are in :mod:`~tripend_pin.design.spare_guess`.

The unknowns are ``z = [S_1, ..., S_{m-1}, p, beta]``: the link states at the interior
shooting nodes (``2 n`` each), the ``k`` free series coefficients, the ``nb`` free parameters.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ...errors import DesignError
from ...model import CartPendulum, check_robot
from ..results.series import CartSeries
from .bvp_problem import BVPProblem
from .least_norm import damped_step, least_norm_shooting
from .shooting import shooting_residual

__all__ = ["FreeBoundary", "free_least_norm", "least_effort", "effort_rows", "boundary_continuation"]


class FreeBoundary:
    """Multiple-shooting equations of the links with boundary states affine in free parameters.

    Parameters
    ----------
    robot : CartPendulum
        Model of the internal dynamics.
    series : CartSeries
        Cart series with ``k = series.n_params`` free coefficients.
    nodes : numpy.ndarray, shape (m + 1,)
        Shooting nodes from 0 to ``series.duration`` [s].
    ya0, yb0 : numpy.ndarray, shape (2n,)
        Boundary link states at ``beta = 0``.
    Aa, Ab : numpy.ndarray, shape (2n, nb), optional
        ``ya = ya0 + Aa beta``, ``yb = yb0 + Ab beta`` (default: no free parameter, ``nb = 0``).

    Attributes
    ----------
    n, k, nb : int
        Links, series coefficients, free parameters.
    offset : int
        Index of the first coefficient in ``z``: ``(m - 1) 2 n``.
    size : int
        Length of ``z``.
    """

    def __init__(self, robot: CartPendulum, series: CartSeries, nodes: np.ndarray, ya0: np.ndarray,
                 yb0: np.ndarray, Aa: np.ndarray | None = None, Ab: np.ndarray | None = None) -> None:
        check_robot(robot)
        self.robot, self.series, self.nodes = robot, series, np.asarray(nodes, float)
        self.n, self.k = robot.n_links, series.n_params
        N = 2 * self.n
        self.ya0, self.yb0 = np.asarray(ya0, float), np.asarray(yb0, float)
        self.Aa = np.zeros((N, 0)) if Aa is None else np.asarray(Aa, float)
        self.Ab = np.zeros((N, self.Aa.shape[1])) if Ab is None else np.asarray(Ab, float)
        self.nb = self.Aa.shape[1]
        self.offset = (self.nodes.size - 2) * N
        self.size = self.offset + self.k + self.nb

    def problem(self, z: np.ndarray) -> BVPProblem:
        """The fixed-boundary problem at the free parameters of ``z``.

        Parameters
        ----------
        z : numpy.ndarray, shape (size,)
            Unknowns (only ``beta``, the last ``nb``, is read).

        Returns
        -------
        BVPProblem
            With ``ya = ya0 + Aa beta`` and ``yb = yb0 + Ab beta``.
        """
        beta = z[self.offset + self.k:self.size]
        return BVPProblem(self.robot, self.series, self.ya0 + self.Aa @ beta, self.yb0 + self.Ab @ beta)

    def nodes_of(self, z: np.ndarray, prob: BVPProblem) -> list[np.ndarray]:
        """The ``m`` segment start states ``[ya, S_1, ..., S_{m-1}]``.

        Parameters
        ----------
        z : numpy.ndarray, shape (size,)
            Unknowns.
        prob : BVPProblem
            :meth:`problem` of ``z``.

        Returns
        -------
        list of numpy.ndarray, shape (2n,)
        """
        N = 2 * self.n
        return [prob.ya] + [z[i * N:(i + 1) * N] for i in range(self.nodes.size - 2)]

    def residual(self, z: np.ndarray, jacobian: bool = True,
                 rtol: float = 1e-9) -> tuple[np.ndarray, np.ndarray | None]:
        """Continuity and end conditions (:func:`~tripend_pin.design.bvp.shooting_residual`) and the Jacobian in ``z``.

        Parameters
        ----------
        z : numpy.ndarray, shape (size,)
            Unknowns.
        jacobian : bool, optional
            Also the Jacobian (default True).
        rtol : float, optional
            Integration tolerance (default 1e-9).

        Returns
        -------
        R : numpy.ndarray, shape (m 2n,)
            The residual.
        J : numpy.ndarray, shape (m 2n, size), or None
            Its Jacobian (the free parameters' columns: the first segment's transition
            matrix times ``Aa``, minus ``Ab`` on the end conditions).

        Raises
        ------
        DesignError
            A variational integration failed.
        """
        prob = self.problem(z)
        o, k, N = self.offset, self.k, 2 * self.n
        with np.errstate(all="ignore"):
            R, J = shooting_residual(prob, self.nodes, self.nodes_of(z, prob), z[o:o + k], rtol=rtol,
                                     jacobian=jacobian)
        if J is None or self.nb == 0:
            return R, J
        _, first, _ = prob.flow(self.nodes[0], self.nodes[1], prob.ya, z[o:o + k], rtol=rtol)
        Jb = np.zeros((R.size, self.nb))
        Jb[:N] = first @ self.Aa
        Jb[-N:] -= self.Ab
        return R, np.hstack([J, Jb])


def _iterate(fb: FreeBoundary, z: np.ndarray, scale: np.ndarray, tol: float, max_iter: int, stall_iter: int,
             rtol: float) -> tuple[np.ndarray, float, int]:
    """One call of the damped least-norm iteration (the kernel's, with the free parameters' columns)."""
    if fb.nb == 0:
        return least_norm_shooting(fb.problem(z), fb.nodes, z, scale, tol=tol, max_iter=max_iter,
                                   stall_iter=stall_iter, rtol=rtol)
    try:
        R, J = fb.residual(z, True, rtol)
    except DesignError:
        return z, math.inf, 0
    history = [float(np.max(np.abs(R)))] if np.all(np.isfinite(R)) else [math.inf]
    it = 0
    while history[-1] > tol and it < max_iter and J is not None:
        step = damped_step(z, R, J, scale, lambda trial: fb.residual(trial, False, rtol)[0])
        accepted = None if step is None else step[0]
        if accepted is None:
            break
        try:
            R, J = fb.residual(accepted, True, rtol)
        except DesignError:
            break
        z = accepted
        history.append(float(np.max(np.abs(R))))
        it += 1
        if it >= 6 and history[-1] > 1e-3 and history[-1] > 0.5 * history[-7]:
            break  # stalled far from a solution
        if it >= stall_iter and history[-1] > 1e-4:
            break
    return z, history[-1], it


def free_least_norm(fb: FreeBoundary, z: np.ndarray, scale: np.ndarray, *, tol: float = 1e-8,
                    max_iter: int = 40, stall_iter: int = 40, rtol: float = 1e-8,
                    restarts: int = 4) -> tuple[np.ndarray, float, int]:
    """Damped least-norm Gauss-Newton on :class:`FreeBoundary`, restarted while each call halves the residual.

    Without free parameters each call is :func:`~tripend_pin.design.least_norm.least_norm_shooting`;
    with them the same iteration with the parameters' Jacobian columns.  A call ends at its
    stall criterion (six steps that do not halve the residual); the next call starts from
    where it ended, as long as the previous call at least halved the residual (a slow but
    steady start converges, a start caught in a local minimum of ``|R|`` is abandoned).

    Parameters
    ----------
    fb : FreeBoundary
        The equations.
    z : numpy.ndarray, shape (fb.size,)
        Initial iterate.
    scale : numpy.ndarray, shape (fb.size,)
        Weights of the least-norm step (e.g. ``1 / omega_k^2`` on the coefficients).
    tol : float, optional
        Max-norm residual at which the iteration stops (default 1e-8).
    max_iter : int, optional
        Steps per call (default 40).
    stall_iter : int, optional
        Steps after which a call still above 1e-4 ends (default 40).
    rtol : float, optional
        Integration tolerance (default 1e-8).
    restarts : int, optional
        Calls at most (default 4).

    Returns
    -------
    z : numpy.ndarray, shape (fb.size,)
        The last iterate.
    residual : float
        Its max-norm residual.
    steps : int
        Accepted steps over all calls.
    """
    steps, previous = 0, math.inf
    err = math.inf
    for _ in range(max(1, restarts)):
        z, err, it = _iterate(fb, z, scale, tol, max_iter, stall_iter, rtol)
        steps += it
        if err <= tol or it == 0 or not err < 0.5 * previous:
            break
        previous = err
    return z, err, steps


def _chord(fb: FreeBoundary, z: np.ndarray, pinv: np.ndarray, tol: float, rtol: float,
           max_iter: int) -> tuple[np.ndarray, float]:
    """Chord steps ``z -= pinv R(z)`` with a fixed least-norm inverse of the Jacobian; (z, max |R|)."""
    best, err = z, math.inf
    for _ in range(max_iter):
        R, _ = fb.residual(z, False, rtol)
        e = float(np.max(np.abs(R))) if np.all(np.isfinite(R)) else math.inf
        if not e < err:
            break
        best, err = z, e
        if err <= tol:
            break
        z = z - pinv @ R
    return best, err


def effort_rows(series: CartSeries) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The effort ``integral u^2 dt = |L p + b|^2`` of ``series`` as a least-squares objective (constant rows).

    ``L = sqrt(T / 2) diag(omega^2) C`` and ``b = sqrt(T / 2) omega^2 f`` with the
    coefficients ``c = C p + f`` (the basis is orthogonal on ``[0, T]``).

    Parameters
    ----------
    series : CartSeries
        The series.

    Returns
    -------
    callable
        ``rows(p) -> (L, b)``, ``L`` of shape (n_params + 2, n_params), ``b`` (n_params + 2,).
    """
    w2, k = series.omegas ** 2, series.n_params
    C = series.coefficient_jacobian()
    f = series.coefficients(np.zeros(k))
    root = math.sqrt(0.5 * series.duration)
    L, b = root * w2[:, None] * C, root * w2 * f
    return lambda p: (L, b)


def least_effort(fb: FreeBoundary, z: np.ndarray, scale: np.ndarray, *,
                 objective: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
                 steps: int = 12, tol: float = 1e-8, rtol: float = 1e-8, restore_iter: int = 8,
                 damping: float = 0.0) -> tuple[np.ndarray, int]:
    """Lower a least-squares objective ``|L(p) p + b(p)|^2`` of the coefficients on the solution set.

    Each step minimises the objective's Gauss-Newton model on the linearised equations
    ``R + J dz = 0``: ``dz = dz_0 + D N w``, with ``dz_0`` the least-norm step onto them (weights
    ``D = diag(scale)``), ``N`` a basis of the null space of ``J D`` and ``w`` the least-squares
    solution of the model (a tiny Tikhonov term keeps it unique); the step is then restored onto
    ``R = 0`` by :func:`free_least_norm` and accepted when that converges with a lower
    objective (else halved, down to 1/16).  The rows may change with ``p`` (a hinge penalty of
    the limits: only the violated grid points), as long as the objective is evaluated the same
    way.  Stops when a step gains less than 1 %.

    Parameters
    ----------
    fb : FreeBoundary
        The equations.
    z : numpy.ndarray, shape (fb.size,)
        A converged iterate (``|R| <= tol``).
    scale : numpy.ndarray, shape (fb.size,)
        Step weights, as for :func:`free_least_norm`.
    objective : callable, optional
        ``objective(p) -> (L, b)`` with ``L`` of shape (r, k), ``b`` (r,); default
        :func:`effort_rows` (``integral u^2 dt``).
    steps : int, optional
        Steps at most (default 12).
    tol : float, optional
        Residual of the restorations (default 1e-8).
    rtol : float, optional
        Integration tolerance (default 1e-8).
    restore_iter : int, optional
        Chord steps of a restoration (default 8).
    damping : float, optional
        Weight of the effort of the change ``dp`` added to the step's model (default 0).

    Returns
    -------
    z : numpy.ndarray, shape (fb.size,)
        The last accepted iterate (``z`` itself when no step was accepted).
    accepted : int
        Accepted steps.
    """
    o, k = fb.offset, fb.k
    rows = effort_rows(fb.series) if objective is None else objective
    damp_rows = effort_rows(fb.series)(np.zeros(k))[0]

    def value(v: np.ndarray) -> float:
        L, b = rows(v[o:o + k])
        return float(np.sum((L @ v[o:o + k] + b) ** 2))

    f, alpha, accepted = value(z), 1.0, 0
    for _ in range(steps):
        if f <= 0.0:
            break
        try:
            R, J = fb.residual(z, True, rtol)
        except DesignError:
            break
        assert J is not None
        Js = J * scale
        try:
            U, sv, Vt = np.linalg.svd(Js)
        except np.linalg.LinAlgError:
            break
        rank = int(np.sum(sv > sv[0] * 1e-12))
        dz0 = -scale * (Vt[:rank].T @ ((U[:, :rank].T @ R) / sv[:rank]))
        N = scale[:, None] * Vt[rank:].T  # null-space directions of J, in z
        L, b = rows(z[o:o + k])
        A = L @ N[o:o + k]
        rhs = -(L @ (z[o:o + k] + dz0[o:o + k]) + b)
        if damping > 0.0:  # a multiple of the change's effort: moderate steps when the objective has few rows
            A = np.vstack([A, math.sqrt(damping) * (damp_rows @ N[o:o + k])])
            rhs = np.r_[rhs, -math.sqrt(damping) * (damp_rows @ dz0[o:o + k])]
        reg = 1e-9 * max(float(np.max(np.abs(A))), 1e-12)
        w = np.linalg.lstsq(np.vstack([A, reg * np.eye(A.shape[1])]), np.r_[rhs, np.zeros(A.shape[1])],
                            rcond=None)[0]
        dz = dz0 + N @ w
        pinv = scale[:, None] * (Vt[:rank].T @ (U[:, :rank].T / sv[:rank, None]))  # least-norm solve of J dz = r
        found = None
        while alpha >= 1.0 / 64.0:
            trial, err = _chord(fb, z + alpha * dz, pinv, tol, rtol, restore_iter)
            if err <= tol and value(trial) < f:
                found = trial
                break
            alpha /= 2.0
        if found is None:
            break
        gain = (f - value(found)) / f if f > 0 else 0.0
        z, f, accepted = found, value(found), accepted + 1
        alpha = min(1.0, 2.0 * alpha)
        if gain < 0.01:
            break
    return z, accepted


def boundary_continuation(fb: FreeBoundary, z: np.ndarray, ya_start: np.ndarray, yb_start: np.ndarray,
                          scale: np.ndarray, *, first_step: float = 0.1, min_step: float = 1e-3, max_steps: int = 80,
                          tol: float = 1e-6, rtol: float = 1e-7) -> tuple[np.ndarray, float, int]:
    """Continue a solution ``z`` for the boundary states ``ya_start, yb_start`` to those of ``fb``.

    The boundary states move along ``y_start + lam (y - y_start)``; each step solves the
    equations at the next ``lam`` by :func:`free_least_norm` (one call, ``tol``) from the
    secant prediction of the last two solutions; the step grows after quick convergence and
    is halved after a failure.  The swings start from the rest at the hanging equilibrium (an
    exact solution with the cart at rest): their designs from a smooth initial guess converge
    quickly but, on the quadruple, linger near the upright and amplify an integration error
    beyond what a forward integration can confirm; the continuation's do not.  Entry and
    defuse start from the orbit (exact at its period) and lower the rates at the rest end.

    Parameters
    ----------
    fb : FreeBoundary
        The target equations (no free parameters).
    z : numpy.ndarray, shape (fb.size,)
        A solution for ``ya_start, yb_start`` (its residual at most ``tol``, or it is solved first).
    ya_start, yb_start : numpy.ndarray, shape (2n,)
        The boundary states ``z`` solves.
    scale : numpy.ndarray, shape (fb.size,)
        Step weights, as for :func:`free_least_norm`.
    first_step, min_step : float, optional
        First and smallest step in ``lam`` (defaults 0.1, 1e-3).
    max_steps : int, optional
        Steps attempted at most (default 80).
    tol : float, optional
        Residual of each step (default 1e-6).
    rtol : float, optional
        Integration tolerance (default 1e-7).

    Returns
    -------
    z : numpy.ndarray, shape (fb.size,)
        The last solution (at ``lam = 1`` when the continuation arrived).
    lam : float
        The ``lam`` reached (-1 when ``z`` did not solve the start).
    steps : int
        Steps attempted.
    """
    def at(lam: float) -> FreeBoundary:
        return FreeBoundary(fb.robot, fb.series, fb.nodes, ya_start + lam * (fb.ya0 - ya_start),
                            yb_start + lam * (fb.yb0 - yb_start))

    z, err, _ = free_least_norm(at(0.0), z, scale, tol=tol, max_iter=10, stall_iter=10, rtol=rtol, restarts=2)
    if err > tol:
        return z, -1.0, 0
    lam, h, previous, steps = 0.0, first_step, None, 0
    while lam < 1.0 and steps < max_steps and h >= min_step:
        nxt = min(1.0, lam + h)
        guess = z if previous is None else z + (z - previous[1]) * ((nxt - lam) / (lam - previous[0]))
        found, err, it = free_least_norm(at(nxt), guess, scale, tol=tol, max_iter=10, stall_iter=10, rtol=rtol,
                                         restarts=1)
        steps += 1
        if err <= tol:
            previous, lam, z = (lam, z), nxt, found
            h *= 2.0 if it <= 3 else 1.0 if it <= 6 else 0.7
        else:
            h /= 2.0
    return z, lam, steps
