"""Grid search through an executor (report's conclusion: automate the sensitive BVP)."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from tripend_pin import ArgumentError
from tripend_pin.design.search import search

P_REPORT = np.array([-0.0138, 0.0912, 0.0258, -0.0104, -0.0127, -0.0165])


def test_search_ranks_converged_designs(robot):
    with ThreadPoolExecutor(max_workers=2) as pool:
        out = search(robot, "periodic", [1.096], [0.01, 0.02], executor=pool, progress=False, verify=True)
    assert [c.guess for c in out.results] == [0.01, 0.02]
    # the report's sensitivity to the initial guess: 0.02 instead of 0.01 does not converge
    assert out.results[0].feasible and not out.results[1].success and "did not converge" in out.results[1].message
    assert out.ranked == [out.results[0]]
    best = out.best
    assert np.max(np.abs(np.array(best.p) - P_REPORT)) < 5e-4
    assert best.boundary_error < 1e-6
    assert best.peak_acceleration == pytest.approx(29.34, abs=0.05)


def test_search_rejects_bad_grids(robot):
    with pytest.raises(ArgumentError, match="kind"):
        search(robot, "cartwheel", [1.0])
    with pytest.raises(ArgumentError, match="must not be empty"):
        search(robot, "periodic", [])


@pytest.mark.long
def test_early_stop_runs_waves_in_grid_order_and_a_warm_run_repeats_it(robot, tmp_path):
    # swing-up of the bundled robot: (2.1 s, all links clockwise) is the report's design, feasible
    grid = dict(directions=[(-1.0, -1.0, -1.0), (-1.0, -1.0, 1.0), (-1.0, 1.0, -1.0)], progress=False,
                verify=True, cache=tmp_path)
    with ThreadPoolExecutor(max_workers=2) as pool:
        out = search(robot, "swing_up", [2.1, 1.8], executor=pool, enough=1.0, wave=1, **grid)
        assert [(c.duration, c.directions) for c in out.results] == [(2.1, (-1.0, -1.0, -1.0))]
        assert out.skipped == 5 and out.best is out.results[0]
        assert out.best.feasible and out.best.utilisation <= 1.0 and out.best.boundary_error <= 1e-6
        # a wave of 2: the second point runs too, and the stop comes after it
        two = search(robot, "swing_up", [2.1, 1.8], executor=pool, enough=1.0, wave=2, **grid)
    assert len(two.results) == 2 and two.skipped == 4 and two.results[0].cached
    np.testing.assert_array_equal(two.results[0].p, out.best.p)
    # a demand no design meets (utilisation <= 1e-3): every wave runs, as without the early stop
    with ThreadPoolExecutor(max_workers=2) as pool:
        full = search(robot, "swing_up", [2.1, 1.8], executor=pool, enough=1e-3, wave=2, **grid)
    assert full.skipped == 0 and len(full.results) == 6
    assert [c.duration for c in full.results] == [2.1, 2.1, 2.1, 1.8, 1.8, 1.8]


def test_the_error_says_when_forward_integration_not_a_limit_failed(robot):
    """A design within the limits whose forward integration misses the goal: no limit is blamed."""
    from tripend_pin.design.auto import find_error
    from tripend_pin.design.search import Candidate, SearchOutcome

    unverified = Candidate("entry", 1.395, None, None, True, False, peak_acceleration=60.2, utilisation=0.752,
                           binding="u_max", boundary_error=0.036)
    beyond = Candidate("entry", 1.1, None, None, True, False, peak_acceleration=100.0, utilisation=1.25,
                       binding="u_max", boundary_error=float("nan"))
    err = find_error(robot, "entry", SearchOutcome([unverified, beyond]))
    assert "not confirmed by forward integration (boundary error 0.036 > 1e-6)" in str(err)
    assert "binds" not in str(err) and err.result is unverified
    only_beyond = find_error(robot, "entry", SearchOutcome([beyond]))
    assert "u_max = 80 binds (best design reaches 100)" in str(only_beyond)
