"""Atomic file writes and the JSON encoder (private): every file the package writes goes through here.

Data is written to a temporary file in the target folder, given the usual
permissions (``mkstemp`` creates 0600), then renamed over the target, so a
failure never leaves a half-written file.  Every JSON text the package writes
(trajectory metadata, robustness results, the demo's summary) is made by
:func:`json_dumps` from :func:`to_jsonable`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ArgumentError

__all__ = ["atomic_write_bytes", "atomic_write_text", "save_figure", "to_jsonable", "json_dumps"]


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder, then rename.

    Parameters
    ----------
    path : str or path-like
        Target file; its folder is created if missing.
    data : bytes
        The content.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """UTF-8 text version of :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def save_figure(fig: Any, path: str | os.PathLike, dpi: int) -> Path:
    """Render a matplotlib figure to PNG in memory, then write it atomically."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return atomic_write_bytes(path, buf.getvalue())


def to_jsonable(value: Any, *, nonfinite_as_null: bool = False) -> Any:
    """A copy of ``value`` made of JSON types only (dict, list, str, int, float, bool, None).

    Parameters
    ----------
    value : object
        Nested dicts (keys become ``str``), lists and tuples (become lists),
        dataclass instances (become dicts of their fields), path-likes (become
        ``str``), numpy booleans, integers and floats (become Python ones),
        complex numbers (become ``[real, imag]``) and numpy arrays (become nested
        lists, complex entries as ``[real, imag]``).
    nonfinite_as_null : bool
        Write NaN and +-inf as ``None`` (JSON ``null``, e.g. for ``allow_nan=False``);
        by default they are kept (``json`` writes them as ``NaN``, ``Infinity``).

    Raises
    ------
    ArgumentError
        A value of any other type (the message names the type).
    """
    if isinstance(value, (float, np.floating)):
        out = float(value)
        return None if nonfinite_as_null and not math.isfinite(out) else out
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, (complex, np.complexfloating)):
        return [to_jsonable(value.real, nonfinite_as_null=nonfinite_as_null),
                to_jsonable(value.imag, nonfinite_as_null=nonfinite_as_null)]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist(), nonfinite_as_null=nonfinite_as_null)
    if isinstance(value, dict):
        return {str(k): to_jsonable(v, nonfinite_as_null=nonfinite_as_null) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v, nonfinite_as_null=nonfinite_as_null) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name), nonfinite_as_null=nonfinite_as_null)
                for f in dataclasses.fields(value)}
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise ArgumentError(f"cannot store a {type(value).__name__} in a JSON file")


def json_dumps(value: Any, *, indent: int | None = None, nonfinite_as_null: bool = False) -> str:
    """``json.dumps`` of :func:`to_jsonable` (``value``); with ``nonfinite_as_null`` the text is strict JSON."""
    return json.dumps(to_jsonable(value, nonfinite_as_null=nonfinite_as_null), indent=indent,
                      allow_nan=not nonfinite_as_null)
