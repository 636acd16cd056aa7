"""Identification (issue 15, part 3): excitation, regressor use, least squares, record files, CLI, bad input.

The plants are drawn here (seeded), not taken from the package: the adjusted triple
pendulum with ``a, m, J, d`` changed by 5-10 %, and a double pendulum of our own numbers.
Records are simulated with the ideal cart servo and, for the "rig" cases, quantised as a
rig would log them (4096-count joint encoders, 10 um cart encoder; replace by
``tripend_pin.sensors.Sensors`` once it is in).
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from tripend_pin import CartPendulum, Parameters
from tripend_pin.cli import main
from tripend_pin.errors import IdentificationError, TripendError
from tripend_pin.identification import (
    ExcitationSettings,
    IdentificationSettings,
    excitation,
    identification,
    identify,
    read_record,
    record_of,
    write_record,
)
from tripend_pin.simulate import simulate

ENCODER = 2 * np.pi / 4096
CART_ENCODER = 1e-5


def _perturbed(seed: int, spread: float = 0.07) -> Parameters:
    p = Parameters.preset("adjusted")
    rng = np.random.default_rng(seed)

    def f(v):
        return tuple(np.asarray(v) * (1 + spread * rng.choice([-1.0, 1.0], len(v)) * rng.uniform(0.7, 1.4, len(v))))

    return p.replace(a=f(p.a), m=f(p.m), J=f(p.J), d=f(p.d))


def _quantised(y: np.ndarray) -> np.ndarray:
    out = y.copy()
    out[:, 0] = np.round(out[:, 0] / CART_ENCODER) * CART_ENCODER
    out[:, 1:] = np.round(out[:, 1:] / ENCODER) * ENCODER
    return out


def _record(plant: CartPendulum, exc):
    res = simulate(plant, exc, plant.hanging_state(), exc.duration, input="acceleration", rate=1000.0)
    assert res.success, res.message
    return record_of(res, plant)


def _prediction_error(model: Parameters, plant: CartPendulum, base: float, seed: int = 5) -> float:
    """Median relative error of the link accelerations near ``theta = base`` (hanging -pi, upright 0)."""
    m = CartPendulum.from_parameters(model)
    rng = np.random.default_rng(seed)
    errs = []
    for _ in range(100):
        eta, eta_dot, u = base + rng.normal(0, 0.2, plant.n_links), rng.normal(0, 1.0, plant.n_links), rng.normal(0, 3)
        a_true = plant.internal_dynamics(eta, eta_dot, u)
        errs.append(np.linalg.norm(m.internal_dynamics(eta, eta_dot, u) - a_true) / np.linalg.norm(a_true))
    return float(np.median(errs))


@pytest.fixture(scope="module")
def nominal():
    return CartPendulum.default()


@pytest.fixture(scope="module")
def exc(nominal):
    return excitation(nominal, 20.0)


@pytest.fixture(scope="module")
def triple(exc):
    true = _perturbed(3)
    plant = CartPendulum.from_parameters(true)
    return true, plant, _record(plant, exc)


# ---------------------------------------------------------------- the regressor
def test_base_regressor_reproduces_rnea(nominal):
    """Link rows of pin.rnea = the regrouped base columns times the base parameters (module docstring)."""
    p = _perturbed(11)
    robot = CartPendulum.from_parameters(p)
    model, data = robot.model, robot.model.createData()
    n = robot.n_links
    m, a, J, l = (np.asarray(v) for v in (p.m, p.a, p.J, p.l))
    M_up = np.array([m[j + 1:].sum() for j in range(n)])
    h, I_ = m * a + l * M_up, J + m * a * a + l * l * M_up
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, v, acc = rng.normal(size=robot.nq), rng.normal(size=robot.nq), rng.normal(size=robot.nq)
        Y = pin.computeJointTorqueRegressor(model, data, q, v, acc)[1:]
        cols = 10 * np.arange(1, n + 1)
        tau = pin.rnea(model, data, q, v, acc)[1:]
        np.testing.assert_allclose(Y[:, cols + 3] @ h + Y[:, cols + 6] @ I_, tau, atol=1e-12)


# ---------------------------------------------------------------- excitation
def test_excitation_within_limits_and_at_rest(nominal, exc):
    prm = nominal.parameters
    res = simulate(nominal, exc, nominal.hanging_state(), exc.duration, input="acceleration", rate=1000.0)
    assert res.success and not res.events_of("saturation") and not res.events_of("speed_limit")
    nq = nominal.nq
    assert np.abs(res.x[:, 0]).max() < prm.x_max and np.abs(res.x[:, nq]).max() < prm.v_max
    assert np.abs(res.u).max() < prm.u_max and np.abs(res.force).max() < prm.f_max
    assert 0.5 < np.abs(res.x[:, 1:nq] + np.pi).max() < 1.2  # swings, but stays around hanging
    assert exc.control(0.0) == 0.0 and abs(exc.control(exc.duration)) < 1e-9
    np.testing.assert_allclose(res.x[-1], nominal.hanging_state(), atol=2e-3)  # ends at hanging rest
    # the command is the second derivative of a cart path that ends where it started
    t = np.linspace(0, exc.duration, 40001)
    v = np.concatenate([[0], np.cumsum((exc.accelerations(t)[1:] + exc.accelerations(t)[:-1]) / 2 * np.diff(t))])
    assert abs(v[-1]) < 1e-8 and abs(np.trapezoid(v, t)) < 1e-6


# ---------------------------------------------------------------- identification
def test_noise_free_triple(nominal, triple):
    true, plant, rec = triple
    st = IdentificationSettings(masses=true.m, anchor_com=true.a[-1])
    res = identification(nominal, rec.t, rec.y, rec.u, st)
    p = res.parameters
    np.testing.assert_allclose(p.a, true.a, rtol=0.02)  # the filter's bias (docs/rig.md has the numbers)
    np.testing.assert_allclose(p.J, true.J, rtol=0.06)
    np.testing.assert_allclose(p.d, true.d, rtol=0.05, atol=2e-4)
    assert p.l == true.l and p.m0 == nominal.parameters.m0 and p.name == "identified"
    assert _prediction_error(p, plant, -np.pi) < 0.01 and _prediction_error(p, plant, 0.0) < 0.01
    assert _prediction_error(nominal.parameters, plant, -np.pi) > 0.02  # the nominal model is worse


def test_quantised_triple_within_intervals(nominal, triple):
    true, plant, rec = triple
    st = IdentificationSettings(masses=true.m, anchor_com=true.a[-1])
    res = identification(nominal, rec.t, _quantised(rec.y), rec.u, st)
    p = res.parameters
    for key in ("a", "J", "d"):
        err = np.abs(np.asarray(getattr(p, key)) - getattr(true, key))
        assert np.all(err <= res.intervals[key] * 1.5 + 1e-12), (key, err, res.intervals[key])
    np.testing.assert_allclose(p.J, true.J, rtol=0.08)
    assert _prediction_error(p, plant, -np.pi) < 0.01 and _prediction_error(p, plant, 0.0) < 0.01


def test_wrong_masses_still_predict(nominal, triple):
    """The link rows see the base parameters only: nominal masses give other a, J, the same accelerations."""
    true, plant, rec = triple
    st = IdentificationSettings(masses=tuple(np.asarray(true.m) * (1.03, 0.98, 1.02)), anchor_com=true.a[-1] * 1.03)
    p = identify(nominal, rec.t, rec.y, rec.u, st)  # 2-3 % errors in the weighed masses and the anchor
    assert not np.allclose(p.a, true.a, rtol=0.01)
    assert _prediction_error(p, plant, -np.pi) < 0.01 and _prediction_error(p, plant, 0.0) < 0.01


def test_double_pendulum_of_our_own():
    nominal = CartPendulum.from_parameters(Parameters(l=(0.3, 0.35), a=(0.14, 0.17), m=(0.5, 0.4), J=(0.004, 0.005),
                                                      d=(0.01, 0.004)))
    true = nominal.parameters.replace(a=(0.15, 0.16), m=(0.53, 0.38), J=(0.0044, 0.0047), d=(0.012, 0.0035))
    plant = CartPendulum.from_parameters(true)
    exc = excitation(nominal, 16.0, ExcitationSettings(ramp=2.0, settle=4.0))
    rec = _record(plant, exc)
    res = identification(nominal, rec.t, _quantised(rec.y), rec.u,
                         IdentificationSettings(masses=true.m, anchor_link=0, anchor_com=true.a[0]))
    np.testing.assert_allclose(res.parameters.a, true.a, rtol=0.03)
    np.testing.assert_allclose(res.parameters.J, true.J, rtol=0.08)
    assert res.parameters.a[0] == true.a[0] and res.intervals["a"][0] == 0.0
    assert _prediction_error(res.parameters, plant, -np.pi) < 0.01


# ---------------------------------------------------------------- bad input
def _bad_cases(rec):
    t, y, u = rec.t, rec.y, rec.u
    y_nan = y.copy()
    y_nan[50, 2] = np.nan
    t_back = t.copy()
    t_back[100] = t_back[98]
    still = np.tile(y[:1], (len(t), 1))
    return {
        "NaN": ((t, y_nan, u), "NaN or inf in y"),
        "non-monotone time": ((t_back, y, u), "time must increase strictly"),
        "wrong column count": ((t, y[:, :3], u), "y must have 4 columns"),
        "too short": ((t[:100], y[:100], u[:100]), "record too short"),
        "unexciting": ((t, still, np.zeros_like(u)), "not exciting enough"),
    }


@pytest.mark.parametrize("case", ["NaN", "non-monotone time", "wrong column count", "too short", "unexciting"])
def test_bad_records(case, nominal, triple):
    (t, y, u), message = _bad_cases(triple[2])[case]
    with pytest.raises(IdentificationError, match=message):
        identification(nominal, t, y, u)


def test_physically_impossible(nominal, triple):
    true, _, rec = triple
    with pytest.raises(IdentificationError, match="physically impossible"):  # top link 5x too heavy: a_1 < 0
        identify(nominal, rec.t, rec.y, rec.u, IdentificationSettings(masses=(true.m[0], true.m[1], 5 * true.m[2])))


# ---------------------------------------------------------------- files and CLI
def test_record_file_round_trip_and_bad_files(tmp_path, nominal, triple):
    rec = triple[2]
    path = write_record(tmp_path / "rec.csv", rec.t, rec.u, rec.y)
    back = read_record(path, nominal)
    np.testing.assert_allclose(back.y, rec.y, rtol=1e-9, atol=1e-12)
    assert open(path).readline().strip() == "t,u,x_c,phi_1,phi_2,phi_3"
    lines = open(path).read().splitlines()
    (tmp_path / "hdr.csv").write_text("\n".join(["time,u,x,a,b,c", *lines[1:]]))
    (tmp_path / "row.csv").write_text("\n".join([*lines[:10], lines[10] + ",1.0", *lines[11:]]))
    (tmp_path / "nan.csv").write_text("\n".join([*lines[:10], "0.009,0,0,nan,0,0", *lines[11:]]))
    for name, msg in (("hdr", "header must be"), ("row", "row 11 has 7 columns"), ("nan", "NaN or inf")):
        with pytest.raises(IdentificationError, match=msg):
            read_record(tmp_path / f"{name}.csv", nominal)
    two = CartPendulum.from_parameters(Parameters(l=(0.3, 0.3), a=(0.1, 0.1), m=(1, 1), J=(0.01, 0.01), d=(0, 0)))
    with pytest.raises(IdentificationError, match="the robot has 2 links"):
        read_record(path, two)


def test_cli_identify_and_params(tmp_path, triple, capsys):
    true, _, rec = triple
    csv_path = write_record(tmp_path / "rec.csv", rec.t, rec.u, _quantised(rec.y))
    out = tmp_path / "params.json"
    masses = ",".join(repr(m) for m in true.m)
    assert main(["identify", str(csv_path), "-o", str(out), "--masses", masses, "--anchor-com", repr(true.a[-1])]) == 0
    p = Parameters.from_dict(json.loads(out.read_text()))
    np.testing.assert_allclose(p.J, true.J, rtol=0.08)
    assert main(["info", "--params", str(out)]) == 0
    capsys.readouterr()
    robot = CartPendulum.from_parameters(p)
    assert robot.parameters.allclose(p)
    # failures write nothing
    bad = tmp_path / "bad.csv"
    bad.write_text("t,u,x_c,phi_1,phi_2,phi_3\n0,0,0,0,0,0\n")
    none = tmp_path / "none.json"
    assert main(["identify", str(bad), "-o", str(none)]) == 2
    assert "record too short" in capsys.readouterr().err and not none.exists()
    assert main(["info", "--params", str(tmp_path / "missing.json")]) == 2
    assert main(["info", "--params", str(out), "--urdf", "x.urdf"]) == 2


def test_errors_are_tripend_errors():
    assert issubclass(IdentificationError, TripendError) and issubclass(IdentificationError, ValueError)
