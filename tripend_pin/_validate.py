"""Argument validation shared by the whole package (private).

All public functions convert their array arguments with these helpers, so that
every error names the argument and gives the expected and actual shapes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import NonFiniteError, ParameterError, ShapeError


def as_array(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a float64 array of exactly ``shape``.

    Raises
    ------
    ShapeError
        If the shape differs (the message names ``name``, expected and actual).
    NonFiniteError
        If any entry is NaN or infinite.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} must be numeric with shape {shape}, got {value!r:.80}") from exc
    if arr.shape != shape:
        raise ShapeError(f"{name} must have shape {shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} contains NaN or inf: {arr!r:.120}")
    return arr


def as_vector(name: str, value: Any, n: int) -> np.ndarray:
    """Return ``value`` as a finite float64 vector of length ``n``."""
    return as_array(name, value, (n,))


def as_times(name: str, value: Any) -> np.ndarray:
    """Return ``value`` as a finite float64 vector of times, shape (N,) (a scalar gives N = 1).

    Raises
    ------
    ShapeError
        Non-numeric, or more than one dimension (the message names ``name``).
    NonFiniteError
        Any entry is NaN or infinite.
    """
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} must be numeric with shape (N,), got {value!r:.80}") from exc
    if arr.ndim != 1:
        raise ShapeError(f"{name} must have shape (N,) (one dimension), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} contains NaN or inf: {arr!r:.120}")
    return arr


def as_scalar(name: str, value: Any) -> float:
    """Return ``value`` as a finite Python float."""
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} must be a real number, got {value!r:.80}") from exc
    if not np.isfinite(out):
        raise NonFiniteError(f"{name} must be finite, got {out}")
    return out


def positive(name: str, value: Any, *, strict: bool = True) -> float:
    """Return ``value`` as a float that is > 0 (``strict``) or >= 0."""
    out = as_scalar(name, value)
    if (strict and out <= 0.0) or (not strict and out < 0.0):
        bound = "> 0" if strict else ">= 0"
        raise ParameterError(f"{name} must be {bound}, got {out}")
    return out


def as_count(name: str, value: Any, minimum: int, error: type[Exception] = ParameterError) -> int:
    """Return ``value`` as an ``int`` >= ``minimum`` (bools and non-integral numbers refused).

    Raises ``error`` (a package exception class) naming ``name`` otherwise.
    """
    ok = False
    if not isinstance(value, bool):
        try:
            out = int(value)
            ok = out == value and out >= minimum
        except (TypeError, ValueError, OverflowError):
            ok = False
    if not ok:
        raise error(f"{name} must be an integer >= {minimum}, got {value!r:.60}")
    return out


# ---------------------------------------------------------------------------- fast paths of the hot kernels
_ND = np.ndarray
_F64 = np.dtype(np.float64)
_isfinite = math.isfinite


def fast_vector(name: str, value: Any, n: int) -> np.ndarray:
    """:func:`as_vector` with a fast path for a finite float64 ndarray of shape (n,) (returned as is).

    The finiteness test sums the entries (NaN and inf propagate); a sum that
    overflows only sends the call to the full check.
    """
    if type(value) is _ND and value.dtype is _F64 and value.shape == (n,) and _isfinite(sum(value.tolist())):
        return value
    return as_vector(name, value, n)


def mapped_vector(name: str, value: Any, n: int, T: np.ndarray, out: np.ndarray,
                  off: np.ndarray | None) -> np.ndarray:
    """``out = T value - off`` (``off`` None: 0) into a float64 ``out``, validated like :func:`as_vector`.

    ``T`` has shape (m, n) and its last row is all ones; ``off`` (m,) is the image of
    an input offset (``T phi``).  ``T.dot`` accepts only a numeric vector of length
    ``n``; anything else goes to :func:`as_vector` (which raises the package error).
    The last entry of ``out`` is the sum of the entries (less a finite constant):
    finite unless one is NaN or inf (or it overflowed, which also sends the call to
    the full check), so no separate finiteness pass.
    """
    try:
        T.dot(value, out)
    except (TypeError, ValueError):
        value = as_vector(name, value, n)
        T.dot(value, out)
    if off is not None:
        np.subtract(out, off, out)
    if not _isfinite(out.item(-1)):
        as_vector(name, value, n)
    return out


def fast_number(name: str, value: Any) -> float:
    """:func:`as_scalar` with a fast path for a finite Python float."""
    if type(value) is float and _isfinite(value):
        return value
    return as_scalar(name, value)
