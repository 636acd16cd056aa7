"""Robots that are not in the package: the complete sequence designed automatically and stabilised.

The double pendulum is one of our own (l = 0.35/0.45 m, a = 0.18/0.21 m, m = 0.7/0.5 kg),
whose defuse fails at the catalogue's default durations.  References: forward integration of
every phase's input on the full model (boundary error <= 1e-6), feasibility on the dense grid
against the robot's limits, the sequence's end state against the hanging rest computed by hand,
and the closed loop (switched TV-LQR, 1 kHz, cart-force input) from the hanging rest.
The grids are narrowed to the factors around the designs the full search picks
(benchmarks/any_robot.py runs the full search) to keep the test short.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from tripend_pin import CartPendulum, DesignError, Parameters
from tripend_pin.cli import main
from tripend_pin.closed_loop import run_sequence
from tripend_pin.design import AUTO, AutoOptions, defuse, full_sequence

pytestmark = pytest.mark.long  # designs whole sequences on other robots (minutes): `pytest -m long`

DOUBLE = Parameters(l=(0.35, 0.45), a=(0.18, 0.21), m=(0.7, 0.5), J=(0.0071, 0.0084), d=(0.005, 0.003))
SINGLE = Parameters(l=(0.3,), a=(0.15,), m=(0.5,), J=(0.004,), d=(0.001,))


@pytest.fixture(scope="module")
def double():
    return CartPendulum.from_parameters(DOUBLE)


@pytest.fixture(scope="module")
def double_sequence(double, tmp_path_factory):
    opts = AutoOptions(duration_factors=(0.9, 1.0, 1.15), rate_factors=(1.15,), progress=False,
                       cache=tmp_path_factory.mktemp("double-cache"))
    return full_sequence(double, cycles=1, durations=AUTO, auto=opts)


def check_sequence(robot, seq):
    """Every phase feasible and exact; the sequence from hanging rest to hanging rest (angles modulo 2 pi)."""
    n = robot.n_links
    for ph in seq.phases:
        m = ph.maneuver
        assert m.feasibility().ok, (ph.name, m.feasibility().violations)
        assert m.verify().boundary_error <= 1e-6, ph.name
    start, end = seq.state(0.0), seq.state(seq.duration)
    hanging = robot.hanging_state()
    for x in (start, end):  # hanging rest, cart at 0
        np.testing.assert_allclose(np.cos(x[1:n + 1]), np.cos(hanging[1:n + 1]), atol=1e-9)
        np.testing.assert_allclose(np.r_[x[0], x[n + 1:]], 0.0, atol=1e-9)


def test_double_pendulum_sequence_is_feasible_and_exact(double, double_sequence):
    assert [ph.name for ph in double_sequence.phases] == ["swing_up", "entry", "periodic_1", "defuse", "swing_down"]
    check_sequence(double, double_sequence)


def test_single_pendulum_whole_default_grid_with_early_stop_and_settle(tmp_path):
    single = CartPendulum.from_parameters(SINGLE)
    opts = AutoOptions(progress=False, cache=tmp_path)
    seq = full_sequence(single, cycles=1, durations=AUTO, auto=opts, settle=0.5)
    assert [ph.name for ph in seq.phases][-1] == "settle"
    check_sequence(single, seq)
    assert run_sequence(single, seq).final_error <= 1e-3


def test_double_pendulum_sequence_in_closed_loop_ends_at_the_hanging_rest(double, double_sequence):
    run = run_sequence(double, double_sequence)
    assert run.final_error <= 1e-3


def test_cli_design_with_duration_auto_on_a_parameter_file(capsys, tmp_path, double):
    params = tmp_path / "double.json"
    params.write_text(json.dumps(DOUBLE.to_dict()))
    out = tmp_path / "up.npz"
    code = main(["design", "swing_up", "--params", str(params), "--duration", "auto", "--directions=-1,-1",
                 "--cache", str(tmp_path / "cache"), "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 0 and out.is_file(), text
    from tripend_pin import trajio

    m = trajio.load(out)
    assert m.robot.urdf_hash == double.urdf_hash and m.feasibility().ok
    assert m.verify().boundary_error <= 1e-6


def test_perturbed_bundled_robot_whole_default_search_and_closed_loop(tmp_path):
    """The bundled set with a, m, J, d drawn within +-5 % (seed 1, benchmarks/any_robot.py's): default AutoOptions."""
    rng = np.random.default_rng(1)
    p = Parameters.preset("adjusted")
    p = p.replace(**{f: tuple(float(v) * (1 + rng.uniform(-0.05, 0.05)) for v in getattr(p, f))
                     for f in ("a", "m", "J", "d")})
    robot = CartPendulum.from_parameters(p)
    seq = full_sequence(robot, cycles=1, durations=AUTO, auto=AutoOptions(progress=False, cache=tmp_path), settle=1.0)
    assert [ph.name for ph in seq.phases] == ["swing_up", "entry", "periodic_1", "defuse", "swing_down", "settle"]
    check_sequence(robot, seq)
    assert run_sequence(robot, seq).final_error <= 1e-3


def test_default_full_sequence_of_the_experimental_robot_falls_back_to_the_search(tmp_path):
    """The catalogue's durations stall on the "experimental" preset (defuse): the default call searches instead."""
    robot = CartPendulum.from_parameters(Parameters.preset("experimental"))
    opts = AutoOptions(progress=False, cache=tmp_path)
    with pytest.raises(DesignError, match=r"try durations='auto'"):
        full_sequence(robot, cycles=1, durations="report", auto=opts)
    seq = full_sequence(robot, cycles=1, auto=opts)
    assert [ph.name for ph in seq.phases] == ["swing_up", "entry", "periodic_1", "defuse", "swing_down"]
    check_sequence(robot, seq)


def test_a_catalogue_function_at_its_defaults_falls_back_to_the_search(tmp_path):
    """defuse() at its default duration stalls on the "experimental" robot; the search designs it instead."""
    robot = CartPendulum.from_parameters(Parameters.preset("experimental"))
    m = defuse(robot, auto=AutoOptions(progress=False, cache=tmp_path))
    assert m.name.startswith("defuse") and m.feasibility().ok  # "defuse" or its rescue, "defuse_effort"
    assert m.verify().boundary_error <= 1e-6
