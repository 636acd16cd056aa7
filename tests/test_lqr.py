"""Riccati solvers, balancing LQR and TV-LQR against closed forms and independent integrators."""

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from tripend_pin import ArgumentError, ControlError, ParameterError, ShapeError
from tripend_pin.control import BalancingLQR, lqr, reference_weights, tvlqr
from tripend_pin.control.riccati import care, monodromy, periodic_riccati, riccati_backward


class Trajectory:
    """A manoeuvre built in the test: samples of x*(t), u*(t) interpolated linearly on a fine grid."""

    def __init__(self, robot, t, X, U, periodic=False):
        self.robot, self._t, self._X, self._U = robot, t, X, U
        self.duration, self.periodic = float(t[-1]), periodic

    def states(self, ts):
        return np.array([np.interp(ts, self._t, col) for col in self._X.T]).T

    def controls(self, ts):
        return np.interp(ts, self._t, self._U)

    def state(self, t):
        return self.states(np.array([t]))[0]

    def control(self, t):
        return float(self.controls(np.array([t]))[0])


class Constant(Trajectory):
    def __init__(self, robot, x, duration, periodic=False):
        super().__init__(robot, np.array([0.0, duration]), np.array([x, x]), np.zeros(2), periodic)


# ----------------------------------------------------------------------------- weights and CARE
def test_weights_are_validated():
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])
    # bad weights are the caller's mistake; ControlError only for a Riccati equation without solution
    with pytest.raises(ParameterError, match="positive semidefinite"):
        lqr(A, B, np.diag([1.0, -1.0]), 1.0)
    with pytest.raises(ParameterError, match="positive definite"):
        lqr(A, B, np.eye(2), 0.0)
    with pytest.raises(ParameterError, match="symmetric"):
        lqr(A, B, np.array([[1.0, 0.5], [0.0, 1.0]]), 1.0)
    with pytest.raises(ShapeError, match="shape"):
        lqr(A, B, np.eye(3), 1.0)
    with pytest.raises(ControlError, match="stabilising"):  # uncontrollable unstable mode
        lqr(np.diag([1.0, -1.0]), np.array([[0.0], [1.0]]), np.eye(2), 1.0)


def test_lqr_double_integrator_closed_form():
    # x'' = u, Q = I, R = 1: X = [[sqrt3, 1], [1, sqrt3]], K = [1, sqrt3]
    sol = lqr([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], np.eye(2), 1.0)
    s3 = np.sqrt(3.0)
    np.testing.assert_allclose(sol.X, [[s3, 1.0], [1.0, s3]], rtol=1e-10)
    np.testing.assert_allclose(sol.K, [[1.0, s3]], rtol=1e-10)
    np.testing.assert_allclose(np.sort_complex(sol.eigenvalues), np.sort_complex(np.roots([1.0, s3, 1.0])), rtol=1e-10)


def test_reference_weights_are_the_notebook_weights_in_our_order():
    Q, R = reference_weights(3)
    # notebook order (th1..3, th1..3', x_c, x_c') -> ours (x_c, th1..3, x_c', th1..3')
    notebook = 0.1 * np.array([0.1, 0.1, 10, 0, 0, 0, 10, 1])
    perm = [6, 0, 1, 2, 7, 3, 4, 5]
    np.testing.assert_allclose(np.diag(Q), notebook[perm])
    np.testing.assert_allclose(R, [[1.0]])


# ----------------------------------------------------------------------------- differential Riccati
def test_scalar_riccati_matches_closed_form():
    a, b, q, r, tf, N = 0.7, 1.3, 2.0, 0.5, 2.0, 400
    c, beta = b * b / r, np.sqrt(a * a + (b * b / r) * q)
    A = np.full((2 * N + 1, 1, 1), a)
    B = np.full((2 * N + 1, 1, 1), b)
    X = riccati_backward(A, B, np.array([[q]]), np.array([[r]]), tf / N, np.zeros((1, 1)))[:, 0, 0]
    s = tf - np.linspace(0.0, tf, N + 1)  # time to go
    e = np.exp(2 * beta * s)
    exact = q * (e - 1) / ((beta - a) * e + (beta + a))
    np.testing.assert_allclose(X, exact, rtol=1e-9, atol=1e-12)
    assert abs(exact[0] - (a + beta) / c) < 1e-3  # long horizon -> the CARE root


def test_riccati_of_a_time_varying_manoeuvre_matches_solve_ivp(robot):
    """Eq. 2.18 along a genuinely time-varying trajectory vs an adaptive integrator on A(t), B(t)."""
    T = 0.6
    u_of = lambda t: 4.0 * np.sin(2 * np.pi * t / T)  # noqa: E731
    x0 = robot.hanging_state()
    x0[1:4] += [0.3, -0.2, 0.1]
    sol = solve_ivp(lambda t, x: robot.dynamics(x, u_of(t)), (0, T), x0, rtol=1e-12, atol=1e-12, dense_output=True)
    ts = np.linspace(0, T, 2401)
    man = Trajectory(robot, ts, sol.sol(ts).T, u_of(ts))
    Q, R = np.diag([1.0, 2, 3, 4, 0.1, 0.2, 0.3, 0.4]), np.array([[0.5]])
    ctl = tvlqr(robot, man, Q=Q, R=R, terminal="zero", dt=2e-3)

    def rhs(t, xv):
        X = xv.reshape(8, 8)
        A, B = robot.linearize(man.state(t), man.control(t))
        return -(X @ A + A.T @ X - X @ B @ np.linalg.solve(R, B.T @ X) + Q).ravel()

    ref = solve_ivp(rhs, (T, 0.0), np.zeros(64), rtol=1e-10, atol=1e-12, t_eval=ctl.times[::-1], max_step=1e-3)
    Xref = ref.y.T[::-1].reshape(-1, 8, 8)
    assert np.max(np.abs(ctl.riccati - Xref)) < 1e-5 * np.max(np.abs(Xref))
    # gains K = R^-1 B^T X on the grid
    A0, B0 = robot.linearize(man.state(0.0), man.control(0.0))
    np.testing.assert_allclose(ctl.gain(0.0), np.linalg.solve(R, B0.T @ Xref[0]), rtol=1e-5, atol=1e-8)


def test_gain_interpolation_is_cubic_accurate(robot):
    """K(t) between grid points vs the gains of a Riccati solved on a grid twice as fine."""
    T = 0.5
    ts = np.linspace(0, T, 501)
    u = 3.0 * np.cos(2 * np.pi * ts / T)
    x0 = robot.hanging_state()
    sol = solve_ivp(lambda t, x: robot.dynamics(x, 3.0 * np.cos(2 * np.pi * t / T)), (0, T), x0,
                    rtol=1e-12, atol=1e-12, t_eval=ts)
    man = Trajectory(robot, ts, sol.y.T, u)
    coarse = tvlqr(robot, man, terminal="zero", dt=2e-3)
    fine = tvlqr(robot, man, terminal="zero", dt=1e-3)
    mid = fine.times[1::2]
    Kc = np.array([coarse.gain(t)[0] for t in mid])
    scale = np.max(np.abs(fine.gains))
    assert np.max(np.abs(Kc - fine.gains[1::2])) < 1e-4 * scale


# ----------------------------------------------------------------------------- equilibrium checks
def test_care_terminal_is_a_fixed_point_and_matches_balancing(robot):
    bal = BalancingLQR(robot)
    ctl = tvlqr(robot, Constant(robot, robot.upright_state(), 1.0), terminal="care")
    assert np.max(np.abs(ctl.riccati - bal.X)) < 1e-10 * np.max(np.abs(bal.X))
    np.testing.assert_allclose(ctl.gain(0.37), bal.K, rtol=1e-9)
    assert np.all(bal.eigenvalues.real < 0)


def test_periodic_riccati_and_floquet_of_a_constant_system(robot):
    """A time-invariant 'orbit': the periodic solution is the CARE one, multipliers are exp(eig T)."""
    T = 0.8
    bal = BalancingLQR(robot)
    ctl = tvlqr(robot, Constant(robot, robot.upright_state(), T, periodic=True))
    assert ctl.riccati_converged and ctl.riccati_changes[-1] < 1e-8
    assert np.max(np.abs(ctl.riccati - bal.X)) < 1e-7 * np.max(np.abs(bal.X))
    closed = np.sort(np.abs(ctl.floquet_multipliers()))
    np.testing.assert_allclose(closed, np.sort(np.abs(np.exp(bal.eigenvalues * T))), rtol=1e-6, atol=1e-12)
    open_ = np.sort(np.abs(ctl.open_loop_floquet_multipliers()))
    np.testing.assert_allclose(open_, np.sort(np.abs(np.linalg.eigvals(scipy.linalg.expm(bal.A * T)))), rtol=1e-6,
                               atol=1e-12)


def test_monodromy_of_a_periodic_scalar_system():
    # x' = (a0 + a1 cos(2 pi t / T)) x: multiplier exp(a0 T) exactly
    a0, a1, T, N = -0.4, 3.0, 1.3, 500
    t = np.linspace(0, T, 2 * N + 1)
    A = (a0 + a1 * np.cos(2 * np.pi * t / T)).reshape(-1, 1, 1)
    assert abs(monodromy(A, T / N)[0, 0] - np.exp(a0 * T)) < 1e-10


def test_periodic_riccati_satisfies_the_equation_and_is_periodic():
    a0, a1, T, N, b, q, r = 0.5, 2.0, 1.0, 1000, 1.0, 1.0, 1.0
    t = np.linspace(0, T, 2 * N + 1)
    A = (a0 + a1 * np.sin(2 * np.pi * t / T)).reshape(-1, 1, 1)
    B = np.full_like(A, b)
    sol = periodic_riccati(A, B, np.array([[q]]), np.array([[r]]), T / N)
    X = sol.X[:, 0, 0]
    assert sol.converged and sol.n_periods >= 12 and np.isnan(sol.changes[0])
    assert abs(X[0] - X[-1]) < 1e-8 * X[0]
    h, a = T / N, A[::2, 0, 0]
    dX = np.gradient(X, h, edge_order=2)
    resid = dX + 2 * a * X - X * X * b * b / r + q
    assert np.max(np.abs(resid[2:-2])) < 1e-4 * np.max(np.abs(2 * a * X))


# ----------------------------------------------------------------------------- control laws
def test_sign_convention_and_angle_wrapping(robot, rng):
    bal = BalancingLQR(robot)
    e = 0.01 * rng.standard_normal(8)
    assert bal.acceleration(0.0, e) == pytest.approx(float(-bal.K[0] @ e), rel=1e-12)
    # a link that made one more turn is at zero error
    x = e.copy()
    x[3] += 2 * np.pi
    assert bal.acceleration(0.0, x) == pytest.approx(bal.acceleration(0.0, e), rel=1e-9)
    # force through the controller's own model
    assert bal.force(0.0, e) == pytest.approx(robot.cart_force(e, bal.acceleration(0.0, e)), rel=1e-10)
    # the closed-loop linearisation with u = -K x is stable (the report's literal eq. 2.20 + 2.21 is not)
    assert np.max(np.linalg.eigvals(bal.A - bal.B @ bal.K).real) < 0
    assert np.max(np.linalg.eigvals(bal.A + bal.B @ bal.K).real) > 0


def test_cart_reference_of_balancing_lqr(robot):
    ref = lambda t: (0.1 * np.sin(t), 0.1 * np.cos(t), -0.1 * np.sin(t))  # noqa: E731
    bal = BalancingLQR(robot, reference=ref)
    x = robot.upright_state(0.1 * np.sin(0.3))
    x[robot.nq] = 0.1 * np.cos(0.3)
    assert bal.acceleration(0.3, x) == pytest.approx(-0.1 * np.sin(0.3), abs=1e-12)
    np.testing.assert_allclose(bal.reference_state(0.3), x)


def test_tvlqr_rejects_bad_arguments(robot):
    man = Constant(robot, robot.upright_state(), 1.0)
    with pytest.raises(ArgumentError, match="terminal"):
        tvlqr(robot, man, terminal="bogus")
    with pytest.raises(ParameterError, match="positive semidefinite"):
        tvlqr(robot, man, Q=-np.eye(8))
    with pytest.raises(ArgumentError, match="periodic"):
        tvlqr(robot, man).floquet_multipliers()
    with pytest.raises(ArgumentError, match="maneuver must have"):
        tvlqr(robot, object())


def test_care_function_residual(robot):
    A, B = robot.linearize(robot.upright_state(), 0.0)
    Q, R = reference_weights(3)
    X = care(A, B, Q, R)
    res = X @ A + A.T @ X - X @ B @ np.linalg.solve(R, B.T @ X) + Q
    assert np.max(np.abs(res)) < 1e-8 * np.max(np.abs(X))


# ----------------------------------------------------------------------------- the report's orbit
@pytest.fixture(scope="module")
def orbit_controller(robot):
    from tripend_pin.design.catalog import periodic_orbit

    orbit = periodic_orbit(robot)
    assert orbit.success
    return orbit, tvlqr(robot, orbit)


def test_orbit_floquet_certificate(orbit_controller):
    orbit, ctl = orbit_controller
    assert ctl.periodic and ctl.riccati_converged and ctl.riccati_changes[-1] < 1e-8
    closed, open_ = ctl.floquet_multipliers(), ctl.open_loop_floquet_multipliers()
    assert np.max(np.abs(closed)) < 0.6  # measured 0.452
    assert np.max(np.abs(open_)) > 10.0  # measured 3.0e5
    # the periodic gain is periodic and the reference repeats with one more turn of the top link
    np.testing.assert_allclose(ctl.gains[0], ctl.gains[-1], rtol=1e-6, atol=1e-6 * np.max(np.abs(ctl.gains)))
    shift = np.zeros(8)
    shift[3] = 2 * np.pi
    np.testing.assert_allclose(ctl.reference_state(0.3 + 2 * orbit.duration), ctl.reference_state(0.3) + 2 * shift,
                               atol=1e-9)


def test_orbit_periodicity_error(robot, orbit_controller):
    """Fig. 2.3b: one more Riccati period changes the converged gains by nothing, unconverged ones by a lot."""
    orbit, ctl = orbit_controller
    times, err = ctl.periodicity_error()
    assert times.shape == (ctl.times.size,) and err.shape == ctl.gains.shape
    np.testing.assert_array_equal(times, ctl.times)
    assert np.max(np.abs(err)) < 1e-6 * np.max(np.abs(ctl.gains))  # measured 3.7e-11
    # two passes from X(T) = 0 only (the second change, 0.77, is below tol = 1): far from periodic
    rough = tvlqr(robot, orbit, periods=1, extra_periods=0, tol=1.0)
    assert rough.riccati_changes.size == 2 and not np.isnan(rough.riccati_changes[-1])
    _, rough_err = rough.periodicity_error()
    assert np.max(np.abs(rough_err)) > 1e-2 * np.max(np.abs(rough.gains))  # measured 0.095
    # the error is the gain change of a controller iterated one pass further (built independently)
    further = tvlqr(robot, orbit, periods=3, extra_periods=0, tol=1.0)
    assert further.riccati_changes.size == 3
    np.testing.assert_allclose(rough_err, further.gains - rough.gains, rtol=0, atol=1e-9 * np.max(np.abs(rough.gains)))
    # non-periodic manoeuvres have no periodicity error
    with pytest.raises(ArgumentError, match="periodicity_error is defined for periodic manoeuvres only"):
        tvlqr(robot, orbit, periodic=False).periodicity_error()


@pytest.mark.parametrize("delta", [0.05, -0.05])
def test_orbit_nonlinear_closed_loop_converges(robot, orbit_controller, delta):
    from tripend_pin.simulate import simulate

    orbit, ctl = orbit_controller
    x0 = orbit.state(0.0)
    x0[1:4] += delta
    res = simulate(robot, ctl, x0, 5 * orbit.duration)
    assert res.success, res.message
    assert np.max(np.abs(res.final_error[1:4])) < 1e-3
    # the top link made 5 turns: it ends near 10 pi (not merely at an equivalent angle)
    assert abs(res.x[-1, 3] - 10 * np.pi) < 1e-3
    assert np.max(np.abs(res.x[-1, 1:3])) < 1e-3


def test_one_tvlqr_serves_many_threads_with_the_serial_results(robot):
    """The controller is shareable: concurrent evaluations give exactly the serial ones."""
    from concurrent.futures import ThreadPoolExecutor
    from pathlib import Path

    from tripend_pin import trajio

    orbit = trajio.load(Path(__file__).resolve().parent.parent / "trajectories" / "periodic.npz")
    ctl = tvlqr(robot, orbit)
    rng = np.random.default_rng(3)
    ts = rng.uniform(0.0, 3 * orbit.duration, 4000)
    xs = orbit.states(ts % orbit.duration) + rng.normal(0.0, 0.05, (ts.size, robot.nx))
    serial = [(ctl.acceleration(t, x), ctl.force(t, x)) for t, x in zip(ts, xs)]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda tx: (ctl.acceleration(*tx), ctl.force(*tx)), zip(ts, xs)))
    assert threaded == serial
