"""Transitions between the equilibria of the n-link pendulum on a cart (issue 14).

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
the residual.  The result is polished by Newton's method at the integration
tolerance of the square design (:func:`~tripend_pin.design.bvp.shooting_newton`),
so that :meth:`Maneuver.verify` meets the end state to about 1e-9.

Turning directions: a link that changes between up and down turns by ``+pi``
(``direction = +1``, counter-clockwise) or ``-pi`` (``-1``); a link that keeps its
equilibrium turns by ``0`` (``direction = 0``) or a full ``+-2 pi`` (``+-1``).  With
``duration=None`` (and ``directions=None``) :func:`transition` scans durations and
directions (:class:`TransitionOptions`) and keeps the first feasible design whose forward
integration (:meth:`Maneuver.verify`) meets the goal to ``max_boundary_error``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from .._validate import as_count, positive
from ..errors import ArgumentError, DesignError, ParameterError
from ..model import CartPendulum, check_robot
from .auto import time_scale
from .bvp import BVPProblem, segment_path, shooting_newton, shooting_nodes, two_sided_reference
from .least_norm import least_norm_shooting
from .maneuver import Maneuver
from .optimal import optimize
from .series import CartSeries

__all__ = ["transition", "equilibria", "transition_names", "boundary_angles", "TransitionOptions",
           "direction_candidates", "check_equilibrium", "boundary_error"]

TWO_PI = 2.0 * np.pi


@dataclasses.dataclass(frozen=True)
class TransitionOptions:
    """Settings of :func:`transition` and :func:`transitions` (validated on construction).

    Attributes
    ----------
    durations : tuple of float
        Durations [s] tried in this order when ``duration=None``, for the bundled robot: they are
        scaled by :func:`~tripend_pin.design.auto.time_scale` (``sqrt`` of the chain length's ratio).
    max_direction_sets : int
        Turning-direction combinations tried per duration when ``directions=None`` (the
        default directions first, then those that differ from them in the fewest links), >= 1.
    spare : int
        Cosine coefficients beyond the square design's ``2 n``, >= 0.
    segment : float
        Largest multiple-shooting segment [s].
    tol : float
        Shooting residual (max norm) at which the Levenberg-Marquardt iteration stops.
    max_iter : int
        Gauss-Newton / Levenberg-Marquardt steps at most, >= 1.
    stall_iter : int
        Steps after which a residual still above 1e-4 abandons the candidate, >= 1.
    rtol : float
        Integration tolerance of the iteration (the polish uses 1e-12).
    stop_at_feasible : bool
        Scan: stop at the first feasible design (default) instead of trying every candidate.
    optimize : bool
        When no candidate is feasible, re-optimise the best one for least effort within the
        limits (:func:`~tripend_pin.design.optimal.optimize`, spare terms; default True).
    extra_durations : tuple of float
        Second scan [s] (scaled as ``durations``) with up to ``extra_direction_sets`` direction
        sets, run only when the first found no feasible design that passes ``max_boundary_error``
        (and neither ``duration`` nor ``directions`` is given); empty: no second scan.  On the
        bundled robot it finds udd-uud at 3.0 s with a full turn of the base link.
    extra_direction_sets : int
        Direction sets of the second scan, >= 1.
    max_boundary_error : float
        A feasible design is accepted by the scan only when the forward integration of its
        feedforward (:meth:`Maneuver.verify`) meets the goal to this (default 1e-6); otherwise
        the scan goes on to the next candidate (and keeps the most exact one if none passes).

    Raises
    ------
    ParameterError
        A count, duration or tolerance out of range.
    """

    durations: tuple[float, ...] = (2.4, 2.0, 2.8, 1.8, 3.2)
    max_direction_sets: int = 3
    spare: int = 6
    segment: float = 0.25
    tol: float = 1e-10
    max_iter: int = 40
    stall_iter: int = 20
    rtol: float = 1e-9
    stop_at_feasible: bool = True
    optimize: bool = True
    extra_durations: tuple[float, ...] = (3.6, 4.0, 3.0, 2.6)
    extra_direction_sets: int = 6
    max_boundary_error: float = 1e-6

    def __post_init__(self) -> None:
        durations = tuple(positive("durations", d) for d in self.durations)
        if not durations:
            raise ParameterError("durations must not be empty")
        object.__setattr__(self, "durations", durations)
        object.__setattr__(self, "max_direction_sets", as_count("max_direction_sets", self.max_direction_sets, 1))
        object.__setattr__(self, "spare", as_count("spare", self.spare, 0))
        object.__setattr__(self, "segment", positive("segment", self.segment))
        object.__setattr__(self, "tol", positive("tol", self.tol))
        object.__setattr__(self, "max_iter", as_count("max_iter", self.max_iter, 1))
        object.__setattr__(self, "stall_iter", as_count("stall_iter", self.stall_iter, 1))
        object.__setattr__(self, "rtol", positive("rtol", self.rtol))
        object.__setattr__(self, "stop_at_feasible", bool(self.stop_at_feasible))
        object.__setattr__(self, "optimize", bool(self.optimize))
        object.__setattr__(self, "extra_durations", tuple(positive("extra_durations", d) for d in self.extra_durations))
        object.__setattr__(self, "extra_direction_sets",
                           as_count("extra_direction_sets", self.extra_direction_sets, 1))
        object.__setattr__(self, "max_boundary_error", positive("max_boundary_error", self.max_boundary_error))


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


def _check_directions(directions: Any, n: int) -> tuple[int, ...]:
    try:
        d = tuple(int(v) for v in directions)
        ok = len(d) == n and all(v in (-1, 0, 1) and v == w for v, w in zip(d, directions))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ArgumentError(f"directions must be {n} values in (-1, 0, +1), got {directions!r:.60}")
    return d


def direction_candidates(start: str, goal: str) -> list[tuple[int, ...]]:
    """Turning directions of a transition, the default first, then by the number of links that differ from it.

    A link that changes turns by ``pi * d`` (``d = +-1``); a link that keeps its equilibrium
    by ``2 pi * d`` (``d`` in ``0, +1, -1``).

    Parameters
    ----------
    start, goal : str
        Equilibria (``u``/``d`` per link, base link first), of equal length.

    Returns
    -------
    list of tuple of int
        Every combination (``2^changing 3^staying``), each of length ``n``.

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
    combos = list(itertools.product(*options))
    return sorted(combos, key=lambda d: sum(a != b for a, b in zip(d, default)))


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
    d = _default_directions(start, goal) if directions is None else _check_directions(directions, n)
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
    X = reverse.states(T - nodes[:-1] * reverse.duration / T)  # reverse may have another duration: stretched
    scale = reverse.duration / T
    shift = ta - X[0, 1:n + 1]
    S = [np.r_[X[i, 1:n + 1] + shift, -X[i, n + 2:] * scale] for i in range(1, nodes.size - 1)]
    t = np.linspace(0.0, T, 200)
    target = reverse.states(reverse.duration - t * scale)[:, 0]
    base = series.evaluate(t, np.zeros(series.n_params))
    A = np.column_stack([series.evaluate(t, e) - base for e in np.eye(series.n_params)])
    return S + [np.linalg.lstsq(A, target - base, rcond=None)[0]]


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
    z, err, iterations = least_norm_shooting(prob, nodes, z0, scale, tol=opts.tol, max_iter=opts.max_iter,
                                             stall_iter=opts.stall_iter, rtol=opts.rtol)
    polish = 0
    if err < 1e-6:
        z, err, polish = shooting_newton(prob, nodes, z, tol=1e-11, max_iter=4)
    p = np.asarray(z[o:], float)
    success = bool(err < 1e-9 and np.all(np.isfinite(p)))
    t_grid = np.linspace(0.0, duration, max(int(np.ceil(duration / 1e-3)) + 1, 3))
    S = [ya] + [z[i * N:(i + 1) * N] for i in range(m - 1)]
    if success:
        fallback = segment_path(prob, nodes, S, p, t_grid)
        y_grid, gap = two_sided_reference(prob, p, t_grid, fallback)
    else:
        y_grid, gap = np.zeros((N, t_grid.size)), math.nan
    name = f"{start}-{goal}"
    settings = {"duration": duration, "eta0": ta.tolist(), "eta_dot0": zero.tolist(), "eta_T": tb.tolist(),
                "eta_dot_T": zero.tolist(), "cart": [0.0, 0.0, 0.0, 0.0], "basis": "cosine", "n_params": k,
                "start": start, "goal": goal, "directions": list(directions), "method": "transition",
                "options": dataclasses.asdict(opts)}
    stats = {"iterations": iterations, "seed": "smooth" if reverse is None else f"reversed {reverse.name}",
             "polish_iterations": polish, "shooting_residual": err, "segments": m,
             "two_sided_gap": gap, "design_time": time.perf_counter() - t_start}
    message = "converged" if success else f"shooting residual {err:.3g} after {iterations} steps"
    man = Maneuver(robot, series, p, t_grid, y_grid.T, settings=settings, stats=stats, success=success,
                   status=0 if success else 1, message=message, periodic=False, name=name)
    if not success:
        raise DesignError(f"transition {name} (T={duration:g} s, directions {list(directions)}) did not converge: "
                          f"{message}", result=man)
    return man


# ---------------------------------------------------------------------------- the scan (swappable)
Candidate = tuple[float, tuple[int, ...]]
Seeded = tuple[float, tuple[int, ...], Any]


def _scan(candidates: Iterable[Seeded], designer: Callable[[float, tuple[int, ...], Any], Maneuver],
          stop_at_feasible: bool = True, max_boundary_error: float = 1e-6
          ) -> tuple[Maneuver | None, list[dict[str, Any]]]:
    """Design the candidates ``(duration, directions, seed)`` in order; rank by feasible, exact, peak |u|, duration.

    The one place that chooses among candidate designs (to be replaced by the shared
    automatic-design engine).  A feasible candidate is checked by forward integration
    (:meth:`Maneuver.verify`, stored as ``stats["boundary_error"]``); it is *exact* when that
    error is at most ``max_boundary_error``, and the scan stops (``stop_at_feasible``) at the
    first feasible exact one.  Returns the best manoeuvre (None when none converged) and one
    log entry per candidate tried.
    """
    best: tuple[tuple[bool, bool, float, float], Maneuver] | None = None
    log: list[dict[str, Any]] = []
    for T, d, seed in candidates:
        if best is not None and not best[0][0] and not best[0][1] and stop_at_feasible:
            break
        try:
            m = designer(T, d, seed)
        except DesignError as exc:
            log.append({"duration": T, "directions": list(d), "success": False, "message": str(exc)[:200]})
            continue
        feas = m.feasibility()
        err = boundary_error(m) if feas.ok else math.nan
        exact = bool(err <= max_boundary_error)
        log.append({"duration": T, "directions": list(d), "success": True, "feasible": feas.ok,
                    "boundary_error": err, "peak_acceleration": feas.peak_acceleration,
                    "violations": feas.violations})
        key = (not feas.ok, not exact, err if feas.ok and not exact else feas.peak_acceleration, T)
        if best is None or key < best[0]:
            best = (key, m)
    return (None if best is None else best[1]), log


def boundary_error(m: Maneuver) -> float:
    """:meth:`Maneuver.verify`'s end-state error of ``m``, computed once and kept in ``m.stats["boundary_error"]``.

    Parameters
    ----------
    m : Maneuver
        A design.

    Returns
    -------
    float
        Largest end-state error of the forward integration (Radau, rtol 1e-12) [mixed SI units].

    Raises
    ------
    ArgumentError
        ``m`` not a Maneuver.
    """
    if not isinstance(m, Maneuver):
        raise ArgumentError(f"m must be a Maneuver, got {type(m).__name__}")
    err = m.stats.get("boundary_error")
    if not isinstance(err, float) or not math.isfinite(err):
        err = float(m.verify().boundary_error)
        m.stats["boundary_error"] = err
    return err


def _candidates(robot: CartPendulum, start: str, goal: str, duration: float | None,
                directions: tuple[int, ...] | None, opts: TransitionOptions, extra: bool = False) -> list[Candidate]:
    """The first scan's candidates, or with ``extra`` the second scan's (:class:`TransitionOptions`)."""
    scale = time_scale(robot)
    base, sets = (opts.extra_durations, opts.extra_direction_sets) if extra else (opts.durations,
                                                                                  opts.max_direction_sets)
    durations = tuple(round(scale * T, 3) for T in base) if duration is None else (duration,)
    dirs = [directions] if directions is not None else direction_candidates(start, goal)[:sets]
    return [(T, d) for d in dirs for T in durations]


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
        confirms (``max_boundary_error``; else the second scan's, ``extra_durations``), else the most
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
    d = None if directions is None else _check_directions(directions, n)
    if d is not None:
        boundary_angles(start, goal, d)  # checks that changing links turn
    candidates: list[tuple[float, tuple[int, ...], Maneuver | None]] = []
    if reverse is not None:
        if not (isinstance(reverse, Maneuver) and reverse.success and reverse.settings.get("start") == goal
                and reverse.settings.get("goal") == start and reverse.robot.n_links == n):
            raise ArgumentError(f"reverse must be a converged design of the transition {goal}-{start}")
        d_rev = tuple(-int(v) for v in reverse.settings["directions"])
        candidates.append((reverse.duration if T is None else T, d_rev if d is None else d, reverse))
    if scan or reverse is None:
        candidates += [(T_, d_, None) for T_, d_ in _candidates(robot, start, goal, T, d, opts)]
    def designer(T: float, d: tuple[int, ...], rev: Any) -> Maneuver:
        return _design(robot, start, goal, T, d, opts, rev)

    best, log = _scan(candidates, designer, opts.stop_at_feasible, opts.max_boundary_error)
    if (scan or reverse is None) and T is None and d is None and opts.extra_durations and not (
            best is not None and best.feasibility().ok and boundary_error(best) <= opts.max_boundary_error):
        second = [(T_, d_, None) for T_, d_ in _candidates(robot, start, goal, None, None, opts, extra=True)]
        seeds = ([] if best is None else [(best.duration, tuple(best.settings["directions"]), best)])
        better, more = _scan(seeds + second, lambda T_, d_, m_: m_ if m_ is not None else designer(T_, d_, None),
                             opts.stop_at_feasible, opts.max_boundary_error)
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
