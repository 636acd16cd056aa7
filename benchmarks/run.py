"""tripend-pin against its peers, in one process: ``python benchmarks/run.py [--quick] [--json out.json]``.

Prints a table of medians over repeated runs and writes the same numbers as JSON
(default ``benchmarks/results.json``).  Measured (benchmarks/README.md explains
every row and holds the last measured table):

1. per call, mass matrix / forward dynamics / linearisation (force and cart
   acceleration input) / internal dynamics, for (a) tripend-pin's public
   (validated) API, (b) raw Pinocchio (only the Pinocchio calls, on prepared
   relative-coordinate arrays: a lower bound), (c) the closed form derived with
   sympy and lambdified (``sympy_model.py``) and (d) Drake's MultibodyPlant from
   the same URDF when ``pydrake`` is importable ("absent" otherwise);
2. the periodic-orbit BVP with the analytic Jacobian against scipy's
   finite-difference Jacobian (``fun_jac=None``), same mesh and guess;
3. designing the complete sequence: every BVP (``full_sequence``) and every
   Riccati solution (``closed_loop.stabilize``);
4. closed-loop simulation speed at 1 kHz control as a real-time factor
   (simulated seconds per wall-clock second): TV-LQR on the orbit, the complete
   sequence under switched TV-LQR, CEIC balancing;
5. controller step latency (TV-LQR and CEIC ``force(t, x)``) in microseconds.

Timings of one kind are interleaved (round robin over the peers) so that a
changing machine load hits all of them alike; the load average is recorded.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import drake_peer  # noqa: E402
from tripend_pin import CartPendulum  # noqa: E402
from tripend_pin._io import atomic_write_text  # noqa: E402
from tripend_pin.closed_loop import run_sequence, stabilize  # noqa: E402
from tripend_pin.control.ceic import CEIC  # noqa: E402
from tripend_pin.control.tvlqr import tvlqr  # noqa: E402
from tripend_pin.design.catalog import periodic_orbit  # noqa: E402
from tripend_pin.design.sequence import full_sequence  # noqa: E402
from tripend_pin.simulate import simulate  # noqa: E402

P_REPORT = np.array([-0.0138, 0.0912, 0.0258, -0.0104, -0.0127, -0.0165])
WORLD = pin.Convention.WORLD


# ---------------------------------------------------------------------------- timing helpers
def _block(fn: Callable[[], Any], number: int) -> float:
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number


def _calibrate(fn: Callable[[], Any], target: float) -> int:
    """Calls per timing block so that a block lasts about ``target`` seconds."""
    fn()
    n = 1
    while True:
        dt = _block(fn, n) * n
        if dt > target / 4 or n >= 1 << 20:
            return max(1, int(n * target / max(dt, 1e-9)))
        n *= 4


def round_robin(cases: dict[str, Callable[[], Any]], repeat: int, target: float) -> dict[str, dict[str, float]]:
    """Median / min per-call seconds of each case; repeats interleaved over the cases."""
    numbers = {k: _calibrate(f, target) for k, f in cases.items()}
    samples: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(repeat):
        for k, f in cases.items():
            samples[k].append(_block(f, numbers[k]))
    return {k: {"median": statistics.median(v), "min": min(v), "calls": numbers[k] * repeat}
            for k, v in samples.items()}


def repeated(fn: Callable[[], Any], repeat: int) -> tuple[list[float], Any]:
    """Wall times of ``repeat`` runs of ``fn`` and its last result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def _maxdiff(a: Any, b: Any) -> float:
    if isinstance(a, tuple):
        return max(_maxdiff(x, y) for x, y in zip(a, b))
    return float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))


# ---------------------------------------------------------------------------- 1. per-call operations
def per_call(robot: CartPendulum, repeat: int, target: float) -> dict[str, Any]:
    from sympy_model import SympyModel

    closed = SympyModel(robot.parameters)
    drake, drake_note = drake_peer.load(robot)
    rng = np.random.default_rng(8)
    q = np.concatenate([[0.1], rng.uniform(-np.pi, np.pi, robot.n_links)])
    v = rng.uniform(-3, 3, robot.nq)
    x = np.concatenate([q, v])
    tau, u = 4.0, 7.0
    eta, eta_dot = q[1:].copy(), v[1:].copy()
    model = robot.model
    data_raw = model.createData()
    qr, vr = robot.to_relative(q, "position"), robot.to_relative(v, "velocity")
    tr = np.zeros(robot.nq)
    tr[0] = tau
    ur = np.zeros(robot.nq)
    ur[0] = u
    T2 = np.kron(np.eye(2), robot.maps.T)
    T2inv = np.linalg.inv(T2)

    def raw_internal() -> np.ndarray:
        a = pin.aba(model, data_raw, qr, vr, tr, WORLD)
        return pin.computeMinverse(model, data_raw)[0] * (u - a[0]) + a

    def raw_lin_acc() -> Any:
        raw_internal()
        return pin.computeABADerivatives(model, data_raw, qr, vr, tr)

    ops: dict[str, dict[str, Callable[[], Any]]] = {
        "mass matrix": {
            "tripend-pin": lambda: robot.mass_matrix(q),
            "raw Pinocchio": lambda: pin.crba(model, data_raw, qr),
            "sympy closed form": lambda: closed.mass_matrix(q),
        },
        "forward dynamics": {
            "tripend-pin": lambda: robot.forward_dynamics(q, v, tau),
            "raw Pinocchio": lambda: pin.aba(model, data_raw, qr, vr, tr, WORLD),
            "sympy closed form": lambda: closed.forward_dynamics(q, v, tau),
        },
        "linearisation, force input (A, B)": {
            "tripend-pin": lambda: robot.linearize_force(x, tau),
            "raw Pinocchio": lambda: pin.computeABADerivatives(model, data_raw, qr, vr, tr),
            "sympy closed form": lambda: closed.linearize_force(x, tau),
        },
        "linearisation, cart-acceleration input (A, B)": {
            "tripend-pin": lambda: robot.linearize(x, u),
            "raw Pinocchio": raw_lin_acc,
            "sympy closed form": lambda: closed.linearize(x, u),
        },
        "internal dynamics": {
            "tripend-pin": lambda: robot.internal_dynamics(eta, eta_dot, u),
            "raw Pinocchio": raw_internal,
            "sympy closed form": lambda: closed.internal_dynamics(eta, eta_dot, u),
        },
    }
    # agreement with tripend-pin (absolute coordinates) of the peers that compute the same quantity
    checks: dict[str, dict[str, float]] = {
        "mass matrix": {"sympy closed form": _maxdiff(closed.mass_matrix(q), robot.mass_matrix(q))},
        "forward dynamics": {"sympy closed form": _maxdiff(closed.forward_dynamics(q, v, tau),
                                                           robot.forward_dynamics(q, v, tau))},
        "linearisation, force input (A, B)": {"sympy closed form": _maxdiff(closed.linearize_force(x, tau),
                                                                            robot.linearize_force(x, tau))},
        "linearisation, cart-acceleration input (A, B)": {"sympy closed form": _maxdiff(closed.linearize(x, u),
                                                                                        robot.linearize(x, u))},
        "internal dynamics": {"sympy closed form": _maxdiff(closed.internal_dynamics(eta, eta_dot, u),
                                                            robot.internal_dynamics(eta, eta_dot, u))},
    }
    if drake is not None:
        qd, vd = drake.from_pinocchio(qr, vr)
        idx = np.concatenate([drake._pq, robot.nq + drake._pv])

        def lin_abs(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return T2 @ A[np.ix_(idx, idx)] @ T2inv, T2 @ B[idx]

        ops["mass matrix"]["Drake"] = lambda: drake.mass_matrix(qd)
        ops["forward dynamics"]["Drake"] = lambda: drake.forward_dynamics(qd, vd, tau)
        ops["linearisation, force input (A, B)"]["Drake"] = lambda: drake.linearize_force(qd, vd, tau)
        ops["linearisation, cart-acceleration input (A, B)"]["Drake"] = lambda: drake.linearize(qd, vd, u)
        ops["internal dynamics"]["Drake"] = lambda: drake.internal_dynamics(qd, vd, u)
        try:
            checks["mass matrix"]["Drake"] = _maxdiff(
                robot.maps.TinvT @ drake.to_pinocchio_matrix(drake.mass_matrix(qd)) @ robot.maps.Tinv,
                robot.mass_matrix(q))
            checks["forward dynamics"]["Drake"] = _maxdiff(
                robot.maps.T @ drake.to_pinocchio_vector(drake.forward_dynamics(qd, vd, tau)),
                robot.forward_dynamics(q, v, tau))
            checks["linearisation, force input (A, B)"]["Drake"] = _maxdiff(
                lin_abs(*drake.linearize_force(qd, vd, tau)), robot.linearize_force(x, tau))
            checks["linearisation, cart-acceleration input (A, B)"]["Drake"] = _maxdiff(
                lin_abs(*drake.linearize(qd, vd, u)), robot.linearize(x, u))
        except Exception as exc:  # report, keep benchmarking
            drake_note += f"; agreement check failed ({type(exc).__name__}: {exc})"
        for name, cases in ops.items():  # an operation this Drake version cannot do is reported, not timed
            try:
                cases["Drake"]()
            except Exception as exc:
                del cases["Drake"]
                drake_note += f"; {name} failed ({type(exc).__name__}: {exc})"
    out: dict[str, Any] = {"sympy_derivation_s": closed.derivation_time, "drake": drake_note,
                           "ops": {}}
    for name, cases in ops.items():
        res = round_robin(cases, repeat, target)
        ref = res["tripend-pin"]["median"]
        out["ops"][name] = {
            peer: {"median_us": r["median"] * 1e6, "min_us": r["min"] * 1e6, "calls": r["calls"],
                   "time_over_tripend": r["median"] / ref, "max_abs_diff": checks[name].get(peer)}
            for peer, r in res.items()}
    return out


# ---------------------------------------------------------------------------- 2. BVP Jacobian
def bvp_jacobian(robot: CartPendulum, repeat: int) -> dict[str, Any]:
    from scipy.integrate import solve_bvp

    from tripend_pin.design.bvp import BVPProblem, initial_mesh
    from tripend_pin.design.catalog import default_rates, default_turns
    from tripend_pin.design.series import CartSeries

    n, T = robot.n_links, 1.096
    rates = default_rates(n)
    ya = np.concatenate([np.zeros(n), rates])
    yb = np.concatenate([2 * np.pi * default_turns(n), rates])
    prob = BVPProblem(robot, CartSeries("sine", T, 2 * n), ya, yb)
    t0, y0 = initial_mesh(ya, yb, T, 51)
    p0 = np.full(2 * n, 0.01)
    out: dict[str, Any] = {}
    for label, jac in (("analytic fun_jac", prob.fun_jac), ("finite differences (fun_jac=None)", None)):
        def solve(jac: Any = jac) -> Any:
            with np.errstate(all="ignore"):
                return solve_bvp(prob.fun, prob.bc, t0, y0, p=p0, fun_jac=jac, bc_jac=prob.bc_jac, tol=1e-6,
                                 max_nodes=50000)
        times, res = repeated(solve, repeat)
        out[label] = {"median_s": statistics.median(times), "runs": len(times), "success": bool(res.success),
                      "nodes": int(res.x.size), "iterations": int(res.niter),
                      "p_error_vs_report": float(np.max(np.abs(res.p - P_REPORT)))}
    out["speedup"] = out["finite differences (fun_jac=None)"]["median_s"] / out["analytic fun_jac"]["median_s"]
    times, orbit = repeated(lambda: periodic_orbit(robot), repeat)
    out["periodic_orbit() total (BVP + polish + dense reference)"] = {
        "median_s": statistics.median(times), "runs": len(times),
        "p_error_vs_report": float(np.max(np.abs(orbit.p - P_REPORT)))}
    return out


# ---------------------------------------------------------------------------- 3. complete sequence
def sequence_design(robot: CartPendulum, repeat: int) -> tuple[dict[str, Any], Any, Any]:
    rows: dict[str, list[float]] = {}
    bvp, ric, tot = [], [], []
    seq = ctl = None
    for _ in range(repeat):
        phases: dict[str, float] = {}
        t0 = time.perf_counter()
        seq = full_sequence(robot, progress=lambda name, s: phases.__setitem__(name, s))  # noqa: B023 - called in this iteration
        t1 = time.perf_counter()
        ctl = stabilize(robot, seq)
        t2 = time.perf_counter()
        bvp.append(t1 - t0)
        ric.append(t2 - t1)
        tot.append(t2 - t0)
        for k, s in phases.items():
            rows.setdefault(k, []).append(s)
    out = {"runs": repeat, "full_sequence_s": statistics.median(bvp), "stabilize_s": statistics.median(ric),
           "total_s": statistics.median(tot), "phases_s": {k: statistics.median(v) for k, v in rows.items()},
           "junction_error": float(np.max(seq.junction_errors())), "sequence_duration_s": seq.duration}
    return out, seq, ctl


# ---------------------------------------------------------------------------- 4./5. closed loop
def aba_yardstick(robot: CartPendulum) -> float:
    """Seconds per raw ``pin.aba`` call now (min of 5 blocks): the machine's speed at this moment.

    The shared machine's speed drifts by up to 50 % over tens of seconds; a step's cost
    in raw ABA calls, timed right next to the run, does not.
    """
    rng = np.random.default_rng(1)
    qr, vr, tr = rng.uniform(-1, 1, robot.nq), rng.uniform(-1, 1, robot.nq), rng.uniform(-1, 1, robot.nq)
    model, data, aba = robot.model, robot.data, pin.aba
    return min(_block(lambda: aba(model, data, qr, vr, tr, WORLD), 2000) for _ in range(5))


class _Constant:
    """A controller that always commands 0.5 N: what is left of a step is the simulator's own work."""

    def force(self, t: float, x: np.ndarray) -> float:
        return 0.5


def closed_loop(robot: CartPendulum, seq: Any, ctl: Any, repeat: int, quick: bool) -> dict[str, Any]:
    orbit = seq.phases[2].maneuver if seq.phases[2].maneuver.periodic else periodic_orbit(robot)
    lqr = tvlqr(robot, orbit)
    ceic = CEIC(robot)
    periods = 3 if quick else 10
    x0 = orbit.state(0.0)
    x0[1:robot.nq] += 0.01
    T_ceic = 3.0 if quick else 10.0
    runs = {
        "TV-LQR on the periodic orbit": (lambda: simulate(robot, lqr, x0, periods * orbit.duration, rate=1000.0),
                                         periods * orbit.duration),
        "complete sequence, switched TV-LQR": (lambda: run_sequence(robot, seq, ctl, rate=1000.0).result,
                                               seq.duration),
        "CEIC balancing (default reference)": (lambda: simulate(robot, ceic, robot.upright_state(), T_ceic,
                                                                rate=1000.0), T_ceic),
        # the simulator's own cost: a controller that returns a constant (RK4 + sample, hold, guards, records)
        "constant force (the simulator alone)": (lambda: simulate(robot, _Constant(), x0, periods * orbit.duration,
                                                                  rate=1000.0, limits=False),
                                                 periods * orbit.duration),
    }
    rtf: dict[str, Any] = {}
    recorded: dict[str, Any] = {}
    for name, (fn, simulated) in runs.items():
        aba_s = aba_yardstick(robot)
        times, res = repeated(fn, repeat)
        aba_s = min(aba_s, aba_yardstick(robot))
        recorded[name] = res
        step_s = statistics.median(times) / (res.t.size - 1)
        rtf[name] = {"simulated_s": simulated, "median_wall_s": statistics.median(times),
                     "real_time_factor": simulated / statistics.median(times), "success": bool(res.success),
                     "us_per_step": step_s * 1e6, "raw_aba_us": aba_s * 1e6, "step_in_raw_aba_calls": step_s / aba_s}
    # step latency: replay the recorded closed-loop states in order (a CEIC warm-starts its BEM
    # Newton solves from the previous step, so repeating one state would flatter it)
    latency: dict[str, Any] = {}
    for label, ctl_, name in (("TV-LQR force(t, x)", lqr, "TV-LQR on the periodic orbit"),
                              ("TV-LQR acceleration(t, x)", lqr, "TV-LQR on the periodic orbit"),
                              ("CEIC force(t, x)", ceic, "CEIC balancing (default reference)")):
        res = recorded[name]
        method = getattr(ctl_, label.split("(")[0].split()[-1])
        pairs = list(zip(res.t.tolist(), list(res.x)))[:3000]
        per_step = []
        for _ in range(5 if quick else 15):
            t0 = time.perf_counter()
            for t, xk in pairs:
                method(t, xk)
            per_step.append((time.perf_counter() - t0) / len(pairs))
        med = statistics.median(per_step)
        aba_s = aba_yardstick(robot)
        latency[label] = {"median_us": med * 1e6, "min_us": min(per_step) * 1e6, "steps": len(pairs),
                          "share_of_1kHz_period": med / 1e-3, "in_raw_aba_calls": med / aba_s}
    return {"real_time_factor": rtf, "latency": latency}


# ---------------------------------------------------------------------------- report
def _table(results: dict[str, Any]) -> str:
    lines = []
    meta = results["meta"]
    lines.append(f"tripend-pin benchmarks ({'quick' if meta['quick'] else 'full'}), {meta['cpus']} CPUs, load average "
                 f"{meta['load_before']} -> {meta['load_after']}; pinocchio {meta['pinocchio']}, numpy "
                 f"{meta['numpy']}, python {meta['python']}")
    pc = results["per_call"]
    lines.append("")
    lines.append(f"1. Per call, median [us] (x = time / tripend-pin's; sympy derivation "
                 f"{pc['sympy_derivation_s']:.2f} s; Drake: {pc['drake']})")
    peers = ["tripend-pin", "raw Pinocchio", "sympy closed form", "Drake"]
    head = f"{'operation':<46}" + "".join(f"{p:>22}" for p in peers)
    lines += [head, "-" * len(head)]
    for op, res in pc["ops"].items():
        cells = []
        for p in peers:
            if p not in res:
                missing = ("absent" if pc["drake"].startswith("absent") else "n/a") if p == "Drake" else "-"
                cells.append(f"{missing:>22}")
            elif p == "tripend-pin":
                cells.append(f"{res[p]['median_us']:>22.2f}")
            else:
                cells.append(f"{res[p]['median_us']:>12.2f} ({res[p]['time_over_tripend']:5.2f}x)")
        lines.append(f"{op:<46}" + "".join(cells))
    lines.append("   tripend-pin time / raw Pinocchio time: " + ", ".join(
        f"{op}: {1 / r['raw Pinocchio']['time_over_tripend']:.2f}" for op, r in pc["ops"].items()))
    lines.append("   agreement with tripend-pin (max |diff|): " + ", ".join(
        f"{p} {op}: {r[p]['max_abs_diff']:.1e}" for op, r in pc["ops"].items() for p in r
        if r[p]["max_abs_diff"] is not None and op in ("forward dynamics", "linearisation, force input (A, B)")))
    b = results["bvp"]
    lines.append("")
    lines.append("2. Periodic-orbit BVP (solve_bvp from the same 51-node mesh, p0 = 0.01)")
    for k in ("analytic fun_jac", "finite differences (fun_jac=None)"):
        r = b[k]
        lines.append(f"   {k:<36} {r['median_s']:8.3f} s  nodes {r['nodes']:5d}  iterations {r['iterations']:2d}  "
                     f"|p - p*| {r['p_error_vs_report']:.1e}  success {r['success']}")
    r = b["periodic_orbit() total (BVP + polish + dense reference)"]
    lines.append(f"   analytic Jacobian is {b['speedup']:.1f}x faster; periodic_orbit() end to end "
                 f"{r['median_s']:.3f} s (|p - p*| {r['p_error_vs_report']:.1e})")
    s = results["sequence"]
    lines.append("")
    lines.append(f"3. Complete sequence design, median of {s['runs']}: all BVPs {s['full_sequence_s']:.2f} s + all "
                 f"Riccati solutions {s['stabilize_s']:.2f} s = {s['total_s']:.2f} s  (per design: " +
                 ", ".join(f"{k} {v:.2f}" for k, v in s["phases_s"].items()) + ")")
    c = results["closed_loop"]
    lines.append("")
    lines.append("4. Closed-loop simulation at 1 kHz control (real-time factor = simulated s / wall s)")
    for k, r in c["real_time_factor"].items():
        lines.append(f"   {k:<40} {r['simulated_s']:7.2f} s simulated in {r['median_wall_s']:6.3f} s: "
                     f"{r['real_time_factor']:6.1f}x real time  (success {r['success']})")
        lines.append(f"   {'':<40} {r['us_per_step']:7.1f} us per 1 ms step = {r['step_in_raw_aba_calls']:5.1f} raw "
                     f"pin.aba calls (one took {r['raw_aba_us']:.2f} us next to this run)")
    lines.append("")
    lines.append("5. Controller step latency, replaying the states of the runs above in order "
                 "(1 kHz budget: 1000 us per step on one core)")
    for k, r in c["latency"].items():
        lines.append(f"   {k:<28} {r['median_us']:8.2f} us = {r['in_raw_aba_calls']:5.1f} raw pin.aba calls  "
                     f"({100 * r['share_of_1kHz_period']:.1f} % of a 1 kHz period)")
    lines.append("")
    lines.append("6. Speed targets (ratios measured in this run, so the machine's drifting speed cancels)")
    ops, rtf, lat = pc["ops"], c["real_time_factor"], c["latency"]
    targets = [
        ("mass_matrix / raw crba", 1 / ops["mass matrix"]["raw Pinocchio"]["time_over_tripend"], 2.5),
        ("forward_dynamics / raw aba", 1 / ops["forward dynamics"]["raw Pinocchio"]["time_over_tripend"], 2.5),
        ("TV-LQR closed-loop 1 ms step [raw aba calls]",
         rtf["TV-LQR on the periodic orbit"]["step_in_raw_aba_calls"], 12.0),
        ("CEIC closed-loop 1 ms step [raw aba calls]",
         rtf["CEIC balancing (default reference)"]["step_in_raw_aba_calls"], 35.0),
        ("CEIC force(t, x) alone [raw aba calls]", lat["CEIC force(t, x)"]["in_raw_aba_calls"], None),
        ("simulator alone, constant force [raw aba calls]",
         rtf["constant force (the simulator alone)"]["step_in_raw_aba_calls"], None),
    ]
    for name, value, bound in targets:
        verdict = "" if bound is None else f"target <= {bound:g}: {'met' if value <= bound else 'not met'}"
        lines.append(f"   {name:<50} {value:6.2f}   {verdict}")
    return "\n".join(lines)


def _write_json(path: Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions (under about a minute)")
    ap.add_argument("--json", type=Path, default=HERE / "results.json", help="where to write the results")
    args = ap.parse_args(argv)
    quick = bool(args.quick)
    robot = CartPendulum.default()
    meta = {"quick": quick, "cpus": os.cpu_count(), "load_before": [round(x, 2) for x in os.getloadavg()],
            "python": platform.python_version(), "numpy": np.__version__, "pinocchio": pin.__version__,
            "machine": platform.machine(), "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    results: dict[str, Any] = {"meta": meta}
    t0 = time.perf_counter()
    results["per_call"] = per_call(robot, 7 if quick else 21, 0.01 if quick else 0.03)
    results["bvp"] = bvp_jacobian(robot, 1 if quick else 3)
    results["sequence"], seq, ctl = sequence_design(robot, 1 if quick else 3)
    results["closed_loop"] = closed_loop(robot, seq, ctl, 1 if quick else 3, quick)
    meta["load_after"] = [round(x, 2) for x in os.getloadavg()]
    meta["wall_s"] = time.perf_counter() - t0
    print(_table(results))
    print(f"\n(benchmark wall time {meta['wall_s']:.1f} s; JSON: {args.json})")
    _write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
