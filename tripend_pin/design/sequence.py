"""Manoeuvres played one after another: :class:`ManeuverSequence` and the report's complete sequence."""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import as_count, as_scalar, as_times
from ..errors import ArgumentError, DesignError, ParameterError
from ..model import CartPendulum, check_robot
from .auto import AUTO, AutoOptions, AutoResult, duration_grid, find, find_error, is_auto, rate_grid
from .catalog import TWO_PI, defuse, entry, periodic_orbit, swing_down, swing_up
from .maneuver import Maneuver
from .optimal import Objective, OptimalOptions, optimize
from .reversal import reversed_design
from .search import Candidate, SearchOutcome, design_candidate, search

__all__ = ["Phase", "ManeuverSequence", "full_sequence", "auto_phases", "PhaseSearch"]


@dataclass(frozen=True)
class Phase:
    """One phase of a :class:`ManeuverSequence`: a manoeuvre starting at ``start`` [s].

    Attributes
    ----------
    name : str
        Phase label.
    maneuver : Maneuver
        The manoeuvre (with the offset that makes the sequence continuous).
    start : float
        Start time of the phase in the sequence [s].
    """

    name: str
    maneuver: Maneuver
    start: float

    @property
    def end(self) -> float:
        """End time of the phase in the sequence [s], ``start + maneuver.duration``."""
        return self.start + self.maneuver.duration


class ManeuverSequence:
    """Manoeuvres played one after the other, continuous in state at every junction.

    Parameters
    ----------
    maneuvers : sequence of Maneuver
        Phases in order; each one's positions are shifted (multiples of 2 pi on
        the angles) so that it starts where the previous one ended.
    names : sequence of str, optional
        Phase labels (default: the manoeuvres' names).

    Raises
    ------
    ArgumentError
        No manoeuvre, an element that is not a :class:`Maneuver`, as many names
        as manoeuvres not given, or manoeuvres designed for different robots.

    Attributes
    ----------
    robot : CartPendulum
        The robot of the manoeuvres.
    phases : list of Phase
        The phases in order.
    duration : float
        Total duration [s].
    boundaries : ndarray, shape (n_phases + 1,)
        Phase start times and the end time [s].
    """

    def __init__(self, maneuvers: Sequence[Maneuver], names: Sequence[str] | None = None) -> None:
        if not maneuvers:
            raise ArgumentError("a sequence needs at least one manoeuvre")
        for m in maneuvers:
            if not isinstance(m, Maneuver):
                raise ArgumentError(f"maneuvers must be Maneuver objects, got {type(m).__name__}")
        names = [m.name for m in maneuvers] if names is None else list(names)
        if len(names) != len(maneuvers):
            raise ArgumentError(f"got {len(names)} names for {len(maneuvers)} manoeuvres")
        robot = maneuvers[0].robot
        phases, t = [], 0.0
        prev_end = None
        for name, m in zip(names, maneuvers):
            if m.robot.urdf_hash != robot.urdf_hash:
                raise ArgumentError(f"phase {name!r} was designed for another robot")
            if prev_end is not None:
                start = m.state(0.0)
                shift = np.zeros(robot.nq)
                diff = prev_end[1:robot.nq] - start[1:robot.nq]
                shift[1:] = TWO_PI * np.round(diff / TWO_PI)
                m = m.with_offset(m.offset + shift)
            phases.append(Phase(name, m, t))
            t += m.duration
            prev_end = m.state(m.duration)
        self.robot = robot
        self.phases: list[Phase] = phases
        self.duration: float = t
        self.boundaries = np.array([p.start for p in phases] + [t])

    def phase_at(self, t: float) -> Phase:
        """The phase active at time ``t`` (the later one at a junction).

        Parameters
        ----------
        t : float
            Sequence time [s] (before 0: the first phase, after the end: the last).

        Returns
        -------
        Phase
            The active phase.
        """
        i = int(np.clip(np.searchsorted(self.boundaries, t, side="right") - 1, 0, len(self.phases) - 1))
        return self.phases[i]

    def _split(self, ts: np.ndarray):
        ts = np.clip(as_times("ts", ts), 0.0, self.duration)
        idx = np.clip(np.searchsorted(self.boundaries, ts, side="right") - 1, 0, len(self.phases) - 1)
        return ts, idx

    def _per_phase(self, ts: np.ndarray, evaluate: Callable[[Maneuver, np.ndarray], np.ndarray],
                   width: int | None) -> np.ndarray:
        """Evaluate ``evaluate(maneuver, local_times)`` phase by phase into one array."""
        ts, idx = self._split(ts)
        out = np.empty((ts.size,) if width is None else (ts.size, width))
        for i, ph in enumerate(self.phases):
            sel = idx == i
            if np.any(sel):
                out[sel] = evaluate(ph.maneuver, ts[sel] - ph.start)
        return out

    def states(self, ts: np.ndarray) -> np.ndarray:
        """Reference states, shape (len(ts), nx).

        Parameters
        ----------
        ts : array_like, shape (M,)
            Sequence times [s] (clipped to [0, duration]; a scalar gives M = 1).

        Returns
        -------
        ndarray, shape (M, nx)
            States ``x* = [q; v]`` (report order, absolute angles).

        Raises
        ------
        ShapeError
            ``ts`` has more than one dimension.
        NonFiniteError
            ``ts`` holds NaN or inf.
        """
        return self._per_phase(ts, Maneuver.states, self.robot.nx)

    def controls(self, ts: np.ndarray) -> np.ndarray:
        """Feedforward cart accelerations, shape (len(ts),) (``ts`` as in :meth:`states`).

        Parameters
        ----------
        ts : array_like, shape (M,)
            Sequence times [s] (clipped to [0, duration]).

        Returns
        -------
        ndarray, shape (M,)
            ``u*`` [m/s^2].

        Raises
        ------
        ShapeError, NonFiniteError
            As :meth:`states`.
        """
        return self._per_phase(ts, Maneuver.controls, None)

    def forces(self, ts: np.ndarray) -> np.ndarray:
        """Cart force along the reference by inverse dynamics [N], shape (len(ts),) (``ts`` as in :meth:`states`).

        Parameters
        ----------
        ts : array_like, shape (M,)
            Sequence times [s] (clipped to [0, duration]).

        Returns
        -------
        ndarray, shape (M,)
            Cart force [N].

        Raises
        ------
        ShapeError, NonFiniteError
            As :meth:`states`.
        """
        return self._per_phase(ts, Maneuver.forces, None)

    def state(self, t: float) -> np.ndarray:
        """Reference state at time ``t``, shape (nx,).

        Parameters
        ----------
        t : float
            Sequence time [s] (clipped to [0, duration]).

        Returns
        -------
        ndarray, shape (nx,)
            ``x*(t) = [q; v]``.

        Raises
        ------
        ShapeError, NonFiniteError
            ``t`` is not a finite number.
        """
        return self.states(np.array([as_scalar("t", t)]))[0]

    def control(self, t: float) -> float:
        """Feedforward cart acceleration at time ``t`` [m/s^2].

        Parameters
        ----------
        t : float
            Sequence time [s] (clipped to [0, duration]).

        Returns
        -------
        float
            ``u*(t)`` [m/s^2].

        Raises
        ------
        ShapeError, NonFiniteError
            ``t`` is not a finite number.
        """
        return float(self.controls(np.array([as_scalar("t", t)]))[0])

    @property
    def t(self) -> np.ndarray:
        """Concatenated dense grids of the phases, shape (N,)."""
        return np.concatenate([ph.start + ph.maneuver.t[(1 if i else 0):] for i, ph in enumerate(self.phases)])

    @property
    def x(self) -> np.ndarray:
        """Reference states on :attr:`t`, shape (N, nx)."""
        return self.states(self.t)

    @property
    def u(self) -> np.ndarray:
        """Feedforward on :attr:`t`, shape (N,)."""
        return self.controls(self.t)

    def junction_errors(self) -> np.ndarray:
        """Largest state mismatch at each junction, shape (n_phases - 1,).

        Returns
        -------
        ndarray, shape (n_phases - 1,)
            ``max |x_end(phase k) - x_start(phase k+1)|`` (mixed units: m, rad, m/s, rad/s).
        """
        return np.array([np.max(np.abs(a.maneuver.state(a.maneuver.duration) - b.maneuver.state(0.0)))
                         for a, b in zip(self.phases[:-1], self.phases[1:])])

    def __repr__(self) -> str:
        names = " -> ".join(p.name for p in self.phases)
        return f"ManeuverSequence({names}, T={self.duration:.4g} s)"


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

    Chains of :attr:`~tripend_pin.design.auto.AutoOptions.spare_links` links or more get one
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
    durations : {None, "auto"}, optional
        None (default): the catalogue's default durations, period and rate (the
        report's on the bundled robot).  ``"auto"``: every phase searched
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
        A design did not converge; with ``durations="auto"``: no feasible design of a
        phase (the message names it and the binding limit).
    """
    check_robot(robot)
    cycles = as_count("cycles", cycles, 0)
    settle = as_scalar("settle", settle)
    if not settle >= 0.0:
        raise ParameterError(f"settle must be >= 0 s, got {settle!r}")
    if durations is not None and not is_auto(durations):
        raise ArgumentError(f"durations must be None or 'auto', got {durations!r}")
    opts = AutoOptions() if auto is None else auto
    if not isinstance(opts, AutoOptions):
        raise ArgumentError(f"auto must be an AutoOptions, got {type(opts).__name__}")

    if durations is not None:
        phases = auto_phases(robot, opts, progress).maneuvers()
        if objective is not None:
            phases = {k: optimize(m, objective, optimal) for k, m in phases.items()}
        return _assemble(robot, phases, cycles, settle)
    made: dict[str, Maneuver] = {}
    # the square orbit first: entry and defuse are continued from it instead of designing it twice more
    square: dict[str, Maneuver] = {}

    def orbit() -> Maneuver:
        square["periodic"] = periodic_orbit(robot)
        return square["periodic"] if objective is None else optimize(square["periodic"], objective, optimal)

    makers: tuple[tuple[str, Callable[[], Maneuver]], ...] = (
        ("periodic", orbit), ("swing_up", lambda: swing_up(robot, objective=objective, optimal=optimal)),
        ("entry", lambda: entry(robot, orbit=square["periodic"], objective=objective, optimal=optimal)),
        ("defuse", lambda: defuse(robot, orbit=square["periodic"], objective=objective, optimal=optimal)),
        ("swing_down", lambda: swing_down(robot, objective=objective, optimal=optimal)))
    for name, maker in makers:
        t0 = time.perf_counter()
        made[name] = maker()
        if progress is not None:
            progress(name, time.perf_counter() - t0)
    return _assemble(robot, made, cycles, settle)


def _assemble(robot: CartPendulum, made: dict[str, Maneuver], cycles: int, settle: float) -> ManeuverSequence:
    parts = [made["swing_up"], made["entry"]] + [made["periodic"]] * cycles + [made["defuse"], made["swing_down"]]
    names = ["swing_up", "entry"] + [f"periodic_{i + 1}" for i in range(cycles)] + ["defuse", "swing_down"]
    if settle > 0.0:
        from .transition_table import hold  # transition_table builds on this module

        parts.append(hold(robot, "d" * robot.n_links, settle))
        names.append("settle")
    return ManeuverSequence(parts, names)
