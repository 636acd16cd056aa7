"""Scans of :func:`~tripend_pin.design.spare.spare_design` over durations, directions and rates; the cached scan.

:func:`spare_search` designs each candidate, verifies it by forward integration and ranks
the candidates as the automatic design does (:func:`~tripend_pin.design.search.assess`:
feasible within the limits and confirmed by forward integration first, one-sided before
two-sided (:func:`~tripend_pin.design.search.exactness`), then by utilisation, then by
duration); :func:`spare_find` is the automatic design's scan with spare terms
(:func:`~tripend_pin.design.auto.find`), its result kept in the disk cache.  The complete
sequence of a long chain is :func:`~tripend_pin.design.sequence.auto_phases` (the defuse and
the swing-down from the time reversals of the entry and the swing-up,
:func:`~tripend_pin.design.reversal.reversed_design`).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

from ..._validate import as_vector, positive
from ...errors import ArgumentError, DesignError
from ...model import CartPendulum, check_robot
from ..problems.defaults import default_rates
from ..problems.spare import SPARE_KINDS, SpareSettings, into_limits, spare_design, spare_durations
from ..results.maneuver import Maneuver
from .cache import cache_dir, read_design, write_entry
from .candidates import AutoResult, Candidate, SearchOutcome, assess, find_error, orbit_spec
from .engine import cached_candidate, candidate_key
from .options import AutoOptions, direction_grid

__all__ = ["SpareOutcome", "spare_search", "spare_find"]


@dataclass(frozen=True)
class SpareOutcome:
    """What :func:`spare_search` tried and found.

    Attributes
    ----------
    kind : str
        The manoeuvre.
    candidates : list of Candidate
        Each design tried, assessed by :func:`~tripend_pin.design.search.assess` with forward
        integration (feasible = within the limits and confirmed by
        :func:`~tripend_pin.design.search.exactness`); ``rate`` is the
        orbit's top-link rate, ``message`` starts with ``"spare"``.
    maneuvers : list of Maneuver or None
        The design of each candidate (None when it did not converge).
    seconds : float
        Wall time [s].
    """

    kind: str
    candidates: list[Candidate]
    maneuvers: list[Maneuver | None]
    seconds: float

    @property
    def outcome(self) -> SearchOutcome:
        """The candidates as a :class:`~tripend_pin.design.search.SearchOutcome` (ranked as the automatic design's)."""
        return SearchOutcome(list(self.candidates), self.seconds)

    def ranked(self) -> list[int]:
        """Indices of the converged candidates in rank order (:attr:`~tripend_pin.design.search.Candidate.rank_key`).

        Returns
        -------
        list of int
            Into :attr:`candidates` and :attr:`maneuvers`.
        """
        done = [i for i, c in enumerate(self.candidates) if c.success and self.maneuvers[i] is not None]
        return sorted(done, key=lambda i: self.candidates[i].rank_key)

    @property
    def best(self) -> Maneuver | None:
        """The feasible, verified design of the least utilisation (then duration), or None."""
        ranked = self.ranked()
        return self.maneuvers[ranked[0]] if ranked and self.candidates[ranked[0]].feasible else None

    @property
    def best_candidate(self) -> Candidate | None:
        """The :class:`~tripend_pin.design.search.Candidate` of :attr:`best`, or None."""
        ranked = self.ranked()
        return self.candidates[ranked[0]] if ranked and self.candidates[ranked[0]].feasible else None

    def maneuver(self, robot: CartPendulum) -> Maneuver:
        """:attr:`best`, or a DesignError naming the binding limit and the best design found.

        Parameters
        ----------
        robot : CartPendulum
            The robot searched.

        Returns
        -------
        Maneuver
            The best feasible, verified design.

        Raises
        ------
        DesignError
            None feasible (:func:`~tripend_pin.design.auto.find_error`'s message; ``.result`` is
            the best converged design, or None when none converged).
        """
        if self.best is not None:
            return self.best
        ranked = self.ranked()
        err = find_error(robot, self.kind, self.outcome)
        raise DesignError(f"spare search: {err}", result=self.maneuvers[ranked[0]] if ranked else None)


def spare_search(robot: CartPendulum, kind: str, durations: Any = None, *, directions: Any = None,
                 rates: Any = None, orbit: Maneuver | None = None,
                 settings: SpareSettings | None = None, stop_at_feasible: bool = True) -> SpareOutcome:
    """Scan :func:`spare_design` over durations (and turning directions, or the orbit's rate); verify each.

    Candidates in order: swings: the directions outer (default
    :func:`~tripend_pin.design.auto.direction_grid`, all -1 first), the durations inner, so that
    the designs after the first converged one of a direction set start from it stretched (a
    continuation in the duration, 3-4 x cheaper on the quadruple than the continuation from the
    hanging rest); orbit: the durations outer, the rates inner (default: one design per period
    with the rate free).  A candidate starts from the last converged design of the same
    directions (or rate) stretched to its duration (``guess=``), else from scratch.  Each converged design is assessed
    (:func:`~tripend_pin.design.search.assess`, forward integration included).  When none is
    feasible and ``settings.into_limits``, the converged one of the least utilisation is
    re-designed within the limits (:func:`~tripend_pin.design.optimal.optimize`) and assessed too.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    kind : {"swing_up", "swing_down", "periodic", "entry", "defuse"}
        The manoeuvre.
    durations : sequence of float, optional
        Durations [s]; default :func:`spare_durations`.
    directions : sequence of array_like, optional
        Swings: the direction patterns to try (each +-1 per link).
    rates : sequence of float, optional
        Orbit: top-link rates at the upright to try [rad/s] (each > 0); default: free.
    orbit : Maneuver, optional
        Entry and defuse: the orbit they join (rates and initial guess).
    settings : SpareSettings, optional
        Solver settings.
    stop_at_feasible : bool, optional
        Stop at the first feasible design that the forward integration alone confirms (default
        True; one confirmed only by the two-sided check, :func:`~tripend_pin.design.search.exactness`,
        is kept and the scan goes on).

    Returns
    -------
    SpareOutcome
        Every candidate; :meth:`SpareOutcome.maneuver` gives the best or the error.

    Raises
    ------
    ArgumentError, ParameterError, ShapeError, NonFiniteError
        Bad arguments (as :func:`spare_design`).
    """
    check_robot(robot)
    if kind not in SPARE_KINDS:
        raise ArgumentError(f"kind must be one of {SPARE_KINDS}, got {kind!r}")
    opts = SpareSettings() if settings is None else settings
    if not isinstance(opts, SpareSettings):
        raise ArgumentError(f"settings must be a SpareSettings, got {type(opts).__name__}")
    Ts = [positive("durations", d) for d in (spare_durations(robot, kind, orbit) if durations is None
                                              else durations)]
    n = robot.n_links
    if kind in ("swing_up", "swing_down"):
        dirs = [tuple(float(v) for v in as_vector("directions", d, n)) for d in
                (direction_grid(n) if directions is None else directions)]
        options: list[dict[str, Any]] = [{"directions": d} for d in dirs]
    elif kind == "periodic":
        options = [{}] if rates is None else [{"theta_dot0": default_rates(n, positive("rates", r))} for r in rates]
    else:
        options = [{}]
    single = dataclasses.replace(opts, into_limits=False)
    started = time.perf_counter()
    candidates: list[Candidate] = []
    maneuvers: list[Maneuver | None] = []
    last: dict[int, Maneuver] = {}  # the last converged design of each option: stretched to the next duration
    swing = kind in ("swing_up", "swing_down")
    order = ([(T, j) for j in range(len(options)) for T in Ts] if swing
             else [(T, j) for T in Ts for j in range(len(options))])
    for T, j in order:
        extra = options[j]
        t0 = time.perf_counter()
        d = extra.get("directions")
        base = Candidate(kind, T, None, d, False, False)
        m: Maneuver | None = None
        try:
            try:
                if j not in last:
                    raise DesignError("no design to stretch")
                m = spare_design(robot, kind, T, orbit=orbit, guess=last[j], settings=single, **extra)
            except DesignError:
                m = spare_design(robot, kind, T, orbit=orbit, settings=single, **extra)
            last[j] = m
            c = _assessed(base, m, orbit, time.perf_counter() - t0)
        except DesignError as exc:
            m, c = None, assess(base, exc, True, time.perf_counter() - t0)
        candidates.append(c)
        maneuvers.append(m)
        if c.feasible and not c.two_sided and stop_at_feasible:  # a two-sided one: a later one may do better
            return SpareOutcome(kind, candidates, maneuvers, time.perf_counter() - started)
    out = SpareOutcome(kind, candidates, maneuvers, time.perf_counter() - started)
    ranked = out.ranked()
    m0 = maneuvers[ranked[0]] if ranked else None
    if out.best is None and m0 is not None and opts.into_limits and not m0.feasibility().ok:
        i = ranked[0]
        t0 = time.perf_counter()
        m = into_limits(m0, opts)
        if m is not m0:
            candidates.append(_assessed(candidates[i], m, orbit, time.perf_counter() - t0))
            maneuvers.append(m)
        out = SpareOutcome(kind, candidates, maneuvers, time.perf_counter() - started)
    return out


def _assessed(base: Candidate, m: Maneuver, orbit: Maneuver | None, seconds: float) -> Candidate:
    """:func:`assess` with verification; the orbit's rate and the method recorded."""
    c = assess(base, m, True, seconds)
    rate = float(m.settings["eta_dot0"][-1]) if m.periodic else (
        float(orbit.state(0.0)[-1]) if orbit is not None else None)
    return dataclasses.replace(c, rate=rate, message=f"{m.settings.get('method', 'spare')}: {c.message}")


def spare_find(robot: CartPendulum, kind: str, durations: Any = None, *, directions: Any = None,
               rate: float | None = None, orbit: Maneuver | None = None,
               options: AutoOptions | None = None, settings: SpareSettings | None = None) -> AutoResult:
    """The automatic design's search with spare terms: :func:`spare_search`, its best design cached.

    :func:`~tripend_pin.design.auto.find` calls it for chains of
    :attr:`~tripend_pin.design.auto.AutoOptions.spare_links` links or more (instead of the
    square grid), and for shorter ones when no square design is feasible.  The scan's result
    (its best feasible, verified design, or that there was none) is one cache entry keyed by
    the robot, the kind, the grids, the orbit and the solver settings: a second call reads it.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    kind : {"swing_up", "swing_down", "periodic", "entry", "defuse"}
        The manoeuvre.
    durations : sequence of float, optional
        Durations [s] (default :func:`~tripend_pin.design.spare.spare_durations`).
    directions : sequence of array_like, optional
        Swings: the direction patterns (default all of
        :func:`~tripend_pin.design.auto.direction_grid`).
    rate : float, optional
        Orbit: the top link's rate at the upright [rad/s] (default: an unknown of the design).
    orbit : Maneuver, optional
        Entry and defuse: the orbit they join.
    options : AutoOptions, optional
        Cache, verification and progress.
    settings : SpareSettings, optional
        Solver settings.

    Returns
    -------
    AutoResult
        The best feasible, verified design (``outcome`` holds every candidate tried, or just the
        cached one).

    Raises
    ------
    ArgumentError, ParameterError, ShapeError, NonFiniteError
        Bad arguments (as :func:`spare_search`).
    DesignError
        No candidate feasible and verified: the message names the binding limit and the best
        design (:func:`~tripend_pin.design.auto.find_error`); ``.result`` is the best converged
        design (None when read from the cache or none converged).
    """
    check_robot(robot)
    opts = AutoOptions() if options is None else options
    if not isinstance(opts, AutoOptions):
        raise ArgumentError(f"options must be an AutoOptions, got {type(opts).__name__}")
    sets = SpareSettings() if settings is None else settings
    if not isinstance(sets, SpareSettings):
        raise ArgumentError(f"settings must be a SpareSettings, got {type(sets).__name__}")
    Ts = tuple(positive("durations", d) for d in (spare_durations(robot, kind, orbit) if durations is None
                                                   else durations))
    dirs = None if directions is None else [tuple(float(v) for v in as_vector("directions", d, robot.n_links))
                                            for d in directions]
    rates = None if rate is None else [positive("rate", rate)]
    spec = orbit_spec(orbit) if orbit is not None else None
    key_point = Candidate(kind, Ts[0], None, None, False, False, orbit=spec)
    extra = {"spare_scan": dataclasses.asdict(sets), "durations": list(Ts), "directions_tried": dirs,
             "rates": rates}
    folder = cache_dir(opts.cache)
    key = candidate_key(robot, key_point, extra)
    known = cached_candidate(robot, key_point, opts.verify, opts.cache, extra)
    if known is not None:
        m = read_design(folder, key, robot) if known.feasible else None
        if not known.feasible:
            raise DesignError(f"spare search (cached): {known.message}")
        if m is not None:
            return AutoResult(m, known, SearchOutcome([known]))
    out = spare_search(robot, kind, Ts, directions=dirs, rates=rates, orbit=orbit, settings=sets)
    best, c = out.best, out.best_candidate
    if best is None or c is None:
        ranked = out.ranked()
        err = find_error(robot, kind, out.outcome)
        record = dataclasses.replace(key_point, message=str(err).splitlines()[0][:300])
        write_entry(folder, key, {**dataclasses.asdict(record), "verified": True}, None)
        raise DesignError(f"spare search: {err}", result=out.maneuvers[ranked[0]] if ranked else None)
    c = dataclasses.replace(c, orbit=spec)
    write_entry(folder, key, {**dataclasses.asdict(c), "verified": True}, best)
    return AutoResult(best, c, out.outcome)
