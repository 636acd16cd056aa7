"""Disk cache of designs: a search's second run is a lookup.

Each entry is keyed by the robot's URDF hash, the manoeuvre kind, the grid point
(duration, guess, directions, rate, orbit) and the solver settings, hashed with
:data:`CACHE_VERSION` and the package version.  An entry is a JSON summary of the
candidate plus, for converged designs, the manoeuvre in the package's trajectory
format (:func:`tripend_pin.trajio.save`).  Files are written to a temporary file and
renamed, so a crash never leaves a half-written entry; an unreadable or corrupt
entry is ignored (and rewritten by the next design).

Location: the ``cache`` argument of :func:`cache_dir` (a path), else the
``TRIPEND_CACHE`` environment variable, else ``$XDG_CACHE_HOME/tripend-pin``
(``~/.cache/tripend-pin``).  ``cache=False`` switches caching off.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from ..._io import atomic_write_text, json_dumps
from ...errors import ArgumentError, TrajectoryFileError
from ...model import CartPendulum, check_robot
from ..results.maneuver import Maneuver

__all__ = ["CACHE_VERSION", "cache_dir", "cache_key", "read_entry", "write_entry", "read_design"]


#: Bumped whenever what an entry means changes (solver settings, ranking fields).
CACHE_VERSION = 2  # 2: "verified" recorded (designs beyond a limit are not integrated)


def cache_dir(cache: str | os.PathLike | bool | None = None) -> Path | None:
    """Where design entries are kept, or None when caching is off.

    Parameters
    ----------
    cache : path-like, bool or None
        A folder; ``None`` or ``True``: ``$TRIPEND_CACHE``, else
        ``$XDG_CACHE_HOME/tripend-pin`` (default ``~/.cache/tripend-pin``);
        ``False``: no cache.

    Returns
    -------
    Path or None
        The folder (not created here), or None.

    Raises
    ------
    ArgumentError
        ``cache`` is neither a path, a bool nor None.
    """
    if cache is False:
        return None
    if cache is None or cache is True:
        env = os.environ.get("TRIPEND_CACHE")
        if env:
            return Path(env)
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        return Path(base) / "tripend-pin"
    if isinstance(cache, (str, os.PathLike)):
        return Path(cache)
    raise ArgumentError(f"cache must be a folder, True, False or None, got {type(cache).__name__}")


def cache_key(robot: CartPendulum, kind: str, task: dict[str, Any]) -> str:
    """Hex digest naming the entry of one grid point.

    Parameters
    ----------
    robot : CartPendulum
        The robot (its URDF hash enters the key).
    kind : str
        Manoeuvre kind.
    task : dict
        JSON-compatible description of the grid point and settings.

    Returns
    -------
    str
        SHA-256 hex digest.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    from ... import __version__

    check_robot(robot)
    text = json_dumps({"v": CACHE_VERSION, "package": __version__, "urdf": robot.urdf_hash, "kind": kind,
                       "task": task})
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def read_entry(folder: Path | None, key: str) -> dict[str, Any] | None:
    """The JSON summary of an entry, or None when absent, unreadable or not of this version.

    Parameters
    ----------
    folder : Path or None
        Cache folder (None: caching off).
    key : str
        From :func:`cache_key`.

    Returns
    -------
    dict or None
        The stored summary.
    """
    if folder is None:
        return None
    path = folder / f"{key}.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("cache_version") != CACHE_VERSION or data.get("key") != key:
        return None
    return data


def write_entry(folder: Path | None, key: str, summary: dict[str, Any], maneuver: Maneuver | None) -> None:
    """Store an entry atomically: the design first, then the summary that points to it.

    Parameters
    ----------
    folder : Path or None
        Cache folder (None: nothing written).
    key : str
        From :func:`cache_key`.
    summary : dict
        JSON-compatible candidate summary.
    maneuver : Maneuver or None
        The converged design, if any.

    Returns
    -------
    None
    """
    if folder is None:
        return
    from ...trajio import save

    folder.mkdir(parents=True, exist_ok=True)
    if maneuver is not None:
        save(maneuver, folder / f"{key}.npz")
    atomic_write_text(folder / f"{key}.json",
                      json_dumps({**summary, "cache_version": CACHE_VERSION, "key": key,
                                  "has_design": maneuver is not None}, nonfinite_as_null=True))


def read_design(folder: Path | None, key: str, robot: CartPendulum) -> Maneuver | None:
    """The stored design of an entry, or None when absent or corrupt.

    Parameters
    ----------
    folder : Path or None
        Cache folder (None: caching off).
    key : str
        From :func:`cache_key`.
    robot : CartPendulum
        The robot the design must belong to.

    Returns
    -------
    Maneuver or None
        The design (on ``robot``).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    if folder is None:
        return None
    from ...trajio import load

    try:
        m = load(folder / f"{key}.npz", robot)
    except TrajectoryFileError:
        return None
    return m if isinstance(m, Maneuver) else None
