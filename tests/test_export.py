"""The controller export: closed form, tables, the generated C against the Python controller, bad input.

References: the closed form against ``tests/closed_form.chain_terms`` (the Euler-Lagrange model
typed independently) and Pinocchio; the tables and the compiled C step against the Python
controller (``closed_loop.stabilize``) evaluated directly; the compiled closed loop against the
Python closed loop.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from closed_form import chain_terms
from tripend_pin import CartPendulum, ExportError, Parameters, trajio
from tripend_pin.design.sequence import ManeuverSequence
from tripend_pin.design.transition_table import hold
from tripend_pin.errors import ArgumentError, TrajectoryFileError
from tripend_pin.export import MANIFEST, controller_export, export, write_export
from tripend_pin.export.chain import chain_constants
from tripend_pin.export.compiled import CompiledController, compile_controller, find_c_compiler
from tripend_pin.parameters import COULOMB_SMOOTHING
from tripend_pin.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent
QUADRUPLE = Parameters(l=(0.3, 0.3, 0.25, 0.2), a=(0.15, 0.14, 0.12, 0.1), m=(0.5, 0.4, 0.3, 0.2),
                       J=(0.004, 0.003, 0.002, 0.001), d=(0.003, 0.002, 0.002, 0.001))
SINGLE = Parameters(l=(0.3,), a=(0.15,), m=(0.5,), J=(0.004,), d=(0.001,))
COULOMB = Parameters.preset("adjusted").replace(c=(0.02, 0.01, 0.004), c0=0.3)

# Skipped with a message where there is no compiler; in CI (.ci/run installs Debian's gcc) they must run.
needs_cc = pytest.mark.skipif(find_c_compiler() is None and not os.environ.get("CI"),
                              reason="no C compiler on this system (cc, gcc, clang)")


@pytest.fixture(scope="module")
def sequence():
    """The shipped complete sequence with one second held at the hanging rest (a balancing LQR phase)."""
    seq = trajio.load(ROOT / "trajectories" / "sequence.npz")
    ms = [ph.maneuver for ph in seq.phases] + [hold(seq.robot, "ddd", 1.0)]
    return ManeuverSequence(ms, names=[ph.name for ph in seq.phases] + ["hold"])


@pytest.fixture(scope="module")
def exported(sequence):
    return controller_export(sequence)


@pytest.fixture(scope="module")
def compiled(exported, tmp_path_factory):
    if find_c_compiler() is None and not os.environ.get("CI"):
        pytest.skip("no C compiler on this system (cc, gcc, clang)")
    folder = tmp_path_factory.mktemp("c-export") / "controller"
    write_export(exported, "c", folder)
    return CompiledController(compile_controller(folder))


def _cart_force_reference(p, x, u):
    """F from the independently typed M, C, D, g (and the Coulomb friction of the relative rates, written
    with the difference matrix): link rows solved for the link accelerations."""
    n = p.n_links
    M, C, D, g = chain_terms(p, x[:n + 1], x[n + 1:])
    b = (C + D) @ x[n + 1:] + g
    E = np.eye(n + 1)
    E[2:, 1:-1] -= np.eye(n - 1)  # relative joint rates
    b += E.T @ (np.r_[p.c0, p.c] * np.tanh(E @ x[n + 1:] / COULOMB_SMOOTHING))
    a_l = np.linalg.solve(M[1:, 1:], -(M[1:, 0] * u + b[1:]))
    return M[0, 0] * u + M[0, 1:] @ a_l + b[0]


@pytest.mark.parametrize("params", [SINGLE, Parameters.preset("adjusted"), Parameters.preset("experimental"),
                                    QUADRUPLE, COULOMB], ids=["n1", "adjusted", "experimental", "n4", "coulomb"])
def test_closed_form_cart_force_matches_the_lagrangian_and_pinocchio(params, rng):
    robot = CartPendulum.from_parameters(params)
    c = chain_constants(robot)
    n = params.n_links
    for _ in range(30):
        x = np.concatenate([rng.uniform(-0.5, 0.5, 1), rng.uniform(-np.pi, np.pi, n), rng.uniform(-4, 4, n + 1)])
        u = rng.uniform(-30, 30)
        ref = _cart_force_reference(params, x, u)
        assert c.cart_force(x, u) == pytest.approx(ref, rel=1e-11, abs=1e-11)
        assert robot.cart_force(x, u) == pytest.approx(ref, rel=1e-11, abs=1e-11)


def test_urdf_robot_of_another_layout_is_represented():
    from tripend_pin.urdf import example_robot_data_urdf

    with pytest.warns(UserWarning):
        double = CartPendulum.from_urdf(example_robot_data_urdf(
            "double_pendulum_description/urdf/double_pendulum_simple.urdf"))
    c = chain_constants(double, probes=64)
    x = np.array([0.1, 2.0, -1.0, 0.3, 1.5, -2.0])
    assert c.cart_force(x, 3.0) == pytest.approx(double.cart_force(x, 3.0), rel=1e-12)


def test_sampled_tables_are_the_python_law_at_the_control_instants(exported, sequence, rng):
    tb = exported.sample()
    assert tb.t[0] == 0.0 and tb.t[-1] == sequence.duration
    assert np.allclose(np.diff(tb.t), 1e-3, atol=1e-12)
    n = sequence.robot.n_links
    from tripend_pin.state import wrap_angle_error

    for k in rng.choice(tb.t.size, 300, replace=False):
        t = float(tb.t[k])
        x = exported.controller.reference_state(t) + rng.normal(0.0, 0.05, sequence.robot.nx)
        u_table = tb.u_ff[k] - tb.gain[k] @ wrap_angle_error(x - tb.x_ref[k], n)
        assert u_table == pytest.approx(exported.controller.acceleration(t, x), rel=1e-12, abs=1e-10)
        f0 = sequence.robot.cart_force(tb.x_ref[k], tb.u_ff[k])
        assert tb.f_ff[k] == pytest.approx(f0, rel=1e-12, abs=1e-12)
        assert tb.phase[k] == min(int(np.searchsorted(sequence.boundaries, t, side="right")) - 1,
                                  len(sequence.phases) - 1)
    # the zero-error force follows the design's feedforward (the controller's spline of it)
    assert np.max(np.abs(tb.f_ff[:-1] - sequence.forces(tb.t[:-1]))) < 0.05 * np.max(np.abs(tb.f_ff))


def test_mat_round_trip_through_scipy_is_exact(exported, tmp_path):
    files = write_export(exported, "mat", tmp_path / "mat")
    assert [f.name for f in files] == ["tripend_controller.mat", MANIFEST]
    d = scipy.io.loadmat(files[0])
    tb = exported.sample()
    assert np.array_equal(d["t"][:, 0], tb.t) and np.array_equal(d["x_ref"], tb.x_ref)
    assert np.array_equal(d["u_ff"][:, 0], tb.u_ff) and np.array_equal(d["f_ff"][:, 0], tb.f_ff)
    assert np.array_equal(d["K"], tb.gain) and np.array_equal(d["phase"][:, 0], tb.phase)
    assert [str(s[0]) for s in d["state_order"].ravel()] == exported.metadata["state_order"]
    assert [str(s[0]) for s in d["phase_names"].ravel()] == [p.name for p in exported.phases]
    assert float(d["limits"]["f_max"][0, 0].item()) == exported.robot.parameters.f_max
    assert int(d["format_version"][0, 0]) == 1
    meta = json.loads(str(d["metadata"][0]))
    assert meta["robot"]["parameters"] == exported.robot.parameters.to_dict()
    assert meta["phases"][0]["design_settings"] == exported.sequence.phases[0].maneuver.settings


def test_csv_tables_round_trip_exactly(exported, tmp_path):
    write_export(exported, "csv", tmp_path / "csv")
    tb = exported.sample()
    ref = np.genfromtxt(tmp_path / "csv" / "reference.csv", delimiter=",", names=True)
    assert ref.dtype.names[:3] == ("t", "phase", "x_c")
    assert np.array_equal(ref["t"], tb.t) and np.array_equal(ref["theta_3"], tb.x_ref[:, 3])
    gains = np.genfromtxt(tmp_path / "csv" / "gains.csv", delimiter=",", skip_header=1)
    assert np.array_equal(gains[:, 2:], tb.gain)
    manifest = json.loads((tmp_path / "csv" / MANIFEST).read_text())
    assert manifest["version"] == 1 and manifest["export_format"] == "csv"
    assert set(manifest["files"]) == {"reference.csv", "feedforward.csv", "gains.csv", "phases.csv", "limits.csv"}


@needs_cc
def test_c_step_equals_the_python_controller(compiled, exported, sequence, rng):
    T = sequence.duration
    b = sequence.boundaries
    ts = np.concatenate([rng.uniform(-0.3, T + 0.3, 500), b, np.nextafter(b, -np.inf), np.nextafter(b, np.inf),
                         [T + 1e-9]])
    worst_f = worst_u = 0.0
    for t in ts.tolist():
        x = sequence.state(min(max(t, 0.0), T)) + rng.normal(0.0, 0.05, sequence.robot.nx)
        ph, f, u = exported.step(t, x)
        ph_c, f_c, u_c = compiled.step(t, x)
        assert ph_c == ph
        worst_f = max(worst_f, abs(f_c - f) / max(abs(f), 1.0))
        worst_u = max(worst_u, abs(u_c - u) / max(abs(u), 1.0))
    assert worst_u <= 1e-12 and worst_f <= 1e-12
    assert compiled.step(T + 0.5, sequence.state(T))[0] == -1
    assert compiled.step(float("nan"), sequence.state(0.0)) == (-2, 0.0, 0.0)


@needs_cc
def test_c_step_of_a_robot_with_coulomb_friction_equals_the_python_controller(tmp_path, rng):
    robot = CartPendulum.from_parameters(COULOMB)
    exp = controller_export(ManeuverSequence([hold(robot, "ddd", 1.0)], names=["hold"]))
    write_export(exp, "c", tmp_path / "coulomb")
    cc = CompiledController(compile_controller(tmp_path / "coulomb"))
    worst = 0.0
    for _ in range(200):  # rates from well inside the smoothing band to fast swings
        rates = rng.normal(0.0, 1.0, 4) * 10.0 ** rng.uniform(-3, 0.5)
        x = robot.hanging_state() + np.r_[rng.normal(0.0, 0.05, 4), rates]
        ph, f, u = exp.step(0.5, x)
        ph_c, f_c, u_c = cc.step(0.5, x)
        assert ph_c == ph and u_c == pytest.approx(u, rel=1e-12, abs=1e-12)
        f_ref = robot.cart_force(x, exp.controller.acceleration(0.5, x))  # Pinocchio's, before saturation
        assert f == pytest.approx(float(np.clip(f_ref, -COULOMB.f_max, COULOMB.f_max)), rel=1e-12, abs=1e-12)
        worst = max(worst, abs(f_c - f) / max(abs(f), 1.0))
    assert worst <= 1e-12


@needs_cc
def test_closed_loop_on_the_compiled_step_ends_where_the_python_one_ends(compiled, exported, sequence):
    x0 = sequence.state(0.0) + np.r_[0.0, 0.02, -0.02, 0.02, 0.0, 0.0, 0.0, 0.0]
    kw = dict(rate=1000.0, process_noise=0.01, seed=5)
    py = simulate(sequence.robot, exported.controller, x0, sequence.duration, **kw)
    cc = simulate(sequence.robot, compiled, x0, sequence.duration, **kw)
    assert py.success and cc.success
    assert np.max(np.abs(cc.x[-1] - py.x[-1])) < 1e-9
    assert np.max(np.abs(cc.force - py.force)) < 1e-8
    assert np.max(np.abs(py.final_error[1:4])) < 2e-3  # the run itself ends at the hanging rest (link angles)


@needs_cc
def test_single_manoeuvre_exports_as_one_phase(tmp_path):
    m = trajio.load(ROOT / "trajectories" / "swing_up.npz")
    files = export(ROOT / "trajectories" / "swing_up.npz", "c", tmp_path / "one")
    header = (tmp_path / "one" / "tripend_controller.h").read_text()
    assert "#define TRIPEND_N_PHASES 1" in header and "#define TRIPEND_NX 8" in header
    assert f"#define TRIPEND_DURATION {m.duration!r}" in header
    exp = controller_export(m)
    c = CompiledController(compile_controller(tmp_path / "one"))
    x = m.state(1.0) + 0.01
    assert c.step(1.0, x) == pytest.approx(exp.step(1.0, x), rel=1e-12)
    assert files[-1].name == MANIFEST


def test_unknown_format_and_foreign_folder_are_refused(exported, tmp_path):
    with pytest.raises(ArgumentError, match="format must be one of"):
        write_export(exported, "xlsx", tmp_path / "x")
    assert not (tmp_path / "x").exists()
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("mine")
    with pytest.raises(ExportError, match="holds other files"):
        write_export(exported, "csv", busy)
    assert sorted(p.name for p in busy.iterdir()) == ["notes.txt"]
    (tmp_path / "file").write_text("x")
    with pytest.raises(ExportError, match="not a folder"):
        write_export(exported, "csv", tmp_path / "file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["busy", "file"]  # no temporary folder left


def test_a_previous_export_is_replaced_whole(exported, tmp_path):
    out = tmp_path / "exp"
    write_export(exported, "c", out)
    write_export(exported, "csv", out)
    names = sorted(p.name for p in out.iterdir())
    assert "tripend_controller.c" not in names and "reference.csv" in names
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp"]


def test_interrupted_export_leaves_the_target_as_it_was(exported, tmp_path, monkeypatch):
    out = tmp_path / "exp"
    write_export(exported, "mat", out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def fail(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_export(exported, "csv", out)
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp"]


def test_files_without_a_design_are_refused(tmp_path, sequence):
    rec = trajio.SimulationRecord(sequence.robot, np.array([0.0, 1.0]), np.zeros((2, 8)), np.zeros(2), np.zeros(2))
    trajio.save(rec, tmp_path / "run.npz")
    with pytest.raises(ExportError, match="not a designed manoeuvre or sequence"):
        export(tmp_path / "run.npz", "c", tmp_path / "out")
    with pytest.raises(TrajectoryFileError, match="not found"):
        export(tmp_path / "missing.npz", "c", tmp_path / "out")
    with pytest.raises(ArgumentError, match="ManeuverSequence or a Maneuver"):
        controller_export(rec)
    assert not (tmp_path / "out").exists()


@needs_cc
def test_the_documented_main_compiles_warning_free_and_runs(compiled, exported, tmp_path):
    import re
    import subprocess

    text = (ROOT / "docs" / "rig.md").read_text()
    main_c = [b for b in re.findall(r"```c\n(.*?)```", text, flags=re.S) if "int main" in b]
    assert len(main_c) == 1
    folder = compiled.library.parent
    (tmp_path / "main.c").write_text(main_c[0])
    exe = tmp_path / "main"
    strict = [find_c_compiler(), "-std=c99", "-O1", "-Wall", "-Wextra", "-pedantic", "-Werror", f"-I{folder}"]
    build = subprocess.run([*strict, "-o", str(exe), "main.c", str(compiled.library), f"-Wl,-rpath,{folder}", "-lm"],
                           cwd=tmp_path, capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.startswith("phase 0 (swing_up)")
    _, f, _ = exported.step(0.0, exported.robot.hanging_state())
    assert f"F = {f:.6f} N" in out.stdout
    # the generated source itself is warning-free under the same flags (a one-phase export: small tables)
    export(ROOT / "trajectories" / "entry.npz", "c", tmp_path / "entry")
    check = subprocess.run([*strict, "-fsyntax-only", "tripend_controller.c"], cwd=tmp_path / "entry",
                           capture_output=True, text=True)
    assert check.returncode == 0, check.stderr


@needs_cc
def test_compiled_library_carries_the_manifest(compiled, exported):
    import ctypes

    lib = ctypes.CDLL(str(compiled.library))
    text = ctypes.string_at(ctypes.addressof(ctypes.c_char.in_dll(lib, "tripend_metadata"))).decode()
    meta = json.loads(text)
    assert meta["version"] == 1 and meta["robot"]["parameters"] == exported.robot.parameters.to_dict()
    assert meta["state_order"][:2] == ["x_c", "theta_1"] and compiled.duration == exported.duration


def test_cli_export_writes_and_refuses_with_one_line(capsys, tmp_path):
    from tripend_pin.cli import main

    seq = str(ROOT / "trajectories" / "sequence.npz")
    assert main(["export", seq, "--format", "mat", "-o", str(tmp_path / "mat"), "--rate", "500"]) == 0
    out = capsys.readouterr().out
    assert "9 phases, 5 controllers" in out and "tripend_controller.mat" in out
    d = scipy.io.loadmat(tmp_path / "mat" / "tripend_controller.mat")
    assert d["t"].shape == (int(round(12.78 * 500)) + 1, 1)
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "a.txt").write_text("x")
    assert main(["export", seq, "--format", "csv", "-o", str(tmp_path / "busy")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds other files" in err
    assert main(["export", seq, "--format", "pdf", "-o", str(tmp_path / "x")]) == 2
    assert "invalid choice" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
