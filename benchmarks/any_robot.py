"""Design for any robot (issue 13): ``python benchmarks/any_robot.py [--quick] [--json FILE] [--only NAME ...]``.

For robots that are not in the package (the "experimental" preset, the bundled set with
``a, m, J, d`` drawn within +-5 % (seeded), chains of 1, 2 and 4 links with our own data)
one process measures, with a cold design cache (a fresh temporary folder):

* the automatic design of the complete sequence (``full_sequence(robot, durations="auto")``),
  its wall time, each phase's duration, peak acceleration and force, utilisation and the
  boundary error of its forward integration (the automatic design's check,
  ``design.search.exactness``: Radau at rtol 1e-12), its amplification and, where that exceeds
  1e9, the two-sided check's junction error;
* the same call again (warm cache);
* the closed loop of the sequence (switched TV-LQR, 1 kHz, cart-force input) from the
  hanging rest: the end error against the hanging rest, at the end of the swing-down and
  after one more second held at the hanging rest (``full_sequence(..., settle=1.0)``, balancing LQR);
* for the quadruple pendulum (``quadruple``): swing-up and orbit (target < 5 min), each phase's
  design time and the warm time; ``"quadruple sequence"``: its complete sequence as for the others;
* the bundled robot's report sequence (``durations=None``) for the demo's time budget;
* beside it, when ``pydrake`` is importable, the design time of the bundled swing-up by
  ``DirectCollocation`` + SNOPT (``optimal_peer.py``; warm-started from the package's own
  design, so a lower bound on Drake's time from scratch); without pydrake: "absent".

benchmarks/README.md ("Design for any robot") holds the last measured table.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from run import aba_yardstick  # noqa: E402  (benchmarks/run.py: one raw pin.aba call, timed now)
from tripend_pin import CartPendulum, DesignError, Parameters  # noqa: E402
from tripend_pin._io import atomic_write_text, to_jsonable  # noqa: E402
from tripend_pin.closed_loop import run_sequence  # noqa: E402
from tripend_pin.design import full_sequence, periodic_orbit, swing_up  # noqa: E402
from tripend_pin.design.auto import AUTO, AutoOptions  # noqa: E402
from tripend_pin.design.least_norm import maneuver_amplification  # noqa: E402
from tripend_pin.design.search import exactness  # noqa: E402


def perturbed(seed: int, spread: float = 0.05) -> Parameters:
    """The bundled set with a, m, J, d drawn within +-spread (seeded)."""
    rng = np.random.default_rng(seed)
    p = Parameters.preset("adjusted")
    return p.replace(**{f: tuple(float(v) * (1 + rng.uniform(-spread, spread)) for v in getattr(p, f))
                        for f in ("a", "m", "J", "d")})


ROBOTS: dict[str, Parameters] = {
    "experimental": Parameters.preset("experimental"),
    "bundled +-5 % (seed 1)": perturbed(1),
    "bundled +-5 % (seed 2)": perturbed(2),
    "bundled +-5 % (seed 3)": perturbed(3),
    "single": Parameters(l=(0.3,), a=(0.15,), m=(0.5,), J=(0.004,), d=(0.001,)),
    "double": Parameters(l=(0.35, 0.45), a=(0.18, 0.21), m=(0.7, 0.5), J=(0.0071, 0.0084), d=(0.005, 0.003)),
    "quadruple": Parameters(l=(0.25, 0.3, 0.35, 0.4), a=(0.13, 0.15, 0.17, 0.19), m=(0.5, 0.45, 0.4, 0.35),
                            J=(0.0026, 0.0034, 0.0041, 0.0047), d=(0.002,) * 4),
}


def phase_row(name: str, m: Any) -> dict[str, Any]:
    f = m.feasibility()
    ratio, binding = f.utilisation, f.binding
    return {"phase": name, "duration": m.duration, "n_params": int(m.p.size), "peak_acceleration":
            f.peak_acceleration, "peak_force": f.peak_force, "utilisation": ratio, "binding": binding,
            "feasible": f.ok, **dict(zip(("confirmed", "boundary_error", "junction_error"), exactness(m))),
            "amplification": maneuver_amplification(m)}


def sequence_case(name: str, params: Parameters, cache: Path, closed_loop: bool = True) -> dict[str, Any]:
    robot = CartPendulum.from_parameters(params)
    opts = AutoOptions(cache=cache, progress=False)
    t0 = time.perf_counter()
    try:
        seq = full_sequence(robot, cycles=2, durations=AUTO, auto=opts)
    except DesignError as exc:
        return {"robot": name, "n": robot.n_links, "error": str(exc), "cold_s": time.perf_counter() - t0}
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    full_sequence(robot, cycles=2, durations=AUTO, auto=opts)
    warm = time.perf_counter() - t0
    seen: dict[str, Any] = {}
    for ph in seq.phases:
        key = ph.name.split("_")[0] if ph.name.startswith("periodic") else ph.name
        seen.setdefault(key, phase_row(key, ph.maneuver))
    out: dict[str, Any] = {"robot": name, "n": robot.n_links, "cold_s": cold, "warm_s": warm,
                           "phases": list(seen.values())}
    if closed_loop:
        t0 = time.perf_counter()
        run = run_sequence(robot, seq)
        out["closed_loop_end_error"] = run.final_error
        out["closed_loop_s"] = time.perf_counter() - t0
        settled = full_sequence(robot, cycles=2, durations=AUTO, auto=opts, settle=1.0)  # warm: the same designs
        out["closed_loop_end_error_after_1s_hold"] = run_sequence(robot, settled).final_error
    return out


def quadruple_case(params: Parameters, cache: Path) -> dict[str, Any]:
    robot = CartPendulum.from_parameters(params)
    opts = AutoOptions(cache=cache, progress=False)
    out: dict[str, Any] = {"robot": "quadruple (swing-up + orbit)", "n": 4, "phases": []}
    total = 0.0
    for kind, make in (("swing_up", lambda: swing_up(robot, AUTO, AUTO, auto=opts)),
                       ("periodic", lambda: periodic_orbit(robot, AUTO, AUTO, auto=opts))):
        t0 = time.perf_counter()
        try:
            m = make()
            seconds = time.perf_counter() - t0
            out["phases"].append({**phase_row(kind, m), "design_s": seconds})
        except DesignError as exc:
            seconds = time.perf_counter() - t0
            out["phases"].append({"phase": kind, "error": str(exc), "design_s": seconds})
        total += seconds
    out["cold_s"] = total  # the designs' time, without the forward integrations of the report
    t0 = time.perf_counter()
    swing_up(robot, AUTO, AUTO, auto=opts)
    periodic_orbit(robot, AUTO, AUTO, auto=opts)
    out["warm_s"] = time.perf_counter() - t0
    return out


def bundled_case() -> dict[str, Any]:
    robot = CartPendulum.default()
    t0 = time.perf_counter()
    seq = full_sequence(robot, cycles=5)
    design_s = time.perf_counter() - t0
    run = run_sequence(robot, seq)
    return {"robot": "bundled (report durations)", "n": 3, "cold_s": design_s, "closed_loop_end_error":
            run.final_error, "closed_loop_s": time.perf_counter() - t0 - design_s}


def drake_case() -> dict[str, Any]:
    import optimal_peer

    ok, why = optimal_peer.drake_status()
    robot = CartPendulum.default()
    t0 = time.perf_counter()
    square = swing_up(robot)
    ours = time.perf_counter() - t0
    out: dict[str, Any] = {"package_swing_up_s": ours}
    if not ok:
        out["drake"] = f"absent ({why})"
        return out
    system = optimal_peer.cart_acceleration_system(robot)
    res = optimal_peer.drake_solve(system, square, 101)
    replay = optimal_peer.assess_foh(robot, res["t"], res["u"], square.state(0.0), square.state(square.duration))
    out["drake"] = {"time_s": res["time_s"], "success": res["success"], "cost": res["cost"],
                    "replay_error": replay.get("replay_error")}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=[*ROBOTS, "quadruple sequence", "bundled", "drake"],
                    help="run only these cases")
    ap.add_argument("--no-closed-loop", action="store_true", help="skip the closed-loop runs")
    ap.add_argument("--json", type=Path, help="also write the results here")
    args = ap.parse_args(argv)
    todo = args.only or [*ROBOTS, "bundled", "drake"]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in todo:
            cache = Path(tmp) / name.replace(" ", "_")
            before = aba_yardstick(CartPendulum.default())
            if name == "bundled":
                r = bundled_case()
            elif name == "drake":
                r = drake_case()
            elif name == "quadruple":
                r = quadruple_case(ROBOTS[name], cache)
            elif name == "quadruple sequence":
                r = sequence_case(name, ROBOTS["quadruple"], cache, closed_loop=not args.no_closed_loop)
            else:
                r = sequence_case(name, ROBOTS[name], cache, closed_loop=not args.no_closed_loop)
            # the machine's speed drifts: the cold time also in raw pin.aba calls of the bundled robot,
            # timed right before and after the case (the faster of the two)
            aba_s = min(before, aba_yardstick(CartPendulum.default()))
            if "cold_s" in r:
                r["cold_in_raw_aba_calls"] = r["cold_s"] / aba_s
            r["raw_aba_us"] = aba_s * 1e6
            results.append(r)
            print(json.dumps(to_jsonable(r, nonfinite_as_null=True)), flush=True)
    if args.json:
        atomic_write_text(args.json, json.dumps(to_jsonable(results, nonfinite_as_null=True), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
