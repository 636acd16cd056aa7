"""The catalogue of all transitions between equilibria, holds and the tour.

:func:`transitions` designs every transition of :mod:`~tripend_pin.design.transitions`
in parallel (any :class:`concurrent.futures.Executor`) and returns a
:class:`TransitionTable`; :func:`hold` is a phase that rests at an equilibrium, and
:func:`tour` chains transitions and holds into a
:class:`~tripend_pin.design.sequence.ManeuverSequence` that visits every equilibrium.
Their closed loop (balancing and TV-LQR) is :mod:`tripend_pin.transitions_catalog`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from ..._validate import positive
from ...errors import ArgumentError, DesignError, TripendError
from ...model import CartPendulum, check_robot
from ..results.maneuver import Maneuver
from ..results.sequence import ManeuverSequence
from ..results.series import CartSeries
from ..search.cache import cache_dir, cache_key, read_design, read_entry, write_entry
from ..search.transition_scan import TransitionOptions, boundary_error
from ..search.transitions import check_equilibrium, equilibria, transition, transition_names

__all__ = ["transitions", "TransitionRow", "TransitionTable", "hold", "tour", "tour_order"]


# ---------------------------------------------------------------------------- the catalogue
@dataclasses.dataclass(frozen=True)
class TransitionRow:
    """One transition of a :class:`TransitionTable`.

    Attributes
    ----------
    start, goal : str
        Equilibria.
    success : bool
        A design converged.
    feasible : bool
        Converged and within all limits.
    duration : float
        T [s] (NaN without a design).
    directions : tuple of int
        The turns of the design (empty without one).
    peak_acceleration, peak_force, peak_cart_speed : float
        [m/s^2], [N], [m/s] (NaN without a design).
    cart_travel : float
        Largest ``|x_c|`` [m].
    boundary_error : float
        :meth:`Maneuver.verify`'s end-state error (NaN unless verified).
    closed_loop_error : float
        Wrapped end-state error of the stabilised closed loop (NaN unless simulated).
    violations : tuple of str
        Exceeded limits.
    design_time : float
        Wall time of the design (the whole scan) [s].
    message : str
        Why it failed, or the solver message.
    binding : tuple of str
        The limits an infeasible design exceeds, each ``"<limit> <peak>/<bound>"`` with the limit
        named as in :attr:`Feasibility.limits` (``u_max``, ``f_max``, ``v_max``, ``x_max``),
        the largest ratio first (empty when feasible).
    """

    start: str
    goal: str
    success: bool
    feasible: bool
    duration: float = math.nan
    directions: tuple[int, ...] = ()
    peak_acceleration: float = math.nan
    peak_force: float = math.nan
    peak_cart_speed: float = math.nan
    cart_travel: float = math.nan
    boundary_error: float = math.nan
    closed_loop_error: float = math.nan
    violations: tuple[str, ...] = ()
    design_time: float = math.nan
    message: str = ""
    binding: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """``"<start>-<goal>"``."""
        return f"{self.start}-{self.goal}"

    def as_dict(self) -> dict[str, Any]:
        """The fields as a JSON-compatible dictionary.

        Returns
        -------
        dict
        """
        out = dataclasses.asdict(self)
        out["directions"] = list(self.directions)
        out["violations"] = list(self.violations)
        out["binding"] = list(self.binding)
        return out


@dataclasses.dataclass
class TransitionTable:
    """All transitions of a robot: one :class:`TransitionRow` each, and the designed manoeuvres.

    Attributes
    ----------
    n_links : int
    rows : list of TransitionRow
        In the order of :func:`transition_names`.
    maneuvers : dict of str to Maneuver
        The converged designs by name ``"<start>-<goal>"``.
    wall_time : float
        Wall time of the catalogue [s].
    """

    n_links: int
    rows: list[TransitionRow]
    maneuvers: dict[str, Maneuver] = dataclasses.field(default_factory=dict)
    wall_time: float = math.nan

    def row(self, start: str, goal: str) -> TransitionRow:
        """The row of one transition.

        Parameters
        ----------
        start, goal : str
            Equilibria.

        Returns
        -------
        TransitionRow

        Raises
        ------
        ArgumentError
            No such transition in the table.
        """
        for r in self.rows:
            if r.start == start and r.goal == goal:
                return r
        raise ArgumentError(f"no transition {start}-{goal} in the table")

    def counts(self) -> dict[str, int]:
        """Numbers of transitions by status.

        ``total``, ``designed``, ``verified`` (forward-integration boundary error <= 1e-6),
        ``feasible`` (within all limits), ``stabilised`` (closed-loop end error <= 1e-3).

        Returns
        -------
        dict of str to int
        """
        return {"total": len(self.rows), "designed": sum(r.success for r in self.rows),
                "verified": sum(bool(r.boundary_error <= 1e-6) for r in self.rows),
                "feasible": sum(r.feasible for r in self.rows),
                "stabilised": sum(bool(r.closed_loop_error <= 1e-3) for r in self.rows)}

    def markdown(self) -> str:
        """The table in Markdown (one line per transition).

        Returns
        -------
        str
        """
        head = ("| transition | T [s] | directions | max abs u [m/s^2] | max abs F [N] | max abs x_c [m] | feasible "
                "| boundary error | closed-loop end error | note |\n|---|---|---|---|---|---|---|---|---|---|")
        lines = [head]
        for r in self.rows:
            note = ("binds: " + ", ".join(r.binding) if r.binding else "") if r.success else r.message[:80]
            if r.success and r.boundary_error > 1e-6:
                note += ("; " if note else "") + f"forward integration misses the goal by {r.boundary_error:.1e}"
            lines.append(f"| {r.name} | {r.duration:.2f} | {' '.join(f'{d:+d}' for d in r.directions)} | "
                         f"{r.peak_acceleration:.1f} | {r.peak_force:.0f} | {r.cart_travel:.2f} | "
                         f"{'yes' if r.feasible else 'no'} | {r.boundary_error:.1e} | {r.closed_loop_error:.1e} | "
                         f"{note} |")
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        """JSON-compatible summary: counts, wall time and the rows.

        Returns
        -------
        dict
        """
        return {"n_links": self.n_links, "counts": self.counts(), "wall_time": self.wall_time,
                "rows": [r.as_dict() for r in self.rows]}


def _row_of(start: str, goal: str, m: Maneuver | None, message: str = "", verify: bool = False,
           design_time: float = math.nan) -> TransitionRow:
    """The table row of a designed transition (or of a failure, ``m`` None)."""
    if m is None:
        return TransitionRow(start, goal, False, False, message=message, design_time=design_time)
    f = m.feasibility()
    err = boundary_error(m) if verify else math.nan
    peaks = f.peaks
    travel = peaks["x_max"]
    ratios = sorted(((r, k) for k, r in f.ratios.items() if r > 1.0), reverse=True)
    binding = tuple(f"{k} {peaks[k]:.3g}/{f.limits[k]:g}" for _, k in ratios)
    return TransitionRow(start, goal, True, f.ok, m.duration, tuple(m.settings.get("directions", ())),
                         f.peak_acceleration, f.peak_force, f.peak_cart_speed, travel, err, math.nan,
                         tuple(f.violations), design_time, m.message, binding)


def _good(row: TransitionRow, opts: TransitionOptions) -> bool:
    """Feasible, and verified when verified at all (NaN boundary error: not checked)."""
    return row.feasible and not row.boundary_error > opts.max_boundary_error


def _better(new: TransitionRow, old: TransitionRow) -> bool:
    """``new`` ranks above ``old``: feasible first, then the smaller boundary error."""
    if new.feasible != old.feasible:
        return new.feasible
    return bool(new.boundary_error < old.boundary_error)


_ROBOTS: dict[str, CartPendulum] = {}


def _robot_of(urdf: str) -> CartPendulum:
    robot = _ROBOTS.get(urdf)
    if robot is None:
        robot = _ROBOTS[urdf] = CartPendulum.from_urdf_text(urdf, "transitions worker")
    return robot


def _key(robot: CartPendulum, start: str, goal: str, opts: TransitionOptions, verify: bool) -> str:
    return cache_key(robot, "transition", {"start": start, "goal": goal, "options": dataclasses.asdict(opts),
                                           "verify": verify})


def _row_from(data: dict[str, Any]) -> TransitionRow:
    """A row from its :meth:`TransitionRow.as_dict` (JSON nulls back to NaN)."""
    fields = {f.name: f for f in dataclasses.fields(TransitionRow)}
    kw: dict[str, Any] = {}
    for name, value in data.items():
        if name not in fields:
            continue
        if name in ("directions", "violations", "binding"):
            value = tuple(value)
        elif value is None:
            value = math.nan
        kw[name] = value
    return TransitionRow(**kw)


def _cached_row(robot: CartPendulum, start: str, goal: str, opts: TransitionOptions, verify: bool,
               folder: Path | None) -> tuple[TransitionRow, Maneuver | None] | None:
    """The cached row and design of one transition (None when not cached).

    Parameters
    ----------
    robot : CartPendulum
        The robot (its URDF hash is part of the key).
    start, goal : str
        Equilibria.
    opts : TransitionOptions
        The settings the entry was designed with.
    verify : bool
        Whether the entry includes the forward-integration check.
    folder : Path or None
        Cache folder (:func:`~tripend_pin.design.cache.cache_dir`); None: no cache.

    Returns
    -------
    tuple (TransitionRow, Maneuver or None) or None
    """
    key = _key(robot, start, goal, opts, verify)
    entry = read_entry(folder, key)
    if entry is None or "row" not in entry:
        return None
    m = read_design(folder, key, robot) if entry.get("has_design") else None
    if entry.get("has_design") and m is None:
        return None
    return _row_from(entry["row"]), m


def _worker(urdf: str, start: str, goal: str, opts: TransitionOptions, verify: bool, folder: Path | None = None,
            reverse: Maneuver | None = None, scan: bool = True) -> tuple[TransitionRow, Maneuver | None]:
    """Design one transition in a worker process (the robot rebuilt once per process), stored in the cache."""
    robot = _robot_of(urdf)
    t0 = time.perf_counter()
    try:
        m: Maneuver | None = transition(robot, start, goal, options=opts, reverse=reverse, scan=scan)
    except DesignError as exc:
        row, m = _row_of(start, goal, None, str(exc)[:300], design_time=time.perf_counter() - t0), None
    else:
        assert m is not None
        row = _row_of(start, goal, m, verify=verify, design_time=time.perf_counter() - t0)
    write_entry(folder, _key(robot, start, goal, opts, verify), {"row": row.as_dict()}, m)
    return row, m


def transitions(robot: CartPendulum, executor: Executor | None = None, *, options: TransitionOptions | None = None,
                pairs: Sequence[tuple[str, str]] | None = None, verify: bool = True,
                progress: bool = True, cache: str | os.PathLike | bool | None = None) -> TransitionTable:
    """Design every transition between the equilibria of ``robot`` in parallel.

    Of each pair of opposite transitions the first (in name order) is designed by the scan of
    :func:`~tripend_pin.design.transitions.transition`; the second then starts from the time
    reversal of the first (``reverse=``), which converges in a few steps, before its own scan.
    A transition whose scan found no feasible design is tried again from the reversal of its
    opposite when that one is feasible.  The transitions with the most upright links (the
    longest scans) are submitted first.

    Parameters
    ----------
    robot : CartPendulum
        Model (its URDF is sent to the workers).
    executor : concurrent.futures.Executor, optional
        Where the designs run; default a process pool with one worker per core.
    options : TransitionOptions, optional
        Scan and solver settings of every transition.
    pairs : sequence of (str, str), optional
        The transitions to design; default all (:func:`transition_names`).
    verify : bool, optional
        Also run :meth:`Maneuver.verify` on each design (default True).
    progress : bool, optional
        tqdm progress bar (default True).
    cache : path-like, bool or None, optional
        Design cache (:func:`~tripend_pin.design.cache.cache_dir`): None or True the default
        folder, a path that folder, False none.  A cached transition (same robot, pair,
        options and ``verify``) is read instead of designed.

    Returns
    -------
    TransitionTable
        Rows in the order of ``pairs``; closed-loop errors NaN (see
        :func:`tripend_pin.transitions_catalog.catalog`).

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, bad names in ``pairs`` or bad options.
    """
    check_robot(robot)
    opts = TransitionOptions() if options is None else options
    if not isinstance(opts, TransitionOptions):
        raise ArgumentError(f"options must be a TransitionOptions, got {type(opts).__name__}")
    n = robot.n_links
    todo = transition_names(n) if pairs is None else [
        (check_equilibrium("start", a, n), check_equilibrium("goal", b, n)) for a, b in pairs]
    t0 = time.perf_counter()
    own = executor is None
    pool = ProcessPoolExecutor(max_workers=os.cpu_count() or 1) if executor is None else executor
    folder = cache_dir(cache)
    rows: dict[int, TransitionRow] = {}
    made: dict[str, Maneuver] = {}
    for i, (a, b) in enumerate(todo):
        hit = _cached_row(robot, a, b, opts, verify, folder)
        if hit is not None:
            rows[i] = hit[0]
            if hit[1] is not None:
                made[hit[0].name] = hit[1]
    index = {pair: i for i, pair in enumerate(todo)}
    waiting = {i for i, (a, b) in enumerate(todo) if i not in rows and (b, a) in index and index[(b, a)] not in rows
               and (b, a) < (a, b)}  # designed from the time reversal of their opposite, once that is done
    retried: set[int] = set()
    futures: dict[Any, int] = {}

    def submit(i: int, reverse: Maneuver | None, scan: bool = True) -> None:
        a, b = todo[i]
        futures[pool.submit(_worker, robot.urdf, a, b, opts, verify, folder, reverse, scan)] = i

    try:
        # the transitions between the most upright equilibria (the longest scans) first: fewer idle workers at the end
        for i in sorted(range(len(todo)), key=lambda i: -(todo[i][0] + todo[i][1]).count("u")):
            a, b = todo[i]
            if i not in rows and i not in waiting:
                submit(i, made.get(f"{b}-{a}"))
        with tqdm(total=len(todo) - len(rows), desc="transitions", disable=not progress, leave=False) as bar:
            while futures:
                fut = next(as_completed(futures))
                i = futures.pop(fut)
                try:
                    row, m = fut.result()
                except TripendError as exc:
                    row, m = _row_of(*todo[i], None, str(exc)[:300]), None
                if i in retried and not _better(row, rows[i]) and rows[i].success:
                    row, m = rows[i], made.get(rows[i].name)  # the retry from the reversal is no better: keep
                rows[i] = row
                if m is not None:
                    made[row.name] = m
                j = index.get(todo[i][::-1])
                if j in waiting:
                    waiting.discard(j)
                    submit(j, m)
                elif (j is not None and m is not None and _good(row, opts) and j in rows and not _good(rows[j], opts)
                      and j not in retried):
                    retried.add(j)  # its scan found nothing feasible and exact: the time reversal of this may
                    submit(j, m, scan=False)
                    bar.total += 1
                bar.update()
    finally:
        if own:
            pool.shutdown(cancel_futures=True)
    return TransitionTable(n, [rows[i] for i in range(len(todo))], made, time.perf_counter() - t0)


# ---------------------------------------------------------------------------- holds and the tour
def hold(robot: CartPendulum, equilibrium: str, duration: float = 0.5) -> Maneuver:
    """A phase resting at an equilibrium: links at rest (hanging at ``theta = pi``), cart at rest at 0, ``u = 0``.

    Parameters
    ----------
    robot : CartPendulum
        The model.
    equilibrium : str
        ``u``/``d`` per link, base link first.
    duration : float, optional
        T [s] (default 0.5).

    Returns
    -------
    Maneuver
        Named ``"hold_<equilibrium>"``, ``settings["method"] == "hold"``: closed-loop
        simulation (:func:`tripend_pin.closed_loop.stabilize`) holds it with the balancing LQR.

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum or a bad name.
    ParameterError
        ``duration`` not > 0.
    """
    check_robot(robot)
    n = robot.n_links
    check_equilibrium("equilibrium", equilibrium, n)
    T = positive("duration", duration)
    theta = np.array([np.pi if c == "d" else 0.0 for c in equilibrium])
    t_grid = np.linspace(0.0, T, max(int(np.ceil(T / 1e-3)) + 1, 3))
    y_grid = np.tile(np.r_[theta, np.zeros(n)], (t_grid.size, 1))
    settings = {"duration": T, "eta0": theta.tolist(), "eta_dot0": [0.0] * n, "eta_T": theta.tolist(),
                "eta_dot_T": [0.0] * n, "cart": [0.0, 0.0, 0.0, 0.0], "basis": "cosine", "n_params": 0,
                "method": "hold", "equilibrium": equilibrium}
    return Maneuver(robot, CartSeries("cosine", T, 0), np.zeros(0), t_grid, y_grid, settings=settings,
                    stats={"shooting_residual": 0.0}, success=True, status=0, message="hold", periodic=False,
                    name=f"hold_{equilibrium}")


def tour_order(n_links: int) -> list[str]:
    """A round trip through all ``2^n`` equilibria, one link changing per step (reflected Gray code).

    Parameters
    ----------
    n_links : int
        Number of links, >= 1.

    Returns
    -------
    list of str
        ``2^n + 1`` names, hanging first and last (``ddd, ddu, duu, dud, uud, uuu, udu, udd, ddd`` for 3 links).

    Raises
    ------
    ParameterError
        ``n_links`` not an integer >= 1.
    """
    names = equilibria(n_links)  # validates n_links
    n = len(names[0])
    out = []
    for i in range(2 ** n):
        g = i ^ (i >> 1)
        out.append("".join("u" if (g >> (n - 1 - j)) & 1 else "d" for j in range(n)))
    return out + [out[0]]


def tour(robot: CartPendulum, table: TransitionTable | None = None, *, hold_time: float = 0.5,
         order: Sequence[str] | None = None, options: TransitionOptions | None = None) -> ManeuverSequence:
    """A sequence visiting every equilibrium: transition, hold, transition, hold, ... back to hanging.

    Parameters
    ----------
    robot : CartPendulum
        The model.
    table : TransitionTable, optional
        Designed transitions to reuse (:attr:`TransitionTable.maneuvers`); the others are designed here.
    hold_time : float, optional
        Rest at each equilibrium [s] (default 0.5), hanging at the end included.
    order : sequence of str, optional
        Equilibria in the order visited, first and last equal; default :func:`tour_order`.
    options : TransitionOptions, optional
        Settings of the transitions designed here.

    Returns
    -------
    ManeuverSequence
        Phases ``"<a>-<b>"`` and ``"hold_<b>"``, alternating.

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, bad names, or an ``order`` with repeated neighbours.
    ParameterError
        ``hold_time`` not > 0.
    DesignError
        A transition could not be designed.
    """
    check_robot(robot)
    n = robot.n_links
    seq = tour_order(n) if order is None else [check_equilibrium("order", e, n) for e in order]
    if len(seq) < 2:
        raise ArgumentError("order must name at least two equilibria")
    made = {} if table is None else table.maneuvers
    parts: list[Maneuver] = []
    for a, b in zip(seq[:-1], seq[1:]):
        if a == b:
            raise ArgumentError(f"order visits {a!r} twice in a row")
        m = made.get(f"{a}-{b}")
        parts += [m if m is not None else transition(robot, a, b, options=options), hold(robot, b, hold_time)]
    return ManeuverSequence(parts)
