"""Trajectory files: save / load manoeuvres, sequences and simulation records.

A file is a NumPy ``.npz`` archive (no pickles) holding

* ``meta``: UTF-8 JSON with ``format`` (``"tripend-pin trajectory"``), ``version``
  (:data:`FORMAT_VERSION`), ``kind`` (``"maneuver"``, ``"sequence"`` or
  ``"simulation"``), the package version, the robot (parameters, URDF text and its
  SHA-256) and, per phase, the design settings and solver statistics;
* the arrays of each phase (``phase<i>_p``, ``phase<i>_t``, ``phase<i>_y``,
  ``phase<i>_offset``) or of a simulation record (``t``, ``x``, ``u``, ``force``);
* ``checksum``: SHA-256 over ``meta`` and all arrays, so that truncated or edited
  files are rejected.

Writes are atomic: a temporary file in the target folder is renamed over the target.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np

from ._io import atomic_write_bytes, json_dumps
from .design.results.maneuver import Maneuver
from .design.results.sequence import ManeuverSequence
from .design.results.series import CartSeries
from .errors import ArgumentError, TrajectoryFileError, TripendError
from .model import CartPendulum, check_robot

__all__ = ["save", "load", "SimulationRecord", "FORMAT_VERSION", "atomic_write_bytes"]

FORMAT = "tripend-pin trajectory"
FORMAT_VERSION = 1


@dataclass
class SimulationRecord:
    """A saved time series (e.g. a closed-loop simulation) of a robot.

    Attributes
    ----------
    robot : CartPendulum
        The robot the states belong to (e.g. the simulated plant).
    t : ndarray, shape (N,)
        Sample times [s].
    x : ndarray, shape (N, nx)
        States at ``t`` (absolute angles).
    u : ndarray, shape (N,)
        Cart acceleration [m/s^2] (NaN where unknown).
    force : ndarray, shape (N,)
        Cart force [N] (NaN where unknown).
    info : dict
        Settings and results stored with the record (JSON-compatible).

    Raises
    ------
    ArgumentError
        ``robot`` is not a :class:`~tripend_pin.model.CartPendulum`.
    """

    robot: CartPendulum
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    force: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_robot(self.robot)

    @property
    def duration(self) -> float:
        """Time spanned by ``t`` [s] (0 for fewer than two samples); part of the :class:`Trajectory` protocol."""
        t = np.asarray(self.t)
        return float(t[-1] - t[0]) if t.size > 1 else 0.0


#: What a trajectory file holds: one of the three :class:`~tripend_pin.trajectory.Trajectory` classes.
Saveable: TypeAlias = Maneuver | ManeuverSequence | SimulationRecord


def _checksum(meta: str, arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256(meta.encode("utf-8"))
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(key.encode())
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _robot_meta(robot: CartPendulum) -> dict[str, Any]:
    return {"parameters": robot.parameters.to_dict(), "urdf": robot.urdf, "urdf_hash": robot.urdf_hash}


def _phase_entries(i: int, name: str, start: float, m: Maneuver, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    arrays[f"phase{i}_p"] = m.p
    arrays[f"phase{i}_t"] = m.t
    arrays[f"phase{i}_y"] = m.grid_states
    arrays[f"phase{i}_offset"] = m.offset
    s = m.series
    return {"name": name, "start": start, "maneuver_name": m.name, "settings": m.settings, "stats": m.stats,
            "success": m.success, "status": m.status, "message": m.message, "periodic": m.periodic,
            "series": {"basis": s.basis, "duration": s.duration, "n_params": s.n_params,
                       "cart": [s.x0, s.v0, s.xT, s.vT]}}


def save(obj: Saveable, path: str | os.PathLike, settings: dict[str, Any] | None = None) -> Path:
    """Save a manoeuvre, a sequence or a simulation record atomically.

    Parameters
    ----------
    obj : Maneuver, ManeuverSequence or SimulationRecord
        Any object with ``robot``, ``t``, ``x``, ``u`` and ``force`` arrays is
        saved as a simulation record.
    path : path-like
        Target file (``.npz`` is conventional).
    settings : dict, optional
        Extra JSON-compatible settings to store (e.g. what produced the object).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ArgumentError
        ``obj`` is none of the saveable kinds.
    """
    from . import __version__

    arrays: dict[str, np.ndarray] = {}
    if isinstance(obj, Maneuver):
        kind, robot = "maneuver", obj.robot
        phases = [_phase_entries(0, obj.name, 0.0, obj, arrays)]
    elif isinstance(obj, ManeuverSequence):
        kind, robot = "sequence", obj.robot
        phases = [_phase_entries(i, ph.name, ph.start, ph.maneuver, arrays) for i, ph in enumerate(obj.phases)]
    elif all(hasattr(obj, a) for a in ("robot", "t", "x")):
        kind, robot, phases = "simulation", obj.robot, []
        n = len(np.asarray(obj.t))
        for key in ("t", "x", "u", "force"):
            val = getattr(obj, key, None)
            arrays[key] = np.full(n, np.nan) if val is None else np.asarray(val, dtype=float)
    else:
        raise ArgumentError(f"cannot save a {type(obj).__name__}: "
                            "expected Maneuver, ManeuverSequence or a record with robot, t, x")
    info = dict(getattr(obj, "info", {}) or {})
    info.update(settings or {})
    meta = json_dumps({"format": FORMAT, "version": FORMAT_VERSION, "kind": kind, "package_version": __version__,
                       "robot": _robot_meta(robot), "phases": phases, "info": info})
    # Any values: mypy would match a **dict of arrays against savez's keyword ``allow_pickle: bool``
    members: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
    import io

    buf = io.BytesIO()
    np.savez(buf, meta=np.array(meta), checksum=np.array(_checksum(meta, members)), **members)
    return atomic_write_bytes(path, buf.getvalue())


def _array(arrays: dict[str, np.ndarray], key: str, ndim: int, path: Path) -> np.ndarray:
    if key not in arrays:
        raise TrajectoryFileError(f"{path}: missing array {key!r}")
    a = arrays[key]
    if a.ndim != ndim or a.dtype.kind != "f":
        raise TrajectoryFileError(f"{path}: array {key!r} has shape {a.shape} / dtype {a.dtype}, "
                                  f"expected {ndim}-d floats")
    return a


def load(path: str | os.PathLike, robot: CartPendulum | None = None) -> Saveable:
    """Load a trajectory file written by :func:`save`.

    Parameters
    ----------
    path : path-like
    robot : CartPendulum, optional
        If given, the file must have been made for this robot (same URDF hash) and
        the result uses it; otherwise the robot is rebuilt from the URDF stored in the file.

    Returns
    -------
    Maneuver, ManeuverSequence or SimulationRecord
        What was saved.

    Raises
    ------
    ArgumentError
        ``robot`` is given but is not a :class:`~tripend_pin.model.CartPendulum`.
    TrajectoryFileError
        Missing, truncated or edited file (checksum), other format or version,
        wrong shapes or non-finite values, or a file made for another robot.
    """
    path = Path(path)
    if not path.is_file():
        raise TrajectoryFileError(f"trajectory file not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # a corrupted archive or .npy header fails in many ways
        # (BadZipFile, zlib.error, an unsupported compression method, tokenize.TokenError, SyntaxError, ...)
        reason = str(exc).split(". ")[0][:160]  # first sentence only: numpy's advice to unpickle is not ours to give
        raise TrajectoryFileError(f"{path}: not a readable trajectory file (truncated or corrupted?): "
                                  f"{type(exc).__name__}: {reason}") from exc
    if "meta" not in arrays or "checksum" not in arrays:
        raise TrajectoryFileError(f"{path}: not a tripend-pin trajectory file (no meta/checksum)")
    meta_text = str(arrays.pop("meta"))
    stored = str(arrays.pop("checksum"))
    try:
        meta = json.loads(meta_text)
    except json.JSONDecodeError as exc:
        raise TrajectoryFileError(f"{path}: metadata is not valid JSON: {exc}") from exc
    if meta.get("format") != FORMAT:
        raise TrajectoryFileError(f"{path}: not a tripend-pin trajectory file (format {meta.get('format')!r})")
    if meta.get("version") != FORMAT_VERSION:
        raise TrajectoryFileError(f"{path}: format version {meta.get('version')!r} is not supported "
                                  f"(expected {FORMAT_VERSION})")
    if _checksum(meta_text, arrays) != stored:
        raise TrajectoryFileError(f"{path}: checksum mismatch: the file was edited or corrupted")
    rmeta = meta["robot"]
    if robot is not None:
        check_robot(robot)
        if robot.urdf_hash != rmeta["urdf_hash"]:
            raise TrajectoryFileError(f"{path}: made for another robot (URDF hash {rmeta['urdf_hash'][:12]}..., "
                                      f"this robot has {robot.urdf_hash[:12]}...)")
    else:
        try:
            robot = CartPendulum.from_urdf_text(rmeta["urdf"], f"{path} (stored URDF)")
        except TripendError as exc:
            raise TrajectoryFileError(f"{path}: the stored URDF is invalid: {exc}") from exc
    kind = meta.get("kind")
    if kind == "simulation":
        t = _array(arrays, "t", 1, path)
        x = _array(arrays, "x", 2, path)
        if x.shape != (t.size, robot.nx) or not np.all(np.isfinite(t)):
            raise TrajectoryFileError(f"{path}: simulation arrays have inconsistent shapes t {t.shape}, x {x.shape}")
        return SimulationRecord(robot, t, x, _array(arrays, "u", 1, path), _array(arrays, "force", 1, path),
                                meta.get("info", {}))
    if kind not in ("maneuver", "sequence"):
        raise TrajectoryFileError(f"{path}: unknown kind {kind!r}")
    mans, names = [], []
    for i, ph in enumerate(meta["phases"]):
        p = _array(arrays, f"phase{i}_p", 1, path)
        t = _array(arrays, f"phase{i}_t", 1, path)
        y = _array(arrays, f"phase{i}_y", 2, path)
        off = _array(arrays, f"phase{i}_offset", 1, path)
        s = ph["series"]
        if (p.size != s["n_params"] or y.shape != (t.size, 2 * robot.n_links) or off.size != robot.nq
                or t.size < 2 or np.any(np.diff(t) <= 0)):
            raise TrajectoryFileError(f"{path}: phase {i} arrays have inconsistent shapes "
                                      f"(p {p.shape}, t {t.shape}, y {y.shape}, offset {off.shape})")
        if ph["success"] and not (np.all(np.isfinite(p)) and np.all(np.isfinite(y))):
            raise TrajectoryFileError(f"{path}: phase {i} contains NaN or inf")
        series = CartSeries(s["basis"], s["duration"], s["n_params"], *s["cart"])
        mans.append(Maneuver(robot, series, p, t, y, settings=ph["settings"], stats=ph["stats"], success=ph["success"],
                             status=ph["status"], message=ph["message"], periodic=ph["periodic"],
                             name=ph["maneuver_name"], offset=off))
        names.append(ph["name"])
    if kind == "maneuver":
        return mans[0]
    return ManeuverSequence(mans, names)
