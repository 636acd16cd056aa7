"""Figures of a CEIC simulation, like the report's figures 3.1-3.3.

:func:`ceic_figures` re-evaluates the controller along the recorded states
(:meth:`tripend_pin.control.CEIC.trace`) and writes four PNGs: the cart against
its reference, every joint against its BEM target (fig. 3.1), the BEM error per
joint on a log scale (fig. 3.2) and the phase portraits (fig. 3.3).  Figures are
drawn on :class:`matplotlib.figure.Figure` with the Agg canvas (pyplot is never
touched) and written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .._io import save_figure
from ..control.ceic import CEIC, CEICTrace
from ..errors import ShapeError

__all__ = ["ceic_figures", "plot_bem_tracking", "plot_bem_errors", "plot_phase_portraits", "plot_cart_tracking"]

_DPI = 110


def _save(fig: Figure, path: str | Path) -> Path:
    return save_figure(fig, path, _DPI)


def _axes(n: int, title: str) -> tuple[Figure, list[Any]]:
    fig = Figure(figsize=(8.0, 2.2 * n + 0.6))
    axes = [fig.add_subplot(n, 1, i + 1) for i in range(n)]
    fig.suptitle(title)
    return fig, axes


def plot_cart_tracking(t: np.ndarray, X: np.ndarray, trace: CEICTrace, path: str | Path) -> Path:
    """Cart position against the reference ``x_d`` and the tracking error; returns the PNG path.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    X : ndarray, shape (N, nx)
        States at ``t``.
    trace : CEICTrace
        The controller's trace at the same samples (:meth:`tripend_pin.control.CEIC.trace`).
    path : str or Path
        PNG file to write (atomically).

    Returns
    -------
    Path
        ``path``.
    """
    fig, (a0, a1) = _axes(2, "CEIC: cart tracking")
    a0.plot(t, trace.targets[:, 0], "k--", label="x_d")
    a0.plot(t, X[:, 0], label="x_c")
    a0.set_ylabel("position [m]")
    a0.legend(loc="upper right")
    a1.plot(t, X[:, 0] - trace.targets[:, 0])
    a1.set_ylabel("x_c - x_d [m]")
    a1.set_xlabel("t [s]")
    fig.tight_layout()
    return _save(fig, Path(path))


def plot_bem_tracking(t: np.ndarray, X: np.ndarray, trace: CEICTrace, path: str | Path) -> Path:
    """Each joint angle with its BEM target ``r_i`` (report fig. 3.1); returns the PNG path.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    X : ndarray, shape (N, nx)
        States at ``t``.
    trace : CEICTrace
        The controller's trace at the same samples (:meth:`tripend_pin.control.CEIC.trace`).
    path : str or Path
        PNG file to write (atomically).

    Returns
    -------
    Path
        ``path``.
    """
    n = trace.targets.shape[1] - 1
    fig, axes = _axes(n, "CEIC: joints and their balance equilibria")
    for i, ax in enumerate(axes):
        ax.plot(t, trace.targets[:, i + 1], "k--", label=f"BEM target r_{i + 1}")
        ax.plot(t, X[:, i + 1], label=f"theta_{i + 1}")
        ax.set_ylabel("[rad]")
        ax.legend(loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return _save(fig, Path(path))


def plot_bem_errors(t: np.ndarray, X: np.ndarray, trace: CEICTrace, path: str | Path) -> Path:
    """``|theta_i - r_i|`` per joint on a log scale (report fig. 3.2); returns the PNG path.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    X : ndarray, shape (N, nx)
        States at ``t``.
    trace : CEICTrace
        The controller's trace at the same samples (:meth:`tripend_pin.control.CEIC.trace`).
    path : str or Path
        PNG file to write (atomically).

    Returns
    -------
    Path
        ``path``.
    """
    err = np.abs(trace.bem_errors(X))
    fig = Figure(figsize=(8.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    for i in range(err.shape[1]):
        ax.semilogy(t, np.maximum(err[:, i], 1e-12), label=f"|theta_{i + 1} - r_{i + 1}|")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("BEM error [rad]")
    ax.set_title("CEIC: errors with respect to the BEM")
    ax.legend(loc="lower right")
    fig.tight_layout()
    return _save(fig, Path(path))


def plot_phase_portraits(X: np.ndarray, n_links: int, path: str | Path, settle_index: int = 0) -> Path:
    """Phase portrait ``(theta_i, theta_i')`` of every joint (report fig. 3.3); returns the PNG path.

    Samples before ``settle_index`` (the transient) are drawn light grey.

    Parameters
    ----------
    X : ndarray, shape (N, nx)
        States.
    n_links : int
        Number of links (one portrait each).
    path : str or Path
        PNG file to write (atomically).
    settle_index : int, optional
        First sample of the settled part.

    Returns
    -------
    Path
        ``path``.
    """
    nq = n_links + 1
    fig = Figure(figsize=(4.0 * n_links, 4.0))
    for i in range(n_links):
        ax = fig.add_subplot(1, n_links, i + 1)
        ax.plot(X[:settle_index + 1, i + 1], X[:settle_index + 1, nq + i + 1], color="0.75", lw=0.8)
        ax.plot(X[settle_index:, i + 1], X[settle_index:, nq + i + 1], lw=1.0)
        ax.set_xlabel(f"theta_{i + 1} [rad]")
        ax.set_ylabel(f"theta_{i + 1}' [rad/s]")
    fig.suptitle("CEIC: phase portraits")
    fig.tight_layout()
    return _save(fig, Path(path))


def ceic_figures(result: Any, controller: CEIC, folder: str | Path, *, prefix: str = "ceic",
                 stride: int = 10, settle_time: float = 20.0) -> list[Path]:
    """Write the CEIC figures of a simulation into ``folder``.

    Parameters
    ----------
    result : SimulationResult or any object with ``t`` (N,) and ``x`` (N, nx)
    controller : CEIC
        The controller that was simulated (its reference and gains; its BEM
        warm starts are reset).
    folder : str or Path
    prefix : str
        File name prefix: ``{prefix}_cart.png``, ``_bem.png``, ``_bem_errors.png``, ``_phase.png``.
    stride : int
        Use every ``stride``-th sample (the BEM is re-solved at each one).
    settle_time : float
        Start of the settled part of the phase portraits [s].

    Returns
    -------
    list of Path, length 4

    Raises
    ------
    ShapeError
        ``result.t`` is not (N,) with N >= 2, or ``result.x`` is not (N, nx).
    """
    t = np.asarray(result.t, dtype=float)
    X = np.asarray(result.x, dtype=float)
    if t.ndim != 1 or X.shape != (t.size, controller.robot.nx) or t.size < 2:
        raise ShapeError(f"result must have t (N,) and x (N, {controller.robot.nx}) with N >= 2, "
                         f"got {t.shape} and {X.shape}")
    stride = max(1, int(stride))
    t, X = t[::stride], X[::stride]
    trace = controller.trace(t, X)
    folder = Path(folder)
    settle = int(np.searchsorted(t, settle_time))
    settle = min(settle, t.size - 1)
    return [
        plot_cart_tracking(t, X, trace, folder / f"{prefix}_cart.png"),
        plot_bem_tracking(t, X, trace, folder / f"{prefix}_bem.png"),
        plot_bem_errors(t, X, trace, folder / f"{prefix}_bem_errors.png"),
        plot_phase_portraits(X, controller.robot.n_links, folder / f"{prefix}_phase.png", settle),
    ]
