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
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..._threads import one_blas_thread
from ..._validate import positive
from ...errors import ArgumentError, DesignError
from ...model import CartPendulum, check_robot
from ..problems.maneuvers import DESIGNS, design_periodic
from ..results.maneuver import Maneuver
from ..solvers.homotopy import continue_design
from ..solvers.optimal import OptimalOptions, optimize
from .cache import cache_dir, read_design, read_entry, write_entry
from .candidates import AutoResult, Candidate, SearchOutcome, assess, find_error
from .engine import candidate_key, design_candidate, search, stretch_search
from .options import AUTO, AutoOptions, direction_grid, duration_grid, is_auto, rate_grid
from .spare_scan import spare_find

__all__ = ["find", "rescue_objectives"]


def rescue_objectives(binding: str | None) -> tuple[str, ...]:
    """The objectives a rescue tries, in order: the peak of what binds first when the optimiser has it.

    A design beyond ``u_max`` is re-designed for the least peak acceleration (``"peak"``), then for the
    least effort; beyond any other limit (force, speed, track) for the least effort only.

    Parameters
    ----------
    binding : str or None
        The limit that binds (a :attr:`Candidate.binding`).

    Returns
    -------
    tuple of str
        Objectives of :func:`~tripend_pin.design.solvers.optimal.optimize`.
    """
    return ("peak", "effort") if binding == "u_max" else ("effort",)


def _rescued(robot: CartPendulum, c: Candidate, cache: Any, verify: bool) -> Maneuver | None:
    """The grid point's design re-designed with ``n + 1`` spare terms under the limits, if feasible (cached)."""
    settings = OptimalOptions(spare=robot.n_links + 1, tol=1e-4)
    folder = cache_dir(cache)
    for objective in rescue_objectives(c.binding):
        key = candidate_key(robot, c, {"rescue": objective, "optimal": dataclasses.asdict(settings)})
        entry = read_entry(folder, key)
        if entry is not None:
            m = read_design(folder, key, robot) if entry.get("feasible") else None
        else:
            try:
                m = optimize(design_candidate(robot, c, cache), objective, settings)
            except DesignError:
                m = None
            ok = m is not None and assess(c, m, verify).feasible
            write_entry(folder, key, {"kind": c.kind, "duration": c.duration, "feasible": ok}, m if ok else None)
            m = m if ok else None
        if m is not None:
            return m
    return None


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
    explicit = {k: v for k, v in fixed.items() if v is not None and not is_auto(v) and k != "duration"}
    if robot.n_links != 3 or kind not in ("periodic", "swing_up", "swing_down") or explicit.keys() - {"guess"}:
        return None
    bundled = CartPendulum.default()
    if bundled.urdf_hash == robot.urdf_hash:
        return None
    try:
        m = continue_design(DESIGNS[kind].design(bundled), robot)
    except DesignError:
        return None
    c = assess(Candidate(kind, m.duration, None, None, False, False), m, opts.verify)
    if not c.feasible:
        return None
    return m, dataclasses.replace(c, message=f"parameter homotopy from the bundled robot; {c.message}")


@one_blas_thread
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
        orbit = (find(robot, "periodic", {"duration": AUTO, "theta_dot0": AUTO, "guess": 0.01}, opts).maneuver
                 if is_auto(rates_arg) else design_periodic(robot, theta_dot0=rates_arg))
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
