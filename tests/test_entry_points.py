"""One exception class per kind of mistake, at every public entry point.

* :func:`test_wrong_kind_of_argument`: a string in place of the robot raises
  :class:`ArgumentError` (also a ``TypeError``) naming the argument, at every public
  function and class that takes a robot; entry points that take another object
  instead (a manoeuvre, a sequence, a record, matrices) refuse a wrong kind of it
  with the same class.  :func:`test_every_robot_entry_point_is_listed` keeps the
  table complete: a new public callable with a ``robot`` / ``plant`` parameter must
  be added to it.
* :func:`test_bad_settings`: representative bad settings per entry point: an unknown
  option or a wrong kind of object is an :class:`ArgumentError`, a bad number a
  :class:`ParameterError` (or :class:`ShapeError` / :class:`NonFiniteError`), never
  ``DesignError`` / ``ControlError`` / ``SimulationError``, which are kept for failures
  at run time.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from types import SimpleNamespace

import numpy as np
import pytest

import tripend_pin
import tripend_pin.identification.refinement
import tripend_pin.identification.regressors
import tripend_pin.identification.rows
import tripend_pin.identification.settings
from tripend_pin import (
    ArgumentError,
    CartPendulum,
    ControlError,
    DesignError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    SimulationError,
    TripendError,
    identification,
    info,
    native,
    rig,
    rig_study,
    robustness,
    trajio,
    viz,
)
from tripend_pin.cli.common import sequence_durations
from tripend_pin.closed_loop import SwitchedController, run_sequence, stabilize
from tripend_pin.comparison import compare_run, read_run
from tripend_pin.control import (
    CEIC,
    DEFAULT_GAINS,
    TVLQR,
    BalancingLQR,
    default_weights,
    equilibrium_of,
    equilibrium_state,
    lqr,
    tune_gains,
    tvlqr,
)
from tripend_pin.control.bem import BEMSolver, bem_level0
from tripend_pin.control.cascade import cascade
from tripend_pin.control.ceic import linearize_closed_loop
from tripend_pin.demo import run_demo, run_tour_demo
from tripend_pin.design import (
    MANEUVERS,
    CartSeries,
    Maneuver,
    ManeuverSequence,
    defuse,
    design,
    entry,
    full_sequence,
    periodic_orbit,
    swing_down,
    swing_up,
)
from tripend_pin.design.auto import duration_grid, find, find_error, rate_grid, time_scale
from tripend_pin.design.bvp import BVPOptions, BVPProblem, continuation_step
from tripend_pin.design.cache import cache_key, read_design
from tripend_pin.design.catalog import sweep_from_orbit
from tripend_pin.design.continuation import continue_path, sweep_durations
from tripend_pin.design.homotopy import continue_design
from tripend_pin.design.problems import maneuvers
from tripend_pin.design.reversal import reversed_design
from tripend_pin.design.search import (
    Candidate,
    SearchOutcome,
    cached_candidate,
    candidate_key,
    design_candidate,
    record_candidate,
    search,
    stretch_search,
)
from tripend_pin.design.sequence import auto_phases
from tripend_pin.design.spare import limit_rows, shooting_segment, spare_design, spare_durations
from tripend_pin.design.spare_guess import rotor_guess, rotor_rate
from tripend_pin.design.spare_scan import SpareOutcome, spare_find, spare_search
from tripend_pin.design.spare_solver import FreeBoundary
from tripend_pin.design.transition_table import hold, tour, transitions
from tripend_pin.design.transitions import mirror_symmetric, transition
from tripend_pin.estimation import EKF, LinearKF
from tripend_pin.export import ControllerExport, chain_constants, controller_export
from tripend_pin.native.batch import momentum_regressors
from tripend_pin.sensors import DirtyDerivative, SensorChannel, Sensors
from tripend_pin.simulate import simulate
from tripend_pin.simulate_step import compiled_plant
from tripend_pin.transitions_catalog import catalog, closed_loop_error, run_tour, stabilized_run

Z3 = [0.0, 0.0, 0.0]


class Hold:
    """A controller that applies zero force / acceleration."""

    def force(self, t, x):
        return 0.0

    def acceleration(self, t, x):
        return 0.0


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    robot = CartPendulum.default()
    orbit = periodic_orbit(robot)
    sequence = ManeuverSequence([orbit, orbit])
    t = np.linspace(0.0, 0.1, 3)
    record = SimpleNamespace(t=t, x=np.zeros((3, robot.nx)))  # what viz.replay / viz.show accept
    saved = trajio.save(orbit, tmp_path_factory.mktemp("saved") / "orbit.npz")
    return SimpleNamespace(robot=robot, orbit=orbit, sequence=sequence, record=record, saved=saved,
                           out=tmp_path_factory.mktemp("out"), x=robot.upright_state(), q=np.zeros(4), v=np.zeros(4))


def _quiet(*_args):
    return None


def _maneuver_of(robot, c):
    return Maneuver(robot, c.orbit.series, c.orbit.p, c.orbit.t, np.zeros((c.orbit.t.size, 6)),
                    settings={}, stats={}, success=True, status=0, message="", periodic=False, name="m")


# ---------------------------------------------------------------- the robot argument
#: entry point (``module.qualname`` of the callable) -> (argument name, call with ``bad`` in place of the robot)
ROBOT_ENTRY_POINTS = {
    "tripend_pin.design.assemblies.catalog.periodic_orbit": ("robot", lambda bad, c: periodic_orbit(bad)),
    "tripend_pin.design.assemblies.catalog.swing_up": ("robot", lambda bad, c: swing_up(bad)),
    "tripend_pin.design.assemblies.catalog.swing_down": ("robot", lambda bad, c: swing_down(bad)),
    "tripend_pin.design.assemblies.catalog.entry": ("robot", lambda bad, c: entry(bad)),
    "tripend_pin.design.assemblies.catalog.defuse": ("robot", lambda bad, c: defuse(bad, orbit=c.orbit)),
    "tripend_pin.design.problems.maneuvers.design_periodic": ("robot", lambda bad, c: maneuvers.design_periodic(bad)),
    "tripend_pin.design.problems.maneuvers.design_swing_up": ("robot", lambda bad, c: maneuvers.design_swing_up(bad)),
    "tripend_pin.design.problems.maneuvers.design_swing_down": ("robot", lambda bad, c: maneuvers.design_swing_down(bad)),
    "tripend_pin.design.problems.maneuvers.design_entry": ("robot", lambda bad, c: maneuvers.design_entry(bad)),
    "tripend_pin.design.problems.maneuvers.design_defuse": ("robot", lambda bad, c: maneuvers.design_defuse(bad, orbit=c.orbit)),
    "tripend_pin.design.problems.maneuvers.check_orbit": ("robot", lambda bad, c: maneuvers.check_orbit(bad, c.orbit, np.zeros(3))),
    "tripend_pin.design.problems.maneuvers.orbit_rates": ("robot", lambda bad, c: maneuvers.orbit_rates(bad, None)),
    "tripend_pin.design.problems.maneuvers.ManeuverSpec.design": ("robot", lambda bad, c: MANEUVERS["swing_up"].design(bad)),
    "tripend_pin.design.assemblies.sequence.full_sequence": ("robot", lambda bad, c: full_sequence(bad)),
    "tripend_pin.design.problems.maneuvers.sweep_from_orbit": ("robot", lambda bad, c: sweep_from_orbit(bad, "entry", c.orbit,
                                                                                             [1.5])),
    "tripend_pin.design.search.auto.find": ("robot", lambda bad, c: find(bad, "swing_up", {"duration": 2.1})),
    "tripend_pin.design.search.candidates.find_error": ("robot", lambda bad, c: find_error(bad, "swing_up", SearchOutcome())),
    "tripend_pin.design.problems.defaults.time_scale": ("robot", lambda bad, c: time_scale(bad)),
    "tripend_pin.design.search.options.duration_grid": ("robot", lambda bad, c: duration_grid(bad, "swing_up")),
    "tripend_pin.design.search.options.rate_grid": ("robot", lambda bad, c: rate_grid(bad)),
    "tripend_pin.design.search.transitions.mirror_symmetric": ("robot", lambda bad, c: mirror_symmetric(bad)),
    "tripend_pin.design.search.engine.record_candidate": ("robot", lambda bad, c: record_candidate(bad, None, None, False,
                                                                                          False, 0.0)),
    "tripend_pin.design.search.engine.cached_candidate": ("robot", lambda bad, c: cached_candidate(bad, None, False, False)),
    "tripend_pin.design.search.reversal.reversed_design": ("robot", lambda bad, c: reversed_design(bad, None)),
    "tripend_pin.design.problems.spare.spare_design": ("robot", lambda bad, c: spare_design(bad, "swing_up", 2.1)),
    "tripend_pin.design.problems.spare.limit_rows": ("robot", lambda bad, c: limit_rows(bad, CartSeries("sine", 1.0, 6))),
    "tripend_pin.design.problems.spare.shooting_segment": ("robot", lambda bad, c: shooting_segment(bad)),
    "tripend_pin.design.problems.spare.spare_durations": ("robot", lambda bad, c: spare_durations(bad, "swing_up")),
    "tripend_pin.design.search.spare_scan.SpareOutcome.maneuver": (
        "robot", lambda bad, c: SpareOutcome("swing_up", [], [], 0.0).maneuver(bad)),
    "tripend_pin.design.search.spare_scan.spare_search": ("robot", lambda bad, c: spare_search(bad, "periodic", [1.0])),
    "tripend_pin.design.search.spare_scan.spare_find": ("robot", lambda bad, c: spare_find(bad, "periodic", [1.0])),
    "tripend_pin.design.solvers.spare_solver.FreeBoundary": (
        "robot", lambda bad, c: FreeBoundary(bad, CartSeries("sine", 1.0, 6), np.linspace(0, 1, 3), np.zeros(6),
                                             np.zeros(6))),
    "tripend_pin.design.problems.spare_guess.rotor_rate": ("robot", lambda bad, c: rotor_rate(bad, 2, 1.0)),
    "tripend_pin.design.problems.spare_guess.rotor_guess": ("robot", lambda bad, c: rotor_guess(bad, 2, 1.0,
                                                                                       np.linspace(0, 1, 3))),
    "tripend_pin.design.search.engine.design_candidate": (
        "robot", lambda bad, c: design_candidate(bad, Candidate("swing_up", 2.1, 0.01, None, True, True))),
    "tripend_pin.design.search.cache.cache_key": ("robot", lambda bad, c: cache_key(bad, "swing_up", {})),
    "tripend_pin.design.search.cache.read_design": ("robot", lambda bad, c: read_design(c.out, "none", bad)),
    "tripend_pin.design.solvers.homotopy.continue_design": ("robot", lambda bad, c: continue_design(c.orbit, bad)),
    "tripend_pin.design.solvers.continuation.continue_path": (
        "robot", lambda bad, c: continue_path(bad, (np.linspace(0, 1, 3), np.zeros((6, 3)), np.zeros(6)), [],
                                              lambda lam: (Z3, Z3, Z3, Z3), "m")),
    "tripend_pin.design.solvers.continuation.sweep_durations": (
        "robot", lambda bad, c: sweep_durations(bad, "m", (np.linspace(0, 1, 3), np.zeros((6, 3)), np.zeros(6)), 1.0,
                                                [], lambda lam: (Z3, Z3, Z3, Z3), "sine", None)),
    "tripend_pin.design.assemblies.sequence.auto_phases": ("robot", lambda bad, c: auto_phases(bad)),
    "tripend_pin.info.feasibility_report": ("robot", lambda bad, c: info.feasibility_report(bad)),
    "tripend_pin.design.search.engine.candidate_key": (
        "robot", lambda bad, c: candidate_key(bad, Candidate("swing_up", 2.1, 0.01, None, True, True))),
    "tripend_pin.design.search.engine.stretch_search": ("robot", lambda bad, c: stretch_search(bad, SearchOutcome())),
    "tripend_pin.design.solvers.bvp.design": ("robot", lambda bad, c: design(bad, 1.0, Z3, Z3, Z3, Z3)),
    "tripend_pin.design.solvers.bvp.continuation_step": (
        "robot", lambda bad, c: continuation_step(bad, 1.0, np.zeros(6), np.zeros(6),
                                                  (np.linspace(0, 1, 5), np.zeros((6, 5)), np.zeros(6)),
                                                  tol=1e-3, max_nodes=100)),
    "tripend_pin.design.solvers.bvp_problem.BVPProblem": ("robot", lambda bad, c: BVPProblem(bad, CartSeries("sine", 1.0, 6),
                                                                             np.zeros(6), np.zeros(6))),
    "tripend_pin.design.search.engine.search": ("robot", lambda bad, c: search(bad, "periodic", [1.0], progress=False)),
    "tripend_pin.control.tvlqr.tvlqr": ("robot", lambda bad, c: tvlqr(bad, c.orbit)),
    "tripend_pin.control.tvlqr.TVLQR": ("robot", lambda bad, c: TVLQR(bad, c.orbit, *default_weights(3), True, None,
                                                                      1e-3, 0.0, 10, 2, 1e-8)),
    "tripend_pin.control.balance.BalancingLQR": ("robot", lambda bad, c: BalancingLQR(bad)),
    "tripend_pin.control.balance.equilibrium_state": ("robot", lambda bad, c: equilibrium_state(bad, "udu")),
    "tripend_pin.control.tvlqr.equilibrium_of": ("robot", lambda bad, c: equilibrium_of(bad, c.x)),
    "tripend_pin.design.search.transitions.transition": ("robot", lambda bad, c: transition(bad, "ddd", "udu")),
    "tripend_pin.design.assemblies.transition_table.transitions": ("robot", lambda bad, c: transitions(bad, progress=False)),
    "tripend_pin.design.assemblies.transition_table.hold": ("robot", lambda bad, c: hold(bad, "udu")),
    "tripend_pin.design.assemblies.transition_table.tour": ("robot", lambda bad, c: tour(bad)),
    "tripend_pin.transitions_catalog.stabilized_run": ("plant", lambda bad, c: stabilized_run(bad, c.orbit)),
    "tripend_pin.transitions_catalog.closed_loop_error": ("plant", lambda bad, c: closed_loop_error(bad, c.orbit)),
    "tripend_pin.transitions_catalog.catalog": ("robot", lambda bad, c: catalog(bad, progress=False)),
    "tripend_pin.transitions_catalog.run_tour": ("robot", lambda bad, c: run_tour(bad)),
    "tripend_pin.demo.run_tour_demo": ("robot", lambda bad, c: run_tour_demo(bad, c.out / "tour", say=_quiet)),
    "tripend_pin.control.ceic.CEIC": ("robot", lambda bad, c: CEIC(bad)),
    "tripend_pin.control.ceic.tune_gains": ("robot", lambda bad, c: tune_gains(bad)),
    "tripend_pin.control.ceic.linearize_closed_loop": ("robot", lambda bad, c: linearize_closed_loop(bad, DEFAULT_GAINS)),
    "tripend_pin.control.bem.BEMSolver": ("robot", lambda bad, c: BEMSolver(bad)),
    "tripend_pin.control.bem.bem_level0": ("robot", lambda bad, c: bem_level0(bad, c.q, c.v, 0.0)),
    "tripend_pin.control.cascade.cascade": ("robot", lambda bad, c: cascade(bad, c.q, c.v)),
    "tripend_pin.simulate.simulate": ("plant", lambda bad, c: simulate(bad, Hold(), c.x, 0.01)),
    "tripend_pin.closed_loop.stabilize": ("robot", lambda bad, c: stabilize(bad, c.sequence)),
    "tripend_pin.closed_loop.run_sequence": ("plant", lambda bad, c: run_sequence(bad, c.sequence)),
    "tripend_pin.robustness.run": ("robot", lambda bad, c: robustness.run(bad, progress=False)),
    "tripend_pin.viz.animation.animate": ("robot", lambda bad, c: viz.animate(bad, c.record.t, c.record.x)),
    "tripend_pin.viz.animation.write_html": ("robot", lambda bad, c: viz.write_html(bad, c.record.t, c.record.x, c.out / "a.html")),
    "tripend_pin.viz.replay.replay": ("robot", lambda bad, c: viz.replay(c.record, robot=bad, serve=False)),
    "tripend_pin.viz.inline.show": ("robot", lambda bad, c: viz.show(c.record, robot=bad)),
    "tripend_pin.info.describe": ("robot", lambda bad, c: info.describe(bad)),
    "tripend_pin.info.equilibria": ("robot", lambda bad, c: info.equilibria(bad)),
    "tripend_pin.demo.run_demo": ("robot", lambda bad, c: run_demo(bad, c.out / "demo", say=_quiet)),
    "tripend_pin.design.results.maneuver.Maneuver": ("robot", lambda bad, c: _maneuver_of(bad, c)),
    "tripend_pin.trajio.load": ("robot", lambda bad, c: trajio.load(c.saved, robot=bad)),
    "tripend_pin.identification.excitation.excitation": ("robot", lambda bad, c: identification.excitation(bad)),
    "tripend_pin.identification.solver.identification": (
        "robot", lambda bad, c: identification.identification(bad, [0.0], [[0.0] * 4], [0.0])),
    "tripend_pin.identification.solver.identify": (
        "robot", lambda bad, c: identification.identify(bad, [0.0], [[0.0] * 4], [0.0])),
    "tripend_pin.identification.records.record_of": ("robot", lambda bad, c: identification.record_of(None, bad)),
    "tripend_pin.identification.records.check_record": (
        "robot", lambda bad, c: identification.check_record(bad, [0.0], [[0.0] * 4], [0.0])),
    "tripend_pin.identification.records.read_record": (
        "robot", lambda bad, c: identification.read_record("x.csv", bad)),
    "tripend_pin.rig.commission": ("plant", lambda bad, c: rig.commission(bad, c.robot)),
    "tripend_pin.rig.record_on": ("plant", lambda bad, c: rig.record_on(bad, None)),
    "tripend_pin.rig.identify_plant": ("robot", lambda bad, c: rig.identify_plant(bad, None)),
    "tripend_pin.rig.closed_loop": ("plant", lambda bad, c: rig.closed_loop(bad, c.robot, c.orbit, None)),
    "tripend_pin.rig.nominal_loop": ("plant", lambda bad, c: rig.nominal_loop(bad, c.robot)),
    "tripend_pin.rig_study.study_plants": ("robot", lambda bad, c: rig_study.study_plants(bad, 0.05, 1)),
    "tripend_pin.rig_study.monte_carlo": ("robot", lambda bad, c: rig_study.monte_carlo(bad, progress=False)),
    "tripend_pin.rig_study.acceleration_error": ("model", lambda bad, c: rig_study.acceleration_error(bad, c.robot)),
    "tripend_pin.identification.regressors.acceleration_rows": (
        "robot", lambda bad, c: identification.regressors.acceleration_rows(bad, None, None, None)),
    "tripend_pin.identification.regressors.momentum_signals": (
        "robot", lambda bad, c: identification.regressors.momentum_signals(bad, None, None)),
    "tripend_pin.identification.solver.base_fit": (
        "robot", lambda bad, c: identification.solver.base_fit(bad, None, None, None)),
    "tripend_pin.identification.solver.fit_record": (
        "robot", lambda bad, c: identification.solver.fit_record(bad, None)),
    "tripend_pin.identification.record_fit.identify_record": (
        "robot", lambda bad, c: identification.identify_record(bad, None)),
    "tripend_pin.identification.refinement.refine": (
        "robot", lambda bad, c: identification.refine(bad, None, None)),
    "tripend_pin.identification.refinement.window_sensitivities": (
        "model", lambda bad, c: identification.refinement.window_sensitivities(bad, None, 1, 1e-3, False)),
    "tripend_pin.identification.rows.filtered_rows": (
        "gen", lambda bad, c: identification.rows.filtered_rows(bad, None, None, 1e-3, None)),
    "tripend_pin.identification.swings.free_swings": (
        "plant", lambda bad, c: identification.free_swings(bad, [[3.0, 0.0, 0.0]], 1.0)),
    "tripend_pin.identification.solver.BaseFit": (
        "robot", lambda bad, c: identification.solver.BaseFit(bad, identification.IdentificationSettings(), np.zeros(3),
                                                              np.zeros((3, 3)), 0.0, 1.0, 3)),
    "tripend_pin.identification.settings.IdentificationSettings.resolve": (
        "robot", lambda bad, c: identification.settings.IdentificationSettings().resolve(bad)),
    "tripend_pin.trajio.SimulationRecord": (
        "robot", lambda bad, c: trajio.save(trajio.SimulationRecord(bad, c.record.t, c.record.x, np.zeros(3), np.zeros(3)),
                                            c.out / "rec.npz")),
    "tripend_pin.cli.common.sequence_durations": (
        "robot", lambda bad, c: sequence_durations(bad, SimpleNamespace(durations=None))),
    "tripend_pin.export.chain.chain_constants": ("robot", lambda bad, c: chain_constants(bad)),
    "tripend_pin.native.closed_form.chain_constants": ("robot", lambda bad, c: native.chain_constants(bad)),
    "tripend_pin.native.engine.engine_for": ("robot", lambda bad, c: native.engine_for(bad)),
    "tripend_pin.native.batch.momentum_regressors": ("robot", lambda bad, c: momentum_regressors(bad, np.zeros(3))),
    "tripend_pin.simulate_step.compiled_plant": ("plant", lambda bad, c: compiled_plant(bad, None)),
    "tripend_pin.export.tables.ControllerExport": (
        "robot", lambda bad, c: ControllerExport(bad, None, None, [], [], None, 1000.0, {})),
    "tripend_pin.comparison.read_run": ("robot", lambda bad, c: read_run(c.saved, bad)),
    "tripend_pin.estimation.EKF": ("robot", lambda bad, c: EKF(bad)),
    "tripend_pin.estimation.LinearKF": ("robot", lambda bad, c: LinearKF(bad)),
    "tripend_pin.sensors.DirtyDerivative": ("robot", lambda bad, c: DirtyDerivative(bad)),
    "tripend_pin.sensors.SensorChannel": ("robot", lambda bad, c: SensorChannel(Sensors(), bad)),
    "tripend_pin.sensors.Sensors.steps": ("robot", lambda bad, c: Sensors().steps(bad)),
    "tripend_pin.sensors.Sensors.noise_std": ("robot", lambda bad, c: Sensors().noise_std(bad)),
    "tripend_pin.sensors.Sensors.variance": ("robot", lambda bad, c: Sensors().variance(bad)),
    "tripend_pin.sensors.Sensors.exact": ("robot", lambda bad, c: Sensors().exact(bad, c.x)),
    "tripend_pin.sensors.Sensors.quantize": ("robot", lambda bad, c: Sensors().quantize(bad, c.q)),
    "tripend_pin.sensors.Sensors.measure": ("robot", lambda bad, c: Sensors().measure(bad, c.x)),
    "tripend_pin.sensors.Sensors.channel": ("robot", lambda bad, c: Sensors().channel(bad)),
}

#: entry points taking another object than a robot: (message pattern, call with a wrong kind of that object)
OBJECT_ENTRY_POINTS = {
    "export.controller_export(source=str)": (r"^source must be a ManeuverSequence or a Maneuver, got str$",
                                             lambda c: controller_export("orbit")),
    "comparison.compare_run(sequence=str)": (r"^sequence must be a ManeuverSequence, got str$",
                                             lambda c: compare_run("orbit", [0.0, 1.0], np.zeros((2, 8)))),
    "control.lqr(A=str)": (r"^A must be a numeric array, got 'robot'$",
                           lambda c: lqr("robot", np.zeros((2, 1)), np.eye(2), 1.0)),
    "control.tvlqr(maneuver=str)": (r"^maneuver must have \.duration \(got str\)$", lambda c: tvlqr(c.robot, "orbit")),
    "control.CEIC(gains=dict)": (r"^gains must be a CEICGains, got dict$", lambda c: CEIC(c.robot, gains={})),
    "design.design(options=dict)": (r"^options must be a BVPOptions, got dict$",
                                    lambda c: design(c.robot, 1.0, Z3, Z3, Z3, Z3, options={})),
    "design.design(initial=str)": (r"^initial must be a Maneuver or a tuple \(t, y, p\), got str$",
                                   lambda c: design(c.robot, 1.0, Z3, Z3, Z3, Z3, initial="orbit")),
    "design.entry(orbit=str)": (r"^orbit must be a Maneuver from periodic_orbit, got str$",
                                lambda c: entry(c.robot, orbit="orbit")),
    "design.ManeuverSequence(str)": (r"^maneuvers must be Maneuver objects, got str$",
                                     lambda c: ManeuverSequence(["orbit"])),
    "closed_loop.stabilize(sequence=Maneuver)": (r"^sequence must be a ManeuverSequence, got Maneuver$",
                                                 lambda c: stabilize(c.robot, c.orbit)),
    "closed_loop.run_sequence(sequence=str)": (r"^sequence must be a ManeuverSequence, got str$",
                                               lambda c: run_sequence(c.robot, "sequence")),
    "simulate(controller=object)": (r"^controller object has no force\(t, x\) method needed for input='force'$",
                                    lambda c: simulate(c.robot, object(), c.x, 0.01)),
    "robustness.run(settings=dict)": (r"^settings must be a StudySettings, got dict$",
                                      lambda c: robustness.run(settings={}, progress=False)),
    "trajio.save(str)": (r"^cannot save a str: expected Maneuver, ManeuverSequence or a record with robot, t, x$",
                         lambda c: trajio.save("orbit", c.out / "x.npz")),
    "viz.replay(str)": (r"^replay needs an object with attributes \.t and \.x; str has no \.t$",
                        lambda c: viz.replay("orbit", serve=False)),
    "viz.show(str)": (r"^replay needs an object with attributes \.t and \.x; str has no \.t$", lambda c: viz.show("orbit")),
    "viz.show_figure(str)": (r"^show_figure needs matplotlib figures or paths of PNG files, got 'figure'$",
                             lambda c: viz.show_figure("figure")),
}


def _robot_case(entry):
    name, call = entry
    return f"^{name} must be a CartPendulum, got str$", lambda c: call("robot", c)


WRONG_KIND = {**{f"{key} (robot)": _robot_case(v) for key, v in ROBOT_ENTRY_POINTS.items()}, **OBJECT_ENTRY_POINTS}
WRONG_KIND_PARAMS = [pytest.param(k, id=k) for k in sorted(WRONG_KIND)]


@pytest.mark.parametrize("case", WRONG_KIND_PARAMS)
def test_wrong_kind_of_argument(case, ctx):
    pattern, call = WRONG_KIND[case]
    with pytest.raises(ArgumentError, match=pattern) as info_:
        call(ctx)
    assert isinstance(info_.value, TypeError)  # what a plain Python function would raise for a wrong type


def _public_callables():
    """``module.qualname`` -> callable of every public function and class of the package (``__all__``)."""
    out = {}
    for mod_info in pkgutil.walk_packages(tripend_pin.__path__, "tripend_pin."):
        mod = importlib.import_module(mod_info.name)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                out[f"{obj.__module__}.{obj.__qualname__}"] = obj
                if inspect.isclass(obj):
                    for meth_name, meth in vars(obj).items():
                        if inspect.isfunction(meth) and not meth_name.startswith("_"):
                            out[f"{obj.__module__}.{meth.__qualname__}"] = meth
    return out


def test_every_robot_entry_point_is_listed():
    """Every public function, class and method with a ``robot`` / ``plant`` parameter is in the table above."""
    listed = set(ROBOT_ENTRY_POINTS)
    methods_on_a_robot_of_their_own = {  # methods that take a robot besides the one they were built for
        "tripend_pin.robustness_settings.StudySettings.resolved",  # the study's own robot, after run() checked it
    }
    missing = []
    for key, obj in _public_callables().items():
        try:
            params = inspect.signature(obj).parameters
        except (TypeError, ValueError):
            continue
        if ({"robot", "plant"} & set(params)) and key not in listed and key not in methods_on_a_robot_of_their_own:
            missing.append(key)
    assert not missing, f"add these entry points to ROBOT_ENTRY_POINTS: {missing}"


# ---------------------------------------------------------------- bad settings
#: case -> (exception class, exact message start, call)
BAD_SETTINGS = {
    # manoeuvre design
    "periodic_orbit negative period": (ParameterError, "duration must be > 0, got -1.0",
                                       lambda c: periodic_orbit(c.robot, period=-1.0)),
    "swing_up zero duration": (ParameterError, "duration must be > 0, got 0.0", lambda c: swing_up(c.robot, 0.0)),
    "swing_down bad directions": (ArgumentError, "directions must be +1 or -1 per link, got [1.0, 0.0, -1.0]",
                                  lambda c: swing_down(c.robot, directions=[1.0, 0.0, -1.0])),
    "entry negative duration": (ParameterError, "duration must be > 0, got -1.5",
                                lambda c: entry(c.robot, -1.5, orbit=c.orbit)),
    "defuse orbit of other rates": (ArgumentError, "orbit starts at link rates",
                                    lambda c: defuse(c.robot, theta_dot0=[0.0, 0.0, 2.0], orbit=c.orbit)),
    "full_sequence negative cycles": (ParameterError, "cycles must be an integer >= 0, got -1",
                                      lambda c: full_sequence(c.robot, cycles=-1)),
    "ManeuverSequence empty": (ArgumentError, "a sequence needs at least one manoeuvre", lambda c: ManeuverSequence([])),
    "ManeuverSequence names": (ArgumentError, "got 2 names for 1 manoeuvres",
                               lambda c: ManeuverSequence([c.orbit], ["a", "b"])),
    "design unknown basis": (ArgumentError, "basis must be one of ('sine', 'cosine'), got 'fourier'",
                             lambda c: design(c.robot, 1.0, Z3, Z3, Z3, Z3, basis="fourier")),
    "design negative duration": (ParameterError, "duration must be > 0, got -1.0",
                                 lambda c: design(c.robot, -1.0, Z3, Z3, Z3, Z3)),
    "design n_params": (ParameterError, "n_params must equal 2 * n_links = 6",
                        lambda c: design(c.robot, 1.0, Z3, Z3, Z3, Z3, n_params=4)),
    "design negative tolerance": (ParameterError, "tol must be > 0, got -1e-06",
                                  lambda c: design(c.robot, 1.0, Z3, Z3, Z3, Z3, options=BVPOptions(tol=-1e-6))),
    "design NaN boundary": (NonFiniteError, "eta0 contains NaN or inf",
                            lambda c: design(c.robot, 1.0, [0.0, np.nan, 0.0], Z3, Z3, Z3)),
    "search unknown kind": (ArgumentError, "kind must be one of ('periodic', 'swing_up', 'swing_down', 'entry', "
                                           "'defuse'), got 'cartwheel'",
                            lambda c: search(c.robot, "cartwheel", [1.0], progress=False)),
    "search negative duration": (ParameterError, "durations must be > 0, got -1.0",
                                 lambda c: search(c.robot, "periodic", [-1.0], progress=False)),
    "search empty grid": (ArgumentError, "durations and guesses must not be empty",
                          lambda c: search(c.robot, "periodic", [], progress=False)),
    # controllers
    "tvlqr unknown terminal": (ArgumentError,
                               "terminal must be 'zero', 'care', 'equilibrium' or an (nx, nx) matrix, got 'bogus'",
                               lambda c: tvlqr(c.robot, c.orbit, periodic=False, terminal="bogus")),
    "tvlqr negative tolerance": (ParameterError, "tol must be > 0, got -1e-08", lambda c: tvlqr(c.robot, c.orbit, tol=-1e-8)),
    "tvlqr zero step": (ParameterError, "dt must be > 0, got 0.0", lambda c: tvlqr(c.robot, c.orbit, dt=0.0)),
    "tvlqr periods": (ParameterError, "periods must be an integer >= 1, got 0", lambda c: tvlqr(c.robot, c.orbit, periods=0)),
    "tvlqr Q shape": (ShapeError, "Q must have shape (8, 8), got shape (3, 3)", lambda c: tvlqr(c.robot, c.orbit, Q=np.eye(3))),
    "tvlqr Q not PSD": (ParameterError, "Q must be positive semidefinite", lambda c: tvlqr(c.robot, c.orbit, Q=-np.eye(8))),
    "tvlqr Floquet of a non-periodic": (ArgumentError, "Floquet multipliers are defined for periodic manoeuvres only",
                                        lambda c: tvlqr(c.robot, c.orbit, periodic=False).floquet_multipliers()),
    "default_weights zero links": (ParameterError, "n_links must be an integer >= 1, got 0", lambda c: default_weights(0)),
    "lqr R not PD": (ParameterError, "R must be positive definite", lambda c: lqr(np.zeros((2, 2)), np.ones(2), np.eye(2), -1.0)),
    "lqr B shape": (ShapeError, "B must have shape (2, m), got shape (3,)",
                    lambda c: lqr(np.zeros((2, 2)), np.ones(3), np.eye(2), 1.0)),
    "BalancingLQR reference": (ArgumentError, "reference must be a callable t -> (x_d, xdot_d, xddot_d), got float",
                               lambda c: BalancingLQR(c.robot, reference=0.5)),
    "BalancingLQR R NaN": (NonFiniteError, "R contains NaN or inf", lambda c: BalancingLQR(c.robot, R=np.nan)),
    "CEIC reference": (ArgumentError, "reference must be callable t -> (x_d, xd_d, xdd_d), got float",
                       lambda c: CEIC(c.robot, reference=0.5)),
    "CEIC negative BEM tolerance": (ParameterError, "bem_tol must be > 0, got -1.0", lambda c: CEIC(c.robot, bem_tol=-1.0)),
    "CEIC reference returns 2 numbers": (ArgumentError, "reference(0.0) must return 3 finite numbers",
                                         lambda c: CEIC(c.robot, reference=lambda t: (0.0, 0.0)).force(0.0, c.x)),
    "tune_gains zero input weight": (ParameterError, "r_weight must be > 0, got 0.0", lambda c: tune_gains(c.robot, r_weight=0.0)),
    "tune_gains negative alpha": (ParameterError, "alpha must be >= 0, got -1.0", lambda c: tune_gains(c.robot, alpha=-1.0)),
    "BEMSolver negative tolerance": (ParameterError, "tol must be > 0, got -1.0", lambda c: BEMSolver(c.robot, tol=-1.0)),
    "BEMSolver max_iter": (ParameterError, "max_iter must be an integer >= 1, got 0", lambda c: BEMSolver(c.robot, max_iter=0)),
    "BEMSolver level": (ArgumentError, "level must be in 0..2 (level 3 is fully actuated), got 3",
                        lambda c: BEMSolver(c.robot).solve(3, c.q, c.v, 0.0)),
    "cascade past the last level": (ArgumentError, "level 3 is the last (fully actuated) level of the cascade",
                                    lambda c: cascade(c.robot, c.q, c.v)[-1].next()),
    # simulation and closed loop
    "simulate unknown input": (ArgumentError, "input must be 'force' or 'acceleration', got 'torque'",
                               lambda c: simulate(c.robot, Hold(), c.x, 0.01, input="torque")),
    "simulate negative duration": (ParameterError, "duration must be > 0, got -1.0",
                                   lambda c: simulate(c.robot, Hold(), c.x, -1.0)),
    "run_sequence unknown input": (ArgumentError, "input must be 'force' or 'acceleration', got 'torque'",
                                   lambda c: run_sequence(c.robot, c.sequence, Hold(), input="torque")),
    "run_sequence negative noise": (ParameterError, "process_noise must be >= 0",
                                    lambda c: run_sequence(c.robot, c.sequence, Hold(), process_noise=-0.1)),
    "stabilize weights not numeric": (ArgumentError, "Q must be a numeric array, got 'large'",
                                      lambda c: stabilize(c.robot, c.sequence, Q="large")),
    "SwitchedController boundaries": (ArgumentError, "boundaries must be increasing",
                                      lambda c: SwitchedController([Hold()], [1.0, 0.0], ["a"])),
    # studies and visualisation
    "robustness unknown controller": (ArgumentError, "controller must be one of ('tvlqr', 'ceic'), got 'pid'",
                                      lambda c: robustness.run(controller="pid", progress=False)),
    "robustness negative tolerance": (ParameterError, "angle_tolerance must be > 0, got -0.1",
                                      lambda c: robustness.run(angle_tolerance=-0.1, progress=False)),
    "robustness unknown setting": (ArgumentError, "unknown study setting(s) ['colour']",
                                   lambda c: robustness.run(colour="red", progress=False)),
    "animate zero fps": (ParameterError, "fps must be > 0, got 0.0",
                         lambda c: viz.animate(c.robot, c.record.t, c.record.x, fps=0.0)),
    "write_html negative speed": (ParameterError, "speed must be > 0, got -1.0",
                                  lambda c: viz.write_html(c.robot, c.record.t, c.record.x, c.out / "b.html", speed=-1.0)),
    "show zero height": (ParameterError, "height must be an integer >= 1, got 0", lambda c: viz.show(c.record, height=0)),
}


@pytest.mark.parametrize("case", sorted(BAD_SETTINGS))
def test_bad_settings(case, ctx):
    exc, message, call = BAD_SETTINGS[case]
    with pytest.raises(TripendError) as info_:
        call(ctx)
    assert type(info_.value) is exc, f"{type(info_.value).__name__}: {info_.value}"
    assert not isinstance(info_.value, (DesignError, ControlError, SimulationError))  # those are run-time failures
    assert re.match(re.escape(message), str(info_.value)), str(info_.value)
