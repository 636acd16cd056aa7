"""The complete sequence (report section 2.3) from the shipped reference trajectories."""

from pathlib import Path

import numpy as np
import pytest

from tripend_pin import ArgumentError, CartPendulum, DesignError, trajio
from tripend_pin.closed_loop import run_sequence, stabilize
from tripend_pin.design.catalog import periodic_orbit, swing_up
from tripend_pin.design.sequence import ManeuverSequence, full_sequence

TRAJ = Path(__file__).resolve().parent.parent / "trajectories"
NAMES = ["periodic", "swing_up", "swing_down", "entry", "defuse"]


@pytest.fixture(scope="module")
def sequence():
    return trajio.load(TRAJ / "sequence.npz", robot=CartPendulum.default())


#: the orbit and the swing-up every run; the three other shipped designs (each a Radau check at rtol 1e-12 of
#: a 1.5-2.1 s manoeuvre through unstable equilibria) with the long studies
SHIPPED = [n if n in ("periodic", "swing_up") else pytest.param(n, marks=pytest.mark.long) for n in NAMES]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_maneuvers_verify_and_are_feasible(name):
    m = trajio.load(TRAJ / f"{name}.npz", robot=CartPendulum.default())
    assert m.success and m.name == name
    assert m.verify().boundary_error < 1e-5
    assert m.feasibility().ok, m.feasibility().violations


def test_shipped_orbit_is_what_the_designer_gives_now():
    shipped = trajio.load(TRAJ / "periodic.npz")
    fresh = periodic_orbit(shipped.robot)
    assert np.allclose(fresh.p, shipped.p, atol=1e-9)


def test_sequence_is_continuous_from_hanging_to_hanging(sequence):
    assert isinstance(sequence, ManeuverSequence)
    assert [p.name for p in sequence.phases] == ["swing_up", "entry"] + [f"periodic_{i}" for i in range(1, 6)] + [
        "defuse", "swing_down"]
    assert np.max(sequence.junction_errors()) < 1e-9
    start, end = sequence.state(0.0), sequence.state(sequence.duration)
    assert np.allclose(np.cos(start[1:4]), -1, atol=1e-12) and np.allclose(start[[0, 4, 5, 6, 7]], 0, atol=1e-12)
    assert np.allclose(np.cos(end[1:4]), -1, atol=1e-9) and np.allclose(end[[0, 4, 5, 6, 7]], 0, atol=1e-8)
    # relative to link 1, the third link turns once in the entry, once per period and once in the defuse
    assert np.isclose(end[3] - end[1], 2 * np.pi * 7, atol=1e-8)


def test_closed_loop_sequence_ends_at_hanging_rest(sequence):
    robot = sequence.robot
    run = run_sequence(robot, sequence, stabilize(robot, sequence))
    res = run.result
    assert res.success, res.message
    assert run.final_error < 1e-3
    end = res.x[-1]
    err = np.concatenate([[end[0]], np.angle(np.exp(1j * (end[1:4] + np.pi))), end[4:]])
    assert np.max(np.abs(err)) < 1e-3
    # every phase stays close to its reference (the orbit phases track to < 0.01 rad)
    for ph in run.phases:
        assert ph.max_tracking_error < 0.05, ph
    assert max(p.peak_force for p in run.phases) < robot.parameters.f_max


def test_sequence_forces_are_its_phases_forces(sequence):
    """ManeuverSequence.forces evaluates each phase's inverse dynamics at the phase's local time."""
    ph = sequence.phases[3]
    local = np.linspace(0.0, ph.maneuver.duration, 7)[1:-1]
    np.testing.assert_allclose(sequence.forces(ph.start + local), ph.maneuver.forces(local), rtol=1e-12, atol=1e-12)


def test_the_three_trajectory_kinds_share_the_protocol(sequence):
    from tripend_pin.trajectory import Trajectory

    t = np.linspace(0.0, 2.0, 5)
    record = trajio.SimulationRecord(sequence.robot, t, np.zeros((5, 8)), np.zeros(5), np.zeros(5))
    for obj in (sequence, sequence.phases[0].maneuver, record):
        assert isinstance(obj, Trajectory)
        assert obj.x.shape == (obj.t.size, 8) and obj.u.shape == obj.t.shape
    assert record.duration == 2.0
    assert not isinstance(object(), Trajectory)


def test_cycles_must_be_a_count(sequence):
    from tripend_pin import ParameterError
    from tripend_pin.design.sequence import full_sequence

    with pytest.raises(ParameterError, match="cycles must be an integer >= 0, got 1.5"):
        full_sequence(sequence.robot, cycles=1.5)


@pytest.mark.long
def test_settle_appends_a_hold_at_the_hanging_rest(sequence):
    from tripend_pin import ParameterError
    from tripend_pin.design.sequence import full_sequence

    seq = full_sequence(sequence.robot, cycles=0, settle=0.5)
    assert [ph.name for ph in seq.phases][-2:] == ["swing_down", "settle"]
    settle = seq.phases[-1].maneuver
    assert settle.duration == 0.5 and settle.settings["method"] == "hold"
    x = seq.states(np.linspace(seq.phases[-1].start, seq.phases[-1].end, 7))
    n = sequence.robot.n_links
    np.testing.assert_allclose(np.cos(x[:, 1:n + 1]), -1.0, atol=1e-12)  # hanging, at rest, cart at 0
    np.testing.assert_allclose(x[:, [0, n + 1, *range(n + 2, 2 * n + 2)]], 0.0, atol=1e-12)
    assert np.max(seq.junction_errors()) < 1e-9
    with pytest.raises(ParameterError, match="settle must be >= 0"):
        full_sequence(sequence.robot, settle=-1.0)


def test_a_design_at_chosen_arguments_that_does_not_converge_says_what_to_try_next():
    """0.4 s is far too short a swing-up: the error is raised (no search at arguments the user chose) with a way on."""
    robot = CartPendulum.default()
    with pytest.raises(DesignError, match=r"did not converge.*; try duration='auto'"):
        swing_up(robot, 0.4)
    with pytest.raises(ArgumentError, match=r"durations must be None, 'report' or 'auto'"):
        full_sequence(robot, durations="fast")
