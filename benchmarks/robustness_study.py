"""The Monte-Carlo robustness studies behind docs/robustness.md (not part of the unit tests).

Usage::

    python benchmarks/robustness_study.py OUT [VARIANT ...]

``VARIANT`` is any of ``tvlqr``, ``tvlqr_acceleration``, ``tvlqr_measurement``, ``tvlqr_process``,
``tvlqr_impulse``, ``ceic`` (default: all), or ``oat``: one parameter at a time changed by
-5, -2, -1, +1, +2, +5 % on the nominal orbit under TV-LQR (same success test as the study).
Each one writes ``OUT/<variant>/robustness_<controller>.{json,md,png}`` and prints its table.
Every variant uses ``seed = 0``, so reruns give identical files;
:func:`tripend_pin.robustness.rerun` repeats a saved study from its JSON.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from tripend_pin import robustness

SIGMAS = (0.0, 0.01, 0.02, 0.05)
BASE = robustness.StudySettings(sigmas=SIGMAS, seed=0)
VARIANTS = {
    # the periodic orbit under its TV-LQR, force input (the controller's force goes through its model)
    "tvlqr": BASE.replace(controller="tvlqr", plants=100),
    # the same with an ideal cart servo (the rig): the cart mass and friction no longer matter
    "tvlqr_acceleration": BASE.replace(controller="tvlqr", plants=100, input="acceleration"),
    # the nominal plant with one disturbance at a time (sigma = 0)
    "tvlqr_measurement": BASE.replace(controller="tvlqr", plants=100, sigmas=(0.0,), measurement_noise=1e-3,
                                      impulse_limit=False),
    "tvlqr_process": BASE.replace(controller="tvlqr", plants=100, sigmas=(0.0,), process_noise=0.05,
                                  impulse_limit=False),
    "tvlqr_impulse": BASE.replace(controller="tvlqr", plants=100, sigmas=(0.0,), impulse=0.001, impulse_limit=False),
    # CEIC tracking of 0.5 sin(0.5 t) for 15 s
    "ceic": BASE.replace(controller="ceic", plants=50, horizon=15.0),
}


def one_at_a_time(steps=(-0.05, -0.02, -0.01, 0.01, 0.02, 0.05)) -> str:
    """Markdown table: does the orbit survive when a single parameter is off by each step?"""
    import numpy as np

    from tripend_pin import CartPendulum
    from tripend_pin.control import tvlqr
    from tripend_pin.design.catalog import periodic_orbit
    from tripend_pin.simulate import simulate

    robot = CartPendulum.default()
    orbit = periodic_orbit(robot)
    ctl = tvlqr(robot, orbit)
    T = orbit.duration

    def survives(plant) -> bool:
        res = simulate(plant, ctl, orbit.state(0.0), 5 * T)
        last = res.t >= res.t[-1] - T - 1e-9
        ends = [int(round(k * T * 1000)) for k in range(1, 6)]  # period ends at 1 kHz
        turns = all(i < res.t.size and abs(res.x[i, 3] - res.reference[i, 3]) < np.pi for i in ends)
        return bool(res.success and turns and np.max(np.abs(res.error[last, 1:4])) < 0.2)

    p = robot.parameters
    rows = ["| parameter | " + " | ".join(f"{100 * s:+g} %" for s in steps) + " |",
            "|---|" + "---|" * len(steps)]
    for key in robustness.PERTURBED:
        values = np.atleast_1d(getattr(p, key))
        for i in range(values.size):
            cells = []
            for s in steps:
                v = values.copy()
                v[i] *= 1.0 + s
                change = {key: tuple(v)} if values.size > 1 else {key: float(v[0])}
                cells.append("ok" if survives(robot.with_parameters(**change)) else "**fails**")
            name = f"{key}_{i + 1}" if values.size > 1 else key
            rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__)
        return 2
    out = Path(argv[0])
    names = argv[1:] or list(VARIANTS)
    for name in names:
        if name == "oat":
            print(f"## one parameter at a time\n\n{one_at_a_time()}\n", flush=True)
            continue
        t0 = time.time()
        study = robustness.run(settings=VARIANTS[name], out=out / name)
        print(f"## {name} ({time.time() - t0:.0f} s wall)\n\n{study.table()}\n", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
