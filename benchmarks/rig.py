"""Monte Carlo of the rig pipeline (issue 15, item 4): identify, redesign, stabilise, next to the nominal controller.

``python benchmarks/rig.py [OUT.json] [--plants 5%=100,2%=50,10%=50] [--auto infeasible]
[--duration 40] [--workers 1]`` draws seeded plants (:func:`tripend_pin.rig_study.study_plants`:
``a, m, J, d`` of every link times ``1 + sigma z``, the robustness study's draws), runs
:func:`tripend_pin.rig.commission`'s stages on each (excite the plant, identify with the
nominal masses, redesign, TV-LQR + EKF through the rig's sensors) and the nominal controller
(orbit, TV-LQR and EKF of the nominal robot, same sensors) on the same plant, prints the
table after every spread and saves the outcomes (with each identified model's
link-acceleration error against its plant) as JSON.  ``--workers`` plants run at a time
(default 1: the machine is shared).
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

from tripend_pin import CartPendulum
from tripend_pin._io import atomic_write_text
from tripend_pin.identification import excitation
from tripend_pin.rig import RigSettings
from tripend_pin.rig_study import RigStudy, monte_carlo

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str]) -> None:
    out = Path(next((a for a in argv if a.endswith(".json")), "/tmp/rig_study.json"))
    plan = {0.05: 100, 0.02: 50, 0.10: 50}
    if "--plants" in argv:
        plan = {float(k.rstrip("%")) / 100: int(v)
                for k, v in (kv.split("=") for kv in argv[argv.index("--plants") + 1].split(","))}
    auto = argv[argv.index("--auto") + 1] if "--auto" in argv else "infeasible"
    duration = float(argv[argv.index("--duration") + 1]) if "--duration" in argv else 40.0
    workers = int(argv[argv.index("--workers") + 1]) if "--workers" in argv else 1
    robot = CartPendulum.default()
    settings = RigSettings(auto=auto, duration=duration)
    t0 = time.perf_counter()
    exc = excitation(robot, settings.duration, settings.excitation)
    print(f"excitation designed in {time.perf_counter() - t0:.1f} s", flush=True)
    outcomes = []
    for sigma, n in plan.items():
        t1 = time.perf_counter()
        study = monte_carlo(robot, (sigma,), n, settings, seed=0, exc=exc, progress=False, max_workers=workers)
        outcomes += study.outcomes
        total = RigStudy(sorted(outcomes, key=lambda o: (o.sigma, o.index)), 0)
        wall = time.perf_counter() - t1
        print(f"sigma {sigma:.0%}: {n} plants in {wall:.0f} s wall ({wall / n:.1f} s per plant)", flush=True)
        print(total.table(), flush=True)
        atomic_write_text(out, json.dumps({"auto": auto, "duration": duration, "wall": time.perf_counter() - t0,
                                           "outcomes": [dataclasses.asdict(o) for o in total.outcomes]},
                                          indent=1, allow_nan=True))
    print(f"total {time.perf_counter() - t0:.0f} s wall", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
