"""Rig files benchmark: a clamped-cart free swing in a ``.mat`` file to a validated model.

``python benchmarks/rig_files.py [--plants 3] [--out DIR]`` prints, for seeded plants drawn here
(the adjusted triple pendulum with a, m, J, d changed by 5-10 %, viscous friction), a 35 s
clamped-cart free swing in pieces of 1.5 s (23 releases from rest within 1.2 rad of hanging, 1 kHz,
4096-count joint encoders), written as a MATLAB v5 ``.mat`` cell array of structs the way a rig's
software logs it (absolute angles in degrees, clockwise positive, zero at hanging, measured rates),
read through a TOML description and identified with the weighed masses and the top link's ``a``:

* the time to read the file, to fit (equation error, constrained least squares) and to validate;
* the held-out prediction error (median RMS of the angles over 0.1, 0.25, 0.5, 1 s from the
  measured states at 24 starts on the last five pieces) of the identified model, of the true
  plant (the floor set by the encoders) and of the nominal model.

With ``--out DIR`` the first plant's ``swing.mat`` and ``rig.toml`` are kept there (docs/rig.md).
With ``--coulomb C1,C2,C3`` [N m] the plants also have Coulomb friction on the joints
(``Parameters.c``: ``-c tanh(omega_rel / 0.01 rad/s)``, simulated by the package) and the table
compares the equation-error fit alone (``refine=False``), the model ``identify_record`` keeps by
default (``friction="auto"``: viscous or viscous + Coulomb by held-out error, then the output-error
refinement when it predicts better), the true plant and the nominal model.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.io as sio

from tripend_pin import CartPendulum, Parameters
from tripend_pin.identification import IdentificationSettings, free_swings, identify_record, validate
from tripend_pin.records import RecordFormat, read_record

TOML = """# a clamped-cart free swing logged by the rig's own software
variables = ["swings"]        # a cell array, one struct per release
clamped = true                # the cart is clamped: no cart column
input = false                 # and no input
time = "t"
angles = ["th1", "th2", "th3"]
angle_kind = "absolute"       # each link against the vertical
angle_sign = -1               # clockwise positive
angle_zero = "hanging"        # 0 is the hanging pose
angle_unit = "deg"
rates = ["w1", "w2", "w3"]    # measured rates, deg/s
"""


def perturbed(seed: int, spread: float = 0.07) -> Parameters:
    p = Parameters.preset("adjusted")
    rng = np.random.default_rng(seed)

    def f(v):
        return tuple(np.asarray(v) * (1 + spread * rng.choice([-1.0, 1.0], len(v)) * rng.uniform(0.7, 1.4, len(v))))

    return p.replace(a=f(p.a), m=f(p.m), J=f(p.J), d=f(p.d))


def write_mat(path: Path, record) -> None:
    """The record as a rig logs it: absolute angles in degrees, clockwise, zero at hanging, with rates."""
    cell = np.empty((1, len(record.pieces)), dtype=object)
    for k, p in enumerate(record.pieces):
        s = {"t": p.t + 2.0 * k}  # the releases 0.5 s apart on the rig's clock
        for i in range(record.n_links):
            s[f"th{i + 1}"] = -np.degrees(p.q[:, i + 1] - np.pi)
            s[f"w{i + 1}"] = -np.degrees(p.v[:, i + 1])
        cell[0, k] = s
    sio.savemat(path, {"swings": cell})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", type=int, default=3)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--coulomb", type=lambda s: [float(v) for v in s.split(",")], help="C1,C2,C3 [N m]")
    args = ap.parse_args()
    nominal = CartPendulum.default()
    for seed in range(args.plants):
        true = perturbed(seed)
        if args.coulomb is not None:
            true = true.replace(c=tuple(args.coulomb))
        plant = CartPendulum.from_parameters(true)
        rng = np.random.default_rng(100 + seed)
        starts = [np.pi + rng.uniform(-1.2, 1.2, 3) for _ in range(23)]
        swings = free_swings(plant, starts, 1.5, counts=4096)
        folder = args.out if (args.out and seed == 0) else Path(tempfile.mkdtemp())
        folder.mkdir(parents=True, exist_ok=True)
        mat, spec = folder / "swing.mat", folder / "rig.toml"
        write_mat(mat, swings)
        spec.write_text(TOML)
        t0 = time.perf_counter()
        rec = read_record(mat, RecordFormat.from_file(spec))
        t1 = time.perf_counter()
        settings = IdentificationSettings(masses=true.m, anchor_com=true.a[-1])
        eq = identify_record(nominal, rec, dataclasses.replace(settings, refine=False))  # equation error alone
        t2 = time.perf_counter()
        res = identify_record(nominal, rec, settings)  # the default: friction by held-out error, then refined
        t3 = time.perf_counter()
        ide, v, ve = res.identification, res.validation, eq.validation
        vt = validate(plant, rec)
        print(f"plant {seed}: {len(rec.pieces)} pieces ({rec.samples} samples), read {t1 - t0:.2f} s, equation error "
              f"(both friction models, validated) {t2 - t1:.2f} s, the default (with the refinement) {t3 - t2:.2f} s; "
              f"{res.summary()}; active constraints {ide.active or 'none'}")
        print("  horizon [s]   equation error   identified   true plant   nominal")
        for k, h in enumerate(v.horizons):
            print(f"  {h:11.3g}   {ve.error[k]:14.5f}   {v.error[k]:10.5f}   {vt.error[k]:10.5f}   "
                  f"{v.nominal_error[k]:7.4f}")
        print(f"  at {v.horizons[-1]:g} s: identified / true = {v.error[-1] / vt.error[-1]:.3f}")
        keys = ("a", "J", "d") + (("c",) if any(true.c) and res.friction == "coulomb" else ())
        rel = {n: np.abs(np.array(getattr(ide.parameters, n)) / np.array(getattr(true, n)) - 1).max() for n in keys}
        print("  largest relative error: " + ", ".join(f"{n} {e:.2%}" for n, e in rel.items()))
        if res.friction == "coulomb":
            print(f"  c = {np.round(ide.parameters.c, 5).tolist()} +- {np.round(ide.intervals['c'], 5).tolist()} "
                  f"(true {list(true.c)}); equation error alone {np.round(eq.identification.parameters.c, 5).tolist()}")


if __name__ == "__main__":
    main()
