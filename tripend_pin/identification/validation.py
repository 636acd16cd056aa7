"""Validation of an identified model on held-out pieces of a record (:func:`validate`).

From measured states at starts spread over the held-out pieces, the model's link motion is
simulated under the recorded cart motion (none for a clamped cart; the recorded input, or the
second derivative of the measured cart position, linearly interpolated between samples) and
compared with the
measured angles: the prediction error at a horizon ``H`` is the RMS over ``[t0, t0 + H]`` and
the links of the angle error, and the table reports its median over the starts, for the
model and for the nominal model.  The start states are the Savitzky-Golay smoothed angles
and, when the record has no measured rates, their derivative (degree 4 over ``velocity_window``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.signal import savgol_filter

from .._validate import as_count, positive
from ..errors import ArgumentError, IdentificationError
from ..model import CartPendulum, check_robot
from ..parameters import Parameters
from ..records import Piece, Record

__all__ = ["ValidationSettings", "Validation", "validate", "HORIZONS"]

#: Prediction horizons [s] of the validation.
HORIZONS = (0.1, 0.25, 0.5, 1.0)


@dataclasses.dataclass(frozen=True)
class ValidationSettings:
    """Settings of :func:`validate`.

    Attributes
    ----------
    horizons : tuple of float
        Prediction horizons [s].
    starts : int
        Starts in all, spread evenly over the held-out pieces (by their usable length).
    velocity_window : float
        Savitzky-Golay window [s] of the start states (degree 4).
    rtol : float
        Relative tolerance of the simulations (DOP853; absolute tolerance ``rtol`` too).
    traces : int
        Starts kept with their measured and predicted angles (for the figure), spread evenly over
        the starts.
    """

    horizons: tuple[float, ...] = HORIZONS
    starts: int = 24
    velocity_window: float = 0.05
    rtol: float = 1e-9
    traces: int = 3

    def check(self) -> ValidationSettings:
        """Check the values.

        Returns
        -------
        ValidationSettings
            ``self``.

        Raises
        ------
        ArgumentError
            No horizons.
        ParameterError
            Non-positive horizons, window or tolerance, fewer than one start.
        """
        if not self.horizons:
            raise ArgumentError("horizons must hold at least one horizon")
        for h in self.horizons:
            positive("horizon", h)
        positive("velocity_window", self.velocity_window)
        positive("rtol", self.rtol)
        as_count("starts", self.starts, 1)
        as_count("traces", self.traces, 0)
        return self


@dataclasses.dataclass(frozen=True)
class Validation:
    """Held-out prediction errors of a model (and of the nominal model) (:func:`validate`).

    Attributes
    ----------
    horizons : ndarray, shape (H,)
        Horizons [s].
    error : ndarray, shape (H,)
        Median over the starts of the RMS angle error of the model [rad].
    nominal_error : ndarray, shape (H,) or None
        The same for the nominal model (None when not given).
    errors : ndarray, shape (S, H)
        Per start.
    nominal_errors : ndarray, shape (S, H) or None
        Per start, the nominal model.
    starts : tuple of (str, float)
        Piece name and start time [s] of each start.
    traces : tuple of dict
        For ``settings.traces`` starts spread over the list: ``piece``, ``t`` (K,), ``measured`` (K, n),
        ``predicted`` (K, n) and ``nominal`` (K, n) or None, over the longest horizon.
    """

    horizons: np.ndarray
    error: np.ndarray
    nominal_error: np.ndarray | None
    errors: np.ndarray
    nominal_errors: np.ndarray | None
    starts: tuple[tuple[str, float], ...]
    traces: tuple[dict[str, Any], ...]

    def table(self) -> str:
        """A plain-text table: median prediction error per horizon, model and nominal model.

        Returns
        -------
        str
        """
        pieces = sorted({p for p, _ in self.starts})
        head = f"held-out prediction error (median RMS of the angles [rad], {len(self.starts)} starts on " \
               f"{', '.join(pieces)})"
        lines = [head, f"{'horizon [s]':>12} {'identified':>11} {'nominal':>11}"]
        for k, h in enumerate(self.horizons):
            nom = "" if self.nominal_error is None else f"{self.nominal_error[k]:11.5f}"
            lines.append(f"{h:12.3g} {self.error[k]:11.5f} {nom}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The medians as plain values (horizons, identified, nominal).

        Returns
        -------
        dict
        """
        return {"horizons": self.horizons.tolist(), "identified": self.error.tolist(),
                "nominal": None if self.nominal_error is None else self.nominal_error.tolist(),
                "starts": len(self.starts)}


def _robot(value: Any, name: str) -> CartPendulum:
    if isinstance(value, Parameters):
        return CartPendulum.from_parameters(value)
    return check_robot(value, name)


def _cart_acceleration(piece: Piece, clamped: bool, h: float) -> np.ndarray:
    """The cart acceleration along the piece: 0 (clamped), the recorded input, or the measured position's."""
    if clamped:
        return np.zeros(piece.samples)
    if piece.u is not None:
        return piece.u
    win = max(int(round(0.2 / h)) | 1, 7)
    return savgol_filter(piece.q[:, 0], win, 4, deriv=2, delta=h)


def _starts(pieces: tuple[Piece, ...], settings: ValidationSettings, edge: float) -> list[tuple[Piece, float]]:
    span = max(settings.horizons)
    usable = [(p, p.t[0] + edge, p.t[-1] - span - edge) for p in pieces]
    usable = [(p, a, b) for p, a, b in usable if b > a]
    if not usable:
        raise IdentificationError(f"held-out pieces too short for the longest horizon ({span:g} s): "
                                  f"{', '.join(f'{p.name} ({p.duration:.3g} s)' for p in pieces)}")
    total = sum(b - a for _, a, b in usable)
    out = []
    for p, a, b in usable:
        k = max(1, int(round(settings.starts * (b - a) / total)))
        out += [(p, float(t0)) for t0 in np.linspace(a, b, k)]
    return out


def _predict(model: CartPendulum, t: np.ndarray, acc: np.ndarray, eta0: np.ndarray, eta_dot0: np.ndarray,
             rtol: float) -> np.ndarray | None:
    """Link angles of ``model`` at ``t`` from ``(eta0, eta_dot0)`` under the cart acceleration (linear in time)."""
    n = model.n_links

    def rhs(s: float, x: np.ndarray) -> np.ndarray:
        u = float(np.interp(s, t, acc))
        return np.concatenate([x[n:], model.internal_dynamics(x[:n], x[n:], u)])

    sol = solve_ivp(rhs, (t[0], t[-1]), np.concatenate([eta0, eta_dot0]), method="DOP853", t_eval=t, rtol=rtol,
                    atol=rtol)
    return sol.y[:n].T if sol.success else None


def validate(model: CartPendulum | Parameters, record: Record, nominal: CartPendulum | Parameters | None = None,
             settings: ValidationSettings | None = None) -> Validation:
    """Prediction error of ``model`` on the held-out pieces of ``record`` at the horizons, against ``nominal``'s.

    Parameters
    ----------
    model : CartPendulum or Parameters
        The identified model.
    record : tripend_pin.records.Record
        The record; its held-out pieces (``record.held_out``) are used.
    nominal : CartPendulum or Parameters, optional
        The nominal model, for comparison.
    settings : ValidationSettings, optional

    Returns
    -------
    Validation

    Raises
    ------
    ArgumentError
        A model that is not a robot or parameter set, ``record`` not a Record, bad settings.
    IdentificationError
        No held-out pieces, pieces too short for the longest horizon, a record of another
        link count, or no start that both models could simulate.
    """
    s = (ValidationSettings() if settings is None else settings)
    if not isinstance(s, ValidationSettings):
        raise ArgumentError(f"settings must be a ValidationSettings, got {type(s).__name__}")
    s.check()
    robot = _robot(model, "model")
    ref = None if nominal is None else _robot(nominal, "nominal")
    if not isinstance(record, Record):
        raise ArgumentError(f"record must be a tripend_pin.records.Record, got {type(record).__name__}")
    if record.n_links != robot.n_links:
        raise IdentificationError(f"the record has {record.n_links} links, the model {robot.n_links}")
    pieces = record.validation_pieces
    if not pieces:
        raise IdentificationError("the record has no held-out pieces to validate on (name them: held_out)")
    horizons = np.asarray(sorted(s.horizons), float)
    errs: list[list[float]] = []
    nerrs: list[list[float]] = []
    starts: list[tuple[str, float]] = []
    traces: list[dict[str, Any]] = []
    plan = _starts(pieces, s, s.velocity_window)
    keep = set(np.linspace(0, len(plan) - 1, s.traces).round().astype(int).tolist()) if s.traces else set()
    for index, (piece, t0) in enumerate(plan):
        h = piece.duration / (piece.samples - 1)
        win = max(int(round(s.velocity_window / h)) | 1, 7)
        Q = savgol_filter(piece.q[:, 1:], win, 4, axis=0)
        V = piece.v[:, 1:] if piece.v is not None else savgol_filter(piece.q[:, 1:], win, 4, deriv=1, delta=h, axis=0)
        k0 = int(np.searchsorted(piece.t, t0))
        k1 = int(np.searchsorted(piece.t, piece.t[k0] + horizons[-1] * (1 + 1e-9), side="right"))
        t = piece.t[k0:k1]
        acc = _cart_acceleration(piece, record.clamped, h)[k0:k1]
        measured = piece.q[k0:k1, 1:]
        preds = [_predict(m, t, acc, Q[k0], V[k0], s.rtol) for m in ((robot,) if ref is None else (robot, ref))]
        if any(p is None for p in preds):
            continue
        rows = []
        for pred in preds:
            assert pred is not None
            sq = np.mean((pred - measured) ** 2, axis=1)
            rows.append([float(np.sqrt(np.mean(sq[: int(np.searchsorted(t - t[0], hz * (1 + 1e-9), "right"))])))
                         for hz in horizons])
        errs.append(rows[0])
        if ref is not None:
            nerrs.append(rows[1])
        starts.append((piece.name, float(piece.t[k0])))
        if index in keep:
            traces.append({"piece": piece.name, "t": t, "measured": measured, "predicted": preds[0],
                           "nominal": preds[1] if ref is not None else None})
    if not errs:
        raise IdentificationError("no start of the held-out pieces could be simulated")
    E = np.asarray(errs).reshape(-1, len(horizons))
    NE = np.asarray(nerrs).reshape(-1, len(horizons)) if ref is not None else None
    return Validation(horizons, np.median(E, axis=0), None if NE is None else np.median(NE, axis=0), E, NE,
                      tuple(starts), tuple(traces))
