"""The complete manoeuvre sequence under feedback (report section 2.3).

:func:`stabilize` builds one controller per phase of a
:class:`~tripend_pin.design.results.sequence.ManeuverSequence` and switches between them at the
junctions: a TV-LQR per manoeuvre (consecutive cycles of the same periodic orbit share
one periodic controller; a manoeuvre that ends at rest at an equilibrium gets that
equilibrium's algebraic Riccati solution as terminal condition), and the balancing LQR
of its equilibrium for a hold phase (:func:`~tripend_pin.design.transition_table.hold`);
:func:`run_sequence` simulates the result and summarises each phase.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import as_vector
from .control.balance import BalancingLQR
from .control.tvlqr import equilibrium_of, tvlqr
from .design.results.sequence import ManeuverSequence
from .errors import ArgumentError
from .model import CartPendulum, check_robot
from .simulate import SimulationResult, simulate
from .state import wrap_angle_error

__all__ = ["SwitchedController", "stabilize", "run_sequence", "PhaseSummary", "SequenceRun"]


class SwitchedController:
    """Controllers switched by time: ``controllers[i]`` acts on ``[boundaries[i], boundaries[i+1])``.

    Follows the controllers' protocol (``force``, ``acceleration``, ``reference_state(s)``).

    Parameters
    ----------
    controllers : sequence of controllers
    boundaries : array_like, shape (len(controllers) + 1,)
        Increasing switching times [s]; before the first / after the last the
        first / last controller acts.
    names : sequence of str
        One label per controller (e.g. the phase names).

    Raises
    ------
    ShapeError, NonFiniteError
        ``boundaries`` of the wrong length or not finite.
    ArgumentError
        ``boundaries`` not increasing, or not one name per controller.
    """

    def __init__(self, controllers: Sequence[Any], boundaries: Sequence[float], names: Sequence[str]) -> None:
        self.controllers = list(controllers)
        self.boundaries = as_vector("boundaries", boundaries, len(self.controllers) + 1)
        if np.any(np.diff(self.boundaries) <= 0):
            raise ArgumentError(f"boundaries must be increasing, got {self.boundaries}")
        self.names = list(names)
        if len(self.names) != len(self.controllers):
            raise ArgumentError(f"got {len(self.names)} names for {len(self.controllers)} controllers")
        self._inner = [float(b) for b in self.boundaries[1:-1]]  # plain floats: bisect is ~20x cheaper than numpy

    def index(self, t: float) -> int:
        """Index of the controller acting at time ``t``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        int
            ``i`` with ``boundaries[i] <= t < boundaries[i + 1]``, clipped to
            ``[0, len(controllers) - 1]``.
        """
        return bisect.bisect_right(self._inner, t)

    def force(self, t: float, x: Any) -> float:
        """Cart force of the active controller [N].

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like, shape (nx,)
            Measured state.
        """
        return self.controllers[self.index(t)].force(t, x)

    def acceleration(self, t: float, x: Any) -> float:
        """Cart acceleration of the active controller [m/s^2].

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like, shape (nx,)
            Measured state.
        """
        return self.controllers[self.index(t)].acceleration(t, x)

    def reference_state(self, t: float) -> np.ndarray:
        """Reference state of the active controller, shape (nx,).

        Parameters
        ----------
        t : float
            Time [s].
        """
        return self.controllers[self.index(t)].reference_state(t)

    def reference_states(self, ts: Any) -> np.ndarray:
        """Reference states, shape (len(ts), nx).

        Parameters
        ----------
        ts : array_like, shape (N,)
            Times [s] (a scalar gives N = 1); each is served by the controller
            active at that time.
        """
        ts = np.atleast_1d(np.asarray(ts, float))
        idx = np.clip(np.searchsorted(self.boundaries, ts, side="right") - 1, 0, len(self.controllers) - 1)
        out = np.empty((ts.size, self.controllers[0].robot.nx))
        for i, c in enumerate(self.controllers):
            sel = idx == i
            if np.any(sel):
                out[sel] = c.reference_states(ts[sel])
        return out


def _check_sequence(sequence: Any) -> None:
    if not isinstance(sequence, ManeuverSequence):
        raise ArgumentError(f"sequence must be a ManeuverSequence, got {type(sequence).__name__}")


def stabilize(robot: CartPendulum, sequence: ManeuverSequence, Q: Any = None, R: Any = None) -> SwitchedController:
    """One TV-LQR per phase of ``sequence`` (designed on ``robot``), switched at the junctions.

    Transition phases use the finite-horizon Riccati solution with the algebraic
    Riccati solution at their end point as terminal condition (at the equilibrium
    itself when the phase ends at rest at one: ``terminal="equilibrium"``); runs of
    consecutive cycles of one periodic orbit share its periodic Riccati solution; a
    hold phase (``settings["method"] == "hold"``, at rest at an equilibrium) gets the
    :class:`~tripend_pin.control.balance.BalancingLQR` of its equilibrium.

    Parameters
    ----------
    robot : CartPendulum
        Controller model.
    sequence : ManeuverSequence
        The reference; one controller per phase (or per run of cycles).
    Q : array_like, shape (nx, nx) or (nx,), optional
        State weight, as in :func:`tripend_pin.control.tvlqr.tvlqr` (default
        :func:`~tripend_pin.control.tvlqr.default_weights`).
    R : float or array_like, shape (1, 1), optional
        Input weight, as in :func:`tripend_pin.control.tvlqr.tvlqr`.

    Returns
    -------
    SwitchedController
        Switching at the phase starts, ending at ``sequence.duration``; a run of
        cycles is named ``"first..last"``.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum or ``sequence`` not a
        :class:`~tripend_pin.design.sequence.ManeuverSequence`.
    ParameterError, ShapeError, NonFiniteError
        Bad weights ``Q``, ``R`` (see :func:`tripend_pin.control.tvlqr.tvlqr`).
    ControlError
        A Riccati failure.
    """
    check_robot(robot)
    _check_sequence(sequence)
    controllers: list[Any] = []
    bounds, names = [], []
    phases = sequence.phases
    i = 0
    while i < len(phases):
        ph = phases[i]
        j = i + 1
        if ph.maneuver.periodic:
            while (j < len(phases) and phases[j].maneuver.periodic
                   and np.array_equal(phases[j].maneuver.p, ph.maneuver.p)):
                j += 1
        end = ph.maneuver.state(ph.maneuver.duration)
        at_rest = bool(np.max(np.abs(end - equilibrium_of(robot, end))) < 1e-6)
        if ph.maneuver.settings.get("method") == "hold" and at_rest:
            controllers.append(BalancingLQR(robot, Q, R, equilibrium=equilibrium_of(robot, end)))
        else:
            terminal = "equilibrium" if at_rest and not ph.maneuver.periodic else None
            controllers.append(tvlqr(robot, ph.maneuver, Q, R, terminal=terminal, t_start=ph.start))
        bounds.append(ph.start)
        names.append(ph.name if j == i + 1 else f"{ph.name}..{phases[j - 1].name}")
        i = j
    bounds.append(sequence.duration)
    return SwitchedController(controllers, bounds, names)


@dataclass(frozen=True)
class PhaseSummary:
    """Figures of one phase of a closed-loop run (angles in rad, wrapped errors).

    The errors are the largest absolute component of the wrapped state error
    ``x - x*`` (cart, angles and rates together, SI units) with respect to the
    sequence's reference.

    Attributes
    ----------
    name : str
        Phase name.
    start : float
        Start time of the phase [s].
    duration : float
        Duration of the phase's manoeuvre [s].
    peak_acceleration : float
        Largest ``|u|`` over the phase's samples [m/s^2].
    peak_force : float
        Largest cart force ``|F|`` over the phase's samples [N].
    max_tracking_error : float
        Largest tracking error over the phase's samples.
    final_state_error : float
        Tracking error at the phase's last sample.
    """

    name: str
    start: float
    duration: float
    peak_acceleration: float
    peak_force: float
    max_tracking_error: float
    final_state_error: float

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dictionary.

        Returns
        -------
        dict
            Field name to value.
        """
        return dict(self.__dict__)


@dataclass
class SequenceRun:
    """A simulated sequence: the simulation, the controller and per-phase summaries.

    Attributes
    ----------
    sequence : ManeuverSequence
        The reference.
    controller : SwitchedController
        The controller that was simulated.
    result : SimulationResult
        The simulation.
    phases : list of PhaseSummary
        One per phase the run reached (fewer than the sequence's phases when
        the run stopped early).
    """

    sequence: ManeuverSequence
    controller: SwitchedController
    result: SimulationResult
    phases: list[PhaseSummary]

    @property
    def final_error(self) -> float:
        """Largest wrapped state error at the end with respect to the sequence's final reference state.

        The ``final_state_error`` of the last summarised phase: for a run stopped
        early, the error at its last sample.
        """
        return self.phases[-1].final_state_error

    def summary_table(self) -> str:
        """Plain-text table of the phases."""
        head = f"{'phase':<14}{'T [s]':>8}{'max|u|':>10}{'max|F|':>10}{'max err':>11}{'end err':>11}"
        rows = [head, "-" * len(head)]
        for p in self.phases:
            rows.append(f"{p.name:<14}{p.duration:8.3f}{p.peak_acceleration:10.2f}{p.peak_force:10.2f}"
                        f"{p.max_tracking_error:11.2e}{p.final_state_error:11.2e}")
        return "\n".join(rows)


def _summaries(sequence: ManeuverSequence, res: SimulationResult) -> list[PhaseSummary]:
    n = sequence.robot.n_links
    out = []
    for ph in sequence.phases:
        sel = (res.t >= ph.start - 1e-12) & (res.t <= ph.end + 1e-12)
        if not np.any(sel):
            break
        err = wrap_angle_error(res.x[sel] - sequence.states(res.t[sel]), n)
        k_end = int(np.nonzero(sel)[0][-1])
        end_err = wrap_angle_error(res.x[k_end] - sequence.state(min(res.t[k_end], ph.end)), n)
        out.append(PhaseSummary(ph.name, ph.start, ph.maneuver.duration, float(np.max(np.abs(res.u[sel]))),
                                float(np.max(np.abs(res.force[sel]))), float(np.max(np.abs(err))),
                                float(np.max(np.abs(end_err)))))
    return out


def run_sequence(plant: CartPendulum, sequence: ManeuverSequence, controller: SwitchedController | None = None, *,
                 rate: float | None = 1000.0, input: str = "force", limits: bool = True,
                 process_noise: float = 0.0, measurement_noise: float = 0.0, seed: int | None = None,
                 impulses: Sequence[tuple[float, Sequence[float]]] = ()) -> SequenceRun:
    """Simulate ``sequence`` under its switched TV-LQR on ``plant`` from the sequence's start state.

    Parameters
    ----------
    plant : CartPendulum
        Simulated robot (may differ from the robot the sequence was designed for).
    sequence : ManeuverSequence
    controller : SwitchedController, optional
        Default ``stabilize(sequence.robot, sequence)``.
    rate : float or None, optional
        Control rate [Hz]; None: continuous feedback.
    input : {"force", "acceleration"}, optional
        Input path of the plant.
    limits : bool, optional
        Saturate the command and stop at the track end.
    process_noise : float or array_like, shape (nq,), optional
        Std of the generalised-force noise [N, N m].
    measurement_noise : float or array_like, shape (nx,), optional
        Std of the state measurement noise.
    seed : int or None, optional
        Seed of both noises.
    impulses : sequence of (float, array_like (nq,)), optional
        Impulse disturbances (time [s], generalised impulse).

    All simulation settings are as in :func:`tripend_pin.simulate.simulate`; the
    run starts at ``sequence.state(0.0)`` and lasts ``sequence.duration``.

    Returns
    -------
    SequenceRun

    Raises
    ------
    ArgumentError
        ``plant`` is not a CartPendulum, ``sequence`` not a ManeuverSequence, or a
        bad simulation setting (see :func:`tripend_pin.simulate.simulate`).
    ParameterError
        A bad numeric simulation setting (e.g. a negative noise level).
    """
    check_robot(plant, "plant")
    _check_sequence(sequence)
    ctl = stabilize(sequence.robot, sequence) if controller is None else controller
    res = simulate(plant, ctl, sequence.state(0.0), sequence.duration, rate=rate, input=input, limits=limits,
                   process_noise=process_noise, measurement_noise=measurement_noise, seed=seed, impulses=impulses)
    return SequenceRun(sequence, ctl, res, _summaries(sequence, res))
