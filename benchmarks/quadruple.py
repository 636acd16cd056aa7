"""The quadruple pendulum's five phases with spare terms: ``python benchmarks/quadruple.py [--closed-loop]``.

The benchmark's quadruple (``any_robot.ROBOTS["quadruple"]``), designed cold (a fresh
``TRIPEND_CACHE``) by :func:`tripend_pin.design.spare_scan.spare_phases`: the orbit (the top
link's rate free), the entry continued from it, the defuse from the entry's mirrored time
reversal, the swing-up continued from the hanging rest, the swing-down from its time reversal.
Per phase: the duration found, the peaks against the limits, the utilisation and binding
limit, the boundary error of the forward integration (``Maneuver.verify``, Radau rtol 1e-12),
whether the design is feasible and verified (<= 1e-6), and the wall and CPU seconds of the
phase's search; then the total of swing-up + orbit (target < 5 min on the 2-core machine).
A phase with no feasible, verified design reports its best converged one.

With ``--closed-loop``: the complete sequence (swing-up, entry, 2 periods, defuse, swing-down,
1 s held at the hanging rest) under the switched TV-LQR at 1 kHz with the cart force as input
(``tripend_pin.closed_loop.run_sequence``), and its end error against the hanging rest.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from any_robot import ROBOTS  # noqa: E402
from tripend_pin import CartPendulum  # noqa: E402
from tripend_pin._io import atomic_write_text, to_jsonable  # noqa: E402
from tripend_pin.closed_loop import run_sequence  # noqa: E402
from tripend_pin.design import ManeuverSequence, hold  # noqa: E402
from tripend_pin.design.spare_scan import SpareOutcome, spare_phases  # noqa: E402


def phase_row(kind: str, outcome: SpareOutcome) -> dict[str, Any]:
    """The best design of a phase (else its best converged one) against the limits, with the search's time."""
    ranked = outcome.ranked()
    row: dict[str, Any] = {"phase": kind, "seconds": outcome.seconds, "candidates": len(outcome.candidates)}
    if not ranked:
        row["error"] = outcome.candidates[0].message if outcome.candidates else "not searched"
        return row
    m, c = outcome.maneuvers[ranked[0]], outcome.candidates[ranked[0]]
    assert m is not None
    f = m.feasibility()
    row.update(duration=m.duration, n_params=int(m.p.size), seed=m.settings.get("seed"), peaks=f.peaks,
               utilisation=f.utilisation, binding=f.binding, within_limits=f.ok, boundary_error=c.boundary_error,
               feasible_and_verified=c.feasible, rate=c.rate)
    return row


def closed_loop(robot: CartPendulum, found: dict[str, Any]) -> dict[str, Any]:
    """The sequence of the designs found under the switched TV-LQR, with 1 s held at the hanging rest."""
    parts = [found[k] for k in ("swing_up", "entry", "periodic", "periodic", "defuse", "swing_down")]
    names = ["swing_up", "entry", "periodic_1", "periodic_2", "defuse", "swing_down"]
    seq = ManeuverSequence(parts + [hold(robot, "d" * robot.n_links, 1.0)], names + ["hold"])
    t0 = time.perf_counter()
    run = run_sequence(robot, seq)
    return {"closed_loop_end_error": run.final_error, "closed_loop_s": time.perf_counter() - t0,
            "sequence_duration": seq.duration}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--closed-loop", action="store_true", help="also run the complete sequence in closed loop")
    ap.add_argument("--json", type=Path, help="also write the results here")
    args = ap.parse_args(argv)
    robot = CartPendulum.from_parameters(ROBOTS["quadruple"])
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["TRIPEND_CACHE"] = tmp  # cold: nothing designed before is reused
        wall, cpu = time.perf_counter(), time.process_time()
        outcomes = spare_phases(robot)
        result: dict[str, Any] = {"robot": "quadruple", "n": robot.n_links, "wall_s": time.perf_counter() - wall,
                                  "cpu_s": time.process_time() - cpu}
    rows = [phase_row(k, outcomes[k]) for k in ("swing_up", "periodic", "entry", "defuse", "swing_down")]
    result["phases"] = rows
    result["swing_up_plus_orbit_s"] = outcomes["swing_up"].seconds + outcomes["periodic"].seconds
    for row in rows:
        print(json.dumps(to_jsonable(row, nonfinite_as_null=True)), flush=True)
    print(json.dumps({"swing_up_plus_orbit_s": result["swing_up_plus_orbit_s"], "all_five_s": result["wall_s"],
                      "all_five_cpu_s": result["cpu_s"]}), flush=True)
    if args.closed_loop:
        found = {k: o.maneuvers[o.ranked()[0]] for k, o in outcomes.items() if o.ranked()}
        if len(found) == 5:
            result.update(closed_loop(robot, found))
            print(json.dumps({k: result[k] for k in ("closed_loop_end_error", "closed_loop_s",
                                                     "sequence_duration")}), flush=True)
        else:
            print(json.dumps({"closed_loop": f"skipped: no design of {sorted(set(outcomes) - set(found))}"}))
    if args.json:
        atomic_write_text(args.json, json.dumps(to_jsonable(result, nonfinite_as_null=True), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
