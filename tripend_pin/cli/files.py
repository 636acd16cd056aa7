"""Subcommands on trajectory files: ``replay``, ``plot``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # imported when the subcommand runs (a quick start for --help)
    from ..trajio import Saveable
from .common import say

__all__ = ["cmd_replay", "plot_file", "cmd_plot", "add_parsers"]


def cmd_replay(args: argparse.Namespace) -> int:
    """``tripend replay``: replay a trajectory file in meshcat (live server, or an HTML file with ``--html``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from .. import trajio, viz

    obj = trajio.load(args.file)
    if args.html:
        rep = viz.replay(obj, speed=args.speed, html=args.html, fps=args.fps, trace=not args.no_trace,
                         show_force=not args.no_force, serve=False, open_browser=args.open)
        say(f"wrote {rep.html}")
        return 0
    rep = viz.replay(obj, speed=args.speed, fps=args.fps, trace=not args.no_trace, show_force=not args.no_force,
                     open_browser=args.open)
    if args.no_wait:
        rep.close()
        return 0
    rep.serve_forever()
    return 0


def plot_file(obj: Saveable, out: Path, name: str) -> list[Path]:
    """Write the figures of a loaded trajectory file into ``out``; returns the paths.

    Parameters
    ----------
    obj : Maneuver, ManeuverSequence or SimulationRecord
        A loaded :class:`~tripend_pin.design.Maneuver`,
        :class:`~tripend_pin.design.ManeuverSequence` or
        :class:`~tripend_pin.trajio.SimulationRecord`.
    out : Path
        Output folder.
    name : str
        File name prefix (``<name>_links.png``, ``<name>_cart.png`` and, for a
        sequence, ``<name>_overview.png``).

    Returns
    -------
    list of Path
        The files written.
    """
    from ..design.results.sequence import ManeuverSequence
    from ..figures import trajectory as ft
    from ..trajio import SimulationRecord

    robot = obj.robot
    force = obj.force if isinstance(obj, SimulationRecord) else obj.forces(obj.t)
    phases = [(p.name, p.start, p.end) for p in obj.phases] if isinstance(obj, ManeuverSequence) else None
    paths = list(ft.plot_trajectory(obj.t, obj.x, out, name=name, u=obj.u, force=force, phases=phases,
                                    limits=robot.parameters))
    if phases is not None:
        paths.append(ft.plot_overview(obj.t, obj.x, out / f"{name}_overview.png", u=obj.u, force=force, phases=phases))
    return paths


def cmd_plot(args: argparse.Namespace) -> int:
    """``tripend plot``: write the figures of a trajectory file (:func:`plot_file`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from .. import trajio

    obj = trajio.load(args.file)
    for p in plot_file(obj, Path(args.out), Path(args.file).stem):
        say(f"wrote {p}")
    return 0


def add_parsers(sub: Any) -> None:
    """Add the ``replay``, ``plot`` subcommands to ``sub``.

    Parameters
    ----------
    sub : argparse subparsers action
        The subparsers of :func:`tripend_pin.cli.build_parser`.
    """
    p = sub.add_parser("replay", help="replay a trajectory file in meshcat (live server or standalone HTML)")
    p.add_argument("file", type=Path)
    p.add_argument("--speed", type=float, default=1.0, help="playback speed factor")
    p.add_argument("--html", type=Path, help="write a standalone HTML file instead of serving")
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--no-trace", action="store_true", help="hide the trace of the top link's tip")
    p.add_argument("--no-force", action="store_true", help="hide the cart force arrow")
    p.add_argument("--no-wait", action="store_true", help="start the server, print the URL and exit (tests)")
    p.add_argument("--open", action="store_true", help="open the page (or the HTML file) in the default browser")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("plot", help="write PNG figures of a trajectory file")
    p.add_argument("file", type=Path)
    p.add_argument("-o", "--out", type=Path, default=Path("figures"), help="output folder (default: ./figures)")
    p.set_defaults(func=cmd_plot)
