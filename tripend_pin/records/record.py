"""A rig's record in the project's convention (:class:`Record` of :class:`Piece`), read by :func:`read_record`."""

from __future__ import annotations

import dataclasses
import fnmatch
import os
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import IdentificationError
from .files import read_tables
from .format import RecordFormat

__all__ = ["Piece", "Record", "read_record"]

#: Largest magnitudes accepted (beyond them a value is a logging error, e.g. 1e308 or an uninitialised buffer).
_LIMITS = {"time": 1e9, "angle": 1e5, "rate": 1e5, "cart": 1e3, "cart rate": 1e3, "input": 1e6, "force": 1e7}


@dataclasses.dataclass(frozen=True)
class Piece:
    """One contiguous piece of a record (uniformly sampled, no gap), in the project's convention.

    Attributes
    ----------
    name : str
        ``file`` for a whole file, ``file:path`` for a variable or cell (``"swing.mat:train[2]"``),
        ``...#k`` for the ``k``-th part of a piece split at a time gap.
    t : ndarray, shape (N,)
        Sample times [s], strictly increasing.
    q : ndarray, shape (N, n + 1)
        ``[x_c, theta_1..theta_n]``: cart position [m] (0 for a clamped cart) and absolute link
        angles [rad] from the upward vertical, counter-clockwise positive, unwrapped.
    u : ndarray, shape (N,) or None
        Applied cart acceleration [m/s^2]; None when not recorded (zeros for a clamped cart).
    v : ndarray, shape (N, n + 1) or None
        Measured rates ``dq/dt`` [m/s, rad/s] when the record has them.
    source : str
        The file it was read from (``""`` for arrays).
    f : ndarray, shape (N,) or None
        Cart force [N] when the record has it (a closed-loop run's log).

    Raises
    ------
    IdentificationError
        Wrong shapes, NaN or inf, time not strictly increasing.
    """

    name: str
    t: np.ndarray
    q: np.ndarray
    u: np.ndarray | None = None
    v: np.ndarray | None = None
    source: str = ""
    f: np.ndarray | None = None

    def __post_init__(self) -> None:
        where = self.name
        try:
            t, q = np.asarray(self.t, float), np.asarray(self.q, float)
            u = None if self.u is None else np.asarray(self.u, float)
            v = None if self.v is None else np.asarray(self.v, float)
            f = None if self.f is None else np.asarray(self.f, float)
        except (TypeError, ValueError) as exc:
            raise IdentificationError(f"piece {where}: not numeric ({exc})") from exc
        if t.ndim != 1 or q.ndim != 2 or q.shape[0] != len(t) or q.shape[1] < 2:
            raise IdentificationError(f"piece {where}: t (N,) and q (N, n + 1) expected, got {t.shape}, {q.shape}")
        if (u is not None and u.shape != t.shape) or (v is not None and v.shape != q.shape) or \
                (f is not None and f.shape != t.shape):
            raise IdentificationError(f"piece {where}: u and f must be (N,) and v like q, got "
                                      f"{None if u is None else u.shape}, {None if v is None else v.shape}")
        for name, arr in (("t", t), ("q", q), ("u", u), ("v", v), ("f", f)):
            if arr is not None and not np.isfinite(arr).all():
                raise IdentificationError(f"piece {where}: NaN or inf in {name}")
        if len(t) > 1 and np.any(np.diff(t) <= 0):
            raise IdentificationError(f"piece {where}: time must increase strictly")
        for name, arr in (("t", t), ("q", q), ("u", u), ("v", v), ("f", f)):
            object.__setattr__(self, name, arr)

    @property
    def n_links(self) -> int:
        """Number of links."""
        return int(self.q.shape[1]) - 1

    @property
    def samples(self) -> int:
        """Number of samples."""
        return len(self.t)

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])


def _matches(piece: Piece, pattern: str) -> bool:
    names = {piece.name, piece.name.split(":", 1)[-1], re.sub(r"#\d+$", "", piece.name)}
    names |= {re.sub(r"#\d+$", "", n) for n in names}
    return any(fnmatch.fnmatchcase(n, pattern) for n in names)


@dataclasses.dataclass(frozen=True)
class Record:
    """A record of one or more pieces (what :func:`read_record` returns).

    Attributes
    ----------
    pieces : tuple of Piece
        All pieces, in file order; each is filtered on its own by the identification.
    held_out : tuple of str
        Names of the pieces kept out of the fit for validation.
    clamped : bool
        True when the cart is clamped (free swings: no cart motion and no input).

    Raises
    ------
    IdentificationError
        No pieces, pieces with different link counts or the same name, an unknown held-out name.
    """

    pieces: tuple[Piece, ...]
    held_out: tuple[str, ...] = ()
    clamped: bool = False

    def __post_init__(self) -> None:
        pieces = tuple(self.pieces)
        if not pieces or not all(isinstance(p, Piece) for p in pieces):
            raise IdentificationError("a record needs at least one Piece")
        if len({p.n_links for p in pieces}) != 1:
            raise IdentificationError(f"the pieces have different numbers of links: "
                                      f"{', '.join(f'{p.name} ({p.n_links})' for p in pieces)}")
        names = [p.name for p in pieces]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise IdentificationError(f"piece names must be unique, got {', '.join(dup)} more than once")
        unknown = sorted(set(self.held_out) - set(names))
        if unknown:
            raise IdentificationError(f"held-out piece(s) {', '.join(unknown)} not in the record ({', '.join(names)})")
        object.__setattr__(self, "pieces", pieces)
        object.__setattr__(self, "held_out", tuple(self.held_out))

    @classmethod
    def of_pieces(cls, pieces: Sequence[Piece], held_out: Sequence[str] | None = None,
                  clamped: bool = False) -> Record:
        """A record whose held-out pieces are given by names or patterns (or chosen by default).

        Parameters
        ----------
        pieces : sequence of Piece
        held_out : sequence of str or None
            Names or shell patterns (matched also without the file name and without a gap
            suffix ``#k``); None: the last fifth of the pieces (at least one of two or more).
        clamped : bool

        Returns
        -------
        Record

        Raises
        ------
        IdentificationError
            A pattern that matches no piece, every piece held out.
        """
        pieces = tuple(pieces)
        if held_out is None:
            k = max(1, round(len(pieces) / 5)) if len(pieces) >= 2 else 0
            names = tuple(p.name for p in pieces[len(pieces) - k:])
        else:
            for pat in held_out:
                if not any(_matches(p, pat) for p in pieces):
                    raise IdentificationError(f"held-out piece {pat!r} matches none of "
                                              f"{', '.join(p.name for p in pieces)}")
            names = tuple(p.name for p in pieces if any(_matches(p, pat) for pat in held_out))
        if pieces and len(names) == len(pieces):
            raise IdentificationError(f"every piece is held out ({', '.join(names)}): nothing is left to fit")
        return cls(pieces, names, clamped)

    @property
    def n_links(self) -> int:
        """Number of links."""
        return self.pieces[0].n_links

    @property
    def fit_pieces(self) -> tuple[Piece, ...]:
        """The pieces that are not held out."""
        return tuple(p for p in self.pieces if p.name not in self.held_out)

    @property
    def validation_pieces(self) -> tuple[Piece, ...]:
        """The held-out pieces."""
        return tuple(p for p in self.pieces if p.name in self.held_out)

    @property
    def samples(self) -> int:
        """Samples over all pieces."""
        return sum(p.samples for p in self.pieces)

    def piece(self, name: str) -> Piece:
        """The piece of that name (or the only one matching it as a pattern).

        Parameters
        ----------
        name : str
            A piece name or pattern.

        Returns
        -------
        Piece

        Raises
        ------
        IdentificationError
            No piece, or several, match.
        """
        found = [p for p in self.pieces if p.name == name] or [p for p in self.pieces if _matches(p, name)]
        if len(found) != 1:
            raise IdentificationError(f"{len(found)} pieces match {name!r} ({', '.join(p.name for p in self.pieces)})")
        return found[0]


# ---------------------------------------------------------------- reading
def read_record(paths: str | os.PathLike | Sequence[str | os.PathLike], fmt: RecordFormat | None = None) -> Record:
    """Read a rig's record files into one :class:`Record` in the project's convention.

    Every file gives one or more pieces (cells of a ``.mat`` cell array, structs, the
    variables of ``fmt.variables``); a piece with a time gap is split in two.  The angles
    are converted (units, sign, zero, relative to absolute) and unwrapped, the cart to m.

    Parameters
    ----------
    paths : path or sequence of paths
        ``.csv`` (any header, separator, BOM, line ending; ``.txt``, ``.tsv``, ``.dat``),
        ``.mat`` (v5 by scipy, v7.3 by h5py: the ``mat73`` extra) or ``.npz`` files.
    fmt : RecordFormat, optional
        The layout; default the project's CSV (``t, u, x_c, phi_1..phi_n``, relative, rad).

    Returns
    -------
    Record

    Raises
    ------
    IdentificationError
        Unreadable files, missing or unknown columns, non-numbers, NaN or inf, non-monotone
        time, a piece too short, absurd values; the message names the file, piece and column.
    MissingDependencyError
        A MATLAB v7.3 file without h5py.
    """
    fmt = RecordFormat() if fmt is None else fmt
    if not isinstance(fmt, RecordFormat):
        raise IdentificationError(f"fmt must be a RecordFormat, got {type(fmt).__name__}")
    files = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    if not files:
        raise IdentificationError("no record files given")
    pieces: list[Piece] = []
    for path in files:
        src = os.fspath(path)
        base = os.path.basename(src)
        for inner, table, order in read_tables(src, fmt):
            pieces.extend(_pieces(src, f"{base}:{inner}" if inner else base, table, order, fmt))
    n = {p.n_links for p in pieces}
    if len(n) > 1:
        raise IdentificationError(f"the files have different numbers of angle columns: "
                                  f"{', '.join(f'{p.name} ({p.n_links})' for p in pieces)}")
    return Record.of_pieces(pieces, fmt.held_out, fmt.clamped)


class _Columns:
    """Column access of one table with errors that name the file, the piece and the column."""

    def __init__(self, src: str, piece: str, table: dict[str, np.ndarray], order: list[str]) -> None:
        self.src, self.piece, self.table, self.order = src, piece, table, order
        lengths = {len(v) for v in table.values()}
        if len(lengths) > 1:
            raise IdentificationError(f"{self.where}: columns of different lengths "
                                      f"({', '.join(f'{k} {len(v)}' for k, v in table.items())})")

    @property
    def where(self) -> str:
        return f"{self.src}, piece {self.piece}"

    def name(self, col: str | int) -> str:
        if isinstance(col, int):
            if col >= len(self.order):
                raise IdentificationError(f"{self.where}: no column {col} (0-based; {len(self.order)} columns)")
            return self.order[col]
        if col not in self.table:
            raise IdentificationError(f"{self.where}: no column {col!r} (columns: "
                                      f"{', '.join(map(repr, self.order))})")
        return col

    def get(self, col: str | int, kind: str, scale: float = 1.0) -> np.ndarray:
        name = self.name(col)
        raw = self.table[name]
        try:
            x = np.asarray(raw, dtype=float)
        except ValueError:
            bad = next(k for k, c in enumerate(raw) if not _is_number(c))
            raise IdentificationError(f"{self.where}, column {name!r}: non-numeric value {str(raw[bad])!r:.30} at "
                                      f"sample {bad}") from None
        finite = np.isfinite(x)
        if not finite.all():
            k = int(np.argmin(finite))
            raise IdentificationError(f"{self.where}, column {name!r}: NaN or inf at sample {k}")
        x = x * scale
        big = np.abs(x) > _LIMITS[kind]
        if big.any():
            k = int(np.argmax(big))
            raise IdentificationError(f"{self.where}, column {name!r}: absurd {kind} value {x[k]:.4g} at sample {k} "
                                      f"(beyond {_LIMITS[kind]:g} in SI units)")
        return x


def _is_number(c: Any) -> bool:
    try:
        float(c)
    except (TypeError, ValueError):
        return False
    return True


def _angle_columns(cols: _Columns, fmt: RecordFormat) -> tuple[str | int, ...]:
    if fmt.angles is not None:
        return fmt.angles
    found = {int(m.group(1)): c for c in cols.order if (m := re.fullmatch(r"phi_(\d+)", c))}
    if not found or sorted(found) != list(range(1, len(found) + 1)):
        raise IdentificationError(f"{cols.where}: no angle columns phi_1..phi_n (columns: "
                                  f"{', '.join(map(repr, cols.order))}); name them (angles = [...])")
    return tuple(found[k] for k in sorted(found))


def _absolute(angles: np.ndarray, fmt: RecordFormat) -> np.ndarray:
    return np.cumsum(angles, axis=1) if fmt.angle_kind == "relative" else angles


def _pieces(src: str, name: str, table: dict[str, np.ndarray], order: list[str], fmt: RecordFormat) -> list[Piece]:
    """The pieces of one table: columns converted, time checked and split at gaps."""
    cols = _Columns(src, name, table, order)
    angle_cols = _angle_columns(cols, fmt)
    n = len(angle_cols)
    sign, zero, scale = np.array(fmt.signs(n)), np.array(fmt.zeros(n)), fmt.angle_scale
    theta = np.column_stack([cols.get(c, "angle", scale) for c in angle_cols]) * sign + zero
    N = len(theta)
    if fmt.time is not None:
        t = cols.get(fmt.time, "time", fmt.time_scale)
        time_name = cols.name(fmt.time)
    else:
        t, time_name = np.arange(N) * float(fmt.sample_time or 0.0), "(sample_time)"
    x_c = np.zeros(N) if fmt.cart is None else cols.get(fmt.cart, "cart", fmt.cart_scale)
    u = None if fmt.input is None else cols.get(fmt.input, "input")
    f = None if fmt.force is None else cols.get(fmt.force, "force")
    if u is None and fmt.clamped:
        u = np.zeros(N)
    v = None
    if fmt.rates is not None:
        rates = np.column_stack([cols.get(c, "rate", scale) for c in fmt.rates]) * sign
        vc = (np.zeros(N) if fmt.clamped else cols.get(fmt.cart_rate, "cart rate", fmt.cart_scale)
              if fmt.cart_rate is not None else np.gradient(x_c, t) if N > 1 else np.zeros(N))
        v = np.column_stack([vc, _absolute(rates, fmt)])
    q = np.column_stack([x_c, theta])
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise IdentificationError(f"{cols.where}, column {time_name!r}: time must increase strictly: sample {k + 1} "
                                  f"({t[k + 1]:.6g} s) <= sample {k} ({t[k]:.6g} s)")
    cuts = [0, *(np.flatnonzero(steps > fmt.gap * np.median(steps)) + 1).tolist(), N] if N > 2 else [0, N]
    out = []
    for j, (a, b) in enumerate(zip(cuts, cuts[1:])):
        part = f"{name}#{j + 1}" if len(cuts) > 2 else name
        if b - a < fmt.min_samples:
            raise IdentificationError(f"{src}, piece {part}: record too short, {b - a} samples "
                                      f"(at least {fmt.min_samples})")
        q_part = q[a:b].copy()
        q_part[:, 1:] = _absolute(np.unwrap(q_part[:, 1:], axis=0), fmt)  # each piece unwrapped on its own
        out.append(Piece(part, t[a:b], q_part, None if u is None else u[a:b], None if v is None else v[a:b], src,
                         None if f is None else f[a:b]))
    return out
