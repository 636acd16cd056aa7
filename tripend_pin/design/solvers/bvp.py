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

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.integrate import solve_bvp

from ..._threads import one_blas_thread
from ..._validate import as_array, as_count, as_scalar, as_vector, positive
from ...errors import ArgumentError, DesignError, ParameterError
from ...model import CartPendulum, check_robot
from ..results.maneuver import Maneuver
from ..results.series import BASES, CartSeries
from .bvp_problem import BVPOptions, BVPProblem
from .shooting import shooting_newton, shooting_nodes, two_sided_reference

__all__ = ["design", "continuation_step", "initial_mesh"]


def _polish(prob: BVPProblem, p: np.ndarray, sol, max_iter: int = 8,
            segment: float = 0.25) -> tuple[np.ndarray, float, int]:
    """:func:`shooting_newton` from the collocation solution ``sol``; returns (p, residual, iterations)."""
    nodes = shooting_nodes(prob.series.duration, segment)
    z0 = np.concatenate([np.asarray(sol(t), float) for t in nodes[1:-1]] + [p])
    z, err, it = shooting_newton(prob, nodes, z0, max_iter=max_iter)
    return z[(nodes.size - 2) * 2 * prob.n:], err, it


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


@one_blas_thread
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
    except (np.linalg.LinAlgError, ValueError) as exc:  # a diverged iterate (NaN) stops scipy's Newton
        raise DesignError(f"BVP for {name!r} did not converge: solve_bvp failed: {exc}") from exc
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
