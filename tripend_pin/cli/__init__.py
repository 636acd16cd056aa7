"""Command line interface: ``tripend <subcommand> --help``.

Subcommands: ``info``, ``demo``, ``transitions``, ``design`` (:mod:`~tripend_pin.cli.design`),
``simulate``, ``robustness`` (:mod:`~tripend_pin.cli.simulate`), ``commission``, ``identify``
(:mod:`~tripend_pin.cli.rig`), ``replay``, ``plot`` (:mod:`~tripend_pin.cli.files`), ``export``,
``compare`` (:mod:`~tripend_pin.cli.target`); what they share is in :mod:`~tripend_pin.cli.common`.
Errors are printed as one line on stderr with exit code 2 (no traceback).  The subcommands import
what they need when they run, so ``--help`` starts quickly.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ..errors import TripendError
from . import design, files, rig, simulate, target

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2 (as for the package's errors)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``tripend`` argument parser (its manoeuvre choices come from :data:`tripend_pin.design.MANEUVERS`).

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = _Parser(prog="tripend", description="Triple (n-link) pendulum on a cart with Pinocchio.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for group in (design, simulate, rig, files, target):
        group.add_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tripend`` console script; returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments without the program name; ``None`` reads ``sys.argv``.

    Returns
    -------
    int
        0 on success (and for ``--help``), 2 for a usage error or a package error
        (:class:`~tripend_pin.errors.TripendError`, ``OSError``, ``ValueError``:
        printed as one ``tripend: error:`` line on stderr), 130 when interrupted.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2), already printed as one line
        return int(exc.code or 0)
    try:
        return int(args.func(args) or 0)
    except TripendError as exc:
        print(f"tripend: error: {exc}".splitlines()[0], file=sys.stderr)
        return 2
    except (OSError, ValueError) as exc:
        print(f"tripend: error: {exc}".splitlines()[0], file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tripend: interrupted", file=sys.stderr)
        return 130

