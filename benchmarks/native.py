"""The compiled engine beside scipy on Pinocchio: ``python benchmarks/native.py [--json FILE]``.

One process times, on the bundled swing-up (2.1 s, ``trajectories/swing_up.npz``), the same
integration three ways, with one raw ``pin.aba`` call timed in the same run as the yardstick:

* the links alone (``BVPProblem.trajectory``): scipy's DOP853 on Pinocchio against the engine's
  DOP853, at rtol 1e-12 (both take the same steps: the evaluation counts are printed);
* the links with the variational equations (``BVPProblem.flow``, the 6 x (6 + k) sensitivities
  of multiple shooting);
* the automatic design's check: Radau at rtol 1e-12 on Pinocchio (``Maneuver.verify``) against
  the engine's DOP853 in extended precision at rtol 1e-15 (``method="extended"``), with the
  boundary error each reports;
* the collocation terms of ``solve_bvp`` (accelerations and Jacobians at 832 mesh nodes).

Medians of interleaved repetitions; JSON to ``benchmarks/native.json`` (atomic) unless ``--json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from run import aba_yardstick  # noqa: E402  (benchmarks/run.py: one raw pin.aba call, timed now)
from tripend_pin import trajio  # noqa: E402
from tripend_pin._io import atomic_write_text, to_jsonable  # noqa: E402
from tripend_pin.design.solvers.bvp_problem import BVPProblem  # noqa: E402
from tripend_pin.native import build_failure  # noqa: E402


def _median(fn: Callable[[], Any], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=HERE / "native.json")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    m = trajio.load(HERE.parent / "trajectories" / "swing_up.npz")
    robot, T = m.robot, m.duration
    links = [1, 2, 3, 5, 6, 7]
    native = BVPProblem(robot, m.series, m.x[0, links], m.x[-1, links])
    if native.engine is None:
        print(f"no compiled engine: {build_failure()}")
        return 1
    pinocchio = BVPProblem(robot, m.series, m.x[0, links], m.x[-1, links])
    pinocchio.engine = None  # the Pinocchio path through scipy
    engine = native.engine
    aba = aba_yardstick(robot)
    rows: list[dict[str, Any]] = []

    def row(name: str, slow: Callable[[], Any], fast: Callable[[], Any], what: str) -> None:
        ts, tf = [], []
        for _ in range(args.repeat):  # interleaved: the machine's drift hits both alike
            ts.append(_median(slow, 1))
            tf.append(_median(fast, 1))
        s, f = statistics.median(ts), statistics.median(tf)
        rows.append({"case": name, "pinocchio_s": s, "native_s": f, "speed_up": s / f, "note": what})
        print(f"{name:44s} Pinocchio {s * 1e3:9.2f} ms   native {f * 1e3:8.3f} ms   {s / f:6.1f}x   {what}")

    res = engine.integrate(m.series.acceleration_input(m.p), (0.0, T), native.ya, "links", rtol=1e-12)
    sol = solve_ivp(pinocchio.rhs(m.p), (0.0, T), pinocchio.ya, method="DOP853", rtol=1e-12, atol=1e-12)
    row("links, DOP853 rtol 1e-12", lambda: pinocchio.trajectory(0.0, T, pinocchio.ya, m.p),
        lambda: native.trajectory(0.0, T, native.ya, m.p),
        f"evaluations: scipy {sol.nfev}, engine {res.nfev}")
    per_eval = rows[-1]["native_s"] / res.nfev
    row("links + variational (6 x 12), rtol 1e-12", lambda: pinocchio.flow(0.0, T, pinocchio.ya, m.p),
        lambda: native.flow(0.0, T, native.ya, m.p), "")
    radau = m.verify(method="Radau", rtol=1e-12).boundary_error
    ext = m.verify(method="extended", rtol=1e-15).boundary_error
    row("check: Radau 1e-12 / extended DOP853 1e-15", lambda: m.verify(method="Radau", rtol=1e-12),
        lambda: m.verify(method="extended", rtol=1e-15), f"boundary error: Radau {radau:.3g}, extended {ext:.3g}")
    t_mesh = np.linspace(0.0, T, 832)
    y_mesh = pinocchio.fun(t_mesh, np.zeros((6, 832)) + native.ya[:, None], m.p)  # a plausible mesh state
    y_mesh = native.ya[:, None] + 0.1 * y_mesh
    row("collocation terms, 832 nodes (fun_jac)", lambda: pinocchio.fun_jac(t_mesh, y_mesh, m.p),
        lambda: native.fun_jac(t_mesh, y_mesh, m.p), "")
    print(f"raw pin.aba {aba * 1e6:.2f} us; one engine evaluation inside DOP853 {per_eval * 1e6:.2f} us "
          f"({per_eval / aba:.2f} raw aba calls, stepping included)")
    out = {"raw_aba_us": aba * 1e6, "engine_evaluation_us": per_eval * 1e6, "rows": rows,
           "boundary_error": {"radau_1e-12": radau, "extended_1e-15": ext}}
    atomic_write_text(args.json, json.dumps(to_jsonable(out, nonfinite_as_null=True), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
