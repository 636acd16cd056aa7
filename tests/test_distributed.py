"""Work that travels to other processes: the disk cache under concurrent writers, dask worker processes.

* several processes write the same cache entries at once, one is killed (SIGKILL) in the middle
  of its writes: every entry left reads back whole (its summary parses, its design loads and is
  the design that was written), and the readers ignore the killed writer's temporary files;
* the transition catalogue and the Monte-Carlo study on a ``dask.distributed`` cluster with
  worker *processes* (robots and designs pickled across processes) give what a local pool gives;
* the automatic design (``"auto"`` arguments, :class:`~tripend_pin.design.AutoOptions`) on such a
  cluster gives what a local pool gives; the workers' entries in a shared cache folder make a
  second run a lookup, and without a ``cache`` folder each worker writes to its own default folder.
"""

import multiprocessing as mp
import os
import signal
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import tripend_pin
from tripend_pin import trajio
from tripend_pin.design.search.cache import read_design, read_entry, write_entry

ROOT = Path(__file__).resolve().parent.parent
KEYS = [f"entry{i:02d}" for i in range(12)]


def _writer(folder: str, rounds: int, started) -> None:
    m = trajio.load(ROOT / "trajectories" / "swing_up.npz")
    started.set()
    for r in range(rounds):
        for k in KEYS:
            write_entry(Path(folder), k, {"duration": m.duration, "round": r, "p": m.p.tolist()}, m)


def test_concurrent_writers_and_a_killed_one_leave_whole_entries(tmp_path):
    ctx = mp.get_context("spawn")
    events = [ctx.Event() for _ in range(3)]
    procs = [ctx.Process(target=_writer, args=(str(tmp_path), 200 if i == 0 else 3, events[i])) for i in range(3)]
    for p in procs:
        p.start()
    assert all(e.wait(120) for e in events)
    deadline = time.time() + 60
    while len(list(tmp_path.glob("*.json"))) < len(KEYS) // 2 and time.time() < deadline:
        time.sleep(0.05)
    os.kill(procs[0].pid, signal.SIGKILL)  # the long writer dies in the middle of a round
    for p in procs:
        p.join(120)
    assert procs[0].exitcode == -signal.SIGKILL and procs[1].exitcode == 0 and procs[2].exitcode == 0
    m = trajio.load(ROOT / "trajectories" / "swing_up.npz")
    for k in KEYS:
        entry = read_entry(tmp_path, k)
        assert entry is not None and entry["has_design"] and entry["p"] == m.p.tolist()
        design = read_design(tmp_path, k, m.robot)
        assert design is not None and np.array_equal(design.p, m.p)
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert all(name.endswith(".tmp") for name in leftovers)  # a killed writer's temporary files only
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == \
        sorted([f"{k}.json" for k in KEYS] + [f"{k}.npz" for k in KEYS])


@pytest.mark.long
def test_transitions_and_monte_carlo_on_dask_worker_processes(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    from tripend_pin import CartPendulum, Parameters, robustness
    from tripend_pin.transitions_catalog import catalog

    single = CartPendulum.from_parameters(Parameters(l=(0.3,), a=(0.15,), m=(0.5,), J=(0.004,), d=(0.001,)))
    settings = robustness.StudySettings(sigmas=(0.0, 0.02), plants=2, seed=3, horizon=2.0)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            pids = set(client.run(os.getpid).values())
            remote = catalog(single, client.get_executor(), progress=False, cache=False)
            study = robustness.run(settings=settings, executor=client.get_executor(), progress=False)
    assert len(pids) == 2 and os.getpid() not in pids
    with ProcessPoolExecutor(2) as pool:
        local = catalog(single, pool, progress=False, cache=False)
        again = robustness.run(settings=settings, executor=pool, progress=False)
    assert sorted(remote.maneuvers) == sorted(local.maneuvers) and len(remote.maneuvers) == 2
    for name, m in remote.maneuvers.items():
        np.testing.assert_allclose(m.p, local.maneuvers[name].p, rtol=0, atol=1e-12)
    assert [o.success for o in study.outcomes] == [o.success for o in again.outcomes]
    assert [o.parameters for o in study.outcomes] == [o.parameters for o in again.outcomes]


def _chain(links: int):
    """The chain of the first ``links`` links of the bundled robot."""
    from tripend_pin import CartPendulum, Parameters

    p = Parameters.preset("adjusted")
    return CartPendulum.from_parameters(p.replace(**{f: getattr(p, f)[:links] for f in ("l", "a", "m", "J", "d")}))


@pytest.mark.long
def test_automatic_design_on_dask_worker_processes(tmp_path, monkeypatch):
    distributed = pytest.importorskip("dask.distributed")
    from tripend_pin.design import AUTO, AutoOptions, periodic_orbit, swing_up

    single, double = _chain(1), _chain(2)
    shared = tmp_path / "shared"
    monkeypatch.setenv("TRIPEND_CACHE", str(tmp_path / "client"))  # the default folder of the client (and workers)

    def designs(executor, cache):
        opts = AutoOptions(executor=executor, cache=cache, progress=False)
        return {"swing_up": swing_up(double, AUTO, AUTO, auto=opts),
                "periodic": periodic_orbit(double, AUTO, auto=opts)}

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            pids = set(client.run(os.getpid).values())
            versions = client.get_versions(check=True, packages=["tripend-pin", "pin"])
            remote = designs(client.get_executor(), shared)
            for i, address in enumerate(sorted(client.scheduler_info()["workers"])):  # a default folder per worker
                client.run(lambda key, value: os.environ.__setitem__(key, value), "TRIPEND_CACHE",
                           str(tmp_path / f"worker{i}"), workers=[address])
            own = periodic_orbit(single, AUTO, auto=AutoOptions(executor=client.get_executor(), progress=False))
    assert len(pids) == 2 and os.getpid() not in pids
    here = versions["client"]["packages"]
    assert here["tripend-pin"] == tripend_pin.__version__ and here["pin"] is not None
    assert all(w["packages"] == here for w in versions["workers"].values())  # the check docs/distributed.md suggests
    with ProcessPoolExecutor(2) as pool:
        local = designs(pool, False)
        own_local = periodic_orbit(single, AUTO, auto=AutoOptions(executor=pool, cache=False, progress=False))
    for kind, m in remote.items():
        assert m.duration == local[kind].duration
        np.testing.assert_array_equal(m.state(0.0), local[kind].state(0.0))  # same directions, same start
        np.testing.assert_allclose(m.p, local[kind].p, rtol=0, atol=1e-12)
    assert remote["swing_up"].verify().boundary_error <= 1e-6
    # the workers' entries are the cache: a second run submits nothing (a closed pool refuses work)
    closed = ThreadPoolExecutor(1)
    closed.shutdown()
    again = designs(closed, shared)
    for kind, m in again.items():
        assert m.duration == remote[kind].duration and np.array_equal(m.p, remote[kind].p)
    # cache=None: each worker resolves its own default folder; the client's stays empty
    assert own.duration == own_local.duration
    np.testing.assert_allclose(own.p, own_local.p, rtol=0, atol=1e-12)
    written = [f for i in range(2) for f in (tmp_path / f"worker{i}").glob("*.json")]
    assert written and not (tmp_path / "client").exists()
