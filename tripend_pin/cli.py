"""Command line interface: ``tripend <subcommand> --help``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from .errors import TripendError

__all__ = ["main"]


def _robot(args: argparse.Namespace):
    from .model import CartPendulum
    from .parameters import Parameters

    if getattr(args, "urdf", None):
        return CartPendulum.from_urdf(args.urdf)
    return CartPendulum.from_parameters(Parameters.preset(getattr(args, "preset", "adjusted")))


def _add_robot_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--urdf", type=Path, help="load the robot from this URDF instead of the bundled default")
    p.add_argument("--preset", default="adjusted", choices=["adjusted", "experimental"],
                   help="parameter preset of the bundled robot (default: adjusted)")


def cmd_info(args: argparse.Namespace) -> int:
    from .info import describe

    print(describe(_robot(args)))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from .info import describe

    print(describe(_robot(args)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tripend", description="Triple pendulum on a cart (Pinocchio).")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="print a summary of the model (parameters, equilibria, linearisation)")
    _add_robot_options(p)
    p.set_defaults(func=cmd_info)
    p = sub.add_parser("demo", help="run the main demonstration on the bundled robot")
    _add_robot_options(p)
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tripend`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except TripendError as exc:
        print(f"tripend: error: {exc}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as exc:
        print(f"tripend: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tripend: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
