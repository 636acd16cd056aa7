"""Inline display in a Jupyter notebook: :func:`show` (a replay) and :func:`show_figure` (a figure).

Both need IPython.
"""

from __future__ import annotations

import base64
import html as htmllib
import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .._validate import as_count
from ..errors import ArgumentError, MissingDependencyError
from ..model import CartPendulum
from .animation import RobotAnimation, animation_of

__all__ = ["show", "show_figure"]


# ---------------------------------------------------------------------------------------- Jupyter
def _ipython_display() -> Any:
    """``IPython.display``, or a :class:`MissingDependencyError` saying what to install."""
    try:
        from IPython import display
    except ImportError as exc:
        raise MissingDependencyError(
            "inline display needs IPython (it comes with Jupyter): pip install ipython, or use "
            "viz.write_html / viz.replay outside a notebook"
        ) from exc
    return display


def show(obj: Any, *, robot: CartPendulum | None = None, speed: float = 1.0, fps: float = 30.0, trace: bool = True,
         show_force: bool = True, height: int = 480, package_dirs: Sequence[str | Path] | None = None) -> Any:
    """Display the standalone replay inline in a Jupyter notebook (no server, no network).

    The page is the one :func:`write_html` writes (:meth:`RobotAnimation.html`,
    meshcat's viewer embedded), placed in an ``<iframe srcdoc=...>``, so the
    notebook keeps working offline and the replay stays in the saved notebook.

    Parameters
    ----------
    obj : object or RobotAnimation
        What :func:`replay` accepts (``.t``, ``.x``, optionally ``.robot``,
        ``.force`` or ``.u``), or an animation from :func:`animate`.
    robot : CartPendulum, optional
        Robot to draw (overrides ``obj.robot``).
    speed : float
        Playback speed factor.
    fps : float
        Animation frames per second of playback.
    trace : bool
        Draw the path of the top link's tip.
    show_force : bool
        Draw the cart force arrow.
    height : int
        Height of the inline view [px]; it takes the cell's full width.
    package_dirs : sequence of path, optional
        Extra folders to resolve ``package://`` mesh file names.

    ``robot``, ``speed``, ``fps``, ``trace``, ``show_force`` and ``package_dirs``
    are as in :func:`replay` and ignored for a ``RobotAnimation``.

    Returns
    -------
    IPython.display.HTML
        Shows itself as the last expression of a cell (or pass it to
        ``IPython.display.display``); its ``.data`` is the ``<iframe>`` HTML.

    Raises
    ------
    MissingDependencyError
        If IPython is not installed.
    ParameterError
        ``height`` is not an integer >= 1.
    ArgumentError, ShapeError, NonFiniteError, URDFError
        As :func:`replay`.
    """
    display = _ipython_display()
    pixels = as_count("height", height, 1)
    if isinstance(obj, RobotAnimation):
        anim = obj
    else:
        anim = animation_of(obj, robot, speed=speed, fps=fps, trace=trace, show_force=show_force,
                             package_dirs=package_dirs)
    page = htmllib.escape(anim.html(), quote=True)
    # sandbox: the page's scripts run in an opaque origin, without access to the notebook's page
    return display.HTML(f'<div class="tripend-replay"><iframe sandbox="allow-scripts" srcdoc="{page}" '
                        f'title="tripend-pin replay" style="width: 100%; height: {pixels}px; border: 0;">'
                        '</iframe></div>')


def show_figure(figure: Any, *, dpi: int = 110) -> Any:
    """Display figures inline in a Jupyter notebook.

    The package's figure functions (:mod:`tripend_pin.figures.trajectory`,
    :mod:`tripend_pin.figures.ceic`) write PNG files and return their paths;
    they draw on a bare :class:`matplotlib.figure.Figure`, which Jupyter shows
    only as text.  This embeds the images in the notebook.

    Parameters
    ----------
    figure : matplotlib Figure, path, or sequence of them
        A figure (rendered to PNG at ``dpi``) or the path of a PNG file, or
        several (e.g. the list :func:`tripend_pin.figures.trajectory.plot_trajectory` returns).
    dpi : int
        Resolution of rendered figures [dots per inch].

    Returns
    -------
    IPython.display.Image or IPython.display.HTML
        The image of one figure; for several, one HTML block with each image embedded.

    Raises
    ------
    MissingDependencyError
        If IPython is not installed.
    ArgumentError
        For something that is neither a figure nor the path of a file.
    """
    display = _ipython_display()
    items = list(figure) if isinstance(figure, (list, tuple)) else [figure]
    if not items:
        raise ArgumentError("show_figure needs at least one figure or PNG path")
    dots = as_count("dpi", dpi, 1)
    images = []
    for item in items:
        if hasattr(item, "savefig"):
            buf = io.BytesIO()
            item.savefig(buf, format="png", dpi=dots)
            images.append(buf.getvalue())
        elif isinstance(item, (str, Path)) and Path(item).is_file():
            images.append(Path(item).read_bytes())
        else:
            raise ArgumentError(f"show_figure needs matplotlib figures or paths of PNG files, got {item!r}")
    if len(images) == 1:
        return display.Image(data=images[0], format="png")
    tags = "".join(f'<img src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}" '
                   'style="display: block; max-width: 100%;"/>' for png in images)
    return display.HTML(f"<div>{tags}</div>")
