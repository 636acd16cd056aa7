"""Identification benchmark (issue 15, part 6): time of a 20 s record at 1 kHz, prediction accuracy, figure.

``python benchmarks/identification.py [--no-figure] [--no-pipeline]`` prints

1. for seeded plants drawn here (the adjusted triple pendulum with a, m, J, d changed by 5-10 %;
   masses and the top link's a given), a 20 s, 1 kHz record, exact and quantised (4096-count joint
   encoders, 10 um cart encoder, rounded, no delay), and both forms of the identification
   (``method="momentum"``, the default, and ``"acceleration"``): the identification time (target
   < 2 s; ratio to 20 001 raw ``pin.computeJointTorqueRegressor`` calls timed in the same run), the
   median relative error of the identified model's link accelerations against the true plant near
   hanging and near upright (target < 1 %), and the largest ``|error| / 95 % interval`` of ``a, J, d``;
2. the pipeline's case (unless ``--no-pipeline``): the 40 s excitation, the first 8 plants of the
   rig study at 5 % (:func:`tripend_pin.rig_study.study_plants`), read through ``RIG_SENSORS``
   (one-sample delay) and identified with the *nominal* masses
   (:func:`tripend_pin.rig.identify_plant`): the same errors;

and writes ``docs/figures/identification.png`` (identified vs true parameters with 95 % intervals).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from tripend_pin import CartPendulum, Parameters
from tripend_pin.identification import IdentificationSettings, excitation, identification, record_of
from tripend_pin.rig import RigSettings, identify_plant, record_on
from tripend_pin.rig_study import acceleration_error, study_plants
from tripend_pin.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent


def perturbed(seed: int) -> Parameters:
    p = Parameters.preset("adjusted")
    rng = np.random.default_rng(seed)

    def f(v):
        return tuple(np.asarray(v) * (1 + 0.07 * rng.choice([-1.0, 1.0], len(v)) * rng.uniform(0.7, 1.4, len(v))))

    return p.replace(a=f(p.a), m=f(p.m), J=f(p.J), d=f(p.d))


def quantised(y: np.ndarray) -> np.ndarray:
    out = y.copy()
    out[:, 0] = np.round(out[:, 0] / 1e-5) * 1e-5
    out[:, 1:] = np.round(out[:, 1:] / (2 * np.pi / 4096)) * (2 * np.pi / 4096)
    return out


def prediction_error(model: Parameters, plant: CartPendulum, base: float, seed: int = 5, n: int = 300) -> float:
    m = CartPendulum.from_parameters(model)
    rng = np.random.default_rng(seed)
    errs = []
    for _ in range(n):
        eta, eta_dot, u = base + rng.normal(0, 0.2, plant.n_links), rng.normal(0, 1.0, plant.n_links), rng.normal(0, 3)
        a_true = plant.internal_dynamics(eta, eta_dot, u)
        errs.append(np.linalg.norm(m.internal_dynamics(eta, eta_dot, u) - a_true) / np.linalg.norm(a_true))
    return float(np.median(errs))


def main(seeds=(3, 4, 5, 6)) -> None:
    print(f"load average {os.getloadavg()[0]:.1f} (2 shared cores)")
    nominal = CartPendulum.default()
    t0 = time.perf_counter()
    exc = excitation(nominal, 20.0)
    print(f"excitation design: {time.perf_counter() - t0:.1f} s, {exc}")
    model, data = nominal.model, nominal.model.createData()
    q = np.zeros(nominal.nq)
    t0 = time.perf_counter()
    for _ in range(20001):
        pin.computeJointTorqueRegressor(model, data, q, q, q)
    raw = time.perf_counter() - t0
    print(f"raw pin.computeJointTorqueRegressor x 20001: {raw:.3f} s")
    print(f"{'seed':>4} {'record':>9} {'method':>12} {'time [s]':>9} {'ratio':>6} {'hanging':>8} {'upright':>8} "
          f"{'nominal':>8}  max |err| / interval (a, J, d)")
    shown = None
    for seed in seeds:
        true = perturbed(seed)
        plant = CartPendulum.from_parameters(true)
        res = simulate(plant, exc, plant.hanging_state(), exc.duration, input="acceleration", rate=1000.0)
        rec = record_of(res, plant)
        nominal_error = prediction_error(nominal.parameters, plant, -np.pi)
        for label, y in (("exact", rec.y), ("quantised", quantised(rec.y))):
            for method in ("momentum", "acceleration"):
                st = IdentificationSettings(masses=true.m, anchor_com=true.a[-1], method=method)
                t0 = time.perf_counter()
                out = identification(nominal, rec.t, y, rec.u, st)
                dt = time.perf_counter() - t0
                z = [float(np.max(np.abs(np.asarray(getattr(out.parameters, k)) - getattr(true, k))
                                  / np.maximum(out.intervals[k], 1e-30) * (out.intervals[k] > 0))) for k in "aJd"]
                hang, up = prediction_error(out.parameters, plant, -np.pi), prediction_error(out.parameters, plant, 0.0)
                print(f"{seed:>4} {label:>9} {method:>12} {dt:9.3f} {dt / raw:6.2f} {hang:8.4%} {up:8.4%} "
                      f"{nominal_error:8.4%}  {np.round(z, 2).tolist()}", flush=True)
                if shown is None and label == "quantised" and method == "momentum":
                    shown = (true, out)
    if "--no-pipeline" not in sys.argv:
        pipeline(nominal)
    if shown is not None and "--no-figure" not in sys.argv:
        figure(*shown, nominal.parameters)


def pipeline(nominal: CartPendulum, plants: int = 8) -> None:
    """The pipeline's case: 40 s excitation, rig-study plants at 5 %, RIG_SENSORS, nominal masses."""
    settings = RigSettings()
    exc = excitation(nominal, settings.duration, settings.excitation)
    print(f"pipeline case: {exc}")
    print(f"{'plant':>5} {'time [s]':>9} {'hanging':>8} {'upright':>8} {'nominal':>8}  anchor a [m]")
    for k, fields in enumerate(study_plants(nominal, 0.05, plants)):
        plant = nominal.with_parameters(**fields)
        record = record_on(plant, exc, settings)
        t0 = time.perf_counter()
        out, anchor = identify_plant(nominal, record, settings)
        dt = time.perf_counter() - t0
        model = CartPendulum.from_parameters(out.parameters)
        print(f"{k:>5} {dt:9.3f} {acceleration_error(model, plant, 'hanging'):8.4%} "
              f"{acceleration_error(model, plant):8.4%} {acceleration_error(nominal, plant):8.4%}  {anchor:.4f}",
              flush=True)


def figure(true: Parameters, out, nominal: Parameters) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tripend_pin._io import save_figure

    n = true.n_links
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4))
    for ax, key, unit in zip(axes, "aJd", ("m", "kg m^2", "N m s/rad")):
        x = np.arange(1, n + 1)
        est, iv = np.asarray(getattr(out.parameters, key)), out.intervals[key]
        ax.errorbar(x - 0.08, est, yerr=iv, fmt="o", capsize=4, label="identified (95 %)")
        ax.plot(x + 0.08, getattr(true, key), "kx", ms=8, label="true plant")
        ax.plot(x, getattr(nominal, key), "r_", ms=14, label="nominal model")
        ax.set_xticks(x, [f"link {i}" for i in x])
        ax.set_title(f"{key} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Identification from a quantised 20 s record (masses weighed, a_3 given)", fontsize=10)
    fig.tight_layout()
    path = save_figure(fig, ROOT / "docs" / "figures" / "identification.png", dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
