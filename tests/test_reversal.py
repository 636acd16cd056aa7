"""The opposite manoeuvre from a design's time reversal (design.reversal), with spare series terms.

Independent references: the time-reversal symmetry of the frictionless dynamics (the reversed
design must itself be a solution: the Newton iteration started there stays there), and the
forward integration of the result's input on the full model (boundary error <= 1e-6).
"""

from __future__ import annotations

import numpy as np
import pytest

from tripend_pin import ArgumentError, CartPendulum, Parameters
from tripend_pin.design import catalog
from tripend_pin.design.continuation import reversed_mesh
from tripend_pin.design.optimal import OptimalOptions, optimize
from tripend_pin.design.reversal import reversed_spare


@pytest.fixture(scope="module")
def frictionless():
    return CartPendulum.from_parameters(Parameters.preset("adjusted").replace(d=(0.0,) * 3))


@pytest.mark.long
def test_spare_swing_up_reversed_is_a_swing_down_without_friction(frictionless):
    up = optimize(catalog.swing_up(frictionless), "effort", OptimalOptions(spare=2, tol=1e-4))
    assert up.p.size == 8
    down = reversed_spare(up, "swing_down", mirror=False)
    np.testing.assert_allclose(down.p, reversed_mesh(up)[2], rtol=0, atol=1e-9)
    x = down.states(np.array([0.0, 0.5, down.duration]))
    ref = up.states(up.duration - np.array([0.0, 0.5, up.duration]))
    np.testing.assert_allclose(x[:, :4], ref[:, :4], atol=1e-7)  # cart and angles: the same path backwards
    np.testing.assert_allclose(x[:, 4:], -ref[:, 4:], atol=1e-7)  # velocities reversed
    assert down.verify().boundary_error <= 1e-6
    np.testing.assert_allclose(down.settings["eta_T"], up.settings["eta0"], atol=1e-12)


@pytest.mark.long
def test_spare_reversal_with_damping_meets_the_goal_exactly(robot):
    up = optimize(catalog.swing_up(robot), "effort", OptimalOptions(spare=2, tol=1e-4))
    down = reversed_spare(up, "swing_down", mirror=False)
    assert down.success and down.stats["shooting_residual"] < 1e-9
    assert down.verify().boundary_error <= 1e-6
    assert np.max(np.abs(down.p - reversed_mesh(up)[2])) > 1e-6  # the damping moved it off the exact reversal
    assert down.feasibility().ok


@pytest.mark.long
def test_mirrored_reversal_of_a_swing_up_is_the_mirror_image_swing_down(robot):
    up = catalog.swing_up(robot)  # from theta = +pi (directions -1)
    down = reversed_spare(up, "swing_down", mirror=True)
    np.testing.assert_allclose(down.settings["eta_T"], -np.asarray(up.settings["eta0"]), atol=1e-12)
    assert down.verify().boundary_error <= 1e-6
    # the same design as the catalogue's swing-down turning the other way (ending at theta = -pi)
    other = catalog.swing_down(robot, up.duration, directions=[1.0, 1.0, 1.0], initial=reversed_mesh(up, mirror=True))
    np.testing.assert_allclose(down.p, other.p, rtol=0, atol=1e-7)
    with pytest.raises(ArgumentError, match="Maneuver"):
        reversed_mesh("swing_up")
