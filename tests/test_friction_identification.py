"""Identification of the joints' Coulomb friction and the choice of the friction model by held-out error.

References: the filtered equation with the Coulomb column along an exact simulated swing (it holds
only with the term), seeded plants with known Coulomb friction whose free swings (4096-count
encoders) identify it within its intervals, and the held-out errors of the true plant.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tripend_pin import CartPendulum, Parameters
from tripend_pin.errors import ArgumentError
from tripend_pin.identification import (
    IdentificationSettings,
    fit_record,
    free_swings,
    identify_record,
    validate,
)
from tripend_pin.identification.regressors import convolve_rows, momentum_signals, smoothing_kernel
from tripend_pin.parameters import COULOMB_SMOOTHING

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
    settings = IdentificationSettings(masses=true.m, anchor_com=true.a[-1])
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


def test_friction_setting_forces_the_model_and_rows_alone_stay_viscous(coulomb_case):
    true, rec, settings, res = coulomb_case
    nominal = CartPendulum.default()
    forced = identify_record(nominal, rec, dataclasses.replace(settings, friction="viscous"))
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
