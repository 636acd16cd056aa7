"""The description of a rig's record files (:class:`RecordFormat`): which column is what, in which units and signs."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tomllib
from typing import Any

from ..errors import IdentificationError

__all__ = ["RecordFormat", "MIN_SAMPLES"]

#: Fewest samples of a piece: fewer cannot fill the filter windows of the identification.
MIN_SAMPLES = 200

_ANGLE_UNITS = {"rad": 1.0, "radian": 1.0, "radians": 1.0, "deg": math.pi / 180, "degree": math.pi / 180,
                "degrees": math.pi / 180}
_CART_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6}
_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
_ZEROS = ("upright", "hanging")
_KINDS = ("absolute", "relative")

Column = str | int


def _column(name: str, value: Any) -> Column | None:
    if value is None:
        return None
    if isinstance(value, str) and value.strip():
        return value.strip()
    if isinstance(value, int) and not isinstance(value, bool) and value >= 0:
        return value
    raise IdentificationError(f"record format: {name} must be a column name or a 0-based column index, got "
                              f"{value!r:.60}")


def _columns(name: str, value: Any) -> tuple[Column, ...] | None:
    if value is None:
        return None
    if isinstance(value, (str, int)):
        value = (value,)
    try:
        out = tuple(_column(name, v) for v in value)
    except TypeError:
        raise IdentificationError(f"record format: {name} must be a list of columns, got {value!r:.60}") from None
    if any(c is None for c in out):
        raise IdentificationError(f"record format: {name} must not hold empty columns, got {value!r:.60}")
    return tuple(c for c in out if c is not None)


def _per_angle(name: str, value: Any, n: int, allowed: tuple[Any, ...]) -> tuple[Any, ...]:
    values = tuple(value) if isinstance(value, (list, tuple)) else (value,) * n
    if len(values) != n or any(v not in allowed for v in values):
        raise IdentificationError(f"record format: {name} must be one of {allowed} or a list of {n} of them (one per "
                                  f"angle), got {value!r:.80}")
    return values


def angle_unit_scale(unit: str, counts_per_rev: float | None) -> float:
    """Radians per unit of an angle column (``"rad"``, ``"deg"``, ``"counts"`` with ``counts_per_rev``).

    Parameters
    ----------
    unit : str
        ``"rad"``, ``"deg"`` (``"degree(s)"``, ``"radian(s)"``) or ``"counts"`` (also ``"counts:4096"``).
    counts_per_rev : float or None
        Encoder counts per revolution (``"counts"``).

    Returns
    -------
    float

    Raises
    ------
    IdentificationError
        A unit that cannot be parsed, counts without a positive count per revolution.
    """
    u = str(unit).strip().lower()
    if u.startswith("counts"):
        rest = u[len("counts"):].lstrip(":/ ")
        try:
            per_rev = float(rest) if rest else counts_per_rev
        except ValueError:
            per_rev = None
        if per_rev is None or not (math.isfinite(per_rev) and per_rev > 0):
            raise IdentificationError(f"record format: angle unit {unit!r:.40} needs a positive counts_per_rev "
                                      f"(e.g. angle_unit = \"counts\", counts_per_rev = 4096), got {counts_per_rev!r}")
        return 2 * math.pi / per_rev
    if u not in _ANGLE_UNITS:
        raise IdentificationError(f"record format: cannot parse the angle unit {unit!r:.40} (rad, deg or counts)")
    return _ANGLE_UNITS[u]


def _scale(kind: str, units: dict[str, float], unit: Any) -> float:
    u = str(unit).strip().lower()
    if u not in units:
        raise IdentificationError(f"record format: cannot parse the {kind} unit {unit!r:.40} ({', '.join(units)})")
    return units[u]


@dataclasses.dataclass(frozen=True)
class RecordFormat:
    """How a rig's record files are laid out (:func:`~tripend_pin.records.read_record`).

    The default describes the project's own CSV (:func:`~tripend_pin.identification.write_record`):
    columns ``t, u, x_c, phi_1..phi_n``, relative joint angles [rad] from the upward vertical.
    The record read is always in the project's convention (docs/conventions.md): absolute link
    angles from the upward vertical, positive counter-clockwise, in rad, the cart in m.

    Attributes
    ----------
    angles : tuple of (str or int) or None
        The angle columns, link 1 (bottom) first: names or 0-based indices.  None: every column
        named ``phi_<k>`` (``k = 1, 2, ...``) in order.
    angle_kind : {"relative", "absolute"}
        ``"relative"``: joint ``k`` measures link ``k`` against link ``k - 1`` (link 1 against the
        vertical); ``"absolute"``: each link against the vertical.
    angle_sign : {1, -1} or tuple of them
        +1 when a positive reading is counter-clockwise (the project's sign), -1 when clockwise;
        one for all angles or one per angle.
    angle_zero : {"upright", "hanging"} or tuple of them
        Where a reading of 0 is: ``"hanging"`` adds ``pi`` to that angle (after the sign), so for
        relative angles only the first joint of a chain hanging at zero is ``"hanging"``.
    angle_unit : str
        ``"rad"``, ``"deg"`` or ``"counts"`` (with ``counts_per_rev``; also ``"counts:4096"``).
        Measured rates are in the same unit per second.
    counts_per_rev : float or None
        Encoder counts per revolution of ``"counts"``.
    time : str or int or None
        The time column; None: no time column, ``sample_time`` spaces the samples.
    time_unit : {"s", "ms", "us"}
    sample_time : float or None
        Sample interval [s] of records without a time column.
    clamped : bool
        The cart is clamped (free swings): no cart column is read, the cart position is 0.
    cart : str or int or None
        The cart position column of a moving cart (ignored when ``clamped``).
    cart_unit : {"m", "cm", "mm", "um"}
    input : str or int or None
        The applied cart acceleration [m/s^2] column; None: no input column (a clamped cart, or a
        moving cart identified from its measured position).
    rates : tuple of (str or int) or None
        Measured link rate columns (the kind, sign and unit of ``angles``, per second); None: none.
    force : str or int or None
        The cart force [N] column (a closed-loop run's log, :func:`tripend_pin.comparison.read_run`);
        None: none.  The identification does not use it.
    cart_rate : str or int or None
        Measured cart velocity column (``cart_unit`` per second).
    columns : tuple of str or None
        Names of the columns for files without a header line (CSV) and for matrices (``.mat``,
        ``.npz``): the name of each column in order.  None: a CSV's header line names them.
    variables : tuple of str
        ``.mat`` / ``.npz``: the variables that hold the record.  Each is a struct (fields are
        columns), a matrix (``columns`` names its columns) or a cell array (a piece per cell).
        Empty: the file's top-level variables are the columns.
    delimiter : str or None
        CSV separator; None: the header line decides (``,``, ``;``, tab, ``|`` or spaces).
    decimal : {".", ","}
        CSV decimal mark.
    skip_rows : int
        CSV lines skipped before the header (a logger's preamble); lines starting with ``#``
        are skipped anyway.
    held_out : tuple of str or None
        Pieces kept out of the fit for validation: names or shell patterns (``"test*"``) of the
        piece names (:class:`~tripend_pin.records.Piece`).  None: the last fifth of the pieces
        (at least one when there are two or more); ``()``: none.
    gap : float
        A time step longer than ``gap`` times the median step splits a piece in two.
    min_samples : int
        Fewest samples of a piece (:data:`MIN_SAMPLES`).
    """

    angles: tuple[Column, ...] | None = None
    angle_kind: str = "relative"
    angle_sign: Any = 1
    angle_zero: Any = "upright"
    angle_unit: str = "rad"
    counts_per_rev: float | None = None
    time: Column | None = "t"
    time_unit: str = "s"
    sample_time: float | None = None
    clamped: bool = False
    cart: Column | None = "x_c"
    cart_unit: str = "m"
    input: Column | None = "u"
    rates: tuple[Column, ...] | None = None
    cart_rate: Column | None = None
    force: Column | None = None
    columns: tuple[str, ...] | None = None
    variables: tuple[str, ...] = ()
    delimiter: str | None = None
    decimal: str = "."
    skip_rows: int = 0
    held_out: tuple[str, ...] | None = None
    gap: float = 2.5
    min_samples: int = MIN_SAMPLES

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "angles", _columns("angles", self.angles))
        set_(self, "rates", _columns("rates", self.rates))
        for name in ("time", "cart", "input", "cart_rate", "force"):
            set_(self, name, _column(name, getattr(self, name)))
        if not isinstance(self.clamped, bool):
            raise IdentificationError(f"record format: clamped must be true or false, got {self.clamped!r:.40}")
        if self.clamped:
            set_(self, "cart", None)
            set_(self, "cart_rate", None)
        elif self.cart is None:
            raise IdentificationError("record format: a moving cart needs its position column (cart); "
                                      "set clamped = true for a clamped cart")
        if self.angles is not None and not self.angles:
            raise IdentificationError("record format: angles must name at least one column")
        if self.angles is not None and self.rates is not None and len(self.rates) != len(self.angles):
            raise IdentificationError(f"record format: {len(self.rates)} rate columns for {len(self.angles)} angles")
        if self.angle_kind not in _KINDS:
            raise IdentificationError(f"record format: angle_kind must be 'absolute' or 'relative', got "
                                      f"{self.angle_kind!r:.40}")
        for name, allowed in (("angle_sign", (1, -1)), ("angle_zero", _ZEROS)):
            v = getattr(self, name)
            n = len(v) if isinstance(v, (list, tuple)) else len(self.angles or ()) or 1
            if isinstance(v, list):
                set_(self, name, tuple(v))
            _per_angle(name, v, n if self.angles is None else len(self.angles), allowed)
        angle_unit_scale(self.angle_unit, self.counts_per_rev)
        _scale("time", _TIME_UNITS, self.time_unit)
        _scale("cart", _CART_UNITS, self.cart_unit)
        if self.time is None:
            st = self.sample_time
            if isinstance(st, bool) or not isinstance(st, (int, float)) or not (math.isfinite(st) and st > 0):
                raise IdentificationError(f"record format: without a time column, sample_time must be a positive "
                                          f"number of seconds, got {st!r:.40}")
        for name in ("columns", "variables"):
            v = getattr(self, name)
            if v is not None:
                v = (v,) if isinstance(v, str) else tuple(v)
                if not all(isinstance(c, str) and c.strip() for c in v):
                    raise IdentificationError(f"record format: {name} must be a list of names, got {v!r:.80}")
                set_(self, name, tuple(c.strip() for c in v))
        held: Any = self.held_out
        if held is not None:
            h = (held,) if isinstance(held, str) else tuple(held)
            if not all(isinstance(c, str) for c in h):
                raise IdentificationError(f"record format: held_out must be a list of piece names, got {h!r:.80}")
            set_(self, "held_out", h)
        if self.delimiter is not None and (not isinstance(self.delimiter, str) or len(self.delimiter) != 1):
            raise IdentificationError(f"record format: delimiter must be one character, got {self.delimiter!r:.20}")
        if self.decimal not in (".", ","):
            raise IdentificationError(f"record format: decimal must be '.' or ',', got {self.decimal!r:.20}")
        for name, low in (("skip_rows", 0), ("min_samples", 2)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise IdentificationError(f"record format: {name} must be an integer >= {low}, got {v!r:.40}")
        if isinstance(self.gap, bool) or not isinstance(self.gap, (int, float)) or not self.gap > 1:
            raise IdentificationError(f"record format: gap must be a number > 1 (times the median step), got "
                                      f"{self.gap!r:.40}")

    # ------------------------------------------------------------------ derived values
    def signs(self, n: int) -> tuple[float, ...]:
        """Per-angle sign factors (+1 or -1).

        Parameters
        ----------
        n : int
            Number of angles.

        Returns
        -------
        tuple of float
        """
        return tuple(float(s) for s in _per_angle("angle_sign", self.angle_sign, n, (1, -1, 1.0, -1.0)))

    def zeros(self, n: int) -> tuple[float, ...]:
        """Per-angle offsets [rad] added after the sign: 0 (upright) or pi (hanging).

        Parameters
        ----------
        n : int
            Number of angles.

        Returns
        -------
        tuple of float
        """
        return tuple(0.0 if z == "upright" else math.pi for z in _per_angle("angle_zero", self.angle_zero, n, _ZEROS))

    @property
    def angle_scale(self) -> float:
        """Radians per unit of the angle columns."""
        return angle_unit_scale(self.angle_unit, self.counts_per_rev)

    @property
    def time_scale(self) -> float:
        """Seconds per unit of the time column."""
        return _scale("time", _TIME_UNITS, self.time_unit)

    @property
    def cart_scale(self) -> float:
        """Metres per unit of the cart column."""
        return _scale("cart", _CART_UNITS, self.cart_unit)

    # ------------------------------------------------------------------ files
    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "record format") -> RecordFormat:
        """A format from a mapping of its field names (what a TOML or JSON file holds).

        Parameters
        ----------
        data : dict
            Field names to values; lists become tuples; ``false`` or ``""`` for a column means
        none (TOML has no null).
        source : str
            Named in error messages.

        Returns
        -------
        RecordFormat

        Raises
        ------
        IdentificationError
            Unknown fields or invalid values (the message names ``source``).
        """
        if not isinstance(data, dict):
            raise IdentificationError(f"{source}: a record format must be a table of fields, got "
                                      f"{type(data).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise IdentificationError(f"{source}: unknown record format field(s) {', '.join(unknown)} (known: "
                                      f"{', '.join(sorted(known))})")
        kw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        for k in ("time", "cart", "input", "cart_rate", "force", "rates", "held_out"):  # TOML: false or "" for null
            if kw.get(k, None) is False or kw.get(k, None) == "":
                kw[k] = None if k != "held_out" else ()
        try:
            return cls(**kw)
        except IdentificationError as exc:
            raise IdentificationError(f"{source}: {exc}") from exc

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> RecordFormat:
        """Read a format from a TOML (``.toml``) or JSON (any other name) file of its fields.

        A TOML file may hold the fields at the top level or in a ``[record]`` table.

        Parameters
        ----------
        path : str or path-like

        Returns
        -------
        RecordFormat

        Raises
        ------
        IdentificationError
            An unreadable or malformed file, unknown fields, invalid values (naming the file).
        """
        src = os.fspath(path)
        try:
            with open(src, "rb") as fh:
                raw = fh.read()
        except OSError as exc:
            raise IdentificationError(f"cannot read record format {src}: {exc}") from exc
        try:
            text = raw.decode("utf-8-sig")
            data = tomllib.loads(text) if src.lower().endswith(".toml") else json.loads(text)
        except (UnicodeDecodeError, tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
            raise IdentificationError(f"{src}: not a valid {'TOML' if src.lower().endswith('.toml') else 'JSON'} "
                                      f"record format: {exc}") from exc
        if isinstance(data, dict) and set(data) == {"record"}:
            data = data["record"]
        return cls.from_dict(data, src)

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain values (lists for tuples), the inverse of :meth:`from_dict`."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out
