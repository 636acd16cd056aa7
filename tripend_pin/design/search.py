"""Automated search over durations, initial guesses and turning directions (report's conclusion).

The BVP is sensitive to the duration and the initial guess: :func:`search`
runs a grid of designs in parallel through any :class:`concurrent.futures.Executor`
(a process pool by default; ``dask.distributed.Client.get_executor()`` or a Ray
executor work the same) and ranks the converged, feasible designs by peak cart
acceleration.
"""

from __future__ import annotations

import functools
import itertools
import os
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field

from tqdm.auto import tqdm

from .._validate import as_scalar, positive
from ..errors import ArgumentError, DesignError, TripendError
from ..model import CartPendulum, check_robot

__all__ = ["search", "Candidate", "SearchOutcome", "KINDS"]

KINDS = ("periodic", "swing_up", "swing_down")


@dataclass(frozen=True)
class Candidate:
    """One grid point of a search and what its design gave.

    Attributes
    ----------
    kind : str
        Manoeuvre kind (one of :data:`KINDS`).
    duration : float
        Duration (period) [s].
    guess : float
        Initial guess of all free parameters.
    directions : tuple of float or None
        Turning directions (swing manoeuvres only).
    success : bool
        The BVP converged.
    feasible : bool
        Converged and within all limits.
    p : tuple of float
        Free series parameters of the design (empty when it did not converge).
    peak_acceleration, peak_force, boundary_error : float
        Peak ``|u|`` [m/s^2], peak ``|F|`` [N] and the verification's end-state
        error (NaN unless ``verify``); NaN when the design did not converge.
    message : str
        Limit violations, else the solver message or the error.
    """

    kind: str
    duration: float
    guess: float
    directions: tuple[float, ...] | None
    success: bool
    feasible: bool
    p: tuple[float, ...] = ()
    peak_acceleration: float = float("nan")
    peak_force: float = float("nan")
    boundary_error: float = float("nan")
    message: str = ""


@dataclass(frozen=True)
class SearchOutcome:
    """All grid points (``results``, in grid order) and the feasible ones ranked (``ranked``).

    Attributes
    ----------
    results : list of Candidate
        Every grid point, in grid order (durations x guesses x directions).
    """

    results: list[Candidate] = field(default_factory=list)

    @property
    def ranked(self) -> list[Candidate]:
        """Converged, feasible candidates by increasing peak acceleration."""
        return sorted((c for c in self.results if c.feasible), key=lambda c: c.peak_acceleration)

    @property
    def best(self) -> Candidate | None:
        """The feasible candidate with the smallest peak acceleration, if any."""
        ranked = self.ranked
        return ranked[0] if ranked else None


@functools.lru_cache(maxsize=8)
def _robot(urdf: str) -> CartPendulum:
    """The robot of a URDF text, built once per worker process and shared by its threads."""
    return CartPendulum.from_urdf_text(urdf, "search worker")


def _evaluate(urdf: str, kind: str, duration: float, guess: float, directions: tuple[float, ...] | None,
              verify: bool) -> Candidate:
    """Design one grid point (runs in a worker process)."""
    from .catalog import MANEUVERS

    robot = _robot(urdf)
    try:  # directions is None for the periodic orbit (which takes none)
        m = MANEUVERS[kind].design(robot, duration, directions=directions, guess=guess)
    except DesignError as exc:
        return Candidate(kind, duration, guess, directions, False, False, message=str(exc).splitlines()[0][:200])
    feas = m.feasibility()
    err = m.verify().boundary_error if verify else float("nan")
    return Candidate(kind, duration, guess, directions, True, feas.ok, tuple(float(v) for v in m.p),
                     feas.peak_acceleration, feas.peak_force, err, "; ".join(feas.violations) or m.message)


def search(robot: CartPendulum, kind: str, durations: Sequence[float], guesses: Sequence[float] = (0.01,),
           directions: Sequence[Sequence[float]] | None = None, *, executor: Executor | None = None,
           progress: bool = True, verify: bool = False) -> SearchOutcome:
    """Run a grid of designs and rank the feasible ones by peak cart acceleration.

    Parameters
    ----------
    robot : CartPendulum
        Model the designs are made on (its URDF is sent to the workers).
    kind : {"periodic", "swing_up", "swing_down"}
        Manoeuvre to design.
    durations : sequence of float
        Durations (periods) to try [s].
    guesses : sequence of float, optional
        Initial guesses (all free parameters equal to the value); default ``(0.01,)``.
    directions : sequence of sequences of +-1, optional
        Turning directions per link (swing manoeuvres); default: all 2**n combinations.
    executor : concurrent.futures.Executor, optional
        Where to run the designs; default a process pool with one worker per core.
    progress : bool, optional
        Show a progress bar (tqdm); default True.
    verify : bool, optional
        Also run the forward-simulation check of each converged design; default False.

    Returns
    -------
    SearchOutcome
        ``results`` in grid order (durations x guesses x directions) and ``ranked``.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, an unknown ``kind``, or no durations or guesses.
    ParameterError
        A duration not > 0.
    ShapeError, NonFiniteError
        A duration or guess that is not a finite number.
    """
    check_robot(robot)
    if kind not in KINDS:
        raise ArgumentError(f"kind must be one of {KINDS}, got {kind!r}")
    durations = [positive("durations", d) for d in durations]
    guesses = [as_scalar("guesses", g) for g in guesses]
    if not durations or not guesses:
        raise ArgumentError("durations and guesses must not be empty")
    if kind == "periodic":
        dirs: list[tuple[float, ...] | None] = [None]
    elif directions is None:
        dirs = [tuple(d) for d in itertools.product((-1.0, 1.0), repeat=robot.n_links)]
    else:
        dirs = [tuple(float(v) for v in d) for d in directions]
    tasks = list(itertools.product(durations, guesses, dirs))
    own = executor is None
    pool = ProcessPoolExecutor(max_workers=os.cpu_count() or 1) if executor is None else executor
    results: list[Candidate | None] = [None] * len(tasks)
    try:
        futures = {pool.submit(_evaluate, robot.urdf, kind, T, g, d, verify): i for i, (T, g, d) in enumerate(tasks)}
        with tqdm(total=len(tasks), desc=f"search {kind}", disable=not progress, leave=False) as bar:
            for fut in as_completed(futures):
                try:
                    results[futures[fut]] = fut.result()
                except TripendError as exc:  # e.g. invalid directions: report, keep going
                    T, g, d = tasks[futures[fut]]
                    results[futures[fut]] = Candidate(kind, T, g, d, False, False, message=str(exc))
                bar.update()
    finally:
        if own:
            pool.shutdown(cancel_futures=True)
    return SearchOutcome([r for r in results if r is not None])
