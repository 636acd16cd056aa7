"""Automatic design: "find it" for durations, the orbit's period and rate, turning directions, guesses.

Every catalogue function takes :data:`AUTO` (the string ``"auto"``) in place of
its duration, ``theta_dot0`` (orbit), ``directions`` (swings) or ``guess``; such
an argument is searched over a grid (:class:`AutoOptions`) by
:func:`~tripend_pin.design.search.search`, feasibility first, and the best design
is returned: feasible within the robot's track, speed, acceleration and force
limits, with the least *utilisation* (the largest ratio of a peak to its limit),
then the shortest.  The grid runs outwards from the scaled defaults in waves and
stops after the first wave that holds a feasible design (:attr:`AutoOptions.enough`;
None: the whole grid).  Explicit arguments are used as given.

Default grids scale with the robot: durations are the catalogue's defaults
(:data:`~tripend_pin.design.catalog.DEFAULT_DURATIONS`) times ``time_scale(robot)``
(``sqrt`` of the chain's length over the bundled robot's) times
:attr:`AutoOptions.duration_factors`; the orbit's top-link rate is the report's
1.89 rad/s divided by the time scale, times :attr:`AutoOptions.rate_factors`;
directions are the ``2**(n-1)`` patterns with the base link turning clockwise
(the mirror image ``x -> -x`` of a design is as feasible, so the others add nothing).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validate import as_count, positive
from ..errors import ArgumentError, DesignError
from ..model import CartPendulum, check_robot
from .cache import cache_dir, read_design, read_entry, write_entry
from .maneuver import Maneuver
from .optimal import OptimalOptions, optimize
from .search import Candidate, SearchOutcome, assess, candidate_key, design_candidate, search, stretch_search

__all__ = ["AUTO", "AutoOptions", "is_auto", "time_scale", "duration_grid", "rate_grid", "direction_grid",
           "find", "AutoResult", "find_error"]

#: The "find it" value of a catalogue argument.
AUTO = "auto"

_BUNDLED_LENGTH = 0.319 + 0.419 + 0.480  # sum of the bundled robot's link lengths [m]
_REPORT_RATE = 1.89  # the report's orbit rate of the top link [rad/s]


def is_auto(value: Any) -> bool:
    """True when ``value`` is :data:`AUTO`; any other string is refused.

    Parameters
    ----------
    value : object
        A catalogue argument.

    Returns
    -------
    bool
        ``value == "auto"``.

    Raises
    ------
    ArgumentError
        ``value`` is a string other than ``"auto"``.
    """
    if isinstance(value, str):
        if value != AUTO:
            raise ArgumentError(f"the only string accepted here is {AUTO!r} (search it), got {value!r}")
        return True
    return False


def _floats(name: str, values: Any) -> tuple[float, ...]:
    out = tuple(positive(name, v) for v in values)
    if not out:
        raise ArgumentError(f"{name} must not be empty")
    return out


@dataclass(frozen=True)
class AutoOptions:
    """Grids and machinery of the automatic design (validated on construction).

    Attributes
    ----------
    duration_factors : tuple of float
        Multiples of the scaled default duration to try (all > 0), in this order: the
        default first, then outwards (see ``enough``).
    durations : tuple of float or None
        Explicit durations [s] instead of the factors.
    rate_factors : tuple of float
        Multiples of the scaled report rate to try for the orbit's top link (all > 0), in this order.
    guesses : tuple of float
        Initial guesses tried when ``guess`` is :data:`AUTO`.
    executor : concurrent.futures.Executor or None
        Where the grid runs (default: a process pool, one worker per core).
    progress : bool
        tqdm progress bars.
    cache : path-like, bool or None
        Disk cache (:func:`~tripend_pin.design.cache.cache_dir`): None the default folder, False off.
    verify : bool
        Accept only designs that forward integration confirms (:func:`~tripend_pin.design.search.exactness`:
        the end state met to 1e-6, or for manoeuvres too unstable for that the two-sided check).
    orbits_tried : int
        Sequences: ranked orbits tried in turn until entry and defuse are feasible, >= 1.
    rescue : int
        When no grid point is feasible, the best this many converged ones are
        re-designed with ``n + 1`` spare series terms under the limits
        (:func:`~tripend_pin.design.optimal.optimize`, least effort to a tolerance of 1e-4: the
        aim is feasibility, and the Newton polish keeps the boundary conditions exact), >= 0.
    enough : float or None
        Early stop (:func:`~tripend_pin.design.search.search`): the grid runs in waves of
        ``wave`` points in grid order (durations outermost, so the default duration with every
        direction or rate first) and stops after the first wave holding a feasible design with
        a utilisation <= ``enough``; the best of the waves run is returned.  Default 1.0 (the
        first feasible wave); None searches the whole grid for its best design.
    wave : int
        Grid points per wave, >= 1 (default 4: one duration's turning directions of a
        triple pendulum's swing, or an orbit duration's rates and one more).
    spare_links : int
        Chains of this many links or more are designed with ``2 n + 6`` series terms by
        least-norm multiple shooting from the start
        (:func:`~tripend_pin.design.spare_scan.spare_find`), not on the square grid, >= 1
        (default 4: on the benchmarks' quadruple 2 of 64 square swing-ups and 0 of 24 square
        orbits converge).
    spare : bool
        Shorter chains: when neither the square grid, the stretch, the homotopy nor the
        re-design under the limits gives a feasible design, scan with spare terms too
        (default True).

    Raises
    ------
    ArgumentError, ParameterError
        Empty grids, factors not > 0, ``orbits_tried`` < 1.
    """

    duration_factors: tuple[float, ...] = (1.0, 0.9, 1.15, 0.8, 1.3, 0.7, 1.5, 1.75)
    durations: tuple[float, ...] | None = None
    rate_factors: tuple[float, ...] = (1.0, 0.85, 1.15)
    guesses: tuple[float, ...] = (0.01, -0.01, 0.1)
    executor: Executor | None = field(default=None, compare=False)
    progress: bool = True
    cache: Any = None
    verify: bool = True
    orbits_tried: int = 3
    rescue: int = 2
    enough: float | None = 1.0
    wave: int = 4
    spare_links: int = 4
    spare: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration_factors", _floats("duration_factors", self.duration_factors))
        if self.durations is not None:
            object.__setattr__(self, "durations", _floats("durations", self.durations))
        object.__setattr__(self, "rate_factors", _floats("rate_factors", self.rate_factors))
        gs = tuple(float(g) for g in self.guesses)
        if not gs or not all(np.isfinite(gs)):
            raise ArgumentError(f"guesses must be a non-empty sequence of finite numbers, got {self.guesses!r}")
        object.__setattr__(self, "guesses", gs)
        if self.executor is not None and not isinstance(self.executor, Executor):
            raise ArgumentError(f"executor must be a concurrent.futures.Executor, got {type(self.executor).__name__}")
        if int(self.orbits_tried) < 1 or int(self.rescue) < 0:
            raise ArgumentError(f"orbits_tried must be >= 1 and rescue >= 0, got {self.orbits_tried}, {self.rescue}")
        if self.enough is not None:
            object.__setattr__(self, "enough", positive("enough", self.enough))
        object.__setattr__(self, "wave", as_count("wave", self.wave, 1))
        object.__setattr__(self, "spare_links", as_count("spare_links", self.spare_links, 1))
        object.__setattr__(self, "spare", bool(self.spare))


def time_scale(robot: CartPendulum) -> float:
    """``sqrt(sum(l) / sum(l_bundled))``: how much slower this chain swings than the bundled one.

    Parameters
    ----------
    robot : CartPendulum
        The robot.

    Returns
    -------
    float
        The factor (1 for the bundled robot).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    return float(np.sqrt(sum(robot.parameters.l) / _BUNDLED_LENGTH))


def duration_grid(robot: CartPendulum, kind: str, options: AutoOptions | None = None) -> tuple[float, ...]:
    """The durations an automatic design of ``kind`` tries [s].

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    kind : str
        A key of :data:`~tripend_pin.design.catalog.DEFAULT_DURATIONS`.
    options : AutoOptions, optional
        Grids (default :class:`AutoOptions`).

    Returns
    -------
    tuple of float
        Explicit ``options.durations``, else the scaled default times the factors.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, or an unknown ``kind``.
    """
    from .catalog import DEFAULT_DURATIONS

    check_robot(robot)
    if kind not in DEFAULT_DURATIONS:
        raise ArgumentError(f"kind must be one of {tuple(DEFAULT_DURATIONS)}, got {kind!r}")
    opts = AutoOptions() if options is None else options
    if opts.durations is not None:
        return opts.durations
    base = DEFAULT_DURATIONS[kind] * time_scale(robot)
    return tuple(round(base * f, 4) for f in opts.duration_factors)


def rate_grid(robot: CartPendulum, options: AutoOptions | None = None) -> tuple[float, ...]:
    """Top-link rates an automatic orbit design tries [rad/s].

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    options : AutoOptions, optional
        Grids (default :class:`AutoOptions`).

    Returns
    -------
    tuple of float
        The report's 1.89 rad/s over :func:`time_scale`, times ``options.rate_factors``.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    opts = AutoOptions() if options is None else options
    return tuple(round(_REPORT_RATE / time_scale(robot) * f, 4) for f in opts.rate_factors)


def direction_grid(n_links: int) -> list[tuple[float, ...]]:
    """Turning directions tried: base link -1, the others either way (``2**(n-1)`` patterns).

    Parameters
    ----------
    n_links : int
        Number of links.

    Returns
    -------
    list of tuple of float
        The patterns, all -1 first.
    """
    return [(-1.0, *rest) for rest in itertools.product((-1.0, 1.0), repeat=n_links - 1)]


@dataclass(frozen=True)
class AutoResult:
    """What an automatic design found.

    Attributes
    ----------
    maneuver : Maneuver
        The best design.
    candidate : Candidate
        Its grid point.
    outcome : SearchOutcome
        The whole grid.
    """

    maneuver: Maneuver
    candidate: Candidate
    outcome: SearchOutcome


def find_error(robot: CartPendulum, kind: str, outcome: SearchOutcome) -> DesignError:
    """The error of a search without a feasible design: it names the binding limit and the best design.

    When the best converged design is within the limits, its forward integration failed the
    check (:func:`~tripend_pin.design.search.exactness`), and the message says so instead.

    Parameters
    ----------
    robot : CartPendulum
        The robot searched.
    kind : str
        The manoeuvre.
    outcome : SearchOutcome
        The search.

    Returns
    -------
    DesignError
        To raise; ``.result`` is the best converged :class:`Candidate` (None if none converged).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    ranked = outcome.ranked
    n = len(outcome.results)
    if not ranked:
        first = outcome.results[0].message if outcome.results else ""
        return DesignError(f"automatic design of {kind!r}: none of the {n} grid points converged "
                           f"(durations {sorted({c.duration for c in outcome.results})}; first message: {first})")
    c = ranked[0]
    lim = robot.parameters
    value = {"u_max": c.peak_acceleration, "f_max": c.peak_force}.get(c.binding)
    limit = getattr(lim, c.binding) if c.binding else float("nan")
    what = (f"{c.binding} = {limit:g} binds (best design reaches {value:.3g})" if value is not None
            else f"{c.binding} = {limit:g} binds ({c.utilisation:.3g} x the limit)")
    if c.utilisation <= 1.0 and c.boundary_error > 1e-6:  # within the limits: the forward integration failed
        two = "" if np.isnan(c.junction_error) else f", two-sided junction error {c.junction_error:.2g} > 1e-6"
        what = (f"the best design within the limits is not confirmed by forward integration (boundary error "
                f"{c.boundary_error:.2g} > 1e-6{two})")
    return DesignError(f"automatic design of {kind!r}: no feasible design among {n} grid points "
                       f"({len(ranked)} converged); {what}; best: duration {c.duration:g} s, "
                       f"utilisation {c.utilisation:.3g}, {c.message}", result=c)


def _rescued(robot: CartPendulum, c: Candidate, cache: Any, verify: bool) -> Maneuver | None:
    """The grid point's design re-designed with ``n + 1`` spare terms under the limits, if feasible (cached)."""
    settings = OptimalOptions(spare=robot.n_links + 1, tol=1e-4)
    folder = cache_dir(cache)
    key = candidate_key(robot, c, {"rescue": "effort", "optimal": dataclasses.asdict(settings)})
    entry = read_entry(folder, key)
    if entry is not None:
        return read_design(folder, key, robot) if entry.get("feasible") else None
    try:
        m: Maneuver | None = optimize(design_candidate(robot, c, cache), "effort", settings)
    except DesignError:
        m = None
    ok = m is not None and assess(c, m, verify).feasible
    write_entry(folder, key, {"kind": c.kind, "duration": c.duration, "feasible": ok}, m if ok else None)
    return m if ok else None


def _rescue(robot: CartPendulum, ranked: list[Candidate], opts: AutoOptions) -> tuple[Maneuver, Candidate] | None:
    """The first of ``ranked`` (in rank order) that :func:`_rescued` brings within the limits.

    One after the other in this process: the first usually succeeds, and a process pool
    would wait for the others' optimisations before shutting down.
    """
    for c in ranked:
        m = _rescued(robot, c, opts.cache, opts.verify)
        if m is not None:
            return m, c
    return None


def _spare(robot: CartPendulum, kind: str, duration: Any, dirs: list[tuple[float, ...]], rates_arg: Any,
           orbit: Maneuver | None, opts: AutoOptions) -> AutoResult | DesignError:
    """:func:`~tripend_pin.design.spare_scan.spare_find` with this search's arguments, else its error."""
    from .spare_scan import spare_find  # builds on this module

    rate = None if rates_arg is None or is_auto(rates_arg) else float(np.asarray(rates_arg, float)[-1])
    Ts = None if is_auto(duration) and opts.durations is None else (
        opts.durations if is_auto(duration) else (positive("duration", duration),))
    swing = kind in ("swing_up", "swing_down")
    try:
        return spare_find(robot, kind, Ts, directions=dirs if swing else None,
                          rate=rate if kind == "periodic" else None,
                          orbit=orbit if kind in ("entry", "defuse") else None, options=opts)
    except DesignError as exc:
        return DesignError(f"automatic design of {kind!r} with {2 * robot.n_links + 6} series terms: {exc}",
                           result=exc.result)


def _homotopy(robot: CartPendulum, kind: str, fixed: Mapping[str, Any],
              opts: AutoOptions) -> tuple[Maneuver, Candidate] | None:
    """The bundled robot's default design of ``kind`` continued to ``robot`` (:mod:`.homotopy`), if it applies."""
    from .catalog import MANEUVERS
    from .homotopy import continue_design

    explicit = {k: v for k, v in fixed.items() if v is not None and not is_auto(v) and k != "duration"}
    if robot.n_links != 3 or kind not in ("periodic", "swing_up", "swing_down") or explicit.keys() - {"guess"}:
        return None
    bundled = CartPendulum.default()
    if bundled.urdf_hash == robot.urdf_hash:
        return None
    try:
        m = continue_design(MANEUVERS[kind].design(bundled), robot)
    except DesignError:
        return None
    c = assess(Candidate(kind, m.duration, None, None, False, False), m, opts.verify)
    if not c.feasible:
        return None
    return m, dataclasses.replace(c, message=f"parameter homotopy from the bundled robot; {c.message}")


def find(robot: CartPendulum, kind: str, fixed: Mapping[str, Any], options: AutoOptions | None = None) -> AutoResult:
    """Search the :data:`AUTO` arguments of a catalogue function and design the best grid point.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    kind : {"periodic", "swing_up", "swing_down", "entry", "defuse"}
        The manoeuvre.
    fixed : mapping
        The function's arguments by name (``duration``, ``theta_dot0``, ``directions``,
        ``guess``, ``orbit``); :data:`AUTO` values are searched, the others held.
    options : AutoOptions, optional
        Grids and machinery.

    Returns
    -------
    AutoResult
        The best design, its grid point and the whole grid.

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, an unknown ``kind``, bad ``options``, or an
        explicit ``theta_dot0`` with more than the top link turning while searching.
    DesignError
        No grid point converged, or none within the limits even with spare terms
        (:attr:`AutoOptions.rescue`): the message names the binding limit and the best
        design found (``.result`` is its :class:`Candidate`).

    Notes
    -----
    The returned design is the best feasible grid point's square design.  When grid points
    converged but none is feasible, the others are reached by stretching the duration of the
    best converged one of their group (:func:`~tripend_pin.design.search.stretch_search`).  When no grid
    point converges at all on a three-link robot, the bundled robot's default design of
    the same kind is carried over by parameter homotopy
    (:func:`~tripend_pin.design.homotopy.continue_design`).  When no grid point is
    feasible, the first of the best :attr:`AutoOptions.rescue` converged ones
    that :func:`~tripend_pin.design.optimal.optimize` brings within the limits (then
    ``maneuver.p.size > 2 n``; ``candidate`` is the square grid point it started from).
    """
    check_robot(robot)
    opts = AutoOptions() if options is None else options
    if not isinstance(opts, AutoOptions):
        raise ArgumentError(f"options must be an AutoOptions, got {type(opts).__name__}")
    n = robot.n_links
    duration = fixed.get("duration", AUTO)
    durations = duration_grid(robot, kind, opts) if is_auto(duration) else (positive("duration", duration),)
    guess = fixed.get("guess")
    if guess is not None and not is_auto(guess) and np.ndim(guess) != 0:
        raise ArgumentError("the automatic design takes one number as the guess of all parameters (or 'auto'), "
                            f"got an array of shape {np.shape(guess)}")
    guesses: tuple[float, ...] = opts.guesses if is_auto(guess) else ((0.01,) if guess is None else (float(guess),))
    directions = fixed.get("directions")
    dirs = (direction_grid(n) if is_auto(directions)
            else [tuple(-np.ones(n)) if directions is None else tuple(float(v) for v in directions)])
    rates_arg = fixed.get("theta_dot0")
    rates: tuple[float, ...] | None = None
    orbit = fixed.get("orbit")
    if kind in ("entry", "defuse") and orbit is None:  # the orbit first, designed once here
        from .catalog import periodic_orbit

        orbit = (periodic_orbit(robot, AUTO, AUTO, auto=opts) if is_auto(rates_arg)
                 else periodic_orbit(robot, theta_dot0=rates_arg))
    if kind == "periodic":
        if is_auto(rates_arg):
            rates = rate_grid(robot, opts)
        elif rates_arg is not None:
            r = np.asarray(rates_arg, float)
            if r.shape != (n,) or np.any(r[:-1] != 0.0):
                raise ArgumentError("the automatic design searches orbits where only the top link turns: "
                                    f"theta_dot0 must be (0, ..., 0, rate), got {r.tolist()}")
            rates = (float(r[-1]),)
    if n >= opts.spare_links or (orbit is not None and orbit.p.size != 2 * n):  # spare terms from the start
        spared = _spare(robot, kind, duration, dirs if is_auto(directions) else [dirs[0]], rates_arg, orbit, opts)
        if isinstance(spared, AutoResult):
            return spared
        raise spared
    outcome = search(robot, kind, durations, guesses, dirs, rates=rates, orbit=orbit, executor=opts.executor,
                     progress=opts.progress, verify=opts.verify, cache=opts.cache, enough=opts.enough, wave=opts.wave)
    if outcome.best is None and outcome.ranked:  # some converged, none feasible: reach the others from them
        outcome = stretch_search(robot, outcome, verify=opts.verify, cache=opts.cache)
    best = outcome.best
    if best is not None:
        return AutoResult(design_candidate(robot, best, opts.cache), best, outcome)
    if not outcome.ranked:  # nothing converged from scratch: carry the bundled robot's design over
        found = _homotopy(robot, kind, fixed, opts)
        if found is not None:
            return AutoResult(found[0], found[1], SearchOutcome([*outcome.results, found[1]], outcome.seconds,
                                                                   outcome.skipped))
    rescued = _rescue(robot, outcome.ranked[: opts.rescue], opts)  # converged, beyond a limit: spare terms
    if rescued is not None:
        return AutoResult(rescued[0], rescued[1], outcome)
    error = find_error(robot, kind, outcome)
    if opts.spare:  # the last resort: the scan with spare terms
        spared = _spare(robot, kind, duration, dirs if is_auto(directions) else [dirs[0]], rates_arg, orbit, opts)
        if isinstance(spared, AutoResult):
            return AutoResult(spared.maneuver, spared.candidate,
                              SearchOutcome([*outcome.results, *spared.outcome.results], outcome.seconds,
                                            outcome.skipped))
    raise error
