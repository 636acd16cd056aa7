"""The exported C controller on a rig stand-in, and its run compared with the design.

    python docs/make_compare_figure.py [OUT_DIR]

Exports the shipped complete sequence as C, compiles it (system C compiler), runs it in the
loop on a plant whose link masses and inertias are 1 % off the model (seeded), with process
noise, at 1 kHz, and compares the logged run with the design (start found from the motion of a
log that began 0.4 s early). Prints the per-phase table of docs/rig.md and writes
``compare.png`` and one figure per phase (default: docs/figures/, of which docs/rig.md shows
``compare.png`` and the entry's figure).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from tripend_pin import trajio
from tripend_pin.comparison import compare_run
from tripend_pin.export import export
from tripend_pin.export.compiled import CompiledController, compile_controller
from tripend_pin.figures.comparison import plot_comparison, plot_phase_comparison
from tripend_pin.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else ROOT / "docs" / "figures"
    seq = trajio.load(ROOT / "trajectories" / "sequence.npz")
    rng = np.random.default_rng(7)
    p = seq.robot.parameters
    plant = seq.robot.with_parameters(m=tuple(np.array(p.m) * (1 + 0.01 * rng.uniform(-1, 1, p.n_links))),
                                      J=tuple(np.array(p.J) * (1 + 0.01 * rng.uniform(-1, 1, p.n_links))))
    with tempfile.TemporaryDirectory() as tmp:
        export(seq, "c", Path(tmp) / "c")
        ctl = CompiledController(compile_controller(Path(tmp) / "c"))
        res = simulate(plant, ctl, seq.state(0.0), seq.duration, rate=1000.0, process_noise=0.01, seed=7)
    pre = 400  # the logger started 0.4 s before the controller
    t = np.arange(pre + res.t.size) * 1e-3
    x = np.vstack([np.repeat(res.x[:1], pre, axis=0), res.x])
    f = np.r_[np.zeros(pre), res.force]
    cmp = compare_run(seq, t, x, f)
    print(f"start {cmp.start:.3f} s ({cmp.aligned_by}), run ended: {res.success}")
    print(cmp.summary_table())
    files = plot_comparison(cmp, out, prefix="compare")
    entry = [i for i, ph in enumerate(cmp.phases) if ph.name == "entry"][0]
    files.append(plot_phase_comparison(cmp, entry, out / "compare_entry.png"))
    for f_ in files[:1] + files[-1:]:
        print(f"wrote {f_}")
    for f_ in files[1:-1]:
        f_.unlink()  # the docs show the whole run and the entry only
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
