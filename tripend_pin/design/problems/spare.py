"""Any manoeuvre of the catalogue with spare series terms, by least-norm multiple shooting (any number of links).

The square designs of :mod:`~tripend_pin.design.catalog` have exactly ``2 n`` free series
coefficients and are solved by collocation from a straight-line mesh; for a quadruple
pendulum that rarely converges.  :func:`spare_design` designs the same five manoeuvres
(``swing_up``, ``swing_down``, ``periodic``, ``entry``, ``defuse``: the catalogue's boundary
states, bases and names) with ``2 n + spare`` coefficients by multiple shooting
(:mod:`~tripend_pin.design.spare_solver`):

1. an initial iterate per kind: the swings either the cubic Hermite blend of the boundary
   states or a continuation from the hanging rest (:attr:`SpareSettings.swing_seed`); the
   orbit the turning link as a free compound pendulum stretched to the period; entry and
   defuse a continuation from the orbit (the rates at the rest end lowered), else the
   Hermite blend; or a design of another duration stretched (``guess=``).  The opposite
   manoeuvre of a design (swing-down of a swing-up, defuse of an entry) is
   :func:`~tripend_pin.design.reversal.reversed_spare`, from its (mirrored) time reversal;
2. damped least-norm Gauss-Newton steps (:func:`~tripend_pin.design.spare_solver.free_least_norm`),
   the orbit's top-link rate a free unknown unless ``theta_dot0`` is given: the solver picks
   the rate that suits the period;
3. least-effort steps on the solution set with a hinge penalty of the cart's limits
   (:func:`~tripend_pin.design.spare_solver.least_effort`, :func:`limit_rows`);
4. Newton's polish at the integration tolerance of the square design
   (:func:`~tripend_pin.design.bvp.shooting_newton`) and the two-sided dense reference;
5. optionally (:attr:`SpareSettings.into_limits`) the re-design within the limits by
   :func:`~tripend_pin.design.optimal.optimize`.

Segments: ``2.2 / lambda_max`` (at most 0.25 s), ``lambda_max`` the fastest growth rate at the
upright (21.4 1/s for the benchmark's quadruple, 11.8 1/s for the bundled triple)
(:func:`shooting_segment`).  :mod:`~tripend_pin.design.spare_scan` scans durations, directions
and rates, verifies each design by forward integration and ranks them as the automatic
design does, and designs the five phases of the complete sequence.

Limit of verification: near the upright a forward integration multiplies its error by about
``exp(lambda_max t)``; with ``lambda_max = 21.4`` 1/s an integration at rtol 1e-12
(:meth:`Maneuver.verify`) confirms a manoeuvre whose links stay upright for more than about a
second only to 1e-5 .. 1e-1 (the amplification
:func:`~tripend_pin.design.least_norm.maneuver_amplification` times 1e-16 .. 1e-15), which is
the case of the quadruple's orbits over 1 s, its entry and its defuse (their lower links are
upright throughout).  The automatic design confirms those by the two-sided integration instead
(:func:`~tripend_pin.design.search.exactness`); the swings' smooth-guess designs linger near
the upright and through the horizontal and miss by more than round-off, the continuation's do
not.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..._threads import one_blas_thread
from ..._validate import as_count, as_vector, positive
from ...errors import ArgumentError, DesignError
from ...model import CartPendulum, check_robot
from ..results.maneuver import Maneuver
from ..results.series import CartSeries
from ..solvers.optimal import OptimalOptions, effort, optimize
from ..solvers.shooting import dense_reference, shooting_newton, shooting_nodes
from ..solvers.spare_solver import FreeBoundary, boundary_continuation, effort_rows, free_least_norm, least_effort
from .defaults import DEFAULT_DURATIONS, default_rates, default_turns, time_scale
from .spare_guess import fit_series, hermite_guess, path_guess, rotor_guess, rotor_rate

__all__ = ["SpareSettings", "spare_design", "into_limits", "limit_rows", "shooting_segment", "spare_durations",
           "SPARE_KINDS"]


#: The manoeuvres :func:`spare_design` designs (the catalogue's names).
SPARE_KINDS = ("swing_up", "swing_down", "periodic", "entry", "defuse")

TWO_PI = 2.0 * np.pi


@dataclasses.dataclass(frozen=True)
class SpareSettings:
    """Settings of :func:`spare_design` and :func:`~tripend_pin.design.spare_scan.spare_search` (validated).

    Attributes
    ----------
    spare : int
        Coefficients beyond the square design's ``2 n``, >= 0 (default 6, as the transitions).
    segment : float or None
        Multiple-shooting segment [s]; None: :func:`shooting_segment` (factor 3.2 for the
        continuation of a swing, else 2.2).
    tol : float
        Max-norm shooting residual at which the iteration stops (then polished to 1e-11).
    rtol : float
        Integration tolerance of the iteration and of the least-effort steps.
    max_iter : int
        Gauss-Newton steps per call of the iteration, >= 1.
    restarts : int
        Calls of the iteration at most, each while the previous one halved the residual, >= 1.
    effort_steps : int
        Least-effort steps at most (0: the least-norm solution as it is), >= 0: effort plus a
        hinge penalty of the track, speed and acceleration limits (:func:`limit_rows`).
    into_limits : bool
        Re-design a result beyond a limit for least effort within the limits
        (:func:`~tripend_pin.design.optimal.optimize`; default False: for n = 4 it takes minutes
        and hit its iteration limit in every case measured, the least-effort steps' hinge
        penalty of the limits usually suffices).
    rate_ratio : float
        Orbit with a free rate: the initial guess is the free compound pendulum that turns
        once in ``period / rate_ratio`` (default 0.9; the solver then sets the rate), > 0.
    swing_seed : {"auto", "hermite", "continuation"}
        Swings without ``guess``: start from the cubic Hermite blend of the boundary states
        (quick), or continue from the hanging rest to the upright
        (:func:`~tripend_pin.design.spare_solver.boundary_continuation`, slower, but its designs
        do not linger near the upright, so that forward integration confirms them);
        ``"auto"``: Hermite when the fastest growth rate at the upright is below 15 1/s
        (the bundled triple: 11.8), else continuation (the quadruple: 21.4).

    Raises
    ------
    ParameterError
        A count or tolerance out of range.
    """

    spare: int = 6
    segment: float | None = None
    tol: float = 1e-8
    rtol: float = 1e-8
    max_iter: int = 40
    restarts: int = 4
    effort_steps: int = 24
    into_limits: bool = False
    rate_ratio: float = 0.9
    swing_seed: str = "auto"

    def __post_init__(self) -> None:
        if self.swing_seed not in ("auto", "hermite", "continuation"):
            raise ArgumentError(f"swing_seed must be 'auto', 'hermite' or 'continuation', got {self.swing_seed!r}")
        object.__setattr__(self, "spare", as_count("spare", self.spare, 0))
        if self.segment is not None:
            object.__setattr__(self, "segment", positive("segment", self.segment))
        for name in ("tol", "rtol", "rate_ratio"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        object.__setattr__(self, "max_iter", as_count("max_iter", self.max_iter, 1))
        object.__setattr__(self, "restarts", as_count("restarts", self.restarts, 1))
        object.__setattr__(self, "effort_steps", as_count("effort_steps", self.effort_steps, 0))
        object.__setattr__(self, "into_limits", bool(self.into_limits))


def _growth(robot: CartPendulum) -> float:
    """The largest real part of the eigenvalues at the upright [1/s]."""
    A, _ = robot.linearize(robot.upright_state(), 0.0)
    return float(np.max(np.linalg.eigvals(A).real))


def shooting_segment(robot: CartPendulum, factor: float = 2.2) -> float:
    """Default segment of the spare designs: ``min(0.25, factor / lambda_max)`` [s].

    ``lambda_max`` is the largest real part of the eigenvalues of the model linearised at
    the upright: 11.8 1/s for the bundled triple (0.19 s), 21.4 1/s for the benchmark's
    quadruple (0.10 s).  Longer segments stall the iteration from a smooth guess on the
    quadruple; the continuation of the swings takes ``factor = 3.2`` (0.15 s on the quadruple:
    at 0.10 s its T = 2.2 s swing-up stalls at lam = 0.85, at 0.15 s it arrives).

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    factor : float, optional
        Growth allowed per segment (default 2.2), > 0.

    Returns
    -------
    float
        Segment length [s].

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    growth = _growth(robot)
    return min(0.25, positive("factor", factor) / growth) if growth > 0 else 0.25


def spare_durations(robot: CartPendulum, kind: str, orbit: Maneuver | None = None) -> tuple[float, ...]:
    """The durations :func:`~tripend_pin.design.spare_scan.spare_search` tries by default [s], in order.

    Swings: ``DEFAULT_DURATIONS[kind]`` times :func:`~tripend_pin.design.auto.time_scale` times
    1.0, 1.015, 1.05, 1.1, 1.2, 1.3 (finely near the default: on the benchmarks' quadruple the
    continuation from the hanging rest stalls at 2.17 s and converges at 2.2 s, where the design
    needs 97 % of the cart acceleration; 2.28 s converges on a branch 1.6 x beyond the track).
    Orbit: the scaled default period times 1.0, 0.95, 0.9, 0.85, 0.8 (longest first: least
    effort first, shorter ones verify better).  Entry and defuse: the
    orbit's period (else the scaled default period) times 1.0, 1.15, 1.3, 1.45.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    kind : str
        One of :data:`SPARE_KINDS`.
    orbit : Maneuver, optional
        Entry and defuse: the orbit they join.

    Returns
    -------
    tuple of float
        Durations [s].

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, or an unknown ``kind``.
    """
    check_robot(robot)
    _check_kind(kind)
    s = time_scale(robot)
    factors: tuple[float, ...]
    if kind in ("swing_up", "swing_down"):
        base, factors = DEFAULT_DURATIONS[kind] * s, (1.0, 1.015, 1.05, 1.1, 1.2, 1.3)
    elif kind == "periodic":
        base, factors = DEFAULT_DURATIONS["periodic"] * s, (1.0, 0.95, 0.9, 0.85, 0.8)
    else:
        base = orbit.duration if isinstance(orbit, Maneuver) else DEFAULT_DURATIONS["periodic"] * s
        factors = (1.0, 1.15, 1.3, 1.45)
    return tuple(round(base * f, 3) for f in factors)


def _check_kind(kind: Any) -> str:
    if kind not in SPARE_KINDS:
        raise ArgumentError(f"kind must be one of {SPARE_KINDS}, got {kind!r}")
    return str(kind)


def _directions(n: int, directions: Any) -> np.ndarray:
    d = -np.ones(n) if directions is None else as_vector("directions", directions, n)
    if not np.all(np.isin(d, (-1.0, 1.0))):
        raise ArgumentError(f"directions must be +1 or -1 per link, got {d.tolist()}")
    return d


def _orbit_rates(robot: CartPendulum, orbit: Any, theta_dot0: Any) -> np.ndarray:
    """The rates at the upright of the orbit that entry and defuse join."""
    n = robot.n_links
    if orbit is None:
        return default_rates(n) if theta_dot0 is None else as_vector("theta_dot0", theta_dot0, n)
    if not (isinstance(orbit, Maneuver) and orbit.periodic and orbit.success
            and orbit.robot.urdf_hash == robot.urdf_hash):
        raise ArgumentError("orbit must be a converged periodic Maneuver of this robot")
    rates = np.asarray(orbit.state(0.0)[robot.nq + 1:], float)
    if theta_dot0 is not None and np.max(np.abs(as_vector("theta_dot0", theta_dot0, n) - rates)) > 1e-9:
        raise ArgumentError(f"theta_dot0 {list(theta_dot0)} differs from the orbit's rates {rates.tolist()}")
    return rates


def _boundaries(robot: CartPendulum, kind: str, directions: Any, theta_dot0: Any,
                orbit: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, dict[str, Any]]:
    """``ya0, yb0``, the free-rate column (orbit without ``theta_dot0``) and the settings they record."""
    n, zero = robot.n_links, np.zeros(robot.n_links)
    turn = TWO_PI * default_turns(n)
    if kind in ("swing_up", "swing_down"):
        d = _directions(n, directions)
        rest = np.r_[-np.pi * d, zero]
        up = np.zeros(2 * n)
        ya, yb = (rest, up) if kind == "swing_up" else (up, rest)
        return ya, yb, None, {"directions": d.tolist()}
    if directions is not None:
        raise ArgumentError(f"{kind} takes no directions")
    if kind == "periodic":
        if orbit is not None:
            raise ArgumentError("periodic takes no orbit")
        if theta_dot0 is None:  # the top link's rate is an unknown of the design
            free = np.zeros((2 * n, 1))
            free[-1, 0] = 1.0
            return np.zeros(2 * n), np.r_[turn, zero], free, {"free_rate": True}
        rates = as_vector("theta_dot0", theta_dot0, n)
        if rates[-1] * turn[-1] <= 0.0:
            raise ArgumentError(f"the top link turns once counter-clockwise: its rate must be > 0, got {rates[-1]}")
        return np.r_[zero, rates], np.r_[turn, rates], None, {"free_rate": False}
    rates = _orbit_rates(robot, orbit, theta_dot0)
    if kind == "entry":
        return np.r_[-turn, zero], np.r_[zero, rates], None, {}
    return np.r_[zero, rates], np.r_[turn, zero], None, {}


def _continued(robot: CartPendulum, kind: str, guess: Any, settings: SpareSettings) -> bool:
    """Whether a swing starts from the continuation from the hanging rest (:attr:`SpareSettings.swing_seed`)."""
    if kind not in ("swing_up", "swing_down") or guess is not None:
        return False
    seed = settings.swing_seed
    return seed == "continuation" or (seed == "auto" and _growth(robot) >= 15.0)


def _initial(robot: CartPendulum, kind: str, fb: FreeBoundary, orbit: Maneuver | None,
             settings: SpareSettings, scale: np.ndarray, guess: Maneuver | None) -> tuple[np.ndarray, str]:
    """The initial iterate ``z`` and a label of where it came from."""
    n, series, nodes = robot.n_links, fb.series, fb.nodes
    ya, yb = fb.ya0, fb.yb0
    beta = np.zeros(fb.nb)
    label = "hermite"
    if guess is not None:
        if not (isinstance(guess, Maneuver) and guess.success and guess.name == kind
                and guess.robot.urdf_hash == robot.urdf_hash):
            raise ArgumentError(f"guess must be a converged {kind} design of this robot")
        states, t, x = path_guess(guess, nodes, ya[:n])
        if fb.nb:
            beta = np.array([float(guess.settings["eta_dot0"][-1]) * guess.duration / series.duration])
        return np.concatenate(states + [fit_series(series, t, x), beta]), f"stretched {guess.duration:g} s"
    if kind in ("entry", "defuse") and orbit is not None:
        states, t, x = path_guess(orbit, nodes, ya[:n])
        z = np.concatenate(states + [fit_series(series, t, x), beta])
        # the orbit solves the boundary states with its rates at both ends: lower those at the rest end
        rates = np.asarray(orbit.state(0.0)[robot.nq + 1:], float)
        ya_s, yb_s = np.r_[ya[:n], rates], np.r_[yb[:n], rates]
        z, lam, steps = boundary_continuation(fb, z, ya_s, yb_s, scale, max_steps=30)
        if lam >= 1.0:
            return z, "continued from the orbit"
        label = "hermite (the continuation from the orbit " + ("did not start)" if lam < 0 else
                                                               f"stalled at lam = {lam:.3g})")
    if kind == "periodic":
        T = series.duration
        if fb.nb:
            beta = np.array([rotor_rate(robot, n - 1, T / settings.rate_ratio)])
            yb = yb + fb.Ab @ beta
            ya = ya + fb.Aa @ beta
        states = hermite_guess(ya, yb, nodes)
        top = rotor_guess(robot, n - 1, float(ya[-1]), nodes)
        for s, (angle, rate) in zip(states, top):
            s[n - 1], s[-1] = angle, rate
        return np.concatenate(states + [np.zeros(series.n_params), beta]), "rotor"
    if _continued(robot, kind, guess, settings):
        base = ya if kind == "swing_up" else yb
        rest = np.concatenate([base] * (nodes.size - 2) + [np.zeros(fb.k)])
        z, lam, steps = boundary_continuation(fb, rest, base, base, scale)
        if lam < 1.0:
            raise DesignError(f"continuation of {kind!r} (T={series.duration:g} s) from the hanging rest stalled "
                              f"at lam = {lam:.3g} after {steps} steps")
        return z, "continuation"
    return np.concatenate(hermite_guess(ya, yb, nodes) + [np.zeros(series.n_params), beta]), label


def limit_rows(robot: CartPendulum, series: CartSeries, *, weight: float = 30.0, keep: float = 0.95,
               with_effort: bool = True) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Effort plus a hinge penalty of the cart's track, speed and acceleration limits, as least-squares rows.

    ``|L p + b|^2 = integral u^2 dt + weight^2 sum_i dt s^2 (|g(t_i)| - keep g_max)^2`` over the grid
    points (400 on ``[0, T]``) where ``|g| > keep g_max``, for ``g = x_c, x_c', u`` with
    ``s = u_max / x_max, u_max / v_max, 1`` (a violation of the track by 0.1 m counts as one of the
    acceleration by ``0.1 u_max / x_max``).  For :func:`~tripend_pin.design.spare_solver.least_effort`.

    Parameters
    ----------
    robot : CartPendulum
        The robot (its limits).
    series : CartSeries
        The cart series.
    weight : float, optional
        Penalty weight (default 30).
    keep : float, optional
        Fraction of each limit the penalty aims at (default 0.95).
    with_effort : bool, optional
        Include the effort (default); without it only the violations count (a design within
        the limits is left as it is).

    Returns
    -------
    callable
        ``rows(p) -> (L, b)``.
    """
    check_robot(robot)
    lim = robot.parameters
    effort = effort_rows(series)
    t = np.linspace(0.0, series.duration, 400)
    root = weight * math.sqrt(series.duration / 399.0)
    k = series.n_params
    parts = []
    for order, g_max, s in ((0, lim.x_max, lim.u_max / lim.x_max), (1, lim.v_max, lim.u_max / lim.v_max),
                            (2, lim.u_max, 1.0)):
        b0 = series.evaluate(t, np.zeros(k), order)
        A = np.column_stack([series.evaluate(t, e, order) - b0 for e in np.eye(k)])
        parts.append((b0, A, keep * g_max, root * s))

    def rows(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        L, b = effort(p)
        Ls, bs = ([L], [b]) if with_effort else ([np.zeros((0, k))], [np.zeros(0)])
        for b0, A, bound, w in parts:
            g = b0 + A @ p
            hot = np.abs(g) > bound
            if np.any(hot):
                Ls.append(w * A[hot])
                bs.append(w * (b0[hot] - np.sign(g[hot]) * bound))
        return np.vstack(Ls), np.concatenate(bs)

    return rows


def _beyond(robot: CartPendulum, series: CartSeries, p: np.ndarray) -> bool:
    """Whether the cart's track, speed or acceleration exceeds its limit on a fine grid."""
    lim = robot.parameters
    t = np.linspace(0.0, series.duration, 2000)
    return any(float(np.max(np.abs(series.evaluate(t, p, order)))) > g for order, g in
               ((0, lim.x_max), (1, lim.v_max), (2, lim.u_max)))


def _maneuver(robot: CartPendulum, kind: str, fb: FreeBoundary, z: np.ndarray, success: bool,
              settings: dict[str, Any], stats: dict[str, Any], message: str) -> Maneuver:
    """The manoeuvre of the iterate ``z`` (free parameters fixed): dense two-sided reference when converged."""
    prob = fb.problem(z)
    p = np.asarray(z[fb.offset:fb.offset + fb.k], float)
    T = fb.series.duration
    t_grid = np.linspace(0.0, T, max(int(np.ceil(T / 1e-3)) + 1, 3))
    y_grid, gap = dense_reference(prob, p, t_grid, success, fb.nodes, fb.nodes_of(z, prob))
    n = robot.n_links
    settings = {"duration": T, "eta0": prob.ya[:n].tolist(), "eta_dot0": prob.ya[n:].tolist(),
                "eta_T": prob.yb[:n].tolist(), "eta_dot_T": prob.yb[n:].tolist(), "cart": [0.0, 0.0, 0.0, 0.0],
                "basis": fb.series.basis, "n_params": fb.k, **settings}
    stats = {**stats, "two_sided_gap": gap, "effort": effort(fb.series, p)[0] if np.all(np.isfinite(p)) else math.nan}
    return Maneuver(robot, fb.series, p, t_grid, y_grid.T, settings=settings, stats=stats, success=success,
                    status=0 if success else 1, message=message, periodic=kind == "periodic", name=kind)


@one_blas_thread
def spare_design(robot: CartPendulum, kind: str, duration: float, *, directions: Any = None,
                 theta_dot0: Any = None, orbit: Maneuver | None = None,
                 guess: Maneuver | None = None, settings: SpareSettings | None = None) -> Maneuver:
    """Design one manoeuvre of the catalogue with spare series terms (least-norm multiple shooting).

    Boundary states, basis, name and ``periodic`` flag are those of the catalogue function of
    the same name (:mod:`~tripend_pin.design.catalog`): swings in the cosine basis from or to
    ``theta = -pi * directions`` at rest, the orbit, entry and defuse in the sine basis with
    the top link turning once (:func:`~tripend_pin.design.catalog.default_turns`), the cart at
    rest at ``x_c = 0`` at both ends.  The method is in the module docstring.

    Parameters
    ----------
    robot : CartPendulum
        Model the manoeuvre is designed on.
    kind : {"swing_up", "swing_down", "periodic", "entry", "defuse"}
        The manoeuvre.
    duration : float
        T [s] (the period for ``"periodic"``), > 0.
    directions : array_like, shape (n_links,), optional
        Swings: +1 or -1 per link (default all -1, as the catalogue).
    theta_dot0 : array_like, shape (n_links,), optional
        Orbit: the link rates at the upright (top link > 0); default None: the top link's rate
        is an unknown of the design, the others zero (``settings["eta_dot0"]`` holds the rate
        found).  Entry and defuse: the orbit's rates (default those of ``orbit``, else
        :func:`~tripend_pin.design.catalog.default_rates`).
    orbit : Maneuver, optional
        Entry and defuse: the periodic orbit they join (square or spare); it gives the rates and
        the initial guess (stretched to ``duration``).
    guess : Maneuver, optional
        A converged design of the same manoeuvre (same boundary states, another duration): it
        is stretched to ``duration`` as the initial guess (a continuation in the duration).
    settings : SpareSettings, optional
        Solver settings.

    Returns
    -------
    Maneuver
        ``n_params = 2 n + spare``; ``settings["method"]`` is ``"spare"`` (``"spare+effort"``
        when re-designed within the limits), ``stats`` holds the iteration counts, the shooting
        residual, the effort and the design time.

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, an unknown ``kind``, arguments the kind does not take,
        bad directions, ``orbit`` not a converged orbit of this robot, ``guess`` not a design of
        the same manoeuvre, ``settings`` not a SpareSettings.
    ParameterError
        ``duration`` not > 0.
    ShapeError, NonFiniteError
        Bad ``directions`` or ``theta_dot0``.
    DesignError
        The iteration did not converge (``.result`` holds the unconverged manoeuvre).
    """
    check_robot(robot)
    kind = _check_kind(kind)
    T = positive("duration", duration)
    opts = SpareSettings() if settings is None else settings
    if not isinstance(opts, SpareSettings):
        raise ArgumentError(f"settings must be a SpareSettings, got {type(opts).__name__}")
    started = time.perf_counter()
    n = robot.n_links
    ya, yb, free, recorded = _boundaries(robot, kind, directions, theta_dot0, orbit)
    continued = _continued(robot, kind, guess, opts)
    segment = shooting_segment(robot, 3.2 if continued else 2.2) if opts.segment is None else opts.segment
    series = CartSeries("cosine" if kind in ("swing_up", "swing_down") else "sine", T, 2 * n + opts.spare)
    nodes = shooting_nodes(T, segment)
    fb = FreeBoundary(robot, series, nodes, ya, yb, free, free)
    scale = np.r_[np.ones(fb.offset), 1.0 / series.omegas[2:] ** 2, np.ones(fb.nb)]
    z, seed = _initial(robot, kind, fb, orbit, opts, scale, guess)
    clock = {"seed_time": time.perf_counter() - started}
    z, err, steps = free_least_norm(fb, z, scale, tol=opts.tol, max_iter=opts.max_iter, stall_iter=opts.max_iter,
                                    rtol=opts.rtol, restarts=opts.restarts)
    clock["solve_time"] = time.perf_counter() - started - clock["seed_time"]
    record = {"method": "spare", "spare": opts.spare, "segment": segment, "seed": seed, **recorded,
              "options": dataclasses.asdict(opts)}
    stats: dict[str, Any] = {"iterations": steps, "segments": nodes.size - 1, "effort_steps": 0,
                             "polish_iterations": 0}
    polish = 0
    if err <= max(opts.tol, 1e-6):
        if opts.effort_steps:
            t0 = time.perf_counter()
            for weight in (30.0, 300.0, 3000.0):  # harder on the limits while the cart still exceeds one
                rows = limit_rows(robot, series, weight=weight, with_effort=not continued)
                z, accepted = least_effort(fb, z, scale, objective=rows, steps=opts.effort_steps, tol=opts.tol,
                                           rtol=opts.rtol, damping=1e-2 * weight ** 2 if continued else 0.0)
                stats["effort_steps"] += accepted
                if not _beyond(robot, series, z[fb.offset:fb.offset + fb.k]):
                    break
            clock["effort_time"] = time.perf_counter() - t0
        fixed = FreeBoundary(robot, series, nodes, *(y + (free @ z[fb.size - 1:] if free is not None else 0.0)
                                                     for y in (ya, yb)))
        zf, err, polish = shooting_newton(fixed.problem(z), nodes, z[:fixed.size], tol=1e-11, max_iter=4)
        fb, z = fixed, zf
    success = bool(err < 1e-9 and np.all(np.isfinite(z)))
    stats.update(shooting_residual=err, polish_iterations=polish, design_time=time.perf_counter() - started, **clock)
    message = "converged" if success else f"shooting residual {err:.3g} after {steps} steps"
    m = _maneuver(robot, kind, fb, z, success, record, stats, message)
    if not success:
        raise DesignError(f"spare design of {kind!r} (T={T:g} s) did not converge: {message}", result=m)
    if opts.into_limits and not m.feasibility().ok:
        m = into_limits(m, opts)
    return m


def into_limits(m: Maneuver, settings: SpareSettings | None = None) -> Maneuver:
    """The least-effort re-design of a spare design within the limits (:func:`~.optimal.optimize`), else ``m``.

    Parameters
    ----------
    m : Maneuver
        A converged :func:`spare_design`.
    settings : SpareSettings, optional
        Its settings (the number of spare terms).

    Returns
    -------
    Maneuver
        The re-design (``settings["method"] = "spare+effort"``, same name) when
        :func:`~tripend_pin.design.optimal.optimize` converged within the limits, else ``m``
        (``m.stats["into_limits"]`` says why).
    """
    opts = SpareSettings() if settings is None else settings
    started = time.perf_counter()
    try:
        out = optimize(m, "effort", OptimalOptions(spare=opts.spare, basis=m.series.basis,
                                                   segment=float(m.settings["segment"]), tol=1e-6))
    except DesignError as exc:
        m.stats["into_limits"] = f"failed: {str(exc)[:160]}"
        return m
    out.name = m.name
    out.settings.update(method="spare+effort", seed=m.settings["seed"])
    out.stats["design_time"] = m.stats["design_time"] + time.perf_counter() - started
    return out
