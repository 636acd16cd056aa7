"""Monte-Carlo robustness study (tripend_pin.robustness): small studies, checked against direct simulations."""

from __future__ import annotations

import dataclasses
import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from tripend_pin import ArgumentError, CartPendulum, ParameterError, Parameters, robustness
from tripend_pin.control import tvlqr
from tripend_pin.control.ceic import CEIC
from tripend_pin.design.catalog import periodic_orbit
from tripend_pin.robustness import StudySettings
from tripend_pin.simulate import simulate

SMALL = StudySettings(controller="tvlqr", sigmas=(0.0, 0.01), plants=3, seed=11, impulse_limit=False)


@pytest.fixture(scope="module")
def nominal():
    robot = CartPendulum.default()
    orbit = periodic_orbit(robot)
    return robot, orbit, tvlqr(robot, orbit)


@pytest.fixture(scope="module")
def pool_study(tmp_path_factory):
    """Three plants at sigma = 0.01 through the default process pool (saved, for the reproduction tests)."""
    out = tmp_path_factory.mktemp("study")
    return robustness.run(settings=SMALL, max_workers=2, progress=False, out=out)


def _key(outcomes):
    return [(o.sigma, o.index, o.success, o.reason, o.t_end, o.angle_error, o.cart_error, o.turns, o.peak_force,
             o.impulse, o.parameters) for o in outcomes]


def test_perturbed_parameters_follow_the_formula():
    p = Parameters.preset("adjusted")
    rng = np.random.default_rng(5)
    z = {k: tuple(rng.standard_normal(3 if k not in ("m0", "d0") else 1)) for k in robustness.PERTURBED}
    out = robustness.perturbed_parameters(p, z, 0.02)
    np.testing.assert_allclose(out["m"], np.array(p.m) * (1 + 0.02 * np.array(z["m"])), rtol=1e-15)
    assert out["m0"] == pytest.approx(p.m0 * (1 + 0.02 * z["m0"][0]), rel=1e-15)
    assert robustness.perturbed_parameters(p, z, 0.0) == {k: getattr(p, k) for k in robustness.PERTURBED}
    # the centre of mass is capped at the (perturbed) link length, so every plant is valid
    big = dict(z, a=(3.0, 3.0, 3.0), l=(-3.0, -3.0, -3.0))
    wild = robustness.perturbed_parameters(p, big, 0.3)
    assert all(a <= l for a, l in zip(wild["a"], wild["l"]))
    assert p.replace(**wild).n_links == 3


def test_sigma_zero_is_the_nominal_closed_loop(pool_study, nominal):
    robot, orbit, ctl = nominal
    zero = [o for o in pool_study.outcomes if o.sigma == 0.0]
    assert len(zero) == 3 and all(o.success and o.reason == "ok" and o.turns == 5 for o in zero)
    assert pool_study.summary()[0].rate == 1.0
    # independent reference: the same run done directly with simulate()
    res = simulate(robot, ctl, orbit.state(0.0), 5 * orbit.duration)
    last = res.t >= 4 * orbit.duration - 1e-9
    direct = np.max(np.abs(res.error[last, 1:4]))
    for o in zero:
        assert o.angle_error == pytest.approx(direct, rel=1e-9)
        assert o.peak_force == pytest.approx(np.max(np.abs(res.force)), rel=1e-9)
    assert direct < 1e-3


def test_perturbed_plant_matches_a_direct_simulation(pool_study, nominal):
    robot, orbit, ctl = nominal
    o = next(o for o in pool_study.outcomes if o.sigma == 0.01 and o.index == 1)
    plant = robot.with_parameters(**o.parameters)
    assert not plant.parameters.allclose(robot.parameters)
    res = simulate(plant, ctl, orbit.state(0.0), 5 * orbit.duration)
    assert o.success == (res.success and o.angle_error < 0.2)
    assert o.t_end == pytest.approx(res.t[-1])
    window = res.t >= res.t[-1] - orbit.duration - 1e-9
    assert o.angle_error == pytest.approx(np.max(np.abs(res.error[window, 1:4])), rel=1e-9)


@pytest.mark.long
def test_same_seed_same_results_on_any_executor(pool_study, tmp_path):
    """Thread pool, rerun from the saved JSON, and a dask.distributed local cluster all agree exactly."""
    distributed = pytest.importorskip("distributed")
    with ThreadPoolExecutor(max_workers=2) as threads:
        again = robustness.rerun(pool_study.files["json"], executor=threads, progress=False)
    assert _key(again.outcomes) == _key(pool_study.outcomes)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            on_dask = robustness.run(settings=SMALL, executor=client.get_executor(), progress=False)
    assert _key(on_dask.outcomes) == _key(pool_study.outcomes)
    # another seed draws other plants
    with ThreadPoolExecutor(1) as pool:
        other = robustness.run(settings=SMALL.replace(sigmas=(0.01,), plants=1, seed=12), executor=pool, progress=False)
    assert other.outcomes[0].parameters != pool_study.outcomes[3].parameters


def test_plant_draws_do_not_depend_on_the_study_size(pool_study):
    """Plant k's parameters are child k of the seed, whatever the number of plants or sigmas."""
    with ThreadPoolExecutor(1) as pool:
        small = robustness.run(settings=SMALL.replace(sigmas=(0.01,), plants=2), executor=pool, progress=False)
    big = [o for o in pool_study.outcomes if o.sigma == 0.01][:2]
    assert _key(small.outcomes) == _key(big)


def test_saved_files(pool_study):
    files = pool_study.files
    with open(files["png"], "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    back = robustness.load(files["json"])
    assert _key(back.outcomes) == _key(pool_study.outcomes) and back.settings == pool_study.settings and back.seed == 11
    table = open(files["md"]).read()
    assert "| 0 % | 3 | 3 | 100 % |" in table
    k = sum(o.success for o in pool_study.outcomes if o.sigma == 0.01)
    assert f"| 1 % | 3 | {k} | {100 * k / 3:.0f} % |" in table


def test_wilson_interval_matches_closed_form():
    from tripend_pin.robustness_results import wilson_interval

    lo, hi = wilson_interval(50, 50)
    z = 1.959964
    assert hi == pytest.approx(1.0, abs=1e-12) and lo == pytest.approx(50 / (50 + z * z), rel=1e-9)  # p = 1
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(1 - hi, abs=1e-12) and lo == pytest.approx(0.2366, abs=1e-4)


@pytest.mark.long
def test_impulse_limit_brackets_survival(nominal):
    robot, orbit, ctl = nominal
    with ThreadPoolExecutor(2) as pool:
        settings = StudySettings(controller="tvlqr", sigmas=(0.0,), plants=1, seed=0, impulse_limit=True,
                                 impulse_start=0.004, bisection_steps=2)
        study = robustness.run(settings=settings, executor=pool, progress=False)
    lim = study.impulse_limit
    assert lim.time == pytest.approx(2.5 * orbit.duration) and lim.axis == 3
    # two bisection steps shrink the bracket to a quarter of the first one (start, or the last doubling)
    assert 0.0 <= lim.positive < lim.positive_failed
    assert lim.positive_failed - lim.positive <= 0.25 * max(0.004, lim.positive_failed) + 1e-12
    # check the bracket of the positive sign with direct simulations
    x0, T = orbit.state(0.0), 5 * orbit.duration

    def survives(p):
        res = simulate(robot, ctl, x0, T, impulses=[(lim.time, [0.0, 0.0, 0.0, p])])
        last = res.t >= res.t[-1] - orbit.duration - 1e-9
        return res.success and np.max(np.abs(res.error[last, 1:4])) < 0.2

    assert not survives(lim.positive_failed)
    assert lim.positive == 0.0 or survives(lim.positive)
    assert lim.limit == min(lim.positive, lim.negative)


def test_ceic_study_matches_direct_simulation():
    robot = CartPendulum.default()
    with ThreadPoolExecutor(1) as pool:
        settings = StudySettings(controller="ceic", sigmas=(0.0,), plants=1, seed=3, horizon=3.0, cart_tolerance=0.3,
                                 impulse_limit=False)
        study = robustness.run(settings=settings, executor=pool, progress=False)
    (o,) = study.outcomes
    res = simulate(robot, CEIC(robot), robot.upright_state(), 3.0)
    assert o.success and o.reason == "ok"
    assert o.angle_error == pytest.approx(np.max(np.abs(res.x[:, 1:4])), rel=1e-9)
    half = res.t >= 1.5 - 1e-9
    xd = 0.5 * np.sin(0.5 * res.t[half])
    assert o.cart_error == pytest.approx(np.max(np.abs(res.x[half, 0] - xd)), rel=1e-9)


def test_settings_are_checked_and_resolved():
    """StudySettings: the defaults, the robot-dependent ones filled in, keyword changes and their checks."""
    robot = CartPendulum.default()
    s = StudySettings().resolved(robot)
    assert (s.impulse_axis, s.angle_tolerance, s.cart_tolerance) == (3, 0.2, 0.25)
    assert s.impulse_window == pytest.approx((1.096, 4 * 1.096))
    assert StudySettings(controller="ceic").resolved(robot).impulse_window == pytest.approx((2.0, 10.0))
    stored = json.loads(json.dumps(dataclasses.asdict(SMALL.resolved(robot))))  # lists, as in the results file
    assert StudySettings(**stored) == SMALL.resolved(robot)  # what rerun does
    assert SMALL.replace(plants=4).plants == 4 and SMALL.plants == 3
    with pytest.raises(ParameterError, match="plants must be an integer >= 1"):
        SMALL.replace(plants=0)
    with pytest.raises(ArgumentError, match=r"unknown study setting\(s\) \['plant'\]"):
        robustness.run(plant=3)
    with pytest.raises(ArgumentError, match="settings must be a StudySettings, got dict"):
        robustness.run(settings={"plants": 3})
