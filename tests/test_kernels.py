"""The kernel layer (tripend_pin.kernels) against the report's closed forms, finite differences and itself.

Every public kernel is checked against an independent reference: eqs. 1.7-1.10 typed
from the report (tests/closed_form.py), central differences, or momentum balance.
"""

import pickle
import threading

import numpy as np
import pytest

from closed_form import report_terms
from conftest import random_state
from tripend_pin import ArgumentError, CartPendulum, NonFiniteError, Parameters, ShapeError
from tripend_pin.kernels import CoordinateMaps, Kernels


def closed_form_acc(robot, q, v, tau):
    """Absolute accelerations ``M^-1 (e_0 tau - C v - D v - g)`` from eqs. 1.6-1.10."""
    M, C, D, g = report_terms(robot.parameters, q, v)
    rhs = -(C @ v + D @ v + g)
    rhs[0] += tau
    return np.linalg.solve(M, rhs)


def closed_form_cart(robot, q, v, u):
    """``(a, tau)`` for the cart acceleration ``u``: solve ``M a + h = e_0 tau`` with ``a_0 = u``."""
    M, C, D, g = report_terms(robot.parameters, q, v)
    h = C @ v + D @ v + g
    a_links = np.linalg.solve(M[1:, 1:], -(h[1:] + M[1:, 0] * u))
    a = np.concatenate([[u], a_links])
    return a, float(M[0] @ a + h[0])


@pytest.fixture(scope="module")
def ker(robot):
    return robot.kernels()


def test_kernels_is_a_fresh_workspace_on_shared_maps(robot):
    a, b = robot.kernels(), robot.kernels()
    assert isinstance(a, Kernels) and a.data is not b.data and a.maps is b.maps is robot.maps
    assert isinstance(robot.maps, CoordinateMaps)
    assert not robot.maps.T.flags.writeable  # shared constants are read-only
    assert (a.nq, a.nx, a.n_links) == (robot.nq, robot.nx, robot.n_links)


def test_coordinate_maps_round_trip_and_match_the_validated_api(robot, ker, rng):
    for _ in range(5):
        q, v = random_state(rng, robot.n_links)
        x = np.concatenate([q, v])
        qr, vr = ker.state_rel(x)
        np.testing.assert_allclose(qr, robot.to_relative(q), atol=1e-14)
        np.testing.assert_allclose(vr, robot.to_relative(v, "velocity"), atol=1e-14)
        np.testing.assert_allclose(ker.state_abs(qr, vr), x, atol=1e-14)
        np.testing.assert_allclose(ker.q_rel(q), qr, atol=1e-14)


@pytest.mark.parametrize("preset", ["adjusted", "experimental"])
def test_dynamics_kernels_match_the_report_closed_forms(preset, rng):
    robot = CartPendulum.from_parameters(Parameters.preset(preset))
    ker = robot.kernels()
    T = robot.maps.T
    for _ in range(8):
        q, v = random_state(rng, robot.n_links)
        tau, u = rng.uniform(-50, 50), rng.uniform(-20, 20)
        qr, vr = ker.state_rel(np.concatenate([q, v]))
        np.testing.assert_allclose(T @ ker.acceleration_force(qr, vr, tau), closed_form_acc(robot, q, v, tau),
                                   rtol=1e-9, atol=1e-9)
        a_ref, tau_ref = closed_form_cart(robot, q, v, u)
        a, f = ker.acceleration_cart(qr, vr, u)
        assert a[0] == u  # exact
        np.testing.assert_allclose(T @ a, a_ref, rtol=1e-9, atol=1e-9)
        assert f == pytest.approx(tau_ref, rel=1e-9, abs=1e-9)
        assert ker.cart_force(np.concatenate([q, v]), u) == pytest.approx(tau_ref, rel=1e-9, abs=1e-9)
        # the force found for u gives back u through the force path
        assert ker.acceleration_force(qr, vr, f)[0] == pytest.approx(u, rel=1e-10, abs=1e-10)
        # external generalised forces enter as T^T tau_abs
        ext = rng.normal(size=robot.nq)
        M = report_terms(robot.parameters, q, v)[0]
        np.testing.assert_allclose(T @ ker.acceleration_force(qr, vr, tau, robot.maps.TT @ ext),
                                   closed_form_acc(robot, q, v, tau) + np.linalg.solve(M, ext), rtol=1e-9, atol=1e-9)


def test_batch_kernels_match_the_pointwise_ones(robot, ker, rng):
    m, n = 6, robot.n_links
    X = np.array([np.concatenate(random_state(rng, n)) for _ in range(m)])
    U = rng.uniform(-20, 20, m)
    np.testing.assert_allclose(ker.cart_forces(X, U), [ker.cart_force(x, u) for x, u in zip(X, U)], rtol=1e-12)
    acc, dq, dv, du = ker.link_accelerations(X[:, :robot.nq], X[:, robot.nq:], U, True)
    acc0 = ker.link_accelerations(X[:, :robot.nq], X[:, robot.nq:], U)[0]
    np.testing.assert_allclose(acc, acc0, rtol=1e-12, atol=1e-12)
    A, B = ker.linearize_batch(X, U)
    for j in range(m):
        eta, eta_dot = X[j, 1:robot.nq], X[j, robot.nq + 1:]
        np.testing.assert_allclose(acc[j], ker.link_acceleration(eta, eta_dot, U[j]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(acc[j], closed_form_cart(robot, X[j, :robot.nq], X[j, robot.nq:], U[j])[0][1:],
                                   rtol=1e-9, atol=1e-9)
        J, acc_j, du_j = ker.link_jacobian(eta, eta_dot, U[j])
        np.testing.assert_allclose(acc_j, acc[j], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(J, np.hstack([dq[j][:, 1:], dv[j][:, 1:]]), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(du_j, du[j], rtol=1e-10, atol=1e-10)
        Aj, Bj = robot.linearize(X[j], U[j])
        np.testing.assert_allclose(A[j], Aj, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(B[j], Bj, rtol=1e-10, atol=1e-10)


def test_link_jacobian_matches_central_differences(robot, ker, rng):
    n = robot.n_links
    for _ in range(4):
        q, v = random_state(rng, n)
        eta, eta_dot, u = q[1:], v[1:], rng.uniform(-10, 10)
        J, _, du = ker.link_jacobian(eta, eta_dot, u)
        h = 1e-6
        y = np.concatenate([eta, eta_dot])

        def f(yy, uu):
            return ker.link_acceleration(yy[:n], yy[n:], uu)

        J_fd = np.column_stack([(f(y + h * e, u) - f(y - h * e, u)) / (2 * h) for e in np.eye(2 * n)])
        np.testing.assert_allclose(J, J_fd, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(du, (f(y, u + h) - f(y, u - h)) / (2 * h), rtol=1e-6, atol=1e-6)


def test_linearize_force_matches_central_differences(robot, rng):
    q, v = random_state(rng, robot.n_links)
    x, tau = np.concatenate([q, v]), 3.0
    A, B = robot.linearize_force(x, tau)
    h = 1e-6
    A_fd = np.column_stack([(robot.dynamics_force(x + h * e, tau) - robot.dynamics_force(x - h * e, tau)) / (2 * h)
                            for e in np.eye(robot.nx)])
    np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-6)
    B_fd = (robot.dynamics_force(x, tau + h) - robot.dynamics_force(x, tau - h)) / (2 * h)
    np.testing.assert_allclose(B[:, 0], B_fd, rtol=1e-6, atol=1e-6)


def test_velocity_jump_is_momentum_balance(robot, ker, rng):
    """``M (v+ - v) = p`` in absolute coordinates."""
    q, v = random_state(rng, robot.n_links)
    p = rng.normal(size=robot.nq)
    qr, vr = ker.state_rel(np.concatenate([q, v]))
    dv_abs = robot.maps.T @ (ker.velocity_jump(qr, vr, p) - vr)
    np.testing.assert_allclose(report_terms(robot.parameters, q, v)[0] @ dv_abs, p, rtol=1e-10, atol=1e-10)


def test_checked_maps_validate_while_mapping(ker):
    with pytest.raises(ShapeError, match="q"):
        ker.checked_q([0.0, 1.0])
    with pytest.raises(NonFiniteError, match="x"):
        ker.checked_x([0.0, np.nan] + [0.0] * 6)
    with pytest.raises(NonFiniteError, match="eta_dot"):
        ker.checked_eta([0.0] * 3, [np.inf, 0.0, 0.0])
    with pytest.raises(ShapeError, match="v"):
        ker.checked_qv([0.0] * 4, "fast")


def test_a_robot_is_shareable_between_threads(rng):
    """Each thread gets its own workspace: concurrent calls give the serial results bit for bit."""
    robot = CartPendulum.default()
    states = [random_state(rng, robot.n_links) for _ in range(200)]
    serial = [robot.forward_dynamics(q, v, 1.0) for q, v in states]
    results: dict[int, list[np.ndarray]] = {}
    barrier = threading.Barrier(4)

    def work(k: int) -> None:
        barrier.wait()
        results[k] = [robot.forward_dynamics(q, v, 1.0) for q, v in states for _ in range(5)][::5]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(4):
        for a, b in zip(results[k], serial):
            assert np.array_equal(a, b)


def test_kernels_and_robots_pickle_with_a_fresh_workspace(robot, ker, rng):
    q, v = random_state(rng, robot.n_links)
    x = np.concatenate([q, v])
    k2 = pickle.loads(pickle.dumps(ker))
    assert k2.data is not ker.data
    assert k2.cart_force(x, 2.0) == pytest.approx(ker.cart_force(x, 2.0), rel=1e-14)
    r2 = pickle.loads(pickle.dumps(robot))
    np.testing.assert_array_equal(r2.mass_matrix(q), robot.mass_matrix(q))


def test_check_robot_is_one_argument_error():
    from tripend_pin.model import check_robot

    with pytest.raises(ArgumentError, match="^plant must be a CartPendulum, got str$"):
        check_robot("robot", "plant")
    with pytest.raises(TypeError):
        check_robot(None)
