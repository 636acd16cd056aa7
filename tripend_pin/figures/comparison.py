"""Figures of a recorded run over its design (:class:`tripend_pin.comparison.RunComparison`).

One figure per phase (cart position, link angles, their wrapped errors, cart force:
measured solid, designed dashed) and one of the whole run with the phases marked.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .._io import save_figure
from ..comparison import RunComparison
from ..errors import ArgumentError

__all__ = ["plot_comparison", "plot_phase_comparison"]

_DPI = 110


def _draw(axes: Any, cmp: RunComparison, sel: np.ndarray) -> None:
    n = cmp.sequence.robot.n_links
    t = cmp.t[sel]
    ax_x, ax_q, ax_e, ax_f = axes
    ax_x.plot(t, cmp.x[sel, 0], color="C0", label="measured")
    ax_x.plot(t, cmp.reference[sel, 0], color="C0", ls="--", lw=1.0, label="design")
    for i in range(1, n + 1):
        ax_q.plot(t, cmp.x[sel, i], color=f"C{i}", label=rf"$\vartheta_{i}$")
        ax_q.plot(t, cmp.reference[sel, i], color=f"C{i}", ls="--", lw=1.0)
        ax_e.plot(t, cmp.error[sel, i], color=f"C{i}", lw=1.0, label=rf"$\Delta\vartheta_{i}$")
    if np.any(np.isfinite(cmp.force[sel])):
        ax_f.plot(t, cmp.force[sel], color="C3", label="measured")
    ax_f.plot(t, cmp.design_force[sel], color="C3", ls="--", lw=1.0, label="design")
    ax_x.set_ylabel("cart [m]")
    ax_q.set_ylabel("angle [rad]")
    ax_e.set_ylabel("angle error [rad]")
    ax_f.set_ylabel("force [N]")
    ax_f.set_xlabel("design time [s]")
    for ax in axes:
        ax.grid(True, lw=0.4)
        ax.legend(loc="upper left", fontsize=8, ncol=n + 1)


def plot_phase_comparison(cmp: RunComparison, index: int, path: str | Path) -> Path:
    """Measured over designed for phase ``index`` of ``cmp``: cart, angles, angle errors, force.

    Parameters
    ----------
    cmp : RunComparison
    index : int
        Phase index (into ``cmp.phases``).
    path : path
        PNG file to write.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ArgumentError
        ``index`` outside the phases the run reached.
    """
    if not 0 <= index < len(cmp.phases):
        raise ArgumentError(f"phase index {index} outside 0..{len(cmp.phases) - 1}")
    ph = cmp.phases[index]
    sel = (cmp.t >= ph.start - 1e-12) & (cmp.t <= ph.end + 1e-12)
    fig = Figure(figsize=(8.0, 8.5), layout="constrained")
    _draw(fig.subplots(4, 1, sharex=True), cmp, sel)
    fig.suptitle(f"{ph.name}: measured (solid) over design (dashed); rms angle error {ph.angle_rms:.2e} rad, "
                 f"end error {ph.end_error:.2e}", fontsize=10)
    return save_figure(fig, path, _DPI)


def plot_comparison(cmp: RunComparison, folder: str | Path, prefix: str = "compare") -> list[Path]:
    """The whole run (``{prefix}.png``) and one figure per phase (``{prefix}_<i>_<name>.png``).

    Parameters
    ----------
    cmp : RunComparison
    folder : path
        Folder of the PNG files (created if missing).
    prefix : str, optional
        File name prefix.

    Returns
    -------
    list of Path
        The whole-run figure first.
    """
    folder = Path(folder)
    fig = Figure(figsize=(10.0, 8.5), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    _draw(axes, cmp, np.ones(cmp.t.size, bool))
    for k, ph in enumerate(cmp.phases):
        for ax in axes:
            if k % 2:
                ax.axvspan(ph.start, ph.end, color="0.93", zorder=0)
        axes[0].text(0.5 * (ph.start + ph.end), 1.01, ph.name, transform=axes[0].get_xaxis_transform(),
                     ha="center", va="bottom", fontsize=7, color="0.25")
    fig.suptitle(f"recorded run over design (start {cmp.start:.4g} s, aligned by {cmp.aligned_by}); "
                 f"end error {cmp.end_error:.2e}", fontsize=10)
    out = [save_figure(fig, folder / f"{prefix}.png", _DPI)]
    for i, ph in enumerate(cmp.phases):
        safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", ph.name)
        out.append(plot_phase_comparison(cmp, i, folder / f"{prefix}_{i}_{safe}.png"))
    return out
