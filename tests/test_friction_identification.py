"""Identification of the joints' Coulomb friction and the choice of the friction model by held-out error.

References: the filtered equation with the Coulomb column along an exact simulated swing (it holds
only with the term), seeded plants with known Coulomb friction whose free swings (4096-count
encoders) identify it within its intervals, the held-out errors of the true plant, and central
finite differences of the refinement's simulated windows (its sensitivities).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tripend_pin import CartPendulum, Parameters
from tripend_pin.errors import ArgumentError, IdentificationError, ParameterError
from tripend_pin.identification import (
    IdentificationSettings,
    RefinementSettings,
    fit_record,
    free_swings,
    identify_record,
    refine,
    validate,
)
from tripend_pin.identification.refinement import window_sensitivities
from tripend_pin.identification.regressors import convolve_rows, momentum_signals, smoothing_kernel
from tripend_pin.parameters import COULOMB_SMOOTHING
from tripend_pin.records import Record

COULOMB = (0.004, 0.002, 0.001)


def _plant(seed: int, coulomb=COULOMB) -> Parameters:
    """The adjusted set with a, m, J, d changed by up to 10 % (seeded), and the given Coulomb friction."""
    p = Parameters.preset("adjusted")
    rng = np.random.default_rng(seed)

    def f(v):
        return tuple(np.asarray(v) * (1 + rng.uniform(-0.1, 0.1, len(v))))

    return p.replace(a=f(p.a), m=f(p.m), J=f(p.J), d=f(p.d), c=coulomb)


def _swings(true: Parameters, seed: int, count: int = 23, counts: int | None = 4096):
    rng = np.random.default_rng(100 + seed)
    starts = [np.pi + rng.uniform(-1.2, 1.2, 3) for _ in range(count)]
    return free_swings(CartPendulum.from_parameters(true), starts, 1.5, counts=counts)


@pytest.fixture(scope="module")
def coulomb_case():
    true = _plant(3)
    rec = _swings(true, 3)
    settings = IdentificationSettings(masses=true.m, anchor_com=true.a[-1], refine=False)
    return true, rec, settings, identify_record(CartPendulum.default(), rec, settings)


def test_filtered_equation_needs_the_coulomb_column():
    """F' * (P pi) + F * (E pi) + d (F' * q) + c F * tanh(v / v_eps) = 0 along an exact clamped swing."""
    true = _plant(1, coulomb=(0.02, 0.01, 0.005))
    plant = CartPendulum.from_parameters(true)
    piece = _swings(true, 1, count=1, counts=None).pieces[0]
    q = (piece.q - plant.maps.phi) @ plant.maps.Tinv.T
    v = piece.v @ plant.maps.Tinv.T
    P, E = momentum_signals(plant, q, v)
    F, dF = smoothing_kernel(0.2, 1e-3)
    rows = np.arange(300, len(q) - 300, 20)
    m, a, J, l = (np.asarray(x) for x in (true.m, true.a, true.J, true.l))
    M_up = np.array([m[j + 1:].sum() for j in range(3)])
    base = np.concatenate([m * a + l * M_up, J + m * a * a + l * l * M_up])
    lhs = convolve_rows(P, dF, rows) @ base + convolve_rows(E, F, rows) @ base
    lhs += np.asarray(true.d) * convolve_rows(q[:, 1:], dF, rows)
    coulomb = np.asarray(true.c) * convolve_rows(np.tanh(v[:, 1:] / COULOMB_SMOOTHING), F, rows)
    scale = np.abs(convolve_rows(E, F, rows) @ base).max()
    assert np.abs(lhs + coulomb).max() < 2e-5 * scale  # RK4 at 1 ms through the smoothed sign
    assert np.abs(lhs).max() > 1e-3 * scale  # without the Coulomb term the rows are clearly off zero


@pytest.mark.long
def test_coulomb_plant_free_swings_identify_its_coulomb_friction(coulomb_case):
    true, rec, settings, res = coulomb_case
    assert res.friction == "coulomb" and set(res.compared) == {"viscous", "coulomb"}
    ide = res.identification
    p = ide.parameters
    c, c_true, iv = np.array(p.c), np.array(true.c), ide.intervals["c"]
    assert np.all(np.abs(c - c_true) <= iv), (c, c_true, iv)  # each within its 95 % interval
    assert np.all(iv < 0.8 * c_true)  # and the intervals exclude 0: the term is seen
    for key, tol in (("a", 0.01), ("J", 0.01), ("d", 0.05)):
        assert np.abs(np.array(getattr(p, key)) / np.array(getattr(true, key)) - 1).max() < tol, key
    # held-out error at 1 s: as good as the true plant's (the encoder floor; measured 1.00x), and better
    # than the viscous model's (which absorbs the Coulomb term into d)
    truth = validate(true, rec)
    assert res.validation.error[-1] <= 1.1 * truth.error[-1]
    assert res.compared["coulomb"] < 0.9 * res.compared["viscous"]


@pytest.mark.long
def test_friction_setting_forces_the_model_and_rows_alone_stay_viscous(coulomb_case):
    true, rec, settings, res = coulomb_case
    nominal = CartPendulum.default()
    forced = identify_record(nominal, rec, dataclasses.replace(settings, friction="viscous", refine=False))
    assert forced.friction == "viscous" and forced.compared.keys() == {"viscous"}
    assert forced.identification.parameters.c == (0.0, 0.0, 0.0) and "c" not in forced.identification.intervals
    assert forced.validation.error[-1] == pytest.approx(res.compared["viscous"], rel=1e-12)
    # the row-level fits have no held-out data: "auto" is the viscous model, exactly
    auto = fit_record(nominal, rec, settings)
    viscous = fit_record(nominal, rec, dataclasses.replace(settings, friction="viscous"))
    assert auto.shape.shape == (9,)
    np.testing.assert_array_equal(auto.shape, viscous.shape)
    coul = fit_record(nominal, rec, dataclasses.replace(settings, friction="coulomb"))
    assert coul.shape.shape == (12,) and coul.information.shape == (12, 12)
    with pytest.raises(ArgumentError, match="friction must be"):
        fit_record(nominal, rec, IdentificationSettings(friction="dry"))
    with pytest.raises(ArgumentError, match="friction must be"):
        identify_record(nominal, rec, IdentificationSettings(friction="dry"))


def test_viscous_plant_gets_no_coulomb_friction_it_does_not_have():
    true = _plant(4, coulomb=(0.0, 0.0, 0.0))
    rec = _swings(true, 4, count=12)
    settings = IdentificationSettings(masses=true.m, anchor_com=true.a[-1], friction="coulomb")
    ide = fit_record(CartPendulum.default(), rec, settings).physical()
    c, iv = np.array(ide.parameters.c), ide.intervals["c"]
    assert np.all(c >= 0.0) and np.all(c <= np.maximum(iv, 1e-12))  # zero within the interval (c >= 0 holds)
    assert np.abs(np.array(ide.parameters.d) / np.array(true.d) - 1).max() < 0.05


def _base(p: Parameters) -> np.ndarray:
    """``[h, I, d, c]`` of a parameter set, by hand (module docstring of tripend_pin.identification)."""
    m, a, J, l = (np.asarray(x) for x in (p.m, p.a, p.J, p.l))
    M_up = np.array([m[j + 1:].sum() for j in range(len(m))])
    return np.concatenate([m * a + l * M_up, J + m * a * a + l * l * M_up, p.d, p.c])


def _from_base(p: Parameters, base: np.ndarray) -> Parameters:
    m, l = np.asarray(p.m), np.asarray(p.l)
    M_up = np.array([m[j + 1:].sum() for j in range(len(m))])
    a = (base[:3] - l * M_up) / m
    return p.replace(a=tuple(a), J=tuple(base[3:6] - l * l * M_up - m * a * a), d=tuple(base[6:9]), c=tuple(base[9:]))


def test_window_sensitivities_are_the_finite_differences_of_the_swing():
    true = _plant(5, coulomb=(0.01, 0.005, 0.002))
    model = CartPendulum.from_parameters(true)
    x0 = np.array([np.pi + 0.8, np.pi - 0.5, np.pi + 0.3, 0.5, -1.0, 2.0])
    X1, _ = window_sensitivities(model, x0, 300, 1e-3, True)
    ref = free_swings(model, [x0], 0.3).pieces[0]  # the package's simulator: RK4 at 1 ms, the cart clamped
    np.testing.assert_allclose(X1[:, :3], ref.q[:, 1:], rtol=0, atol=1e-10)
    X, S = window_sensitivities(model, x0, 150, 2e-3, True)
    for j in (0, 4):  # start angle and rate
        e = np.zeros(6)
        e[j] = 1e-6
        fd = (window_sensitivities(model, x0 + e, 150, 2e-3, True)[0]
              - window_sensitivities(model, x0 - e, 150, 2e-3, True)[0]) / 2e-6
        np.testing.assert_allclose(S[:, :, j], fd, rtol=1e-5, atol=1e-7)
    base = _base(true)
    for k in (0, 4, 7, 10):  # h_1, I_2, d_2, c_2
        step = 1e-5 * abs(base[k])
        up, down = base.copy(), base.copy()
        up[k] += step
        down[k] -= step
        fd = (window_sensitivities(CartPendulum.from_parameters(_from_base(true, up)), x0, 150, 2e-3, True)[0]
              - window_sensitivities(CartPendulum.from_parameters(_from_base(true, down)), x0, 150, 2e-3, True)[0]
              ) / (2 * step)
        scale = np.abs(fd).max()
        assert np.abs(S[:, :, 6 + k] - fd).max() < 1e-5 * scale, k


@pytest.mark.long
def test_output_error_refinement_predicts_like_the_true_parameters(coulomb_case):
    true, rec, settings, res = coulomb_case
    ref = identify_record(CartPendulum.default(), rec, dataclasses.replace(settings, refine=True))
    truth = validate(true, rec)
    assert ref.friction == "coulomb" and "refined" in ref.compared
    # kept only when better on the held-out pieces; here it is, and within 1.2x of the true parameters
    assert ref.refined and ref.validation.error[-1] < res.validation.error[-1]
    assert ref.validation.error[-1] <= 1.2 * truth.error[-1]
    c_eq, c_ref = np.array(res.identification.parameters.c), np.array(ref.identification.parameters.c)
    assert np.abs(c_ref - true.c).sum() < np.abs(c_eq - true.c).sum()  # the Coulomb coefficients closer to true
    with pytest.raises(IdentificationError, match="clamped"):
        moving = Record(rec.pieces, rec.held_out, clamped=False)
        refine(CartPendulum.default(), moving, fit_record(CartPendulum.default(), rec, settings))


def test_refinement_refuses_bad_settings_and_arguments():
    robot = CartPendulum.default()
    with pytest.raises(ParameterError, match="window"):
        RefinementSettings(window=0.0).check()
    with pytest.raises(ParameterError, match="step"):
        RefinementSettings(step=0).check()
    with pytest.raises(ArgumentError, match="RefinementSettings"):
        refine(robot, None, None, {})
    with pytest.raises(ArgumentError, match="record must be"):
        refine(robot, None, None)
