"""The compiled closed-loop pieces against Pinocchio and the Python paths they replace.

* the plant step: RK4 on the compiled closed form against the simulator's RK4 on Pinocchio
  (relative coordinates) for both inputs, with process noise (the generalised force mapped from
  relative coordinates) and Coulomb friction; the noise mapping against the mass matrix; the
  cart-acceleration input against the internal dynamics and the cart force; the guards;
* the simulator: the same closed loops on both paths (states to 1e-12 of their size, the same
  events), with noise, impulses, sub-steps and the acceleration input; the bundled sequence's
  summary with ``TRIPEND_NATIVE=0`` in a subprocess; the fallbacks;
* the TV-LQR law bit for bit against the Python law, its cart force against Pinocchio's;
* the CEIC's Newton iterates and top level against the Pinocchio path, and its closed loop;
* the rig pipeline's kernels: the EKF's prediction against the Taylor step of Pinocchio's
  linearisation, the Riccati RK4 against the Python one, the momentum regressors against
  Pinocchio's ``computeJointTorqueRegressor``.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tripend_pin import CartPendulum, Parameters, trajio
from tripend_pin.control.ceic import CEIC
from tripend_pin.control.tvlqr import tvlqr
from tripend_pin.design.catalog import periodic_orbit
from tripend_pin.native import CascadeKernels, PlantStep, TaylorStep, engine_for, find_c_compiler
from tripend_pin.simulate import simulate
from tripend_pin.simulate_step import compiled_plant, rk4, rk4_weights, step_loop

ROOT = Path(__file__).resolve().parent.parent
COULOMB = Parameters.preset("adjusted").replace(c=(0.02, 0.01, 0.015), c0=0.5)
QUADRUPLE = Parameters(l=(0.25, 0.3, 0.35, 0.4), a=(0.13, 0.15, 0.17, 0.19), m=(0.5, 0.45, 0.4, 0.35),
                       J=(0.0026, 0.0034, 0.0041, 0.0047), d=(0.002,) * 4)
SINGLE = Parameters(l=(0.3,), a=(0.15,), m=(0.5,), J=(0.004,), d=(0.001,))
ROBOTS = {"adjusted": Parameters.preset("adjusted"), "coulomb": COULOMB, "n1": SINGLE, "n4": QUADRUPLE}

pytestmark = pytest.mark.skipif(find_c_compiler() is None and not os.environ.get("CI"),
                                reason="no C compiler: the package computes with Pinocchio")


def _robot(name: str) -> CartPendulum:
    return CartPendulum.from_parameters(ROBOTS[name])


def _state(rng, n):
    return np.concatenate([rng.uniform(-0.3, 0.3, 1), rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n + 1)])


def _python_steps(robot, x, input, c, w, h, steps):
    """The simulator's RK4 on Pinocchio in relative coordinates (the noise mapped by T^T)."""
    ker = robot.kernels()
    q, v = ker.state_rel(x)
    ext = None if w is None else ker.maps.TT @ w
    if input == "force":
        def accel(t, qt, vt):
            return ker.acceleration_force(qt, vt, c, ext)
        force = c
    else:
        def accel(t, qt, vt):
            return ker.acceleration_cart(qt, vt, c, ext)[0]
        force = ker.acceleration_cart(q, v, c, ext)[1]
    a_first = ker.maps.T @ accel(0.0, q, v)
    W = rk4_weights(h)
    for _ in range(steps):
        q, v = rk4(accel, 0.0, q, v, h, accel(0.0, q, v), W)
    return ker.state_abs(q, v), a_first, force


@pytest.mark.parametrize("name", sorted(ROBOTS))
@pytest.mark.parametrize("input", ["force", "acceleration"])
def test_plant_steps_are_the_simulators_rk4_on_pinocchio(name, input, rng):
    robot = _robot(name)
    step = PlantStep(engine_for(robot), input)
    n = robot.n_links
    for steps in (1, 4, 10):
        x = _state(rng, n)
        c, w = float(rng.uniform(-20, 20)), rng.normal(0.0, 1.0, n + 1)
        for ext in (None, w):
            ref, a_ref, f_ref = _python_steps(robot, x, input, c, ext, 1e-3, steps)
            step.x[:] = x
            if ext is not None:
                step.ext[:] = ext
            assert step.step(c, 1e-3, steps, ext is not None) == 0
            assert np.max(np.abs(step.x_out - ref)) <= 1e-13 * max(1.0, np.max(np.abs(ref)))
            assert np.max(np.abs(step.a_first[:n + 1] - a_ref)) <= 1e-12 * max(1.0, np.max(np.abs(a_ref)))
            assert step.a_first[n + 1] == pytest.approx(f_ref, rel=1e-12, abs=1e-11)


def test_process_noise_is_a_generalised_force_in_absolute_coordinates(robot, rng):
    step = PlantStep(engine_for(robot))
    ker, nq = robot.kernels(), robot.nq
    for _ in range(10):
        x, F, w = _state(rng, robot.n_links), float(rng.uniform(-10, 10)), rng.normal(0.0, 2.0, nq)
        a0, _ = step.accelerations(x, F)
        aw, _ = step.accelerations(x, F, w)
        # the force changes the accelerations by M_abs(q)^-1 w (the absolute mass matrix)
        assert np.allclose(robot.mass_matrix(x[:nq]) @ (aw - a0), w, rtol=1e-12, atol=1e-12)
        # and is Pinocchio's generalised force T^T w in relative coordinates
        qr, vr = ker.state_rel(x)
        ref = ker.maps.T @ ker.acceleration_force(qr, vr, F, ker.maps.TT @ w)
        assert np.max(np.abs(aw - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))


@pytest.mark.parametrize("name", ["coulomb", "n4"])
def test_cart_acceleration_input_follows_the_internal_dynamics(name, rng):
    robot = _robot(name)
    step, n = PlantStep(engine_for(robot), "acceleration"), robot.n_links
    for _ in range(10):
        x, u = _state(rng, n), float(rng.uniform(-30, 30))
        a, f = step.accelerations(x, u)
        assert a[0] == u
        ref = robot.internal_dynamics(x[1:n + 1], x[n + 2:], u)
        assert np.max(np.abs(a[1:] - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))
        assert f == pytest.approx(robot.cart_force(x, u), rel=1e-12, abs=1e-12)
        # the force realises the acceleration on the whole model
        fwd, _ = PlantStep(engine_for(robot)).accelerations(x, f)
        assert np.allclose(fwd, a, rtol=1e-10, atol=1e-10)


def test_guards_and_a_singular_state(robot):
    step = PlantStep(engine_for(robot), "force", (100.0, 1.0))
    x = robot.upright_state()
    step.x[:] = x
    assert step.step(0.0, 1e-3, 1) == 0
    step.x[:] = x + np.r_[0, 0, 0, 0, 0, 0, 0, 150.0]
    assert step.step(0.0, 1e-3, 1) == 2  # runaway
    step.x[:] = x + np.r_[1.5, 0, 0, 0, 0, 0, 0, 0]
    assert step.step(0.0, 1e-3, 1) == 3  # track end
    step.x[:] = x + np.r_[0, np.nan, 0, 0, 0, 0, 0, 0]
    assert step.step(0.0, 1e-3, 1) == -1 and np.all(np.isnan(step.x_out))
    copy = pickle.loads(pickle.dumps(step))  # a copy with buffers of its own
    copy.x[:] = step.x
    assert copy.step(0.0, 1e-3, 1) == -1 and copy.x is not step.x


# ---------------------------------------------------------------------------- the simulator on both paths
@pytest.fixture(scope="module")
def orbit_lqr():
    robot = CartPendulum.default()
    orbit = periodic_orbit(robot)
    return robot, orbit, tvlqr(robot, orbit)


def _both_paths(robot, controller, x0, duration, **kw):
    from tripend_pin.simulate import _prepare

    settings = dict(rate=1000.0, input="force", limits=True, process_noise=0.0, measurement_noise=0.0, seed=3,
                    impulses=(), t0=0.0, max_step=1e-3, runaway_speed=100.0)
    settings.update(kw)
    run = _prepare(robot, controller, x0, duration, **settings)
    plant = compiled_plant(robot, run)
    assert plant is not None
    return step_loop(robot.kernels(), run), step_loop(robot.kernels(), run, plant)


@pytest.mark.parametrize("case", ["plain", "noise", "acceleration", "impulses", "substeps", "odd rate"])
def test_closed_loop_is_the_same_on_both_paths(orbit_lqr, case):
    robot, orbit, lqr = orbit_lqr
    x0 = orbit.state(0.0)
    x0[1:robot.nq] += 0.01
    kw = {"plain": {}, "noise": {"process_noise": 0.1, "measurement_noise": 1e-4},
          "acceleration": {"input": "acceleration", "process_noise": 0.1},
          "impulses": {"impulses": [(0.0, np.r_[0.0, 0.001, 0.0, 0.0]), (0.5, np.r_[0.01, 0.001, 0.0, 0.0]),
                                    (0.5005, np.r_[0.0, 0.002, 0.0, 0.001]), (0.7, np.r_[0.0, 0.0, 0.0, 0.002])]},
          "substeps": {"max_step": 2.5e-4}, "odd rate": {"rate": 300.0, "max_step": 1e-3}}[case]
    py, cc = _both_paths(robot, lqr, x0, 2.0005 if case == "odd rate" else 2.0, **kw)
    assert py.x.shape == cc.x.shape and np.array_equal(py.t, cc.t)
    rel = np.linalg.norm(cc.x - py.x, axis=1) / np.linalg.norm(py.x, axis=1)
    # the round-off of the two right-hand sides grows along the orbit's unstable stretches (2e-13 in
    # the plain run); noise, impulses (mapped through relative coordinates on the compiled path) and
    # a coarser hold grow it to a few 1e-12
    assert np.max(rel) <= (1e-12 if case in ("plain", "substeps") else 1e-10)
    assert np.max(np.abs(cc.u - py.u)) <= 1e-9 * max(1.0, np.max(np.abs(py.u)))
    assert np.max(np.abs(cc.force - py.force)) <= 1e-9 * max(1.0, np.max(np.abs(py.force)))
    assert np.array_equal(cc.saturated, py.saturated)
    assert [(e.time, e.kind, e.detail) for e in cc.events] == [(e.time, e.kind, e.detail) for e in py.events]
    if case == "impulses":
        assert sum(e.kind == "impulse" for e in py.events) == 4


def test_terminal_events_are_the_same_on_both_paths(orbit_lqr):
    robot, orbit, lqr = orbit_lqr
    x0 = orbit.state(0.0)
    x0[1:robot.nq] += 0.3  # too far: the loop loses the orbit
    py, cc = _both_paths(robot, lqr, x0, 3.0)
    assert py.stop is not None and py.stop.kind in ("track_end", "runaway")
    assert (cc.stop.time, cc.stop.kind) == (py.stop.time, py.stop.kind) and py.x.shape == cc.x.shape
    bad = robot.upright_state()
    bad[robot.nq] = 200.0
    py, cc = _both_paths(robot, lqr, bad, 1.0)
    assert py.stop.kind == cc.stop.kind == "runaway" and py.t.size == cc.t.size == 1 and np.isnan(cc.u[0])


def test_the_fallbacks(orbit_lqr):
    robot, orbit, lqr = orbit_lqr
    from tripend_pin.simulate import _prepare

    run = _prepare(robot, lqr, orbit.state(0.0), 0.1, rate=None, input="force", limits=True, process_noise=0.0,
                   measurement_noise=0.0, seed=None, impulses=(), t0=0.0, max_step=1e-3, runaway_speed=100.0)
    assert compiled_plant(robot, run) is None  # a continuous controller changes the command at every stage
    res = simulate(robot, lqr, orbit.state(0.0), 0.1, rate=None)
    assert res.success and res.t.size == 101


def _run_in_subprocess(code: str, native: bool, tmp_path: Path) -> dict:
    env = {**os.environ, "TRIPEND_NATIVE": "1" if native else "0"}
    out = tmp_path / f"out{int(native)}.json"
    proc = subprocess.run([sys.executable, "-c", code, str(out)], env=env, capture_output=True, text=True,
                          timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return json.loads(out.read_text())


def test_bundled_sequence_summary_without_the_engine(tmp_path):
    code = """if True:
        import json, sys
        import numpy as np
        from tripend_pin import CartPendulum, trajio
        from tripend_pin.closed_loop import run_sequence
        from tripend_pin.native import engine_for
        robot = CartPendulum.default()
        seq = trajio.load("trajectories/sequence.npz", robot=robot)
        run = run_sequence(robot, seq)
        json.dump({"native": engine_for(robot) is not None, "phases": [p.as_dict() for p in run.phases],
                   "x_end": run.result.x[-1].tolist(), "n": int(run.result.t.size)}, open(sys.argv[1], "w"))
    """
    cc, py = _run_in_subprocess(code, True, tmp_path), _run_in_subprocess(code, False, tmp_path)
    assert cc["native"] and not py["native"] and cc["n"] == py["n"]
    assert np.max(np.abs(np.array(cc["x_end"]) - py["x_end"])) <= 1e-9
    for a, b in zip(cc["phases"], py["phases"], strict=True):
        assert a["name"] == b["name"]
        for key in ("peak_acceleration", "peak_force", "max_tracking_error", "final_state_error"):
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-9), key


# ---------------------------------------------------------------------------- the TV-LQR law
def test_compiled_law_is_the_python_law_bit_for_bit(orbit_lqr, rng):
    robot, orbit, lqr = orbit_lqr
    swing = trajio.load(ROOT / "trajectories" / "swing_up.npz", robot=robot)
    engine = engine_for(robot)
    for ctl, span in ((lqr, orbit.duration), (tvlqr(robot, swing, t_start=0.3), swing.duration)):
        sched = ctl.schedule
        law = sched.compiled(engine)
        h = sched.table.step
        ts = np.concatenate([rng.uniform(-2 * span, 4 * span, 3000), np.arange(-3, 50) * h,
                             [0.0, -0.0, span, 2 * span, np.nextafter(span, 0.0), 0.3, 0.3 + span]])
        turns = np.r_[0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]
        for t in ts.tolist():
            x = ctl.reference_state(t) + rng.normal(0.0, 0.4, robot.nx) + 2 * np.pi * rng.integers(-2, 3) * turns
            u = sched.acceleration(t, x)
            assert law.acceleration(t, x) == u  # bit for bit
            assert law.force(t, x) == engine.cart_force(x, u)
            assert law.force(t, x) == pytest.approx(robot.cart_force(x, u), rel=1e-12, abs=1e-12)
        x = ctl.reference_state(0.5)
        assert ctl.force(0.5, x) == law.force(0.5, x)
        copy = pickle.loads(pickle.dumps(ctl))
        assert copy.force(0.5, x) == ctl.force(0.5, x) and copy.acceleration(0.7, x) == ctl.acceleration(0.7, x)


def test_compiled_law_is_shareable_between_threads(orbit_lqr):
    from concurrent.futures import ThreadPoolExecutor

    robot, orbit, lqr = orbit_lqr
    states = [orbit.state(0.01 * k) + 0.01 for k in range(200)]
    ref = [lqr.force(0.01 * k, x) for k, x in enumerate(states)]

    def work(_):
        return [lqr.force(0.01 * k, x) for k, x in enumerate(states)]

    with ThreadPoolExecutor(4) as pool:
        for got in pool.map(work, range(8)):
            assert got == ref


# ---------------------------------------------------------------------------- the CEIC
@pytest.mark.parametrize("name", ["adjusted", "n4"])
def test_ceic_newton_takes_the_pinocchio_iterates(name, rng):
    robot = _robot(name)
    native = CEIC(robot, reference=lambda t: (0.0, 0.0, 0.0)).solver
    python = CEIC(robot, reference=lambda t: (0.0, 0.0, 0.0)).solver
    python.native = None
    kernels = CascadeKernels(engine_for(robot))
    nq = robot.nq
    for level in range(robot.n_links):
        for _ in range(8):
            q, v, w = rng.uniform(-0.15, 0.15, nq), rng.uniform(-1, 1, nq), float(rng.uniform(-2, 2))
            y0 = np.r_[rng.uniform(-0.5, 0.5, level + 1), q[level + 1:] + rng.uniform(-0.05, 0.05, nq - level - 1)]
            F = python.residual(level, y0, q, v, w)[0]
            assert kernels.newton(level, y0.tolist(), q, v, w, 1e300, 0) == 0
            assert kernels.residual == pytest.approx(np.max(np.abs(F)), rel=1e-12, abs=1e-13)
            y_py, res_py, it_py = python.solve_stacked(level, q, v, w, y0)
            y_cc, res_cc, it_cc = native.solve_stacked(level, q, v, w, y0)
            assert it_py == it_cc and res_cc <= python.tol
            assert np.max(np.abs(np.array(y_cc) - y_py)) <= 1e-11 * max(1.0, np.max(np.abs(y_py)))


def test_ceic_closed_loop_without_the_engine(tmp_path):
    code = """if True:
        import json, sys
        from tripend_pin import CartPendulum
        from tripend_pin.control.ceic import CEIC
        from tripend_pin.simulate import simulate
        robot = CartPendulum.default()
        res = simulate(robot, CEIC(robot), robot.upright_state(), 2.0, rate=1000.0, process_noise=0.05, seed=2)
        json.dump({"x": res.x.tolist(), "force": res.force.tolist(), "ok": bool(res.success)}, open(sys.argv[1], "w"))
    """
    cc, py = _run_in_subprocess(code, True, tmp_path), _run_in_subprocess(code, False, tmp_path)
    assert cc["ok"] and py["ok"]
    assert np.max(np.abs(np.array(cc["x"]) - py["x"])) <= 1e-10
    assert np.max(np.abs(np.array(cc["force"]) - py["force"])) <= 1e-8


def test_ceic_top_response_is_the_pinocchio_one(rng):
    robot = _robot("coulomb")
    kernels = CascadeKernels(engine_for(robot))
    ker, n = robot.kernels(), robot.n_links
    for _ in range(10):
        x, w_top = _state(rng, n), float(rng.uniform(-5, 5))
        a_free, b = kernels.top_response(x)
        tau = (w_top - a_free) / b
        qr, vr = ker.state_rel(x)
        top = (ker.maps.T @ ker.acceleration_force(qr, vr, tau))[-1]  # the top link under that force
        assert top == pytest.approx(w_top, rel=1e-10, abs=1e-10)
        m0 = ker.affine_in_force(qr, vr, ker.maps.friction(vr), 0.0)[1]  # Pinocchio's M^-1 e_0
        assert b == pytest.approx((ker.maps.T @ m0)[-1], rel=1e-12)


# ---------------------------------------------------------------------------- the rig pipeline's kernels
def test_ekf_prediction_is_the_taylor_step_of_pinocchios_linearisation(rng):
    robot = _robot("coulomb")
    step, n, h = TaylorStep(engine_for(robot), 1e-3), robot.n_links, 1e-3
    for _ in range(5):
        x, u = _state(rng, n), float(rng.uniform(-20, 20))
        A, _ = robot.linearize(x, u)  # Pinocchio's ABA derivatives, cart-acceleration input
        f = np.concatenate([x[n + 1:], [u], robot.internal_dynamics(x[1:n + 1], x[n + 2:], u)])
        hA = h * A
        x_next, F = step(x, u)
        assert np.allclose(x_next, x + h * f + 0.5 * h * hA @ f, rtol=1e-13, atol=1e-14)
        assert np.allclose(F, np.eye(robot.nx) + hA + 0.5 * hA @ hA, rtol=1e-12, atol=1e-14)


def test_compiled_riccati_takes_the_python_steps(orbit_lqr, monkeypatch):
    import tripend_pin.control.riccati as riccati

    robot, orbit, lqr = orbit_lqr
    A, B = robot.kernels().linearize_batch(orbit.states(np.linspace(0, 0.5, 201)), orbit.controls(np.linspace(
        0, 0.5, 201)))
    Q, R = np.diag(np.arange(1.0, robot.nx + 1)), np.eye(1)
    X_T = np.eye(robot.nx)
    compiled = riccati.riccati_backward(A, B, Q, R, 0.005, X_T)
    monkeypatch.setattr(riccati, "riccati_steps", lambda *args: None)
    python = riccati.riccati_backward(A, B, Q, R, 0.005, X_T)
    assert compiled.shape == python.shape == (101, robot.nx, robot.nx)
    assert np.max(np.abs(compiled - python)) <= 1e-13 * np.max(np.abs(python))
    assert np.array_equal(compiled, np.swapaxes(compiled, 1, 2))


@pytest.mark.parametrize("name", ["adjusted", "n4"])
def test_momentum_regressors_are_pinocchios(name, rng):
    import pinocchio as pin

    from tripend_pin.identification.regressors import base_columns
    from tripend_pin.native.batch import momentum_regressors

    robot = _robot(name)
    cols, nq = base_columns(robot.n_links), robot.nq
    regressors = momentum_regressors(robot, cols)
    assert regressors is not None and momentum_regressors(robot, cols) is regressors  # kept per robot
    Q, V = rng.uniform(-4, 4, (50, nq)), rng.uniform(-4, 4, (50, nq))
    Qp, Qm = Q + 1e-4 * V, Q - 2e-4 * V
    P, C, D, Dm = regressors(Q, V, Qp, Qm)
    free = pin.Model(robot.model)
    free.gravity = pin.Motion.Zero()
    fd, data, zero = free.createData(), robot.model.createData(), np.zeros(nq)
    for k in range(50):
        for got, ref in ((P[k], pin.computeJointTorqueRegressor(free, fd, Q[k], zero, V[k])),
                         (C[k], pin.computeJointTorqueRegressor(robot.model, data, Q[k], V[k], zero)),
                         (D[k], pin.computeJointTorqueRegressor(free, fd, Qp[k], zero, V[k])),
                         (Dm[k], pin.computeJointTorqueRegressor(free, fd, Qm[k], zero, V[k]))):
            assert np.max(np.abs(got - ref[1:, cols])) <= 1e-12 * max(1.0, np.max(np.abs(ref)))
