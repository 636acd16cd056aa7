"""Automatic design: "auto" arguments, feasibility-first ranking, disk cache, executors, bad demands.

Independent references: every returned design is checked by forward integration of its
input on the full model (:meth:`Maneuver.verify`, boundary error <= 1e-6) and by its
feasibility on the dense grid against the robot's limits; the ranking is checked against
the whole grid; the cache by counting designs (an executor that refuses work).
"""

from __future__ import annotations

import json
from concurrent.futures import Executor, ThreadPoolExecutor

import numpy as np
import pytest

from tripend_pin import ArgumentError, CartPendulum, DesignError, Parameters
from tripend_pin.design import OptimalOptions, optimize, periodic_orbit, swing_up
from tripend_pin.design.auto import AUTO, AutoOptions, direction_grid, duration_grid, find, time_scale
from tripend_pin.design.search import search
from tripend_pin.design.search.auto import rescue_objectives


def perturbed(seed: int, spread: float = 0.05) -> CartPendulum:
    """The bundled set with a, m, J, d drawn within +-spread (seeded): a robot not in the package."""
    rng = np.random.default_rng(seed)
    p = Parameters.preset("adjusted")
    ch = {f: tuple(float(v) * (1 + rng.uniform(-spread, spread)) for v in getattr(p, f)) for f in ("a", "m", "J", "d")}
    return CartPendulum.from_parameters(p.replace(**ch))


class Refuse(Executor):
    """An executor that fails the test if any design is submitted (everything must come from the cache)."""

    def submit(self, fn, /, *args, **kwargs):
        raise AssertionError("a design was submitted although every grid point is cached")


@pytest.fixture(scope="module")
def pool():
    with ThreadPoolExecutor(max_workers=2) as ex:
        yield ex


def test_grids_scale_with_the_robot(robot):
    assert time_scale(robot) == pytest.approx(1.0, abs=1e-12)
    assert 2.1 in duration_grid(robot, "swing_up")  # the report's duration is on the bundled robot's grid
    short = CartPendulum.from_parameters(Parameters(l=(0.3,), a=(0.15,), m=(0.5,), J=(0.004,), d=(0.001,)))
    assert time_scale(short) == pytest.approx(np.sqrt(0.3 / 1.218), rel=1e-12)
    assert direction_grid(3) == [(-1.0, -1.0, -1.0), (-1.0, -1.0, 1.0), (-1.0, 1.0, -1.0), (-1.0, 1.0, 1.0)]


@pytest.mark.long
def test_auto_swing_up_is_the_best_feasible_of_its_grid(pool, tmp_path):
    r = perturbed(1)
    opts = AutoOptions(durations=(1.8, 2.1, 2.4), executor=pool, progress=False, cache=tmp_path)
    res = find(r, "swing_up", {"duration": AUTO, "directions": None, "guess": 0.01}, opts)
    m = res.maneuver
    assert m.verify().boundary_error <= 1e-6
    feas = m.feasibility()
    assert feas.ok
    ratio = feas.utilisation
    travel = max(abs(feas.cart_travel[0]), abs(feas.cart_travel[1]))  # by hand, independently
    assert ratio == pytest.approx(max(feas.peak_acceleration / 80.0, feas.peak_force / 400.0,
                                      feas.peak_cart_speed / 5.0, travel / 1.0), rel=1e-12)
    assert ratio == pytest.approx(res.candidate.utilisation, rel=1e-9) and ratio <= 1.0
    others = [c for c in res.outcome.results if c.feasible]
    assert all(ratio <= c.utilisation + 1e-12 for c in others)
    assert m.duration == res.candidate.duration
    # the catalogue function gives the same design through the same search (now cached)
    m2 = swing_up(r, AUTO, auto=AutoOptions(durations=(1.8, 2.1, 2.4), executor=Refuse(), progress=False,
                                            cache=tmp_path))
    np.testing.assert_allclose(m2.p, m.p, rtol=0, atol=1e-14)


def test_explicit_arguments_are_unchanged(robot):
    a = swing_up(robot, 2.1)
    b = swing_up(robot)
    np.testing.assert_array_equal(a.p, b.p)


@pytest.mark.long
def test_cache_second_run_is_a_lookup_and_corrupt_entries_are_rebuilt(pool, tmp_path, robot):
    r = robot
    grid = dict(durations=(1.0, 1.096), rate_factors=(1.0,), progress=False, cache=tmp_path)
    first = find(r, "periodic", {"duration": AUTO, "theta_dot0": AUTO, "guess": 0.01},
                 AutoOptions(executor=pool, **grid))
    assert not any(c.cached for c in first.outcome.results)
    second = find(r, "periodic", {"duration": AUTO, "theta_dot0": AUTO, "guess": 0.01},
                  AutoOptions(executor=Refuse(), **grid))
    assert all(c.cached for c in second.outcome.results)
    np.testing.assert_array_equal(second.maneuver.p, first.maneuver.p)
    # corrupt every entry: garbage JSON and a truncated design file
    for f in tmp_path.glob("*.json"):
        f.write_text("{not json")
    for f in tmp_path.glob("*.npz"):
        f.write_bytes(f.read_bytes()[:100])
    third = find(r, "periodic", {"duration": AUTO, "theta_dot0": AUTO, "guess": 0.01},
                 AutoOptions(executor=pool, **grid))
    assert not any(c.cached for c in third.outcome.results)
    np.testing.assert_allclose(third.maneuver.p, first.maneuver.p, rtol=0, atol=1e-12)
    assert all(json.loads(f.read_text())["cache_version"] for f in tmp_path.glob("*.json"))


@pytest.mark.long
def test_dask_local_cluster_runs_the_grid(tmp_path, pool):
    distributed = pytest.importorskip("dask.distributed")
    r = perturbed(3)
    kw = dict(directions=[(-1, -1, -1)], progress=False, verify=True)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            out = search(r, "swing_up", [2.1, 2.3], executor=client.get_executor(), cache=tmp_path / "dask", **kw)
    here = search(r, "swing_up", [2.1, 2.3], executor=pool, cache=False, **kw)
    assert [c.success for c in out.results] == [c.success for c in here.results]
    assert out.results[0].success and out.results[0].boundary_error <= 1e-6
    for a, b in zip(out.results, here.results, strict=True):
        np.testing.assert_allclose(a.p, b.p, rtol=0, atol=1e-12)


@pytest.mark.long
@pytest.mark.parametrize("change, limit", [({"x_max": 0.05}, "x_max"), ({"u_max": 1.0}, "u_max")])
def test_impossible_demand_names_the_binding_limit(pool, tmp_path, change, limit):
    r = CartPendulum.from_parameters(Parameters.preset("adjusted").replace(**change))
    with pytest.raises(DesignError, match=rf"no feasible design .* {limit} = .* binds") as err:
        swing_up(r, AUTO, auto=AutoOptions(durations=(2.1,), executor=pool, progress=False, cache=tmp_path))
    best = err.value.result
    assert best is not None and best.success and not best.feasible and best.binding == limit
    # the cache holds complete entries only: each summary reads back and points to a readable design
    for f in tmp_path.glob("*.json"):
        data = json.loads(f.read_text())
        assert data["has_design"] == (f.with_suffix(".npz")).is_file()


def test_bad_auto_arguments(robot):
    with pytest.raises(ArgumentError, match="only string accepted here is 'auto'"):
        swing_up(robot, "fast")
    with pytest.raises(ArgumentError, match="durations must not be empty"):
        AutoOptions(durations=())
    with pytest.raises(ArgumentError, match="executor must be a concurrent.futures.Executor"):
        AutoOptions(executor="pool")  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="only the top link turns"):
        periodic_orbit(robot, AUTO, theta_dot0=[1.0, 0.0, 1.89])


@pytest.mark.long
def test_swing_down_and_defuse_from_the_time_reversal(tmp_path):
    from tripend_pin.design.catalog import defuse, entry, swing_down
    from tripend_pin.design.continuation import reversed_mesh
    from tripend_pin.design.reversal import reversed_design

    # without friction the time reversal of a swing-up IS a swing-down: the design started there stays there
    p0 = Parameters.preset("adjusted")
    frictionless = CartPendulum.from_parameters(p0.replace(d=(0.0,) * 3))
    up = swing_up(frictionless, 2.1)
    t, y, p = reversed_mesh(up)
    np.testing.assert_allclose(y[:, 0], np.r_[up.state(up.duration)[1:4], -up.state(up.duration)[5:]], atol=1e-12)
    down = swing_down(frictionless, 2.1, initial=(t, y, p))
    np.testing.assert_allclose(down.p, p, rtol=0, atol=1e-8)
    np.testing.assert_allclose(down.states(np.array([0.7]))[0, 1:4], up.states(np.array([1.4]))[0, 1:4], atol=1e-8)
    # ... and the mirrored time reversal of an entry IS the defuse of the same orbit
    orbit = periodic_orbit(frictionless)
    ent = entry(frictionless, 1.5, orbit=orbit)
    t, y, p = reversed_mesh(ent, mirror=True)
    dfu = defuse(frictionless, 1.5, orbit=orbit, initial=(t, y, p))
    np.testing.assert_allclose(dfu.p, p, rtol=0, atol=1e-8)
    a, b = dfu.states(np.array([0.4]))[0], ent.states(np.array([1.1]))[0]
    np.testing.assert_allclose(a[[0, 1, 2, 3]], -(b[[0, 1, 2, 3]] - ent.offset), atol=1e-7)  # x_c and eta mirrored
    np.testing.assert_allclose(a[4:], b[4:], atol=1e-7)  # rates: reversed and mirrored, the same
    assert dfu.verify().boundary_error <= 1e-6
    # with the bundled robot's damping: the automatic swing-down lands on the report's design
    robot = CartPendulum.default()
    opts = AutoOptions(progress=False, cache=tmp_path)
    res = find(robot, "swing_up", {"duration": 2.1, "directions": None}, opts)
    rev = reversed_design(robot, res, opts)
    assert rev is not None and rev.candidate.kind == "swing_down" and rev.candidate.feasible
    np.testing.assert_allclose(rev.maneuver.p, swing_down(robot).p, rtol=0, atol=1e-9)
    assert rev.maneuver.verify().boundary_error <= 1e-6
    assert reversed_design(robot, res, AutoOptions(progress=False, cache=tmp_path, executor=Refuse())) is not None
    with pytest.raises(ArgumentError, match="AutoResult of one of"):
        reversed_design(robot, up, opts)


def test_the_rescue_tries_the_peak_of_what_binds_first():
    assert rescue_objectives("u_max") == ("peak", "effort")
    assert rescue_objectives("f_max") == ("effort",) and rescue_objectives(None) == ("effort",)


@pytest.mark.long
def test_a_rescue_beyond_u_max_is_the_least_peak_design(tmp_path):
    """u_max 5 % under the square orbit's peak: the rescue is the peak-optimal orbit, below the effort-optimal's."""
    square = periodic_orbit(CartPendulum.default())
    u_max = float(np.abs(square.u).max()) / 1.05
    robot = CartPendulum.from_parameters(Parameters.preset("adjusted").replace(u_max=u_max))
    opts = AutoOptions(durations=(1.096,), rate_factors=(1.0,), spare=False, progress=False, cache=tmp_path)
    m = periodic_orbit(robot, AUTO, auto=opts)
    assert m.feasibility().ok and m.verify().boundary_error <= 1e-6
    settings = OptimalOptions(spare=robot.n_links + 1, tol=1e-4)
    peak, effort = (float(np.abs(optimize(periodic_orbit(robot), o, settings).u).max()) for o in ("peak", "effort"))
    np.testing.assert_allclose(np.abs(m.u).max(), peak, rtol=1e-6)
    assert peak < 0.9 * effort < u_max
