"""Optimal manoeuvres (design.optimal): the objective in closed form, exactness, limits, bad input.

References: the effort against numerical quadrature of the series; the boundary
conditions against forward integration of the feedforward on the full model
(``Maneuver.verify``, Radau at rtol 1e-12); the peak against a fine grid; the
closed loop against the hanging rest.
"""

import numpy as np
import pytest
from scipy.integrate import quad

from tripend_pin import ArgumentError, CartPendulum, DesignError, ParameterError
from tripend_pin.control import tvlqr
from tripend_pin.design import OptimalOptions, optimize, periodic_orbit, swing_up
from tripend_pin.design.optimal import default_spare, effort
from tripend_pin.design.series import CartSeries


@pytest.fixture(scope="module")
def square_orbit():
    return periodic_orbit(CartPendulum.default())


@pytest.fixture(scope="module")
def effort_orbit(square_orbit):
    return optimize(square_orbit, "effort")


@pytest.mark.parametrize("basis,cart", [("sine", (0.0, 0.3, 0.1, -0.2)), ("cosine", (0.05, 0.0, -0.1, 0.0))])
def test_effort_closed_form_matches_quadrature(basis, cart, rng):
    s = CartSeries(basis, 1.3, 7, *cart)
    p = rng.normal(scale=0.02, size=7)
    value, grad = effort(s, p)
    ref = quad(lambda t: float(s.evaluate(np.array([t]), p, 2)[0]) ** 2, 0.0, 1.3, limit=400, epsabs=1e-12)[0]
    assert value == pytest.approx(ref, rel=1e-10)
    h = 1e-6
    fd = [(effort(s, p + h * e)[0] - effort(s, p - h * e)[0]) / (2 * h) for e in np.eye(7)]
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-8)


@pytest.mark.long
def test_effort_optimal_orbit_is_exact_gentler_and_stabilisable(square_orbit, effort_orbit):
    m = effort_orbit
    n = m.robot.n_links
    assert m.series.n_params == 2 * n + default_spare(n) and m.settings["objective"] == "effort"
    assert m.stats["optimizer"]["success"] and m.stats["square_objective"] == pytest.approx(159.66, abs=0.05)
    # the objective recorded is the integral of u^2 on the dense reference
    u = m.controls(np.linspace(0.0, m.duration, 20001))
    assert m.stats["objective"] == pytest.approx(np.trapezoid(u * u, dx=m.duration / 20000), rel=1e-6)
    assert m.stats["objective"] < 0.7 * m.stats["square_objective"]
    # same boundary conditions, met by forward integration of the feedforward on the full model
    np.testing.assert_allclose(m.state(0.0), square_orbit.state(0.0), atol=1e-12)
    np.testing.assert_allclose(m.state(m.duration), square_orbit.state(square_orbit.duration), atol=1e-12)
    assert m.verify().boundary_error <= 1e-6
    assert m.feasibility().ok
    ctl = tvlqr(m.robot, m)
    assert np.max(np.abs(ctl.floquet_multipliers())) < 1.0


@pytest.mark.long
def test_continuous_acceleration_option_joins_the_periods(square_orbit):
    m = optimize(square_orbit, "effort", OptimalOptions(continuous_acceleration=True))
    assert m.control(0.0) == pytest.approx(m.control(m.duration), abs=1e-8)
    assert m.stats["objective"] < m.stats["square_objective"] and m.verify().boundary_error <= 1e-6


@pytest.mark.long
def test_peak_optimal_swing_up_lowers_the_peak_everywhere():
    square = swing_up(CartPendulum.default())
    m = optimize(square, "peak", OptimalOptions(spare=6))
    fine = np.linspace(0.0, m.duration, 50001)
    peak = float(np.max(np.abs(m.controls(fine))))
    assert peak < 0.75 * float(np.max(np.abs(square.controls(fine))))
    assert peak == pytest.approx(m.stats["objective"], rel=2e-3)  # the recorded peak is the one between grid points
    assert m.verify().boundary_error <= 1e-6


@pytest.mark.long
def test_callable_objective_and_saved_design(square_orbit, tmp_path):
    from tripend_pin import trajio

    m = optimize(square_orbit, lambda t, u: float(np.mean(u ** 4)), OptimalOptions(spare=2))
    assert m.settings["objective"] == "callable" and m.verify().boundary_error <= 1e-6
    back = trajio.load(trajio.save(m, tmp_path / "m.npz"))
    np.testing.assert_allclose(back.controls(m.t), m.controls(m.t), rtol=1e-14, atol=1e-14)
    assert back.stats["objective"] == m.stats["objective"]


@pytest.mark.parametrize("objective,message", [
    ("jerk", "objective must be one of"),
    (3.0, "objective must be one of"),
    (lambda t, u: float("nan"), "returned nan"),
    (lambda t, u: "small", "must return a real number"),
])
def test_bad_objectives(square_orbit, objective, message):
    with pytest.raises(ArgumentError, match=message):
        optimize(square_orbit, objective, OptimalOptions(spare=1))


def test_bad_options_and_inputs(square_orbit):
    with pytest.raises(ArgumentError, match="basis must be"):
        OptimalOptions(basis="chebyshev")
    with pytest.raises(ParameterError, match="spare"):
        OptimalOptions(spare=-1)
    with pytest.raises(ArgumentError, match="square must be a Maneuver"):
        optimize("orbit")


def test_limits_that_leave_no_feasible_design_raise(square_orbit):
    tight = square_orbit.robot.with_parameters(u_max=5.0)  # the orbit needs about 20 m/s^2 at least
    square = periodic_orbit(tight)
    with pytest.raises(DesignError, match="orbit|limit|converge"):
        optimize(square, "effort", OptimalOptions(spare=4, max_iter=40))


@pytest.mark.long
def test_optimised_sequence_runs_in_closed_loop_to_the_hanging_rest():
    """Every phase re-optimised (effort), stabilised by its TV-LQR, simulated at 1 kHz with the force input."""
    from tripend_pin.closed_loop import run_sequence
    from tripend_pin.design import full_sequence

    robot = CartPendulum.default()
    seq = full_sequence(robot, cycles=1, objective="effort")
    assert all(p.maneuver.settings["objective"] == "effort" for p in seq.phases)
    assert max(seq.junction_errors()) < 1e-9
    for phase in seq.phases:
        m = phase.maneuver
        assert m.stats["objective"] < m.stats["square_objective"] and m.verify().boundary_error <= 1e-6
    run = run_sequence(robot, seq, rate=1000.0)
    assert run.result.success and run.final_error < 1e-3


@pytest.mark.long
def test_cli_designs_an_optimal_orbit(tmp_path, capsys):
    from tripend_pin import trajio
    from tripend_pin.cli import main

    assert main(["design", "periodic", "--objective", "effort", "-o", str(tmp_path / "o.npz")]) == 0
    m = trajio.load(tmp_path / "o.npz")
    assert m.settings["objective"] == "effort" and m.stats["objective"] <= 100.0
