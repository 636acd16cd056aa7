"""Issue 5 acceptance: 60 s of CEIC tracking x_c^d = 0.5 sin(0.5 t) on the nonlinear model at 1 kHz."""

import numpy as np
import pytest

from tripend_pin.control import CEIC, default_reference
from tripend_pin.simulate import simulate

pytestmark = pytest.mark.long  # long closed-loop CEIC runs: `pytest -m long`


@pytest.fixture(scope="module")
def run(robot):
    ctl = CEIC(robot)
    res = simulate(robot, ctl, robot.upright_state(), 60.0, rate=1000.0)
    return ctl, res


def test_links_stay_balanced_and_cart_tracks(run):
    ctl, res = run
    assert res.success, res.message
    assert np.abs(res.x[:, 1:4]).max() < 0.5
    late = res.t >= 30.0
    xd = np.array([default_reference(t)[0] for t in res.t[late]])
    err = np.abs(res.x[late, 0] - xd)
    assert err.max() < 0.06  # steady-state error, docs/ceic.md: 0.038 m max, 0.028 m rms


def test_bem_errors_smallest_on_top_link_and_closed_phase_portraits(run, robot):
    ctl, res = run
    sel = slice(30000, None, 20)  # settled part, every 20 ms
    trace = ctl.trace(res.t[sel], res.x[sel])
    rms = np.sqrt(np.mean(trace.bem_errors(res.x[sel]) ** 2, axis=0))
    assert rms.shape == (3,) and np.argmin(rms) == 2
    # closed curves: the state repeats after one reference period 2 pi / 0.5 = 4 pi s
    period = int(round(4 * np.pi * 1000))
    k0 = int(np.searchsorted(res.t, 40.0))
    drift = np.abs(res.x[k0 + period] - res.x[k0])
    assert drift[1:4].max() < 1e-3 and drift[5:].max() < 1e-2
