"""Subcommands that design: ``info``, ``demo``, ``transitions``, ``design``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ArgumentError
from .common import (
    add_robot_options,
    add_search_options,
    auto_options,
    directions_arg,
    duration_arg,
    floats_arg,
    robot_from_args,
    say,
    sequence_durations,
)

__all__ = ["cmd_info", "cmd_demo", "cmd_transitions", "cmd_design", "add_parsers"]


def cmd_info(args: argparse.Namespace) -> int:
    """``tripend info``: print :func:`tripend_pin.info.describe` of the robot.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from ..info import describe, feasibility_report

    robot = robot_from_args(args)
    print(describe(robot))
    if getattr(args, "feasibility", False):
        print()
        print(feasibility_report(robot, auto_options(args)))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """``tripend demo``: run :func:`tripend_pin.demo.run_demo`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: that of :func:`~tripend_pin.demo.run_demo`.
    """
    from ..demo import run_demo, run_tour_demo

    if getattr(args, "tour", False):
        return run_tour_demo(robot_from_args(args), Path(args.out), html=not args.no_html, figures=not args.no_figures,
                             say=say)
    robot = robot_from_args(args)
    return run_demo(robot, Path(args.out), cycles=args.cycles, html=not args.no_html,
                    figures=not args.no_figures, say=say, durations=sequence_durations(robot, args),
                    auto=auto_options(args))


def cmd_transitions(args: argparse.Namespace) -> int:
    """``tripend transitions``: design and stabilise every equilibrium transition, write the catalogue.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: 0 when every transition was designed and stabilised, 1 otherwise.
    """
    from concurrent.futures import ProcessPoolExecutor

    from .._validate import as_count
    from ..errors import DesignError
    from ..figures.transitions import write_catalog
    from ..transitions_catalog import catalog, run_tour

    robot = robot_from_args(args)
    workers = None if args.workers is None else as_count("--workers", args.workers, 1, ArgumentError)
    t0 = time.perf_counter()
    say(f"designing all {2 ** robot.n_links * (2 ** robot.n_links - 1)} transitions of {robot!r} ...")
    with ProcessPoolExecutor(max_workers=workers) as pool:
        table = catalog(robot, pool, progress=True)
    c = table.counts()
    say(f"{c['designed']}/{c['total']} designed, {c['feasible']} feasible, {c['stabilised']} stabilised "
         f"in {time.perf_counter() - t0:.0f} s")
    tour = None
    if not args.no_tour:
        try:
            tour = run_tour(robot, table)
            say(f"tour: {tour.sequence!r}, final state error {tour.final_error:.2e}")
        except DesignError as exc:
            say(f"tour not written: {exc}")
    files = write_catalog(table, args.out, tour)
    say(f"wrote {len(files)} files to {args.out} (transitions.json, transitions.md, transitions.png, ...)")
    return 0 if c["stabilised"] == c["total"] else 1


def _design(robot, name: str, args: argparse.Namespace):
    from ..design import MANEUVERS, design

    d = args.duration
    objective = getattr(args, "objective", None)
    if name in MANEUVERS:  # options a manoeuvre does not take (e.g. --guess for entry) are left out
        opts: dict[str, object] = {"guess": args.guess, "directions": args.directions, "objective": objective,
                                   "auto": auto_options(args)}
        if d == "auto" and name in ("periodic", "entry", "defuse") and args.rate is None:
            opts["theta_dot0"] = "auto"
        elif args.rate is not None:
            opts["theta_dot0"] = [0.0] * (robot.n_links - 1) + [args.rate]
        return MANEUVERS[name].design(robot, d, **opts)
    if name == "sequence":
        from ..design.assemblies.sequence import full_sequence
        return full_sequence(robot, cycles=args.cycles, objective=objective,
                             durations=sequence_durations(robot, args), auto=auto_options(args))
    missing = [k for k in ("eta0", "eta_dot0", "eta_T", "eta_dot_T") if getattr(args, k) is None]
    if missing or d is None:
        options = ", ".join("--" + m.replace("_", "-") for m in missing)
        raise ArgumentError(f"custom design needs --duration and {options}")
    custom = design(robot, d, args.eta0, args.eta_dot0, args.eta_T, args.eta_dot_T, cart=args.cart,
                    basis=args.basis, guess=args.guess, name="custom")
    if objective is None:
        return custom
    from ..design import optimize
    return optimize(custom, objective)


def cmd_design(args: argparse.Namespace) -> int:
    """``tripend design``: design a manoeuvre (or the full sequence) and save it with :func:`tripend_pin.trajio.save`.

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
    from ..design import Maneuver

    robot = robot_from_args(args)
    t0 = time.perf_counter()
    say(f"designing {args.maneuver} for {robot!r} ...")
    obj = _design(robot, args.maneuver, args)
    say(f"done in {time.perf_counter() - t0:.2f} s: {obj!r}")
    out = Path(args.out or f"{args.maneuver}.npz")
    settings = {"command": "tripend design " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["design"] else "design"}
    trajio.save(obj, out, settings=settings)
    if isinstance(obj, Maneuver):
        f = obj.feasibility()
        say(f"peak |u| {f.peak_acceleration:.2f} m/s^2, peak |F| {f.peak_force:.1f} N, cart travel "
             f"[{f.cart_travel[0]:.3f}, {f.cart_travel[1]:.3f}] m, feasible: {f.ok}")
        from ..design.search.candidates import exactness
        ok, err, junction = exactness(obj)
        two = "" if np.isnan(junction) else f"; too unstable for that alone, two-sided junction error {junction:.2e}"
        say(f"forward-simulation boundary error {err:.2e}{two}; confirmed: {ok}")
    say(f"saved {out}")
    return 0


def add_parsers(sub: Any) -> None:
    """Add the ``info``, ``demo``, ``transitions``, ``design`` subcommands to ``sub``.

    Parameters
    ----------
    sub : argparse subparsers action
        The subparsers of :func:`tripend_pin.cli.build_parser`.
    """
    from ..design import MANEUVERS, OBJECTIVES

    p = sub.add_parser("info", help="print a summary of the model (parameters, equilibria, linearisation)")
    add_robot_options(p)
    p.add_argument("--feasibility", action="store_true",
                   help="also run the automatic design of every phase (cached) and report what is feasible")
    p.add_argument("--cache", type=Path, help="design cache folder (default: $TRIPEND_CACHE or ~/.cache/tripend-pin)")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the design cache")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("demo", help="design and simulate the complete sequence, write figures, replay and summary")
    add_robot_options(p)
    p.add_argument("--out", default="tripend-out", help="output folder (default: tripend-out)")
    p.add_argument("--cycles", type=int, default=5, help="periodic cycles (default 5)")
    p.add_argument("--no-html", action="store_true", help="do not write the standalone replay HTML")
    p.add_argument("--no-figures", action="store_true", help="do not write PNG figures")
    add_search_options(p)
    p.add_argument("--tour", action="store_true",
                   help="instead: the tour through every equilibrium (transitions and holds), stabilised")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("transitions", help="design and stabilise all transitions between the equilibria")
    add_robot_options(p)
    p.add_argument("--out", type=Path, default=Path("transitions"), help="output folder (default: transitions)")
    p.add_argument("--workers", type=int, help="process-pool workers (default: one per core)")
    p.add_argument("--no-tour", action="store_true", help="do not simulate and write the tour")
    p.set_defaults(func=cmd_transitions)

    p = sub.add_parser("design", help="design a manoeuvre by BVP and save it")
    add_robot_options(p)
    p.add_argument("maneuver", choices=[*MANEUVERS, "sequence", "custom"])
    p.add_argument("-o", "--out", type=Path, help="output file (default: MANEUVER.npz)")
    defaults = ", ".join(f"{name} {spec.duration:g}" for name, spec in MANEUVERS.items())
    p.add_argument("--duration", type=duration_arg,
                   help=f"duration / period [s] or 'auto' (searched) (default: {defaults}; needed for custom)")
    p.add_argument("--rate", type=float, help="periodic, entry, defuse: the orbit's top-link rate [rad/s]")
    add_search_options(p)
    p.add_argument("--guess", type=float, default=0.01, help="initial guess of all series parameters (default 0.01)")
    p.add_argument("--directions", type=directions_arg,
                   help="swing manoeuvres: turning direction per link, e.g. -1,-1,-1, or 'auto' (searched)")
    p.add_argument("--cycles", type=int, default=5, help="sequence: periodic cycles")
    p.add_argument("--eta0", type=floats_arg, help="custom: link angles at t=0 [rad], comma-separated")
    p.add_argument("--eta-dot0", dest="eta_dot0", type=floats_arg, help="custom: link rates at t=0 [rad/s]")
    p.add_argument("--eta-T", dest="eta_T", type=floats_arg, help="custom: link angles at t=T [rad]")
    p.add_argument("--eta-dot-T", dest="eta_dot_T", type=floats_arg, help="custom: link rates at t=T [rad/s]")
    p.add_argument("--cart", type=floats_arg, default=[0.0, 0.0, 0.0, 0.0], help="custom: x0,v0,xT,vT of the cart")
    p.add_argument("--basis", choices=["sine", "cosine"], default="sine", help="custom: cart series basis")
    p.add_argument("--objective", choices=list(OBJECTIVES),
                   help="re-optimise with spare series terms: least integral of u^2 (effort) or least peak |u|")
    p.set_defaults(func=cmd_design)
