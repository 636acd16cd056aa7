"""Equilibrium transitions: design by forward integration, closed loop, balancing at any equilibrium.

Each designed transition is checked against an independent reference: the forward
integration of its feedforward on the full model (``Maneuver.verify``, an implicit
integrator the design does not use) must meet the goal equilibrium to 1e-6, and the
closed loop (TV-LQR into the goal's balancing LQR, 1 kHz, cart-force input) must end
within 1e-3 of it.  The balancing LQR at a mixed equilibrium is checked against a
finite-difference linearisation of ``robot.dynamics`` and the CARE residual.

Kept fast: the single and double pendulum through the catalogue (its scan stops at the
first candidate), the triple pendulum at one fixed duration and direction set (no scan)
and its time reversal; the whole 56-transition catalogue is ``benchmarks/transitions.py``.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tripend_pin import ArgumentError, CartPendulum, Parameters
from tripend_pin.control import BalancingLQR, equilibrium_state
from tripend_pin.design.bvp import BVPProblem, shooting_nodes, shooting_residual
from tripend_pin.design.least_norm import amplification, maneuver_amplification
from tripend_pin.design.search import check_settings
from tripend_pin.design.transition_scan import TransitionOptions, boundary_error
from tripend_pin.design.transition_table import TransitionTable, hold, tour_order, transitions
from tripend_pin.design.transitions import (
    boundary_angles,
    direction_candidates,
    equilibria,
    mirror_symmetric,
    transition,
    transition_names,
)
from tripend_pin.transitions_catalog import run_tour, stabilized_run


def _sub_robot(n):
    p = Parameters.preset("adjusted")
    return CartPendulum.from_parameters(p.replace(l=p.l[:n], a=p.a[:n], m=p.m[:n], J=p.J[:n], d=p.d[:n]))


@pytest.fixture(scope="module")
def triple():
    return CartPendulum.default()


def boundary_error_of(m):
    """``Maneuver.verify``'s end error: computed in the scan for a feasible design, else here."""
    err = boundary_error(m)
    assert err == m.stats["boundary_error"]
    return err


def _check_transition(robot, m, start, goal, boundary_error=None):
    """Boundary states, forward integration of u* and the closed loop against the goal equilibrium."""
    n = robot.n_links
    x0, xT = m.state(0.0), m.state(m.duration)
    goal_state = equilibrium_state(robot, goal)
    start_state = equilibrium_state(robot, start)
    wrap = lambda d: (d + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    assert np.max(np.abs(wrap(x0[1:n + 1] - start_state[1:n + 1]))) < 1e-12
    assert np.max(np.abs(wrap(xT[1:n + 1] - goal_state[1:n + 1]))) < 1e-12
    assert np.max(np.abs(np.r_[x0[0], x0[n + 1:], xT[0], xT[n + 1:]])) < 1e-9  # rest, cart at 0 at both ends
    err = boundary_error_of(m) if boundary_error is None else boundary_error
    assert err <= 1e-6, (m.name, err)
    assert m.feasibility().ok, (m.name, m.feasibility().violations)
    run = stabilized_run(robot, m, hold_time=0.5)
    assert run.result.success
    assert run.final_error <= 1e-3, (m.name, run.final_error)
    assert [p.name for p in run.phases] == [f"{start}-{goal}", f"hold_{goal}"]


def test_names_and_counts():
    assert equilibria(1) == ["d", "u"]
    assert len(transition_names(2)) == 12
    assert len(transition_names(3)) == 56 and len(set(transition_names(3))) == 56
    assert ("ddd", "udu") in transition_names(3)
    order = tour_order(3)
    assert order[0] == order[-1] == "ddd" and sorted(order[:-1]) == sorted(equilibria(3))
    assert all(sum(a != b for a, b in zip(x, y)) == 1 for x, y in zip(order[:-1], order[1:]))  # one link per step


def test_boundary_angles_and_directions():
    ta, tb = boundary_angles("ddd", "udu", (-1, 0, -1))
    assert np.allclose(ta, np.pi) and np.allclose(tb, [0.0, np.pi, 0.0])
    ta, tb = boundary_angles("udu", "udu", (0, 1, -1))  # full turns of the links that stay
    assert np.allclose(tb - ta, [0.0, 2 * np.pi, -2 * np.pi])
    cands = direction_candidates("du", "dd")  # link 1 stays (0, +-1), link 2 goes down (+-1)
    assert len(cands) == 6 and cands[0] == (0, 1)
    with pytest.raises(ArgumentError, match="direction must be"):
        boundary_angles("dd", "ud", (0, 0))
    with pytest.raises(ArgumentError, match="string of 3 letters"):
        transition(CartPendulum.default(), "dd", "uuu")
    with pytest.raises(ArgumentError, match="must differ"):
        transition(CartPendulum.default(), "udu", "udu")


def test_mirror_images_are_left_out_on_a_symmetric_robot(triple, monkeypatch):
    full = direction_candidates("uud", "uuu")  # link 3 goes up (+-1), links 1 and 2 stay (0, +-1): 18 sets
    half = direction_candidates("uud", "uuu", mirror=True)
    assert len(full) == 18 and len(half) == 9 and half[0] == full[0]
    assert {d for d in half} | {tuple(-v for v in d) for d in half} == set(full)  # every set or its mirror
    assert mirror_symmetric(triple)  # links whose centres of mass lie on their axes
    # the mirror image of a design is a design: f(-x, -u) = -f(x, u) on random states
    rng = np.random.default_rng(3)
    x, u = rng.normal(size=triple.nx), 0.7
    assert np.allclose(triple.dynamics(-x, -u), -triple.dynamics(x, u), atol=1e-12)
    tilted = triple.dynamics  # a track tilted by 0.1 rad: gravity pulls the cart, no longer symmetric
    monkeypatch.setattr(triple, "dynamics", lambda x, u: tilted(x, u + 9.81 * np.sin(0.1)))
    assert not mirror_symmetric(triple)


@pytest.mark.long
def test_amplification_is_the_growth_of_an_error_from_a_node_to_the_end(triple, swing):
    """The variational products of ``least_norm.amplification`` against central differences of forward runs."""
    n, T = triple.n_links, swing.duration
    ta, tb = boundary_angles("ddd", "udu", swing.settings["directions"])
    prob = BVPProblem(triple, swing.series, np.r_[ta, np.zeros(n)], np.r_[tb, np.zeros(n)])
    nodes = shooting_nodes(T, 0.25)
    S = [np.r_[x[1:n + 1], x[n + 2:]] for x in (swing.state(t) for t in nodes[:-1])]
    _, J = shooting_residual(prob, nodes, S, swing.p, rtol=1e-10)
    A = amplification(prob, nodes, np.concatenate(S[1:] + [swing.p]), J)
    rhs, h = prob.rhs(swing.p), 1e-8
    norms = []
    for t, y in zip(nodes[:-1], S):
        ends = [solve_ivp(rhs, (t, T), y + s * h * e, method="DOP853", rtol=1e-10, atol=1e-10).y[:, -1]
                for e in np.eye(2 * n) for s in (1.0, -1.0)]
        Phi = np.column_stack([(ends[2 * j] - ends[2 * j + 1]) / (2 * h) for j in range(2 * n)])
        norms.append(np.linalg.norm(Phi, 2))
    assert A == pytest.approx(max(norms), rel=1e-4)
    assert A == pytest.approx(swing.stats["amplification"], rel=1e-3)  # the design's own measure
    assert maneuver_amplification(swing, segment=0.25) == pytest.approx(A, rel=1e-4)  # from the reference states
    assert 1e3 < A < 1e8  # the swing-up to udu is well conditioned: verify meets the goal to about 1e-9


@pytest.fixture(scope="module")
def single():
    robot = _sub_robot(1)
    with ThreadPoolExecutor(1) as pool:  # "u-d" from the time reversal of "d-u"
        return robot, transitions(robot, pool, progress=False, cache=False)


@pytest.mark.parametrize("pair", [("d", "u"), ("u", "d")])
def test_single_pendulum_transitions(single, pair):
    robot, table = single
    assert table.counts() == {"total": 2, "designed": 2, "verified": 2, "feasible": 2, "stabilised": 0}
    m = table.maneuvers["-".join(pair)]
    assert m.settings["scan"][-1]["feasible"] and m.settings["scan"][-1]["boundary_error"] <= 1e-6
    _check_transition(robot, m, *pair, table.row(*pair).boundary_error)


@pytest.mark.long
def test_scan_rejects_designs_that_forward_integration_does_not_confirm(single):
    robot, table = single
    assert len(table.maneuvers["d-u"].settings["scan"]) == 1  # the default 1e-6: the first candidate passes
    strict = TransitionOptions(durations=(2.4,), max_direction_sets=1, extra_durations=(2.8,), extra_direction_sets=1,
                               max_boundary_error=1e-30)
    m = transition(robot, "d", "u", options=strict)  # no design meets 1e-30: the second scan runs too
    log = m.settings["scan"]
    assert [round(e["duration"] / log[0]["duration"], 3) for e in log] == [1.0, round(2.8 / 2.4, 3)]
    assert all(e["feasible"] for e in log)
    assert m.stats["boundary_error"] == min(e["boundary_error"] for e in log)  # the most exact one is kept
    assert m.verify(**check_settings(m)).boundary_error == m.stats["boundary_error"]  # the check's value


@pytest.mark.long
def test_scan_skips_the_forward_integration_of_ill_conditioned_candidates(single):
    robot, _ = single
    gate = TransitionOptions(durations=(2.4,), max_direction_sets=1, extra_durations=(), max_amplification=1e-3)
    m = transition(robot, "d", "u", options=gate)
    (entry,) = m.settings["scan"]
    assert entry["feasible"] and entry["amplification"] > 1e-3
    assert np.isnan(entry["boundary_error"]) and "boundary_error" not in m.stats  # above the gate: not integrated
    assert boundary_error(m) == m.verify(**check_settings(m)).boundary_error <= 1e-6  # the check itself is not gated


@pytest.mark.long
def test_double_pendulum_catalogue_sample():
    robot = _sub_robot(2)
    with ThreadPoolExecutor(1) as pool:  # the second is designed from the time reversal of the first
        table = transitions(robot, pool, pairs=[("dd", "du"), ("du", "dd")], progress=False, cache=False)
    assert isinstance(table, TransitionTable) and table.counts()["designed"] == 2
    back = table.maneuvers["du-dd"]
    assert back.stats["seed"] == "reversed dd-du" and back.stats["iterations"] <= 8
    assert back.settings["directions"] == [-d for d in table.maneuvers["dd-du"].settings["directions"]]
    for row in table.rows:
        assert row.feasible
        _check_transition(robot, table.maneuvers[row.name], row.start, row.goal, row.boundary_error)
    assert "| dd-du |" in table.markdown()


@pytest.fixture(scope="module")
def swing(triple):
    return transition(triple, "ddd", "udu", duration=2.4, directions=direction_candidates("ddd", "udu")[0])


@pytest.mark.long
def test_triple_pendulum_transition(triple, swing):
    assert swing.name == "ddd-udu" and swing.settings["directions"] == list(direction_candidates("ddd", "udu")[0])
    assert len(swing.settings["scan"]) == 1  # fixed duration and directions: no scan
    _check_transition(triple, swing, "ddd", "udu")


def test_hold_is_an_equilibrium(triple):
    m = hold(triple, "udu", 0.3)
    assert m.verify().boundary_error < 1e-12  # u = 0 keeps the robot exactly at rest there
    assert np.allclose(m.states(np.linspace(0, 0.3, 7)), equilibrium_state(triple, "udu"))


@pytest.mark.parametrize("name", ["udu", "ddd", "uud"])
def test_balancing_lqr_at_any_equilibrium(triple, name):
    bal = BalancingLQR(triple, equilibrium=name)
    x_eq = equilibrium_state(triple, name)
    assert np.allclose(bal.equilibrium, x_eq)
    assert np.allclose(triple.dynamics(x_eq, 0.0), 0.0, atol=1e-12)  # an equilibrium of the model
    # independent linearisation: central differences of the dynamics
    h, nx = 1e-6, triple.nx
    A = np.column_stack([(triple.dynamics(x_eq + h * e, 0.0) - triple.dynamics(x_eq - h * e, 0.0)) / (2 * h)
                         for e in np.eye(nx)])
    B = (triple.dynamics(x_eq, h) - triple.dynamics(x_eq, -h)) / (2 * h)
    assert np.allclose(A, bal.A, atol=1e-6) and np.allclose(B, bal.B[:, 0], atol=1e-6)
    X, K = bal.X, bal.K
    care = A.T @ X + X @ A - X @ B[:, None] @ np.linalg.solve(bal.R, B[None, :]) @ X + bal.Q
    assert np.max(np.abs(care)) < 1e-6 * max(1.0, np.max(np.abs(X)))
    assert np.max(np.linalg.eigvals(A - B[:, None] @ K).real) < -1e-3
    # the same pose with angles 2 pi apart gives the same law
    shifted = x_eq.copy()
    shifted[1:triple.nq] -= 2 * np.pi
    assert np.allclose(BalancingLQR(triple, equilibrium=shifted).K, K)
    x = x_eq + 0.01 * np.sin(np.arange(nx))
    assert np.isclose(bal.acceleration(0.0, x), -K[0] @ (x - x_eq))


def test_balancing_lqr_rejects_a_non_equilibrium(triple):
    with pytest.raises(ArgumentError, match="at rest with link angles at multiples of pi"):
        BalancingLQR(triple, equilibrium=np.r_[0.0, 0.3, 0.0, 0.0, np.zeros(4)])
    with pytest.raises(ArgumentError, match="equilibrium must be a string of 3 letters"):
        BalancingLQR(triple, equilibrium="ud")


def test_single_pendulum_tour_is_held_at_every_equilibrium(single):
    robot, table = single
    run = run_tour(robot, table, hold_time=0.3)
    assert [p.name for p in run.sequence.phases] == ["d-u", "hold_u", "u-d", "hold_d"]
    assert run.result.success and run.final_error <= 1e-3
    hold_u = run.phases[1]
    assert hold_u.max_tracking_error < 1e-2  # balanced upright by its LQR for the whole hold
    assert np.max(np.abs(run.sequence.junction_errors())) < 1e-9
