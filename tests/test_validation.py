"""Held-out validation: prediction errors from measured states, against forward integration of the plant.

The records are simulated here (exact, or read by 4096-count encoders): the true plant predicts
its own exact record to the start states' smoothing error, the nominal model does not, and the
predicted traces agree with the project's simulator run from the same start states.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import savgol_filter

from tripend_pin import CartPendulum, Parameters
from tripend_pin.errors import IdentificationError
from tripend_pin.identification import (
    IdentificationSettings,
    ValidationSettings,
    fit_record,
    free_swings,
    validate,
)
from tripend_pin.records import Piece, Record
from tripend_pin.simulate import simulate

P = Parameters.preset("adjusted")


@pytest.fixture(scope="module")
def plant():
    return CartPendulum.from_parameters(P.replace(J=tuple(np.array(P.J) * (1.05, 0.97, 1.04)),
                                                  d=tuple(np.array(P.d) * (0.8, 1.3, 1.1))))


@pytest.fixture(scope="module")
def exact(plant):
    rng = np.random.default_rng(3)
    return free_swings(plant, [np.pi + rng.uniform(-1.0, 1.0, 3) for _ in range(3)], 2.5)


def test_the_plant_predicts_its_own_record(plant, exact):
    v = validate(plant, exact, CartPendulum.default(), ValidationSettings(starts=6))
    assert v.horizons.tolist() == [0.1, 0.25, 0.5, 1.0]
    assert len(v.starts) == 6 and {p for p, _ in v.starts} == {"swing 3"}
    assert np.all(v.error < 2e-6)  # the smoothed start state of an exact record
    assert np.all(np.diff(v.nominal_error) > 0) and v.nominal_error[-1] > 1e3 * v.error[-1]


def test_errors_are_the_rms_of_the_traces_and_the_traces_the_simulation(plant, exact):
    nominal = CartPendulum.default()
    v = validate(plant, exact, nominal, ValidationSettings(starts=4, traces=2))
    tr = v.traces[0]
    t = tr["t"]
    for k, h in enumerate(v.horizons):
        m = t - t[0] <= h + 1e-12
        np.testing.assert_allclose(v.errors[0, k], np.sqrt(np.mean((tr["predicted"][m] - tr["measured"][m]) ** 2)),
                                   rtol=1e-12)
        np.testing.assert_allclose(v.nominal_errors[0, k],
                                   np.sqrt(np.mean((tr["nominal"][m] - tr["measured"][m]) ** 2)), rtol=1e-12)
    # the nominal prediction is the simulator's run of the nominal model (clamped cart) from the same start
    piece = exact.piece(tr["piece"])
    k0 = int(np.searchsorted(piece.t, t[0]))
    h = piece.t[1] - piece.t[0]
    win = int(round(0.05 / h)) | 1
    x0 = np.zeros(nominal.nx)
    x0[1:nominal.nq] = savgol_filter(piece.q[:, 1:], win, 4, axis=0)[k0]
    x0[nominal.nq + 1:] = piece.v[k0, 1:]  # free_swings records the rates

    class Clamped:
        def acceleration(self, t, x):
            return 0.0

    run = simulate(nominal, Clamped(), x0, float(t[-1] - t[0]), input="acceleration", limits=False)
    ref = np.array([np.interp(t - t[0], run.t, run.x[:, 1 + j]) for j in range(3)]).T
    np.testing.assert_allclose(tr["nominal"], ref, rtol=0, atol=1e-6)


def test_the_identified_model_predicts_like_the_plant(plant):
    rng = np.random.default_rng(11)
    rec = free_swings(plant, [np.pi + rng.uniform(-1.2, 1.2, 3) for _ in range(6)], 3.0, counts=4096)
    ide = fit_record(CartPendulum.default(), rec, IdentificationSettings(masses=P.m, anchor_com=P.a[-1])).physical()
    v = validate(ide.parameters, rec, CartPendulum.default())
    true = validate(plant, rec)
    assert np.all(v.error <= 1.2 * true.error)
    assert v.nominal_error[-1] > 10 * v.error[-1]


def test_a_moving_cart_uses_the_recorded_input(plant):
    class Shake:
        def acceleration(self, t, x):
            return 2.0 * np.sin(3.0 * t)

    x0 = plant.hanging_state()
    x0[1:4] += (0.3, -0.2, 0.1)
    run = simulate(plant, Shake(), x0, 3.0, input="acceleration", rate=None, limits=False)  # a continuous input
    t = run.t
    piece = Piece("shake", t, run.x[:, :4], 2.0 * np.sin(3.0 * t), run.x[:, 4:])
    head = Piece("head", t, run.x[:, :4], 2.0 * np.sin(3.0 * t), run.x[:, 4:])
    rec = Record((head, piece), held_out=("shake",))
    assert np.all(validate(plant, rec, settings=ValidationSettings(starts=4)).error < 1e-4)
    still = Record((head, Piece("shake", t, run.x[:, :4], np.zeros_like(t), run.x[:, 4:])), held_out=("shake",))
    assert validate(plant, still, settings=ValidationSettings(starts=4)).error[-1] > 0.01  # the input matters


def test_validation_needs_held_out_pieces(plant, exact):
    with pytest.raises(IdentificationError, match="no held-out pieces"):
        validate(plant, Record(exact.pieces, ()))
    with pytest.raises(IdentificationError, match="too short for the longest horizon"):
        validate(plant, exact, settings=ValidationSettings(horizons=(3.0,)))
