"""Coulomb friction of the joints: the smoothed sign in every dynamics path.

Independent references: the friction forces typed from the definition (the difference matrix of
the absolute rates, ``-c tanh(v / v_eps)``), central finite differences of the kernels, the energy
balance of a free swing (the energy lost equals the friction's work, integrated on the side), the
URDF text, the EKF's transition against the flow, and a robot without Coulomb friction.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tripend_pin import CartPendulum, ParameterError, Parameters
from tripend_pin.estimation import EKF
from tripend_pin.parameters import COULOMB_SMOOTHING
from tripend_pin.simulate import simulate
from tripend_pin.urdf import generate_urdf

P = Parameters.preset("adjusted")
PC = P.replace(c=(0.02, 0.01, 0.004), c0=0.3)


@pytest.fixture(scope="module")
def robot():
    return CartPendulum.from_parameters(PC)


@pytest.fixture(scope="module")
def viscous():
    return CartPendulum.from_parameters(P)


class Free:
    """No cart force."""

    def force(self, t, x):
        return 0.0


def friction_abs(p, v):
    """Friction forces (absolute coordinates) from the definition: joint j turns with w_j - w_{j-1}."""
    n = p.n_links
    E = np.eye(n + 1)
    E[2:, 1:-1] -= np.eye(n - 1)  # relative rate of joint j: w_j - w_{j-1} (the cart row is v_0)
    rel = E @ v
    c, d = np.r_[p.c0, p.c], np.r_[p.d0, p.d]
    return E.T @ (-d * rel - c * np.tanh(rel / COULOMB_SMOOTHING)), float(rel @ (-d * rel - c * np.tanh(
        rel / COULOMB_SMOOTHING)))


def states(rng, k, slow=False):
    vs = 0.02 if slow else 3.0  # slow: rates inside a few v_eps, where the smoothed sign bends
    return [np.concatenate([rng.uniform(-0.5, 0.5, 4), rng.uniform(-vs, vs, 4)]) for _ in range(k)]


def test_parameters_default_to_no_coulomb_friction_and_refuse_negative_values():
    assert P.c == (0.0, 0.0, 0.0) and P.c0 == 0.0
    assert PC.replace(m0=2.0).c == PC.c
    one = P.replace(l=(0.3,), a=(0.1,), m=(1.0,), J=(0.01,), d=(0.0,))  # no friction stays none, any n
    assert one.c == (0.0,)
    assert Parameters.from_dict(PC.to_dict()) == PC
    with pytest.raises(ParameterError, match="Coulomb friction c of link 2"):
        P.replace(c=(0.0, -1e-3, 0.0))
    with pytest.raises(ParameterError, match="c0"):
        P.replace(c0=-0.1)
    with pytest.raises(ParameterError, match="same length"):
        P.replace(c=(0.1, 0.1))


def test_urdf_round_trip_carries_the_friction_and_leaves_a_viscous_robot_unchanged(robot, viscous):
    text = generate_urdf(PC)
    assert 'friction="0.3"' in text and 'friction="0.02"' in text and 'friction="0.004"' in text
    back = CartPendulum.from_urdf_text(text).parameters
    assert back.c == PC.c and back.c0 == PC.c0 and back.d == PC.d
    assert robot.parameters.allclose(PC, rtol=1e-14)
    # no Coulomb friction: the text is what it always was (friction="0"), the URDF hash with it
    plain = generate_urdf(P)
    assert plain.count('friction="0"/>') == 4
    assert plain == generate_urdf(P.replace(c=(0.0, 0.0, 0.0), c0=0.0, name=P.name))
    assert not viscous.maps.has_coulomb and robot.maps.has_coulomb


def test_friction_forces_are_the_smoothed_sign_in_both_directions(robot, viscous, rng):
    for x in states(rng, 5) + states(rng, 5, slow=True):
        q, v = x[:4], x[4:]
        ref, _ = friction_abs(PC, v)
        ref0, _ = friction_abs(P, v)
        # inverse dynamics = M a + C v + g - friction: the friction is the difference of the two robots
        got = viscous.inverse_dynamics(q, v, np.zeros(4)) - robot.inverse_dynamics(q, v, np.zeros(4))
        np.testing.assert_allclose(got, ref - ref0, rtol=1e-9, atol=1e-13)
        np.testing.assert_allclose(robot.nonlinear_effects(q, v) - viscous.nonlinear_effects(q, v), ref0 - ref,
                                   rtol=1e-9, atol=1e-13)
    # a cart moving forward (well above v_eps) is held back by c0 (within tanh(100) of it), backward pushed
    x = np.zeros(8)
    for sign in (1.0, -1.0):
        x[4] = sign * 1.0
        dh = robot.nonlinear_effects(x[:4], x[4:])[0] - viscous.nonlinear_effects(x[:4], x[4:])[0]
        assert dh == pytest.approx(sign * PC.c0, rel=1e-12)


@pytest.mark.parametrize("slow", [False, True], ids=["fast", "slow"])
def test_linearisations_are_the_finite_differences_of_the_dynamics(robot, rng, slow):
    h = 1e-8 if slow else 1e-6
    k = robot.kernels()
    for x in states(rng, 4, slow):
        u = float(rng.uniform(-5, 5))
        for lin, fn in ((robot.linearize, robot.dynamics), (robot.linearize_force, robot.dynamics_force)):
            A, B = lin(x, u)
            Afd = np.column_stack([(fn(x + h * e, u) - fn(x - h * e, u)) / (2 * h) for e in np.eye(8)])
            Bfd = (fn(x, u + 1e-4) - fn(x, u - 1e-4)) / 2e-4
            assert np.max(np.abs(A - Afd)) < 1e-6 * max(1.0, np.max(np.abs(A)))
            np.testing.assert_allclose(B[:, 0], Bfd, atol=1e-8)
        z = np.r_[x[1:4], x[5:]]
        J, acc, _ = k.link_jacobian(z[:3], z[3:], u)
        np.testing.assert_allclose(acc, robot.internal_dynamics(z[:3], z[3:], u), rtol=1e-13, atol=1e-13)
        Jfd = np.column_stack([(k.link_acceleration(z[:3] + h * e[:3], z[3:] + h * e[3:], u)
                                - k.link_acceleration(z[:3] - h * e[:3], z[3:] - h * e[3:], u)) / (2 * h)
                               for e in np.eye(6)])
        assert np.max(np.abs(J - Jfd)) < 1e-6 * max(1.0, np.max(np.abs(J)))
    X = np.array(states(rng, 3, slow))
    U = rng.uniform(-5, 5, 3)
    A, B = k.linearize_batch(X, U)
    for j in range(3):
        Aj, Bj = robot.linearize(X[j], float(U[j]))
        np.testing.assert_allclose(A[j], Aj, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(B[j], Bj, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(k.cart_forces(X, U), [robot.cart_force(X[j], float(U[j])) for j in range(3)],
                               rtol=1e-13)


def test_free_swing_loses_the_energy_the_friction_dissipates(robot):
    """Cart force 0: E(t) - E(0) equals the integral of the friction power, to integration accuracy."""
    x0 = np.array([0.0, 2.5, -2.0, 1.0, 0.0, 0.0, 1.0, -1.0])

    def rhs(t, z):
        _, power = friction_abs(PC, z[4:8])
        return np.r_[robot.dynamics_force(z[:8], 0.0), power]

    sol = solve_ivp(rhs, (0.0, 3.0), np.r_[x0, 0.0], method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    assert sol.success
    e0 = robot.energy(x0[:4], x0[4:])
    lost = [robot.energy(z[:4], z[4:8]) - e0 for z in sol.y.T]
    np.testing.assert_allclose(lost, sol.y[8], atol=1e-8)
    assert sol.y[8, -1] < -0.05  # the friction's work is substantial (measured -0.26 J)
    # the package's simulator (RK4 at 1 ms) agrees with the reference integration (measured 2.4e-5: the
    # smoothed sign turns within about one step at a reversal; 2.1e-7 for the viscous robot)
    res = simulate(robot, Free(), x0, 3.0, limits=False)
    np.testing.assert_allclose(res.x[-1], sol.sol(3.0)[:8], rtol=0.0, atol=1e-4)
    # and the swing of the viscous-only robot is a different one (the Coulomb term acts)
    res0 = simulate(CartPendulum.from_parameters(P), Free(), x0, 3.0, limits=False)
    assert np.max(np.abs(res0.x[-1] - res.x[-1])) > 1e-2


def test_ekf_transition_follows_the_coulomb_flow(robot):
    x = np.array([0.3, 2.0, 0.5, -1.0, 0.3, 3.0, -5.0, 12.0])
    for input in ("acceleration", "force"):
        fn = robot.dynamics if input == "acceleration" else robot.dynamics_force
        lin = robot.linearize if input == "acceleration" else robot.linearize_force
        x_next, F = EKF(robot, input=input).transition(x, 2.0)
        ref = solve_ivp(lambda t, z, fn=fn: fn(z, 2.0), (0, 1e-3), x, rtol=1e-12, atol=1e-13).y[:, -1]
        assert np.max(np.abs(x_next - ref)) < 2e-6
        A = lin(x, 2.0)[0]
        np.testing.assert_allclose(F, np.eye(8) + 1e-3 * A + (1e-3 * A) @ (1e-3 * A) / 2, atol=1e-13)
