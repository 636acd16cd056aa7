"""What the subcommands share: robot options, argument types, the design options, output."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import ArgumentError

__all__ = ["say", "robot_from_args", "read_params", "add_robot_options", "duration_arg", "directions_arg",
           "sequence_durations", "auto_options", "add_search_options", "floats_arg", "impulse_arg"]


def say(msg: str) -> None:
    """Print one line of a subcommand's output at once (flushed: progress shows in pipes and logs).

    Parameters
    ----------
    msg : str
    """
    print(msg, flush=True)


def robot_from_args(args: argparse.Namespace) -> Any:
    """The robot of ``--urdf``, ``--params`` or ``--preset`` (:func:`add_robot_options`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    CartPendulum

    Raises
    ------
    ArgumentError
        Both ``--urdf`` and ``--params``, or an unreadable parameter file.
    """
    from ..model import CartPendulum
    from ..parameters import Parameters

    if getattr(args, "params", None):
        if getattr(args, "urdf", None):
            raise ArgumentError("give either --urdf or --params, not both")
        return CartPendulum.from_parameters(read_params(args.params))
    if getattr(args, "urdf", None):
        return CartPendulum.from_urdf(args.urdf)
    return CartPendulum.from_parameters(Parameters.preset(getattr(args, "preset", "adjusted")))


def read_params(path: Path) -> Any:
    """A :class:`~tripend_pin.parameters.Parameters` JSON file (``tripend identify -o``).

    Parameters
    ----------
    path : Path

    Returns
    -------
    Parameters

    Raises
    ------
    ArgumentError
        The file cannot be read or is not JSON.
    ParameterError
        Non-physical values.
    """
    import json

    from ..parameters import Parameters

    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ArgumentError(f"cannot read parameter file {path}: {exc}") from exc
    return Parameters.from_dict(data)


def add_robot_options(p: argparse.ArgumentParser) -> None:
    """Add ``--urdf``, ``--preset`` and ``--params`` to a subcommand's parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
    """
    p.add_argument("--urdf", type=Path, help="load the robot from this URDF instead of the bundled default")
    p.add_argument("--preset", default="adjusted", choices=["adjusted", "experimental"],
                   help="parameter preset of the bundled robot (default: adjusted)")
    p.add_argument("--params", type=Path, help="parameter JSON file (e.g. from 'tripend identify'): the robot is "
                   "regenerated from it (takes precedence over --preset)")


def duration_arg(text: str) -> float | str:
    """A duration [s] or ``auto`` (searched): an argparse type.

    Parameters
    ----------
    text : str

    Returns
    -------
    float or str
    """
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a duration in seconds or 'auto', got {text!r}") from exc


def directions_arg(text: str) -> list[float] | str:
    """Turning directions ``-1,1,..`` or ``auto``: an argparse type.

    Parameters
    ----------
    text : str

    Returns
    -------
    list of float or str
    """
    return text if text == "auto" else floats_arg(text)


def sequence_durations(robot: Any, args: argparse.Namespace) -> str | None:
    """``--durations``: ``report`` (the catalogue's only) or ``auto`` (searched); by default the catalogue's on the
    bundled robot (the search where they fail) and ``auto`` on any other.

    Parameters
    ----------
    robot : CartPendulum
    args : argparse.Namespace

    Returns
    -------
    str or None
        ``"report"``, ``"auto"`` or None (:func:`tripend_pin.design.full_sequence`'s ``durations``).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    from ..model import CartPendulum, check_robot

    check_robot(robot)
    choice = getattr(args, "durations", None)
    if choice is None:  # the catalogue's (the search where they fail) on the bundled robot, searched on others
        return None if robot.urdf_hash == CartPendulum.default().urdf_hash else "auto"
    return str(choice)


def auto_options(args: argparse.Namespace) -> Any:
    """The automatic design's options of ``--cache`` / ``--no-cache``.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    AutoOptions
    """
    from ..design.search.options import AutoOptions

    cache = getattr(args, "cache", None)
    return AutoOptions(cache=False if getattr(args, "no_cache", False) else cache)


def add_search_options(p: argparse.ArgumentParser) -> None:
    """Add ``--durations``, ``--cache`` and ``--no-cache`` to a subcommand's parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
    """
    p.add_argument("--durations", choices=["report", "auto"],
                   help="sequence: the catalogue's durations (report) or every phase searched (auto); "
                        "default: report on the bundled robot, auto on any other")
    p.add_argument("--cache", type=Path, help="design cache folder (default: $TRIPEND_CACHE or ~/.cache/tripend-pin)")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the design cache")


def floats_arg(text: str) -> list[float]:
    """Comma-separated numbers: an argparse type.

    Parameters
    ----------
    text : str

    Returns
    -------
    list of float
    """
    try:
        return [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from exc


def impulse_arg(text: str) -> tuple[float, list[float]]:
    """``T:P0,P1,...`` -> (time, generalised impulse in absolute coordinates): an argparse type.

    Parameters
    ----------
    text : str

    Returns
    -------
    tuple of (float, list of float)
    """
    try:
        t, p = text.split(":")
        return float(t), [float(v) for v in p.split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"impulse must look like 'TIME:P0,P1,...', got {text!r}") from exc
