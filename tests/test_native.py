"""The compiled engine against Pinocchio, scipy and physics.

* dynamics: link accelerations, their Jacobians, the whole model under a cart force and the
  cart force against Pinocchio (through the package's kernels) to 1e-12, for one to four
  links, Coulomb friction and a URDF of another layout; the Jacobians also against central
  differences of the compiled accelerations;
* DOP853: the same accepted steps and evaluations as scipy's DOP853 (Pinocchio right-hand
  side) on the bundled swing-up, states within what the amplification allows; the dense
  output against integrations that stop at the output times; the variational equations
  against central differences of the compiled flow and against scipy's variational
  integration on Pinocchio's derivatives;
* physics: without damping, friction and input the whole model keeps its energy
  (Pinocchio's ``energy``) to 1e-12 relative; extended precision returns to the start
  state of an unstable forward-and-back run 100 times closer than double precision;
* the fallback: ``TRIPEND_NATIVE=0`` (or more links than the engine takes) gives no engine
  and the design of the Pinocchio path, the same to round-off.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tripend_pin import CartPendulum, Parameters, trajio
from tripend_pin.design.solvers.bvp_problem import BVPProblem
from tripend_pin.native import MAX_LINKS, SeriesInput, engine_for, find_c_compiler
from tripend_pin.native.engine import ChainEngine

ROOT = Path(__file__).resolve().parent.parent
SINGLE = Parameters(l=(0.3,), a=(0.15,), m=(0.5,), J=(0.004,), d=(0.001,))
QUADRUPLE = Parameters(l=(0.25, 0.3, 0.35, 0.4), a=(0.13, 0.15, 0.17, 0.19), m=(0.5, 0.45, 0.4, 0.35),
                       J=(0.0026, 0.0034, 0.0041, 0.0047), d=(0.002,) * 4)
COULOMB = Parameters.preset("adjusted").replace(c=(0.02, 0.01, 0.015), c0=0.5)
ROBOTS = {"n1": SINGLE, "adjusted": Parameters.preset("adjusted"), "experimental": Parameters.preset("experimental"),
          "n4": QUADRUPLE, "coulomb": COULOMB}

pytestmark = pytest.mark.skipif(find_c_compiler() is None and not os.environ.get("CI"),
                                reason="no C compiler: the package computes with Pinocchio")


@pytest.fixture(scope="module")
def swing_up():
    return trajio.load(ROOT / "trajectories" / "swing_up.npz")


def _engine(params: Parameters) -> tuple[CartPendulum, ChainEngine]:
    robot = CartPendulum.from_parameters(params)
    engine = engine_for(robot)
    assert engine is not None
    return robot, engine


def _random_state(rng, n):
    return rng.uniform(-np.pi, np.pi, n), rng.uniform(-4.0, 4.0, n), float(rng.uniform(-30.0, 30.0))


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_link_dynamics_and_jacobians_are_pinocchios(name, rng):
    robot, engine = _engine(ROBOTS[name])
    kernels, n = robot.kernels(), robot.n_links
    for _ in range(20):
        th, w, u = _random_state(rng, n)
        acc = engine.link_acceleration(th, w, u)
        ref = kernels.link_acceleration(th, w, u)
        assert np.max(np.abs(acc - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))
        J, acc2, du = engine.link_jacobian(th, w, u)
        Jr, _, dur = kernels.link_jacobian(th, w, u)  # Pinocchio's ABA derivatives
        assert np.array_equal(acc, acc2)
        assert np.max(np.abs(J - Jr)) <= 1e-12 * max(1.0, np.max(np.abs(Jr)))
        assert np.max(np.abs(du - dur)) <= 1e-12 * max(1.0, np.max(np.abs(dur)))


@pytest.mark.parametrize("name", ["adjusted", "coulomb", "n4"])
def test_jacobians_against_central_differences(name, rng):
    robot, engine = _engine(ROBOTS[name])
    n, h = robot.n_links, 1e-6
    th, w, u = _random_state(rng, n)
    J, _, du = engine.link_jacobian(th, w, u)
    y = np.concatenate([th, w])
    for j in range(2 * n):
        e = np.zeros(2 * n)
        e[j] = h
        yp, ym = y + e, y - e
        fd = (engine.link_acceleration(yp[:n], yp[n:], u) - engine.link_acceleration(ym[:n], ym[n:], u)) / (2 * h)
        assert np.allclose(J[:, j], fd, rtol=1e-6, atol=1e-6)
    fd = (engine.link_acceleration(th, w, u + h) - engine.link_acceleration(th, w, u - h)) / (2 * h)
    assert np.allclose(du, fd, rtol=1e-7, atol=1e-8)


@pytest.mark.parametrize("name", ["n1", "experimental", "coulomb", "n4"])
def test_whole_model_under_force_and_cart_force_are_pinocchios(name, rng):
    robot, engine = _engine(ROBOTS[name])
    n = robot.n_links
    for _ in range(20):
        th, w, u = _random_state(rng, n)
        x = np.concatenate([[rng.uniform(-0.5, 0.5)], th, [rng.uniform(-2, 2)], w])
        F = float(rng.uniform(-50, 50))
        ref = robot.dynamics_force(x, F)[n + 1:]
        assert np.max(np.abs(engine.forward_force(x, F) - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))
        assert engine.cart_force(x, u) == pytest.approx(robot.cart_force(x, u), rel=1e-12, abs=1e-12)


def test_urdf_robot_of_another_layout():
    from tripend_pin.urdf import example_robot_data_urdf

    with pytest.warns(UserWarning):
        double = CartPendulum.from_urdf(example_robot_data_urdf(
            "double_pendulum_description/urdf/double_pendulum_simple.urdf"))
    engine = engine_for(double)
    assert engine is not None
    th, w = np.array([2.0, -1.0]), np.array([1.5, -2.0])
    ref = double.kernels().link_acceleration(th, w, 3.0)
    assert np.allclose(engine.link_acceleration(th, w, 3.0), ref, rtol=1e-12, atol=1e-12)


def test_dop853_takes_scipys_steps_on_pinocchio(swing_up):
    m = swing_up
    prob = BVPProblem(m.robot, m.series, m.x[0, [1, 2, 3, 5, 6, 7]], m.x[-1, [1, 2, 3, 5, 6, 7]])
    assert prob.engine is not None
    T = m.duration
    for rtol in (1e-9, 1e-12):
        sol = solve_ivp(prob.rhs(m.p), (0.0, T), prob.ya, method="DOP853", rtol=rtol, atol=rtol)  # Pinocchio
        res = prob.engine.integrate(m.series.acceleration_input(m.p), (0.0, T), prob.ya, "links", rtol=rtol)
        assert res.success and res.nfev == sol.nfev and res.nsteps == sol.t.size - 1
        # the swing-up's upright end amplifies the round-off of the two right-hand sides (about 1e5-fold)
        assert np.max(np.abs(res.y_end - sol.y[:, -1])) < 1e-6
        early = solve_ivp(prob.rhs(m.p), (0.0, 0.5), prob.ya, method="DOP853", rtol=rtol, atol=rtol)
        mine = prob.engine.integrate(m.series.acceleration_input(m.p), (0.0, 0.5), prob.ya, "links", rtol=rtol)
        assert np.max(np.abs(mine.y_end - early.y[:, -1])) < 1e-12


def test_dense_output_matches_integrations_to_the_output_times(swing_up):
    m = swing_up
    robot, engine = m.robot, engine_for(m.robot)
    assert engine is not None
    u = m.series.acceleration_input(m.p)
    grid = np.linspace(0.0, 1.0, 11)
    dense = engine.integrate(u, (0.0, 1.0), m.x[0], "full", rtol=1e-13, t_eval=grid)
    assert dense.y.shape == (robot.nx, grid.size) and np.array_equal(dense.t, grid)
    for j, t in enumerate(grid[1:], start=1):
        stop = engine.integrate(u, (0.0, t), m.x[0], "full", rtol=1e-13)
        assert np.max(np.abs(dense.y[:, j] - stop.y_end)) < 1e-10
    back = engine.integrate(u, (1.0, 0.0), dense.y[:, -1], "full", rtol=1e-13, t_eval=grid[::-1])
    assert np.max(np.abs(back.y[:, ::-1] - dense.y)) < 1e-9


def test_variational_equations_against_differences_and_pinocchio(swing_up):
    m = swing_up
    prob = BVPProblem(m.robot, m.series, m.x[0, [1, 2, 3, 5, 6, 7]], m.x[-1, [1, 2, 3, 5, 6, 7]])
    engine = prob.engine
    assert engine is not None
    t1 = 0.6
    y1, Phi, Psi = prob.flow(0.0, t1, prob.ya, m.p)
    h = 1e-6
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        yp = engine.integrate(m.series.acceleration_input(m.p), (0.0, t1), prob.ya + e, rtol=1e-13).y_end
        ym = engine.integrate(m.series.acceleration_input(m.p), (0.0, t1), prob.ya - e, rtol=1e-13).y_end
        assert np.allclose(Phi[:, j], (yp - ym) / (2 * h), rtol=1e-5, atol=1e-6)
    for j in range(m.p.size):
        e = np.zeros(m.p.size)
        e[j] = h
        yp = engine.integrate(m.series.acceleration_input(m.p + e), (0.0, t1), prob.ya, rtol=1e-13).y_end
        ym = engine.integrate(m.series.acceleration_input(m.p - e), (0.0, t1), prob.ya, rtol=1e-13).y_end
        assert np.allclose(Psi[:, j], (yp - ym) / (2 * h), rtol=1e-5, atol=1e-6)
    prob.engine = None  # the Pinocchio path: scipy's DOP853 on the ABA derivatives
    y1r, Phir, Psir = prob.flow(0.0, t1, prob.ya, m.p)
    assert np.max(np.abs(y1 - y1r)) < 1e-11
    assert np.max(np.abs(Phi - Phir)) < 1e-9 * np.max(np.abs(Phir))
    assert np.max(np.abs(Psi - Psir)) < 1e-9 * np.max(np.abs(Psir))


@pytest.mark.parametrize("extended", [False, True])
def test_energy_is_kept_without_damping_and_input(extended, rng):
    params = Parameters.preset("adjusted").replace(d=(0.0, 0.0, 0.0), d0=0.0)
    robot, engine = _engine(params)
    n, nq = robot.n_links, robot.nq
    x0 = np.concatenate([[0.0], rng.uniform(-1, 1, n) + np.pi, [0.3], rng.uniform(-2, 2, n)])
    still = SeriesInput(np.array([1.0]), np.array([0.0]), True)  # u = 0: the cart keeps its speed
    res = engine.integrate(still, (0.0, 3.0), x0, "full", rtol=1e-14, extended=extended)
    assert res.success and res.y_end[nq] == x0[nq]
    # the frame moving with the cart is inertial and the cart rests in it: the links' energy is conserved
    energy = [robot.energy(x[:nq], np.r_[0.0, x[nq + 1:]]) for x in (x0, res.y_end)]
    assert abs(energy[1] - energy[0]) <= 1e-12 * abs(energy[0])


def test_extended_precision_returns_closer_on_an_unstable_run(swing_up):
    m = swing_up
    engine = engine_for(m.robot)
    assert engine is not None
    if engine.mantissa_bits <= 53:
        pytest.skip("long double is double on this platform")
    u = m.series.acceleration_input(m.p)
    miss = {}
    for extended, rtol in ((False, 1e-14), (True, 1e-17)):
        fwd = engine.integrate(u, (0.0, m.duration), m.x[0], "full", rtol=rtol, extended=extended)
        back = engine.integrate(u, (m.duration, 0.0), fwd.y_end, "full", rtol=rtol, extended=extended)
        miss[extended] = float(np.max(np.abs(back.y_end - m.x[0])))
    assert miss[True] * 100 < miss[False]


def test_the_fallback_designs_the_same(tmp_path):
    code = ("import numpy as np; from tripend_pin import CartPendulum; from tripend_pin.native import engine_for;"
            "from tripend_pin.design import periodic_orbit; r = CartPendulum.default();"
            "print(engine_for(r) is None); m = periodic_orbit(r); np.save(%r, m.p)")
    out = {}
    for flag in ("1", "0"):
        env = {**os.environ, "TRIPEND_NATIVE": flag}
        path = tmp_path / f"p{flag}.npy"
        proc = subprocess.run([sys.executable, "-c", code % str(path)], env=env, capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.split()[0] == ("True" if flag == "0" else "False")
        out[flag] = np.load(path)
    assert np.max(np.abs(out["1"] - out["0"])) < 1e-8


def test_too_many_links_fall_back_and_engines_pickle():
    n = MAX_LINKS + 1
    long = CartPendulum.from_parameters(Parameters(l=(0.1,) * n, a=(0.05,) * n, m=(0.1,) * n, J=(1e-4,) * n,
                                                   d=(0.0,) * n))
    assert engine_for(long) is None
    robot, engine = _engine(SINGLE)
    copy = pickle.loads(pickle.dumps(engine))
    th, w = np.array([0.3]), np.array([1.0])
    assert np.array_equal(copy.link_acceleration(th, w, 2.0), engine.link_acceleration(th, w, 2.0))


def test_collocation_terms_are_pinocchios(swing_up, rng):
    m = swing_up
    native = BVPProblem(m.robot, m.series, m.x[0, [1, 2, 3, 5, 6, 7]], m.x[-1, [1, 2, 3, 5, 6, 7]])
    pinocchio = BVPProblem(m.robot, m.series, native.ya, native.yb)
    pinocchio.engine = None
    t = np.linspace(0.0, m.duration, 40)
    y = rng.uniform(-3.0, 3.0, (6, t.size))
    f, fr = native.fun(t, y, m.p), pinocchio.fun(t, y, m.p)
    assert np.max(np.abs(f - fr)) <= 1e-12 * np.max(np.abs(fr))
    (dy, dp), (dyr, dpr) = native.fun_jac(t, y, m.p), pinocchio.fun_jac(t, y, m.p)
    assert np.max(np.abs(dy - dyr)) <= 1e-12 * np.max(np.abs(dyr))
    assert np.max(np.abs(dp - dpr)) <= 1e-12 * np.max(np.abs(dpr))


def test_a_non_finite_state_gives_nan_as_pinocchio_does():
    robot, engine = _engine(ROBOTS["adjusted"])
    th, w = np.array([np.nan, 0.1, 0.2]), np.zeros(3)
    assert np.all(np.isnan(robot.kernels().link_acceleration(th, w, 1.0)))
    assert np.all(np.isnan(engine.link_acceleration(th, w, 1.0)))
    J, acc, du = engine.link_jacobian(th, w, 1.0)
    assert np.all(np.isnan(J)) and np.all(np.isnan(acc)) and np.all(np.isnan(du))
    Y = np.array([[0.1, 0.2, 0.3, 0.0, 0.0, 0.0], [np.inf, 0.0, 0.0, 0.0, 0.0, 0.0]])
    acc_b, J_b, du_b = engine.link_batch(Y, np.array([1.0, 1.0]), True)
    assert np.all(np.isfinite(acc_b[0])) and np.all(np.isnan(acc_b[1])) and np.all(np.isnan(J_b[1]))
    assert np.allclose(acc_b[0], robot.kernels().link_acceleration(Y[0, :3], Y[0, 3:], 1.0), rtol=1e-12)


def test_a_robot_the_closed_form_does_not_reproduce_gets_no_engine(monkeypatch):
    from tripend_pin.errors import ExportError, RepresentationError
    from tripend_pin.export import chain_constants as export_constants
    from tripend_pin.native import chain_constants

    robot = CartPendulum.default()
    pinocchio = robot.cart_force
    monkeypatch.setattr(robot, "cart_force", lambda x, u: pinocchio(x, u) * 1.01)  # a model 1 % off the closed form
    with pytest.raises(RepresentationError, match="not the planar chain's closed form"):
        chain_constants(robot)
    with pytest.raises(ExportError, match="not the planar chain's closed form"):
        export_constants(robot)
    assert engine_for(robot) is None
