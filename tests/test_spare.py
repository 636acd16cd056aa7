"""Designs with spare terms by least-norm multiple shooting (tripend_pin.design.spare, spare_scan, spare_solver).

References are independent of the solver: forward integration of the feedforward on the full
model (``Maneuver.verify``, Radau), the limits on the dense grid, finite differences of the
residual, the closed-form effort, the catalogue's boundary conventions and the periodic
Riccati's Floquet multipliers.  The robot is the benchmarks' double pendulum (a robot not in
the package), so that each design takes seconds.
"""

import math

import numpy as np
import pytest

from tripend_pin import CartPendulum, DesignError, Parameters
from tripend_pin.closed_loop import run_sequence
from tripend_pin.control.tvlqr import tvlqr
from tripend_pin.design import AUTO, ManeuverSequence
from tripend_pin.design.auto import AutoOptions, find
from tripend_pin.design.bvp import shooting_nodes
from tripend_pin.design.catalog import entry, periodic_orbit
from tripend_pin.design.least_norm import maneuver_amplification
from tripend_pin.design.maneuver import Maneuver
from tripend_pin.design.optimal import effort
from tripend_pin.design.reversal import reversed_spare
from tripend_pin.design.search import check_settings, exactness
from tripend_pin.design.series import CartSeries
from tripend_pin.design.spare import SPARE_KINDS, SpareSettings, shooting_segment, spare_design, spare_durations
from tripend_pin.design.spare_guess import hermite_guess
from tripend_pin.design.spare_scan import spare_find, spare_search
from tripend_pin.design.spare_solver import FreeBoundary, free_least_norm, least_effort
from tripend_pin.design.transition_table import hold
from tripend_pin.errors import ArgumentError
from tripend_pin.trajio import load, save

DOUBLE = Parameters(l=(0.35, 0.45), a=(0.18, 0.21), m=(0.7, 0.5), J=(0.0071, 0.0084), d=(0.005, 0.003))
# the benchmarks' quadruple on a 5 m track: its swing-up from scratch at 2.386 s travels 2.2 m (on the
# benchmarks' 2 m track the automatic design reaches a feasible one only through a 5-minute duration scan)
QUADRUPLE = Parameters(l=(0.25, 0.3, 0.35, 0.4), a=(0.13, 0.15, 0.17, 0.19), m=(0.5, 0.45, 0.4, 0.35),
                       J=(0.0026, 0.0034, 0.0041, 0.0047), d=(0.002,) * 4, x_max=2.5)
TWO_PI = 2.0 * np.pi


@pytest.fixture(scope="module")
def double():
    return CartPendulum.from_parameters(DOUBLE)


@pytest.fixture(scope="module")
def up(double):
    return spare_design(double, "swing_up", 1.7)


@pytest.fixture(scope="module")
def orbit(double):
    return spare_design(double, "periodic", 0.888)


def _checked(m):
    """The design is confirmed by forward integration (the automatic design's check) and stays within every limit."""
    assert m.success
    assert exactness(m)[0]
    assert m.feasibility().ok, m.feasibility().violations
    return m


@pytest.mark.long
def test_swing_up_has_the_catalogue_conventions_and_verifies(double, up):
    _checked(up)
    n = double.n_links
    assert up.name == "swing_up" and not up.periodic and up.series.basis == "cosine"
    assert up.p.size == 2 * n + 6 and up.settings["method"] == "spare"
    # catalogue convention: starts at theta = -pi * directions (default all -1: +pi), cart at rest at 0
    np.testing.assert_allclose(up.state(0.0), np.r_[0.0, np.pi, np.pi, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(up.state(up.duration), double.upright_state(), atol=1e-9)
    np.testing.assert_allclose(up.controls(np.array([0.0]))[0], up.control(0.0))


@pytest.mark.long
def test_swing_down_from_the_time_reversed_swing_up(double, up):
    down = _checked(reversed_spare(up, "swing_down", False, up.settings["segment"]))
    assert down.settings["reversed_from"] == "swing_up" and not down.settings["mirror"]
    assert down.p.size == up.p.size and down.series.basis == "cosine"
    np.testing.assert_allclose(down.state(0.0), double.upright_state(), atol=1e-12)
    np.testing.assert_allclose(down.state(down.duration), up.state(0.0), atol=1e-9)
    # without friction the reversal would be exact: with it the design stays close to the reversed swing-up
    t = np.linspace(0.0, up.duration, 50)
    assert np.max(np.abs(down.states(t)[:, 1:3] - up.states(up.duration - t)[:, 1:3])) < 0.5


def test_orbit_with_a_free_rate_is_periodic_and_stabilised_by_the_periodic_tvlqr(double, orbit):
    _checked(orbit)
    assert orbit.periodic and orbit.series.basis == "sine" and orbit.settings["free_rate"]
    rate = orbit.settings["eta_dot0"][-1]
    assert rate > 0 and orbit.settings["eta_dot0"][:-1] == [0.0]
    shift = np.zeros(double.nx)
    shift[2] = TWO_PI  # the top link turns once, everything else repeats
    np.testing.assert_allclose(orbit.state(orbit.duration), orbit.state(0.0) + shift, atol=1e-9)
    ctl = tvlqr(double, orbit)
    assert ctl.periodic and ctl.riccati_converged
    assert np.max(np.abs(ctl.floquet_multipliers())) < 1.0
    assert np.max(np.abs(ctl.open_loop_floquet_multipliers())) > 1.0


@pytest.mark.long
def test_entry_and_defuse_join_the_orbit_and_the_sequence_is_continuous(double, up, orbit):
    T = round(1.3 * orbit.duration, 3)
    entry = _checked(spare_design(double, "entry", T, orbit=orbit))
    defuse = _checked(reversed_spare(entry, "defuse", True, entry.settings["segment"]))
    assert defuse.settings["reversed_from"] == "entry" and defuse.settings["mirror"]
    np.testing.assert_allclose(entry.state(T)[1:], orbit.state(0.0)[1:], atol=1e-9)
    np.testing.assert_allclose(defuse.state(0.0)[1:], orbit.state(orbit.duration)[1:] - [0, TWO_PI, 0, 0, 0],
                               atol=1e-9)
    down = reversed_spare(up, "swing_down", False, up.settings["segment"])
    seq = ManeuverSequence([up, entry, orbit, orbit, defuse, down])
    assert np.max(seq.junction_errors()) < 1e-8


def test_save_and_load_keep_the_design(double, orbit, tmp_path):
    path = save(orbit, tmp_path / "orbit.json")
    back = load(path, double)
    np.testing.assert_array_equal(back.p, orbit.p)
    assert back.periodic and back.settings["method"] == "spare" and back.series.n_params == orbit.series.n_params
    t = np.linspace(0.0, orbit.duration, 17)
    np.testing.assert_allclose(back.states(t), orbit.states(t), atol=1e-12)


def test_free_rate_jacobian_matches_finite_differences(double):
    n, T = double.n_links, 0.9
    series = CartSeries("sine", T, 2 * n + 2)
    nodes = shooting_nodes(T, 0.3)
    free = np.zeros((2 * n, 1))
    free[-1, 0] = 1.0
    fb = FreeBoundary(double, series, nodes, np.zeros(2 * n), np.r_[0.0, TWO_PI, 0.0, 0.0], free, free)
    rng = np.random.default_rng(5)
    z = np.r_[rng.normal(0.0, 0.3, fb.offset), rng.normal(0.0, 0.01, fb.k), [2.0]]
    _, J = fb.residual(z, True, 1e-11)
    for j in (fb.offset, fb.size - 1):  # a coefficient and the free rate
        h = 1e-6
        e = np.zeros(fb.size)
        e[j] = h
        fd = (fb.residual(z + e, False, 1e-11)[0] - fb.residual(z - e, False, 1e-11)[0]) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-5, atol=1e-6)


def test_least_effort_lowers_the_closed_form_effort_and_keeps_the_solution(double):
    n, T = double.n_links, 1.7
    series = CartSeries("cosine", T, 2 * n + 6)
    nodes = shooting_nodes(T, shooting_segment(double))
    ya, yb = np.r_[np.pi, np.pi, 0.0, 0.0], np.zeros(2 * n)
    fb = FreeBoundary(double, series, nodes, ya, yb)
    scale = np.r_[np.ones(fb.offset), 1.0 / series.omegas[2:] ** 2]
    z, err, _ = free_least_norm(fb, np.concatenate(hermite_guess(ya, yb, nodes) + [np.zeros(fb.k)]), scale)
    assert err <= 1e-8
    lower, accepted = least_effort(fb, z, scale, steps=6)
    assert accepted >= 1
    before, after = effort(series, z[fb.offset:])[0], effort(series, lower[fb.offset:])[0]
    assert after < 0.99 * before
    assert np.max(np.abs(fb.residual(lower, False, 1e-9)[0])) <= 1e-7


@pytest.mark.long
def test_search_ranks_verified_designs_and_names_the_binding_limit(double):
    out = spare_search(double, "periodic", [0.888])
    assert out.best is not None and out.best_candidate.feasible
    c = out.candidates[0]
    assert c.boundary_error <= 1e-6 and math.isclose(c.rate, out.best.settings["eta_dot0"][-1])
    assert out.maneuver(double) is out.best
    weak = CartPendulum.from_parameters(DOUBLE.replace(u_max=5.0))
    failed = spare_search(weak, "periodic", [0.888])
    assert failed.best is None and failed.candidates[0].success
    with pytest.raises(DesignError, match="u_max") as info:
        failed.maneuver(weak)
    assert info.value.result is failed.maneuvers[0]


def test_bad_arguments_and_non_convergence(double):
    with pytest.raises(ArgumentError):
        spare_design(double, "hold", 1.0)
    with pytest.raises(ArgumentError):
        spare_design(double, "periodic", 1.0, directions=[-1, -1])
    with pytest.raises(ArgumentError):
        spare_design(double, "swing_up", 1.0, directions=[-1, 0])
    with pytest.raises(ArgumentError):
        spare_design(double, "swing_up", 1.0, settings=SpareSettings(swing_seed="guess"))
    with pytest.raises(DesignError) as info:
        spare_design(double, "swing_up", 0.15, settings=SpareSettings(restarts=1, max_iter=5))
    assert info.value.result is not None and not info.value.result.success
    assert set(SPARE_KINDS) == {"swing_up", "swing_down", "periodic", "entry", "defuse"}
    assert all(T > 0 for T in spare_durations(double, "entry"))


@pytest.mark.long
def test_the_automatic_design_of_a_long_chain_uses_spare_terms_and_the_cache(double, tmp_path):
    """``spare_links=2`` treats the double as a long chain: orbit and entry by spare_find, then from the cache."""
    opts = AutoOptions(spare_links=2, cache=tmp_path, progress=False)
    orbit = _checked(periodic_orbit(double, AUTO, AUTO, auto=opts))
    n = double.n_links
    assert orbit.p.size == 2 * n + 6 and orbit.settings["free_rate"] and orbit.settings["eta_dot0"][-1] > 0
    entry_ = _checked(entry(double, AUTO, orbit=orbit, auto=opts))
    np.testing.assert_allclose(entry_.state(entry_.duration)[1:], orbit.state(0.0)[1:], atol=1e-9)
    again = find(double, "periodic", {"duration": AUTO, "theta_dot0": AUTO}, opts)
    assert again.candidate.cached and again.candidate.feasible
    np.testing.assert_array_equal(again.maneuver.p, orbit.p)
    # an impossible demand: the error names the binding limit, and the failure is cached too
    weak = CartPendulum.from_parameters(DOUBLE.replace(u_max=5.0))
    for _ in range(2):
        with pytest.raises(DesignError, match="u_max"):
            spare_find(weak, "periodic", [0.888], options=opts)


@pytest.fixture(scope="module")
def quad_orbit():
    quad = CartPendulum.from_parameters(QUADRUPLE)
    # 0.962 s stretched from 1.019 s: forward integration misses by 1.1e-6 (Radau) .. 1.2e-6 (extended
    # precision, converged), its amplification 3.8e9: confirmed two-sided (junction 2.9e-10)
    return spare_search(quad, "periodic", [1.019, 0.962], stop_at_feasible=False).maneuvers[1]


@pytest.mark.long
def test_a_quadruple_orbit_with_spare_terms_verifies_and_is_stabilised(quad_orbit):
    """n = 4 (the benchmarks' quadruple, not in the package): the orbit with the top link's rate found."""
    quad = quad_orbit.robot
    orbit = _checked(quad_orbit)
    shift = np.zeros(quad.nx)
    shift[4] = TWO_PI
    np.testing.assert_allclose(orbit.state(orbit.duration), orbit.state(0.0) + shift, atol=1e-9)
    assert orbit.p.size == 2 * 4 + 6 and orbit.settings["eta_dot0"][:3] == [0.0, 0.0, 0.0]
    ctl = tvlqr(quad, orbit)
    assert ctl.riccati_converged and np.max(np.abs(ctl.floquet_multipliers())) < 1.0


@pytest.fixture(scope="module")
def quad_entry(quad_orbit):
    return spare_design(quad_orbit.robot, "entry", 1.3, orbit=quad_orbit)


@pytest.mark.long
def test_a_quadruple_entry_too_unstable_for_one_sided_integration_is_confirmed_two_sided(quad_orbit, quad_entry):
    """The quadruple's entry (1.3 s, its lower links upright throughout): an error at the start grows
    2.4e12-fold by the end, so the forward integration misses the orbit by round-off times that
    (measured 2.6e-3); integrated forward from the start and backward from the orbit's start it meets
    itself to 1.5e-8, and the same check fails a feedforward off by 1e-6 relative."""
    quad, m = quad_orbit.robot, quad_entry
    assert m.success and m.feasibility().ok, m.feasibility().violations
    np.testing.assert_allclose(m.state(m.duration)[1:], quad_orbit.state(0.0)[1:], atol=1e-9)
    np.testing.assert_allclose(m.state(0.0)[1:], np.r_[0, 0, 0, -TWO_PI, np.zeros(5)], atol=1e-12)
    amp = maneuver_amplification(m)
    err = m.verify().boundary_error  # Radau in double precision
    assert amp > 1e11 and 1e-6 < err < 1e-14 * amp  # the miss is round-off grown by the amplification
    ok, err2, junction = exactness(m)
    assert err2 == m.verify(**check_settings(m)).boundary_error  # the check integrates as verify() with its settings
    assert ok and err2 > 1e-6 and junction < 1e-7
    nq, X = quad.nq, m.x
    wrong = Maneuver(quad, m.series, m.p * (1 + 1e-6), m.t, np.c_[X[:, 1:nq], X[:, nq + 1:]], settings={}, stats={},
                     success=True, status=0, message="perturbed", periodic=False, name="entry")
    assert wrong.verify_two_sided().boundary_error > 1e-6


@pytest.mark.long
def test_a_quadruple_is_designed_end_to_end_and_its_closed_loop_ends_at_the_hanging_rest(quad_orbit, quad_entry):
    """n = 4: swing-up, entry, orbit, defuse (the entry reversed), swing-down (the swing-up reversed) join
    into the complete sequence; its switched TV-LQR (cart force, 1 kHz, limits on) brings the robot
    from the hanging rest through all of it back to the hanging rest."""
    quad = quad_orbit.robot
    up = spare_design(quad, "swing_up", 2.386)  # the automatic design's duration on the 2 m track
    down = reversed_spare(up, "swing_down", False, up.settings["segment"])
    defuse = reversed_spare(quad_entry, "defuse", True, quad_entry.settings["segment"])
    for m in (up, down, defuse):
        assert m.success and m.feasibility().ok, (m.name, m.feasibility().violations)
        assert exactness(m)[0], m.name
    np.testing.assert_allclose(up.state(0.0)[1:], np.r_[np.pi * np.ones(4), np.zeros(5)], atol=1e-12)
    np.testing.assert_allclose(defuse.state(defuse.duration)[1:], np.r_[0, 0, 0, TWO_PI, np.zeros(5)], atol=1e-9)
    seq = ManeuverSequence([up, quad_entry, quad_orbit, quad_orbit, defuse, down, hold(quad, "dddd", 1.0)])
    assert np.max(seq.junction_errors()) < 1e-8
    run = run_sequence(quad, seq)
    by_name = {p.name: p for p in run.phases}
    assert by_name["swing_down"].final_state_error < 2e-2  # measured 3.5e-3
    assert max(p.max_tracking_error for p in run.phases) < 0.3  # measured 0.11 (in the swing-up)
    assert run.final_error < 1e-3  # after one second held at the hanging rest (measured 3.6e-4)


@pytest.mark.long
def test_spare_terms_are_the_last_resort_of_a_three_link_search(tmp_path):
    """The "experimental" preset's entry at 1.7 s: the square design is too fast for the cart, the spare one is not."""
    robot = CartPendulum.from_parameters(Parameters.preset("experimental"))
    opts = AutoOptions(cache=tmp_path, progress=False)
    orbit = periodic_orbit(robot, AUTO, AUTO, auto=opts)
    res = find(robot, "entry", {"duration": AUTO, "orbit": orbit},
               AutoOptions(durations=(1.7,), rescue=0, cache=tmp_path, progress=False))
    square, spare = res.outcome.results
    assert square.success and not square.feasible and square.binding == "v_max" and len(square.p) == 6
    assert spare.feasible and res.candidate.message.startswith("spare")
    m = _checked(res.maneuver)
    assert m.p.size == 2 * 3 + 6 and m.duration == 1.7
    np.testing.assert_allclose(m.state(m.duration)[1:], orbit.state(0.0)[1:], atol=1e-9)
    without = AutoOptions(durations=(1.7,), rescue=0, spare=False, cache=tmp_path, progress=False)
    with pytest.raises(DesignError, match="v_max"):
        find(robot, "entry", {"duration": AUTO, "orbit": orbit}, without)
