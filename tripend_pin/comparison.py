"""A recorded closed-loop run against its design: alignment in time, tracking errors per phase.

:func:`compare_run` takes the samples of a run (times, states in the package's
order and convention, the cart force when it was logged) and the designed
sequence, aligns them (a given start time, or the start found from the first
phase's motion by :func:`align_start`) and reports per phase the tracking error
(RMS and largest, angles and cart), the force used against the design's, and the
end error.  The errors are those of :func:`tripend_pin.closed_loop.run_sequence`'s
summaries: the wrapped state error ``x - x*`` with respect to the sequence's
reference, so a simulated run compared with its own design reports the numbers
the simulation reported.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._validate import as_array, as_scalar
from .design.sequence import ManeuverSequence
from .errors import ArgumentError, ShapeError, TrajectoryFileError
from .model import CartPendulum, check_robot
from .state import wrap_angle_error

__all__ = ["PhaseComparison", "RunComparison", "RunRecord", "compare_run", "align_start", "read_run",
           "JUNCTION_TOL"]

#: Slack of the phase windows [s]: a sample at a junction belongs to both phases (as in the simulation's summaries).
JUNCTION_TOL = 1e-12


@dataclass(frozen=True)
class PhaseComparison:
    """Tracking figures of one phase of a recorded run (SI units, wrapped angle errors).

    Attributes
    ----------
    name : str
        Phase name.
    start, end : float
        Design time span of the phase [s].
    samples : int
        Number of run samples in the phase.
    angle_rms, angle_max : float
        RMS and largest absolute link-angle error over the phase's samples and links [rad].
    cart_rms, cart_max : float
        RMS and largest absolute cart-position error [m].
    max_tracking_error : float
        Largest absolute component of the wrapped state error (cart, angles and rates
        together), as :class:`tripend_pin.closed_loop.PhaseSummary`.
    end_error : float
        That error at the phase's last sample.
    force_rms, force_peak : float
        RMS and largest absolute measured cart force [N] (NaN when not logged).
    design_force_rms, design_force_peak : float
        The same of the design's feedforward force at the run's samples [N].
    """

    name: str
    start: float
    end: float
    samples: int
    angle_rms: float
    angle_max: float
    cart_rms: float
    cart_max: float
    max_tracking_error: float
    end_error: float
    force_rms: float
    force_peak: float
    design_force_rms: float
    design_force_peak: float

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dictionary.

        Returns
        -------
        dict
        """
        return dict(self.__dict__)


@dataclass
class RunComparison:
    """A recorded run aligned with its design (:func:`compare_run`).

    Attributes
    ----------
    sequence : ManeuverSequence
        The design.
    start : float
        Run time at which the design starts [s].
    aligned_by : {"given", "motion"}
        How ``start`` was obtained.
    t : ndarray, shape (N,)
        Design time of the run's samples inside the design [s].
    x : ndarray, shape (N, nx)
        Measured states at ``t``.
    force : ndarray, shape (N,)
        Measured cart force [N] (NaN where not logged).
    reference : ndarray, shape (N, nx)
        Designed states at ``t``.
    design_force : ndarray, shape (N,)
        Designed feedforward force at ``t`` [N].
    error : ndarray, shape (N, nx)
        Wrapped state error ``x - reference``.
    phases : list of PhaseComparison
        One per phase the run reached.
    """

    sequence: ManeuverSequence
    start: float
    aligned_by: str
    t: np.ndarray
    x: np.ndarray
    force: np.ndarray
    reference: np.ndarray
    design_force: np.ndarray
    error: np.ndarray
    phases: list[PhaseComparison]

    @property
    def end_error(self) -> float:
        """End error of the last phase the run reached."""
        return self.phases[-1].end_error

    def summary_table(self) -> str:
        """Plain-text table of the phases (angles in rad, cart in m, forces in N)."""
        head = (f"{'phase':<14}{'rms ang':>10}{'max ang':>10}{'rms cart':>10}{'max cart':>10}"
                f"{'end err':>10}{'rms F':>9}{'rms F*':>9}{'max|F|':>9}{'max|F*|':>9}")
        rows = [head, "-" * len(head)]
        for p in self.phases:
            rows.append(f"{p.name:<14}{p.angle_rms:10.2e}{p.angle_max:10.2e}{p.cart_rms:10.2e}{p.cart_max:10.2e}"
                        f"{p.end_error:10.2e}{p.force_rms:9.2f}{p.design_force_rms:9.2f}{p.force_peak:9.2f}"
                        f"{p.design_force_peak:9.2f}")
        return "\n".join(rows)

    def as_dict(self) -> dict[str, Any]:
        """Start, alignment and per-phase figures as a JSON-compatible dictionary.

        Returns
        -------
        dict
        """
        return {"start": self.start, "aligned_by": self.aligned_by, "samples": int(self.t.size),
                "end_error": self.end_error, "phases": [p.as_dict() for p in self.phases]}


def _rms(v: np.ndarray) -> float:
    v = v[np.isfinite(v)]
    return float(np.sqrt(np.mean(v * v))) if v.size else float("nan")


def _peak(v: np.ndarray) -> float:
    v = v[np.isfinite(v)]
    return float(np.max(np.abs(v))) if v.size else float("nan")


def align_start(sequence: ManeuverSequence, t: Any, x: Any) -> float:
    """The run time at which ``sequence`` starts, found from the first phase's motion.

    Over the run's uniform sample grid, the start ``t_j`` minimising the squared
    difference of the states (cart, link angles and their rates, each scaled by its
    spread over the first phase) between the run and the first phase of the design.
    On a run that follows its design closely this is the true start; disturbances
    that make the run differ from the design move it by a sample or two (a
    simulated run with process noise of 0.1 N: within 2 ms).

    Parameters
    ----------
    sequence : ManeuverSequence
        The design.
    t : array_like, shape (N,)
        Run times [s], increasing and (nearly) uniform.
    x : array_like, shape (N, nx)
        Run states.

    Returns
    -------
    float
        One of the run's times.

    Raises
    ------
    ArgumentError
        The run is shorter than the first phase, or its sampling is not uniform.
    """
    from scipy.signal import correlate

    t = np.asarray(t, float)
    x = np.asarray(x, float)
    dt = float(np.median(np.diff(t)))
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-9):
        raise ArgumentError("aligning a run from its motion needs uniformly sampled times; give the start instead")
    first = sequence.phases[0]
    m = int(np.floor(first.maneuver.duration / dt + 1e-9)) + 1
    if t.size < m:
        raise ArgumentError(f"the run ({t.size} samples) is shorter than the first phase "
                            f"{first.name!r} ({m} samples); give the start instead")
    nx = sequence.robot.nx
    ref = sequence.states(np.arange(m) * dt)
    scale = np.std(ref, axis=0)
    scale[scale < 1e-9 * max(1.0, float(scale.max()))] = np.inf  # a channel that does not move does not align
    cost = np.zeros(t.size - m + 1)
    for c in range(nx):
        if not np.isfinite(scale[c]):
            continue
        a, b = x[:, c] / scale[c], ref[:, c] / scale[c]
        window = np.convolve(a * a, np.ones(m), mode="valid")
        cost += window - 2.0 * correlate(a, b, mode="valid", method="auto") + float(b @ b)
    return float(t[int(np.argmin(cost))])


def compare_run(sequence: ManeuverSequence, t: Any, x: Any, force: Any = None, *,
                start: float | None = None) -> RunComparison:
    """Compare a recorded closed-loop run with its design, phase by phase.

    Parameters
    ----------
    sequence : ManeuverSequence
        The design the run followed.
    t : array_like, shape (N,)
        Run times [s], non-decreasing.
    x : array_like, shape (N, nx)
        Run states in the package's order and convention (absolute angles from the
        upward vertical, counter-clockwise; a rig's own layout is mapped by the
        record readers of :mod:`tripend_pin.identification`).
    force : array_like, shape (N,), optional
        Measured cart force [N] (NaN where not logged).
    start : float, optional
        Run time at which the design starts [s]; default: found by :func:`align_start`.

    Returns
    -------
    RunComparison

    Raises
    ------
    ArgumentError
        ``sequence`` is not a ManeuverSequence, or no run sample falls inside the design.
    ShapeError, NonFiniteError
        ``t``, ``x`` or ``force`` of the wrong shape, or NaN/inf in ``t`` or ``x``.
    """
    if not isinstance(sequence, ManeuverSequence):
        raise ArgumentError(f"sequence must be a ManeuverSequence, got {type(sequence).__name__}")
    nx, n = sequence.robot.nx, sequence.robot.n_links
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ShapeError(f"t must have shape (N,), got {t.shape}")
    t = as_array("t", t, t.shape)
    x = as_array("x", x, (t.size, nx))
    if np.any(np.diff(t) < 0):
        raise ShapeError("t must be non-decreasing")
    f = np.full(t.size, np.nan) if force is None else np.asarray(force, dtype=float).reshape(-1)
    if f.shape != t.shape:
        raise ShapeError(f"force must have shape ({t.size},), got {f.shape}")
    aligned_by = "given"
    if start is None:
        start, aligned_by = align_start(sequence, t, x), "motion"
    start = as_scalar("start", start)
    td = t - start
    inside = (td >= -JUNCTION_TOL) & (td <= sequence.duration + JUNCTION_TOL)
    if not np.any(inside):
        raise ArgumentError(f"no run sample falls inside the design (run {t[0]:.6g}..{t[-1]:.6g} s, "
                            f"start {start:.6g} s, design {sequence.duration:.6g} s)")
    td, xs, fs = td[inside], x[inside], f[inside]
    ref = sequence.states(td)
    f_des = sequence.forces(td)
    err = wrap_angle_error(xs - ref, n)
    phases = []
    for ph in sequence.phases:
        sel = (td >= ph.start - JUNCTION_TOL) & (td <= ph.end + JUNCTION_TOL)
        if not np.any(sel):
            break
        k_end = int(np.nonzero(sel)[0][-1])
        end_err = wrap_angle_error(xs[k_end] - sequence.state(min(td[k_end], ph.end)), n)
        e = err[sel]
        phases.append(PhaseComparison(
            name=ph.name, start=float(ph.start), end=float(ph.end), samples=int(np.count_nonzero(sel)),
            angle_rms=_rms(e[:, 1:1 + n].ravel()), angle_max=_peak(e[:, 1:1 + n]),
            cart_rms=_rms(e[:, 0]), cart_max=_peak(e[:, 0]), max_tracking_error=float(np.max(np.abs(e))),
            end_error=float(np.max(np.abs(end_err))), force_rms=_rms(fs[sel]), force_peak=_peak(fs[sel]),
            design_force_rms=_rms(f_des[sel]), design_force_peak=_peak(f_des[sel])))
    return RunComparison(sequence=sequence, start=float(start), aligned_by=aligned_by, t=td, x=xs, force=fs,
                         reference=ref, design_force=f_des, error=err, phases=phases)


@dataclass(frozen=True)
class RunRecord:
    """A recorded closed-loop run in the package's convention (:func:`read_run`).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Times [s] (the logger's clock).
    x : ndarray, shape (N, nx)
        States: cart, absolute link angles, their rates (SI).
    force : ndarray, shape (N,)
        Cart force [N] (NaN where not logged).
    rates_measured : bool
        The rates were logged; otherwise they are central differences of the positions.
    source : str
        The file read.
    """

    t: np.ndarray
    x: np.ndarray
    force: np.ndarray
    rates_measured: bool
    source: str


def read_run(path: str | os.PathLike, robot: CartPendulum, fmt: Any = None) -> RunRecord:
    """Read a recorded closed-loop run: a trajectory file of a simulation, or a rig's own file.

    Parameters
    ----------
    path : path-like
        A ``.npz`` written by :func:`tripend_pin.trajio.save` of a simulation record, or
        a rig's CSV / ``.mat`` / ``.npz`` described by ``fmt``.
    robot : CartPendulum
        The design's robot: the record must have its number of links.
    fmt : RecordFormat or path-like, optional
        The rig file's layout (:class:`tripend_pin.records.RecordFormat`, or a TOML /
        JSON file of one); default the project's CSV layout.  Pieces split at gaps are
        joined back in time order; rates the file does not hold are central differences
        of the positions (:func:`numpy.gradient`), so their errors include the
        differentiation noise.

    Returns
    -------
    RunRecord

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, or the record has another number of links than
        ``robot`` (a state order mismatch).
    TrajectoryFileError
        A trajectory file that is not a simulation record, or a corrupted one.
    IdentificationError
        A rig file that does not match its description (named file, piece and column).
    """
    check_robot(robot)
    src = Path(path)
    if src.suffix == ".npz" and fmt is None:
        from . import trajio

        try:
            obj = trajio.load(src)
        except TrajectoryFileError as exc:
            if "not a tripend-pin trajectory file" not in str(exc):
                raise
        else:
            if not isinstance(obj, trajio.SimulationRecord):
                raise TrajectoryFileError(f"{src}: holds a {type(obj).__name__}, not a recorded run")
            x = np.asarray(obj.x, float)
            if x.shape[1] != robot.nx:
                raise ArgumentError(f"{src}: the run has states of size {x.shape[1]}, the design's robot "
                                    f"{robot.nx} ({robot.n_links} links)")
            return RunRecord(np.asarray(obj.t, float), x, np.asarray(obj.force, float), True, str(src))
    from .records import RecordFormat, read_record

    if fmt is not None and not isinstance(fmt, RecordFormat):
        fmt = RecordFormat.from_file(fmt)
    record = read_record(src, fmt)
    if record.n_links != robot.n_links:
        raise ArgumentError(f"{src}: the record has {record.n_links} links, the design's robot {robot.n_links}")
    pieces = sorted(record.pieces, key=lambda p: float(p.t[0]))
    t = np.concatenate([p.t for p in pieces])
    q = np.concatenate([p.q for p in pieces])
    measured = all(p.v is not None for p in pieces)
    v = np.concatenate([p.v if p.v is not None else np.gradient(p.q, p.t, axis=0) for p in pieces])
    f = np.concatenate([np.full(p.t.size, np.nan) if p.f is None else p.f for p in pieces])
    return RunRecord(t, np.hstack([q, v]), f, measured, str(src))
