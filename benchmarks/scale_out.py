"""Speed-up from 1 to 2 dask.distributed worker processes: ``python benchmarks/scale_out.py``.

Runs two studies on ``dask.distributed.LocalCluster(n_workers=W, threads_per_worker=1,
processes=True)`` for ``W = 1`` and ``W = 2`` (through ``client.get_executor()``), then on a
local ``ProcessPoolExecutor(2)``:

* ``catalogue``: :func:`tripend_pin.transitions_catalog.catalog` of the chain of the first
  ``--links`` links of the bundled robot (default 3, the bundled robot itself: 56 transitions),
  designed, verified and stabilised into an empty cache folder (a fresh one per run: every run
  is cold);
* ``monte_carlo``: :func:`tripend_pin.robustness.run`, the periodic orbit of the bundled robot
  under its TV-LQR on ``--plants`` plants per spread at spreads 0 and 2 % (seed 0, no impulse
  limit: its bisection runs one simulation at a time).

The cluster's start-up (and the workers' first import of the package; a ``fork``-started
process pool inherits the imported modules) is timed apart from the study.  Prints per run the
wall time, the speed-up ``wall(1 worker) / wall(run)``, the CPU time of the workers
(``RUSAGE_SELF`` of each dask worker, ``RUSAGE_CHILDREN`` of the pool) and of this process, the
cores the workers got (their CPU time over the wall time), the load average before and after
(other jobs share the cores), and whether every run gave the same results (the catalogue's
coefficients to 1e-10, the Monte Carlo's outcomes bit for bit).  Options:
``--only catalogue|monte_carlo``, ``--links N``, ``--plants N``, ``--json FILE`` (default
``benchmarks/scale_out.json``, written atomically).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import os
import platform
import resource
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from importlib import metadata
from pathlib import Path
from typing import Any

_HERE = Path(__file__).resolve().parent

import numpy as np  # noqa: E402

import tripend_pin  # noqa: E402
from tripend_pin import CartPendulum, robustness  # noqa: E402
from tripend_pin._io import atomic_write_text, to_jsonable  # noqa: E402
from tripend_pin.design import periodic_orbit  # noqa: E402
from tripend_pin.transitions_catalog import catalog  # noqa: E402

_spec = importlib.util.spec_from_file_location("_benchmark_transitions", _HERE / "transitions.py")
assert _spec is not None and _spec.loader is not None
_transitions = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_transitions)
robot_of = _transitions.robot_of

RUNS = ("dask, 1 worker", "dask, 2 workers", "ProcessPoolExecutor(2)")


def _cpu_seconds() -> float:
    """User + system CPU time of the calling process [s] (run on each dask worker)."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _children_cpu_seconds() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _import_package() -> str:
    """What a worker needs before its first task (timed as start-up, not as work); where the package is."""
    for name in ("tripend_pin.robustness", "tripend_pin.transitions_catalog"):
        importlib.import_module(name)
    return str(Path(importlib.import_module("tripend_pin").__file__ or "").parent)


def _catalogue(links: int) -> Callable[[Executor], Any]:
    robot = robot_of(links)

    def run(executor: Executor) -> Any:
        with tempfile.TemporaryDirectory() as cache:  # cold: an empty cache folder
            return catalog(robot, executor, progress=False, cache=cache)

    return run


def _monte_carlo(plants: int) -> Callable[[Executor], Any]:
    settings = robustness.StudySettings(controller="tvlqr", sigmas=(0.0, 0.02), plants=plants, seed=0,
                                        impulse_limit=False)

    def run(executor: Executor) -> Any:
        return robustness.run(settings=settings, executor=executor, progress=False)

    return run


def _timed(study: Callable[[Executor], Any], executor: Executor, cpu: Callable[[], float]) -> dict[str, Any]:
    load0, c0, s0 = os.getloadavg(), cpu(), _cpu_seconds()
    t0 = time.perf_counter()
    out = study(executor)
    wall = time.perf_counter() - t0
    return {"wall": wall, "cpu_workers": cpu() - c0, "cpu_client": _cpu_seconds() - s0,
            "load_start": load0, "load_end": os.getloadavg(), "result": out}


def _on_dask(study: Callable[[Executor], Any], workers: int) -> dict[str, Any]:
    from dask.distributed import Client, LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            where = set(client.run(_import_package).values())
            start = time.perf_counter() - t0
            if where != {str(Path(tripend_pin.__file__).parent)}:
                raise RuntimeError(f"the workers import another tripend_pin: {where}")

            def cpu() -> float:
                return float(sum(client.run(_cpu_seconds).values()))

            out = _timed(study, client.get_executor(), cpu)
    return {**out, "start_up": start}


def _on_pool(study: Callable[[Executor], Any], workers: int) -> dict[str, Any]:
    c0 = _children_cpu_seconds()
    with ProcessPoolExecutor(workers) as pool:
        out = _timed(study, pool, lambda: 0.0)
    return {**out, "cpu_workers": _children_cpu_seconds() - c0, "start_up": 0.0}  # children reaped at shutdown


def _agreement(kind: str, results: dict[str, Any]) -> tuple[bool, str]:
    """Whether every run gave what the first gave (the catalogue's coefficients to round-off), and how closely."""
    (first_name, first), *others = results.items()
    if kind == "catalogue":
        def verdicts(t: Any) -> list[tuple[Any, ...]]:
            return [(r.name, r.success, r.feasible, r.closed_loop_error < 1e-3) for r in t.rows]

        same = all(verdicts(t) == verdicts(first) and t.maneuvers.keys() == first.maneuvers.keys() for _, t in others)
        gaps = {name: max(float(np.max(np.abs(m.p - first.maneuvers[k].p))) for k, m in t.maneuvers.items())
                for name, t in others} if same else {}
        ok = same and all(g <= 1e-10 for g in gaps.values())
        return ok, (f"{len(first.maneuvers)} designs, the same transitions and verdicts: {same}; "
                    f"largest |p - p({first_name})|: " + ", ".join(f"{name} {g:.1e}" for name, g in gaps.items()))

    def outcomes(study: Any) -> str:  # repr: exact floats, and NaN equal to NaN
        return repr([(o.sigma, o.index, o.success, o.reason, o.t_end, o.angle_error, o.cart_error, o.turns,
                      o.peak_force, o.parameters) for o in study.outcomes])

    ok = all(outcomes(study) == outcomes(first) for _, study in others)
    wins = sum(o.success for o in first.outcomes)
    return ok, f"{len(first.outcomes)} plants ({wins} stabilised), outcomes identical bit for bit in every run: {ok}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("catalogue", "monte_carlo"), action="append")
    ap.add_argument("--links", type=int, default=3)
    ap.add_argument("--plants", type=int, default=60, help="plants per spread (two spreads)")
    ap.add_argument("--json", type=Path, default=Path(__file__).resolve().parent / "scale_out.json")
    args = ap.parse_args()
    versions = {name: metadata.version(name) for name in ("dask", "distributed")}
    studies = {"catalogue": (f"transition catalogue, {args.links}-link chain, cold cache", _catalogue(args.links)),
               "monte_carlo": (f"robustness Monte Carlo, TV-LQR orbit, {2 * args.plants} plants",
                               _monte_carlo(args.plants))}
    print(f"Python {platform.python_version()}, dask {versions['dask']}, distributed {versions['distributed']}, "
          f"{os.cpu_count()} cores; load average (1, 5, 15 min) at the start "
          f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    report: dict[str, Any] = {"python": platform.python_version(), **versions, "tripend_pin": tripend_pin.__version__,
                              "cores": os.cpu_count(), "studies": {}}
    print(f"tripend_pin {tripend_pin.__version__} from {Path(tripend_pin.__file__).parent}")
    periodic_orbit(CartPendulum.default())  # compiles the native engine into its disk cache if not there yet
    for kind in args.only or list(studies):
        title, study = studies[kind]
        print(f"\n{title}")
        runs = {RUNS[0]: _on_dask(study, 1), RUNS[1]: _on_dask(study, 2), RUNS[2]: _on_pool(study, 2)}
        ok, detail = _agreement(kind, {name: r["result"] for name, r in runs.items()})
        base = runs[RUNS[0]]["wall"]
        print(f"{'run':24} {'start-up [s]':>12} {'wall [s]':>9} {'speed-up':>9} {'CPU workers [s]':>16} "
              f"{'cores got':>10} {'CPU client [s]':>15}  load average before -> after")
        for name, r in runs.items():
            r["speed_up"], r["cores_got"] = base / r["wall"], r["cpu_workers"] / r["wall"]
            print(f"{name:24} {r['start_up']:12.1f} {r['wall']:9.1f} {r['speed_up']:8.2f}x {r['cpu_workers']:16.1f} "
                  f"{r['cores_got']:10.2f} {r['cpu_client']:15.1f}  {r['load_start'][0]:.2f} -> {r['load_end'][0]:.2f}")
        print(f"same results: {ok} ({detail})")
        report["studies"][kind] = {"title": title, "same_results": ok, "detail": detail,
                                   "runs": {name: {k: v for k, v in r.items() if k != "result"}
                                            for name, r in runs.items()}}
    atomic_write_text(args.json, json.dumps(to_jsonable(report), indent=1))
    print(f"\nwrote {args.json}")


if __name__ == "__main__":
    main()
