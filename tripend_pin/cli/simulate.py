"""Subcommands that simulate: ``simulate``, ``robustness``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ArgumentError
from .common import add_robot_options, impulse_arg, read_params, robot_from_args, say

__all__ = ["cmd_simulate", "cmd_robustness", "add_parsers"]


def _plant(robot, args: argparse.Namespace):
    from ..model import CartPendulum
    from ..parameters import Parameters

    plant = robot if args.plant_preset is None else CartPendulum.from_parameters(Parameters.preset(args.plant_preset))
    if getattr(args, "plant_params", None):
        plant = CartPendulum.from_parameters(read_params(args.plant_params))
    if args.mass_scale != 1.0 or args.length_scale != 1.0:
        plant = CartPendulum.from_parameters(plant.parameters.scaled(mass=args.mass_scale, length=args.length_scale))
    return plant


def _sensing(robot, args: argparse.Namespace, input: str) -> dict:
    """``simulate(sensors=, estimator=)`` from ``--sensors rig --estimator ...`` (empty for ``--sensors state``)."""
    if getattr(args, "sensors", "state") == "state":
        return {}
    from ..estimation import EKF, LinearKF
    from ..sensors import DirtyDerivative, Sensors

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
    say(f"sensing: {sensors!r}, estimator {args.estimator}")
    return {"sensors": sensors, "estimator": est}


def cmd_simulate(args: argparse.Namespace) -> int:
    """``tripend simulate``: simulate a saved design under its TV-LQR, or the CEIC, on a (possibly mismatched) plant.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: 0 when the run succeeded, 1 when it stopped early.
    """
    from .. import trajio
    from ..simulate import simulate

    if args.controller == "tvlqr":
        if args.file is None:
            raise ArgumentError("simulate --controller tvlqr needs a trajectory FILE (see 'tripend design')")
        from .._validate import as_count
        from ..closed_loop import run_sequence, stabilize
        from ..control import tvlqr
        from ..design import Maneuver, ManeuverSequence

        obj = trajio.load(args.file)
        robot = obj.robot
        if args.params is not None and not robot_from_args(args).parameters.allclose(robot.parameters):
            raise ArgumentError(f"{args.file} was designed for other parameters than --params {args.params}; "
                                f"redesign it with 'tripend design ... --params {args.params}'")
        plant = _plant(robot, args)
        if isinstance(obj, ManeuverSequence):
            if args.sensors != "state":
                raise ArgumentError("--sensors rig simulates a single design file, not a sequence")
            say(f"stabilising {len(obj.phases)} phases ...")
            run = run_sequence(plant, obj, stabilize(robot, obj), rate=args.rate, input=args.input,
                               process_noise=args.process_noise, measurement_noise=args.measurement_noise,
                               seed=args.seed, impulses=args.impulse)
            res = run.result
            say(run.summary_table())
        elif isinstance(obj, Maneuver):
            periods = as_count("--periods", args.periods, 1, ArgumentError)
            ctl = tvlqr(robot, obj)
            T = obj.duration * (periods if obj.periodic else 1)
            x0 = obj.state(0.0)
            x0[1:robot.nq] += args.perturb
            res = simulate(plant, ctl, x0, args.duration or T, rate=args.rate, input=args.input,
                           process_noise=args.process_noise, measurement_noise=args.measurement_noise,
                           seed=args.seed, impulses=args.impulse, **_sensing(robot, args, args.input))
            say(f"max tracking error {res.max_angle_error:.3e} rad, final error "
                 f"{np.max(np.abs(res.final_error)):.3e}")
            if obj.periodic:
                largest = np.max(np.abs(ctl.floquet_multipliers()))
                say(f"closed-loop Floquet multipliers: largest modulus {largest:.4f}")
        else:
            raise ArgumentError(f"{args.file}: a simulation record cannot be simulated again; give a design file")
    else:
        from ..control import CEIC

        robot = robot_from_args(args)
        plant = _plant(robot, args)
        ceic = CEIC(robot)
        res = simulate(plant, ceic, robot.upright_state(), args.duration or 60.0, rate=args.rate, input="force",
                       process_noise=args.process_noise, measurement_noise=args.measurement_noise,
                       seed=args.seed, impulses=args.impulse, **_sensing(robot, args, "force"))
        nq = robot.nq
        ref = np.array([ceic.reference_state(t)[0] for t in res.t])
        say(f"max |theta| = {np.round(np.max(np.abs(res.x[:, 1:nq]), axis=0), 4).tolist()} rad, "
             f"max cart error {np.max(np.abs(res.x[:, 0] - ref)):.4f} m")
        if args.figures:
            from ..figures.ceic import ceic_figures

            for p in ceic_figures(res, ceic, args.figures):
                say(f"wrote {p}")
    say(f"{'success' if res.success else 'FAILED'}: {res.message}")
    if args.out:
        rec = trajio.SimulationRecord(plant, res.t, res.x, res.u, res.force,
                                      {"controller": args.controller, "success": res.success, "message": res.message,
                                       "seed": args.seed, "rate": args.rate})
        trajio.save(rec, args.out)
        say(f"saved {args.out}")
    return 0 if res.success else 1


def cmd_robustness(args: argparse.Namespace) -> int:
    """``tripend robustness``: run a Monte-Carlo study (:func:`tripend_pin.robustness.run`) and print its table.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (see :func:`tripend_pin.cli.build_parser`).

    Returns
    -------
    int
        The exit code: 0.
    """
    from .. import robustness

    settings = robustness.StudySettings(controller=args.controller, sigmas=tuple(args.sigma), plants=args.plants,
                                        seed=args.seed, process_noise=args.process_noise,
                                        measurement_noise=args.measurement_noise, impulse=args.impulse,
                                        input=args.input, horizon=args.horizon,
                                        impulse_limit=not args.no_impulse_limit, sensing=args.sensing)
    study = robustness.run(robot_from_args(args), settings, max_workers=args.workers, progress=True, out=args.out)
    print(study.table())
    if args.out:
        say(f"wrote results to {args.out}")
    return 0


def add_parsers(sub: Any) -> None:
    """Add the ``simulate``, ``robustness`` subcommands to ``sub``.

    Parameters
    ----------
    sub : argparse subparsers action
        The subparsers of :func:`tripend_pin.cli.build_parser`.
    """
    p = sub.add_parser("simulate", help="closed-loop simulation (TV-LQR along a design file, or CEIC tracking)")
    add_robot_options(p)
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
    p.add_argument("--impulse", type=impulse_arg, action="append", default=[],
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
    add_robot_options(p)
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
