"""Subcommands of the rig pipeline: ``commission``, ``identify``."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from ..errors import ArgumentError
from .common import add_robot_options, floats_arg, read_params, robot_from_args, say

__all__ = ["cmd_identify", "cmd_commission", "add_parsers"]


def cmd_identify(args: argparse.Namespace) -> int:
    """``tripend identify``: identify the link parameters from record files and write them as JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: 0 (nothing is written when the identification fails).
    """
    import dataclasses

    from .._io import atomic_write_text, json_dumps
    from ..figures.validation import plot_validation
    from ..identification import IdentificationSettings, identify_record
    from ..records import RecordFormat, read_record

    robot = robot_from_args(args)
    fmt = RecordFormat() if args.record_format is None else RecordFormat.from_file(args.record_format)
    if args.held_out:
        fmt = dataclasses.replace(fmt, held_out=tuple(args.held_out))
    rec = read_record(args.records, fmt)
    settings = IdentificationSettings(masses=None if args.masses is None else tuple(args.masses),
                                      anchor_link=args.anchor_link, anchor_com=args.anchor_com,
                                      filter_width=args.filter_width, friction=args.friction, refine=args.refine)
    held = f", held out {', '.join(rec.held_out)}" if rec.held_out else ""
    say(f"{len(rec.pieces)} piece(s), {rec.samples} samples{', clamped cart' if rec.clamped else ''}{held}")
    fitted = identify_record(robot, rec, settings)
    result, check = fitted.identification, fitted.validation
    say(fitted.summary())
    say(result.table())
    out = Path(args.out)
    atomic_write_text(out, json_dumps(result.parameters.to_dict(), indent=2) + "\n")
    say(f"saved {out}")
    if check is not None:
        say(check.table())
        summary = {**check.to_dict(), "held_out": list(rec.held_out), "active": list(result.active),
                   "distance": result.distance, "friction": fitted.friction, "compared": fitted.compared,
                   "refined": fitted.refined}
        report = atomic_write_text(out.with_name(out.stem + "_validation.json"), json_dumps(summary, indent=2) + "\n")
        figure = plot_validation(check, out.with_name(out.stem + "_validation.png"))
        say(f"saved {report}, {figure}")
    else:
        say("no held-out pieces: not validated (record several pieces, or name them with --held-out)")
    return 0


def cmd_commission(args: argparse.Namespace) -> int:
    """``tripend commission``: excite, identify, redesign and stabilise a plant (:func:`tripend_pin.rig.commission`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: 0 when the plant kept the redesigned orbit, 1 when not (results are
        written either way); a failed stage raises and nothing is written.
    """
    from .._io import atomic_write_text, json_dumps
    from ..identification import IdentificationSettings, write_record
    from ..model import CartPendulum
    from ..rig import RigSettings, commission, nominal_loop
    from ..rig_study import study_plants

    robot = robot_from_args(args)
    if (args.plant_params is None) == (args.plant_seed is None):
        raise ArgumentError("give either --plant-params FILE or --plant-seed N (with --plant-spread S)")
    if args.plant_params is not None:
        plant = CartPendulum.from_parameters(read_params(args.plant_params))
    else:
        plant = robot.with_parameters(**study_plants(robot, args.plant_spread, args.plant_seed + 1, seed=0)[-1])
    ids = IdentificationSettings(masses=None if args.masses is None else tuple(args.masses), anchor_com=args.anchor_com)
    settings = RigSettings(duration=args.duration, identification=ids, auto=args.auto, periods=args.periods)
    t0 = time.perf_counter()
    say(f"commissioning {plant.parameters.name!r} against the model {robot!r} ...")
    res = commission(plant, robot, settings)
    say(res.identification.table())
    summary = res.summary()
    if args.compare:
        nominal = nominal_loop(plant, robot, settings)
        summary["nominal"] = {"success": nominal.success, "reason": nominal.verdict.reason,
                              "end_angle_error": nominal.verdict.angle_error}
    summary["seconds"] = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_record(out / "record.csv", res.record.t, res.record.u, res.record.y)
    atomic_write_text(out / "params.json", json_dumps(res.parameters.to_dict(), indent=2) + "\n")
    atomic_write_text(out / "summary.json", json_dumps(summary, indent=2, nonfinite_as_null=True) + "\n")
    say(f"design {res.design} (period {res.orbit.duration:.4g} s); {'success' if res.success else 'FAILED'}: "
         f"{summary['reason']}, end angle error {res.end_error:.3g} rad; wrote {out}/summary.json, params.json, "
         f"record.csv")
    return 0 if res.success else 1


def add_parsers(sub: Any) -> None:
    """Add the ``commission``, ``identify`` subcommands to ``sub``.

    Parameters
    ----------
    sub : argparse subparsers action
        The subparsers of :func:`tripend_pin.cli.build_parser`.
    """
    p = sub.add_parser("commission", help="rig pipeline on a plant: excite, identify, redesign, stabilise (EKF)")
    add_robot_options(p)
    p.add_argument("--plant-params", dest="plant_params", type=Path, help="the plant's parameter JSON file")
    p.add_argument("--plant-seed", dest="plant_seed", type=int,
                   help="instead: plant N of the rig study's draws (a, m, J, d spread, seed 0)")
    p.add_argument("--plant-spread", dest="plant_spread", type=float, default=0.05,
                   help="--plant-seed: relative spread (default 0.05)")
    p.add_argument("--masses", type=floats_arg, help="weighed link masses [kg] (default: the model's)")
    p.add_argument("--anchor-com", dest="anchor_com", type=float, help="the top link's a [m] (default: the model's)")
    p.add_argument("--duration", type=float, default=40.0, help="excitation length [s] (default 40)")
    p.add_argument("--auto", choices=["infeasible", "failed", "off"], default="infeasible",
                   help="when to fall back to the automatic orbit design (default infeasible)")
    p.add_argument("--periods", type=int, default=5, help="simulated periods (default 5)")
    p.add_argument("--compare", action="store_true", help="also run the nominal controller on the plant")
    p.add_argument("--out", type=Path, required=True, help="folder for summary.json, params.json, record.csv")
    p.set_defaults(func=cmd_commission)

    p = sub.add_parser("identify", help="identify the link parameters from record files (CSV, .mat, .npz)")
    add_robot_options(p)
    p.add_argument("records", nargs="+", type=Path,
                   help="record files (.csv, .mat, .npz); several form one record of pieces (docs/rig.md)")
    p.add_argument("--format", dest="record_format", type=Path,
                   help="record description, TOML or JSON (default: the project's CSV t,u,x_c,phi_1..phi_n)")
    p.add_argument("--held-out", dest="held_out", action="append",
                   help="a piece kept for validation: name or pattern, repeatable (default: the last fifth)")
    p.add_argument("-o", "--out", type=Path, default=Path("params.json"), help="parameter JSON (default params.json)")
    p.add_argument("--masses", type=floats_arg, help="weighed link masses m_1,...,m_n [kg] (default: the robot's)")
    p.add_argument("--anchor-link", dest="anchor_link", type=int, default=-1,
                   help="link (0-based, -1 = top) whose CoM distance fixes the scale (default -1)")
    p.add_argument("--anchor-com", dest="anchor_com", type=float,
                   help="that link's CoM distance a [m] (default: the robot's)")
    p.add_argument("--filter-width", dest="filter_width", type=float, default=0.2,
                   help="half-width of the identification's smoothing kernel [s] (default 0.2)")
    p.add_argument("--friction", choices=("auto", "viscous", "coulomb"), default="auto",
                   help="joint friction model: viscous, viscous + Coulomb, or auto (default): the one that "
                        "predicts the held-out pieces better")
    p.add_argument("--no-refine", dest="refine", action="store_false",
                   help="keep the equation-error fit (default: refined by the simulation error when that predicts "
                        "the held-out pieces better)")
    p.set_defaults(func=cmd_identify)
