"""Cascaded EIC: cascade identities, BEM solvers, gain tuning, closed loop."""

import numpy as np
import pytest
from scipy import linalg

from conftest import random_state
from tripend_pin import ArgumentError, CartPendulum, ControlError, NonFiniteError, Parameters, ShapeError
from tripend_pin.control.bem import BEMSolver, bem_level0
from tripend_pin.control.cascade import cascade
from tripend_pin.control.ceic import (
    CEIC,
    DEFAULT_GAINS,
    CEICGains,
    default_reference,
    linearize_closed_loop,
    tune_gains,
)


def _sub_robot(n):
    p = Parameters.preset("adjusted")
    return CartPendulum.from_parameters(p.replace(l=p.l[:n], a=p.a[:n], m=p.m[:n], J=p.J[:n], d=p.d[:n]))


@pytest.fixture(scope="module")
def double():
    return _sub_robot(2)


# ------------------------------------------------------------------------------------------ cascade
@pytest.mark.parametrize("which", ["robot", "experimental", "double"])
def test_cascade_levels_hold_for_forward_dynamics(which, request, rng):
    robot = request.getfixturevalue(which)
    for _ in range(20):
        q, v = random_state(rng, robot.n_links)
        tau = rng.uniform(-50.0, 50.0)
        a = robot.forward_dynamics(q, v, tau)
        levels = cascade(robot, q, v)
        assert [lv.size for lv in levels] == list(range(robot.nq, 0, -1))
        for lv in levels:
            assert np.max(np.abs(lv.residual(a, tau))) < 1e-10


def test_cascade_is_the_schur_complement(robot, rng):
    q, v = random_state(rng, robot.n_links)
    M = robot.mass_matrix(q)
    h = robot.nonlinear_effects(q, v)
    e0 = np.eye(robot.nq)[0]
    for lv in cascade(robot, q, v):
        i = lv.index
        X = np.linalg.solve(M[:i, :i], np.column_stack([M[:i, i:], h[:i], e0[:i]])) if i else np.zeros((0, 0))
        D = M[i:, i:] - (M[i:, :i] @ X[:, :-2] if i else 0.0)
        H = h[i:] - (M[i:, :i] @ X[:, -2] if i else 0.0)
        B = e0[i:] - (M[i:, :i] @ X[:, -1] if i else 0.0)
        np.testing.assert_allclose(lv.D, D, atol=1e-12)
        np.testing.assert_allclose(lv.H, H, atol=1e-10)
        np.testing.assert_allclose(lv.B, B, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(lv.D) > 0)
    top = cascade(robot, q, v)[-1]
    Minv = np.linalg.inv(M)  # top level: theta_n'' = (B tau - H) / D
    np.testing.assert_allclose(top.B[0] / top.D[0, 0], Minv[-1, 0], rtol=1e-10)


# ------------------------------------------------------------------------------------------ BEM
def test_level0_closed_form_matches_newton_and_atan(robot, experimental, rng):
    for rob in (robot, experimental):
        solver = BEMSolver(rob, tol=1e-13)
        for _ in range(10):
            q, v = random_state(rng, rob.n_links, scale=0.3)
            w = rng.uniform(-8.0, 8.0)
            cf = bem_level0(rob, q, v, w)
            num = solver.solve(0, q, v, w, guess=np.r_[0.0, q[1:]])
            np.testing.assert_allclose(cf.q_u, num.q_u, atol=1e-10)
            assert cf.tau == pytest.approx(num.tau, abs=1e-9)
            np.testing.assert_allclose(cf.q_u, -np.arctan(w / rob.parameters.g), atol=1e-12)


def test_bem_is_an_equilibrium_of_the_dynamics(robot, rng):
    """Independent check with inverse dynamics: links q[i+1:] at rest need no joint torque."""
    solver = BEMSolver(robot, tol=1e-12)
    for _ in range(5):
        q, v = random_state(rng, robot.n_links, scale=0.1, speed=0.3)
        for i in range(robot.n_links):
            w = rng.uniform(-2.0, 2.0)
            sol = solver.solve(i, q, v, w)
            qe = q.copy()
            qe[i + 1:] = sol.q_u
            ve = np.r_[v[:i + 1], np.zeros(robot.nq - i - 1)]
            a = np.r_[sol.a_low, w, np.zeros(robot.nq - i - 1)]
            gen = robot.inverse_dynamics(qe, ve, a)
            np.testing.assert_allclose(gen, np.r_[sol.tau, np.zeros(robot.n_links)], atol=1e-10)


def test_bem_rate_matches_finite_differences(robot, rng):
    solver = BEMSolver(robot, tol=1e-13)
    q, v = random_state(rng, robot.n_links, scale=0.1, speed=0.3)
    for i in range(robot.n_links):
        a = rng.uniform(-1.0, 1.0, i + 1)
        w, w_dot = 0.7, -1.3
        sol = solver.solve(i, q, v, w)
        rate = solver.rate(sol, q, v, w, a, w_dot)

        def y_at(s):  # called within this iteration, so the loop variables are the current ones
            qs, vs = q.copy(), v.copy()
            qs[:i + 1] += s * v[:i + 1] + 0.5 * s * s * a  # noqa: B023
            vs[:i + 1] += s * a  # noqa: B023
            return solver.solve(i, qs, vs, w + s * w_dot, guess=sol.y).y  # noqa: B023

        h = 1e-5
        np.testing.assert_allclose(rate, (y_at(h) - y_at(-h)) / (2 * h), rtol=1e-5, atol=1e-6)


def test_bem_without_solution_raises(robot):
    solver = BEMSolver(robot)
    with pytest.raises(ControlError, match="level 2"):
        solver.solve(2, np.zeros(4), np.zeros(4), 1e5)


def test_bem_newton_shortcuts_keep_the_iterates(robot, rng):
    """The RNEA-only residual of a probably converged iterate changes the cost, not the Newton iterates."""
    always, never = BEMSolver(robot), BEMSolver(robot)
    always.rnea_below, never.rnea_below = np.inf, 0.0  # residual first at every iterate / never
    for _ in range(10):
        q, v = random_state(rng, robot.n_links, scale=0.1, speed=0.3)
        for i in range(robot.n_links):
            w = rng.uniform(-2.0, 2.0)
            a, b = always.solve(i, q, v, w), never.solve(i, q, v, w)
            assert a.iterations == b.iterations
            np.testing.assert_allclose(a.y, b.y, rtol=1e-12, atol=1e-12)


def test_bem_of_four_links_uses_the_general_solve():
    """nq = 5: the Newton system goes through np.linalg.solve; the BEM is an equilibrium of the dynamics."""
    rob = _sub_robot(3)
    p = rob.parameters
    rob = CartPendulum.from_parameters(p.replace(l=np.r_[p.l, 0.3], a=np.r_[p.a, 0.15], m=np.r_[p.m, 0.1],
                                                 J=np.r_[p.J, 1e-3], d=np.r_[p.d, 1e-3]))
    solver = BEMSolver(rob, tol=1e-12)
    q, v = np.array([0.1, 0.05, -0.03, 0.02, 0.04]), np.array([0.2, -0.1, 0.3, 0.0, -0.2])
    for i in range(rob.n_links):
        sol = solver.solve(i, q, v, 0.8)
        assert 0 < sol.iterations < solver.max_iter
        qe = np.r_[q[:i + 1], sol.q_u]
        rest = np.zeros(rob.nq - i - 1)
        gen = rob.inverse_dynamics(qe, np.r_[v[:i + 1], rest], np.r_[sol.a_low, 0.8, rest])
        np.testing.assert_allclose(gen, np.r_[sol.tau, np.zeros(rob.n_links)], atol=1e-10)


# ------------------------------------------------------------------------------------------ gains
def test_tuned_gains_realise_the_lqr_target(robot):
    tuning = tune_gains(robot)
    np.testing.assert_allclose(tuning.gains.as_array(), DEFAULT_GAINS.as_array(), rtol=1e-5)
    np.testing.assert_allclose(tuning.K, tuning.K_target, rtol=1e-5, atol=1e-4)
    # independent reference: the LQR with prescribed degree of stability alpha = 1
    A, B = robot.linearize_force(robot.upright_state(), 0.0)
    P = linalg.solve_continuous_are(A + np.eye(8), B, np.eye(8), np.eye(1))
    K = (B.T @ P).ravel()
    ev = np.sort_complex(np.linalg.eigvals(A - B @ K[None, :]))
    np.testing.assert_allclose(np.sort_complex(tuning.eigenvalues), ev, rtol=1e-4, atol=1e-4)
    assert tuning.margin > 1.0


def test_shipped_gains_are_stable_and_equal_their_lqr(robot):
    A_cl, K = linearize_closed_loop(robot, DEFAULT_GAINS)
    assert np.max(np.linalg.eigvals(A_cl).real) == pytest.approx(-1.9594, abs=2e-3)


def test_positive_gains_of_the_report_kind_are_unstable(robot):
    """A hand-tuned positive PD cascade (inner levels faster) is not stable at upright."""
    gains = CEICGains(kp=(1.0, 10.0, 100.0, 1000.0), kd=(2.0, 6.0, 20.0, 60.0))
    A_cl, _ = linearize_closed_loop(robot, gains)
    assert np.max(np.linalg.eigvals(A_cl).real) > 1.0


def test_generic_n_links_tunes_and_stabilises(double):
    ctl = CEIC(double)
    A_cl, _ = linearize_closed_loop(double, ctl.gains)
    assert np.max(np.linalg.eigvals(A_cl).real) < -0.9


# ------------------------------------------------------------------------------------------ controller
def test_force_gives_the_top_link_its_virtual_acceleration(robot, rng):
    ctl = CEIC(robot)
    zero = CEIC(robot, reference=lambda t: (0.0, 0.0, 0.0))
    assert abs(zero.force(0.0, np.zeros(8))) < 1e-9
    for _ in range(5):
        q, v = random_state(rng, robot.n_links, scale=0.05, speed=0.1)
        step = ctl.step(0.3, np.r_[q, v])
        a = robot.forward_dynamics(q, v, step.tau)
        assert a[-1] == pytest.approx(step.w[-1], abs=1e-9)
        assert ctl.acceleration(0.3, np.r_[q, v]) == pytest.approx(a[0], abs=1e-9)
        np.testing.assert_allclose(step.targets[1], -np.arctan(step.w[0] / 9.81), atol=1e-12)


def test_bad_arguments(robot):
    # caller's mistakes (ControlError is for a BEM without equilibrium at run time)
    with pytest.raises(ArgumentError, match="levels"):
        CEIC(robot, gains=CEICGains((1.0, 1.0), (1.0, 1.0)))
    with pytest.raises(ShapeError, match="same length"):
        CEICGains((1.0, 2.0, 3.0), (1.0, 2.0))
    ctl = CEIC(robot, reference=lambda t: (0.0, 1.0))
    with pytest.raises(ArgumentError, match="3 finite numbers"):
        ctl.force(0.0, np.zeros(8))
    with pytest.raises(NonFiniteError, match="3 finite numbers"):
        CEIC(robot, reference=lambda t: (0.0, np.nan, 0.0)).force(0.0, np.zeros(8))


def test_short_closed_loop_run_tracks_and_balances(robot, tmp_path):
    from tripend_pin.figures.ceic import ceic_figures
    from tripend_pin.simulate import simulate

    ctl = CEIC(robot)
    res = simulate(robot, ctl, robot.upright_state(), 10.0, rate=500.0)
    assert res.success
    assert np.abs(res.x[:, 1:4]).max() < 0.1
    late = res.t > 8.0
    xd = np.array([default_reference(t)[0] for t in res.t[late]])
    assert np.abs(res.x[late, 0] - xd).max() < 0.06
    paths = ceic_figures(res, ctl, tmp_path, stride=50)
    assert len(paths) == 4
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_other_robots_get_their_own_stable_gains(experimental):
    from tripend_pin.control.ceic import linearize_closed_loop

    shipped = np.linalg.eigvals(linearize_closed_loop(experimental, DEFAULT_GAINS)[0]).real.max()
    assert shipped > 0  # the bundled robot's gains do not suit the rig
    ctl = CEIC(experimental)
    assert ctl.gains != DEFAULT_GAINS
    assert np.linalg.eigvals(linearize_closed_loop(experimental, ctl.gains)[0]).real.max() < -1.0

