"""State estimation with the rig's sensors: EKF speed, estimator comparison, robustness (issue 15).

Usage::

    python benchmarks/estimation.py speed             # EKF update time and ratio to raw pin.aba
    python benchmarks/estimation.py compare [FIG]     # the comparison table of docs/estimation.md (+ figure)
    python benchmarks/estimation.py robustness OUT    # docs/robustness.md section 4 (sensing="ekf")

``compare`` runs the report's periodic orbit under its TV-LQR (designed on the
nominal robot) for 3 periods from a +0.01 rad start error on every link, on the
nominal plant and on 4 seeded plants with 2-4 % changes of the parameters the
orbit tolerates (``m, J, a`` of links 1 and 2, every ``d``, ``m0``, ``d0``), with
the rig's sensors (4096 counts, 10 um, one-sample delay) and each estimator;
and the CEIC balancing upright (8 s, nominal plant).  ``FIG`` writes the
estimation-error figure (default ``docs/figures/estimation_error.png``).
"""

from __future__ import annotations

import sys
import time
import timeit
from pathlib import Path

import numpy as np

from tripend_pin import CartPendulum, Parameters, TripendError
from tripend_pin.estimation import EKF, DirtyDerivative, LinearKF
from tripend_pin.sensors import RIG_SENSORS
from tripend_pin.simulate import simulate

PERIODS = 3
START_ERROR = 0.01


def perturbed_plant(seed: int, spread: float = 0.04) -> CartPendulum:
    """A plant with the tolerated parameters changed by up to ``spread`` (uniform, seeded)."""
    p = Parameters.preset("adjusted")
    rng = np.random.default_rng(seed)

    def scaled(key: str, links: tuple[int, ...]) -> tuple[float, ...]:
        return tuple(v * (1 + spread * rng.uniform(-1, 1)) if i in links else v for i, v in enumerate(getattr(p, key)))

    change = dict(m=scaled("m", (0, 1)), J=scaled("J", (0, 1)), a=scaled("a", (0, 1)), d=scaled("d", (0, 1, 2)),
                  m0=p.m0 * (1 + spread * rng.uniform(-1, 1)), d0=p.d0 * (1 + spread * rng.uniform(-1, 1)))
    return CartPendulum.from_parameters(p.replace(**change))


def estimators(robot: CartPendulum, input: str = "acceleration") -> dict:
    """The compared estimators, fresh."""
    out = {"EKF": EKF(robot, input=input), "linear KF (upright)": LinearKF(robot, input=input)}
    for w in (30.0, 60.0, 120.0):
        out[f"dirty derivative {w:g} rad/s"] = DirtyDerivative(robot, 1e-3, w)
    return out


def speed() -> str:
    import pinocchio as pin

    robot = CartPendulum.default()
    x = robot.upright_state()
    x[1:4] = [0.1, 0.2, 0.3]
    x[5:] = [1.0, -1.0, 2.0]
    y = robot.to_relative(x[:4])
    lines = []
    k = robot.kernels()
    qr, vr = k.state_rel(x)
    tau = np.zeros(robot.nq)
    n = 5000
    t_aba = min(timeit.repeat(lambda: pin.aba(k.model, k.data, qr, vr, tau), number=n, repeat=7)) / n
    for input in ("acceleration", "force"):
        ekf = EKF(robot, input=input)
        ekf.reset(x)
        for _ in range(10):
            ekf.update(y, 0.5)
        t = min(timeit.repeat(lambda: ekf.update(y, 0.5), number=n, repeat=7)) / n  # noqa: B023
        lines.append(f"EKF update (input={input}): {1e6 * t:.1f} us = {t / t_aba:.1f} x pin.aba")
    dd = DirtyDerivative(robot)
    dd.reset(x)
    t = min(timeit.repeat(lambda: dd.update(y, 0.5), number=n, repeat=7)) / n
    lines.append(f"dirty derivative update: {1e6 * t:.1f} us = {t / t_aba:.1f} x pin.aba")
    lines.append(f"pin.aba (same run): {1e6 * t_aba:.2f} us")
    return "\n".join(lines)


def _orbit_metrics(res, T: float) -> tuple[bool, float, float, float, float]:
    last = res.t >= res.t[-1] - T - 1e-9
    kept = bool(res.success and np.max(np.abs(res.error[last, 1:4])) < 0.2)
    ee = res.estimation_error
    return (kept, float(res.t[-1]), res.max_angle_error, float(np.sqrt(np.mean(ee[:, 1:4] ** 2))),
            float(np.sqrt(np.mean(ee[:, 5:] ** 2))))


def compare(fig: str | None = None) -> str:
    from tripend_pin.control import CEIC, tvlqr
    from tripend_pin.design.catalog import periodic_orbit

    robot = CartPendulum.default()
    orbit = periodic_orbit(robot)
    ctl = tvlqr(robot, orbit)
    T = orbit.duration
    x0 = orbit.state(0.0)
    x0[1:4] += START_ERROR
    plants = [("nominal", robot)] + [(f"seed {s}", perturbed_plant(s)) for s in range(4)]
    rows = ["| estimator | orbit kept (of 5 plants) | time lost [s] | max angle error [rad] | est. angle RMS [rad] "
            "| est. rate RMS [rad/s] | CEIC 8 s: max abs(theta) [rad] | CEIC est. rate RMS [rad/s] |",
            "|---|---|---|---|---|---|---|---|"]
    records = {}
    state_kept = sum(_orbit_metrics(simulate(p, ctl, x0, PERIODS * T, input="acceleration"), T)[0] for _, p in plants)
    for name in estimators(robot):
        kept, lost, angle, e_q, e_v = [], [], [], [], []
        for label, plant in plants:
            est = estimators(robot)[name]
            res = simulate(plant, ctl, x0, PERIODS * T, input="acceleration", sensors=RIG_SENSORS, estimator=est)
            ok, t_end, a, q, v = _orbit_metrics(res, T)
            kept.append(ok)
            if not ok:
                lost.append(t_end)
            angle.append(a)
            e_q.append(q)
            e_v.append(v)
            if label == "seed 0":
                records[name] = res
        est = estimators(robot, "force")[name]
        try:
            ceic = simulate(robot, CEIC(robot), robot.upright_state(), 8.0, input="force", sensors=RIG_SENSORS,
                            estimator=est)
            ceic_cells = (f"{np.max(np.abs(ceic.x[:, 1:4])):.3g}{'' if ceic.success else ' (fails)'} | "
                          f"{np.sqrt(np.mean(ceic.estimation_error[:, 5:] ** 2)):.2g}")
        except TripendError as exc:  # a BEM without equilibrium: the CEIC gave up
            ceic_cells = f"fails ({type(exc).__name__}) | -"
        lost_s = f"{min(lost):.2f}-{max(lost):.2f}" if lost else "-"
        rows.append(f"| {name} | {sum(kept)} | {lost_s} | {max(angle):.3g} | {max(e_q):.2g} | {max(e_v):.2g} | "
                    f"{ceic_cells} |")
    rows.append("")
    rows.append(f"With the true state (no sensors): the orbit is kept on {state_kept} of 5 plants.")
    if fig is not None:
        _figure(records, fig)
    return "\n".join(rows)


def _figure(records: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name, res in records.items():
        if "linear" in name:
            continue
        e = res.estimation_error
        axes[0].semilogy(res.t, np.abs(e[:, 3]) + 1e-9, lw=0.7, label=name)
        axes[1].semilogy(res.t, np.abs(e[:, 7]) + 1e-9, lw=0.7, label=name)
    axes[0].axhline(np.pi / 4096, color="k", ls=":", lw=0.8, label="half an encoder count")
    axes[0].set_ylabel("|top-link angle error| [rad]")
    axes[1].set_ylabel("|top-link rate error| [rad/s]")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(fontsize=7, loc="lower right")
    axes[0].set_title("Estimation error on the periodic orbit (plant seed 0, 4096 counts, 10 um, 1-sample delay)",
                      fontsize=9)
    fig.tight_layout()
    out = Path(path)
    tmp = out.with_name(out.stem + ".tmp.png")
    fig.savefig(tmp, dpi=120)
    tmp.replace(out)
    plt.close(fig)


def robustness_tables(out: str) -> str:
    from tripend_pin import robustness

    base = robustness.StudySettings(sigmas=(0.0, 0.01, 0.02, 0.05), seed=0, sensing="ekf")
    # fewer plants than the state-feedback tables (100 / 50): every run is closed through the EKF (docs/robustness.md)
    variants = {
        "tvlqr_ekf": base.replace(controller="tvlqr", plants=50),
        "tvlqr_acceleration_ekf": base.replace(controller="tvlqr", plants=50, input="acceleration",
                                               impulse_limit=False),
        "ceic_ekf": base.replace(controller="ceic", plants=20, horizon=15.0, impulse_limit=False),
    }
    parts = []
    for name, settings in variants.items():
        t0 = time.time()
        study = robustness.run(settings=settings, out=Path(out) / name)
        parts.append(f"## {name} ({time.time() - t0:.0f} s wall)\n\n{study.table()}\n")
        print(parts[-1], flush=True)
    return "\n".join(parts)


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in ("speed", "compare", "robustness"):
        print(__doc__)
        return 2
    if argv[0] == "speed":
        print(speed())
    elif argv[0] == "compare":
        print(compare(argv[1] if len(argv) > 1 else "docs/figures/estimation_error.png"))
    else:
        if len(argv) < 2:
            print(__doc__)
            return 2
        robustness_tables(argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
