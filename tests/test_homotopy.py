"""Parameter homotopy: a design carried from the bundled robot to another one.

References: the direct design on the target robot (when it converges, the homotopy must land
on the same solution), forward integration of the result on the target's full model, and the
straight-line path's end points and midpoint computed by hand.
"""

from __future__ import annotations

import numpy as np
import pytest

from tripend_pin import ArgumentError, CartPendulum, DesignError, Parameters
from tripend_pin.design import HomotopyOptions, continue_design, swing_up
from tripend_pin.design.homotopy import parameter_path


def test_path_end_points_and_midpoint():
    a, b = Parameters.preset("adjusted"), Parameters.preset("experimental")
    assert parameter_path(a, b, 0.0).allclose(a.replace(x_max=b.x_max, v_max=b.v_max, u_max=b.u_max, f_max=b.f_max))
    assert parameter_path(a, b, 1.0).allclose(b)
    mid = parameter_path(a, b, 0.5)
    for f in ("l", "a", "m", "J", "d"):
        np.testing.assert_allclose(getattr(mid, f), (np.array(getattr(a, f)) + np.array(getattr(b, f))) / 2,
                                   rtol=1e-15)
    with pytest.raises(ArgumentError, match="same number of links"):
        parameter_path(a, Parameters(l=(0.3,), a=(0.15,), m=(0.5,), J=(0.004,), d=(0.001,)), 0.5)


@pytest.mark.long
def test_swing_up_carried_to_the_experimental_robot_matches_its_direct_design(robot, experimental):
    carried = continue_design(swing_up(robot), experimental)
    assert carried.robot is experimental and carried.stats["homotopy_steps"] >= 1
    assert carried.verify().boundary_error <= 1e-6
    direct = swing_up(experimental)
    np.testing.assert_allclose(carried.p, direct.p, rtol=0, atol=1e-8)


@pytest.mark.long
def test_a_path_that_cannot_be_followed_names_where_it_stopped(robot, experimental):
    with pytest.raises(DesignError, match=r"parameter homotopy of 'swing_up' stopped at lambda = 0 of 1"):
        continue_design(swing_up(robot), experimental, HomotopyOptions(max_nodes=3, max_steps=4))
    with pytest.raises(ArgumentError, match="first_step must be in"):
        HomotopyOptions(first_step=2.0)
    single = CartPendulum.from_parameters(Parameters(l=(0.3,), a=(0.15,), m=(0.5,), J=(0.004,), d=(0.001,)))
    with pytest.raises(ArgumentError, match="same number of links"):
        continue_design(swing_up(robot), single)
