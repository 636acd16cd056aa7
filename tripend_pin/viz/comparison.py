"""The replay of a recorded run beside its design: two pendulums on one track, the design translucent."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._io import atomic_write_text
from .._validate import positive
from ..comparison import RunComparison
from ..errors import ArgumentError
from .animation import RobotAnimation, animate

__all__ = ["comparison_animation", "write_comparison_html"]


def comparison_animation(cmp: RunComparison, *, fps: float = 30.0, speed: float = 1.0) -> RobotAnimation:
    """The recorded run (solid, with its measured force) and the design (translucent) as one animation.

    Parameters
    ----------
    cmp : RunComparison
        From :func:`tripend_pin.comparison.compare_run`.
    fps : float, optional
        Animation frames per second of playback.
    speed : float, optional
        Playback speed factor.

    Returns
    -------
    RobotAnimation
        Frames over the run's samples inside the design (design time).

    Raises
    ------
    ArgumentError
        ``cmp`` is not a RunComparison or holds fewer than two samples.
    """
    if not isinstance(cmp, RunComparison):
        raise ArgumentError(f"cmp must be a RunComparison, got {type(cmp).__name__}")
    if cmp.t.size < 2:
        raise ArgumentError("a replay needs at least two samples of the run inside the design")
    force = cmp.force if bool(np.all(np.isfinite(cmp.force))) else None  # a log without the force: no arrow
    return animate(cmp.sequence.robot, cmp.t, cmp.x, force=force, ghost=cmp.reference, fps=positive("fps", fps),
                   speed=positive("speed", speed))


def write_comparison_html(cmp: RunComparison, path: str | Path, *, fps: float = 30.0, speed: float = 1.0) -> Path:
    """Write a standalone HTML replay of the recorded run beside its design (:func:`comparison_animation`).

    Parameters
    ----------
    cmp : RunComparison
    path : str or Path
        The output file, written atomically.
    fps, speed : float, optional
        As :func:`comparison_animation`.

    Returns
    -------
    Path
        The file written.
    """
    anim = comparison_animation(cmp, fps=fps, speed=speed)
    return atomic_write_text(Path(path), anim.html())
