"""Bad input, everywhere it can enter: each case names the package exception and the problem.

Every case asserts the exception *type* (a subclass of :class:`TripendError`, never an
error from deep inside numpy or Pinocchio) and a message that names the argument or the
problem.  The CLI cases assert a non-zero exit code and one line on stderr without a
traceback.  The last tests check that failed saves leave no file behind.
"""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest

from test_urdf import BAD_URDFS
from tripend_pin import (
    ArgumentError,
    CartPendulum,
    ControlError,
    DesignError,
    NonFiniteError,
    ParameterError,
    Parameters,
    ShapeError,
    SimulationError,
    TrajectoryFileError,
    TripendError,
    URDFError,
    cli,
    generate_urdf,
    robustness,
    trajio,
)
from tripend_pin.control import BalancingLQR, tvlqr
from tripend_pin.control.ceic import CEIC, CEICGains
from tripend_pin.design.catalog import periodic_orbit, swing_up
from tripend_pin.simulate import MAX_SAMPLES, simulate

ADJUSTED = Parameters.preset("adjusted")


@pytest.fixture(scope="module")
def robot():
    return CartPendulum.default()


class Hold:
    """A controller that applies zero force / acceleration."""

    def force(self, t, x):
        return 0.0

    def acceleration(self, t, x):
        return 0.0


class Returns:
    def __init__(self, value):
        self.value = value

    def force(self, t, x):
        return self.value


# ---------------------------------------------------------------- URDF files
# The refused URDF files are one table, tests/test_urdf.py::BAD_URDFS (test_bad_urdf_refused_with_named_problem).


def test_missing_and_unreadable_urdf(tmp_path):
    with pytest.raises(URDFError, match="URDF file not found"):
        CartPendulum.from_urdf(tmp_path / "nope.urdf")
    (tmp_path / "binary.urdf").write_bytes(b"\xff\xfe\x00<robot")
    with pytest.raises(URDFError, match="cannot read URDF file"):
        CartPendulum.from_urdf(tmp_path / "binary.urdf")


# ---------------------------------------------------------------- parameters
PARAMETER_CASES = {
    "com_beyond_link": (lambda: ADJUSTED.replace(a=(0.221, 0.5, 0.185)), "centre of mass of link 2"),
    "negative_cart_damping": (lambda: ADJUSTED.replace(d0=-0.1), "cart damping d0 must be >= 0"),
    "inf_gravity": (lambda: ADJUSTED.replace(g=np.inf), "parameter 'g' must be finite"),
    "text_cart_mass": (lambda: ADJUSTED.replace(m0="heavy"), "parameter 'm0' must be a number"),
    "no_links": (lambda: Parameters(l=(), a=(), m=(), J=(), d=()), "at least one link"),
    "dict_missing_fields": (lambda: Parameters.from_dict({"l": [0.3]}), "lacks the per-link field(s) ['a', 'm', 'J', 'd']"),
    "dict_not_a_dict": (lambda: Parameters.from_dict([0.3, 0.2]), "a parameter dictionary is required, got list"),
    "with_parameters_negative_mass": (lambda: CartPendulum.default().with_parameters(m=(0.6, -0.8, 0.6)),
                                      "mass m of link 2 must be > 0"),
    "scaled_by_zero": (lambda: ADJUSTED.scaled(length=0.0), "length l of link 1 must be > 0"),
    "name_not_text": (lambda: ADJUSTED.replace(name=3), "parameter set name must be a string, got 3"),
}


@pytest.mark.parametrize("case", sorted(PARAMETER_CASES))
def test_bad_parameters(case):
    make, message = PARAMETER_CASES[case]
    with pytest.raises(ParameterError, match=re.escape(message)):
        make()


# ---------------------------------------------------------------- arrays in model calls
def test_bad_arrays_in_model_calls(robot):
    with pytest.raises(ShapeError, match=re.escape("q must have shape (4,), got shape (3,)")):
        robot.mass_matrix([0.0, 0.1, 0.2])
    with pytest.raises(NonFiniteError, match="v contains NaN or inf"):
        robot.forward_dynamics(np.zeros(4), [0.0, np.nan, 0.0, 0.0], 0.0)
    with pytest.raises(NonFiniteError, match="tau must be finite"):
        robot.forward_dynamics(np.zeros(4), np.zeros(4), np.inf)
    with pytest.raises(ShapeError, match=re.escape("x must have shape (8,), got shape (2, 4)")):
        robot.linearize(np.zeros((2, 4)), 0.0)
    with pytest.raises(ShapeError, match=re.escape("X must have shape (N, 8)")):
        robot.check_states(np.zeros(8))
    with pytest.raises(ShapeError, match="u must be a real number"):
        robot.cart_force(np.zeros(8), [1.0, 2.0])


def test_bad_options_and_types_in_model_calls(robot):
    with pytest.raises(ArgumentError, match=re.escape("kind must be one of ('position', 'velocity', 'acceleration', "
                                                      "'force'), got 'jerk'")):
        robot.to_relative(np.zeros(4), "jerk")
    with pytest.raises(ArgumentError, match="kind must be one of .*got 'torque'"):
        robot.to_absolute(np.zeros(4), kind="torque")
    with pytest.raises(ArgumentError, match="params must be a Parameters instance, got dict"):
        CartPendulum.from_parameters({"l": (0.3,)})
    with pytest.raises(ArgumentError, match="params must be a Parameters instance, got dict"):
        generate_urdf({"l": (0.3,)})
    with pytest.raises(TypeError):  # still a TypeError for code that does not know the package
        CartPendulum.from_parameters([0.3])


@pytest.fixture(scope="module")
def orbit(robot):
    return periodic_orbit(robot)


def test_bad_times_in_maneuvers(robot, orbit):
    from tripend_pin.design.sequence import ManeuverSequence

    sequence = ManeuverSequence([orbit, orbit])
    for obj in (orbit, sequence):
        for method in (obj.states, obj.controls):
            with pytest.raises(NonFiniteError, match="ts contains NaN or inf"):
                method([0.1, np.nan])
            with pytest.raises(NonFiniteError, match="ts contains NaN or inf"):
                method(np.inf)
            with pytest.raises(ShapeError, match=re.escape("ts must have shape (N,) (one dimension), got shape (2, 3)")):
                method(np.zeros((2, 3)))
            with pytest.raises(ShapeError, match="ts must be numeric with shape \\(N,\\)"):
                method("soon")
    with pytest.raises(NonFiniteError, match="t must be finite"):
        orbit.state(np.nan)


def test_bad_tvlqr_arguments_and_times(robot, orbit):
    with pytest.raises(ParameterError, match="periods must be an integer >= 1, got 'many'"):
        tvlqr(robot, orbit, periods="many")
    with pytest.raises(ParameterError, match="periods must be an integer >= 1, got 1.5"):
        tvlqr(robot, orbit, periods=1.5)
    with pytest.raises(ParameterError, match="extra_periods must be an integer >= 0, got -1"):
        tvlqr(robot, orbit, extra_periods=-1)
    ctl = tvlqr(robot, orbit)
    x = orbit.state(0.0)
    for method in (ctl.acceleration, ctl.force):
        for t in (np.nan, np.inf, -np.inf):
            with pytest.raises(NonFiniteError, match=f"t must be finite, got {t}"):
                method(t, x)
        with pytest.raises(ShapeError, match="t must be a real number"):
            method("now", x)
    with pytest.raises(NonFiniteError, match="t must be finite"):
        ctl.gain(np.nan)
    with pytest.raises(NonFiniteError, match="t must be finite"):
        BalancingLQR(robot).acceleration(np.nan, robot.upright_state())


# ---------------------------------------------------------------- simulate
SIM_CASES = {
    "x0_shape": (dict(x0=np.zeros(6)), ShapeError, "x0 must have shape (8,), got shape (6,)"),
    "x0_nan": (dict(x0=[np.nan] + [0.0] * 7), NonFiniteError, "x0 contains NaN or inf"),
    "duration_negative": (dict(duration=-1.0), ParameterError, "duration must be > 0, got -1.0"),
    "duration_inf": (dict(duration=np.inf), NonFiniteError, "duration must be finite"),
    "duration_too_long": (dict(duration=1e9), ArgumentError, f"more than MAX_SAMPLES = {MAX_SAMPLES}"),
    "rate_zero": (dict(rate=0.0), ParameterError, "rate must be > 0"),
    "input_unknown": (dict(input="torque"), ArgumentError, "input must be 'force' or 'acceleration'"),
    "measurement_noise_shape": (dict(measurement_noise=[0.1, 0.1]), ShapeError, "measurement_noise must have shape (8,)"),
    "process_noise_negative": (dict(process_noise=-0.1), ParameterError, "process_noise must be >= 0"),
    "impulse_nan": (dict(impulses=[(0.1, [0.0, np.nan, 0.0, 0.0])]), NonFiniteError, "impulses[0] impulse contains NaN"),
    "impulse_not_pair": (dict(impulses=[0.1]), ArgumentError, "impulses[0] must be a (time, impulse vector) pair"),
    "seed_negative": (dict(seed=-3, measurement_noise=0.1), ArgumentError, "seed must be None or a non-negative integer"),
    "seed_text": (dict(seed="abc", measurement_noise=0.1), ArgumentError, "seed must be None or a non-negative integer"),
    "controller_text": (dict(controller=Returns("fast")), ArgumentError, "controller.force(t, x) must return a real number"),
    "controller_vector": (dict(controller=Returns(np.ones(3))), ArgumentError, "must return a real number"),
    "controller_without_method": (dict(controller=object()), ArgumentError, "has no force(t, x) method"),
    "plant_not_robot": (dict(plant="robot"), ArgumentError, "plant must be a CartPendulum, got str"),
}


@pytest.mark.parametrize("case", sorted(SIM_CASES))
def test_bad_simulation_settings(robot, case):
    changes, exc, message = SIM_CASES[case]
    args = dict(plant=robot, controller=Hold(), x0=robot.upright_state(), duration=0.01)
    args.update(changes)
    with pytest.raises(exc, match=re.escape(message)):
        simulate(args.pop("plant"), args.pop("controller"), args.pop("x0"), args.pop("duration"), **args)


# ---------------------------------------------------------------- weights and controllers
def test_bad_weights(robot):
    Q = np.eye(8)
    # bad weights are the caller's mistake (ControlError is for Riccati failures at run time)
    with pytest.raises(ParameterError, match="Q must be positive semidefinite, smallest eigenvalue -2"):
        BalancingLQR(robot, Q=np.diag([1, 1, 1, -2, 1, 1, 1, 1.0]))
    with pytest.raises(ParameterError, match="R must be positive definite, smallest eigenvalue 0"):
        BalancingLQR(robot, Q=Q, R=0.0)
    with pytest.raises(ParameterError, match="Q must be symmetric"):
        BalancingLQR(robot, Q=Q + np.triu(np.ones((8, 8)), 1))
    with pytest.raises(ShapeError, match=re.escape("Q must have shape (8, 8), got shape (4, 4)")):
        BalancingLQR(robot, Q=np.eye(4))
    with pytest.raises(ArgumentError, match="Q must be a numeric array, got 'large'"):
        BalancingLQR(robot, Q="large")
    with pytest.raises(NonFiniteError, match="R contains NaN or inf"):
        BalancingLQR(robot, R=np.nan)


def test_bad_controllers(robot):
    with pytest.raises(ArgumentError, match="maneuver must have .duration"):
        tvlqr(robot, object())
    with pytest.raises(ArgumentError, match="robot must be a CartPendulum, got str"):
        CEIC("robot")
    with pytest.raises(ArgumentError, match="reference must be callable"):
        CEIC(robot, reference=0.5)
    with pytest.raises(ArgumentError, match="gains have 3 levels, the robot needs n_links \\+ 1 = 4"):
        CEIC(robot, gains=CEICGains(kp=(1.0, 2.0, 3.0), kd=(1.0, 2.0, 3.0)))
    with pytest.raises(NonFiniteError, match="gains must be finite"):
        CEICGains(kp=(1.0, np.inf, 1.0, 1.0), kd=(1.0, 1.0, 1.0, 1.0))
    with pytest.raises(ArgumentError, match="must return 3 finite numbers"):
        CEIC(robot, reference=lambda t: (0.0, 0.0)).force(0.0, np.zeros(8))


def test_bad_design_arguments(robot):
    with pytest.raises(ParameterError, match="duration must be > 0, got -1.0"):
        periodic_orbit(robot, period=-1.0)
    with pytest.raises(ShapeError, match=re.escape("theta_dot0 must have shape (3,), got shape (2,)")):
        periodic_orbit(robot, theta_dot0=[1.0, 2.0])
    with pytest.raises(ArgumentError, match="directions must be \\+1 or -1 per link"):
        swing_up(robot, directions=[1.0, 0.0, -1.0])


# ---------------------------------------------------------------- robustness arguments
ROBUSTNESS_CASES = {
    "controller": (dict(controller="pid"), ArgumentError, "controller must be one of ('tvlqr', 'ceic')"),
    "input": (dict(input="torque"), ArgumentError, "input must be 'force' or 'acceleration', got 'torque'"),
    "sigma_too_large": (dict(sigmas=(0.0, 0.5)), ParameterError, "sigmas must be distinct values in [0, 0.3]"),
    "sigma_repeated": (dict(sigmas=(0.01, 0.01)), ParameterError, "sigmas must be distinct"),
    "plants_zero": (dict(plants=0), ParameterError, "plants must be an integer >= 1"),
    "seed_float": (dict(seed=1.5), ParameterError, "seed must be an integer >= 0"),
    "impulse_axis": (dict(impulse_axis=4), ParameterError, "impulse_axis must be an integer in [0, 3]"),
    "impulse_window": (dict(impulse_window=(2.0, 9.0)), ParameterError, "impulse_window must satisfy"),
    "tolerance": (dict(angle_tolerance=0.0), ParameterError, "angle_tolerance must be > 0"),
}


@pytest.mark.parametrize("case", sorted(ROBUSTNESS_CASES))
def test_bad_robustness_arguments(case):
    changes, exc, message = ROBUSTNESS_CASES[case]
    with pytest.raises(exc, match=re.escape(message)):
        robustness.run(progress=False, **changes)


# ---------------------------------------------------------------- trajectory and results files
@pytest.fixture(scope="module")
def record_file(robot, tmp_path_factory):
    t = np.linspace(0.0, 1.0, 11)
    rec = trajio.SimulationRecord(robot, t, np.zeros((11, 8)), np.zeros(11), np.zeros(11), {"seed": 1})
    return trajio.save(rec, tmp_path_factory.mktemp("rec") / "rec.npz")


def _rewrite(src, dst, edit):
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    edit(arrays)
    np.savez(dst, **arrays)
    return dst


def _meta_edit(**changes):
    def edit(arrays):
        meta = json.loads(str(arrays["meta"]))
        meta.update(changes)
        arrays["meta"] = np.array(json.dumps(meta))
    return edit


def test_bad_trajectory_files(record_file, tmp_path):
    data = record_file.read_bytes()
    (tmp_path / "truncated.npz").write_bytes(data[: len(data) // 3])
    with pytest.raises(TrajectoryFileError, match="truncated or corrupted"):
        trajio.load(tmp_path / "truncated.npz")

    def edit_x(arrays):
        arrays["x"] = arrays["x"] + 1e-9

    with pytest.raises(TrajectoryFileError, match="checksum mismatch"):
        trajio.load(_rewrite(record_file, tmp_path / "edited.npz", edit_x))
    with pytest.raises(TrajectoryFileError, match="format version 2 is not supported"):
        trajio.load(_rewrite(record_file, tmp_path / "v2.npz", _meta_edit(version=2)))
    with pytest.raises(TrajectoryFileError, match="not a tripend-pin trajectory file \\(format 'other'\\)"):
        trajio.load(_rewrite(record_file, tmp_path / "fmt.npz", _meta_edit(format="other")))
    other = CartPendulum.from_parameters(Parameters.preset("experimental"))
    with pytest.raises(TrajectoryFileError, match="made for another robot"):
        trajio.load(record_file, robot=other)
    (tmp_path / "hello.npz").write_text("hello")
    with pytest.raises(TrajectoryFileError, match="not a readable trajectory file"):
        trajio.load(tmp_path / "hello.npz")


def test_bad_robustness_results_files(tmp_path):
    with pytest.raises(TrajectoryFileError, match="robustness results file not found"):
        robustness.load(tmp_path / "missing.json")
    (tmp_path / "broken.json").write_text('{"format": "tripend-pin robustness", "vers')
    with pytest.raises(TrajectoryFileError, match="not a readable robustness results file"):
        robustness.load(tmp_path / "broken.json")
    (tmp_path / "v9.json").write_text(json.dumps({"format": robustness.FORMAT, "version": 9}))
    with pytest.raises(TrajectoryFileError, match="robustness format version 9 is not supported"):
        robustness.load(tmp_path / "v9.json")
    (tmp_path / "fields.json").write_text(json.dumps({"format": robustness.FORMAT, "version": robustness.FORMAT_VERSION}))
    with pytest.raises(TrajectoryFileError, match="lacks or mangles a field"):
        robustness.load(tmp_path / "fields.json")


def test_failed_saves_leave_no_file(robot, record_file, tmp_path, monkeypatch):
    rec = trajio.load(record_file)
    target = tmp_path / "out.npz"

    def refuse(src, dst):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError, match="disk full"):
        trajio.save(rec, target)
    assert list(tmp_path.iterdir()) == []  # neither the target nor the temporary file
    monkeypatch.undo()
    # a target that exists is left untouched by a failed save
    trajio.save(rec, target)
    before = target.read_bytes()
    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError):
        trajio.save(rec, target)
    assert target.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["out.npz"]


def test_failed_robustness_save_leaves_no_file(tmp_path, monkeypatch):
    from tripend_pin.robustness_results import ImpulseLimit, PlantOutcome, RobustnessStudy

    outcome = PlantOutcome(0.0, 0, True, "ok", 1.0, 0.01, 0.01, 5, 40.0, (0.0, 0.0), {})
    study = RobustnessStudy("tvlqr", 0, {"sigmas": [0.0], "plants": 1}, [outcome],
                            ImpulseLimit(3, 1.0, 0.1, 0.1, 0.2, 0.2), CartPendulum.default().urdf)
    real_replace = os.replace

    def refuse_json(src, dst):
        if str(dst).endswith(".json"):
            raise OSError("disk full (simulated)")
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", refuse_json)
    with pytest.raises(OSError, match="disk full"):
        study.save(tmp_path)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert "robustness_tvlqr.json" not in names and not [n for n in names if n.endswith(".tmp")]
    monkeypatch.undo()
    files = study.save(tmp_path)
    assert robustness.load(files["json"]).outcomes == [outcome]


# ---------------------------------------------------------------- CLI
def _cli(capsys, *argv):
    code = cli.main(list(argv))
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    return code, lines


def _corrupt(tmp_path, record_file):
    data = record_file.read_bytes()
    path = tmp_path / "cut.npz"
    path.write_bytes(data[: len(data) // 2])
    return path


CLI_CASES = {
    "unknown_subcommand": (lambda tmp, rec: ["fly"], "invalid choice: 'fly'"),
    "unknown_option": (lambda tmp, rec: ["info", "--colour"], "unrecognized arguments: --colour"),
    "bad_preset": (lambda tmp, rec: ["info", "--preset", "nominal"], "invalid choice: 'nominal'"),
    "urdf_missing": (lambda tmp, rec: ["info", "--urdf", str(tmp / "none.urdf")], "URDF file not found"),
    "urdf_not_xml": (lambda tmp, rec: ["info", "--urdf", str(_write(tmp / "bad.urdf", "<robot"))], "not well-formed XML"),
    "urdf_negative_mass": (lambda tmp, rec: ["info", "--urdf", str(_write(tmp / "neg.urdf", BAD_URDFS["negative_mass_link_1"][0]))],
                           "negative or invalid mass"),
    "design_negative_duration": (lambda tmp, rec: ["design", "periodic", "--duration", "-1", "-o", str(tmp / "o.npz")],
                                 "duration must be > 0"),
    "design_bad_directions": (lambda tmp, rec: ["design", "swing_up", "--directions", "1,x,1"], "comma-separated numbers"),
    "simulate_without_file": (lambda tmp, rec: ["simulate", "--controller", "tvlqr"], "needs a trajectory FILE"),
    "simulate_truncated_file": (lambda tmp, rec: ["simulate", str(_corrupt(tmp, rec))], "truncated or corrupted"),
    "simulate_bad_impulse": (lambda tmp, rec: ["simulate", "--impulse", "soon"], "impulse must look like"),
    "simulate_negative_mass_scale": (lambda tmp, rec: ["simulate", "--controller", "ceic", "--mass-scale", "-1"],
                                     "mass m of link 1 must be > 0"),
    "replay_missing_file": (lambda tmp, rec: ["replay", str(tmp / "none.npz"), "--html", str(tmp / "r.html")],
                            "trajectory file not found"),
    "plot_other_file": (lambda tmp, rec: ["plot", str(_write(tmp / "t.npz", "text")), "-o", str(tmp / "fig")],
                        "not a readable trajectory file"),
    "robustness_sigma": (lambda tmp, rec: ["robustness", "--sigma", "0.5"], "sigmas must be distinct values in [0, 0.3]"),
    "robustness_plants": (lambda tmp, rec: ["robustness", "--plants", "0"], "plants must be an integer >= 1"),
}


def _write(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_cli_bad_arguments(case, capsys, tmp_path, record_file):
    make, message = CLI_CASES[case]
    argv = make(tmp_path, record_file)
    code, lines = _cli(capsys, *argv)
    assert code != 0
    assert len(lines) == 1, lines
    assert lines[0].startswith("tripend") and "error" in lines[0] and message in lines[0], lines[0]
    assert "Traceback" not in lines[0]
    assert not (tmp_path / "o.npz").exists() and not (tmp_path / "r.html").exists()


def test_every_error_is_a_tripend_error():
    for exc in (ParameterError, URDFError, ShapeError, NonFiniteError, DesignError, ControlError, SimulationError,
                TrajectoryFileError, ArgumentError):
        assert issubclass(exc, TripendError)
    assert issubclass(DesignError, RuntimeError) and issubclass(SimulationError, RuntimeError)
    assert all(issubclass(e, ValueError) for e in (ParameterError, URDFError, ShapeError, NonFiniteError,
                                                   ControlError, TrajectoryFileError, ArgumentError))
    assert issubclass(ArgumentError, TypeError)

