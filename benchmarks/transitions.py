"""All equilibrium transitions of the bundled triple pendulum, cold and warm: ``python benchmarks/transitions.py``.

Designs and stabilises the ``2^n (2^n - 1)`` transitions (56 for the bundled robot)
with :func:`tripend_pin.transitions_catalog.catalog` twice in one process: *cold*
into an empty cache folder (every design, forward-integration check and closed-loop
run computed), then *warm* from that folder (everything read back).  Prints the wall
times, how many transitions were designed, feasible within the bundled limits and
stabilised (closed loop at 1 kHz with cart-force input ending within 1e-3 of the
goal), the full table, and with ``--out DIR`` writes the catalogue files
(``tripend transitions`` does the same from the command line).

Options: ``--workers N`` (default one per core), ``--links N`` (a chain of the first
N links of the bundled robot), ``--cache DIR`` (default a fresh temporary folder, so
the first run is cold), ``--json FILE`` (the numbers), ``--figure PNG`` (the matrix
coloured by duration, e.g. ``docs/figures/transitions.png``).  The CPU time printed is
that of the worker processes (``RUSAGE_CHILDREN``); the load averages are the machine's
at the start and at the end (other jobs share the cores).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from tripend_pin import CartPendulum, Parameters
from tripend_pin.transitions_catalog import catalog


def robot_of(links: int | None) -> CartPendulum:
    """The bundled robot, or the chain of its first ``links`` links."""
    p = Parameters.preset("adjusted")
    if links is None or links == len(p.l):
        return CartPendulum.from_parameters(p)
    return CartPendulum.from_parameters(p.replace(l=p.l[:links], a=p.a[:links], m=p.m[:links], J=p.J[:links],
                                                  d=p.d[:links]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--links", type=int)
    ap.add_argument("--cache", type=Path)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--figure", type=Path, help="write the matrix figure (coloured by duration) here")
    ap.add_argument("--progress", action="store_true", help="progress bars on stderr")
    args = ap.parse_args()
    robot = robot_of(args.links)
    with tempfile.TemporaryDirectory() as tmp:
        cache = args.cache or Path(tmp)
        times, cpu, tables = {}, {}, {}
        load = {"start": os.getloadavg()}
        for kind in ("cold", "warm"):
            t0 = time.perf_counter()
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            with ProcessPoolExecutor(args.workers) as pool:
                tables[kind] = catalog(robot, pool, cache=cache, progress=args.progress)
            times[kind] = time.perf_counter() - t0
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu[kind] = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
        load["end"] = os.getloadavg()
    table = tables["cold"]
    counts = table.counts()
    print(f"robot: {robot!r}, {args.workers} workers, load average (1, 5, 15 min) "
          f"{' '.join(f'{v:.1f}' for v in load['start'])} at the start, "
          f"{' '.join(f'{v:.1f}' for v in load['end'])} at the end")
    print(f"cold: {times['cold']:.1f} s wall, {cpu['cold']:.0f} s CPU of the workers   "
          f"warm: {times['warm']:.2f} s wall")
    print(f"designed {counts['designed']}/{counts['total']}, verified {counts['verified']}, "
          f"feasible {counts['feasible']}, stabilised {counts['stabilised']}")
    print(table.markdown())
    if args.figure:
        from tripend_pin.figures.transitions import plot_matrix

        print(f"wrote {plot_matrix(table, args.figure)}")
    if args.out:
        from tripend_pin.figures.transitions import write_catalog
        from tripend_pin.transitions_catalog import run_tour

        run = run_tour(robot, table)
        write_catalog(table, args.out, run)
        worst = max(p.max_tracking_error for p in run.phases)
        print(f"tour: {run.result.t[-1]:.1f} s, ends {run.final_error:.1e} from hanging at rest, "
              f"largest tracking error {worst:.1e}")
        print(f"wrote {args.out}")
    if args.json:
        args.json.write_text(json.dumps({"times": times, "cpu": cpu, "load": load, "counts": counts,
                                         "workers": args.workers}, indent=1))


if __name__ == "__main__":
    main()
