"""The rig pipeline (issue 15, item 4): excite, identify, redesign, stabilise with the EKF in the loop.

The plants are drawn here (seeded), not taken from the package: the adjusted triple pendulum
with ``a, m, J, d`` of every link changed by 5-8 %.  The excitation is the shortest one the
excitation design allows (12 s) to keep the file fast; the benchmark (benchmarks/rig.py) uses 20 s.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from tripend_pin import CartPendulum, Parameters
from tripend_pin.cli import main
from tripend_pin.errors import ArgumentError, DesignError, IdentificationError, ParameterError
from tripend_pin.identification import IdentificationSettings, excitation
from tripend_pin.rig import RigSettings, commission, identify_plant, nominal_loop, record_on, redesign
from tripend_pin.rig_study import acceleration_error, study_plants

SETTINGS = RigSettings(duration=12.0, identification=IdentificationSettings(), auto="failed", periods=3)


def _plant(seed: int, spread: float) -> Parameters:
    p = Parameters.preset("adjusted")
    rng = np.random.default_rng(seed)

    def f(v):
        return tuple(np.asarray(v) * (1 + spread * rng.choice([-1.0, 1.0], len(v)) * rng.uniform(0.8, 1.2, len(v))))

    return p.replace(a=f(p.a), m=f(p.m), J=f(p.J), d=f(p.d), name=f"test plant {seed}")


def _link_accel_error(model: CartPendulum, plant: CartPendulum) -> float:
    """Median relative error of the link accelerations near upright (the plant's own dynamics as reference)."""
    rng = np.random.default_rng(3)
    errs = []
    for _ in range(100):
        eta, eta_dot, u = rng.normal(0, 0.2, 3), rng.normal(0, 1.0, 3), rng.normal(0, 3)
        a_true = plant.internal_dynamics(eta, eta_dot, u)
        errs.append(np.linalg.norm(model.internal_dynamics(eta, eta_dot, u) - a_true) / np.linalg.norm(a_true))
    return float(np.median(errs))


@pytest.fixture(scope="module")
def robot():
    return CartPendulum.default()


@pytest.fixture(scope="module")
def exc(robot):
    return excitation(robot, SETTINGS.duration)


@pytest.mark.long
def test_pipeline_keeps_the_orbit_where_the_nominal_controller_fails(robot, exc):
    plant = CartPendulum.from_parameters(_plant(21, 0.06))
    res = commission(plant, robot, SETTINGS, exc=exc)
    nominal = nominal_loop(plant, robot, SETTINGS)
    assert not nominal.success and nominal.verdict.reason == "track_end"
    assert res.success, res.loop.verdict
    assert res.loop.verdict.turns == SETTINGS.periods
    assert res.end_error < 0.05  # measured 0.02-0.03 rad
    # the identified model predicts the plant's link accelerations far better than the nominal one
    e_ident, e_nom = _link_accel_error(res.model, plant), _link_accel_error(robot, plant)
    assert e_ident < 0.25 * e_nom, (e_ident, e_nom)
    # the masses are the nominal robot's (not weighed), the lengths kept
    assert res.parameters.m == robot.parameters.m and res.parameters.l == robot.parameters.l
    s = res.summary()
    assert s["success"] and s["turns"] == 3 and s["design"] in ("report", "report-infeasible")


def test_study_plants_are_the_robustness_draws(robot):
    a = study_plants(robot, 0.05, 3, seed=0)
    b = study_plants(robot, 0.02, 3, seed=0)
    p = robot.parameters
    for fa, fb in zip(a, b):
        za = (np.asarray(fa["J"]) / p.J - 1) / 0.05
        zb = (np.asarray(fb["J"]) / p.J - 1) / 0.02
        np.testing.assert_allclose(za, zb, atol=1e-12)  # common random numbers across spreads
        assert fa["l"] == p.l and fa["m0"] == p.m0  # only a, m, J, d are perturbed
    assert a[0] != a[1]


@pytest.mark.long
def test_redesign_stretches_an_orbit_beyond_u_max(robot):
    """Study plant 1 at 5 %: the report's orbit needs |u| = 101 > 80; 2.5 % longer, it is within every limit."""
    plant = robot.with_parameters(**study_plants(robot, 0.05, 2)[1])
    orbit, design = redesign(plant, RigSettings())
    assert design == "stretched x1.025" and orbit.feasibility().ok
    assert orbit.duration == pytest.approx(1.025 * 1.096)
    err = orbit.verify().boundary_error  # a true periodic orbit of the model (forward integration, rtol 1e-12)
    assert err <= 1e-6, err
    with pytest.raises(DesignError, match="beyond a limit"):
        redesign(plant, RigSettings(auto="off"))
    assert redesign(plant, RigSettings(auto="failed"))[1] == "report-infeasible"


def test_identify_plant_moves_guessed_masses_to_a_consistent_set(robot, exc):
    """Nominal masses with a top link 5x too heavy: no anchor factor helps, the nearest consistent masses do."""
    plant = CartPendulum.from_parameters(_plant(22, 0.05))
    record = record_on(plant, exc, SETTINGS)
    wrong = robot.with_parameters(m=(robot.parameters.m[0], robot.parameters.m[1], 5 * robot.parameters.m[2]))
    settings = dataclasses.replace(SETTINGS, anchor_factors=(1.0, 0.9, 1.1))
    ide, anchor = identify_plant(wrong, record, settings)
    p = ide.parameters
    assert p.m != wrong.parameters.m and anchor == p.a[-1]
    assert _link_accel_error(CartPendulum.from_parameters(p), plant) < 0.005
    weighed = dataclasses.replace(settings, identification=IdentificationSettings(masses=wrong.parameters.m))
    with pytest.raises(IdentificationError, match="physically impossible"):  # weighed masses are not moved
        identify_plant(wrong, record, weighed)


def test_acceleration_error(robot):
    plant = robot.with_parameters(**study_plants(robot, 0.05, 1)[0])
    assert acceleration_error(plant, plant) == 0.0
    e_up, e_hang = acceleration_error(robot, plant), acceleration_error(robot, plant, "hanging")
    assert 0.005 < e_up < 0.2 and 0.005 < e_hang < 0.2
    with pytest.raises(ArgumentError, match="near must be"):
        acceleration_error(robot, plant, "sideways")


@pytest.mark.parametrize("kw, err, msg", [
    ({"auto": "sometimes"}, ArgumentError, "auto must be"),
    ({"stretch": (1.05, -1.0)}, ParameterError, "stretch must be > 0"),
    ({"ekf_accel_std": (0.05,)}, ParameterError, "ekf_accel_std must be two numbers"),
    ({"input_weight": 0.0}, ParameterError, "input_weight must be > 0"),
    ({"periods": 1}, ParameterError, "periods"),
    ({"anchor_factors": (0.9, 1.0)}, ParameterError, "anchor_factors must start with 1.0"),
    ({"sensors": "rig"}, ArgumentError, "sensors must be a Sensors"),
    ({"duration": -1.0}, ParameterError, "duration must be > 0"),
])
def test_bad_settings(kw, err, msg):
    with pytest.raises(err, match=msg):
        RigSettings(**kw)


def test_bad_calls(robot, exc):
    with pytest.raises(ArgumentError, match="settings must be a RigSettings"):
        commission(robot, robot, {}, exc=exc)
    two = CartPendulum.from_parameters(Parameters(l=(0.3, 0.3), a=(0.15, 0.15), m=(0.5, 0.5), J=(0.01, 0.01),
                                                  d=(0.0, 0.0)))
    with pytest.raises(ArgumentError, match="plant has 2 links, the robot 3"):
        commission(two, robot, SETTINGS, exc=exc)
    with pytest.raises(ParameterError, match="sigma must be in"):
        study_plants(robot, 0.5, 1)


def test_cli_writes_nothing_on_failure(tmp_path, capsys):
    out = tmp_path / "out"
    bad = tmp_path / "plant.json"
    p = Parameters.preset("adjusted")
    bad.write_text(json.dumps(p.replace(d=(0.0, 0.0, 0.0)).to_dict()))
    # an excitation too short for its ramps: refused before anything runs
    assert main(["commission", "--plant-params", str(bad), "--duration", "5", "--out", str(out)]) == 2
    assert not out.exists()
    # a zero anchor (no scale): refused before the excitation runs
    assert main(["commission", "--plant-params", str(bad), "--duration", "12", "--anchor-com", "0",
                 "--out", str(out)]) == 2
    assert not out.exists()
    err = capsys.readouterr().err
    assert "duration must be >=" in err and "fixes no scale" in err
    assert main(["commission", "--plant-seed", "1", "--plant-params", str(bad), "--out", str(out)]) == 2
    assert not out.exists()



def test_identify_plant_with_coulomb_friction_recovers_it(robot, exc):
    """A plant with Coulomb joint friction, excited through the cart: the Coulomb model identifies it."""
    true = _plant(23, 0.05).replace(c=(0.01, 0.005, 0.002))
    plant = CartPendulum.from_parameters(true)
    record = record_on(plant, exc, SETTINGS)
    ids = IdentificationSettings(masses=true.m, anchor_com=true.a[-1], friction="coulomb")
    ide, _ = identify_plant(robot, record, dataclasses.replace(SETTINGS, identification=ids))
    c, iv = np.array(ide.parameters.c), ide.intervals["c"]
    assert np.all(np.abs(c - true.c) <= iv), (c, true.c, iv)  # measured 0.0115, 0.0060, 0.0023 (+-0.002, 0.002, 3e-4)
    err = _link_accel_error(CartPendulum.from_parameters(ide.parameters), plant)
    viscous = dataclasses.replace(ids, friction="viscous")
    ide_v, _ = identify_plant(robot, record, dataclasses.replace(SETTINGS, identification=viscous))
    assert err < 0.5 * _link_accel_error(CartPendulum.from_parameters(ide_v.parameters), plant)  # 0.0011, 0.0057
