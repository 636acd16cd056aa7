"""The stabilised controller out to a rig's real-time target: Simulink tables, CSV, C.

:func:`export` writes a designed sequence (or one manoeuvre) and the controller of
:func:`tripend_pin.closed_loop.stabilize` as

* ``mat``: one ``.mat`` for Simulink lookup tables (time grid at the control rate,
  phase index, reference states, feedforward acceleration and force, gain rows,
  limits, state order and units), readable by scipy and MATLAB;
* ``csv``: the same tables, one file each;
* ``c``: a C99 header and a dependency-free source with
  ``int tripend_control(double t, const double x[], double *force, double *acceleration);``
  that computes the Python controller's step (:mod:`tripend_pin.export.tables`) to
  round-off.

Each folder holds a manifest with the format version, the robot's parameters and
the design settings.  See docs/rig.md, "To the real-time target and back".

Examples
--------
>>> from tripend_pin import trajio
>>> from tripend_pin.export import export
>>> seq = trajio.load("trajectories/sequence.npz")     # doctest: +SKIP
>>> export(seq, "c", "rig-controller")                 # doctest: +SKIP
"""

from __future__ import annotations

import os
from pathlib import Path

from ..closed_loop import SwitchedController
from ..design.maneuver import Maneuver
from ..design.sequence import ManeuverSequence
from ..errors import ArgumentError, ExportError
from .c_source import HEADER_NAME, SOURCE_NAME, c_files
from .chain import ChainConstants, chain_constants
from .tables import (
    EXPORT_FORMAT,
    EXPORT_FORMAT_VERSION,
    ControllerEntry,
    ControllerExport,
    PhaseEntry,
    SampledTables,
    controller_export,
    state_names,
    state_units,
)
from .writers import FORMATS, MANIFEST, MAT_NAME, csv_files, mat_contents, write_export

__all__ = ["export", "load_design", "controller_export", "ControllerExport", "ControllerEntry", "PhaseEntry",
           "SampledTables",
           "ChainConstants", "chain_constants", "write_export", "mat_contents", "csv_files", "c_files", "FORMATS",
           "MANIFEST", "MAT_NAME", "HEADER_NAME", "SOURCE_NAME", "EXPORT_FORMAT", "EXPORT_FORMAT_VERSION",
           "state_names", "state_units"]


def export(source: ManeuverSequence | Maneuver | str | os.PathLike, fmt: str, out_dir: str | os.PathLike, *,
           controller: SwitchedController | None = None, rate: float = 1000.0) -> list[Path]:
    """Export a designed sequence and its stabilising controller for a real-time target.

    Parameters
    ----------
    source : ManeuverSequence, Maneuver or path-like
        The design, or a trajectory file (:func:`tripend_pin.trajio.load`) holding one.
    fmt : {"mat", "csv", "c"}
        The format (module docstring).
    out_dir : path-like
        Target folder: new, empty, or holding a previous export only; written atomically.
    controller : SwitchedController, optional
        Default :func:`tripend_pin.closed_loop.stabilize` of ``source``.
    rate : float, optional
        Control rate of the tables [Hz] (default 1 kHz); the C step takes any time.

    Returns
    -------
    list of Path
        The files written (the manifest last).

    Raises
    ------
    ArgumentError
        An unknown ``fmt``, or ``source`` is not a design (or a file of one).
    ExportError
        A controller or robot the export cannot represent, or an output folder
        holding other files.
    TrajectoryFileError
        ``source`` names a corrupted or foreign file.
    ControlError
        No stabilising controller could be built.
    """
    if fmt not in FORMATS:
        raise ArgumentError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if isinstance(source, (str, os.PathLike)):
        source = load_design(source)
    exp = controller_export(source, controller, rate=rate)
    return write_export(exp, fmt, out_dir)


def load_design(path: str | os.PathLike) -> ManeuverSequence:
    """The design in a trajectory file, as a sequence (a single manoeuvre: a one-phase sequence).

    Parameters
    ----------
    path : path-like
        A file written by :func:`tripend_pin.trajio.save`.

    Returns
    -------
    ManeuverSequence

    Raises
    ------
    ExportError
        The file holds a simulation record: there is no controller to build from it.
    TrajectoryFileError
        A missing, corrupted or foreign file.
    """
    from .. import trajio

    obj = trajio.load(path)
    if isinstance(obj, Maneuver):
        return ManeuverSequence([obj], names=[obj.name])
    if not isinstance(obj, ManeuverSequence):
        raise ExportError(f"{path}: holds a {type(obj).__name__}, not a designed manoeuvre or sequence; "
                          "there is no controller to build from it")
    return obj
