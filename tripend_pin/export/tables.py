"""What an export holds: the switched controller as tables, and the step every format reproduces.

:func:`controller_export` takes a designed sequence (or one manoeuvre), builds (or
takes) the controller of :func:`tripend_pin.closed_loop.stabilize` and returns a
:class:`ControllerExport`: one :class:`ControllerEntry` per controller (the cubic
schedule of a TV-LQR, or the equilibrium and gain of a balancing LQR), one
:class:`PhaseEntry` per phase, the closed-form constants of the robot and the
metadata every file carries.  :meth:`ControllerExport.step` is the step the
generated C code computes, written with the Python controller; :meth:`ControllerExport.sample`
gives the tables at the control rate that Simulink's lookup tables read.

The step, for controller time ``t`` and measured state ``x`` (report order, absolute angles):

1. the active controller: the last one whose start is ``<= t`` (the first before the start);
2. its feedback law ``u = u*(t) - K(t) wrap(x - x*(t))`` (angle errors wrapped to (-pi, pi]);
3. the cart force ``F`` that gives the acceleration ``u`` on the controller's model
   (partial feedback linearisation, report eq. 2.4);
4. saturation, as :func:`tripend_pin.simulate.simulate` applies it with ``limits=True``:
   ``F`` to ``+-f_max`` for a force-driven cart, ``u`` to ``+-u_max`` for an
   acceleration-driven one (the robot's parameters);
5. the active phase index (0-based; ``-1`` for ``t`` after the end, where the last
   controller goes on acting).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validate import positive
from ..closed_loop import SwitchedController, stabilize
from ..control.balance import BalancingLQR
from ..control.schedule import GainSchedule
from ..control.tvlqr import TVLQR
from ..design.maneuver import Maneuver
from ..design.sequence import ManeuverSequence
from ..errors import ArgumentError, ExportError
from ..model import CartPendulum, check_robot
from .chain import ChainConstants, chain_constants

__all__ = ["EXPORT_FORMAT", "EXPORT_FORMAT_VERSION", "ControllerEntry", "PhaseEntry", "ControllerExport",
           "SampledTables", "controller_export", "state_names", "state_units"]

EXPORT_FORMAT = "tripend-pin controller export"
#: Version of the exported layout (tables, C API); every format carries it.
EXPORT_FORMAT_VERSION = 1


def state_names(n_links: int) -> list[str]:
    """Names of the state components in the package's order, e.g. ``["x_c", "theta_1", .., "x_c_dot", ..]``.

    Parameters
    ----------
    n_links : int
        Number of links.

    Returns
    -------
    list of str
        ``2 (n_links + 1)`` names.
    """
    q = ["x_c"] + [f"theta_{i + 1}" for i in range(n_links)]
    return q + [f"{name}_dot" for name in q]


def state_units(n_links: int) -> list[str]:
    """SI units of the state components, in the order of :func:`state_names`.

    Parameters
    ----------
    n_links : int
        Number of links.

    Returns
    -------
    list of str
        ``["m", "rad", .., "m/s", "rad/s", ..]``.
    """
    return ["m"] + ["rad"] * n_links + ["m/s"] + ["rad/s"] * n_links


@dataclass(frozen=True)
class ControllerEntry:
    """One controller of the switched controller.

    Attributes
    ----------
    name : str
        The phase name (``"first..last"`` for cycles sharing one periodic controller).
    kind : {"tvlqr", "lqr"}
        A time-varying LQR along a manoeuvre, or the balancing LQR of a hold.
    start, end : float
        Controller time at which it takes over / hands over [s].
    schedule : GainSchedule or None
        ``kind == "tvlqr"``: its table and time rule.
    equilibrium : ndarray, shape (nx,), or None
        ``kind == "lqr"``: the reference state.
    gain : ndarray, shape (nx,), or None
        ``kind == "lqr"``: the constant gain row ``K``.
    """

    name: str
    kind: str
    start: float
    end: float
    schedule: GainSchedule | None = None
    equilibrium: np.ndarray | None = None
    gain: np.ndarray | None = None


@dataclass(frozen=True)
class PhaseEntry:
    """One phase of the sequence: name, time span and the index of its controller.

    Attributes
    ----------
    name : str
        Phase name.
    start, end : float
        Time span [s].
    controller : int
        Index of the controller acting on it (into :attr:`ControllerExport.controllers`).
    """

    name: str
    start: float
    end: float
    controller: int


@dataclass(frozen=True)
class SampledTables:
    """The controller sampled at the control instants ``t_k`` (Simulink lookup tables).

    At ``t_k`` the law ``u = u_ff - K wrap(x - x_ref)`` with these rows is the
    Python controller's acceleration, and ``f_ff`` its force at zero error.

    Attributes
    ----------
    t : ndarray, shape (N,)
        ``t_k = k / rate`` (the last one the duration), as the simulator's hold instants [s].
    phase : ndarray, shape (N,)
        Active phase index (int).
    controller : ndarray, shape (N,)
        Active controller index (int).
    x_ref : ndarray, shape (N, nx)
        Reference state (angles unwrapped: the extra turns of the links included).
    u_ff : ndarray, shape (N,)
        Feedforward cart acceleration [m/s^2].
    f_ff : ndarray, shape (N,)
        Feedforward cart force (the force at the reference state) [N].
    gain : ndarray, shape (N, nx)
        Gain rows ``K``.
    """

    t: np.ndarray
    phase: np.ndarray
    controller: np.ndarray
    x_ref: np.ndarray
    u_ff: np.ndarray
    f_ff: np.ndarray
    gain: np.ndarray


@dataclass
class ControllerExport:
    """A switched controller ready to be written as tables or C (build it with :func:`controller_export`).

    Attributes
    ----------
    robot : CartPendulum
        The controller's model.
    sequence : ManeuverSequence
        The reference.
    controller : SwitchedController
        The Python controller the export reproduces.
    controllers : list of ControllerEntry
        One per controller, in switching order.
    phases : list of PhaseEntry
        One per phase of the sequence.
    chain : ChainConstants
        The closed form of the robot that generated code evaluates.
    rate : float
        Control rate [Hz] of the sampled tables.
    metadata : dict
        Format, version, package version, robot parameters, state order and units,
        limits, phases with their design settings, controllers with their settings
        (JSON-compatible).
    """

    robot: CartPendulum
    sequence: ManeuverSequence
    controller: SwitchedController
    controllers: list[ControllerEntry]
    phases: list[PhaseEntry]
    chain: ChainConstants
    rate: float
    metadata: dict[str, Any] = field(repr=False)

    def __post_init__(self) -> None:
        check_robot(self.robot)

    @property
    def nx(self) -> int:
        """State dimension."""
        return self.robot.nx

    @property
    def duration(self) -> float:
        """Duration of the sequence [s]."""
        return float(self.sequence.duration)

    @property
    def limits(self) -> dict[str, float]:
        """``u_max`` [m/s^2], ``f_max`` [N] (applied by the step) and ``x_max`` [m], ``v_max`` [m/s] (reported)."""
        p = self.robot.parameters
        return {"u_max": float(p.u_max), "f_max": float(p.f_max), "x_max": float(p.x_max), "v_max": float(p.v_max)}

    def phase_index(self, t: float) -> int:
        """Active phase index at controller time ``t`` (0-based, -1 after the end).

        Parameters
        ----------
        t : float
            Controller time [s].

        Returns
        -------
        int
        """
        if t > self.duration:
            return -1
        return bisect.bisect_right([p.start for p in self.phases[1:]], t)

    def step(self, t: float, x: Any) -> tuple[int, float, float]:
        """The step every export reproduces (module docstring), evaluated by the Python controller.

        Parameters
        ----------
        t : float
            Controller time [s].
        x : array_like, shape (nx,)
            Measured state (report order, absolute angles).

        Returns
        -------
        phase : int
            Active phase index (-1 after the end).
        force : float
            Saturated cart force [N].
        acceleration : float
            Saturated cart acceleration [m/s^2].
        """
        lim = self.limits
        u = self.controller.acceleration(t, x)
        f = self.controller.force(t, x)
        u = math.copysign(lim["u_max"], u) if abs(u) > lim["u_max"] else u
        f = math.copysign(lim["f_max"], f) if abs(f) > lim["f_max"] else f
        return self.phase_index(t), f, u

    def sample(self) -> SampledTables:
        """The controller sampled at the control rate (:class:`SampledTables`).

        Returns
        -------
        SampledTables
        """
        T, h = self.duration, 1.0 / self.rate
        n = int(math.ceil(T / h - 1e-9))
        t = np.array([k * h for k in range(n)] + [T])
        ctl = np.array([self.controller.index(s) for s in t.tolist()])
        nx = self.nx
        x_ref, u_ff, gain = np.empty((t.size, nx)), np.empty(t.size), np.empty((t.size, nx))
        for i, c in enumerate(self.controller.controllers):
            sel = np.nonzero(ctl == i)[0]
            if sel.size == 0:
                continue
            x_ref[sel] = c.reference_states(t[sel])
            if isinstance(c, TVLQR):
                u_ff[sel] = [c.reference_control(s) for s in t[sel].tolist()]
                gain[sel] = np.array([c.gain(s)[0] for s in t[sel].tolist()])
            else:
                u_ff[sel] = 0.0
                gain[sel] = c.K[0]
        k = self.robot.kernels()
        f_ff = k.cart_forces(x_ref, u_ff)
        phase = np.array([self.phase_index(s) for s in t.tolist()])  # the end instant: the last phase
        return SampledTables(t=t, phase=phase, controller=ctl, x_ref=x_ref, u_ff=u_ff, f_ff=f_ff, gain=gain)


def _entries(controller: SwitchedController) -> list[ControllerEntry]:
    out = []
    b = controller.boundaries
    for i, (name, c) in enumerate(zip(controller.names, controller.controllers)):
        start, end = float(b[i]), float(b[i + 1])
        if isinstance(c, TVLQR):
            out.append(ControllerEntry(name, "tvlqr", start, end, schedule=c.schedule))
        elif isinstance(c, BalancingLQR):
            if c.reference is not None:
                raise ExportError(f"controller {name!r}: a balancing LQR that tracks a reference cannot be exported")
            out.append(ControllerEntry(name, "lqr", start, end, equilibrium=c.equilibrium.copy(), gain=c.K[0].copy()))
        else:
            raise ExportError(f"controller {name!r} is a {type(c).__name__}; export covers the TV-LQR and the "
                              "balancing LQR that closed_loop.stabilize builds")
    return out


def _phases(sequence: ManeuverSequence, controller: SwitchedController) -> list[PhaseEntry]:
    return [PhaseEntry(ph.name, float(ph.start), float(ph.end), controller.index(ph.start)) for ph in sequence.phases]


def _controller_settings(entry: ControllerEntry, c: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"name": entry.name, "kind": entry.kind, "start": entry.start, "end": entry.end,
                           "Q": np.asarray(c.Q).tolist(), "R": np.asarray(c.R).tolist()}
    if isinstance(c, TVLQR):
        out.update(periodic=c.periodic, terminal=c.terminal, riccati_step=float(c.times[1] - c.times[0]),
                   table_step=entry.schedule.table.step if entry.schedule else None)
    return out


def _metadata(robot: CartPendulum, sequence: ManeuverSequence, controller: SwitchedController,
              entries: list[ControllerEntry], phases: list[PhaseEntry], rate: float) -> dict[str, Any]:
    from .. import __version__

    p = robot.parameters
    n = robot.n_links
    return {
        "format": EXPORT_FORMAT, "version": EXPORT_FORMAT_VERSION, "package_version": __version__,
        "robot": {"parameters": p.to_dict(), "urdf_hash": robot.urdf_hash, "n_links": n},
        "state_order": state_names(n), "units": state_units(n),
        "input": {"acceleration": "m/s^2", "force": "N"},
        "law": "u = u_ff - K wrap(x - x_ref), angle errors wrapped to (-pi, pi]; F = cart force giving u",
        "rate": rate, "duration": float(sequence.duration),
        "limits": {"u_max": p.u_max, "f_max": p.f_max, "x_max": p.x_max, "v_max": p.v_max},
        "phases": [{"name": ph.name, "start": ph.start, "end": ph.end, "controller": ph.controller,
                    "maneuver": s.maneuver.name, "design_settings": s.maneuver.settings}
                   for ph, s in zip(phases, sequence.phases)],
        "controllers": [_controller_settings(e, c) for e, c in zip(entries, controller.controllers)],
    }


def controller_export(source: ManeuverSequence | Maneuver, controller: SwitchedController | None = None, *,
                      rate: float = 1000.0) -> ControllerExport:
    """Collect what an export of ``source`` under its stabilising controller holds.

    Parameters
    ----------
    source : ManeuverSequence or Maneuver
        A designed sequence, or one manoeuvre (a one-phase sequence).
    controller : SwitchedController, optional
        Default :func:`tripend_pin.closed_loop.stabilize` of ``source`` on its robot
        (a TV-LQR per phase, the balancing LQR of holds).
    rate : float, optional
        Control rate of the sampled tables [Hz] (default 1 kHz).

    Returns
    -------
    ControllerExport

    Raises
    ------
    ArgumentError
        ``source`` is neither a sequence nor a manoeuvre, or ``controller`` is not a
        :class:`~tripend_pin.closed_loop.SwitchedController` with one controller per
        run of phases of ``source``.
    ParameterError
        ``rate`` not > 0.
    ExportError
        A controller of a kind the export cannot represent, or a robot whose model the
        generated closed form does not reproduce.
    ControlError
        The controller could not be built (a Riccati failure).
    """
    if isinstance(source, Maneuver):
        source = ManeuverSequence([source], names=[source.name])
    if not isinstance(source, ManeuverSequence):
        raise ArgumentError(f"source must be a ManeuverSequence or a Maneuver, got {type(source).__name__}")
    rate = positive("rate", rate)
    robot = source.robot
    chain = chain_constants(robot)
    if controller is None:
        controller = stabilize(robot, source)
    elif not isinstance(controller, SwitchedController):
        raise ArgumentError(f"controller must be a SwitchedController, got {type(controller).__name__}")
    if abs(controller.boundaries[-1] - source.duration) > 1e-9 or controller.controllers[0].robot.nx != robot.nx:
        raise ArgumentError("controller does not belong to this sequence (its end time or state size differs)")
    entries = _entries(controller)
    phases = _phases(source, controller)
    meta = _metadata(robot, source, controller, entries, phases, rate)
    return ControllerExport(robot=robot, sequence=source, controller=controller, controllers=entries, phases=phases,
                            chain=chain, rate=rate, metadata=meta)
