"""All equilibrium transitions, designed and stabilised: the catalogue with its closed loop.

:func:`catalog` designs every transition (:func:`~tripend_pin.design.transition_table.transitions`)
and simulates each one under feedback: its TV-LQR (terminal condition: the goal
equilibrium's algebraic Riccati solution), then the goal's balancing LQR for
``hold_time`` seconds, at 1 kHz with the cart-force input, from the start equilibrium.
The row's ``closed_loop_error`` is the wrapped end-state error.  :func:`run_tour` does
the same for the tour through every equilibrium.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm.auto import tqdm

from .closed_loop import SequenceRun, run_sequence
from .design.assemblies.transition_table import TransitionTable, hold, tour, transitions
from .design.results.maneuver import Maneuver
from .design.results.sequence import ManeuverSequence
from .design.search.cache import cache_dir, cache_key, read_entry, write_entry
from .design.search.transition_scan import TransitionOptions
from .errors import ArgumentError, TripendError
from .model import CartPendulum, check_robot

__all__ = ["stabilized_run", "catalog", "run_tour", "closed_loop_error"]


def _check_maneuver(maneuver: object) -> Maneuver:
    if not isinstance(maneuver, Maneuver):
        raise ArgumentError(f"maneuver must be a Maneuver, got {type(maneuver).__name__}")
    goal = maneuver.settings.get("goal")
    if not isinstance(goal, str):
        raise ArgumentError(f"maneuver {maneuver.name!r} is not a transition (no goal in its settings)")
    return maneuver


def stabilized_run(plant: CartPendulum, maneuver: Maneuver, hold_time: float = 1.0, *, rate: float = 1000.0,
                   input: str = "force") -> SequenceRun:
    """Simulate one transition under its TV-LQR, then the goal's balancing LQR for ``hold_time``.

    Parameters
    ----------
    plant : CartPendulum
        Simulated robot.
    maneuver : Maneuver
        A transition (:func:`~tripend_pin.design.transitions.transition`).
    hold_time : float, optional
        Hold at the goal after the transition [s] (default 1).
    rate : float, optional
        Control rate [Hz] (default 1000).
    input : {"force", "acceleration"}, optional
        Plant input (default the cart force).

    Returns
    -------
    SequenceRun
        Phases ``"<start>-<goal>"`` and ``"hold_<goal>"``; ``final_error`` is the wrapped end-state error.

    Raises
    ------
    ArgumentError
        ``plant`` not a CartPendulum, ``maneuver`` not a transition, or bad settings.
    ParameterError
        ``hold_time`` not > 0.
    """
    check_robot(plant, "plant")
    m = _check_maneuver(maneuver)
    seq = ManeuverSequence([m, hold(m.robot, m.settings["goal"], hold_time)])
    return run_sequence(plant, seq, rate=rate, input=input)


def closed_loop_error(plant: CartPendulum, maneuver: Maneuver, hold_time: float = 1.0) -> float:
    """Wrapped end-state error of :func:`stabilized_run` (1 kHz, force input).

    Parameters
    ----------
    plant : CartPendulum
        Simulated robot.
    maneuver : Maneuver
        A transition.
    hold_time : float, optional
        Hold at the goal [s] (default 1).

    Returns
    -------
    float
        ``max |x(T_end) - x*|`` (angles wrapped; mixed SI units); inf when the run stopped early.

    Raises
    ------
    ArgumentError
        As :func:`stabilized_run`.
    ParameterError
        ``hold_time`` not > 0.
    """
    run = stabilized_run(plant, maneuver, hold_time)
    return run.final_error if run.result.success else math.inf


def _closed_loop_key(m: Maneuver, hold_time: float) -> str:
    return cache_key(m.robot, "transition_closed_loop", {"name": m.name, "duration": m.duration, "p": m.p.tolist(),
                                                          "hold_time": hold_time, "rate": 1000.0, "input": "force"})


def _closed_loop_worker(m: Maneuver, hold_time: float, folder: Path | None) -> float:
    try:
        err = closed_loop_error(m.robot, m, hold_time)
    except TripendError:
        err = math.inf
    write_entry(folder, _closed_loop_key(m, hold_time), {"closed_loop_error": err}, None)
    return err


def catalog(robot: CartPendulum, executor: Executor | None = None, *, options: TransitionOptions | None = None,
            pairs: Sequence[tuple[str, str]] | None = None, verify: bool = True, closed_loop: bool = True,
            hold_time: float = 1.0, progress: bool = True,
            cache: str | os.PathLike | bool | None = None) -> TransitionTable:
    """Design every transition and fill in its closed-loop end error.

    Parameters
    ----------
    robot : CartPendulum
        Model (designs and closed loop).
    executor : concurrent.futures.Executor, optional
        Where designs and simulations run; default a process pool with one worker per core.
    options : TransitionOptions, optional
        Scan and solver settings.
    pairs : sequence of (str, str), optional
        Transitions to design; default all.
    verify : bool, optional
        Forward-integration check of each design (default True).
    closed_loop : bool, optional
        Simulate each converged design under feedback (default True).
    hold_time : float, optional
        Hold at the goal in the closed-loop run [s].
    progress : bool, optional
        tqdm progress bars.
    cache : path-like, bool or None, optional
        Design cache (:func:`~tripend_pin.design.cache.cache_dir`; False: none): designs and
        closed-loop errors computed before are read instead of computed.

    Returns
    -------
    TransitionTable
        With ``closed_loop_error`` per converged row (inf when a run failed).

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, bad pairs or options.
    """
    check_robot(robot)
    t0 = time.perf_counter()
    own = executor is None
    pool = ProcessPoolExecutor(max_workers=os.cpu_count() or 1) if executor is None else executor
    try:
        table = transitions(robot, pool, options=options, pairs=pairs, verify=verify, progress=progress, cache=cache)
        if closed_loop:
            folder = cache_dir(cache)
            rows = list(table.rows)
            index = {r.name: i for i, r in enumerate(rows)}
            todo = {}
            for name, m in table.maneuvers.items():
                entry = read_entry(folder, _closed_loop_key(m, hold_time))
                if entry is None:
                    todo[name] = m
                else:
                    err = entry.get("closed_loop_error")
                    rows[index[name]] = dataclasses.replace(rows[index[name]],
                                                            closed_loop_error=math.inf if err is None else float(err))
            futures = {pool.submit(_closed_loop_worker, m, hold_time, folder): name for name, m in todo.items()}
            with tqdm(total=len(futures), desc="closed loop", disable=not progress, leave=False) as bar:
                for fut in as_completed(futures):
                    i = index[futures[fut]]
                    rows[i] = dataclasses.replace(rows[i], closed_loop_error=float(fut.result()))
                    bar.update()
            table = TransitionTable(table.n_links, rows, table.maneuvers)
    finally:
        if own:
            pool.shutdown(cancel_futures=True)
    table.wall_time = time.perf_counter() - t0
    return table


def run_tour(robot: CartPendulum, table: TransitionTable | None = None, *, hold_time: float = 0.5,
             rate: float = 1000.0, options: TransitionOptions | None = None) -> SequenceRun:
    """Design (or reuse from ``table``) the tour through every equilibrium and simulate it under feedback.

    Parameters
    ----------
    robot : CartPendulum
        Model and plant.
    table : TransitionTable, optional
        Designed transitions to reuse.
    hold_time : float, optional
        Hold at each equilibrium [s] (default 0.5).
    rate : float, optional
        Control rate [Hz] (default 1000).
    options : TransitionOptions, optional
        Settings of transitions designed here.

    Returns
    -------
    SequenceRun
        The closed loop (force input) of :func:`~tripend_pin.design.transition_table.tour`.

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum.
    ParameterError
        ``hold_time`` not > 0.
    DesignError
        A transition of the tour could not be designed.
    """
    check_robot(robot)
    seq = tour(robot, table, hold_time=hold_time, options=options)
    return run_sequence(robot, seq, rate=rate, input="force")
