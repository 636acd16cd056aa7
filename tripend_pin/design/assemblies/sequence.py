"""The report's complete sequence: :func:`full_sequence` (swing-up, entry, orbits, defuse, swing-down).

With ``durations="auto"`` every phase is searched (:func:`auto_phases`).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..._threads import one_blas_thread
from ..._validate import as_count, as_scalar
from ...errors import ArgumentError, DesignError, ParameterError
from ...model import CartPendulum, check_robot
from ..problems.maneuvers import design_defuse, design_entry, design_periodic, design_swing_down, design_swing_up
from ..results.maneuver import Maneuver
from ..results.sequence import ManeuverSequence
from ..search.auto import find
from ..search.candidates import AutoResult, Candidate, SearchOutcome, find_error
from ..search.engine import design_candidate, search
from ..search.options import AUTO, AutoOptions, duration_grid, rate_grid
from ..search.reversal import reversed_design
from ..solvers.optimal import Objective, OptimalOptions, optimize
from .transition_table import hold

__all__ = ["full_sequence", "auto_phases", "PhaseSearch"]


@dataclass(frozen=True)
class PhaseSearch:
    """What the automatic design of the complete sequence found, phase by phase (:func:`auto_phases`).

    Attributes
    ----------
    found : dict of str to AutoResult
        The best design of each phase that has one (keys ``periodic``, ``entry``, ``defuse``,
        ``swing_up``, ``swing_down``).
    errors : dict of str to DesignError
        Why each other phase has none.
    orbits : SearchOutcome
        The grid of orbits (period x top-link rate).
    """

    found: dict[str, AutoResult]
    errors: dict[str, DesignError]
    orbits: SearchOutcome

    def maneuvers(self) -> dict[str, Maneuver]:
        """The designs by phase; raises the first phase's error when one is missing.

        Returns
        -------
        dict of str to Maneuver
            One design per phase.

        Raises
        ------
        DesignError
            A phase has no feasible design (the message names it and the binding limit).
        """
        for kind in ("periodic", "entry", "defuse", "swing_up", "swing_down"):
            if kind in self.errors:
                raise self.errors[kind]
        return {k: r.maneuver for k, r in self.found.items()}


def auto_phases(robot: CartPendulum, options: AutoOptions | None = None,
                progress: Callable[[str, float], None] | None = None) -> PhaseSearch:
    """Search every phase of the complete sequence; the ranked orbits in turn until entry and defuse are feasible.

    When the orbit grid has no feasible point, the orbit of the automatic design
    (:func:`~tripend_pin.design.search.auto.find`: the grid's best re-designed under the
    limits, then spare terms) is tried.  Chains of
    :attr:`~tripend_pin.design.auto.AutoOptions.spare_links` links or more get one
    orbit with spare terms (:func:`~tripend_pin.design.spare_scan.spare_find`, the top link's
    rate chosen by the solver) and entry and defuse continued from it.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    options : AutoOptions, optional
        Grids, executor, progress bars and cache.
    progress : callable, optional
        ``progress(name, seconds)`` after each phase.

    Returns
    -------
    PhaseSearch
        The best design of each phase, or why there is none.

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, ``options`` not an AutoOptions.
    """
    check_robot(robot)
    opts = AutoOptions() if options is None else options
    if not isinstance(opts, AutoOptions):
        raise ArgumentError(f"options must be an AutoOptions, got {type(opts).__name__}")

    def timed(name: str, work: Callable[..., Any], *args: Any) -> Any:
        t0 = time.perf_counter()
        out = work(*args)
        if progress is not None:
            progress(name, time.perf_counter() - t0)
        return out

    found: dict[str, AutoResult] = {}
    errors: dict[str, DesignError] = {}
    grid = functools.partial(search, rates=rate_grid(robot, opts), executor=opts.executor, progress=opts.progress,
                             verify=opts.verify, cache=opts.cache, wave=opts.wave)
    durations = duration_grid(robot, "periodic", opts)
    feasible: list[Candidate] = []
    tried: dict[str, AutoResult | DesignError] = {}

    def joined(orbit: AutoResult) -> bool:
        """Entry and defuse of ``orbit`` (now the sequence's orbit): whether both are feasible."""
        nonlocal tried
        feasible.append(orbit.candidate)
        found["periodic"] = orbit
        tried = _pair(robot, ("entry", "defuse"), {"duration": AUTO, "orbit": orbit.maneuver}, opts, timed,
                      stop=True)
        return len(tried) == 2 and all(isinstance(r, AutoResult) for r in tried.values())

    long_chain = robot.n_links >= opts.spare_links
    if long_chain:  # one orbit with spare terms, its rate found by the solver
        try:
            spare_orbit = timed("periodic", find, robot, "periodic", {"duration": AUTO, "theta_dot0": AUTO}, opts)
        except DesignError as exc:
            errors["periodic"] = exc
            orbits = SearchOutcome([])
        else:
            orbits = spare_orbit.outcome
            joined(spare_orbit)
    else:
        orbits = timed("search periodic", functools.partial(grid, enough=opts.enough), robot, "periodic", durations)
    done = False
    while not long_chain:  # the ranked orbits in turn; the rest of the orbit grid when the first waves' are used up
        seen = {(c.duration, c.rate, c.guess) for c in feasible}
        fresh = [c for c in orbits.ranked if c.feasible and (c.duration, c.rate, c.guess) not in seen]
        for c in fresh[: opts.orbits_tried - len(feasible)]:
            done = joined(AutoResult(design_candidate(robot, c, opts.cache), c, orbits))
            if done:
                break
        if done or not orbits.skipped or len(feasible) >= opts.orbits_tried:
            break
        orbits = timed("search periodic", functools.partial(grid, enough=None), robot, "periodic", durations)
    if not feasible and not long_chain:  # no orbit on the grid: the automatic design's rescue and spare terms
        try:
            rescued = timed("periodic", find, robot, "periodic", {"duration": AUTO, "theta_dot0": AUTO}, opts)
        except DesignError as exc:
            errors["periodic"] = exc
        else:
            joined(rescued)
    if not feasible and "periodic" not in errors:
        errors["periodic"] = find_error(robot, "periodic", orbits)
    for kind, r in tried.items():
        if isinstance(r, AutoResult):
            found[kind] = r
        else:
            errors[kind] = DesignError(f"automatic sequence: no {kind} within the limits for the {len(feasible)} "
                                       f"best orbits (periods {[c.duration for c in feasible]} s); last: {r}",
                                       result=r.result)
    for kind in ("entry", "defuse"):
        if kind not in found and kind not in errors:
            errors[kind] = DesignError(f"automatic sequence: {kind} not designed (no feasible orbit, or the "
                                       "entry failed first)")
    swings = _pair(robot, ("swing_up", "swing_down"), {"duration": AUTO, "directions": AUTO}, opts, timed, stop=False)
    for kind, r in swings.items():
        if isinstance(r, AutoResult):
            found[kind] = r
        else:
            errors[kind] = r
    return PhaseSearch(found, errors, orbits)


def _pair(robot: CartPendulum, kinds: tuple[str, str], fixed: dict[str, Any], opts: AutoOptions,
          timed: Callable[..., Any], stop: bool) -> dict[str, AutoResult | DesignError]:
    """Two opposite manoeuvres: the first searched; the second from the first's time reversal, else searched.

    ``stop``: when the first has no feasible design, the second is not tried.
    """
    out: dict[str, AutoResult | DesignError] = {}
    first, second = kinds
    for kind in kinds:
        seed = out.get(first)
        if kind == second and isinstance(seed, AutoResult):  # one design from the reversal first
            rev = timed(f"{kind} (reversed {first})", reversed_design, robot, seed, opts)
            if rev is not None:
                out[kind] = rev
                continue
        try:
            out[kind] = timed(kind, find, robot, kind, fixed, opts)
        except DesignError as exc:
            out[kind] = exc
            if stop:
                break
    return out


@one_blas_thread
def full_sequence(robot: CartPendulum, cycles: int = 5,
                  progress: Callable[[str, float], None] | None = None, *, objective: Objective | None = None,
                  optimal: OptimalOptions | None = None, durations: str | None = None,
                  auto: AutoOptions | None = None, settle: float = 0.0) -> ManeuverSequence:
    """Swing-up -> entry -> ``cycles`` x periodic orbit -> defuse -> swing-down (report section 2.3).

    Starts at the hanging rest where :func:`swing_up` starts (theta = +pi with the default
    directions: the same pose as ``robot.hanging_state()``, -pi) and ends at the hanging rest
    (modulo 2 pi), so that links 1 and 2 stay near 0 while upright.  The periodic orbit is
    designed once and repeated.  ``progress(name, seconds)``
    is called after each design.

    Parameters
    ----------
    robot : CartPendulum
        Model the manoeuvres are designed on.
    cycles : int, optional
        Number of periods of the orbit, >= 0 (default 5).
    progress : callable, optional
        ``progress(name, seconds)``, called after each of the five designs.
    objective : {"effort", "peak"} or callable, optional
        None (default): the report's square designs.  Otherwise every phase is
        re-optimised (:func:`~tripend_pin.design.optimal.optimize`); entry and defuse are
        continued from the square orbit first, then optimised.
    optimal : OptimalOptions, optional
        Settings of the optimisation.
    durations : {None, "report", "auto"}, optional
        None (default): the catalogue's default durations, period and rate (the
        report's on the bundled robot) where they converge; on a robot where one of them
        does not, every phase is searched as with ``"auto"``, so that any robot is designed
        without extra arguments.  ``"report"``: the catalogue's durations only (a
        :class:`~tripend_pin.errors.DesignError` when one does not converge).  ``"auto"``: every phase searched
        (:mod:`tripend_pin.design.auto`): the orbit's period and rate first, then the
        durations of entry and defuse continued from it (the next best orbit when
        they are not feasible), the swing-up's duration and turning directions; the defuse
        and the swing-down are first designed once from the entry's and the swing-up's time
        reversal (:func:`~tripend_pin.design.reversal.reversed_design`), and searched only when
        that is not feasible.
    auto : AutoOptions, optional
        Grids, executor, progress and cache of the automatic design.
    settle : float, optional
        Seconds held at the hanging rest after the swing-down, >= 0 (default 0: none): a last
        phase ``settle`` (:func:`~tripend_pin.design.transition_table.hold`) that the closed loop
        holds with the hanging equilibrium's balancing LQR, so that the tracking error left at the
        end of the swing-down decays before the run ends.

    Returns
    -------
    ManeuverSequence
        The phases ``swing_up, entry, periodic_1 .. periodic_<cycles>, defuse, swing_down``
        (and ``settle`` when ``settle > 0``).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    ParameterError
        ``cycles`` not an integer >= 0, ``settle`` < 0.
    DesignError
        A design did not converge; with ``durations="auto"`` (or the fallback to it): no
        feasible design of a phase (the message names it, the binding limit and what to try next).
    """
    check_robot(robot)
    cycles = as_count("cycles", cycles, 0)
    settle = as_scalar("settle", settle)
    if not settle >= 0.0:
        raise ParameterError(f"settle must be >= 0 s, got {settle!r}")
    if durations not in (None, "report", AUTO):
        raise ArgumentError(f"durations must be None, 'report' or 'auto', got {durations!r}")
    opts = AutoOptions() if auto is None else auto
    if not isinstance(opts, AutoOptions):
        raise ArgumentError(f"auto must be an AutoOptions, got {type(opts).__name__}")

    if durations == AUTO:
        return _assemble(robot, _searched(robot, opts, progress, objective, optimal), cycles, settle)
    try:
        made = _report_phases(robot, progress, objective, optimal)
    except DesignError as exc:
        if durations == "report":
            raise DesignError(f"{exc}; try durations='auto' (every phase searched) or durations=None (the "
                              "catalogue's durations where they converge, the search otherwise)",
                              result=exc.result) from exc
        try:
            phases = _searched(robot, opts, progress, objective, optimal)
        except DesignError as exc2:
            raise DesignError(f"the catalogue's durations did not converge on this robot ({exc}), and then {exc2}",
                              result=exc2.result) from exc2
        return _assemble(robot, phases, cycles, settle)
    return _assemble(robot, made, cycles, settle)


def _searched(robot: CartPendulum, opts: AutoOptions, progress: Callable[[str, float], None] | None,
              objective: Objective | None, optimal: OptimalOptions | None) -> dict[str, Maneuver]:
    """Every phase of the sequence from the automatic design (:func:`auto_phases`), optimised when asked."""
    phases = auto_phases(robot, opts, progress).maneuvers()
    if objective is not None:
        phases = {k: optimize(m, objective, optimal) for k, m in phases.items()}
    return phases


def _report_phases(robot: CartPendulum, progress: Callable[[str, float], None] | None,
                   objective: Objective | None, optimal: OptimalOptions | None) -> dict[str, Maneuver]:
    """The five phases at the catalogue's durations (the report's on the bundled robot)."""
    made: dict[str, Maneuver] = {}
    # the square orbit first: entry and defuse are continued from it instead of designing it twice more
    square: dict[str, Maneuver] = {}

    def orbit() -> Maneuver:
        square["periodic"] = design_periodic(robot)
        return square["periodic"] if objective is None else optimize(square["periodic"], objective, optimal)

    makers: tuple[tuple[str, Callable[[], Maneuver]], ...] = (
        ("periodic", orbit), ("swing_up", lambda: design_swing_up(robot, objective=objective, optimal=optimal)),
        ("entry", lambda: design_entry(robot, orbit=square["periodic"], objective=objective, optimal=optimal)),
        ("defuse", lambda: design_defuse(robot, orbit=square["periodic"], objective=objective, optimal=optimal)),
        ("swing_down", lambda: design_swing_down(robot, objective=objective, optimal=optimal)))
    for name, maker in makers:
        t0 = time.perf_counter()
        made[name] = maker()
        if progress is not None:
            progress(name, time.perf_counter() - t0)
    return made


def _assemble(robot: CartPendulum, made: dict[str, Maneuver], cycles: int, settle: float) -> ManeuverSequence:
    parts = [made["swing_up"], made["entry"]] + [made["periodic"]] * cycles + [made["defuse"], made["swing_down"]]
    names = ["swing_up", "entry"] + [f"periodic_{i + 1}" for i in range(cycles)] + ["defuse", "swing_down"]
    if settle > 0.0:
        parts.append(hold(robot, "d" * robot.n_links, settle))
        names.append("settle")
    return ManeuverSequence(parts, names)
