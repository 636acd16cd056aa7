"""Figures of trajectories and simulations, like the report's figures 2.2-2.9.

Every function takes plain arrays (times ``t`` of shape (N,), states ``X`` of
shape (N, nx) in the report's order with absolute angles, optional cart
acceleration ``u`` and cart force ``force``), writes one PNG atomically and
returns its path.  Several phases (manoeuvres) can share one time axis: pass
``phases=[(name, t_start, t_end), ...]`` and their boundaries are marked.

The figures are drawn with :class:`matplotlib.figure.Figure` and the Agg
canvas directly, so importing this module never changes pyplot's backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .._io import save_figure
from .._validate import as_array, positive
from ..errors import ArgumentError, NonFiniteError, ShapeError
from ..parameters import Parameters
from ..state import split_state

__all__ = [
    "plot_links",
    "plot_cart",
    "plot_overview",
    "plot_trajectory",
    "plot_gains",
    "signal_period_change",
    "plot_periodicity_error",
]

Phases = Sequence[tuple[str, float, float]]
_DPI = 110


# ---------------------------------------------------------------------------------------- helpers
def _times(t: Any, name: str = "t") -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ShapeError(f"{name} must have shape (N,) with N >= 2, got shape {t.shape}")
    t = as_array(name, t, t.shape)
    if np.any(np.diff(t) < 0):
        raise ShapeError(f"{name} must be non-decreasing (phases may repeat a boundary time)")
    return t


def _states(X: Any, n: int, name: str = "X") -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[0] != n or X.shape[1] < 4 or X.shape[1] % 2:
        raise ShapeError(f"{name} must have shape ({n}, nx) with an even nx >= 4, got shape {X.shape}")
    return as_array(name, X, X.shape)


def _signal(value: Any, n: int, name: str) -> np.ndarray | None:
    """A per-sample signal of shape (N,) or a zero-order-hold one of shape (N-1,)."""
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 2 and arr.shape[1] == 1:
        arr = arr[:, 0]
    if arr.shape not in ((n,), (n - 1,)):
        raise ShapeError(f"{name} must have shape ({n},) or ({n - 1},), got shape {arr.shape}")
    if np.any(np.isinf(arr)):
        raise NonFiniteError(f"{name} contains inf (NaN marks unknown samples and is drawn as a gap)")
    return arr


def _phases(phases: Phases | None) -> list[tuple[str, float, float]]:
    out = []
    for i, item in enumerate(phases or ()):
        try:
            name, start, end = item
            start, end = float(start), float(end)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"phases[{i}] must be (name, t_start, t_end), got {item!r}") from exc
        if not (np.isfinite(start) and np.isfinite(end) and end > start):
            raise ShapeError(f"phases[{i}] ({name!r}) must have finite t_start < t_end, got {start}, {end}")
        out.append((str(name), start, end))
    return out


def _mark_phases(axes: Sequence[Any], phases: list[tuple[str, float, float]]) -> None:
    for k, (name, start, end) in enumerate(phases):
        for ax in axes:
            if k % 2:
                ax.axvspan(start, end, color="0.93", zorder=0)
            for edge in (start, end):
                ax.axvline(edge, color="0.45", lw=0.8, ls=":", zorder=1)
        top = axes[0]
        top.text(0.5 * (start + end), 1.01, name, transform=top.get_xaxis_transform(), ha="center", va="bottom",
                 fontsize=8, color="0.25")


def _plot_signal(ax: Any, t: np.ndarray, y: np.ndarray, **kw: Any) -> None:
    if y.size == t.size:
        ax.plot(t, y, **kw)
    else:
        ax.step(t[:-1], y, where="post", **kw)


def _save(fig: Figure, path: str | Path) -> Path:
    return save_figure(fig, path, _DPI)


def _limit(ax: Any, value: float | None) -> None:
    if value is not None:
        for s in (-1.0, 1.0):
            ax.axhline(s * value, color="0.3", lw=0.8, ls="--")


def _reference(reference: tuple[Any, Any] | None, nx: int) -> tuple[np.ndarray, np.ndarray] | None:
    if reference is None:
        return None
    try:
        t_ref, X_ref = reference
    except (TypeError, ValueError) as exc:
        raise ShapeError("reference must be a pair (t_ref, X_ref)") from exc
    t_ref = _times(t_ref, "reference t")
    X_ref = _states(X_ref, t_ref.size, "reference X")
    if X_ref.shape[1] != nx:
        raise ShapeError(f"reference X must have {nx} columns like X, got shape {X_ref.shape}")
    return t_ref, X_ref


# ---------------------------------------------------------------------------------------- figures
def plot_links(t: Sequence[float] | np.ndarray, X: Any, path: str | Path, *, phases: Phases | None = None,
               reference: tuple[Any, Any] | None = None, title: str | None = None) -> Path:
    """Link angles (top) and angular rates (bottom) against time (report figs. 2.2a, 2.6, 2.7).

    Parameters
    ----------
    t : array_like, shape (N,)
        Non-decreasing times [s].
    X : array_like, shape (N, nx)
        States ``[x_c, theta_1..n, x_c', theta_1..n']`` (absolute angles, rad).
    path : path
        PNG file to write.
    phases : sequence of (str, float, float), optional
        Named time intervals; boundaries are marked, every other one shaded.
    reference : (t_ref (M,), X_ref (M, nx)), optional
        Drawn dashed (e.g. the BVP design under a closed-loop simulation).
    title : str, optional
        Figure title (default ``"links"``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ShapeError
        ``t`` not (N,) non-decreasing with N >= 2, ``X`` not (N, nx) with an even
        ``nx >= 4``, a malformed ``reference`` or phase.
    NonFiniteError
        NaN or inf in ``t``, ``X`` or ``reference``.
    """
    t = _times(t)
    X = _states(X, t.size)
    ref = _reference(reference, X.shape[1])
    ph = _phases(phases)
    q, v = split_state(X)
    fig = Figure(figsize=(8.0, 5.6), layout="constrained")
    ax_q, ax_v = fig.subplots(2, 1, sharex=True)
    colors = [f"C{i}" for i in range(q.shape[1] - 1)]
    for i in range(1, q.shape[1]):
        ax_q.plot(t, q[:, i], color=colors[i - 1], label=rf"$\vartheta_{i}$")
        ax_v.plot(t, v[:, i], color=colors[i - 1], label=rf"$\dot\vartheta_{i}$")
        if ref is not None:
            qr, vr = split_state(ref[1])
            ax_q.plot(ref[0], qr[:, i], color=colors[i - 1], ls="--", lw=1.0)
            ax_v.plot(ref[0], vr[:, i], color=colors[i - 1], ls="--", lw=1.0)
    ax_q.set_ylabel("angle [rad]")
    ax_v.set_ylabel("rate [rad/s]")
    ax_v.set_xlabel("t [s]")
    for ax in (ax_q, ax_v):
        ax.grid(True, lw=0.4)
        ax.legend(loc="upper left", fontsize=8, ncol=q.shape[1] - 1)
    _mark_phases([ax_q, ax_v], ph)
    fig.suptitle(title or ("links (dashed: reference)" if ref is not None else "links"))
    return _save(fig, path)


def plot_cart(t: Sequence[float] | np.ndarray, X: Any, path: str | Path, *, u: Any = None, force: Any = None,
              phases: Phases | None = None, reference: tuple[Any, Any] | None = None,
              limits: Parameters | None = None, title: str | None = None) -> Path:
    """Cart position, velocity and, when given, acceleration and force (report figs. 2.2b, 2.4b, 2.5b).

    Parameters
    ----------
    t : array_like, shape (N,)
        Non-decreasing times [s].
    X : array_like, shape (N, nx)
        States (absolute angles).
    path : path
        PNG file to write.
    u : array_like, shape (N,) or (N-1,), optional
        Cart acceleration [m/s^2] (shape (N-1,): held constant on each step).
    force : array_like, shape (N,) or (N-1,), optional
        Cart force [N].
    phases : sequence of (str, float, float), optional
        As in :func:`plot_links`.
    reference : (t_ref (M,), X_ref (M, nx)), optional
        Reference cart position and velocity, drawn dashed (as in :func:`plot_links`).
    limits : Parameters, optional
        Draw the track, speed, acceleration and force limits as dashed lines.
    title : str, optional
        Figure title (default ``"cart"``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ShapeError, NonFiniteError
        As :func:`plot_links`; also ``u`` or ``force`` of another shape, or
        containing inf (NaN marks unknown samples, drawn as gaps).
    ArgumentError
        ``limits`` is not a :class:`~tripend_pin.parameters.Parameters`.
    """
    t = _times(t)
    X = _states(X, t.size)
    u = _signal(u, t.size, "u")
    force = _signal(force, t.size, "force")
    ref = _reference(reference, X.shape[1])
    ph = _phases(phases)
    if limits is not None and not isinstance(limits, Parameters):
        raise ArgumentError(f"limits must be a Parameters instance, got {type(limits).__name__}")
    q, v = split_state(X)
    rows = [("position [m]", q[:, 0], "x_max"), ("velocity [m/s]", v[:, 0], "v_max")]
    if u is not None:
        rows.append(("acceleration [m/s²]", u, "u_max"))
    if force is not None:
        rows.append(("force [N]", force, "f_max"))
    fig = Figure(figsize=(8.0, 1.9 * len(rows) + 1.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(rows), 1, sharex=True))
    for k, (ax, (label, y, lim)) in enumerate(zip(axes, rows)):
        _plot_signal(ax, t, y, color="C0")
        if ref is not None and k < 2:
            qr, vr = split_state(ref[1])
            ax.plot(ref[0], (qr if k == 0 else vr)[:, 0], color="C0", ls="--", lw=1.0)
        _limit(ax, getattr(limits, lim) if limits is not None else None)
        ax.set_ylabel(label)
        ax.grid(True, lw=0.4)
    axes[-1].set_xlabel("t [s]")
    _mark_phases(list(axes), ph)
    fig.suptitle(title or "cart")
    return _save(fig, path)


def plot_overview(t: Sequence[float] | np.ndarray, X: Any, path: str | Path, *, u: Any = None, force: Any = None,
                  phases: Phases | None = None, title: str | None = None) -> Path:
    """One figure of a whole run: link angles, cart position, cart acceleration/force (report fig. 2.9).

    Parameters
    ----------
    t : array_like, shape (N,)
        Non-decreasing times [s].
    X : array_like, shape (N, nx)
        States (absolute angles).
    path : path
        PNG file to write.
    u : array_like, shape (N,) or (N-1,), optional
        Cart acceleration [m/s^2] (as in :func:`plot_cart`).
    force : array_like, shape (N,) or (N-1,), optional
        Cart force [N].
    phases : sequence of (str, float, float), optional
        As in :func:`plot_links`.
    title : str, optional
        Figure title (default ``"complete run"``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ShapeError, NonFiniteError
        As :func:`plot_cart`.
    """
    t = _times(t)
    X = _states(X, t.size)
    u = _signal(u, t.size, "u")
    force = _signal(force, t.size, "force")
    ph = _phases(phases)
    q, _ = split_state(X)
    extra = [s for s in ((u, "acceleration [m/s²]"), (force, "force [N]")) if s[0] is not None]
    fig = Figure(figsize=(9.0, 2.0 * (2 + len(extra)) + 1.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(2 + len(extra), 1, sharex=True))
    for i in range(1, q.shape[1]):
        axes[0].plot(t, q[:, i], label=rf"$\vartheta_{i}$")
    axes[0].set_ylabel("angle [rad]")
    axes[0].legend(loc="upper left", fontsize=8, ncol=q.shape[1] - 1)
    axes[1].plot(t, q[:, 0], color="k")
    axes[1].set_ylabel("cart [m]")
    for ax, (y, label) in zip(axes[2:], extra):
        _plot_signal(ax, t, y, color="C3")
        ax.set_ylabel(label)
    for ax in axes:
        ax.grid(True, lw=0.4)
    axes[-1].set_xlabel("t [s]")
    _mark_phases(list(axes), ph)
    fig.suptitle(title or "complete run")
    return _save(fig, path)


def plot_trajectory(t: Sequence[float] | np.ndarray, X: Any, out_dir: str | Path, *, name: str = "trajectory",
                    u: Any = None, force: Any = None, phases: Phases | None = None,
                    reference: tuple[Any, Any] | None = None, limits: Parameters | None = None,
                    title: str | None = None) -> tuple[Path, Path]:
    """Both figures of a trajectory: ``<name>_links.png`` and ``<name>_cart.png`` in ``out_dir``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Non-decreasing times [s].
    X : array_like, shape (N, nx)
        States (absolute angles).
    out_dir : str or Path
        Folder of the two PNG files.
    name : str, optional
        File name prefix.
    u, force : array_like, shape (N,) or (N-1,), optional
        Cart acceleration [m/s^2] and force [N], for :func:`plot_cart`.
    phases : sequence of (str, float, float), optional
        As in :func:`plot_links`.
    reference : (t_ref (M,), X_ref (M, nx)), optional
        Drawn dashed in both figures.
    limits : Parameters, optional
        Limits drawn in the cart figure.
    title : str, optional
        Prefix of both figure titles (``"<title>: links"``, ``"<title>: cart"``).

    Returns
    -------
    (Path, Path)
        The links figure and the cart figure.

    Raises
    ------
    ShapeError, NonFiniteError, ArgumentError
        As :func:`plot_links` and :func:`plot_cart`.
    """
    out = Path(out_dir)
    prefix = f"{title}: " if title else ""
    links = plot_links(t, X, out / f"{name}_links.png", phases=phases, reference=reference, title=prefix + "links")
    cart = plot_cart(t, X, out / f"{name}_cart.png", u=u, force=force, phases=phases, reference=reference,
                     limits=limits, title=prefix + "cart")
    return links, cart


def _gains(K: Any, n: int, name: str = "K") -> np.ndarray:
    K = np.asarray(K, dtype=float)
    if K.ndim == 3 and K.shape[1] == 1:
        K = K[:, 0, :]
    if K.ndim != 2 or K.shape[0] != n:
        raise ShapeError(f"{name} must have shape ({n}, nx) or ({n}, 1, nx), got shape {K.shape}")
    return as_array(name, K, K.shape)


def _labels(labels: Sequence[str] | None, m: int) -> list[str]:
    if labels is None:
        from ..state import state_labels

        return state_labels(m // 2 - 1) if m % 2 == 0 and m >= 4 else [f"k_{i + 1}" for i in range(m)]
    labels = [str(s) for s in labels]
    if len(labels) != m:
        raise ShapeError(f"labels must have {m} entries (one per gain component), got {len(labels)}")
    return labels


def plot_gains(t: Sequence[float] | np.ndarray, K: Any, path: str | Path, *, labels: Sequence[str] | None = None,
               phases: Phases | None = None, title: str | None = None) -> Path:
    """Time-varying feedback gains ``K(t)`` (report fig. 2.3a).

    Parameters
    ----------
    t : array_like, shape (N,)
        Non-decreasing times [s].
    K : array_like, shape (N, nx) or (N, 1, nx)
        Gain row of the single input at each time.
    path : path
        PNG file to write.
    labels : sequence of str, length nx, optional
        Component names (default: the state labels).
    phases : sequence of (str, float, float), optional
        As in :func:`plot_links`.
    title : str, optional
        Figure title (default ``"feedback gains K(t)"``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ShapeError
        ``t`` or ``K`` of the wrong shape, ``labels`` of the wrong length, a malformed phase.
    NonFiniteError
        NaN or inf in ``t`` or ``K``.
    """
    t = _times(t)
    K = _gains(K, t.size)
    names = _labels(labels, K.shape[1])
    ph = _phases(phases)
    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    ax = fig.subplots()
    for i in range(K.shape[1]):
        ax.plot(t, K[:, i], label=names[i], color=f"C{i % 10}", ls="-" if i < 10 else "--")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("gain")
    ax.grid(True, lw=0.4)
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    _mark_phases([ax], ph)
    fig.suptitle(title or "feedback gains K(t)")
    return _save(fig, path)


def signal_period_change(t: Sequence[float] | np.ndarray, K: Any, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Change of a sampled signal over one period: ``e(s) = K(s + T) - K(s)``.

    Not :meth:`tripend_pin.control.TVLQR.periodicity_error`, which runs one more
    backward Riccati period; this compares the samples of one signal ``T`` apart.

    Parameters
    ----------
    t : array_like, shape (N,)
        Non-decreasing times spanning more than one period.
    K : array_like, shape (N, m) or (N, 1, m)
        Samples (e.g. gains); linearly interpolated at ``s + T``.
    period : float
        ``T`` > 0 [s].

    Returns
    -------
    s : ndarray, shape (M,)
        The samples of ``t`` with ``s + T <= t[-1]``.
    error : ndarray, shape (M, m)
    """
    t = _times(t)
    K = _gains(K, t.size)
    T = positive("period", period)
    keep = t + T <= t[-1] + 1e-12 * max(1.0, abs(t[-1]))
    if not np.any(keep):
        raise ShapeError(f"t spans {t[-1] - t[0]} s, less than one period ({T} s)")
    s = t[keep]
    tu, idx = np.unique(t, return_index=True)  # drop repeated boundary times for interpolation
    later = np.column_stack([np.interp(np.minimum(s + T, t[-1]), tu, K[idx, i]) for i in range(K.shape[1])])
    return s, later - K[keep]


def plot_periodicity_error(t: Sequence[float] | np.ndarray, error: Any, path: str | Path, *,
                           labels: Sequence[str] | None = None, title: str | None = None) -> Path:
    """Absolute periodicity error of the gains on a log scale (report fig. 2.3b).

    Parameters
    ----------
    t : array_like, shape (M,)
    error : array_like, shape (M, m)
        For instance the output of :func:`signal_period_change`.
    path : path
        PNG file to write.
    labels : sequence of str, length m, optional
    title : str, optional

    Returns
    -------
    Path
    """
    t = _times(t)
    E = _gains(error, t.size, "error")
    names = _labels(labels, E.shape[1])
    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    ax = fig.subplots()
    floor = 1e-16 * max(1.0, float(np.max(np.abs(E))))
    for i in range(E.shape[1]):
        ax.semilogy(t, np.maximum(np.abs(E[:, i]), floor), label=names[i], color=f"C{i % 10}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|K(t + T) - K(t)|")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    fig.suptitle(title or "periodicity error of the gains")
    return _save(fig, path)
