"""The transition matrix figure and the files of the transition catalogue.

:func:`plot_matrix` draws the ``2^n x 2^n`` matrix of a
:class:`~tripend_pin.design.transition_table.TransitionTable` (start equilibrium per row,
goal per column), coloured by duration or peak cart acceleration, with infeasible
designs hatched and failures crossed.  :func:`write_catalog` writes the whole
catalogue to a folder: ``transitions.json``, ``transitions.md``, one trajectory file
``<start>-<goal>.npz`` per design (replayable with ``tripend replay``), the figure
and, with a tour run, ``tour.npz`` and a standalone replay ``tour.html``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .._io import atomic_write_text, json_dumps, save_figure
from ..closed_loop import SequenceRun
from ..design.assemblies.transition_table import TransitionTable
from ..design.search.transitions import equilibria
from ..errors import ArgumentError
from ..trajio import SimulationRecord, save

__all__ = ["plot_matrix", "write_catalog", "QUANTITIES"]

#: What the matrix can be coloured by: row attribute and colour-bar label.
QUANTITIES = {"duration": ("duration", "duration T [s]"),
              "peak_acceleration": ("peak_acceleration", "peak |u| [m/s^2]")}


def plot_matrix(table: TransitionTable, path: str | Path, quantity: str = "duration") -> Path:
    """The transition matrix as a PNG: rows start, columns goal, cells coloured by ``quantity``.

    Parameters
    ----------
    table : TransitionTable
        The catalogue.
    path : str or Path
        Output PNG (written atomically).
    quantity : {"duration", "peak_acceleration"}, optional
        Cell colour (default the duration).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ArgumentError
        ``table`` not a TransitionTable or an unknown ``quantity``.
    """
    if not isinstance(table, TransitionTable):
        raise ArgumentError(f"table must be a TransitionTable, got {type(table).__name__}")
    if quantity not in QUANTITIES:
        raise ArgumentError(f"quantity must be one of {tuple(QUANTITIES)}, got {quantity!r}")
    attr, label = QUANTITIES[quantity]
    names = equilibria(table.n_links)
    k = len(names)
    M = np.full((k, k), np.nan)
    index = {e: i for i, e in enumerate(names)}
    for r in table.rows:
        if r.success:
            M[index[r.start], index[r.goal]] = getattr(r, attr)
    size = 1.0 + 0.75 * k
    fig = Figure(figsize=(size + 1.5, size))
    ax = fig.add_subplot()
    im = ax.imshow(np.ma.masked_invalid(M), cmap="viridis")
    fig.colorbar(im, ax=ax, label=label)
    for r in table.rows:
        i, j = index[r.start], index[r.goal]
        if not r.success:
            ax.text(j, i, "x", ha="center", va="center", color="red", fontsize=14, fontweight="bold")
            continue
        text = f"{getattr(r, attr):.1f}"
        if not r.feasible:
            ax.add_patch(_hatch(fig, i, j))
            text += "!"
        if not (r.closed_loop_error <= 1e-3) and not math.isnan(r.closed_loop_error):
            text += "*"
        if r.boundary_error > 1e-6:
            text += "v"
        ax.text(j, i, text, ha="center", va="center", color="white", fontsize=7)
    for i in range(k):
        ax.text(i, i, "-", ha="center", va="center", color="grey")
    ax.set_xticks(range(k), names, rotation=90, fontfamily="monospace")
    ax.set_yticks(range(k), names, fontfamily="monospace")
    ax.set_xlabel("goal")
    ax.set_ylabel("start")
    c = table.counts()
    ax.set_title(f"{c['designed']}/{c['total']} designed, {c['verified']} verified (1e-6), {c['feasible']} feasible, "
                 f"{c['stabilised']} stabilised"
                 "\nx: no design, !: outside the limits, *: closed loop > 1e-3, v: forward integration > 1e-6",
                 fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path, 110)


def _hatch(fig: Any, i: int, j: int) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((j - 0.5, i - 0.5), 1.0, 1.0, fill=False, hatch="///", edgecolor="red", linewidth=0.0)


def write_catalog(table: TransitionTable, out: str | Path, tour: SequenceRun | None = None) -> dict[str, Path]:
    """Write the catalogue: JSON, Markdown, one ``.npz`` per design, the figures and the tour.

    Parameters
    ----------
    table : TransitionTable
        The catalogue (with its manoeuvres).
    out : str or Path
        Output folder (created).
    tour : SequenceRun, optional
        A simulated tour (:func:`tripend_pin.transitions_catalog.run_tour`): written as
        ``tour.npz`` (simulation record) and a standalone replay ``tour.html``.

    Returns
    -------
    dict of str to Path
        ``"json"``, ``"markdown"``, ``"figure"``, ``"figure_acceleration"``, ``"tour_html"``,
        ``"tour"`` (the last two with a tour) and one entry per transition name.

    Raises
    ------
    ArgumentError
        ``table`` not a TransitionTable, or ``tour`` not a SequenceRun.
    """
    if not isinstance(table, TransitionTable):
        raise ArgumentError(f"table must be a TransitionTable, got {type(table).__name__}")
    if tour is not None and not isinstance(tour, SequenceRun):
        raise ArgumentError(f"tour must be a SequenceRun, got {type(tour).__name__}")
    from ..viz import write_html

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    for name, m in sorted(table.maneuvers.items()):
        files[name] = save(m, folder / f"{name}.npz")
    files["json"] = atomic_write_text(folder / "transitions.json",
                                      json_dumps(table.as_dict(), indent=1, nonfinite_as_null=True))
    c = table.counts()
    md = (f"# Transitions ({table.n_links} links)\n\n{c['designed']}/{c['total']} designed, {c['verified']} verified "
          f"(forward-integration boundary error <= 1e-6), {c['feasible']} feasible, "
          f"{c['stabilised']} stabilised (closed-loop end error <= 1e-3); wall time {table.wall_time:.0f} s.\n\n"
          + table.markdown() + "\n")
    files["markdown"] = atomic_write_text(folder / "transitions.md", md)
    files["figure"] = plot_matrix(table, folder / "transitions.png", "duration")
    files["figure_acceleration"] = plot_matrix(table, folder / "transitions_acceleration.png", "peak_acceleration")
    if tour is not None:
        res = tour.result
        record = SimulationRecord(tour.sequence.robot, res.t, res.x, res.u, res.force,
                                  info={"phases": [p.as_dict() for p in tour.phases], "final_error": tour.final_error})
        files["tour"] = save(record, folder / "tour.npz")
        files["tour_html"] = write_html(tour.sequence.robot, res.t, res.x, folder / "tour.html", force=res.force)
    return files
