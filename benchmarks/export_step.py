"""Time of one step of the exported C controller against the Python controller and raw ``pin.aba``.

    python benchmarks/export_step.py [--calls 200000]

Exports the shipped complete sequence (``trajectories/sequence.npz``) as C, compiles it with
the system compiler (``-std=c99 -O2``) together with a small timing main, and measures in the
same run:

* the C step ``tripend_control(t, x, &F, &u)`` in a C loop (ns per call, over a sweep of
  times along the sequence so that the table lookups are not all cached);
* the same step called from Python through ctypes (what a software-in-the-loop test pays);
* the Python controller's ``force(t, x)`` (the step :func:`tripend_pin.simulate.simulate` calls);
* raw ``pin.aba`` on the robot's model (the unit the other benchmarks use).

It also prints the largest difference between the C and the Python step over the sweep.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from tripend_pin import trajio
from tripend_pin.export import controller_export, write_export
from tripend_pin.export.compiled import C_FLAGS, CompiledController, compile_controller, find_c_compiler

ROOT = Path(__file__).resolve().parent.parent

MAIN = r"""
#include <stdio.h>
#include <time.h>
#include "tripend_controller.h"
int main(int argc, char **argv) {
    long calls = argc > 1 ? atol(argv[1]) : 200000, i;
    double x[TRIPEND_NX] = {0}, f, u, acc = 0.0;
    struct timespec a, b;
    int j;
    for (j = 0; j < TRIPEND_NX; ++j) x[j] = 0.01 * (j + 1);
    x[1] += 3.14159;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (i = 0; i < calls; ++i) {
        double t = TRIPEND_DURATION * (double)(i % 9973) / 9973.0;
        tripend_control(t, x, &f, &u);
        acc += f;
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%.3f %g\n", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / calls, acc);
    return 0;
}
"""


def _per_call(fn, calls: int) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=200000, help="C calls per measurement (Python: a tenth)")
    args = ap.parse_args()
    cc = find_c_compiler()
    if cc is None:
        print("no C compiler: nothing to measure")
        return 1
    seq = trajio.load(ROOT / "trajectories" / "sequence.npz")
    exp = controller_export(seq)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "c"
        t0 = time.perf_counter()
        write_export(exp, "c", folder)
        t_write = time.perf_counter() - t0
        t0 = time.perf_counter()
        lib = compile_controller(folder)
        t_compile = time.perf_counter() - t0
        lib_mb = lib.stat().st_size / 1e6
        (Path(tmp) / "bench.c").write_text(MAIN.replace("#include <time.h>", "#include <time.h>\n#include <stdlib.h>"))
        exe = Path(tmp) / "bench"
        subprocess.run([cc, *[f for f in C_FLAGS if f not in ("-shared", "-fPIC")], "-D_POSIX_C_SOURCE=199309L",
                        f"-I{folder}", "-o", str(exe), str(Path(tmp) / "bench.c"), str(folder / "tripend_controller.c"),
                        "-lm"], check=True)
        c_ns = min(float(subprocess.run([str(exe), str(args.calls)], capture_output=True, text=True, check=True)
                         .stdout.split()[0]) for _ in range(5))
        ctl = CompiledController(lib)
        rng = np.random.default_rng(1)
        ts = rng.uniform(0.0, seq.duration, 400)
        xs = seq.states(ts) + rng.normal(0.0, 0.05, (ts.size, seq.robot.nx))
        worst = max(max(abs(a - b) / max(abs(b), 1.0) for a, b in zip(ctl.step(t, x)[1:], exp.step(t, x)[1:]))
                    for t, x in zip(ts.tolist(), xs))
        n_py = max(1000, args.calls // 10)
        x = xs[0]
        ctypes_s = min(_per_call(lambda: ctl.force(5.0, x), n_py) for _ in range(3))
        py_s = min(_per_call(lambda: exp.controller.force(5.0, x), n_py) for _ in range(3))
        model = seq.robot.model
        data = model.createData()
        q, v, tau = np.zeros(model.nq), np.ones(model.nv), np.zeros(model.nv)
        aba_s = min(_per_call(lambda: pin.aba(model, data, q, v, tau), n_py) for _ in range(3))
    print(f"sequence: {len(exp.phases)} phases, {len(exp.controllers)} controllers, {exp.duration:.4g} s")
    print(f"write C {t_write:.2f} s, compile {t_compile:.2f} s (library {lib_mb:.1f} MB)")
    print(f"{'step':<34}{'ns/call':>10}{'raw aba':>10}")
    print(f"{'C loop (tripend_control)':<34}{c_ns:10.0f}{c_ns / (aba_s * 1e9):10.3f}")
    print(f"{'C through ctypes':<34}{ctypes_s * 1e9:10.0f}{ctypes_s / aba_s:10.3f}")
    print(f"{'Python controller.force':<34}{py_s * 1e9:10.0f}{py_s / aba_s:10.3f}")
    print(f"{'raw pin.aba':<34}{aba_s * 1e9:10.0f}{1.0:10.3f}")
    print(f"largest C - Python difference over 400 steps: {worst:.2e} (relative, floor 1)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
