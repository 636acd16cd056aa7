"""Dynamics in absolute angles against the report's closed forms (eqs. 1.6-1.11)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from closed_form import chain_terms, energy, report_terms
from conftest import random_state
from tripend_pin import CartPendulum, Parameters
from tripend_pin.state import join_state, split_state

SWAPPED = Parameters.preset("adjusted").replace(
    l=(0.25, 0.5, 0.3), a=(0.1, 0.3, 0.2), m=(1.1, 0.4, 0.9), J=(0.02, 0.011, 0.005), d=(0.1, 0.0, 0.03),
    m0=2.5, d0=1.2, g=9.7,
)


def rel(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


@pytest.mark.parametrize("params", [Parameters.preset("adjusted"), Parameters.preset("experimental"), SWAPPED],
                         ids=["adjusted", "experimental", "swapped"])
def test_terms_match_report_closed_forms(params, rng):
    robot = CartPendulum.from_parameters(params)
    for _ in range(60):
        q, v = random_state(rng, 3)
        M, C, D, g = report_terms(params, q, v)
        assert rel(robot.mass_matrix(q), M) < 1e-12
        assert rel(robot.coriolis_matrix(q, v), C) < 1e-12
        assert rel(robot.gravity(q), g) < 1e-12
        assert rel(robot.damping_matrix(), D) < 1e-12
        assert rel(robot.nonlinear_effects(q, v), C @ v + D @ v + g) < 1e-12


@pytest.mark.parametrize("n", [1, 2, 4])
def test_other_link_counts_match_chain_closed_form(n, rng):
    params = Parameters(l=rng.uniform(0.2, 0.5, n), a=rng.uniform(0.05, 0.2, n), m=rng.uniform(0.3, 1, n),
                        J=rng.uniform(0.005, 0.03, n), d=rng.uniform(0, 0.05, n))
    robot = CartPendulum.from_parameters(params)
    assert robot.n_links == n and robot.nq == n + 1
    for _ in range(50):
        q, v = random_state(rng, n)
        M, C, D, g = chain_terms(params, q, v)
        assert rel(robot.mass_matrix(q), M) < 1e-12
        assert rel(robot.coriolis_matrix(q, v), C) < 1e-12
        assert rel(robot.gravity(q), g) < 1e-12
        assert rel(robot.damping_matrix(), D) < 1e-12


def test_cart_pole_textbook_equations(rng):
    """n = 1: (M+m) x'' - m a cos(th) th'' + m a sin(th) th'^2 = F
    and (J + m a^2) th'' - m a cos(th) x'' - m g a sin(th) = 0."""
    p = Parameters(l=(0.5,), a=(0.25,), m=(0.4,), J=(0.008,), d=(0.0,), m0=1.3, d0=0.0)
    robot = CartPendulum.from_parameters(p)
    for _ in range(20):
        q, v = random_state(rng, 1)
        F = rng.normal() * 5
        xdd, thdd = robot.forward_dynamics(q, v, F)
        th, w = q[1], v[1]
        m, a = 0.4, 0.25
        assert abs((1.3 + m) * xdd - m * a * np.cos(th) * thdd + m * a * np.sin(th) * w**2 - F) < 1e-12
        assert abs((0.008 + m * a**2) * thdd - m * a * np.cos(th) * xdd - m * 9.81 * a * np.sin(th)) < 1e-12


def test_chain_closed_form_agrees_with_report_for_n3(rng):
    p = Parameters.preset("adjusted")
    q, v = random_state(rng, 3)
    for A, B in zip(chain_terms(p, q, v), report_terms(p, q, v)):
        assert np.allclose(A, B, rtol=1e-14, atol=1e-15)


def test_forward_inverse_dynamics_consistent(robot, rng):
    p = robot.parameters
    for _ in range(30):
        q, v = random_state(rng, 3)
        tau = rng.normal() * 10
        a = robot.forward_dynamics(q, v, tau)
        M, C, D, g = report_terms(p, q, v)
        assert np.allclose(M @ a + C @ v + D @ v + g, [tau, 0, 0, 0], atol=1e-10)
        assert np.allclose(robot.inverse_dynamics(q, v, a), [tau, 0, 0, 0], atol=1e-10)


def test_internal_dynamics_and_cart_force(robot, rng):
    p = robot.parameters
    for _ in range(30):
        q, v = random_state(rng, 3)
        u = rng.normal() * 10
        eta_dd = robot.internal_dynamics(q[1:], v[1:], u)
        M, C, D, g = report_terms(p, q, v)
        h = C @ v + D @ v + g
        # eq. 2.4: rows 1..3 of eq. 1.6 with x'' = u and no torque on the links
        expected = np.linalg.solve(M[1:, 1:], -(h[1:] + M[1:, 0] * u))
        assert np.allclose(eta_dd, expected, rtol=1e-12, atol=1e-12)
        x = join_state(q, v)
        xdot = robot.dynamics(x, u)
        assert np.allclose(xdot, np.concatenate([v, [u], expected]), atol=1e-12)
        tau = robot.cart_force(x, u)
        assert np.allclose(robot.forward_dynamics(q, v, tau), np.concatenate([[u], expected]), atol=1e-10)


def test_skew_symmetry_of_Mdot_minus_2C(robot, rng):
    eps = 1e-6
    for _ in range(20):
        q, v = random_state(rng, 3)
        Mdot = (robot.mass_matrix(q + eps * v) - robot.mass_matrix(q - eps * v)) / (2 * eps)
        S = Mdot - 2 * robot.coriolis_matrix(q, v)
        assert np.max(np.abs(S + S.T)) < 1e-8


@pytest.mark.parametrize("force", [False, True])
def test_linearize_matches_finite_differences(robot, rng, force):
    f = robot.dynamics_force if force else robot.dynamics
    lin = robot.linearize_force if force else robot.linearize
    for _ in range(10):
        q, v = random_state(rng, 3)
        x = join_state(q, v)
        u = rng.normal() * 5
        A, B = lin(x, u)
        h = 1e-6
        A_fd = np.column_stack([(f(x + h * e, u) - f(x - h * e, u)) / (2 * h) for e in np.eye(8)])
        B_fd = (f(x, u + h) - f(x, u - h)) / (2 * h)
        assert B.shape == (8, 1)
        assert np.max(np.abs(A - A_fd)) < 1e-6 * max(1, np.abs(A).max())
        assert np.max(np.abs(B[:, 0] - B_fd)) < 1e-6 * max(1, np.abs(B).max())


def _free_run(robot, x0, duration):
    sol = solve_ivp(lambda t, x: robot.dynamics_force(x, 0.0), (0, duration), x0, method="DOP853",
                    rtol=1e-12, atol=1e-12, dense_output=True)
    return sol


def test_energy_conserved_without_damping(rng):
    p = Parameters.preset("adjusted").replace(d=(0, 0, 0), d0=0.0)
    robot = CartPendulum.from_parameters(p)
    x0 = np.zeros(8)
    x0[1:4] = [0.1, -0.05, 0.08]
    sol = _free_run(robot, x0, 5.0)
    E = [robot.energy(*split_state(x)) for x in sol.y.T]
    E0 = E[0]
    assert max(abs(e - E0) for e in E) / abs(E0) < 1e-8
    # energy also agrees with the independent closed form
    q, v = split_state(sol.y[:, -1])
    assert abs(robot.energy(q, v) - energy(p, q, v)) < 1e-12 * abs(E0)


def test_energy_never_increases_with_damping(robot):
    x0 = np.zeros(8)
    x0[1:4] = [0.1, -0.05, 0.08]
    sol = _free_run(robot, x0, 5.0)
    E = np.array([robot.energy(*split_state(x)) for x in sol.y.T])
    assert np.all(np.diff(E) <= 1e-9 * abs(E[0]))
    assert E[-1] < E[0]


def test_conversions_roundtrip_and_power(robot, rng):
    for _ in range(10):
        q, v = random_state(rng, 3)
        qr = robot.to_relative(q)
        assert np.allclose(qr[1:], np.diff(np.concatenate([[0], q[1:]])))  # default URDF: relative = differences
        assert np.allclose(robot.to_absolute(qr), q)
        vr = robot.to_relative(v, "velocity")
        f = rng.normal(size=4)
        fr = robot.to_relative(f, "force")
        assert np.isclose(fr @ vr, f @ v)
        assert np.allclose(robot.to_absolute(fr, "force"), f)
        assert np.allclose(robot.to_absolute(vr, "acceleration"), v)
    with pytest.raises(ValueError, match="kind"):
        robot.to_absolute(q, "jerk")


def test_equilibria(robot):
    for x in (robot.upright_state(), robot.hanging_state()):
        assert np.allclose(robot.dynamics(x, 0.0), 0, atol=1e-12)
    A, _ = robot.linearize(robot.upright_state(), 0.0)
    assert np.max(np.linalg.eigvals(A).real) > 1  # upright is unstable


def test_with_parameters_leaves_original_untouched(robot):
    heavy = robot.with_parameters(m=(1.0, 1.0, 1.0))
    assert heavy.parameters.m == (1.0, 1.0, 1.0)
    assert robot.parameters.m == (0.653, 0.852, 0.615)
    assert heavy.urdf_hash != robot.urdf_hash
    q = [0, 0.3, 0.2, 0.1]
    assert not np.allclose(heavy.mass_matrix(q), robot.mass_matrix(q))
