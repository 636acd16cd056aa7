"""Square and optimal designs side by side: ``python docs/make_optimal_figure.py [OUT.png]``.

Designs the periodic orbit and the swing-up of the bundled robot in the report's square
formulation and with ``objective="effort"`` and ``"peak"``, prints the table of
docs/design.md (design time, integral of u^2, peak |u|, peak |F|, cart travel, replay
error) and draws the cart acceleration and position of the square and the effort-optimal
designs (default output: docs/figures/optimal.png).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from tripend_pin import CartPendulum
from tripend_pin.design import optimize, periodic_orbit, swing_up
from tripend_pin.design.optimal import effort


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else Path(__file__).resolve().parent / "figures" / "optimal.png"
    robot = CartPendulum.default()
    rows, designs = [], {}
    for label, make in (("orbit", periodic_orbit), ("swing-up", swing_up)):
        t0 = time.perf_counter()
        square = make(robot)
        t_square = time.perf_counter() - t0
        designs[label] = {"square": (square, t_square)}
        for objective in ("effort", "peak"):
            t0 = time.perf_counter()
            m = optimize(square, objective)
            designs[label][objective] = (m, time.perf_counter() - t0)
        for kind, (m, seconds) in designs[label].items():
            f = m.feasibility()
            rows.append((label, kind, m.series.basis, m.series.n_params, seconds, effort(m.series, m.p)[0],
                         f.peak_acceleration, f.peak_force, f.cart_travel, m.verify().boundary_error))
    print("| manoeuvre | design | basis, n_params | time [s] | integral u^2 [m^2/s^3] | peak abs(u) [m/s^2] "
          "| peak abs(F) [N] | cart travel [m] | replay error |")
    print("|---|---|---|---|---|---|---|---|---|")
    for label, kind, basis, k, seconds, J, peak, force, travel, err in rows:
        print(f"| {label} | {kind} | {basis}, {k} | {seconds:.2f} | {J:.1f} | {peak:.2f} | {force:.1f} | "
              f"{travel[0]:.3f} .. {travel[1]:.3f} | {err:.1e} |")
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex="col")
    for col, label in enumerate(("orbit", "swing-up")):
        for kind, style in (("square", "C0-"), ("effort", "C3-")):
            m = designs[label][kind][0]
            t = np.linspace(0.0, m.duration, 2000)
            axes[0, col].plot(t, m.controls(t), style, label=f"{kind} ({effort(m.series, m.p)[0]:.0f} m^2/s^3)")
            axes[1, col].plot(t, m.states(t)[:, 0], style, label=kind)
        axes[0, col].set_title(f"{label}: cart acceleration u [m/s^2]")
        axes[1, col].set_title(f"{label}: cart position x_c [m]")
        axes[1, col].set_xlabel("t [s]")
        axes[0, col].legend(loc="best", fontsize=8)
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=90)
    tmp.replace(out)
    print(f"figure: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
