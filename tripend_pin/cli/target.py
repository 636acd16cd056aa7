"""Subcommands to the real-time target and back: ``export``, ``compare``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import say

__all__ = ["add_parsers", "cmd_export", "cmd_compare"]


def cmd_export(args: argparse.Namespace) -> int:
    """``tripend export``: write a design's stabilising controller as Simulink tables, CSV or C.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from ..export import controller_export, load_design, write_export

    exp = controller_export(load_design(args.file), rate=args.rate)
    files = write_export(exp, args.format, args.out)
    say(f"{len(exp.phases)} phases, {len(exp.controllers)} controllers, {exp.duration:.6g} s at {exp.rate:g} Hz")
    for f in files:
        say(f"wrote {f}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """``tripend compare``: a recorded closed-loop run against its design, per phase.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from .. import viz
    from .._io import atomic_write_text, json_dumps
    from ..comparison import compare_run, read_run
    from ..export import load_design
    from ..figures.comparison import plot_comparison

    seq = load_design(args.design)
    run = read_run(args.run, seq.robot, args.format)
    cmp = compare_run(seq, run.t, run.x, run.force, start=args.start)
    say(f"run start in the design: {cmp.start:.6g} s ({cmp.aligned_by}); {cmp.t.size} samples")
    say(cmp.summary_table())
    out = Path(args.out)
    written = [atomic_write_text(out / "comparison.json", json_dumps(cmp.as_dict(), indent=1, nonfinite_as_null=True))]
    if not args.no_figures:
        written += plot_comparison(cmp, out)
    if not args.no_html:
        written.append(viz.write_comparison_html(cmp, out / "comparison.html"))
    for f in written:
        say(f"wrote {f}")
    return 0


def add_parsers(sub: Any) -> None:
    """Add the ``export`` and ``compare`` subcommands to ``sub`` (an argparse subparsers action).

    Parameters
    ----------
    sub : argparse subparsers action
        The subparsers of :func:`tripend_pin.cli.build_parser`.
    """
    from ..export import FORMATS

    p = sub.add_parser("export", help="export a design's stabilising controller (Simulink .mat, CSV tables or C)")
    p.add_argument("file", type=Path, help="a trajectory file of a sequence or a manoeuvre (tripend design)")
    p.add_argument("--format", required=True, choices=FORMATS, help="mat: Simulink lookup tables; csv: the same "
                   "tables as CSV; c: a C99 header and source with tripend_control()")
    p.add_argument("-o", "--out", type=Path, required=True, help="output folder (new, empty or a previous export)")
    p.add_argument("--rate", type=_positive, default=1000.0, help="control rate of the tables [Hz] (default 1000)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("compare", help="compare a recorded closed-loop run with its design, phase by phase")
    p.add_argument("run", type=Path, help="the run's record (.npz of tripend, or a rig file with --format)")
    p.add_argument("design", type=Path, help="the trajectory file of the design the run followed")
    p.add_argument("--format", type=Path, help="record description (TOML or JSON) of the rig's file layout")
    p.add_argument("--start", type=float, help="run time at which the design starts [s] (default: found from the "
                   "first phase's motion)")
    p.add_argument("-o", "--out", type=Path, default=Path("tripend-compare"),
                   help="output folder of the figures, the replay and comparison.json (default: tripend-compare)")
    p.add_argument("--no-figures", action="store_true", help="do not write PNG figures")
    p.add_argument("--no-html", action="store_true", help="do not write the replay HTML")
    p.set_defaults(func=cmd_compare)


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value
