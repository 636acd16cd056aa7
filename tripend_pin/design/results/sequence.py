"""Manoeuvres played one after another: :class:`ManeuverSequence` and its :class:`Phase` entries."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..._validate import as_scalar, as_times
from ...errors import ArgumentError
from .maneuver import Maneuver

__all__ = ["Phase", "ManeuverSequence"]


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
                shift[1:] = 2.0 * np.pi * np.round(diff / (2.0 * np.pi))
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
