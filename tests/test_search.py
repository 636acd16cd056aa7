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
