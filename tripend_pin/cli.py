"""Command line interface: ``tripend <subcommand> --help``.

Subcommands: ``info``, ``demo``, ``design``, ``transitions``, ``simulate``, ``identify``, ``robustness``,
``replay``, ``plot``, ``export``, ``compare``.
Errors are printed as one line on stderr with exit code 2 (no traceback).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .errors import ArgumentError, TripendError

if TYPE_CHECKING:  # the subcommands import what they need when they run (a quick start for --help)
    from .trajio import Saveable

__all__ = ["main", "build_parser"]


def _say(msg: str) -> None:
    print(msg, flush=True)


def _robot(args: argparse.Namespace):
    from .model import CartPendulum
    from .parameters import Parameters

    if getattr(args, "params", None):
        if getattr(args, "urdf", None):
            raise ArgumentError("give either --urdf or --params, not both")
        return CartPendulum.from_parameters(_read_params(args.params))
    if getattr(args, "urdf", None):
        return CartPendulum.from_urdf(args.urdf)
    return CartPendulum.from_parameters(Parameters.preset(getattr(args, "preset", "adjusted")))


def _read_params(path: Path):
    """A :class:`~tripend_pin.parameters.Parameters` JSON file (``tripend identify -o``)."""
    import json

    from .parameters import Parameters

    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ArgumentError(f"cannot read parameter file {path}: {exc}") from exc
    return Parameters.from_dict(data)


def _add_robot_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--urdf", type=Path, help="load the robot from this URDF instead of the bundled default")
    p.add_argument("--preset", default="adjusted", choices=["adjusted", "experimental"],
                   help="parameter preset of the bundled robot (default: adjusted)")
    p.add_argument("--params", type=Path, help="parameter JSON file (e.g. from 'tripend identify'): the robot is "
                   "regenerated from it (takes precedence over --preset)")


def _duration(text: str) -> float | str:
    """A duration [s] or ``auto`` (searched)."""
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a duration in seconds or 'auto', got {text!r}") from exc


def _directions_arg(text: str) -> list[float] | str:
    return text if text == "auto" else _floats(text)


def _sequence_durations(robot, args: argparse.Namespace) -> str | None:
    """``--durations``: the catalogue's (report) or ``auto``; default auto for any robot but the bundled one."""
    from .model import CartPendulum

    choice = getattr(args, "durations", None)
    if choice is None:
        choice = "report" if robot.urdf_hash == CartPendulum.default().urdf_hash else "auto"
    return None if choice == "report" else "auto"


def _auto_options(args: argparse.Namespace):
    from .design.search.options import AutoOptions

    cache = getattr(args, "cache", None)
    return AutoOptions(cache=False if getattr(args, "no_cache", False) else cache)


def _add_search_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--durations", choices=["report", "auto"],
                   help="sequence: the catalogue's durations (report) or every phase searched (auto); "
                        "default: report on the bundled robot, auto on any other")
    p.add_argument("--cache", type=Path, help="design cache folder (default: $TRIPEND_CACHE or ~/.cache/tripend-pin)")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the design cache")


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from exc


def _impulse(text: str) -> tuple[float, list[float]]:
    """``T:P0,P1,...`` -> (time, generalised impulse in absolute coordinates)."""
    try:
        t, p = text.split(":")
        return float(t), [float(v) for v in p.split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"impulse must look like 'TIME:P0,P1,...', got {text!r}") from exc


# ---------------------------------------------------------------- info
def cmd_info(args: argparse.Namespace) -> int:
    """``tripend info``: print :func:`tripend_pin.info.describe` of the robot.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from .info import describe, feasibility_report

    robot = _robot(args)
    print(describe(robot))
    if getattr(args, "feasibility", False):
        print()
        print(feasibility_report(robot, _auto_options(args)))
    return 0


# ---------------------------------------------------------------- design
def _design(robot, name: str, args: argparse.Namespace):
    from .design import MANEUVERS, design

    d = args.duration
    objective = getattr(args, "objective", None)
    if name in MANEUVERS:  # options a manoeuvre does not take (e.g. --guess for entry) are left out
        opts: dict[str, object] = {"guess": args.guess, "directions": args.directions, "objective": objective,
                                   "auto": _auto_options(args)}
        if d == "auto" and name in ("periodic", "entry", "defuse") and args.rate is None:
            opts["theta_dot0"] = "auto"
        elif args.rate is not None:
            opts["theta_dot0"] = [0.0] * (robot.n_links - 1) + [args.rate]
        return MANEUVERS[name].design(robot, d, **opts)
    if name == "sequence":
        from .design.assemblies.sequence import full_sequence
        return full_sequence(robot, cycles=args.cycles, objective=objective,
                             durations=_sequence_durations(robot, args), auto=_auto_options(args))
    missing = [k for k in ("eta0", "eta_dot0", "eta_T", "eta_dot_T") if getattr(args, k) is None]
    if missing or d is None:
        options = ", ".join("--" + m.replace("_", "-") for m in missing)
        raise ArgumentError(f"custom design needs --duration and {options}")
    custom = design(robot, d, args.eta0, args.eta_dot0, args.eta_T, args.eta_dot_T, cart=args.cart,
                    basis=args.basis, guess=args.guess, name="custom")
    if objective is None:
        return custom
    from .design import optimize
    return optimize(custom, objective)


def cmd_design(args: argparse.Namespace) -> int:
    """``tripend design``: design a manoeuvre (or the full sequence) and save it with :func:`tripend_pin.trajio.save`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from . import trajio
    from .design import Maneuver

    robot = _robot(args)
    t0 = time.perf_counter()
    _say(f"designing {args.maneuver} for {robot!r} ...")
    obj = _design(robot, args.maneuver, args)
    _say(f"done in {time.perf_counter() - t0:.2f} s: {obj!r}")
    out = Path(args.out or f"{args.maneuver}.npz")
    settings = {"command": "tripend design " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["design"] else "design"}
    trajio.save(obj, out, settings=settings)
    if isinstance(obj, Maneuver):
        f = obj.feasibility()
        _say(f"peak |u| {f.peak_acceleration:.2f} m/s^2, peak |F| {f.peak_force:.1f} N, cart travel "
             f"[{f.cart_travel[0]:.3f}, {f.cart_travel[1]:.3f}] m, feasible: {f.ok}")
        from .design.search.candidates import exactness
        ok, err, junction = exactness(obj)
        two = "" if np.isnan(junction) else f"; too unstable for that alone, two-sided junction error {junction:.2e}"
        _say(f"forward-simulation boundary error {err:.2e}{two}; confirmed: {ok}")
    _say(f"saved {out}")
    return 0


# ---------------------------------------------------------------- simulate
def _plant(robot, args: argparse.Namespace):
    from .model import CartPendulum
    from .parameters import Parameters

    plant = robot if args.plant_preset is None else CartPendulum.from_parameters(Parameters.preset(args.plant_preset))
    if getattr(args, "plant_params", None):
        plant = CartPendulum.from_parameters(_read_params(args.plant_params))
    if args.mass_scale != 1.0 or args.length_scale != 1.0:
        plant = CartPendulum.from_parameters(plant.parameters.scaled(mass=args.mass_scale, length=args.length_scale))
    return plant


def _sensing(robot, args: argparse.Namespace, input: str) -> dict:
    """``simulate(sensors=, estimator=)`` from ``--sensors rig --estimator ...`` (empty for ``--sensors state``)."""
    if getattr(args, "sensors", "state") == "state":
        return {}
    from .estimation import EKF, LinearKF
    from .sensors import DirtyDerivative, Sensors

    if args.measurement_noise:
        raise ArgumentError("--measurement-noise needs --sensors state (the rig's sensors quantise instead)")
    sensors = Sensors(counts=args.counts, cart_resolution=args.cart_resolution, noise=args.sensor_noise,
                      delay=args.sensor_delay)
    dt = 1.0 / args.rate
    est: object
    if args.estimator == "dirty":
        est = DirtyDerivative(robot, dt, bandwidth=args.bandwidth)
    else:
        est = (EKF if args.estimator == "ekf" else LinearKF)(robot, dt, input=input, sensors=sensors)
    _say(f"sensing: {sensors!r}, estimator {args.estimator}")
    return {"sensors": sensors, "estimator": est}


def cmd_simulate(args: argparse.Namespace) -> int:
    """``tripend simulate``: simulate a saved design under its TV-LQR, or the CEIC, on a (possibly mismatched) plant.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`build_parser`).

    Returns
    -------
    int
        The exit code: 0 when the run succeeded, 1 when it stopped early.
    """
    from . import trajio
    from .simulate import simulate

    if args.controller == "tvlqr":
        if args.file is None:
            raise ArgumentError("simulate --controller tvlqr needs a trajectory FILE (see 'tripend design')")
        from ._validate import as_count
        from .closed_loop import run_sequence, stabilize
        from .control import tvlqr
        from .design import Maneuver, ManeuverSequence

        obj = trajio.load(args.file)
        robot = obj.robot
        if args.params is not None and not _robot(args).parameters.allclose(robot.parameters):
            raise ArgumentError(f"{args.file} was designed for other parameters than --params {args.params}; "
                                f"redesign it with 'tripend design ... --params {args.params}'")
        plant = _plant(robot, args)
        if isinstance(obj, ManeuverSequence):
            if args.sensors != "state":
                raise ArgumentError("--sensors rig simulates a single design file, not a sequence")
            _say(f"stabilising {len(obj.phases)} phases ...")
            run = run_sequence(plant, obj, stabilize(robot, obj), rate=args.rate, input=args.input,
                               process_noise=args.process_noise, measurement_noise=args.measurement_noise,
                               seed=args.seed, impulses=args.impulse)
            res = run.result
            _say(run.summary_table())
        elif isinstance(obj, Maneuver):
            periods = as_count("--periods", args.periods, 1, ArgumentError)
            ctl = tvlqr(robot, obj)
            T = obj.duration * (periods if obj.periodic else 1)
            x0 = obj.state(0.0)
            x0[1:robot.nq] += args.perturb
            res = simulate(plant, ctl, x0, args.duration or T, rate=args.rate, input=args.input,
                           process_noise=args.process_noise, measurement_noise=args.measurement_noise,
                           seed=args.seed, impulses=args.impulse, **_sensing(robot, args, args.input))
            _say(f"max tracking error {res.max_angle_error:.3e} rad, final error "
                 f"{np.max(np.abs(res.final_error)):.3e}")
            if obj.periodic:
                largest = np.max(np.abs(ctl.floquet_multipliers()))
                _say(f"closed-loop Floquet multipliers: largest modulus {largest:.4f}")
        else:
            raise ArgumentError(f"{args.file}: a simulation record cannot be simulated again; give a design file")
    else:
        from .control import CEIC

        robot = _robot(args)
        plant = _plant(robot, args)
        ceic = CEIC(robot)
        res = simulate(plant, ceic, robot.upright_state(), args.duration or 60.0, rate=args.rate, input="force",
                       process_noise=args.process_noise, measurement_noise=args.measurement_noise,
                       seed=args.seed, impulses=args.impulse, **_sensing(robot, args, "force"))
        nq = robot.nq
        ref = np.array([ceic.reference_state(t)[0] for t in res.t])
        _say(f"max |theta| = {np.round(np.max(np.abs(res.x[:, 1:nq]), axis=0), 4).tolist()} rad, "
             f"max cart error {np.max(np.abs(res.x[:, 0] - ref)):.4f} m")
        if args.figures:
            from .figures.ceic import ceic_figures

            for p in ceic_figures(res, ceic, args.figures):
                _say(f"wrote {p}")
    _say(f"{'success' if res.success else 'FAILED'}: {res.message}")
    if args.out:
        rec = trajio.SimulationRecord(plant, res.t, res.x, res.u, res.force,
                                      {"controller": args.controller, "success": res.success, "message": res.message,
                                       "seed": args.seed, "rate": args.rate})
        trajio.save(rec, args.out)
        _say(f"saved {args.out}")
    return 0 if res.success else 1


# ---------------------------------------------------------------- replay / plot
def cmd_replay(args: argparse.Namespace) -> int:
    """``tripend replay``: replay a trajectory file in meshcat (live server, or an HTML file with ``--html``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from . import trajio, viz

    obj = trajio.load(args.file)
    if args.html:
        rep = viz.replay(obj, speed=args.speed, html=args.html, fps=args.fps, trace=not args.no_trace,
                         show_force=not args.no_force, serve=False, open_browser=args.open)
        _say(f"wrote {rep.html}")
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
    from .design.results.sequence import ManeuverSequence
    from .figures import trajectory as ft
    from .trajio import SimulationRecord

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
        The parsed command line (see :func:`build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from . import trajio

    obj = trajio.load(args.file)
    for p in plot_file(obj, Path(args.out), Path(args.file).stem):
        _say(f"wrote {p}")
    return 0


# ---------------------------------------------------------------- robustness
def cmd_robustness(args: argparse.Namespace) -> int:
    """``tripend robustness``: run a Monte-Carlo study (:func:`tripend_pin.robustness.run`) and print its table.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from . import robustness

    settings = robustness.StudySettings(controller=args.controller, sigmas=tuple(args.sigma), plants=args.plants,
                                        seed=args.seed, process_noise=args.process_noise,
                                        measurement_noise=args.measurement_noise, impulse=args.impulse,
                                        input=args.input, horizon=args.horizon,
                                        impulse_limit=not args.no_impulse_limit, sensing=args.sensing)
    study = robustness.run(_robot(args), settings, max_workers=args.workers, progress=True, out=args.out)
    print(study.table())
    if args.out:
        _say(f"wrote results to {args.out}")
    return 0


# ---------------------------------------------------------------- demo
def cmd_demo(args: argparse.Namespace) -> int:
    """``tripend demo``: run :func:`tripend_pin.demo.run_demo`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`build_parser`).

    Returns
    -------
    int
        The exit code: that of :func:`~tripend_pin.demo.run_demo`.
    """
    from .demo import run_demo, run_tour_demo

    if getattr(args, "tour", False):
        return run_tour_demo(_robot(args), Path(args.out), html=not args.no_html, figures=not args.no_figures,
                             say=_say)
    robot = _robot(args)
    return run_demo(robot, Path(args.out), cycles=args.cycles, html=not args.no_html,
                    figures=not args.no_figures, say=_say, durations=_sequence_durations(robot, args),
                    auto=_auto_options(args))


# ---------------------------------------------------------------- transitions
def cmd_transitions(args: argparse.Namespace) -> int:
    """``tripend transitions``: design and stabilise every equilibrium transition, write the catalogue.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`build_parser`).

    Returns
    -------
    int
        The exit code: 0 when every transition was designed and stabilised, 1 otherwise.
    """
    from concurrent.futures import ProcessPoolExecutor

    from ._validate import as_count
    from .errors import DesignError
    from .figures.transitions import write_catalog
    from .transitions_catalog import catalog, run_tour

    robot = _robot(args)
    workers = None if args.workers is None else as_count("--workers", args.workers, 1, ArgumentError)
    t0 = time.perf_counter()
    _say(f"designing all {2 ** robot.n_links * (2 ** robot.n_links - 1)} transitions of {robot!r} ...")
    with ProcessPoolExecutor(max_workers=workers) as pool:
        table = catalog(robot, pool, progress=True)
    c = table.counts()
    _say(f"{c['designed']}/{c['total']} designed, {c['feasible']} feasible, {c['stabilised']} stabilised "
         f"in {time.perf_counter() - t0:.0f} s")
    tour = None
    if not args.no_tour:
        try:
            tour = run_tour(robot, table)
            _say(f"tour: {tour.sequence!r}, final state error {tour.final_error:.2e}")
        except DesignError as exc:
            _say(f"tour not written: {exc}")
    files = write_catalog(table, args.out, tour)
    _say(f"wrote {len(files)} files to {args.out} (transitions.json, transitions.md, transitions.png, ...)")
    return 0 if c["stabilised"] == c["total"] else 1


# ---------------------------------------------------------------- identify
def cmd_identify(args: argparse.Namespace) -> int:
    """``tripend identify``: identify the link parameters from record files and write them as JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`build_parser`).

    Returns
    -------
    int
        The exit code: 0 (nothing is written when the identification fails).
    """
    import dataclasses

    from ._io import atomic_write_text, json_dumps
    from .figures.validation import plot_validation
    from .identification import IdentificationSettings, fit_record, validate
    from .records import RecordFormat, read_record

    robot = _robot(args)
    fmt = RecordFormat() if args.record_format is None else RecordFormat.from_file(args.record_format)
    if args.held_out:
        fmt = dataclasses.replace(fmt, held_out=tuple(args.held_out))
    rec = read_record(args.records, fmt)
    settings = IdentificationSettings(masses=None if args.masses is None else tuple(args.masses),
                                      anchor_link=args.anchor_link, anchor_com=args.anchor_com,
                                      filter_width=args.filter_width)
    held = f", held out {', '.join(rec.held_out)}" if rec.held_out else ""
    _say(f"{len(rec.pieces)} piece(s), {rec.samples} samples{', clamped cart' if rec.clamped else ''}{held}")
    result = fit_record(robot, rec, settings).physical()
    _say(result.table())
    check = validate(result.parameters, rec, robot) if rec.held_out else None
    out = Path(args.out)
    atomic_write_text(out, json_dumps(result.parameters.to_dict(), indent=2) + "\n")
    _say(f"saved {out}")
    if check is not None:
        _say(check.table())
        summary = {**check.to_dict(), "held_out": list(rec.held_out), "active": list(result.active),
                   "distance": result.distance}
        report = atomic_write_text(out.with_name(out.stem + "_validation.json"), json_dumps(summary, indent=2) + "\n")
        figure = plot_validation(check, out.with_name(out.stem + "_validation.png"))
        _say(f"saved {report}, {figure}")
    else:
        _say("no held-out pieces: not validated (record several pieces, or name them with --held-out)")
    return 0


def cmd_commission(args: argparse.Namespace) -> int:
    """``tripend commission``: excite, identify, redesign and stabilise a plant (:func:`tripend_pin.rig.commission`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`build_parser`).

    Returns
    -------
    int
        The exit code: 0 when the plant kept the redesigned orbit, 1 when not (results are
        written either way); a failed stage raises and nothing is written.
    """
    from ._io import atomic_write_text, json_dumps
    from .identification import IdentificationSettings, write_record
    from .model import CartPendulum
    from .rig import RigSettings, commission, nominal_loop
    from .rig_study import study_plants

    robot = _robot(args)
    if (args.plant_params is None) == (args.plant_seed is None):
        raise ArgumentError("give either --plant-params FILE or --plant-seed N (with --plant-spread S)")
    if args.plant_params is not None:
        plant = CartPendulum.from_parameters(_read_params(args.plant_params))
    else:
        plant = robot.with_parameters(**study_plants(robot, args.plant_spread, args.plant_seed + 1, seed=0)[-1])
    ids = IdentificationSettings(masses=None if args.masses is None else tuple(args.masses), anchor_com=args.anchor_com)
    settings = RigSettings(duration=args.duration, identification=ids, auto=args.auto, periods=args.periods)
    t0 = time.perf_counter()
    _say(f"commissioning {plant.parameters.name!r} against the model {robot!r} ...")
    res = commission(plant, robot, settings)
    _say(res.identification.table())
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
    _say(f"design {res.design} (period {res.orbit.duration:.4g} s); {'success' if res.success else 'FAILED'}: "
         f"{summary['reason']}, end angle error {res.end_error:.3g} rad; wrote {out}/summary.json, params.json, "
         f"record.csv")
    return 0 if res.success else 1


# ---------------------------------------------------------------- parser
class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2 (as for the package's errors)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``tripend`` argument parser (its manoeuvre choices come from :data:`tripend_pin.design.MANEUVERS`)."""
    from .design import MANEUVERS, OBJECTIVES

    parser = _Parser(prog="tripend", description="Triple (n-link) pendulum on a cart with Pinocchio.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("info", help="print a summary of the model (parameters, equilibria, linearisation)")
    _add_robot_options(p)
    p.add_argument("--feasibility", action="store_true",
                   help="also run the automatic design of every phase (cached) and report what is feasible")
    p.add_argument("--cache", type=Path, help="design cache folder (default: $TRIPEND_CACHE or ~/.cache/tripend-pin)")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the design cache")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("demo", help="design and simulate the complete sequence, write figures, replay and summary")
    _add_robot_options(p)
    p.add_argument("--out", default="tripend-out", help="output folder (default: tripend-out)")
    p.add_argument("--cycles", type=int, default=5, help="periodic cycles (default 5)")
    p.add_argument("--no-html", action="store_true", help="do not write the standalone replay HTML")
    p.add_argument("--no-figures", action="store_true", help="do not write PNG figures")
    _add_search_options(p)
    p.add_argument("--tour", action="store_true",
                   help="instead: the tour through every equilibrium (transitions and holds), stabilised")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("transitions", help="design and stabilise all transitions between the equilibria")
    _add_robot_options(p)
    p.add_argument("--out", type=Path, default=Path("transitions"), help="output folder (default: transitions)")
    p.add_argument("--workers", type=int, help="process-pool workers (default: one per core)")
    p.add_argument("--no-tour", action="store_true", help="do not simulate and write the tour")
    p.set_defaults(func=cmd_transitions)

    p = sub.add_parser("design", help="design a manoeuvre by BVP and save it")
    _add_robot_options(p)
    p.add_argument("maneuver", choices=[*MANEUVERS, "sequence", "custom"])
    p.add_argument("-o", "--out", type=Path, help="output file (default: MANEUVER.npz)")
    defaults = ", ".join(f"{name} {spec.duration:g}" for name, spec in MANEUVERS.items())
    p.add_argument("--duration", type=_duration,
                   help=f"duration / period [s] or 'auto' (searched) (default: {defaults}; needed for custom)")
    p.add_argument("--rate", type=float, help="periodic, entry, defuse: the orbit's top-link rate [rad/s]")
    _add_search_options(p)
    p.add_argument("--guess", type=float, default=0.01, help="initial guess of all series parameters (default 0.01)")
    p.add_argument("--directions", type=_directions_arg,
                   help="swing manoeuvres: turning direction per link, e.g. -1,-1,-1, or 'auto' (searched)")
    p.add_argument("--cycles", type=int, default=5, help="sequence: periodic cycles")
    p.add_argument("--eta0", type=_floats, help="custom: link angles at t=0 [rad], comma-separated")
    p.add_argument("--eta-dot0", dest="eta_dot0", type=_floats, help="custom: link rates at t=0 [rad/s]")
    p.add_argument("--eta-T", dest="eta_T", type=_floats, help="custom: link angles at t=T [rad]")
    p.add_argument("--eta-dot-T", dest="eta_dot_T", type=_floats, help="custom: link rates at t=T [rad/s]")
    p.add_argument("--cart", type=_floats, default=[0.0, 0.0, 0.0, 0.0], help="custom: x0,v0,xT,vT of the cart")
    p.add_argument("--basis", choices=["sine", "cosine"], default="sine", help="custom: cart series basis")
    p.add_argument("--objective", choices=list(OBJECTIVES),
                   help="re-optimise with spare series terms: least integral of u^2 (effort) or least peak |u|")
    p.set_defaults(func=cmd_design)

    p = sub.add_parser("simulate", help="closed-loop simulation (TV-LQR along a design file, or CEIC tracking)")
    _add_robot_options(p)
    p.add_argument("file", nargs="?", type=Path, help="design file (TV-LQR)")
    p.add_argument("--controller", choices=["tvlqr", "ceic"], default="tvlqr")
    p.add_argument("--plant-preset", choices=["adjusted", "experimental"],
                   help="simulate another parameter set (mismatch)")
    p.add_argument("--mass-scale", type=float, default=1.0, help="scale the plant's link masses (mismatch)")
    p.add_argument("--length-scale", type=float, default=1.0, help="scale the plant's link lengths (mismatch)")
    p.add_argument("--plant-params", dest="plant_params", type=Path,
                   help="simulate the plant of this parameter JSON file (mismatch)")
    p.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz] (default 1000)")
    p.add_argument("--input", choices=["force", "acceleration"], default="force")
    p.add_argument("--periods", type=int, default=5, help="periodic design: periods to simulate")
    p.add_argument("--duration", type=float, help="simulated time [s]")
    p.add_argument("--perturb", type=float, default=0.0, help="initial offset on every link angle [rad]")
    p.add_argument("--process-noise", type=float, default=0.0, help="std of generalised force noise")
    p.add_argument("--measurement-noise", type=float, default=0.0, help="std of state measurement noise")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0: runs are reproducible)")
    p.add_argument("--impulse", type=_impulse, action="append", default=[],
                   help="impulse 'TIME:P0,P1,...' (repeatable)")
    p.add_argument("--figures", type=Path, help="CEIC: write figures into this folder")
    p.add_argument("--sensors", choices=["state", "rig"], default="state",
                   help="the controller gets the true state, or the rig's quantised delayed readings through "
                        "--estimator (default state)")
    p.add_argument("--counts", type=int, default=4096, help="--sensors rig: joint encoder counts (default 4096)")
    p.add_argument("--cart-resolution", dest="cart_resolution", type=float, default=10e-6,
                   help="--sensors rig: cart encoder resolution [m] (default 1e-5)")
    p.add_argument("--sensor-delay", dest="sensor_delay", type=int, default=1,
                   help="--sensors rig: measurement delay [samples] (default 1)")
    p.add_argument("--sensor-noise", dest="sensor_noise", type=float, default=0.0,
                   help="--sensors rig: std of the reading noise before quantisation (default 0)")
    p.add_argument("--estimator", choices=["ekf", "lkf", "dirty"], default="ekf",
                   help="--sensors rig: EKF, linear Kalman filter at upright, or dirty derivative (default ekf)")
    p.add_argument("--bandwidth", type=float, default=60.0, help="--estimator dirty: low-pass [rad/s] (default 60)")
    p.add_argument("-o", "--out", type=Path, help="save the simulation record here")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("robustness", help="Monte-Carlo robustness study (parameter spread, noise, impulses)")
    _add_robot_options(p)
    p.add_argument("--controller", choices=["tvlqr", "ceic"], default="tvlqr",
                   help="periodic orbit under TV-LQR, or CEIC tracking (default tvlqr)")
    p.add_argument("--sigma", type=float, nargs="+", default=[0.0, 0.01, 0.02, 0.05],
                   help="relative parameter standard deviations (default 0 0.01 0.02 0.05)")
    p.add_argument("--plants", type=int, default=50, help="plants per sigma (default 50)")
    p.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
    p.add_argument("--process-noise", type=float, default=0.0)
    p.add_argument("--measurement-noise", type=float, default=0.0)
    p.add_argument("--impulse", type=float, default=0.0, help="one random impulse of this magnitude per plant")
    p.add_argument("--input", choices=["force", "acceleration"], default="force")
    p.add_argument("--horizon", type=float, default=15.0, help="CEIC: simulated time [s]")
    p.add_argument("--no-impulse-limit", action="store_true", help="skip the largest-impulse bisection")
    p.add_argument("--sensing", choices=["state", "ekf"], default="state",
                   help="true state, or the rig's sensors and an EKF on the nominal robot (default state)")
    p.add_argument("--workers", type=int, help="process-pool workers (default: one per core)")
    p.add_argument("-o", "--out", type=Path, help="folder for robustness_<controller>.json/.md/.png")
    p.set_defaults(func=cmd_robustness)

    p = sub.add_parser("commission", help="rig pipeline on a plant: excite, identify, redesign, stabilise (EKF)")
    _add_robot_options(p)
    p.add_argument("--plant-params", dest="plant_params", type=Path, help="the plant's parameter JSON file")
    p.add_argument("--plant-seed", dest="plant_seed", type=int,
                   help="instead: plant N of the rig study's draws (a, m, J, d spread, seed 0)")
    p.add_argument("--plant-spread", dest="plant_spread", type=float, default=0.05,
                   help="--plant-seed: relative spread (default 0.05)")
    p.add_argument("--masses", type=_floats, help="weighed link masses [kg] (default: the model's)")
    p.add_argument("--anchor-com", dest="anchor_com", type=float, help="the top link's a [m] (default: the model's)")
    p.add_argument("--duration", type=float, default=40.0, help="excitation length [s] (default 40)")
    p.add_argument("--auto", choices=["infeasible", "failed", "off"], default="infeasible",
                   help="when to fall back to the automatic orbit design (default infeasible)")
    p.add_argument("--periods", type=int, default=5, help="simulated periods (default 5)")
    p.add_argument("--compare", action="store_true", help="also run the nominal controller on the plant")
    p.add_argument("--out", type=Path, required=True, help="folder for summary.json, params.json, record.csv")
    p.set_defaults(func=cmd_commission)

    p = sub.add_parser("identify", help="identify the link parameters from record files (CSV, .mat, .npz)")
    _add_robot_options(p)
    p.add_argument("records", nargs="+", type=Path,
                   help="record files (.csv, .mat, .npz); several form one record of pieces (docs/rig.md)")
    p.add_argument("--format", dest="record_format", type=Path,
                   help="record description, TOML or JSON (default: the project's CSV t,u,x_c,phi_1..phi_n)")
    p.add_argument("--held-out", dest="held_out", action="append",
                   help="a piece kept for validation: name or pattern, repeatable (default: the last fifth)")
    p.add_argument("-o", "--out", type=Path, default=Path("params.json"), help="parameter JSON (default params.json)")
    p.add_argument("--masses", type=_floats, help="weighed link masses m_1,...,m_n [kg] (default: the robot's)")
    p.add_argument("--anchor-link", dest="anchor_link", type=int, default=-1,
                   help="link (0-based, -1 = top) whose CoM distance fixes the scale (default -1)")
    p.add_argument("--anchor-com", dest="anchor_com", type=float,
                   help="that link's CoM distance a [m] (default: the robot's)")
    p.add_argument("--filter-width", dest="filter_width", type=float, default=0.2,
                   help="half-width of the identification's smoothing kernel [s] (default 0.2)")
    p.set_defaults(func=cmd_identify)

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

    from .cli_export import add_parsers

    add_parsers(sub)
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
