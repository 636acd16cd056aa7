"""Identification (issue 15, part 3): excitation, regressor use, least squares, record files, CLI, bad input.

The plants are drawn here (seeded), not taken from the package: the adjusted triple
pendulum with ``a, m, J, d`` changed by 5-10 %, and a double pendulum of our own numbers.
Records are simulated with the ideal cart servo and, for the "rig" cases, quantised as a
rig would log them (4096-count joint encoders, 10 um cart encoder; replace by
``tripend_pin.sensors.Sensors`` once it is in).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

from tripend_pin import CartPendulum, Parameters
from tripend_pin.cli import main
from tripend_pin.errors import ArgumentError, IdentificationError, ParameterError, TripendError
from tripend_pin.identification import (
    ExcitationSettings,
    IdentificationSettings,
    base_fit,
    excitation,
    identification,
    identify,
    read_record,
    record_of,
    write_record,
)
from tripend_pin.identification.regressors import base_columns, convolve_rows, momentum_signals, smoothing_kernel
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
def _base(p: Parameters) -> tuple[np.ndarray, np.ndarray]:
    """Base parameters h, I of the module docstring, by hand."""
    m, a, J, l = (np.asarray(v) for v in (p.m, p.a, p.J, p.l))
    M_up = np.array([m[j + 1:].sum() for j in range(len(m))])
    return m * a + l * M_up, J + m * a * a + l * l * M_up


def test_base_regressor_reproduces_rnea(nominal):
    """Link rows of pin.rnea = the regrouped base columns times the base parameters (module docstring)."""
    p = _perturbed(11)
    robot = CartPendulum.from_parameters(p)
    model, data = robot.model, robot.model.createData()
    n = robot.n_links
    h, I_ = _base(p)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, v, acc = rng.normal(size=robot.nq), rng.normal(size=robot.nq), rng.normal(size=robot.nq)
        Y = pin.computeJointTorqueRegressor(model, data, q, v, acc)[1:]
        cols = 10 * np.arange(1, n + 1)
        tau = pin.rnea(model, data, q, v, acc)[1:]
        np.testing.assert_allclose(Y[:, cols + 3] @ h + Y[:, cols + 6] @ I_, tau, atol=1e-12)
        np.testing.assert_array_equal(base_columns(n), np.concatenate([cols + 3, cols + 6]))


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


# ---------------------------------------------------------------- the momentum form
def test_momentum_signals_against_crba_and_energy(nominal):
    """P pi = M(q) v (pin.crba) and E pi = g - dT/dq (finite differences of pin.computeKineticEnergy)."""
    p = _perturbed(12)
    robot = CartPendulum.from_parameters(p)
    model, data = robot.model, robot.model.createData()
    base = np.concatenate(_base(p))
    rng = np.random.default_rng(1)
    Q, V = rng.normal(size=(6, robot.nq)), 2 * rng.normal(size=(6, robot.nq))
    P, E = momentum_signals(robot, Q, V)
    for q, v, Pk, Ek in zip(Q, V, P, E):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(Pk @ base, (M @ v)[1:], rtol=1e-10, atol=1e-12)
        dT = np.zeros(robot.nq)
        for k in range(robot.nq):
            e = np.eye(robot.nq)[k] * 1e-6
            energy = (pin.computeKineticEnergy(model, data, q + s * e, v) for s in (1, -1))
            dT[k] = (next(energy) - next(energy)) / 2e-6
        g = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(Ek @ base, (g - dT)[1:], rtol=1e-6, atol=1e-7)


def test_filtered_equation_holds_on_a_simulated_record(triple, exc):
    """F' * (P pi) + F * (E pi) + d (F' * q) = 0 along the exact trajectory: the filter moves d/dt onto the kernel."""
    true, plant, _ = triple
    base = np.concatenate(_base(true))
    res = simulate(plant, exc, plant.hanging_state(), 8.0, input="acceleration", rate=1000.0)
    q = (res.x[:, :plant.nq] - plant.maps.phi) @ plant.maps.Tinv.T
    v = res.x[:, plant.nq:] @ plant.maps.Tinv.T
    P, E = momentum_signals(plant, q, v)
    F, dF = smoothing_kernel(0.2, 1e-3)
    rows = np.arange(300, len(q) - 300, 50)
    lhs = convolve_rows(P, dF, rows) @ base + convolve_rows(E, F, rows) @ base
    friction = np.asarray(true.d) * convolve_rows(q[:, 1:], dF, rows)
    scale = np.abs(convolve_rows(E, F, rows) @ base).max()
    assert np.abs(lhs + friction).max() < 1e-5 * scale
    # without the friction the rows are clearly off zero (the check has teeth)
    assert np.abs(lhs).max() > 1e-3 * scale


def test_smoothing_kernel_derivative():
    """sum(dF x) is the derivative of sum(F x): checked on a sine against the smoothed sine's central difference."""
    F, dF = smoothing_kernel(0.1, 1e-3)
    assert abs(F.sum() - 1.0) < 1e-12 and abs(dF.sum()) < 1e-12 and len(F) == 201
    t = np.arange(2000) * 1e-3
    x = np.sin(2 * np.pi * 2.3 * t + 0.4)
    rows = np.arange(300, 1700)
    smooth = convolve_rows(x, F, np.arange(100, 1900))
    deriv = convolve_rows(x, dF, rows)
    np.testing.assert_allclose(deriv, (smooth[rows - 100 + 1] - smooth[rows - 100 - 1]) / 2e-3, rtol=2e-4, atol=1e-4)


# ---------------------------------------------------------------- identification
def test_noise_free_triple(nominal, triple):
    true, plant, rec = triple
    st = IdentificationSettings(masses=true.m, anchor_com=true.a[-1])
    res = identification(nominal, rec.t, rec.y, rec.u, st)
    p = res.parameters
    np.testing.assert_allclose(p.a, true.a, rtol=1e-4)  # the momentum form is unbiased (measured ~1e-5)
    np.testing.assert_allclose(p.J, true.J, rtol=1e-3)
    np.testing.assert_allclose(p.d, true.d, rtol=2e-3)
    assert p.l == true.l and p.m0 == nominal.parameters.m0 and p.name == "identified"
    assert _prediction_error(p, plant, -np.pi) < 1e-4 and _prediction_error(p, plant, 0.0) < 1e-4
    assert _prediction_error(nominal.parameters, plant, -np.pi) > 0.02  # the nominal model is worse
    # the cart velocity from the applied u (held over each sample) instead of the cart encoder
    p_in = identify(nominal, rec.t, rec.y, rec.u, dataclasses.replace(st, cart_acceleration="input"))
    np.testing.assert_allclose(p_in.J, true.J, rtol=1e-3)


def test_acceleration_form_is_biased_by_its_filter(nominal, triple):
    """The Savitzky-Golay acceleration form on the same exact record: the filter's smoothing costs ~0.2 %."""
    true, plant, rec = triple
    st = IdentificationSettings(masses=true.m, anchor_com=true.a[-1], method="acceleration")
    p = identification(nominal, rec.t, rec.y, rec.u, st).parameters
    np.testing.assert_allclose(p.a, true.a, rtol=0.02)
    np.testing.assert_allclose(p.J, true.J, rtol=0.06)
    assert 1e-4 < _prediction_error(p, plant, 0.0) < 0.01


def test_quantised_triple_within_intervals(nominal, triple):
    true, plant, rec = triple
    st = IdentificationSettings(masses=true.m, anchor_com=true.a[-1])
    res = identification(nominal, rec.t, _quantised(rec.y), rec.u, st)
    p = res.parameters
    for key in ("a", "J", "d"):
        err = np.abs(np.asarray(getattr(p, key)) - getattr(true, key))
        assert np.all(err <= res.intervals[key] * 1.5 + 1e-12), (key, err, res.intervals[key])
    np.testing.assert_allclose(p.J, true.J, rtol=0.02)
    assert _prediction_error(p, plant, -np.pi) < 0.003 and _prediction_error(p, plant, 0.0) < 0.003  # measured 0.03 %


def test_wrong_masses_still_predict(nominal, triple):
    """The link rows see the base parameters only: nominal masses give other a, J, the same accelerations."""
    true, plant, rec = triple
    st = IdentificationSettings(masses=tuple(np.asarray(true.m) * (1.03, 0.98, 1.02)), anchor_com=true.a[-1] * 1.03)
    p = identify(nominal, rec.t, rec.y, rec.u, st)  # 2-3 % errors in the weighed masses and the anchor
    assert not np.allclose(p.a, true.a, rtol=0.01)
    assert _prediction_error(p, plant, -np.pi) < 0.01 and _prediction_error(p, plant, 0.0) < 0.01


@pytest.mark.long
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


@pytest.mark.parametrize("kw, err, msg", [
    (dict(anchor_com=0.0), IdentificationError, "fixes no scale"),
    (dict(anchor_com=-0.01), ParameterError, "anchor_com must lie in"),
    (dict(anchor_link=3), ParameterError, "anchor_link must be an integer"),
    (dict(masses=(0.6, 0.0, 0.5)), ParameterError, "masses must be 3 positive"),
    (dict(masses=(0.6, 0.5)), ParameterError, "masses must be 3 positive"),
    (dict(method="energy"), ArgumentError, "method must be"),
    (dict(filter_width=0.0), ParameterError, "filter_width must be > 0"),
])
def test_degenerate_settings_refused_up_front(kw, err, msg, nominal):
    """Refused by resolve(), before any record is looked at (the record here is garbage)."""
    settings = IdentificationSettings(**kw)
    with pytest.raises(err, match=msg):
        settings.resolve(nominal)
    with pytest.raises(err, match=msg):
        identification(nominal, np.zeros(3), np.zeros((3, 4)), np.zeros(3), settings)


def test_base_fit_scales_exactly_with_the_anchor(nominal, triple):
    """One fit, any convention: the physical sets of two anchors agree with two full identifications."""
    true, plant, rec = triple
    y = _quantised(rec.y)
    fit = base_fit(nominal, rec.t, y, rec.u, IdentificationSettings(masses=true.m))
    assert fit.shape[2] == 1.0  # the top link's first moment
    for a3 in (true.a[-1], 0.9 * true.a[-1]):
        direct = identification(nominal, rec.t, y, rec.u, IdentificationSettings(masses=true.m, anchor_com=a3))
        via = fit.physical(anchor_com=a3)
        np.testing.assert_allclose(via.base, direct.base, rtol=1e-9)
        np.testing.assert_allclose(via.intervals["J"], direct.intervals["J"], rtol=1e-9)
    # a 10 % smaller anchor scales every base parameter by the same factor (the unobservable scale)
    ratio = fit.physical(anchor_com=0.9 * true.a[-1]).base / fit.physical(anchor_com=true.a[-1]).base
    np.testing.assert_allclose(ratio, 0.9, rtol=1e-12)


def test_nearest_consistent_masses_predict_the_plant(nominal, triple):
    """A top link guessed 5x too heavy is impossible as given; the nearest consistent masses predict the plant."""
    true, plant, rec = triple
    guess = (true.m[0], true.m[1], 5 * true.m[2])
    fit = base_fit(nominal, rec.t, _quantised(rec.y), rec.u, IdentificationSettings(masses=guess))
    with pytest.raises(IdentificationError, match="physically impossible"):
        fit.physical()
    out = fit.nearest_consistent()
    p = out.parameters
    assert p.m != guess and all(0 < a < l for a, l in zip(p.a, p.l)) and min(p.J) > 0
    assert _prediction_error(p, plant, 0.0) < 0.003 and _prediction_error(p, plant, -np.pi) < 0.003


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
