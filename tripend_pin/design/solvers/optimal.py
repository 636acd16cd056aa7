"""Optimal manoeuvres: spare series terms, least effort or least peak, boundary conditions still exact.

The square design of :func:`~tripend_pin.design.bvp.design` has exactly as many
free series coefficients as boundary conditions (``2 n``), so its motion is
whatever solution the initial guess lands on.  :func:`optimize` adds ``spare``
coefficients and chooses all of them to minimise an objective, subject to the
same boundary-value problem and the robot's limits:

* ``"effort"``: ``integral of u(t)^2 dt`` [m^2/s^3], in closed form
  (``T/2 sum_k (w_k^2 c_k)^2``: the basis functions are orthogonal on ``[0, T]``);
* ``"peak"``: ``max |u(t)|`` [m/s^2], as an epigraph variable bounding ``u`` on a grid;
* a callable ``objective(t, u) -> float`` of the cart acceleration ``u`` (M,)
  on the grid ``t`` (M,) (gradient by forward differences in the coefficients).

The problem is solved by sequential quadratic programming (:func:`scipy.optimize.minimize`,
SLSQP) on *multiple shooting* of the links' internal dynamics: the unknowns are
the series coefficients and the link states at the interior segment starts, the
equality constraints are the continuity and end conditions with their analytic
Jacobians (Pinocchio's ABA derivatives through the variational equations, the
same residual as the square design's polish), so the result meets its boundary
conditions to the square design's precision (``Maneuver.verify``).  Track,
speed and acceleration limits are linear in the coefficients and constrained on
a grid; afterwards all limits, the cart force included, are checked on the
dense reference and a violation raises :class:`~tripend_pin.errors.DesignError`.

Basis: with the cart at rest at both ends the optimised design uses the cosine
series (its end accelerations are free; the sine series forces ``u(0) = u(T) = 0``);
otherwise the square design's basis.  The cart acceleration may then jump where
two phases (or two periods of an orbit) meet; ``continuous_acceleration=True``
adds ``u(0) = u(T)`` for periodic manoeuvres, at a price (the orbit's effort is
about 126 instead of 96, docs/design.md).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy import optimize as sopt

from ..._threads import one_blas_thread
from ..._validate import as_count, positive
from ...errors import ArgumentError, DesignError
from ..results.maneuver import Maneuver
from ..results.series import CartSeries
from .bvp_problem import BVPProblem
from .shooting import dense_reference, shooting_newton, shooting_nodes, shooting_residual

__all__ = ["optimize", "OptimalOptions", "OBJECTIVES", "default_spare", "effort"]


OBJECTIVES = ("effort", "peak")
Objective = str | Callable[[np.ndarray, np.ndarray], float]


def default_spare(n_links: int) -> int:
    """The default number of spare series coefficients: ``3 n + 1`` (10 for the triple pendulum).

    Measured on the bundled robot (docs/design.md): with 10 spare terms the orbit's
    effort falls from 160 to about 96 and the swing-up's from 252 to about 179;
    more terms gain a few per cent at a higher cost per design.

    Parameters
    ----------
    n_links : int
        Number of links, >= 1.

    Returns
    -------
    int
    """
    return 3 * as_count("n_links", n_links, 1) + 1


@dataclasses.dataclass(frozen=True)
class OptimalOptions:
    """Settings of :func:`optimize` (validated on construction).

    Attributes
    ----------
    spare : int or None
        Spare series coefficients beyond the square design's ``2 n``; None:
        :func:`default_spare`.
    basis : {"sine", "cosine"} or None
        Series of the optimised design; None: cosine when the cart rests at both
        ends, else the square design's basis.
    grid : int
        Grid points on ``[0, T]`` of the linear limit constraints (and of a callable objective), >= 10.
    segment : float
        Multiple-shooting segment length [s] (about 0.25 s keeps the unstable internal
        dynamics well conditioned).
    max_iter : int
        SLSQP iterations.
    tol : float
        SLSQP tolerance on the objective.
    limit_margin : float
        Fraction of each limit kept free on the grid (the limits hold between grid points too).
    continuous_acceleration : bool
        For a periodic manoeuvre, also require ``u(0) = u(T)`` (no jump of the cart
        acceleration from one period to the next).
    rtol : float
        Integration tolerance of the shooting during the optimisation; the result is
        then polished by Newton's method at rtol 1e-12 (the square design's precision).
    peak_grid : int
        Grid points of the ``"peak"`` objective's bound ``|u(t_i)| <= gamma``, >= 10 (the peak
        between grid points is about 1 % higher; ``stats["objective"]`` is the peak on a 10x finer grid).
    """

    spare: int | None = None
    basis: str | None = None
    grid: int = 400
    segment: float = 0.25
    max_iter: int = 300
    tol: float = 1e-10
    limit_margin: float = 0.01
    continuous_acceleration: bool = False
    rtol: float = 1e-9
    peak_grid: int = 120

    def __post_init__(self) -> None:
        if self.spare is not None:
            object.__setattr__(self, "spare", as_count("spare", self.spare, 0))
        if self.basis not in (None, "sine", "cosine"):
            raise ArgumentError(f"basis must be None, 'sine' or 'cosine', got {self.basis!r}")
        object.__setattr__(self, "grid", as_count("grid", self.grid, 10))
        object.__setattr__(self, "segment", positive("segment", self.segment))
        object.__setattr__(self, "max_iter", as_count("max_iter", self.max_iter, 1))
        object.__setattr__(self, "tol", positive("tol", self.tol))
        margin = positive("limit_margin", self.limit_margin, strict=False)
        if margin >= 1.0:
            raise ArgumentError(f"limit_margin must be in [0, 1), got {margin}")
        object.__setattr__(self, "limit_margin", margin)
        object.__setattr__(self, "continuous_acceleration", bool(self.continuous_acceleration))
        object.__setattr__(self, "rtol", positive("rtol", self.rtol))
        object.__setattr__(self, "peak_grid", as_count("peak_grid", self.peak_grid, 10))


def effort(series: CartSeries, p: np.ndarray) -> tuple[float, np.ndarray]:
    """``integral_0^T u(t)^2 dt`` of a cart series and its gradient in ``p``, in closed form.

    Parameters
    ----------
    series : CartSeries
    p : ndarray, shape (series.n_params,)
        Free coefficients [m].

    Returns
    -------
    value : float
        [m^2/s^3].
    gradient : ndarray, shape (series.n_params,)
    """
    w2 = series.omegas ** 2
    C = series.coefficient_jacobian()
    a = w2 * series.coefficients(p)  # |acceleration amplitudes|; the basis is orthogonal with norm T/2
    T = series.duration
    return 0.5 * T * float(a @ a), T * (w2 * a) @ C


def _linear_rows(series: CartSeries, t: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """``(b, A)`` with ``d^order x_c / dt^order (t) = b + A p`` (the series is affine in ``p``)."""
    k = series.n_params
    b = series.evaluate(t, np.zeros(k), order)
    A = np.column_stack([series.evaluate(t, e, order) - b for e in np.eye(k)]) if k else np.zeros((t.size, 0))
    return b, A


def _bcs(m: Maneuver) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float, float]]:
    """Boundary link states ``ya, yb`` (2n,) and cart conditions of a designed manoeuvre."""
    s = m.settings
    try:
        ya = np.concatenate([s["eta0"], s["eta_dot0"]]).astype(float)
        yb = np.concatenate([s["eta_T"], s["eta_dot_T"]]).astype(float)
        x0, v0, xT, vT = (float(c) for c in s["cart"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ArgumentError(f"maneuver {m.name!r} does not record its boundary conditions (design settings): "
                            f"design it with tripend_pin.design.design or the catalogue") from exc
    return ya, yb, (x0, v0, xT, vT)


def _initial_coefficients(square: Maneuver, series: CartSeries, t: np.ndarray) -> np.ndarray:
    """Least-squares fit of ``series`` to the square design's cart position (fixed coefficients honoured)."""
    b, A = _linear_rows(series, t, 0)
    x = square.states(t)[:, 0] - square.offset[0]
    return np.linalg.lstsq(A, x - b, rcond=None)[0]


class _Objective:
    """Value and gradient of the objective in the NLP unknowns ``z = [S interior, p (, gamma)]``."""

    def __init__(self, objective: Objective, series: CartSeries, t: np.ndarray, offset: int) -> None:
        self.series, self.t, self.offset = series, t, offset
        self.kind = objective if isinstance(objective, str) else "callable"
        self.func = None if isinstance(objective, str) else objective
        self.b, self.A = _linear_rows(series, t, 2)
        k = series.n_params
        self.size = offset + k + (1 if self.kind == "peak" else 0)

    def value(self, p: np.ndarray) -> float:
        """The objective at the coefficients ``p`` (peak: on a grid 10x finer than the constraints')."""
        if self.kind == "effort":
            return effort(self.series, p)[0]
        if self.kind == "peak":
            fine = np.linspace(0.0, self.series.duration, 10 * self.t.size)
            return float(np.max(np.abs(self.series.evaluate(fine, p, 2))))
        return self.of_acceleration(self.b + self.A @ p)

    def of_acceleration(self, u: np.ndarray) -> float:
        """A callable objective at the cart accelerations ``u`` on the grid, checked to be a finite number."""
        assert self.func is not None
        try:
            out = float(self.func(self.t, u))
        except (TypeError, ValueError) as exc:
            raise ArgumentError(f"objective(t, u) must return a real number: {exc}") from exc
        if not math.isfinite(out):
            raise ArgumentError(f"objective(t, u) returned {out}; it must be finite")
        return out

    def __call__(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        o, k = self.offset, self.series.n_params
        g = np.zeros(self.size)
        p = z[o:o + k]
        if self.kind == "effort":
            f, g[o:o + k] = effort(self.series, p)
            return f, g
        if self.kind == "peak":
            g[-1] = 1.0
            return float(z[-1]), g
        u = self.b + self.A @ p
        f = self.of_acceleration(u)
        h = 1e-7 * max(1.0, float(np.max(np.abs(p))))
        for j in range(k):  # u is affine in p: one evaluation per coefficient
            g[o + j] = (self.of_acceleration(u + h * self.A[:, j]) - f) / h
        return f, g


@one_blas_thread
def optimize(square: Maneuver, objective: Objective = "effort", options: OptimalOptions | None = None) -> Maneuver:
    """Re-design ``square`` with spare series terms to minimise ``objective`` (same boundary conditions).

    Parameters
    ----------
    square : Maneuver
        A converged design (from :func:`~tripend_pin.design.bvp.design` or the catalogue): its
        boundary conditions, robot and duration define the problem, its motion is the initial guess.
    objective : {"effort", "peak"} or callable
        ``"effort"`` minimises ``integral u^2 dt``, ``"peak"`` minimises ``max |u|``; a callable
        ``objective(t, u) -> float`` receives the cart acceleration ``u`` (M,) [m/s^2] on the
        grid ``t`` (M,) [s] of ``options.grid`` points.
    options : OptimalOptions, optional
        Spare terms, basis, grid, solver settings.

    Returns
    -------
    Maneuver
        The optimised design (``n_params = 2 n + spare``).  ``stats["objective"]`` holds the
        objective's value, ``stats["square_objective"]`` the square design's,
        ``stats["optimizer"]`` SLSQP's ``success``, ``status``, ``message`` and
        iterations; ``settings`` adds ``objective``, ``spare`` and ``basis``.

    Raises
    ------
    ArgumentError
        ``square`` not a converged :class:`Maneuver` with recorded boundary conditions, an
        unknown objective, a callable that returns a non-number or a non-finite value, bad options.
    DesignError
        SLSQP did not converge, or the limits (track, speed, acceleration, force) leave no
        feasible design (``.result`` holds the best design found when there is one).

    Examples
    --------
    >>> from tripend_pin import CartPendulum
    >>> from tripend_pin.design import periodic_orbit
    >>> orbit = optimize(periodic_orbit(CartPendulum.default()), "effort")  # doctest: +SKIP
    >>> orbit.stats["objective"] < 100  # doctest: +SKIP
    True
    """
    if not isinstance(square, Maneuver):
        raise ArgumentError(f"square must be a Maneuver, got {type(square).__name__}")
    if not square.success:
        raise ArgumentError(f"square design {square.name!r} did not converge; optimise a converged design")
    if isinstance(objective, str):
        if objective not in OBJECTIVES:
            raise ArgumentError(f"objective must be one of {OBJECTIVES} or a callable, got {objective!r}")
    elif not callable(objective):
        raise ArgumentError(f"objective must be one of {OBJECTIVES} or a callable, got {type(objective).__name__}")
    opts = OptimalOptions() if options is None else options
    if not isinstance(opts, OptimalOptions):
        raise ArgumentError(f"options must be an OptimalOptions, got {type(opts).__name__}")
    started = time.perf_counter()
    robot, T, n = square.robot, square.duration, square.robot.n_links
    ya, yb, cart = _bcs(square)
    spare = default_spare(n) if opts.spare is None else opts.spare
    rest = cart[1] == 0.0 and cart[3] == 0.0
    basis = opts.basis or ("cosine" if rest else square.series.basis)
    series = CartSeries(basis, T, 2 * n + spare, *cart)
    k, N = series.n_params, 2 * n
    prob = BVPProblem(robot, series, ya, yb)
    nodes = shooting_nodes(T, opts.segment)
    m = nodes.size - 1
    o = (m - 1) * N  # the coefficients follow the interior states in z
    t = np.linspace(0.0, T, opts.grid)
    # the peak's epigraph rows are many active constraints at once: a coarser grid keeps SLSQP's steps cheap
    obj = _Objective(objective, series, np.linspace(0.0, T, opts.peak_grid) if objective == "peak" else t, o)
    # initial iterate: the square design's link states at the nodes and its cart motion fitted by the new series
    grid_states = square.grid_states
    S0 = [np.array([np.interp(tn, square.t, grid_states[:, j]) for j in range(N)]) for tn in nodes[1:-1]]
    p0 = _initial_coefficients(square, series, t)
    z0 = np.concatenate(S0 + [p0])
    if obj.kind == "peak":
        z0 = np.append(z0, np.max(np.abs(obj.b + obj.A @ p0)))

    residuals: dict[bytes, np.ndarray] = {}  # the last point's residual: SLSQP asks for it, then maybe its Jacobian

    def nodes_of(z: np.ndarray) -> list[np.ndarray]:
        return [ya] + [z[i * N:(i + 1) * N] for i in range(m - 1)]

    def shooting(z: np.ndarray) -> np.ndarray:
        key = z.tobytes()
        if key not in residuals:
            residuals.clear()
            residuals[key] = shooting_residual(prob, nodes, nodes_of(z), z[o:o + k], rtol=opts.rtol,
                                               jacobian=False)[0]
        return residuals[key]

    def shooting_jacobian(z: np.ndarray) -> np.ndarray:
        R, J = shooting_residual(prob, nodes, nodes_of(z), z[o:o + k], rtol=opts.rtol)
        assert J is not None
        Jz = np.zeros((R.size, z.size))
        Jz[:, :o + k] = J
        return Jz

    constraints = [{"type": "eq", "fun": shooting, "jac": shooting_jacobian}]

    def rows(b: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Az = np.zeros((A.shape[0], z0.size))
        Az[:, o:o + k] = A
        return b, Az

    prm = robot.parameters
    keep = 1.0 - opts.limit_margin
    coarse = np.linspace(0.0, T, max(20, opts.grid // 10))

    def bound(order: int, lim: float, times: np.ndarray) -> dict[str, Any]:
        """``|d^order x_c / dt^order| <= lim`` at ``times``, linear in the coefficients."""
        b, Az = rows(*_linear_rows(series, times, order))
        return {"type": "ineq", "fun": lambda z: np.r_[lim - b - Az @ z, lim + b + Az @ z],
                "jac": lambda z: np.vstack([-Az, Az])}

    # track, speed and acceleration of the cart: always on a coarse grid (they also keep SLSQP's steps, and
    # the integrations from far-off iterates, bounded), on the full grid once a solution violates them
    limits = []
    for order, limit in ((0, prm.x_max), (1, prm.v_max), (2, prm.u_max)):
        constraints.append(bound(order, keep * limit, coarse))
        limits.append((order, limit, bound(order, keep * limit, t)))
    if obj.kind == "peak":  # gamma - |u(t_i)| >= 0
        b, Az = rows(obj.b, obj.A)
        Ag = Az.copy()
        Ag[:, -1] = 1.0
        An = -Az
        An[:, -1] = 1.0
        constraints.append({"type": "ineq", "fun": lambda z: np.r_[Ag @ z - b, An @ z + b],
                            "jac": lambda z: np.vstack([Ag, An])})
    linear: tuple[np.ndarray, np.ndarray] | None = None
    if square.periodic and opts.continuous_acceleration:  # u(0) = u(T): no jump from one period to the next
        b, Az = rows(*_linear_rows(series, np.array([0.0, T]), 2))
        d = Az[0] - Az[1]
        constraints.append({"type": "eq", "fun": lambda z: np.array([d @ z + b[0] - b[1]]),
                            "jac": lambda z: d[None, :]})
        linear = (d[None, :o + k], np.array([b[0] - b[1]]))
    # the full-grid limits enter only once a solution violates them (checked on a 10x finer grid): most designs
    # stay far from the rig's limits, and a few thousand inactive rows slow every SLSQP step
    fine = np.linspace(0.0, T, 10 * opts.grid)
    active: list[int] = []
    z_start, iterations = z0, 0
    while True:
        with np.errstate(all="ignore"):
            try:
                res = sopt.minimize(obj, z_start, jac=True, method="SLSQP",
                                    constraints=constraints + [limits[i][2] for i in active],
                                    options={"maxiter": opts.max_iter, "ftol": opts.tol})
            except DesignError as exc:
                raise DesignError(f"optimisation of {square.name!r} failed: {exc}") from exc
        iterations += int(res.nit)
        p_try = res.x[o:o + k]
        new = [i for i, (order, limit, _) in enumerate(limits)
               if i not in active and np.max(np.abs(series.evaluate(fine, p_try, order))) > limit]
        if not new or not res.success:
            break
        active += new
        z_start = res.x
    z, residual, polish_iterations = shooting_newton(prob, nodes, res.x[:o + k], linear=linear, tol=1e-11,
                                                     max_iter=6)
    p = np.asarray(z[o:o + k], float)
    stats: dict[str, Any] = {
        "objective": obj.value(p), "square_objective": _square_value(obj, square),
        "optimizer": {"success": bool(res.success), "status": int(res.status), "message": str(res.message),
                      "iterations": iterations, "active_limits": [("x_max", "v_max", "u_max")[i] for i in active]},
        "shooting_residual": residual, "polish_iterations": polish_iterations, "optimize_time": 0.0, "segments": m,
    }
    success = bool(res.success) and residual < 1e-9 and bool(np.all(np.isfinite(p)))
    t_grid = np.linspace(0.0, T, max(int(np.ceil(T / 1e-3)) + 1, 3))
    y_grid, gap = dense_reference(prob, p, t_grid, success, nodes, [ya] + [z[i * N:(i + 1) * N] for i in range(m - 1)])
    stats["two_sided_gap"] = gap
    stats["optimize_time"] = time.perf_counter() - started
    name = objective if isinstance(objective, str) else "callable"
    settings = dict(square.settings, basis=basis, n_params=k, objective=name, spare=spare,
                    options=dataclasses.asdict(opts), square=square.name)
    out = Maneuver(robot, series, p, t_grid, y_grid.T, settings=settings, stats=stats, success=success,
                   status=int(res.status), message=str(res.message), periodic=square.periodic,
                   name=f"{square.name}_{name}", offset=square.offset)
    if not success:
        raise DesignError(f"optimising {square.name!r} for {name} did not converge: {res.message} "
                          f"(shooting residual {residual:.3g})", result=out)
    feas = out.feasibility()
    if not feas.ok:
        raise DesignError(f"the limits leave no feasible {name}-optimal design of {square.name!r}: "
                          + "; ".join(feas.violations), result=out)
    return out


def _square_value(obj: _Objective, square: Maneuver) -> float:
    """The objective of the square design, on the same footing (effort in closed form)."""
    if obj.kind == "effort":
        return effort(square.series, square.p)[0]
    if obj.kind == "peak":
        return float(np.max(np.abs(square.controls(np.linspace(0.0, square.duration, 10 * obj.t.size)))))
    return obj.of_acceleration(square.controls(obj.t))
