"""Record files of the rig: CSV ``t,u,x_c,phi_1..phi_n`` (:func:`read_record`, :func:`write_record`)."""

from __future__ import annotations

import csv
import dataclasses
import io
import os
from typing import Any

import numpy as np

from .._io import atomic_write_text
from ..errors import ArgumentError, IdentificationError
from ..model import CartPendulum, check_robot
from ..parameters import Parameters
from ..simulate import SimulationResult

__all__ = ["Record", "read_record", "write_record", "record_of", "check_record", "MIN_SAMPLES"]

#: Fewest samples of a record: fewer cannot fill the filter windows and the regression.
MIN_SAMPLES = 200

@dataclasses.dataclass(frozen=True)
class Record:
    """A measured record (what :func:`read_record` returns and :func:`identification` takes).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    u : ndarray, shape (N,)
        Applied cart acceleration [m/s^2].
    y : ndarray, shape (N, nq)
        Cart position [m] and relative joint angles [rad].
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray

    @property
    def n_links(self) -> int:
        """Number of links (joint-angle columns)."""
        return int(self.y.shape[1]) - 1


def check_record(robot: CartPendulum, t: Any, y: Any, u: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check a record for ``robot``: shapes, finite values, length, strictly increasing time.

    Parameters
    ----------
    robot : CartPendulum
        The robot (its ``nq`` is the column count of ``y``).
    t : array_like, shape (N,)
        Sample times [s].
    y : array_like, shape (N, nq)
        Cart position [m] and relative joint angles [rad].
    u : array_like, shape (N,)
        Applied cart accelerations [m/s^2].

    Returns
    -------
    t, y, u : ndarray
        The arrays as float64.

    Raises
    ------
    IdentificationError
        Non-numeric values, wrong shapes, NaN or inf, fewer than :data:`MIN_SAMPLES`
        samples, time not strictly increasing.
    ArgumentError
        ``robot`` is not a robot.
    """
    nq = check_robot(robot).nq
    try:
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        u = np.asarray(u, dtype=float)
    except (TypeError, ValueError) as exc:
        raise IdentificationError(f"record must be numeric: {exc}") from exc
    if y.ndim != 2 or y.shape[1] != nq:
        raise IdentificationError(f"y must have {nq} columns [x_c, phi_1..phi_{robot.n_links}] (shape (N, {nq})), "
                                  f"got shape {y.shape}")
    if t.ndim != 1 or u.ndim != 1 or not (len(t) == len(u) == len(y)):
        raise IdentificationError(f"t, u and y must have one row per sample, got shapes {t.shape}, {u.shape}, "
                                  f"{y.shape}")
    for name, arr in (("t", t), ("u", u), ("y", y)):
        bad = ~np.isfinite(arr)
        if bad.any():
            row = int(np.argwhere(bad)[0][0])
            raise IdentificationError(f"record contains NaN or inf in {name} (first at sample {row})")
    if len(t) < MIN_SAMPLES:
        raise IdentificationError(f"record too short: {len(t)} samples, at least {MIN_SAMPLES} needed")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise IdentificationError(f"time must increase strictly: t[{k + 1}] = {t[k + 1]:.6g} <= t[{k}] = {t[k]:.6g}")
    return t, y, u


def _header(n_links: int) -> list[str]:
    return ["t", "u", "x_c", *[f"phi_{i + 1}" for i in range(n_links)]]


def record_of(result: SimulationResult, robot: CartPendulum) -> Record:
    """The record a rig would log during a simulation: ``t``, applied ``u``, ``[x_c, phi]`` (exact, unquantised).

    Parameters
    ----------
    result : SimulationResult
        A run of :func:`tripend_pin.simulate.simulate` (``input="acceleration"``) on ``robot``.
    robot : CartPendulum
        The simulated plant (its URDF joint coordinates are ``phi``).

    Returns
    -------
    Record

    Raises
    ------
    ArgumentError
        ``robot`` is not a robot or ``result`` not a :class:`~tripend_pin.simulate.SimulationResult`.
    """
    check_robot(robot)
    if not isinstance(result, SimulationResult):
        raise ArgumentError(f"result must be a SimulationResult, got {type(result).__name__}")
    nq = robot.nq
    y = (result.x[:, :nq] - robot.maps.phi) @ robot.maps.Tinv.T
    return Record(t=result.t.copy(), u=result.u.copy(), y=y)


def write_record(path: str | os.PathLike, t: Any, u: Any, y: Any) -> str:
    """Write a record as CSV (header ``t,u,x_c,phi_1..phi_n``), atomically.

    Parameters
    ----------
    path : str or path-like
        Target file.
    t : array_like, shape (N,)
        Times [s].
    u : array_like, shape (N,)
        Cart accelerations [m/s^2].
    y : array_like, shape (N, n + 1)
        Cart position [m] and relative joint angles [rad].

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    IdentificationError
        Arrays of inconsistent lengths or with fewer than 2 columns in ``y``.
    """
    t, u, y = np.asarray(t, float), np.asarray(u, float), np.asarray(y, float)
    if y.ndim != 2 or y.shape[1] < 2 or t.shape != (len(y),) or u.shape != (len(y),):
        raise IdentificationError(f"t (N,), u (N,) and y (N, n + 1) expected, got {t.shape}, {u.shape}, {y.shape}")
    buf = io.StringIO()
    buf.write(",".join(_header(y.shape[1] - 1)) + "\n")
    np.savetxt(buf, np.column_stack([t, u, y]), delimiter=",", fmt="%.10g")
    atomic_write_text(path, buf.getvalue())
    return os.fspath(path)


def read_record(path: str | os.PathLike, robot: CartPendulum | None = None) -> Record:
    """Read a CSV record written by :func:`write_record` (or a rig logging the same columns).

    Parameters
    ----------
    path : str or path-like
        CSV file with the header ``t,u,x_c,phi_1,...,phi_n``.
    robot : CartPendulum, optional
        When given, the record must have its number of links.

    Returns
    -------
    Record

    Raises
    ------
    IdentificationError
        Unreadable file, a wrong header, a wrong column count in a row or for ``robot``,
        non-numbers, NaN or inf, non-monotone time, fewer than 200 samples.
    ArgumentError
        ``robot`` given but not a robot.
    """
    if robot is not None:
        check_robot(robot)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise IdentificationError(f"cannot read record {os.fspath(path)}: {exc}") from exc
    if not rows:
        raise IdentificationError(f"{os.fspath(path)}: empty record file")
    head = [c.strip() for c in rows[0]]
    n = len(head) - 3
    if n < 1 or head != _header(n):
        raise IdentificationError(f"{os.fspath(path)}: header must be t,u,x_c,phi_1,...,phi_n, "
                                  f"got {','.join(head)!r:.120}")
    if robot is not None and n != robot.n_links:
        raise IdentificationError(f"{os.fspath(path)}: {len(head)} columns (n = {n} links), the robot has "
                                  f"{robot.n_links} links ({robot.n_links + 3} columns expected)")
    body = [r for r in rows[1:] if r]
    for k, r in enumerate(body):
        if len(r) != len(head):
            raise IdentificationError(f"{os.fspath(path)}: row {k + 2} has {len(r)} columns, the header {len(head)}")
    try:
        arr = np.array(body, dtype=float).reshape(len(body), len(head))
    except ValueError as exc:
        raise IdentificationError(f"{os.fspath(path)}: non-numeric value ({exc})") from exc
    rec = Record(t=arr[:, 0].copy(), u=arr[:, 1].copy(), y=arr[:, 2:].copy())
    probe = CartPendulum.from_parameters(Parameters.preset("adjusted")) if robot is None else robot
    if robot is None and n != probe.n_links:
        probe = CartPendulum.from_parameters(Parameters(l=(1.0,) * n, a=(0.5,) * n, m=(1.0,) * n, J=(0.1,) * n,
                                                        d=(0.0,) * n))
    try:
        check_record(probe, rec.t, rec.y, rec.u)
    except IdentificationError as exc:
        raise IdentificationError(f"{os.fspath(path)}: {exc}") from exc
    return rec
