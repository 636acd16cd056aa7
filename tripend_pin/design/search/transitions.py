"""Transitions between the equilibria of the n-link pendulum on a cart.

Each link of the pendulum rests either upright (``"u"``, theta = 0) or hanging
(``"d"``, theta = pi modulo 2 pi), so there are ``2^n`` equilibria and
``2^n (2^n - 1)`` transitions between them (56 for the triple pendulum).  An
equilibrium is named by a string of ``u``/``d`` per link, base link first
(``"ddd"`` hanging, ``"uuu"`` upright, ``"udu"``, ...).  :func:`transition` designs
one of them, from rest to rest with the cart at ``x_c = 0`` at both ends;
:func:`~tripend_pin.design.transition_table.transitions` designs all of them.

Method.  The square design of :func:`~tripend_pin.design.bvp.design` (``2 n``
coefficients, collocation from a straight-line mesh) converges for the swing-up
only.  Here the links' boundary value problem is solved by *multiple shooting*
with spare cosine terms (``2 n + spare`` coefficients, the cart at rest at
``x_c = 0`` at both ends by construction), from a smooth initial guess (the link
angles blended from start to goal by ``3 s^2 - 2 s^3``, cart at rest), by a
Levenberg-Marquardt iteration with *least-norm* steps: the unknowns outnumber the
equations, and the steps are the smallest changes of the node states and of the
cart-acceleration amplitudes (coefficients weighted by ``omega_k^2``) that reduce
the residual (:func:`~tripend_pin.design.least_norm.least_norm_solve`; the first steps
integrate at a coarse tolerance).  The result is polished by chord steps at the integration
tolerance ``polish_rtol`` (DOP853 at 3e-14): a forward integration through the unstable
equilibria magnifies any imprecision of the coefficients by the design's *amplification*
(``stats["amplification"]``, up to ``1e13`` for slow designs between upright poses), so
the coefficients must be as exact as double precision allows.

Turning directions: a link that changes between up and down turns by ``+pi``
(``direction = +1``, counter-clockwise) or ``-pi`` (``-1``); a link that keeps its
equilibrium turns by ``0`` (``direction = 0``) or a full ``+-2 pi`` (``+-1``).  With
``duration=None`` (and ``directions=None``) :func:`transition` scans durations and
directions (:class:`~tripend_pin.design.transition_scan.TransitionOptions`, mirror images
left out on a symmetric robot) and keeps the first feasible design whose forward integration
(:meth:`Maneuver.verify`) meets the goal to ``max_boundary_error``
(:func:`~tripend_pin.design.transition_scan.scan`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..._threads import one_blas_thread
from ..._validate import as_count, positive
from ...errors import ArgumentError, DesignError
from ...model import CartPendulum, check_robot
from ..problems.defaults import time_scale
from ..problems.spare_guess import fit_series
from ..results.maneuver import Maneuver
from ..results.series import CartSeries
from ..solvers.bvp_problem import BVPProblem
from ..solvers.least_norm import least_norm_solve
from ..solvers.optimal import optimize
from ..solvers.shooting import dense_reference, shooting_nodes
from .transition_scan import Seeded, TransitionOptions, boundary_error, scan as run_scan

__all__ = ["transition", "equilibria", "transition_names", "boundary_angles", "direction_candidates",
           "mirror_symmetric", "check_equilibrium", "check_directions"]


TWO_PI = 2.0 * np.pi


def equilibria(n_links: int) -> list[str]:
    """The ``2^n`` equilibria as ``u``/``d`` strings, hanging first (``"dd..d"``, ..., ``"uu..u"``).

    Parameters
    ----------
    n_links : int
        Number of links, >= 1.

    Returns
    -------
    list of str
        ``2^n_links`` names, base link first.

    Raises
    ------
    ParameterError
        ``n_links`` not an integer >= 1.
    """
    n = as_count("n_links", n_links, 1)
    return ["".join(c) for c in itertools.product("du", repeat=n)]


def transition_names(n_links: int) -> list[tuple[str, str]]:
    """All ``2^n (2^n - 1)`` ordered pairs ``(start, goal)`` of distinct equilibria.

    Parameters
    ----------
    n_links : int
        Number of links, >= 1.

    Returns
    -------
    list of tuple (str, str)
        In the order of :func:`equilibria` (start outer, goal inner).

    Raises
    ------
    ParameterError
        ``n_links`` not an integer >= 1.
    """
    eq = equilibria(n_links)
    return [(a, b) for a in eq for b in eq if a != b]


def check_equilibrium(name: str, value: Any, n: int) -> str:
    """``value`` if it names an equilibrium of ``n`` links (``u``/``d`` per link), else ArgumentError naming ``name``.

    Parameters
    ----------
    name : str
        Argument name for the message.
    value : object
        The candidate name.
    n : int
        Number of links.

    Returns
    -------
    str
        ``value``.

    Raises
    ------
    ArgumentError
        Not a string of ``n`` letters ``u``/``d``.
    """
    if not (isinstance(value, str) and len(value) == n and set(value) <= {"u", "d"}):
        raise ArgumentError(f"{name} must be a string of {n} letters 'u'/'d' (base link first), got {value!r:.40}")
    return value


def _default_directions(start: str, goal: str) -> tuple[int, ...]:
    """Going up: -1 (from +pi to 0, the catalogue's swing-up); going down: +1 (back to +pi); staying: 0."""
    return tuple(0 if a == b else (-1 if b == "u" else 1) for a, b in zip(start, goal))


def check_directions(directions: Any, n: int) -> tuple[int, ...]:
    """``directions`` as a tuple of ``n`` values in ``(-1, 0, +1)``, else ArgumentError.

    Parameters
    ----------
    directions : sequence of int
        The turns per link (:func:`boundary_angles`).
    n : int
        Number of links.

    Returns
    -------
    tuple of int

    Raises
    ------
    ArgumentError
        Not ``n`` integers in ``(-1, 0, +1)``.
    """
    try:
        d = tuple(int(v) for v in directions)
        ok = len(d) == n and all(v in (-1, 0, 1) and v == w for v, w in zip(d, directions))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ArgumentError(f"directions must be {n} values in (-1, 0, +1), got {directions!r:.60}")
    return d


def direction_candidates(start: str, goal: str, mirror: bool = False) -> list[tuple[int, ...]]:
    """Turning directions of a transition, the default first, then by the number of links that differ from it.

    A link that changes turns by ``pi * d`` (``d = +-1``); a link that keeps its equilibrium
    by ``2 pi * d`` (``d`` in ``0, +1, -1``).

    Parameters
    ----------
    start, goal : str
        Equilibria (``u``/``d`` per link, base link first), of equal length.
    mirror : bool, optional
        Leave out the mirror image ``-d`` of every set ``d`` already listed (default False).  On a
        robot symmetric under ``x -> -x`` (:func:`mirror_symmetric`) the transition with ``-d`` is
        the mirror image of the one with ``d``: the same durations, peaks and errors.

    Returns
    -------
    list of tuple of int
        Every combination (``2^changing 3^staying``, half of them with ``mirror``), each of length ``n``.

    Raises
    ------
    ArgumentError
        ``start`` or ``goal`` not a ``u``/``d`` string of the same length.
    """
    n = len(start) if isinstance(start, str) else 0
    check_equilibrium("start", start, max(n, 1))
    check_equilibrium("goal", goal, max(n, 1))
    default = _default_directions(start, goal)
    options = [(v, -v) if v else (0, 1, -1) for v in default]
    combos = sorted(itertools.product(*options), key=lambda d: sum(a != b for a, b in zip(d, default)))
    if not mirror:
        return combos
    kept: list[tuple[int, ...]] = []
    seen: set[tuple[int, ...]] = set()
    for d in combos:
        if d not in seen:
            kept.append(d)
            seen.update((d, tuple(-v for v in d)))
    return kept


def mirror_symmetric(robot: CartPendulum, samples: int = 4, seed: int = 0) -> bool:
    """Whether the robot's dynamics are symmetric under the mirror ``x -> -x`` (all positions and rates, ``u -> -u``).

    Checked at random states: ``f(-x, -u) = -f(x, u)`` to 1e-9 relative.  A chain of links whose
    centres of mass lie on their axes (the bundled robot, every preset) is symmetric; a URDF with
    a link's centre of mass off its axis is not.

    Parameters
    ----------
    robot : CartPendulum
        The model.
    samples : int, optional
        Random states tried (default 4), >= 1.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng` (default 0).

    Returns
    -------
    bool

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum.
    ParameterError
        ``samples`` not an integer >= 1.
    """
    check_robot(robot)
    rng = np.random.default_rng(seed)
    for _ in range(as_count("samples", samples, 1)):
        x, u = rng.normal(size=robot.nx), float(rng.normal())
        f, g = robot.dynamics(x, u), robot.dynamics(-x, -u)
        if not np.allclose(g, -f, rtol=1e-9, atol=1e-9 * max(1.0, float(np.max(np.abs(f))))):
            return False
    return True


def boundary_angles(start: str, goal: str, directions: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Absolute link angles at the start and the end of a transition.

    A hanging link starts at ``theta = pi``, an upright one at 0; the end angle is the
    start angle plus the turn (``pi d`` for a link that changes, ``2 pi d`` for one that stays).

    Parameters
    ----------
    start, goal : str
        Equilibria (``u``/``d`` per link, base link first).
    directions : sequence of int, optional
        Per link in ``(-1, 0, +1)`` (a changing link needs ``+-1``); default
        :func:`direction_candidates`' first.

    Returns
    -------
    theta_start, theta_goal : ndarray, shape (n,)
        [rad].

    Raises
    ------
    ArgumentError
        Bad names, or directions that are not one value in (-1, 0, 1) per link (+-1 where the link changes).
    """
    n = len(start) if isinstance(start, str) else 1
    check_equilibrium("start", start, n)
    check_equilibrium("goal", goal, n)
    d = _default_directions(start, goal) if directions is None else check_directions(directions, n)
    ta = np.array([np.pi if c == "d" else 0.0 for c in start])
    turn = np.empty(n)
    for i, (a, b) in enumerate(zip(start, goal)):
        if a != b and d[i] == 0:
            raise ArgumentError(f"link {i + 1} goes from {a!r} to {b!r}: its direction must be +1 or -1, got 0")
        turn[i] = (np.pi if a != b else TWO_PI) * d[i]
    return ta, ta + turn


def _smooth_guess(ya: np.ndarray, yb: np.ndarray, nodes: np.ndarray) -> list[np.ndarray]:
    """Link states at the interior nodes: angles blended by ``3 s^2 - 2 s^3`` (rates its derivative)."""
    T = nodes[-1]
    n = ya.size // 2
    out = []
    for t in nodes[1:-1]:
        s = t / T
        out.append(np.r_[ya[:n] + (yb[:n] - ya[:n]) * s * s * (3.0 - 2.0 * s),
                         (yb[:n] - ya[:n]) * 6.0 * s * (1.0 - s) / T])
    return out


def _reversed_guess(reverse: Maneuver, series: CartSeries, ta: np.ndarray, nodes: np.ndarray) -> list[np.ndarray]:
    """Initial iterate from the time reversal of the opposite transition ``reverse`` (goal to start).

    ``theta(t) = theta_rev(T - t) + shift``, rates negated (exact without friction); the cart
    position ``x_c(T - t)`` is fitted by ``series`` in least squares.  ``shift`` (multiples of
    2 pi) maps the reversed end angles onto ``ta``.
    """
    T = series.duration
    n = ta.size
    scale = reverse.duration / T  # reverse may have another duration: stretched
    X = reverse.states(reverse.duration - nodes[:-1] * scale)
    shift = ta - X[0, 1:n + 1]
    S = [np.r_[X[i, 1:n + 1] + shift, -X[i, n + 2:] * scale] for i in range(1, nodes.size - 1)]
    t = np.linspace(0.0, T, 200)
    return S + [fit_series(series, t, reverse.states(reverse.duration - t * scale)[:, 0])]


def _design(robot: CartPendulum, start: str, goal: str, duration: float, directions: tuple[int, ...],
            opts: TransitionOptions, reverse: Maneuver | None = None) -> Maneuver:
    """One transition of fixed duration and directions (raises DesignError with ``.result`` when unconverged).

    The initial iterate is the smooth blend of the boundary angles, or the time reversal of
    ``reverse`` (a design of the opposite transition).
    """
    t_start = time.perf_counter()
    n = robot.n_links
    ta, tb = boundary_angles(start, goal, directions)
    zero = np.zeros(n)
    ya, yb = np.r_[ta, zero], np.r_[tb, zero]
    k = 2 * n + opts.spare
    series = CartSeries("cosine", duration, k)
    prob = BVPProblem(robot, series, ya, yb)
    nodes = shooting_nodes(duration, opts.segment)
    m, N = nodes.size - 1, 2 * n
    o = (m - 1) * N
    scale = np.r_[np.ones(o), 1.0 / series.omegas[2:] ** 2]  # least-norm in the acceleration amplitudes
    z0 = np.concatenate(_smooth_guess(ya, yb, nodes) + [np.zeros(k)] if reverse is None
                        else _reversed_guess(reverse, series, ta, nodes))
    sol = least_norm_solve(prob, nodes, z0, scale, tol=opts.tol, max_iter=opts.max_iter, stall_iter=opts.stall_iter,
                           rtol=opts.rtol, coarse_rtol=opts.coarse_rtol, polish_rtol=opts.polish_rtol)
    z, err, iterations, polish = sol.z, sol.residual, sol.steps, sol.polish_steps
    p = np.asarray(z[o:], float)
    success = bool(err < 1e-9 and np.all(np.isfinite(p)))
    t_grid = np.linspace(0.0, duration, max(int(np.ceil(duration / 1e-3)) + 1, 3))
    S = [ya] + [z[i * N:(i + 1) * N] for i in range(m - 1)]
    # a candidate that did not converge keeps zeros (the scan only ranks it): no segment-wise integration
    y_grid, gap = dense_reference(prob, p, t_grid, success, nodes, S if success else None)
    name = f"{start}-{goal}"
    settings = {"duration": duration, "eta0": ta.tolist(), "eta_dot0": zero.tolist(), "eta_T": tb.tolist(),
                "eta_dot_T": zero.tolist(), "cart": [0.0, 0.0, 0.0, 0.0], "basis": "cosine", "n_params": k,
                "start": start, "goal": goal, "directions": list(directions), "method": "transition",
                "options": dataclasses.asdict(opts)}
    stats = {"iterations": iterations, "seed": "smooth" if reverse is None else f"reversed {reverse.name}",
             "polish_iterations": polish, "shooting_residual": err, "segments": m,
             "residual_history": sol.history, "amplification": sol.amplification,
             "two_sided_gap": gap, "design_time": time.perf_counter() - t_start}
    message = "converged" if success else f"shooting residual {err:.3g} after {iterations} steps"
    man = Maneuver(robot, series, p, t_grid, y_grid.T, settings=settings, stats=stats, success=success,
                   status=0 if success else 1, message=message, periodic=False, name=name)
    if not success:
        raise DesignError(f"transition {name} (T={duration:g} s, directions {list(directions)}) did not converge: "
                          f"{message}", result=man)
    return man


# ---------------------------------------------------------------------------- the scan
Candidate = tuple[float, tuple[int, ...]]


def _candidates(robot: CartPendulum, start: str, goal: str, duration: float | None,
                directions: tuple[int, ...] | None, opts: TransitionOptions, extra: bool = False) -> list[Candidate]:
    """The first scan's candidates (direction-major), or with ``extra`` the second scan's (duration-major).

    The second scan leaves out the first scan's candidates; with a given ``duration`` both scans
    try that duration only (the second with ``extra_direction_sets`` sets).
    """
    scale = time_scale(robot)
    mirror = opts.mirror and mirror_symmetric(robot)
    sets = direction_candidates(start, goal, mirror=mirror)
    if directions is not None:
        return [(T, directions) for T in ((duration,) if duration is not None else
                                          tuple(round(scale * T, 3) for T in opts.durations))]
    first_T = tuple(round(scale * T, 3) for T in opts.durations) if duration is None else (duration,)
    first = [(T, d) for d in sets[:opts.max_direction_sets] for T in first_T]
    if not extra:
        return first
    seen = set(first)
    extra_T = tuple(round(scale * T, 3) for T in opts.extra_durations) if duration is None else (duration,)
    return [(T, d) for T in extra_T for d in sets[:opts.extra_direction_sets] if (T, d) not in seen]


@one_blas_thread
def transition(robot: CartPendulum, start: str, goal: str, duration: float | None = None,
               directions: Sequence[int] | None = None, *, options: TransitionOptions | None = None,
               reverse: Maneuver | None = None, scan: bool = True) -> Maneuver:
    """Design the transition from equilibrium ``start`` to equilibrium ``goal`` (rest to rest, cart at 0).

    Parameters
    ----------
    robot : CartPendulum
        Model the transition is designed on.
    start, goal : str
        Equilibria, one ``u`` (upright) or ``d`` (hanging) per link, base link first; distinct.
    duration : float, optional
        T [s]; None: the durations of ``options`` are tried.
    directions : sequence of int, optional
        Turn of each link (:func:`boundary_angles`); None: :func:`direction_candidates` are tried.
    options : TransitionOptions, optional
        Scan and solver settings.
    reverse : Maneuver, optional
        A converged design of the opposite transition (``goal`` to ``start``): its time
        reversal (exact for the frictionless model) is tried first, with its duration and the
        opposite directions (unless ``duration`` / ``directions`` are given), before the scan.
    scan : bool, optional
        With ``reverse``: False tries the reversal only (default True: then the scan).

    Returns
    -------
    Maneuver
        Named ``"<start>-<goal>"``; the first feasible design of the scan that forward integration
        confirms (``max_boundary_error``; else the second scan's, ``extra_durations`` and
        ``extra_direction_sets``, at ``duration`` only when it is given), else the most
        exact feasible one, else the converged design with the smallest peak acceleration
        (re-optimised into the limits when ``options.optimize``); ``settings["scan"]`` lists the
        candidates tried.

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, bad names (or ``start == goal``), bad directions or options,
        or ``reverse`` not a design of the opposite transition.
    ParameterError
        ``duration`` not > 0.
    DesignError
        No candidate converged.
    """
    check_robot(robot)
    n = robot.n_links
    check_equilibrium("start", start, n)
    check_equilibrium("goal", goal, n)
    if start == goal:
        raise ArgumentError(f"start and goal must differ, got {start!r} twice")
    opts = TransitionOptions() if options is None else options
    if not isinstance(opts, TransitionOptions):
        raise ArgumentError(f"options must be a TransitionOptions, got {type(opts).__name__}")
    T = None if duration is None else positive("duration", duration)
    d = None if directions is None else check_directions(directions, n)
    if d is not None:
        boundary_angles(start, goal, d)  # checks that changing links turn
    candidates: list[Seeded] = []
    if reverse is not None:
        if not (isinstance(reverse, Maneuver) and reverse.success and reverse.settings.get("start") == goal
                and reverse.settings.get("goal") == start and reverse.robot.n_links == n):
            raise ArgumentError(f"reverse must be a converged design of the transition {goal}-{start}")
        d_rev = tuple(-int(v) for v in reverse.settings["directions"])
        candidates.append((reverse.duration if T is None else T, d_rev if d is None else d, reverse))
    if scan or reverse is None:
        candidates += [(T_, d_, None) for T_, d_ in _candidates(robot, start, goal, T, d, opts)]

    def designer(T: float, d: tuple[int, ...], seed: Any) -> Maneuver:
        if isinstance(seed, Maneuver) and seed.settings.get("start") == start:
            return seed  # a design of this very transition, carried over from the first scan
        return _design(robot, start, goal, T, d, opts, seed)

    def scan_all(todo: list[Seeded]) -> tuple[Maneuver | None, list[dict[str, Any]]]:
        return run_scan(todo, designer, stop_at_feasible=opts.stop_at_feasible,
                        max_boundary_error=opts.max_boundary_error, max_amplification=opts.max_amplification)

    best, log = scan_all(candidates)

    def good(m: Maneuver | None) -> bool:
        return m is not None and m.feasibility().ok and boundary_error(m) <= opts.max_boundary_error

    if (scan or reverse is None) and d is None and (opts.extra_durations or T is not None) and not good(best):
        second: list[Seeded] = [(T_, d_, None) for T_, d_ in _candidates(robot, start, goal, T, None, opts,
                                                                         extra=True)]
        seeds: list[Seeded] = [] if best is None else [(best.duration, tuple(best.settings["directions"]), best)]
        better, more = scan_all(seeds + second)
        log += more[len(seeds):]
        best = better
    if best is None:
        raise DesignError(f"no candidate design of transition {start}-{goal} converged ({len(log)} tried): "
                          + "; ".join(f"T={e['duration']:g} {e['directions']}" for e in log))
    if opts.optimize and not best.feasibility().ok:
        best = _into_limits(best, log)
    best.settings["scan"] = log
    return best


def _into_limits(m: Maneuver, log: list[dict[str, Any]]) -> Maneuver:
    """The least-effort re-design of ``m`` within the limits (:func:`~.optimal.optimize`), else ``m``."""
    try:
        opt = optimize(m, "effort")
    except DesignError as exc:
        log.append({"duration": m.duration, "directions": m.settings["directions"], "success": False,
                    "optimized": True, "message": str(exc)[:200]})
        return m
    feas = opt.feasibility()
    log.append({"duration": m.duration, "directions": m.settings["directions"], "success": True, "optimized": True,
                "feasible": feas.ok, "boundary_error": boundary_error(opt) if feas.ok else math.nan,
                "peak_acceleration": feas.peak_acceleration, "violations": feas.violations})
    opt.name = m.name
    opt.settings.update(start=m.settings["start"], goal=m.settings["goal"], directions=m.settings["directions"],
                        method="transition+effort")
    return opt
