"""Figure of a held-out validation: measured and predicted link angles from a few starts (:func:`plot_validation`)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from .._io import save_figure
from ..errors import ArgumentError
from ..identification import Validation

__all__ = ["plot_validation"]

_DPI = 110


def plot_validation(validation: Validation, path: str | Path) -> Path:
    """Measured (solid) and predicted angles, identified (dashed) and nominal (dotted), one panel per start.

    Parameters
    ----------
    validation : Validation
        From :func:`tripend_pin.identification.validate` (its ``traces``).
    path : str or Path
        PNG file to write (atomically).

    Returns
    -------
    Path

    Raises
    ------
    ArgumentError
        ``validation`` not a Validation or without traces.
    """
    if not isinstance(validation, Validation) or not validation.traces:
        raise ArgumentError("validation must be a Validation with traces (ValidationSettings.traces > 0)")
    traces = validation.traces
    fig = Figure(figsize=(8.0, 2.4 * len(traces) + 0.8))
    fig.suptitle("held-out pieces: measured (solid), identified (dashed), nominal (dotted)")
    for i, tr in enumerate(traces):
        ax = fig.add_subplot(len(traces), 1, i + 1)
        t = tr["t"] - tr["t"][0]
        for j in range(tr["measured"].shape[1]):
            (line,) = ax.plot(t, tr["measured"][:, j], lw=1.2, label=f"theta_{j + 1}")
            ax.plot(t, tr["predicted"][:, j], "--", color=line.get_color(), lw=1.2)
            if tr["nominal"] is not None:
                ax.plot(t, tr["nominal"][:, j], ":", color=line.get_color(), lw=1.0)
        ax.set_ylabel("angle [rad]")
        ax.set_title(f"{tr['piece']}, start at {tr['t'][0]:.3g} s", fontsize=9)
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(fontsize=8, ncol=tr["measured"].shape[1], loc="best")
    fig.axes[-1].set_xlabel("time from the start [s]")
    fig.tight_layout()
    return save_figure(fig, path, _DPI)
