"""Write an export as files: a Simulink ``.mat``, CSV tables or C, published atomically as a folder.

Every format writes a manifest ``tripend-export.json`` (format, version, the files,
the robot's parameters, the state order and units, the limits, each phase's design
settings and each controller's settings) beside its own files.  The folder is
written under a temporary name beside the target and renamed into place, so a
failed or interrupted export leaves the target as it was.  An existing target is
replaced only when it is empty or holds a previous export and nothing else.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .._io import json_dumps
from ..errors import ArgumentError, ExportError
from .c_source import c_files
from .tables import ControllerExport, SampledTables, state_names

__all__ = ["FORMATS", "MANIFEST", "MAT_NAME", "mat_contents", "csv_files", "write_export"]

#: The export formats.
FORMATS = ("mat", "csv", "c")
#: Name of the manifest every export folder holds.
MANIFEST = "tripend-export.json"
#: Name of the ``.mat`` file of the ``mat`` format.
MAT_NAME = "tripend_controller.mat"


def mat_contents(exp: ControllerExport, tables: SampledTables | None = None) -> dict[str, Any]:
    """The variables of the ``.mat`` file (as :func:`scipy.io.savemat` takes them).

    Column vectors for the time series (Simulink's 1-D lookup tables take the time
    as breakpoints and each column as table data), cell arrays of strings for names.

    Parameters
    ----------
    exp : ControllerExport
    tables : SampledTables, optional
        Default ``exp.sample()``.

    Returns
    -------
    dict
        ``t`` (N, 1), ``phase`` (N, 1), ``controller`` (N, 1), ``x_ref`` (N, nx),
        ``u_ff`` (N, 1), ``f_ff`` (N, 1), ``K`` (N, nx), ``limits`` (struct),
        ``state_order``, ``units``, ``phase_names`` (cells), ``phase_start``,
        ``phase_end`` (n_phases, 1), ``rate``, ``duration``, ``nx``, ``format``,
        ``format_version``, ``package_version``, ``parameters`` (struct) and
        ``metadata`` (the manifest's JSON text).
    """
    tb = exp.sample() if tables is None else tables
    n = exp.robot.n_links
    meta = exp.metadata
    col = np.atleast_2d
    params = {k: (np.asarray(v, float) if isinstance(v, (list, tuple)) else v)
              for k, v in meta["robot"]["parameters"].items()}
    return {
        "t": col(tb.t).T, "phase": col(tb.phase.astype(float)).T, "controller": col(tb.controller.astype(float)).T,
        "x_ref": tb.x_ref, "u_ff": col(tb.u_ff).T, "f_ff": col(tb.f_ff).T, "K": tb.gain,
        "limits": exp.limits,
        "state_order": np.array(state_names(n), dtype=object),
        "units": np.array(meta["units"], dtype=object),
        "phase_names": np.array([p.name for p in exp.phases], dtype=object),
        "phase_start": col([p.start for p in exp.phases]).T, "phase_end": col([p.end for p in exp.phases]).T,
        "rate": exp.rate, "duration": exp.duration, "nx": float(exp.nx),
        "format": meta["format"], "format_version": float(meta["version"]), "package_version": meta["package_version"],
        "parameters": params, "metadata": json_dumps(meta),
    }


def _csv(header: list[str], rows: Any) -> bytes:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in r])
    return buf.getvalue().encode("utf-8")


def csv_files(exp: ControllerExport, tables: SampledTables | None = None) -> dict[str, bytes]:
    """The CSV tables, by file name (numbers written with the shortest exact decimal form).

    Parameters
    ----------
    exp : ControllerExport
    tables : SampledTables, optional
        Default ``exp.sample()``.

    Returns
    -------
    dict
        ``reference.csv`` (t, phase, the state), ``feedforward.csv`` (t, phase,
        u_ff, f_ff), ``gains.csv`` (t, phase, one column per state component),
        ``phases.csv`` (index, name, start, end, controller, kind) and ``limits.csv``
        (name, value, unit).
    """
    tb = exp.sample() if tables is None else tables
    names = state_names(exp.robot.n_links)
    tp = [[float(t), int(p)] for t, p in zip(tb.t, tb.phase)]
    lim = exp.limits
    units = {"u_max": "m/s^2", "f_max": "N", "x_max": "m", "v_max": "m/s"}
    return {
        "reference.csv": _csv(["t", "phase", *names], (a + list(x) for a, x in zip(tp, tb.x_ref))),
        "feedforward.csv": _csv(["t", "phase", "u_ff", "f_ff"],
                                (a + [float(u), float(f)] for a, u, f in zip(tp, tb.u_ff, tb.f_ff))),
        "gains.csv": _csv(["t", "phase", *[f"K_{n}" for n in names]], (a + list(k) for a, k in zip(tp, tb.gain))),
        "phases.csv": _csv(["index", "name", "start", "end", "controller", "kind"],
                           ([i, p.name, p.start, p.end, p.controller, exp.controllers[p.controller].kind]
                            for i, p in enumerate(exp.phases))),
        "limits.csv": _csv(["name", "value", "unit"], ([k, float(v), units[k]] for k, v in lim.items())),
    }


def _mat_bytes(exp: ControllerExport) -> bytes:
    import scipy.io

    buf = io.BytesIO()
    scipy.io.savemat(buf, mat_contents(exp), do_compression=True, oned_as="column")
    return buf.getvalue()


def _contents(exp: ControllerExport, fmt: str) -> dict[str, bytes]:
    if fmt == "mat":
        return {MAT_NAME: _mat_bytes(exp)}
    if fmt == "csv":
        return csv_files(exp)
    return {name: text.encode("utf-8") for name, text in c_files(exp).items()}


def _previous_export(folder: Path) -> bool:
    """Whether ``folder`` holds an export of this package and nothing else."""
    manifest = folder / MANIFEST
    try:
        listed = set(json.loads(manifest.read_text(encoding="utf-8"))["files"])
    except (OSError, ValueError, KeyError, TypeError):
        return False
    return all(p.name in listed or p.name == MANIFEST for p in folder.iterdir())


def _check_target(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ExportError(f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not _previous_export(out):
        raise ExportError(f"{out} exists and holds other files than a previous export; "
                          "name a new or empty folder")


def _publish(files: dict[str, bytes], out: Path) -> None:
    """Write ``files`` into a temporary folder beside ``out``, then rename it to ``out``."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    old: Path | None = None
    try:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
            os.replace(out, old / out.name)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and (old / out.name).exists() and not out.exists():
            os.replace(old / out.name, out)  # put the previous export back
        raise
    finally:
        if old is not None:
            with contextlib.suppress(OSError):
                shutil.rmtree(old)


def write_export(exp: ControllerExport, fmt: str, out_dir: str | os.PathLike) -> list[Path]:
    """Write ``exp`` in format ``fmt`` into the folder ``out_dir`` (atomically).

    Parameters
    ----------
    exp : ControllerExport
    fmt : {"mat", "csv", "c"}
        ``mat``: one ``.mat`` for Simulink lookup tables; ``csv``: the same tables,
        one file each; ``c``: a C99 header and source (:mod:`tripend_pin.export.c_source`).
    out_dir : path-like
        Target folder: new, empty, or holding a previous export only.

    Returns
    -------
    list of Path
        The files written, the manifest last.

    Raises
    ------
    ArgumentError
        An unknown ``fmt``.
    ExportError
        ``out_dir`` is a file, or a folder holding other files.
    """
    if fmt not in FORMATS:
        raise ArgumentError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    out = Path(out_dir)
    _check_target(out)
    files = _contents(exp, fmt)
    manifest = dict(exp.metadata, export_format=fmt, files=sorted(files))
    files[MANIFEST] = json_dumps(manifest, indent=1).encode("utf-8")
    _publish(files, out)
    return [out / name for name in files]
