"""The filtered link rows of one piece of a record, in either form, with the friction columns (:func:`filtered_rows`).

The two forms and their filters are described in :mod:`tripend_pin.identification` and
:mod:`~tripend_pin.identification.regressors`; the columns are the base parameters
``[h, I]``, the viscous friction ``d`` and, with ``settings.friction == "coulomb"``, the
Coulomb friction ``c`` (its regressor the smoothed sign ``tanh(v / v_eps)`` of each joint's
relative velocity, :mod:`tripend_pin.parameters`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import savgol_filter

from ..errors import IdentificationError
from ..model import CartPendulum, check_robot
from ..parameters import COULOMB_SMOOTHING
from .regressors import acceleration_rows, convolve_rows, momentum_signals, smoothing_kernel
from .settings import IdentificationSettings

__all__ = ["filtered_rows"]


def filtered_rows(gen: CartPendulum, qr: np.ndarray, u: np.ndarray, h: float,
                  settings: IdentificationSettings) -> tuple[np.ndarray, np.ndarray, int]:
    """The link rows of one uniformly sampled piece in the settings' form.

    Parameters
    ----------
    gen : CartPendulum
        The generated model (:meth:`CartPendulum.from_parameters`) whose joint coordinates ``qr`` are.
    qr : ndarray, shape (N, nq)
        The piece's joint positions (relative coordinates, unwrapped).
    u : ndarray, shape (N,)
        Applied cart acceleration [m/s^2] (used with ``cart_acceleration="input"``).
    h : float
        Sample interval [s].
    settings : IdentificationSettings
        Form, filters, stride and friction model.

    Returns
    -------
    Phi : ndarray, shape (R, n, 3 n) or (R, n, 4 n)
        Rows of ``Phi [h, I, d(, c)] = 0``.
    idx : ndarray of int, shape (R,)
        The samples of the rows.
    correlated : int
        Rows over which the errors of the rows are correlated (the filters' support).

    Raises
    ------
    ArgumentError
        ``gen`` not a robot.
    IdentificationError
        A piece too short for the filters.
    """
    check_robot(gen, "gen")
    rows_of = _momentum_rows if settings.method == "momentum" else _acceleration_rows
    return rows_of(gen, qr, u, h, settings)


def _odd_window(seconds: float, h: float, polyorder: int) -> int:
    """Savitzky-Golay window [samples]: odd, at least ``polyorder + 2``."""
    return max(int(round(seconds / h)) | 1, (polyorder + 2) | 1)


def _momentum_rows(gen: CartPendulum, qr: np.ndarray, u: np.ndarray, h: float,
                   s: IdentificationSettings) -> tuple[np.ndarray, np.ndarray, int]:
    """Filtered momentum-form rows ``(R, n, 3 n or 4 n)``, the samples used and the rows over which errors correlate."""
    n, N = gen.n_links, len(qr)
    wv = _odd_window(s.velocity_window, h, s.polyorder)
    F, dF = smoothing_kernel(s.filter_width, h)
    m = len(F) // 2
    stride = max(1, m // 20) if s.stride is None else s.stride
    idx = np.arange(m + wv, N - m - wv, stride)
    if len(idx) < 10 * n:
        raise IdentificationError(f"record too short: {N} samples, the filter (2 x {m} + 1) and velocity "
                                  f"({wv}) windows need at least {2 * (m + wv) + 10 * n * stride}")
    Q = savgol_filter(qr, wv, s.polyorder, axis=0)
    V = savgol_filter(qr, wv, s.polyorder, deriv=1, delta=h, axis=0)
    if s.cart_acceleration == "input":
        vc = np.concatenate([[0.0], np.cumsum(u[:-1]) * h])  # u held over each sample (the servo's command)
        V[:, 0] = vc + float(np.mean(V[wv:-wv, 0] - vc[wv:-wv]))
    P, E = momentum_signals(gen, Q, V)
    friction = convolve_rows(qr[:, 1:], dF, idx)  # F * v = F' * q
    rows = convolve_rows(P, dF, idx) + convolve_rows(E, F, idx)
    coulomb = convolve_rows(_smoothed_sign(V[:, 1:]), F, idx) if s.coulomb else None
    return _with_friction(rows, friction, coulomb), idx, int(math.ceil((2 * m + wv) / stride))


def _smoothed_sign(V: np.ndarray) -> np.ndarray:
    """``tanh(v / v_eps)``: the Coulomb friction's regressor (:mod:`tripend_pin.parameters`)."""
    return np.tanh(V * (1.0 / COULOMB_SMOOTHING))


def _with_friction(rows: np.ndarray, viscous: np.ndarray, coulomb: np.ndarray | None) -> np.ndarray:
    """The rows ``(R, n, 2 n)`` with the friction columns: ``d`` (``viscous`` (R, n)), then ``c`` if given."""
    eye = np.eye(rows.shape[1])
    cols = [rows, np.einsum("rj,jk->rjk", viscous, eye)]
    if coulomb is not None:
        cols.append(np.einsum("rj,jk->rjk", coulomb, eye))
    return np.concatenate(cols, axis=2)


def _acceleration_rows(gen: CartPendulum, qr: np.ndarray, u: np.ndarray, h: float,
                       s: IdentificationSettings) -> tuple[np.ndarray, np.ndarray, int]:
    """Savitzky-Golay acceleration-form rows ``(R, n, 3 n or 4 n)``, the samples used, the rows errors correlate."""
    N = len(qr)
    win = _odd_window(s.window, h, s.polyorder)
    if N < 3 * win:
        raise IdentificationError(f"record too short: {N} samples, the filter window of {win} samples "
                                  f"needs at least {3 * win}")
    Q, V, Acc = (savgol_filter(qr, win, s.polyorder, deriv=k, delta=h, axis=0) for k in (0, 1, 2))
    if s.cart_acceleration == "input":
        Acc[:, 0] = savgol_filter(u, win, s.polyorder)
    stride = max(1, win // 30) if s.stride is None else s.stride
    idx = np.arange(win, N - win, stride)
    rows = acceleration_rows(gen, Q[idx], V[idx], Acc[idx])
    Phi = _with_friction(rows, V[idx, 1:], _smoothed_sign(V[idx, 1:]) if s.coulomb else None)
    return Phi, idx, int(math.ceil(win / stride))
