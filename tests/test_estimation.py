"""State estimation: EKF step and Jacobian, Kalman algebra, delay; closed loops through quantised sensors."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tripend_pin import (
    ArgumentError,
    CartPendulum,
    ControlError,
    NonFiniteError,
    ParameterError,
    Parameters,
    ShapeError,
)
from tripend_pin.estimation import EKF, DirtyDerivative, Estimator, LinearKF, process_covariance
from tripend_pin.sensors import RIG_SENSORS, Sensors
from tripend_pin.simulate import simulate

FAST = np.array([0.3, 2.0, 0.5, -1.0, 0.3, 3.0, -5.0, 12.0])  # a state as fast as the orbit's


@pytest.fixture(scope="module")
def robot():
    return CartPendulum.default()


@pytest.fixture(scope="module")
def orbit_loop(robot):
    from tripend_pin.control import tvlqr
    from tripend_pin.design.catalog import periodic_orbit

    orbit = periodic_orbit(robot)
    return orbit, tvlqr(robot, orbit)


def own_plant(seed, spread=0.04):
    """A plant not in the package: the parameters the orbit tolerates changed by up to 4 % (seeded)."""
    p = Parameters.preset("adjusted")
    rng = np.random.default_rng(seed)

    def scaled(key, links):
        return tuple(v * (1 + spread * rng.uniform(-1, 1)) if i in links else v for i, v in enumerate(getattr(p, key)))

    change = dict(m=scaled("m", (0, 1)), J=scaled("J", (0, 1)), a=scaled("a", (0, 1)), d=scaled("d", (0, 1, 2)),
                  m0=p.m0 * (1 + spread * rng.uniform(-1, 1)), d0=p.d0 * (1 + spread * rng.uniform(-1, 1)))
    return CartPendulum.from_parameters(p.replace(**change))


def flow(robot, input, x, u, dt=1e-3):
    fn = robot.dynamics if input == "acceleration" else robot.dynamics_force
    return solve_ivp(lambda t, z: fn(z, u), (0, dt), x, rtol=1e-12, atol=1e-13).y[:, -1]


@pytest.mark.parametrize("input", ["acceleration", "force"])
def test_prediction_step_and_jacobian_against_the_flow(robot, input):
    ekf = EKF(robot, input=input)
    x_next, F = ekf.transition(FAST, 2.0)
    assert np.max(np.abs(x_next - flow(robot, input, FAST, 2.0))) < 2e-6  # measured 7.7e-7 / 1.1e-6
    h = 1e-6
    J = np.empty((8, 8))
    for j in range(8):
        d = np.zeros(8)
        d[j] = h
        J[:, j] = (flow(robot, input, FAST + d, 2.0) - flow(robot, input, FAST - d, 2.0)) / (2 * h)
    # F = I + dt A + (dt A)^2 / 2 leaves out dt^2/2 (dA/dx) f: about 1 % of F - I at this speed
    assert np.max(np.abs(F - J)) < 3e-4  # measured 2.1e-4 / 1.9e-4
    assert np.max(np.abs(F - J)) < 0.015 * np.max(np.abs(J - np.eye(8)))
    # the continuous Jacobian inside F is the analytic one (model.linearize / linearize_force)
    A = (robot.linearize(FAST, 2.0) if input == "acceleration" else robot.linearize_force(FAST, 2.0))[0]
    np.testing.assert_allclose(F, np.eye(8) + 1e-3 * A + (1e-3 * A) @ (1e-3 * A) / 2, atol=1e-13)


def test_update_is_the_kalman_correction_written_out(robot):
    """delay 0: x+ = f(x), P- = F P F^T + Q, K = P- H^T (H P- H^T + R)^-1 with H = [T^-1, 0]."""
    ekf = EKF(robot, delay=0)
    ekf.reset(FAST)
    x_pred, F = ekf.transition(FAST, 1.5)
    y = robot.to_relative(x_pred[:4]) + np.array([1e-5, 2e-3, -1e-3, 5e-4])
    out = ekf.update(y, 1.5)
    H = np.hstack([np.linalg.inv(robot.maps.T), np.zeros((4, 4))])
    Pm = F @ ekf.P0 @ F.T + ekf.Q
    K = Pm @ H.T @ np.linalg.inv(H @ Pm @ H.T + ekf.R)
    x_ref = x_pred + K @ (y - robot.to_relative(x_pred[:4]))
    np.testing.assert_allclose(out, x_ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(ekf.P, (np.eye(8) - K @ H) @ Pm, rtol=1e-8, atol=1e-14)
    assert out[1] != x_pred[1]  # the reading moved the estimate


def test_one_sample_delay_corrects_the_old_state_and_predicts(robot):
    """delay 1: the first reading is of x0, the estimate returned is one step ahead of the corrected one."""
    ekf = EKF(robot)  # default delay 1 (Sensors' default)
    assert ekf.delay == RIG_SENSORS.delay == 1
    ekf.reset(FAST)
    y0 = robot.to_relative(FAST[:4])
    out = ekf.update(y0, 2.0)
    np.testing.assert_allclose(out, ekf.transition(ekf.x, 2.0)[0], atol=1e-14)
    assert np.max(np.abs(ekf.x - FAST)) < 1e-6  # a reading of x0 itself hardly moves x0
    # the next update predicts the corrected state over the first input, corrects with the reading of x1
    x1 = flow(robot, "acceleration", FAST, 2.0)
    x_prior, F = ekf.transition(ekf.x, 2.0)
    P_prior = F @ ekf.P @ F.T + ekf.Q
    out2 = ekf.update(robot.to_relative(x1[:4]), -1.0)
    H = np.hstack([np.linalg.inv(robot.maps.T), np.zeros((4, 4))])
    K = P_prior @ H.T @ np.linalg.inv(H @ P_prior @ H.T + ekf.R)
    x_corr = x_prior + K @ (robot.to_relative(x1[:4]) - H @ x_prior + H @ np.r_[0.0, robot.phi, np.zeros(4)])
    np.testing.assert_allclose(ekf.x, x_corr, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(out2, ekf.transition(x_corr, -1.0)[0], rtol=1e-10, atol=1e-12)


def test_linear_kf_is_exact_on_the_linearised_model(robot):
    lkf = LinearKF(robot, delay=0)
    A, B = robot.linearize(robot.upright_state(), 0.0)
    x = robot.upright_state()
    x[1:4] = [1e-3, -2e-3, 1e-3]
    x_next, F = lkf.transition(x, 0.5)
    ref = solve_ivp(lambda t, z: A @ z + B[:, 0] * 0.5, (0, 1e-3), x, rtol=1e-12, atol=1e-14).y[:, -1]
    np.testing.assert_allclose(x_next, ref, atol=1e-12)
    assert isinstance(lkf, Estimator) and isinstance(EKF(robot), Estimator)
    assert isinstance(DirtyDerivative(robot), Estimator)


def test_ekf_keeps_the_orbit_where_the_dirty_derivative_loses_it(robot, orbit_loop):
    orbit, ctl = orbit_loop
    T = orbit.duration
    plant = own_plant(0)
    x0 = orbit.state(0.0)
    x0[1:4] += 0.01
    truth = simulate(plant, ctl, x0, 3 * T, input="acceleration")
    assert truth.success and truth.max_angle_error < 0.03  # measured 0.0143: the plant is within reach
    res = simulate(plant, ctl, x0, 3 * T, input="acceleration", sensors=RIG_SENSORS, estimator=EKF(robot))
    assert res.success, res.message
    last = res.t >= res.t[-1] - T - 1e-9
    assert np.max(np.abs(res.error[last, 1:4])) < 0.03  # measured 0.0171 (true state: 0.0143)
    e = res.estimation_error
    assert np.max(np.abs(e[:, 1:4])) < 2e-3  # measured 8.7e-4 (half a count is 7.7e-4)
    assert np.sqrt(np.mean(e[:, 5:] ** 2)) < 0.015  # measured 0.0070 rad/s
    assert np.max(np.abs(e[:, 5:])) < 0.2
    assert res.has_estimate and res.x_hat.shape == res.x.shape
    for w in (30.0, 60.0, 120.0):
        dd = simulate(plant, ctl, x0, 3 * T, input="acceleration", sensors=RIG_SENSORS,
                      estimator=DirtyDerivative(robot, 1e-3, w))
        assert not dd.success and dd.t[-1] < 0.7  # measured 0.608, 0.592, 0.651 s: track end
        assert dd.events[-1].kind == "track_end"


def test_ceic_balances_on_the_ekf_with_force_input(robot):
    from tripend_pin.control import CEIC

    res = simulate(robot, CEIC(robot), robot.upright_state(), 3.0, input="force", sensors=RIG_SENSORS,
                   estimator=EKF(robot, input="force"))
    assert res.success, res.message
    assert np.max(np.abs(res.x[:, 1:4])) < 0.1  # measured 0.076 over 8 s (true state: 0.068)
    assert np.sqrt(np.mean(res.estimation_error[:, 5:] ** 2)) < 0.03  # measured 0.012 rad/s


def test_simulate_without_sensors_records_no_estimate(robot):
    from tripend_pin.control import BalancingLQR

    plain = simulate(robot, BalancingLQR(robot), robot.upright_state(), 0.01)
    assert not plain.has_estimate and np.all(np.isnan(plain.x_hat))


def test_accel_std_sets_the_default_process_covariance(robot):
    """accel_std = (cart, links) is process_covariance's std per coordinate (checked written out for one entry)."""
    ekf = EKF(robot, accel_std=(0.05, 1.0))
    np.testing.assert_array_equal(ekf.Q, process_covariance(1e-3, [0.05, 1.0, 1.0, 1.0]))
    assert ekf.Q[7, 7] == pytest.approx(1e-3**2 * 1.0) and ekf.Q[4, 4] == pytest.approx(1e-3**2 * 0.05**2)
    np.testing.assert_array_equal(EKF(robot).Q, process_covariance(1e-3, [0.05, 3.0, 3.0, 3.0]))
    assert np.array_equal(LinearKF(robot, accel_std=(0.05, 1.0)).Q, ekf.Q)
    np.testing.assert_array_equal(EKF(robot, Q=np.ones(8), accel_std=(1.0, 1.0)).Q, np.eye(8))  # Q wins


def test_bad_estimator_inputs_raise_named_errors(robot):
    from tripend_pin.control import BalancingLQR

    with pytest.raises(ArgumentError, match="robot must be a CartPendulum"):
        EKF("robot")
    with pytest.raises(ArgumentError, match="input"):
        EKF(robot, input="torque")
    with pytest.raises(ParameterError, match="dt"):
        EKF(robot, dt=0.0)
    with pytest.raises(ShapeError, match="Q"):
        EKF(robot, Q=np.eye(3))
    with pytest.raises(ParameterError, match="R must be positive definite"):
        EKF(robot, R=np.zeros(4))
    with pytest.raises(ParameterError, match="symmetric"):
        EKF(robot, P0=np.triu(np.ones((8, 8))))
    with pytest.raises(ParameterError, match="delay"):
        EKF(robot, delay=-1)
    with pytest.raises(ArgumentError, match="sensors"):
        EKF(robot, sensors="rig")
    ekf = EKF(robot)
    ekf.reset(robot.upright_state())
    with pytest.raises(ShapeError, match="y"):
        ekf.update(np.zeros(3), 0.0)
    with pytest.raises(NonFiniteError, match="u"):
        ekf.update(np.zeros(4), float("nan"))
    broken = EKF(robot, delay=0)
    broken.reset(robot.upright_state())
    broken.P = -np.eye(8)  # a covariance gone wrong (the attribute is public)
    with pytest.raises(ControlError, match="not positive definite"):
        broken.update(np.zeros(4), 0.0)
    with pytest.raises(ParameterError, match="accel_std"):
        process_covariance(1e-3, [-1.0, 1.0])
    with pytest.raises(ParameterError, match="accel_std must be two numbers"):
        EKF(robot, accel_std=(0.05, -1.0))
    with pytest.raises(ShapeError, match="accel_std"):
        EKF(robot, accel_std=(0.05, 1.0, 1.0))
    ctl, x0 = BalancingLQR(robot), robot.upright_state()
    with pytest.raises(ArgumentError, match="estimator is missing"):
        simulate(robot, ctl, x0, 0.01, sensors=RIG_SENSORS)
    with pytest.raises(ArgumentError, match="sensors is missing"):
        simulate(robot, ctl, x0, 0.01, estimator=ekf)
    with pytest.raises(ArgumentError, match="estimator.input"):
        simulate(robot, ctl, x0, 0.01, input="force", sensors=RIG_SENSORS, estimator=ekf)
    with pytest.raises(ArgumentError, match="estimator.dt"):
        simulate(robot, ctl, x0, 0.01, rate=500.0, input="acceleration", sensors=RIG_SENSORS, estimator=ekf)
    with pytest.raises(ArgumentError, match="rate not None"):
        simulate(robot, ctl, x0, 0.01, rate=None, input="acceleration", sensors=RIG_SENSORS, estimator=ekf)
    with pytest.raises(ArgumentError, match="measurement_noise"):
        simulate(robot, ctl, x0, 0.01, input="acceleration", measurement_noise=1e-3, sensors=RIG_SENSORS,
                 estimator=ekf)
    with pytest.raises(ArgumentError, match="no reset"):
        simulate(robot, ctl, x0, 0.01, input="acceleration", sensors=RIG_SENSORS, estimator=object())
    with pytest.raises(ArgumentError, match="Sensors"):
        simulate(robot, ctl, x0, 0.01, input="acceleration", sensors=(4096, 1e-5), estimator=ekf)
    with pytest.raises(ShapeError, match="counts"):
        simulate(robot, ctl, x0, 0.01, input="acceleration", sensors=Sensors(counts=(4096,)), estimator=ekf)
