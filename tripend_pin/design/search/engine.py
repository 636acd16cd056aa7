"""Grid search over durations, guesses, rates and turning directions (report's conclusion).

The BVP is sensitive to the duration and the initial guess: :func:`search` runs a
grid of designs in parallel through any :class:`concurrent.futures.Executor` (a
process pool by default; ``dask.distributed.Client.get_executor()`` works the same),
keeps every result in the disk cache of :mod:`tripend_pin.design.cache` (a second
run is a lookup) and ranks the candidates feasibility first
(:attr:`SearchOutcome.ranked`): feasible before infeasible, then by the
*utilisation*, the largest of ``|u|/u_max``, ``|F|/f_max``, ``|x_c'|/v_max`` and
``|x_c|/x_max`` over the manoeuvre, then by duration.  docs/design.md explains
the choice and gives measured times.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import os
import time
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import asdict
from typing import Any

from tqdm.auto import tqdm

from ..._threads import one_blas_thread
from ..._validate import as_count, as_scalar, positive
from ...errors import ArgumentError, DesignError, TripendError
from ...model import CartPendulum, check_robot
from ..problems.maneuvers import DESIGNS, design_periodic, sweep_from_orbit
from ..results.maneuver import Maneuver
from ..solvers.continuation import stretch_design
from .cache import cache_dir, cache_key, read_design, read_entry, write_entry
from .candidates import KINDS, SEARCH_BVP, Candidate, SearchOutcome, assess, orbit_spec

__all__ = ["search", "design_candidate", "stretch_search", "candidate_key", "record_candidate", "cached_candidate"]


@functools.lru_cache(maxsize=8)
def _robot(urdf: str) -> CartPendulum:
    """The robot of a URDF text, built once per worker process and shared by its threads."""
    return CartPendulum.from_urdf_text(urdf, "search worker")


@functools.lru_cache(maxsize=16)
def _orbit(urdf: str, spec: tuple[Any, ...]) -> Maneuver:
    """The orbit of ``spec`` designed again in a worker (one Newton step from its own parameters)."""
    period, rates, turns, p = spec
    return design_periodic(_robot(urdf), period, rates, turns, guess=p, bvp=SEARCH_BVP)


def _options(robot: CartPendulum, c: Candidate) -> dict[str, Any]:
    """Keyword options of the catalogue function for a candidate's grid point."""
    n = robot.n_links
    opts: dict[str, Any] = {"bvp": SEARCH_BVP}
    if c.guess is not None:
        opts["guess"] = c.guess
    if c.directions is not None:
        opts["directions"] = c.directions
    if c.orbit is not None:
        opts["orbit"] = _orbit(robot.urdf, c.orbit)
        opts["theta_dot0"] = list(c.orbit[1])
    elif c.rate is not None:
        opts["theta_dot0"] = [0.0] * (n - 1) + [c.rate]
    return opts


def candidate_key(robot: CartPendulum, c: Candidate, extra: dict[str, Any] | None = None) -> str:
    """The cache key of a candidate's design (with ``extra`` settings of a derived design, e.g. a re-design).

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    c : Candidate
        The grid point.
    extra : dict, optional
        JSON-compatible settings of a design derived from the grid point's.

    Returns
    -------
    str
        :func:`~tripend_pin.design.cache.cache_key` of the grid point (and ``extra``).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    return cache_key(robot, c.kind, {**_task(c), **(extra or {})})


def _task(c: Candidate) -> dict[str, Any]:
    return {"duration": c.duration, "guess": c.guess, "directions": c.directions, "rate": c.rate,
            "orbit": c.orbit, "bvp": asdict(SEARCH_BVP), "stretched_from": c.stretched_from}


def design_candidate(robot: CartPendulum, c: Candidate, cache: Any = None) -> Maneuver:
    """The manoeuvre of a converged candidate: from the disk cache, else designed again (same settings).

    Parameters
    ----------
    robot : CartPendulum
        The robot the candidate was designed for.
    c : Candidate
        A converged candidate of :func:`search`.
    cache : path-like, bool or None, optional
        As in :func:`search`.

    Returns
    -------
    Maneuver
        The design.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum or ``c`` not a Candidate.
    DesignError
        The design did not converge again.
    """
    check_robot(robot)
    if not isinstance(c, Candidate):
        raise ArgumentError(f"c must be a Candidate, got {type(c).__name__}")
    folder = cache_dir(cache)
    key = cache_key(robot, c.kind, _task(c))
    m = read_design(folder, key, robot)
    if m is not None:
        return m
    if c.stretched_from is not None:  # the seed again, then the same stretch
        seed = design_candidate(robot, dataclasses.replace(c, duration=c.stretched_from, stretched_from=None), cache)
        found = stretch_design(seed, [c.duration], SEARCH_BVP)[0]
        if isinstance(found, DesignError):
            raise found
        return found
    return DESIGNS[c.kind].design(robot, c.duration, **_options(robot, c))


def record_candidate(robot: CartPendulum, c: Candidate, found: Maneuver | DesignError, verify: bool, cache: Any,
                     seconds: float, extra: dict[str, Any] | None = None) -> Candidate:
    """:func:`assess`, stored in the cache (with the design when it converged).

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    c : Candidate
        The grid point.
    found : Maneuver or DesignError
        Its design, or why it failed.
    verify : bool
        As in :func:`assess`.
    cache : path-like, bool or None
        As in :func:`search`.
    seconds : float
        Design time [s].
    extra : dict, optional
        As in :func:`candidate_key` (a design derived from the grid point's).

    Returns
    -------
    Candidate
        ``c`` assessed.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    out = assess(c, found, verify, seconds)
    write_entry(cache_dir(cache), candidate_key(robot, c, extra), {**asdict(out), "verified": verify},
                None if isinstance(found, DesignError) else found)
    return out


def stretch_search(robot: CartPendulum, outcome: SearchOutcome, *, verify: bool = False,
                   cache: Any = False) -> SearchOutcome:
    """Grid points that did not converge from scratch, reached by stretching a converged neighbour's duration.

    Within each group of grid points that differ only in duration (same guess,
    directions, rate), the best converged one (:attr:`Candidate.rank_key`) is continued in
    its duration (:func:`~tripend_pin.design.continuation.stretch_design`) to the group's
    durations that failed; those are replaced by what the stretch gave (``stretched_from``
    set, stored in the cache).  Entry and defuse are sweeps already and are returned as they are.

    Parameters
    ----------
    robot : CartPendulum
        The robot searched.
    outcome : SearchOutcome
        A :func:`search` of ``robot``.
    verify : bool, optional
        As in :func:`search`.
    cache : path-like, bool or None, optional
        As in :func:`search`.

    Returns
    -------
    SearchOutcome
        The same grid, with the stretched candidates in place of the failures.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum or ``outcome`` not a SearchOutcome.
    """
    check_robot(robot)
    if not isinstance(outcome, SearchOutcome):
        raise ArgumentError(f"outcome must be a SearchOutcome, got {type(outcome).__name__}")
    t_start = time.perf_counter()
    results = list(outcome.results)
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, c in enumerate(results):
        if c.kind not in ("entry", "defuse"):
            groups.setdefault((c.guess, c.directions, c.rate), []).append(i)
    for idx in groups.values():
        seeds = sorted((results[i] for i in idx if results[i].success), key=lambda c: c.rank_key)
        failed = [i for i in idx if not results[i].success]
        if not seeds or not failed:
            continue
        seed = seeds[0]
        wanted = [dataclasses.replace(results[i], stretched_from=seed.duration) for i in failed]
        known = [cached_candidate(robot, c, verify, cache) for c in wanted]
        if all(k is not None for k in known):  # stretched before: a lookup
            for i, k in zip(failed, known, strict=True):
                results[i] = k  # type: ignore[assignment]
            continue
        t0 = time.perf_counter()
        found = stretch_design(design_candidate(robot, seed, cache), [c.duration for c in wanted], SEARCH_BVP)
        each = (time.perf_counter() - t0) / len(failed)
        for i, c, f in zip(failed, wanted, found, strict=True):
            results[i] = record_candidate(robot, c, f, verify, cache, each)
    return SearchOutcome(results, outcome.seconds + time.perf_counter() - t_start, outcome.skipped)


@one_blas_thread
def _evaluate(urdf: str, job: list[Candidate], verify: bool, cache: Any) -> list[Candidate]:
    """Design one job (runs in a worker process): one grid point, or a sweep of entry/defuse durations."""
    robot = _robot(urdf)
    t0 = time.perf_counter()
    if job[0].kind in ("entry", "defuse"):
        assert job[0].orbit is not None  # search() always sets it for these kinds
        found = sweep_from_orbit(robot, job[0].kind, _orbit(urdf, job[0].orbit), [c.duration for c in job],
                                 SEARCH_BVP)
        each = (time.perf_counter() - t0) / len(job)
        return [record_candidate(robot, c, f, verify, cache, each) for c, f in zip(job, found, strict=True)]
    c = job[0]
    try:
        m: Maneuver | DesignError = DESIGNS[c.kind].design(robot, c.duration, **_options(robot, c))
    except DesignError as exc:
        m = exc
    return [record_candidate(robot, c, m, verify, cache, time.perf_counter() - t0)]


def _jobs(grid: list[Candidate], todo: list[int]) -> list[list[int]]:
    """Grid indices per job: entry/defuse durations on one side of the orbit's period share a sweep."""
    if not grid or grid[0].kind not in ("entry", "defuse"):
        return [[i] for i in todo]
    out: list[list[int]] = []
    for above in (True, False):
        side = [i for i in todo if (grid[i].duration >= grid[i].orbit[0]) == above]  # type: ignore[index]
        if side:
            out.append(side)
    return out


def cached_candidate(robot: CartPendulum, c: Candidate, verify: bool, cache: Any,
                     extra: dict[str, Any] | None = None) -> Candidate | None:
    """The cache's record of a candidate (:func:`record_candidate`), if there is one made with ``verify``.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    c : Candidate
        The grid point.
    verify : bool
        Whether the verification is asked for now: a record made without it does not count.
    cache : path-like, bool or None
        As in :func:`search`.
    extra : dict, optional
        As in :func:`candidate_key`.

    Returns
    -------
    Candidate or None
        The recorded candidate (``cached`` True), or None.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    data = read_entry(cache_dir(cache), candidate_key(robot, c, extra))
    if data is None or (verify and data.get("success") and not data.get("verified")):
        return None  # absent, or made without the verification asked for now
    try:
        fields = {k: data[k] for k in Candidate.__dataclass_fields__}
    except KeyError:
        return None
    for k in ("p", "directions"):
        fields[k] = tuple(fields[k]) if fields[k] is not None else None
    fields["p"] = fields["p"] or ()
    fields["orbit"] = c.orbit
    for k in ("peak_acceleration", "peak_force", "boundary_error", "utilisation", "seconds", "junction_error"):
        fields[k] = float("nan") if fields[k] is None else float(fields[k])
    return Candidate(**{**fields, "cached": True})


def _grid(robot: CartPendulum, kind: str, durations: list[float], guesses: list[float | None],
          directions: Sequence[Sequence[float]] | None, rates: Sequence[float] | None,
          orbit: Maneuver | None) -> list[Candidate]:
    if kind in ("swing_up", "swing_down"):
        dirs: list[tuple[float, ...] | None] = (
            [tuple(d) for d in itertools.product((-1.0, 1.0), repeat=robot.n_links)] if directions is None
            else [tuple(float(v) for v in d) for d in directions])
    else:
        dirs = [None]
    spec = None
    rate_list: list[float | None] = [None]
    if kind in ("entry", "defuse"):
        guesses = [None]  # continued from the orbit: no guess
        if orbit is None:  # the default orbit (of the first rate given), designed once here
            orbit = design_periodic(robot, theta_dot0=None if rates is None else
                                   [0.0] * (robot.n_links - 1) + [as_scalar("rates", list(rates)[0])])
        spec = orbit_spec(orbit)
        rate_list = [spec[1][-1]]
    elif kind == "periodic" and rates is not None:
        rate_list = [as_scalar("rates", r) for r in rates]
    return [Candidate(kind, T, g, d, False, False, rate=r, orbit=spec)
            for T, g, d, r in itertools.product(durations, guesses, dirs, rate_list)]


def search(robot: CartPendulum, kind: str, durations: Sequence[float], guesses: Sequence[float] = (0.01,),
           directions: Sequence[Sequence[float]] | None = None, *, rates: Sequence[float] | None = None,
           orbit: Maneuver | None = None, executor: Executor | None = None, progress: bool = True,
           verify: bool = False, cache: Any = False, enough: float | None = None, wave: int = 4) -> SearchOutcome:
    """Run a grid of designs and rank them feasibility first.

    Parameters
    ----------
    robot : CartPendulum
        Model the designs are made on (its URDF is sent to the workers).
    kind : {"periodic", "swing_up", "swing_down", "entry", "defuse"}
        Manoeuvre to design.
    durations : sequence of float
        Durations (periods) to try [s].
    guesses : sequence of float, optional
        Initial guesses (all free parameters equal to the value); default ``(0.01,)``
        (entry and defuse take none: they are continued from the orbit).
    directions : sequence of sequences of +-1, optional
        Turning directions per link (swing manoeuvres); default: all 2**n combinations.
    rates : sequence of float, optional
        Periodic orbit: top link's rates to try [rad/s] (default: the function's default).
    orbit : Maneuver, optional
        Entry and defuse: the periodic orbit to continue from (default: the
        default orbit, designed in each worker).
    executor : concurrent.futures.Executor, optional
        Where to run the designs; default a process pool with one worker per core.
    progress : bool, optional
        Show a progress bar (tqdm); default True.
    verify : bool, optional
        Also run the forward-simulation check of each converged design (a design
        then counts as feasible only when :func:`exactness` confirms it); default False.
    cache : path-like, bool or None, optional
        Disk cache (:func:`~tripend_pin.design.cache.cache_dir`): False (default here)
        off, None or True the default folder, or a folder.
    enough : float, optional
        Stop early: the grid runs in *waves* of ``wave`` points, in grid order, and stops after
        the first wave that leaves a feasible candidate with a utilisation <= ``enough``
        (1.0: the first feasible wave).  None (default): the whole grid.  The waves do not
        depend on the cache or the executor, so a warm run returns the same outcome.
    wave : int, optional
        Grid points per wave (default 4), >= 1; the entry/defuse durations of a wave on one side
        of the orbit's period share a sweep.

    Returns
    -------
    SearchOutcome
        ``results`` in grid order (durations x guesses x directions x rates; with ``enough``, the
        waves that ran, ``skipped`` counting the grid points left) and ``ranked``.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, an unknown ``kind``, no durations or guesses,
        ``orbit`` not a periodic manoeuvre, or a bad ``cache``.
    ParameterError
        A duration not > 0.
    ShapeError, NonFiniteError
        A duration, guess or rate that is not a finite number.
    """
    check_robot(robot)
    if kind not in KINDS:
        raise ArgumentError(f"kind must be one of {KINDS}, got {kind!r}")
    durs = [positive("durations", d) for d in durations]
    gs: list[float | None] = [as_scalar("guesses", g) for g in guesses]
    if not durs or not gs:
        raise ArgumentError("durations and guesses must not be empty")
    cache_dir(cache)  # validate before any work
    t_start = time.perf_counter()
    if enough is not None:
        enough = positive("enough", enough)
    wave = as_count("wave", wave, 1)
    grid = _grid(robot, kind, durs, gs, directions, rates, orbit)
    size = wave if enough is not None else len(grid)  # without the early stop, one wave: the whole grid
    waves = [_jobs(grid, list(range(i, min(i + size, len(grid))))) for i in range(0, len(grid), size)]
    n_jobs = max(len(w) for w in waves)
    results: list[Candidate | None] = [None] * len(grid)
    own = executor is None
    pool: Executor | None = executor
    with tqdm(total=len(grid), desc=f"search {kind}", disable=not progress, leave=False) as bar:
        try:
            for batch in waves:
                todo: list[list[int]] = []
                for job in batch:
                    known = [cached_candidate(robot, grid[i], verify, cache) for i in job]
                    if all(k is not None for k in known):
                        for i, k in zip(job, known, strict=True):
                            results[i] = k
                        bar.update(len(job))
                    else:
                        todo.append(job)
                if todo:
                    if pool is None:
                        pool = ProcessPoolExecutor(max_workers=min(os.cpu_count() or 1, n_jobs))
                    _run(pool, robot, grid, todo, verify, cache, results, bar)
                if enough is not None and any(c is not None and c.feasible and c.utilisation <= enough
                                              for c in (results[i] for job in batch for i in job)):
                    break
        finally:
            if own and pool is not None:
                pool.shutdown(cancel_futures=True)
    done = [r for r in results if r is not None]
    return SearchOutcome(done, time.perf_counter() - t_start, skipped=len(grid) - len(done))


def _run(pool: Executor, robot: CartPendulum, grid: list[Candidate], jobs: list[list[int]], verify: bool,
         cache: Any, results: list[Candidate | None], bar: Any) -> None:
    """Design ``jobs`` (lists of grid indices) on ``pool``, filling ``results`` as they complete."""
    futures = {pool.submit(_evaluate, robot.urdf, [grid[i] for i in job], verify, cache): job for job in jobs}
    for fut in as_completed(futures):
        job = futures[fut]
        try:
            for i, c in zip(job, fut.result(), strict=True):
                results[i] = c
        except TripendError as exc:  # e.g. invalid directions: report, keep going
            for i in job:
                results[i] = Candidate(**{**asdict(grid[i]), "message": str(exc)[:200]})
        bar.update(len(job))
