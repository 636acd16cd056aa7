"""Identification benchmark (issue 15, part 6): time of a 20 s record at 1 kHz, prediction accuracy, figure.

``python benchmarks/identification.py`` prints, for seeded plants drawn here (the adjusted
triple pendulum with a, m, J, d changed by 5-10 %): the identification time of a 20 s,
1 kHz record (target < 2 s; ratio to 20 000 raw ``pin.computeJointTorqueRegressor`` calls
measured in the same run), the median relative error of the identified model's link
accelerations against the true plant near hanging and near upright (target < 1 %), for
noise-free and quantised records (4096-count joint encoders, 10 um cart encoder), and
writes ``docs/figures/identification.png`` (identified vs true parameters with 95 % intervals).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from tripend_pin import CartPendulum, Parameters
from tripend_pin.identification import IdentificationSettings, excitation, identification, record_of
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
    print(f"{'seed':>4} {'record':>9} {'time [s]':>9} {'ratio':>6} {'hanging':>8} {'upright':>8} {'nominal':>8}  "
          "max |err| / interval (a, J, d)")
    shown = None
    for seed in seeds:
        true = perturbed(seed)
        plant = CartPendulum.from_parameters(true)
        res = simulate(plant, exc, plant.hanging_state(), exc.duration, input="acceleration", rate=1000.0)
        rec = record_of(res, plant)
        st = IdentificationSettings(masses=true.m, anchor_com=true.a[-1])
        for label, y in (("exact", rec.y), ("quantised", quantised(rec.y))):
            t0 = time.perf_counter()
            out = identification(nominal, rec.t, y, rec.u, st)
            dt = time.perf_counter() - t0
            z = [float(np.max(np.abs(np.asarray(getattr(out.parameters, k)) - getattr(true, k))
                              / np.maximum(out.intervals[k], 1e-30) * (out.intervals[k] > 0))) for k in "aJd"]
            hang, up = prediction_error(out.parameters, plant, -np.pi), prediction_error(out.parameters, plant, 0.0)
            print(f"{seed:>4} {label:>9} {dt:9.3f} {dt / raw:6.2f} {hang:8.4%} {up:8.4%} "
                  f"{prediction_error(nominal.parameters, plant, -np.pi):8.4%}  {np.round(z, 2).tolist()}")
            if shown is None and label == "quantised":
                shown = (true, out)
    if shown is not None and "--no-figure" not in sys.argv:
        figure(*shown, nominal.parameters)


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
