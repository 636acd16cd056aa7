"""Closed-loop simulator: integration accuracy, sample-and-hold, limits, guards, noise, impulses."""

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from tripend_pin import ArgumentError, ParameterError, ShapeError
from tripend_pin.control import BalancingLQR
from tripend_pin.simulate import IntegrationSettings, simulate


class Open:
    """Open-loop controller: force f(t) or acceleration a(t), ignoring the state."""

    def __init__(self, f=lambda t: 0.0, a=lambda t: 0.0):
        self.f, self.a = f, a

    def force(self, t, x):
        return self.f(t)

    def acceleration(self, t, x):
        return self.a(t)


def start(robot):
    x0 = robot.upright_state()
    x0[1:4] = [0.1, -0.2, 0.3]
    return x0


def test_free_motion_matches_an_adaptive_integrator(robot):
    x0 = start(robot)
    res = simulate(robot, Open(), x0, 1.0, limits=False)
    ref = solve_ivp(lambda t, x: robot.dynamics_force(x, 0.0), (0, 1.0), x0, rtol=1e-12, atol=1e-12, t_eval=res.t)
    assert res.success and res.t.shape == (1001,) and res.x.shape == (1001, 8)
    err = np.max(np.abs(res.x - ref.y.T))
    assert err < 1e-5
    # fourth order: halving the step divides the error by about 16
    fine = simulate(robot, Open(), x0, 1.0, limits=False, integration=IntegrationSettings(max_step=5e-4))
    assert np.max(np.abs(fine.x - ref.y.T)) < err / 10
    np.testing.assert_allclose(res.force, 0.0)
    # recorded u is the plant's cart acceleration
    np.testing.assert_allclose(res.u[10], robot.dynamics_force(res.x[10], 0.0)[4], rtol=1e-10)


def test_continuous_acceleration_input_matches_an_adaptive_integrator(robot):
    a = lambda t: 2.0 * np.sin(3 * t)  # noqa: E731
    x0 = start(robot)
    res = simulate(robot, Open(a=a), x0, 0.8, rate=None, input="acceleration", limits=False)
    ref = solve_ivp(lambda t, x: robot.dynamics(x, a(t)), (0, 0.8), x0, rtol=1e-12, atol=1e-12, t_eval=res.t)
    assert np.max(np.abs(res.x - ref.y.T)) < 2e-6
    np.testing.assert_allclose(res.u, a(res.t), rtol=1e-12)
    np.testing.assert_allclose(res.force[5], robot.cart_force(res.x[5], res.u[5]), rtol=1e-9)


def test_sample_and_hold_holds_the_first_value_of_each_interval(robot):
    rate, a = 50.0, (lambda t: 3.0 * np.cos(5 * t))
    x0 = robot.hanging_state()
    res = simulate(robot, Open(a=a), x0, 0.4, rate=rate, input="acceleration", limits=False)
    assert res.t.shape == (21,)
    x, xs = x0.copy(), [x0]
    for k in range(20):
        uk = a(k / rate)
        x = solve_ivp(lambda t, z: robot.dynamics(z, uk), (k / rate, (k + 1) / rate), x,  # noqa: B023 (used now)
                      rtol=1e-12, atol=1e-12).y[:, -1]
        xs.append(x)
    assert np.max(np.abs(res.x - np.array(xs))) < 1e-8
    np.testing.assert_allclose(res.u, a(res.t))


def test_energy_is_conserved_without_friction(robot):
    plant = robot.with_parameters(d=(0.0, 0.0, 0.0), d0=0.0)
    res = simulate(plant, Open(), start(plant), 1.0, limits=False)
    E = np.array([plant.energy(x[:4], x[4:]) for x in res.x])
    assert np.max(np.abs(E - E[0])) < 1e-7 * max(1.0, abs(E[0]))


def test_impulse_gives_the_velocity_jump_and_energy_of_the_closed_form(robot):
    plant = robot.with_parameters(d=(0.0, 0.0, 0.0), d0=0.0)
    x0 = plant.hanging_state()
    p = np.array([0.0, 0.05, 0.0, -0.02])
    res = simulate(plant, Open(), x0, 0.01, impulses=[(0.0, p)], limits=False)
    dv = np.linalg.solve(plant.mass_matrix(x0[:4]), p)
    np.testing.assert_allclose(res.x[0, 4:], dv, rtol=1e-12, atol=1e-15)
    E = [plant.energy(x[:4], x[4:]) - plant.energy(x0[:4], x0[4:]) for x in res.x]
    np.testing.assert_allclose(E, 0.5 * p @ dv, rtol=1e-7)
    assert [e.kind for e in res.events] == ["impulse"]
    # an impulse inside a hold interval splits it
    res2 = simulate(plant, Open(), x0, 0.01, impulses=[(0.0035, p)], limits=False)
    assert res2.events[0].time == pytest.approx(0.0035)
    assert np.max(np.abs(res2.x[:4, 4:])) < 1e-15 and np.all(np.abs(res2.x[4, 4:]) > 1e-3)


def test_force_saturation(robot):
    f_max = robot.parameters.f_max
    res = simulate(robot, Open(f=lambda t: 1e6), robot.hanging_state(), 0.01)
    np.testing.assert_allclose(res.force, f_max)
    assert res.saturated.all() and len(res.events_of("saturation")) == 1
    assert res.u[0] == pytest.approx(robot.dynamics_force(robot.hanging_state(), f_max)[4], rel=1e-10)


def test_track_end_stops_the_run(robot):
    # x_c = 5 t^2 reaches x_max = 1 m at t = sqrt(0.2)
    res = simulate(robot, Open(a=lambda t: 10.0), robot.hanging_state(), 2.0, input="acceleration")
    assert not res.success and res.events[-1].kind == "track_end"
    assert res.events[-1].time == pytest.approx(np.sqrt(0.2), abs=1.01e-3)
    assert np.all(np.abs(res.x[:, 0]) <= robot.parameters.x_max)
    assert "track_end" in res.message


def test_runaway_and_nonfinite_guards(robot):
    # without limits the cart speed 90 t passes runaway_speed = 100 m/s at t = 1.111 s
    res = simulate(robot, Open(a=lambda t: 90.0), robot.hanging_state(), 3.0, input="acceleration", limits=False)
    assert res.events[-1].kind == "runaway" and res.events[-1].time == pytest.approx(100 / 90, abs=1.01e-3)
    res = simulate(robot, Open(f=lambda t: np.nan if t > 0.05 else 0.0), robot.hanging_state(), 1.0)
    assert res.events[-1].kind == "nonfinite" and not res.success and res.events[-1].time == pytest.approx(0.051)
    assert res.t[-1] == pytest.approx(0.05) and np.all(np.isfinite(res.x))


def test_noise_is_seeded_and_measurement_noise_does_not_touch_the_plant(robot):
    x0 = start(robot)
    base = simulate(robot, Open(), x0, 0.2, limits=False)
    meas = simulate(robot, Open(), x0, 0.2, limits=False, measurement_noise=0.1, seed=1)
    np.testing.assert_array_equal(base.x, meas.x)  # the open-loop controller ignores the measurement
    a = simulate(robot, Open(), x0, 0.2, limits=False, process_noise=0.5, seed=3)
    b = simulate(robot, Open(), x0, 0.2, limits=False, process_noise=0.5, seed=3)
    c = simulate(robot, Open(), x0, 0.2, limits=False, process_noise=0.5, seed=4)
    np.testing.assert_array_equal(a.x, b.x)
    assert np.max(np.abs(a.x - c.x)) > 1e-6 and np.max(np.abs(a.x - base.x)) > 1e-6


def test_balancing_lqr_closed_loop_and_tracking_error(robot):
    bal = BalancingLQR(robot)
    x0 = robot.upright_state()
    x0[1:4] = [3e-4, -2e-4, 1e-4]
    res = simulate(robot, bal, x0, 2.0, rate=None)
    assert res.success and res.has_reference
    np.testing.assert_allclose(res.error, res.x)  # reference is the origin
    # small deviations follow the linear closed loop exp((A - B K) t) x0
    lin = np.array([scipy.linalg.expm((bal.A - bal.B @ bal.K) * t) @ x0 for t in res.t[::100]])
    assert np.max(np.abs(res.x[::100] - lin)) < 1e-2 * np.max(np.abs(lin))
    acc = simulate(robot, bal, x0, 2.0, rate=None, input="acceleration")
    # nominal model: force input through the controller's model = ideal acceleration input
    assert np.max(np.abs(acc.x - res.x)) < 1e-12
    assert np.isnan(simulate(robot, Open(), x0, 0.01).max_angle_error)


def test_bad_settings_are_rejected(robot):
    x0 = robot.hanging_state()
    with pytest.raises(ArgumentError, match="input"):
        simulate(robot, Open(), x0, 1.0, input="torque")
    with pytest.raises(ArgumentError, match="acceleration"):
        simulate(robot, object(), x0, 1.0, input="acceleration")
    with pytest.raises(ShapeError, match="x0"):
        simulate(robot, Open(), x0[:4], 1.0)
    with pytest.raises(ParameterError, match="process_noise"):
        simulate(robot, Open(), x0, 1.0, process_noise=-1.0)
    with pytest.raises(ArgumentError, match="impulses"):
        simulate(robot, Open(), x0, 1.0, impulses=[1.0])
