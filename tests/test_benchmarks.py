"""The benchmarks' closed-form sympy baseline computes what tripend-pin computes (no timing here)."""

import sys
from pathlib import Path

import numpy as np
import pytest

from tripend_pin import CartPendulum, Parameters

sp = pytest.importorskip("sympy")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from sympy_model import SympyModel  # noqa: E402


def rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(1.0, np.max(np.abs(b)))


@pytest.fixture(scope="module", params=["adjusted", "experimental"])
def pair(request):
    robot = CartPendulum.from_parameters(Parameters.preset(request.param))
    return robot, SympyModel(robot.parameters)


def test_sympy_baseline_matches_tripend_pin(pair):
    robot, closed = pair
    rng = np.random.default_rng(20261216)
    for _ in range(10):
        q = np.concatenate([[rng.uniform(-0.5, 0.5)], rng.uniform(-np.pi, np.pi, 3)])
        v = rng.uniform(-4.0, 4.0, 4)
        x = np.concatenate([q, v])
        tau, u = rng.uniform(-20, 20), rng.uniform(-30, 30)
        assert rel(closed.mass_matrix(q), robot.mass_matrix(q)) < 1e-10
        assert rel(closed.coriolis_matrix(q, v), robot.coriolis_matrix(q, v)) < 1e-10
        assert rel(closed.gravity(q), robot.gravity(q)) < 1e-10
        assert rel(closed.damping_matrix(), robot.damping_matrix()) < 1e-10
        assert rel(closed.forward_dynamics(q, v, tau), robot.forward_dynamics(q, v, tau)) < 1e-10
        assert rel(closed.internal_dynamics(q[1:], v[1:], u), robot.internal_dynamics(q[1:], v[1:], u)) < 1e-10
        for mine, theirs in zip(closed.linearize_force(x, tau), robot.linearize_force(x, tau)):
            assert rel(mine, theirs) < 1e-10
        for mine, theirs in zip(closed.linearize(x, u), robot.linearize(x, u)):
            assert rel(mine, theirs) < 1e-10


def test_sympy_linearisation_matches_its_own_finite_differences(pair):
    # the baseline's symbolic Jacobians are checked independently of Pinocchio
    _, closed = pair
    rng = np.random.default_rng(7)
    x = np.concatenate([[0.1], rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 4)])
    u, h = 3.0, 1e-6
    A, B = closed.linearize(x, u)
    for i in range(8):
        e = np.zeros(8)
        e[i] = h
        fd = (closed.dynamics(x + e, u) - closed.dynamics(x - e, u)) / (2 * h)
        assert np.allclose(A[:, i], fd, atol=1e-6 * max(1.0, np.abs(A).max()))
    fd = (closed.dynamics(x, u + h) - closed.dynamics(x, u - h)) / (2 * h)
    assert np.allclose(B[:, 0], fd, atol=1e-6)


def test_drake_collocation_system_matches_tripend_pin():
    # the peer of benchmarks/optimal_peer.py optimises the same dynamics: values and the AutoDiffXd
    # gradients DirectCollocation uses agree with robot.dynamics / robot.linearize
    pytest.importorskip("pydrake")
    from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

    import optimal_peer

    robot = CartPendulum.default()
    system = optimal_peer.cart_acceleration_system(robot)
    ad = system.ToAutoDiffXd()
    ctx = ad.CreateDefaultContext()
    rng = np.random.default_rng(17)
    for _ in range(5):
        x = np.concatenate([[rng.uniform(-0.5, 0.5)], rng.uniform(-np.pi, np.pi, 3), rng.uniform(-4.0, 4.0, 4)])
        u = rng.uniform(-30, 30)
        expected = robot.dynamics(x, u)
        assert rel(optimal_peer.system_derivatives(system, x, u), expected) < 1e-9
        z = InitializeAutoDiff(np.r_[x, u]).reshape(-1)
        ctx.SetContinuousState(z[:8])
        ad.get_input_port(0).FixValue(ctx, z[8:])
        xdot = ad.EvalTimeDerivatives(ctx).CopyToVector()
        A, B = robot.linearize(x, u)
        G = ExtractGradient(xdot)
        assert rel(ExtractValue(xdot).ravel(), expected) < 1e-9
        assert rel(G[:, :8], A) < 1e-9
        assert rel(G[:, 8:], B) < 1e-9
