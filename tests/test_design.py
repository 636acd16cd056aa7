"""BVP manoeuvre design (report section 2.1, 2.3)."""

import numpy as np
import pytest

from tripend_pin import ArgumentError, CartPendulum, DesignError, ParameterError, Parameters
from tripend_pin.design import design
from tripend_pin.design.bvp import BVPOptions, BVPProblem
from tripend_pin.design.catalog import periodic_orbit, swing_down, swing_up
from tripend_pin.design.series import CartSeries

P_REPORT = np.array([-0.0138, 0.0912, 0.0258, -0.0104, -0.0127, -0.0165])


@pytest.fixture(scope="module")
def orbit():
    return periodic_orbit(CartPendulum.default())


def test_periodic_orbit_reproduces_report(orbit):
    assert orbit.success and orbit.periodic
    assert np.max(np.abs(orbit.p - P_REPORT)) < 5e-4
    ver = orbit.verify()
    assert ver.angle_error < 1e-6 and ver.boundary_error < 1e-6
    feas = orbit.feasibility()
    assert feas.ok, feas.violations
    # figures decoded from the reference notebooks: travel about -0.20 .. +0.14 m, peak acceleration about +29 m/s^2
    assert feas.cart_travel[0] == pytest.approx(-0.20, abs=0.01)
    assert feas.cart_travel[1] == pytest.approx(0.14, abs=0.01)
    assert orbit.u.max() == pytest.approx(29, abs=1.0) and orbit.u.min() == pytest.approx(-20, abs=1.5)


def test_orbit_boundary_states_and_cart(orbit):
    x0, xT = orbit.state(0.0), orbit.state(orbit.duration)
    assert np.allclose(x0, [0, 0, 0, 0, 0, 0, 0, 1.89], atol=1e-12)
    assert np.allclose(xT, [0, 0, 0, 2 * np.pi, 0, 0, 0, 1.89], atol=1e-8)
    # the reference satisfies the internal dynamics: d/dt of the rates equals internal_dynamics
    t = np.linspace(0.05, 1.0, 7)
    h = 1e-5
    robot = orbit.robot
    for ti in t:
        x = orbit.state(ti)
        rate = (orbit.state(ti + h)[5:] - orbit.state(ti - h)[5:]) / (2 * h)
        assert np.allclose(rate, robot.internal_dynamics(x[1:4], x[5:], orbit.control(ti)), atol=1e-5)
    # the cart follows its series: u is the second derivative of x_c
    xc = lambda s: orbit.state(s)[0]  # noqa: E731
    assert (xc(0.3 + h) - 2 * xc(0.3) + xc(0.3 - h)) / h**2 == pytest.approx(orbit.control(0.3), abs=1e-3)


def test_force_is_inverse_dynamics(orbit):
    robot = orbit.robot
    for t in (0.1, 0.5, 0.9):
        x, u, F = orbit.state(t), orbit.control(t), orbit.force(t)
        a = robot.forward_dynamics(x[:4], x[4:], F)
        assert a[0] == pytest.approx(u, abs=1e-9)


@pytest.mark.parametrize("basis", ["sine", "cosine"])
def test_series_boundary_conditions_and_jacobian(basis, rng):
    bc = (0.1, 0.3, -0.2, -0.4) if basis == "sine" else (0.1, 0.0, -0.2, 0.0)
    s = CartSeries(basis, 1.3, 6, *bc)
    p = rng.normal(size=6)
    assert np.allclose(s.evaluate([0, 1.3], p, 0), [bc[0], bc[2]], atol=1e-14)
    assert np.allclose(s.evaluate([0, 1.3], p, 1), [bc[1], bc[3]], atol=1e-13)
    t = np.linspace(0, 1.3, 9)
    h = 1e-6
    G_fd = np.column_stack([(s.evaluate(t, p + h * e, 2) - s.evaluate(t, p - h * e, 2)) / (2 * h) for e in np.eye(6)])
    assert np.allclose(s.acceleration_jacobian(t), G_fd, atol=1e-6)
    v_fd = (s.evaluate(t + h, p, 0) - s.evaluate(t - h, p, 0)) / (2 * h)
    assert np.allclose(s.evaluate(t, p, 1), v_fd, atol=1e-6)
    with pytest.raises(ArgumentError, match="cosine basis"):
        CartSeries("cosine", 1.0, 6, 0.0, 0.5, 0.0, 0.0)


def test_bvp_jacobian_matches_finite_differences(robot, rng):
    s = CartSeries("sine", 1.096, 6)
    prob = BVPProblem(robot, s, np.zeros(6), np.zeros(6))
    t = np.linspace(0, 1.096, 5)
    y = rng.normal(size=(6, 5))
    p = rng.normal(size=6) * 0.05
    df_dy, df_dp = prob.fun_jac(t, y, p)
    h = 1e-6
    for i in range(6):
        e = np.zeros((6, 1))
        e[i] = h
        fd = (prob.fun(t, y + e, p) - prob.fun(t, y - e, p)) / (2 * h)
        assert np.allclose(df_dy[:, i, :], fd, atol=1e-5)
        dp = np.zeros(6)
        dp[i] = h
        fd = (prob.fun(t, y, p + dp) - prob.fun(t, y, p - dp)) / (2 * h)
        assert np.allclose(df_dp[:, i, :], fd, atol=1e-5)


def test_unconverged_design_raises_with_result(robot):
    args = (robot, 0.15, [0, 0, 0], [0, 0, 0], [0, 0, 2 * np.pi], [0, 0, 0])
    with pytest.raises(DesignError, match="did not converge") as info:
        design(*args, options=BVPOptions(max_nodes=300))
    assert info.value.result is not None and not info.value.result.success
    res = design(*args, options=BVPOptions(max_nodes=300, allow_unconverged=True))
    assert not res.success and res.status != 0 and res.message


@pytest.mark.long
def test_experimental_parameters_swapped_through_urdf(tmp_path):
    from tripend_pin import generate_urdf

    path = tmp_path / "experimental.urdf"
    path.write_text(generate_urdf(Parameters.preset("experimental")))
    robot = CartPendulum.from_urdf(path)
    orbit = periodic_orbit(robot)
    assert orbit.success and orbit.verify().boundary_error < 1e-6
    assert not np.allclose(orbit.p, P_REPORT, atol=1e-3)  # another robot, another orbit


@pytest.mark.parametrize("maker", [swing_up, pytest.param(swing_down, marks=pytest.mark.long)],
                         ids=["swing_up", "swing_down"])
def test_swing_maneuvers(robot, maker):
    m = maker(robot)
    assert m.success
    assert m.verify().boundary_error < 1e-5
    assert m.feasibility().ok, m.feasibility().violations
    x0, xT = m.state(0), m.state(m.duration)
    hanging, upright = (x0, xT) if maker is swing_up else (xT, x0)
    assert np.allclose(np.cos(hanging[1:4]), -1, atol=1e-9) and np.allclose(upright, 0, atol=1e-8)


def test_bad_design_inputs(robot):
    # bad arguments are the caller's mistake; DesignError only for a BVP that does not converge
    with pytest.raises(ParameterError, match="duration"):
        design(robot, -1.0, [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match=r"eta0 must have shape \(3,\)"):
        design(robot, 1.0, [0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0])
    with pytest.raises(ParameterError, match="n_params"):
        design(robot, 1.0, [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], n_params=4)
    with pytest.raises(ArgumentError, match="basis"):
        design(robot, 1.0, [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], basis="fourier")
    with pytest.raises(ArgumentError, match="initial must be a Maneuver or a tuple"):
        design(robot, 1.0, [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], initial="previous")


@pytest.mark.long
def test_two_sided_verification_meets_itself_and_fails_a_wrong_feedforward(orbit):
    """``verify_two_sided``: forward from the start and backward from the end meet on the report's orbit;
    a feedforward off by 1e-6 relative (the same boundary states) misses them by far more."""
    from tripend_pin.design.maneuver import Maneuver
    from tripend_pin.design.search import exactness

    two = orbit.verify_two_sided()
    assert two.boundary_error < 1e-9 and two.max_deviation < 1e-6
    assert orbit.verify_two_sided(at=0.3).boundary_error < 1e-9
    nq, X = orbit.robot.nq, orbit.x
    wrong = Maneuver(orbit.robot, orbit.series, orbit.p * (1 + 1e-6), orbit.t, np.c_[X[:, 1:nq], X[:, nq + 1:]],
                     settings={}, stats={}, success=True, status=0, message="perturbed", periodic=True,
                     name="periodic")
    assert wrong.verify_two_sided().boundary_error > 1e-6  # measured 4.1e-6 (and 1e-2 one-sided)
    assert wrong.verify().boundary_error > 1e-6
    ok, err, junction = exactness(orbit)  # well conditioned: the forward integration alone decides
    assert ok and err < 1e-6 and np.isnan(junction)
    with pytest.raises(ParameterError, match="at must be in"):
        orbit.verify_two_sided(at=1.0)
    # the explicit integrator at a tighter tolerance agrees with Radau's end state on this orbit
    assert orbit.verify(rtol=1e-13, method="DOP853").boundary_error < 1e-8
    with pytest.raises(ArgumentError, match="method must be"):
        orbit.verify(method="RK45")
