"""Simulated sensors: quantisation, relative angles, noise, delay line; the dirty derivative."""

import math

import numpy as np
import pytest

from tripend_pin import ArgumentError, CartPendulum, NonFiniteError, ParameterError, ShapeError
from tripend_pin.sensors import RIG_SENSORS, DirtyDerivative, Sensors


@pytest.fixture(scope="module")
def robot():
    return CartPendulum.default()


def hand_relative(robot, q):
    """phi_i = s_i ((theta_i - phi0_i) - (theta_{i-1} - phi0_{i-1})), written out (theta_0 = phi0_0 = 0)."""
    s, phi0 = robot.signs, robot.phi
    out = [q[0]]
    prev = 0.0
    for i in range(robot.n_links):
        cur = q[1 + i] - phi0[i]
        out.append(s[i] * (cur - prev))
        prev = cur
    return np.array(out)


def test_reading_is_cart_position_and_relative_angles_rounded_to_the_grid(robot):
    x = robot.upright_state()
    x[:4] = [0.123456789, 0.3, 0.5 + 2 * np.pi, -0.2]  # the middle link has made a turn: multi-turn counter
    x[4:] = [1.0, 2.0, 3.0, 4.0]
    exact = Sensors().exact(robot, x)
    np.testing.assert_allclose(exact, hand_relative(robot, x[:4]), atol=1e-15)
    np.testing.assert_allclose(exact, robot.to_relative(x[:4]), atol=1e-15)
    y = Sensors().measure(robot, x)
    step = 2 * np.pi / 4096
    assert y[0] == pytest.approx(0.12346, abs=1e-15)  # 10 um grid, nearest
    for i in range(1, 4):
        counts = round(exact[i] / step)
        assert y[i] == pytest.approx(counts * step, abs=1e-15)
        assert abs(y[i] - exact[i]) <= step / 2 + 1e-15
    # positions alone give the same reading
    np.testing.assert_array_equal(Sensors().measure(robot, x[:4]), y)


def test_grids_per_joint_and_exact_sensors(robot):
    s = Sensors(counts=(1000, 2000, 4000), cart_resolution=None)
    np.testing.assert_allclose(s.steps(robot), [0.0, 2 * np.pi / 1000, 2 * np.pi / 2000, 2 * np.pi / 4000])
    y = s.quantize(robot, [0.1234567, 0.0031, 0.0031, 0.0031])
    assert y[0] == 0.1234567  # exact cart
    assert y[1] == pytest.approx(2 * np.pi / 1000 * round(0.0031 / (2 * np.pi / 1000)))
    exact = Sensors(counts=None, cart_resolution=None)
    x = robot.upright_state()
    x[1:4] = [0.1, 0.2, 0.3]
    np.testing.assert_array_equal(exact.measure(robot, x), exact.exact(robot, x))
    # quantisation variance step^2 / 12 plus noise^2
    v = Sensors(noise=1e-3).variance(robot)
    np.testing.assert_allclose(v, np.array([1e-5, *[2 * np.pi / 4096] * 3]) ** 2 / 12 + 1e-6)


def test_delay_line_returns_the_reading_taken_delay_samples_ago(robot):
    states = []
    for k in range(6):
        x = robot.upright_state(0.001 * k)
        states.append(x)
    for delay in (0, 1, 3):
        ch = Sensors(delay=delay, cart_resolution=None).channel(robot)
        out = [ch.read(x)[0] for x in states]
        expected = [0.001 * max(0, k - delay) for k in range(6)]
        np.testing.assert_allclose(out, expected, atol=1e-15)
    assert RIG_SENSORS.delay == 1 and RIG_SENSORS.counts == 4096 and RIG_SENSORS.cart_resolution == 1e-5


def test_noise_is_seeded_per_channel_and_has_its_std(robot):
    s = Sensors(counts=None, cart_resolution=None, noise=(1e-3, 2e-3, 0.0, 0.0), delay=0, seed=7)
    x = robot.upright_state()
    a = np.array([s.channel(robot).read(x) for _ in range(3)])
    assert np.all(a == a[0])  # every channel starts the same generator
    ch = s.channel(robot)
    Y = np.array([ch.read(x) for _ in range(4000)])
    assert np.std(Y[:, 0]) == pytest.approx(1e-3, rel=0.05)
    assert np.std(Y[:, 1]) == pytest.approx(2e-3, rel=0.05)
    assert np.all(Y[:, 2:] == 0.0)
    other = Sensors(counts=None, cart_resolution=None, noise=1e-3, delay=0, seed=8).channel(robot).read(x)
    assert other[0] != Y[0, 0]


@pytest.mark.parametrize("sensors", [RIG_SENSORS, Sensors(delay=0), Sensors(delay=3, noise=1e-3, seed=4),
                                     Sensors(counts=None, cart_resolution=None, delay=2)])
def test_readings_at_once_are_the_readings_one_by_one(robot, sensors):
    X = np.random.default_rng(0).uniform(-4.0, 4.0, (300, robot.nx))
    one, many = sensors.channel(robot), sensors.channel(robot)
    ref = np.array([one.read(x).copy() for x in X])
    got = np.vstack([many.read_many(X[:1]), many.read_many(X[1:7]), many.read_many(X[7:])])
    assert np.array_equal(got, ref)  # the same noise draws, grids and delay line
    assert np.array_equal(many.read(X[5]), one.read(X[5]))  # and the channel goes on alike
    assert many.read_many(X[:0]).shape == (0, robot.nq)


def test_dirty_derivative_closed_form_on_a_ramp(robot):
    dt, w, v = 1e-3, 60.0, 0.5
    dd = DirtyDerivative(robot, dt, w)
    dd.reset(robot.upright_state())
    r = 1.0 / (1.0 + w * dt)
    for k in range(1, 50):
        x = dd.update([v * k * dt, 0.0, 0.0, 0.0])
        assert x[0] == pytest.approx(v * k * dt)
        assert x[4] == pytest.approx(v * (1 - r**k), rel=1e-12)
    # the reading is mapped to absolute angles
    x_true = robot.upright_state()
    x_true[1:4] = [0.1, 0.3, -0.2]
    x = dd.update(robot.to_relative(x_true[:4]))
    np.testing.assert_allclose(x[:4], x_true[:4], atol=1e-14)


def test_bad_sensor_settings_raise_named_errors(robot):
    with pytest.raises(ParameterError, match="counts"):
        Sensors(counts=2)
    with pytest.raises(ParameterError, match="counts"):
        Sensors(counts=4096.5)
    with pytest.raises(ParameterError, match="cart_resolution"):
        Sensors(cart_resolution=-1e-5)
    with pytest.raises(ParameterError, match="delay"):
        Sensors(delay=-1)
    with pytest.raises(ParameterError, match="delay"):
        Sensors(delay=1.5)
    with pytest.raises(ParameterError, match="noise"):
        Sensors(noise=-1.0)
    with pytest.raises(ShapeError, match="noise"):
        Sensors(noise="loud")
    with pytest.raises(ArgumentError, match="seed"):
        Sensors(seed=-3)
    with pytest.raises(ShapeError, match="counts has 2 entries"):
        Sensors(counts=(4096, 4096)).steps(robot)
    with pytest.raises(ShapeError, match="noise"):
        Sensors(noise=(1.0, 2.0)).channel(robot)
    with pytest.raises(ArgumentError, match="robot must be a CartPendulum"):
        Sensors().measure("robot", np.zeros(8))
    with pytest.raises(ShapeError, match="x must have shape"):
        Sensors().measure(robot, np.zeros(5))
    with pytest.raises(NonFiniteError):
        Sensors().measure(robot, [math.nan] * 8)
    with pytest.raises(ParameterError, match="bandwidth"):
        DirtyDerivative(robot, 1e-3, 0.0)
    with pytest.raises(ShapeError, match="y"):
        DirtyDerivative(robot).update([1.0, 2.0])
