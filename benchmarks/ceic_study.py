"""Slow CEIC studies behind the numbers of docs/ceic.md (not part of the unit tests).

Usage::

    python benchmarks/ceic_study.py run          # 60 s run from upright rest: balance, tracking, BEM errors
    python benchmarks/ceic_study.py lqr          # the same reference with the plain balancing LQR
    python benchmarks/ceic_study.py sensitivity  # uniform mass / length mismatch plant vs controller
    python benchmarks/ceic_study.py timing       # cost of one CEIC.force() call
    python benchmarks/ceic_study.py figures DIR  # figures 3.1-3.3 of the 60 s run into DIR
"""

from __future__ import annotations

import sys
import time

import numpy as np

from tripend_pin import CartPendulum, Parameters
from tripend_pin.control.ceic import CEIC, DEFAULT_GAINS, default_reference, linearize_closed_loop
from tripend_pin.simulate import simulate

DURATION = 60.0
SETTLED = 30.0  # s, start of the "steady state" window


def summary(res, controller=None) -> dict:
    """Balance, tracking and (for a CEIC) BEM-error numbers of one simulation result."""
    n = res.n_links
    m = res.t >= SETTLED
    out = {
        "success": bool(res.success),
        "t_end": float(res.t[-1]),
        "max_abs_theta": np.abs(res.x[:, 1:n + 1]).max(axis=0).round(5).tolist(),
        "balanced": bool(res.success and np.abs(res.x[:, 1:n + 1]).max() < 0.5),
    }
    if m.any():
        xd = np.array([default_reference(t)[0] for t in res.t[m]])
        e = res.x[m, 0] - xd
        out["ss_cart_error_max"] = float(np.abs(e).max())
        out["ss_cart_error_rms"] = float(np.sqrt(np.mean(e ** 2)))
        T = 4.0 * np.pi  # period of the reference
        i1 = int(np.searchsorted(res.t, SETTLED + 10.0))
        i2 = int(np.searchsorted(res.t, SETTLED + 10.0 + T))
        if i2 < res.t.size:
            out["periodicity_error"] = float(np.abs(res.x[i2] - res.x[i1]).max())
    out["max_force"] = float(np.abs(res.force).max())
    if controller is not None and m.any():
        idx = np.nonzero(m)[0][::10]
        tr = controller.trace(res.t[idx], res.x[idx])
        err = tr.bem_errors(res.x[idx])
        out["bem_error_rms"] = np.sqrt(np.mean(err ** 2, axis=0)).tolist()
    return out


def run_ceic(plant: CartPendulum, model: CartPendulum, **kw):
    ctl = CEIC(model, **kw)
    return simulate(plant, ctl, plant.upright_state(), DURATION), ctl


def study_run() -> None:
    robot = CartPendulum.default()
    A, K = linearize_closed_loop(robot, DEFAULT_GAINS)
    print("max Re(eig) of the linearised closed loop:", float(np.max(np.linalg.eigvals(A).real)))
    t0 = time.perf_counter()
    res, ctl = run_ceic(robot, robot)
    print(f"wall time {time.perf_counter() - t0:.1f} s")
    print(summary(res, ctl))


def study_lqr() -> None:
    from tripend_pin.control.tvlqr import BalancingLQR

    robot = CartPendulum.default()
    lqr = BalancingLQR(robot, reference=default_reference)
    res = simulate(robot, lqr, robot.upright_state(), DURATION)
    print("BalancingLQR (default weights):", summary(res))
    print("max Re(eig):", float(np.max(np.real(lqr.eigenvalues))))


def _balances(plant: CartPendulum, model: CartPendulum) -> bool:
    try:
        res, _ = run_ceic(plant, model)
    except Exception as exc:  # ControlError (no BEM) counts as a failure
        print("   ", type(exc).__name__, str(exc)[:90])
        return False
    return bool(res.success and np.abs(res.x[:, 1:plant.n_links + 1]).max() < 0.5)


def _limit(kind: str, direction: float, model: CartPendulum, lo: float = 0.0, hi: float = 1.0,
           iters: int = 5) -> float:
    """Bisection on the relative mismatch ``s`` (plant = model scaled by 1 + direction*s)."""
    base = Parameters.preset("adjusted")
    for _ in range(iters):
        s = 0.5 * (lo + hi)
        plant = CartPendulum.from_parameters(base.scaled(**{kind: 1.0 + direction * s}))
        ok = _balances(plant, model)
        print(f"  {kind} x {1.0 + direction * s:.4f}: {'balances' if ok else 'fails'}", flush=True)
        lo, hi = (s, hi) if ok else (lo, s)
    return lo


def study_sensitivity() -> None:
    model = CartPendulum.default()
    for kind in ("mass", "length"):
        for direction in (+1.0, -1.0):
            s = _limit(kind, direction, model)
            print(f"{kind} {'+' if direction > 0 else '-'}: balances up to {100 * s:.1f} % mismatch", flush=True)


def study_timing(n: int = 5000) -> None:
    robot = CartPendulum.default()
    for rates in (False,):
        ctl = CEIC(robot, bem_rates=rates)
        x = np.array([0.1, 0.02, -0.01, 0.03, 0.1, 0.0, 0.1, 0.0])
        ctl.force(0.0, x)
        t0 = time.perf_counter()
        for k in range(n):
            ctl.force(1e-3 * k, x)
        print(f"bem_rates={rates}: {(time.perf_counter() - t0) / n * 1e6:.1f} us per force() call")


def study_figures(folder: str) -> None:
    from tripend_pin.figures.ceic import ceic_figures

    robot = CartPendulum.default()
    res, ctl = run_ceic(robot, robot)
    for p in ceic_figures(res, ctl, folder):
        print(p)


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "run"
    {"run": study_run, "lqr": study_lqr, "sensitivity": study_sensitivity, "timing": study_timing,
     "figures": lambda: study_figures(sys.argv[2] if len(sys.argv) > 2 else "figures")}[what]()
