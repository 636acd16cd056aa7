"""A recorded run against its design: the simulation's own summaries are the reference."""

from pathlib import Path

import numpy as np
import pytest

from tripend_pin import trajio
from tripend_pin.closed_loop import run_sequence
from tripend_pin.comparison import align_start, compare_run
from tripend_pin.errors import ArgumentError, ShapeError
from tripend_pin.state import wrap_angle_error

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def sequence():
    return trajio.load(ROOT / "trajectories" / "sequence.npz")


@pytest.fixture(scope="module")
def noisy_run(sequence):
    """The complete sequence under its TV-LQR with process noise (1 kHz, force input, limits on)."""
    return run_sequence(sequence.robot, sequence, process_noise=0.02, seed=11)


def _same_as_summaries(cmp, run):
    assert [p.name for p in cmp.phases] == [p.name for p in run.phases]
    for mine, theirs in zip(cmp.phases, run.phases):
        assert mine.max_tracking_error == pytest.approx(theirs.max_tracking_error, abs=1e-9)
        assert mine.end_error == pytest.approx(theirs.final_state_error, abs=1e-9)
        assert mine.force_peak == pytest.approx(theirs.peak_force, abs=1e-9)


def test_given_start_reports_the_simulations_own_errors(sequence, noisy_run):
    r = noisy_run.result
    cmp = compare_run(sequence, r.t, r.x, r.force, start=0.0)
    _same_as_summaries(cmp, noisy_run)
    # RMS figures straight from the arrays, phase by phase
    n = sequence.robot.n_links
    err = wrap_angle_error(r.x - sequence.states(r.t), n)
    for ph in cmp.phases:
        sel = (r.t >= ph.start - 1e-12) & (r.t <= ph.end + 1e-12)
        assert ph.angle_rms == pytest.approx(np.sqrt(np.mean(err[sel, 1:1 + n] ** 2)), rel=1e-12)
        assert ph.cart_rms == pytest.approx(np.sqrt(np.mean(err[sel, 0] ** 2)), rel=1e-12)
        assert ph.design_force_peak == pytest.approx(np.max(np.abs(sequence.forces(r.t[sel]))), rel=1e-12)
    assert cmp.end_error == pytest.approx(noisy_run.final_error, abs=1e-9)


def _early_log(result, pre):
    """The run as a logger that started ``pre`` samples before the controller would record it."""
    t = np.arange(pre + result.t.size) * 1e-3 + 12.0
    x = np.vstack([np.repeat(result.x[:1], pre, axis=0), result.x])
    return t, x, np.r_[np.zeros(pre), result.force]


def test_start_found_from_the_motion_of_a_log_that_begins_early(sequence, noisy_run):
    quiet = run_sequence(sequence.robot, sequence)
    t, x, f = _early_log(quiet.result, 737)
    cmp = compare_run(sequence, t, x, f)
    assert cmp.aligned_by == "motion" and cmp.start == t[737]
    _same_as_summaries(cmp, quiet)
    t, x, f = _early_log(noisy_run.result, 737)  # the noise moves the best fit by a sample or two
    assert abs(align_start(sequence, t, x) - t[737]) <= 2.5e-3


def test_bad_runs_are_refused(sequence, noisy_run):
    r = noisy_run.result
    with pytest.raises(ShapeError):
        compare_run(sequence, r.t, r.x[:, :6], r.force, start=0.0)
    with pytest.raises(ArgumentError, match="no run sample falls inside"):
        compare_run(sequence, r.t, r.x, r.force, start=100.0)
    t = r.t.copy()
    t[100:] += 0.01  # a gap: not uniform
    with pytest.raises(ArgumentError, match="uniformly sampled"):
        compare_run(sequence, t, r.x, r.force)
    with pytest.raises(ArgumentError, match="shorter than the first phase"):
        compare_run(sequence, r.t[:100], r.x[:100])
    with pytest.raises(ArgumentError, match="ManeuverSequence"):
        compare_run(sequence.phases[0].maneuver, r.t, r.x, start=0.0)


def test_replay_draws_the_design_translucent_beside_the_run(sequence, noisy_run, tmp_path):
    from tripend_pin import viz
    from tripend_pin.viz.animation import GHOST_OPACITY

    r = noisy_run.result
    cmp = compare_run(sequence, r.t[:1500], r.x[:1500], r.force[:1500], start=0.0)
    anim = viz.comparison_animation(cmp)
    clips = {k.lower(): c for k, c in anim.commands[-1].animation.clips.items()}
    run = np.array(clips["/meshcat/tripend/joints/cart_joint"].tracks["position"].values)
    design = np.array(clips["/meshcat/tripend/ghost/joints/cart_joint"].tracks["position"].values)
    # the two carts are apart by the cart's tracking error, frame by frame (the cart axis is world x)
    gap = np.interp(anim.times, cmp.t, cmp.x[:, 0] - cmp.reference[:, 0])
    assert np.allclose(run[:, 0] - design[:, 0], gap, atol=1e-9) and np.max(np.abs(gap)) > 1e-3
    ghosts = [c for c in anim.commands if type(c).__name__ == "SetObject" and "ghost" in c.path.lower()]
    solids = [c for c in anim.commands if type(c).__name__ == "SetObject" and "/joints/" in c.path.lower()
              and "ghost" not in c.path.lower()]
    assert len(ghosts) == len(solids) > 0
    assert all(g.object.material.opacity == GHOST_OPACITY and g.object.material.transparent for g in ghosts)
    out = viz.write_comparison_html(cmp, tmp_path / "cmp.html")
    assert "new MeshCat.Viewer" in out.read_text()


@pytest.mark.long
def test_cli_compare_on_a_saved_simulation(sequence, noisy_run, tmp_path, capsys):
    import json

    from tripend_pin.cli import main

    r = noisy_run.result
    trajio.save(trajio.SimulationRecord(sequence.robot, r.t, r.x, r.u, r.force), tmp_path / "run.npz")
    assert main(["compare", str(tmp_path / "run.npz"), str(ROOT / "trajectories" / "sequence.npz"),
                 "--start", "0", "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "periodic_3" in out and "(given)" in out
    data = json.loads((tmp_path / "out" / "comparison.json").read_text())
    for mine, theirs in zip(data["phases"], noisy_run.phases):
        assert mine["max_tracking_error"] == pytest.approx(theirs.max_tracking_error, abs=1e-9)
        assert mine["end_error"] == pytest.approx(theirs.final_state_error, abs=1e-9)
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert "compare.png" in names and "comparison.html" in names and "compare_2_periodic_1.png" in names
    assert len([n for n in names if n.startswith("compare_")]) == len(sequence.phases)


def test_cli_compare_reads_a_rig_log_in_its_own_layout(sequence, noisy_run, tmp_path, capsys):
    """A logger's CSV: BOM, ';', clockwise degrees from the hanging pose, mm, rates, the force, 0.25 s early."""
    import json

    from tripend_pin.cli import main

    r = noisy_run.result
    pre = 250
    t = np.arange(pre + r.t.size) * 1e-3
    x = np.vstack([np.repeat(r.x[:1], pre, axis=0), r.x])
    f = np.r_[np.zeros(pre), r.force]
    n = sequence.robot.n_links
    deg = np.degrees(-(x[:, 1:1 + n] - np.pi))  # clockwise, zero hanging
    rates = np.degrees(-x[:, 2 + n:])
    rows = ["time;pos_mm;" + ";".join(f"a{i}" for i in range(n)) + ";vel_mm;"
            + ";".join(f"w{i}" for i in range(n)) + ";F;comment"]
    for k in range(t.size):
        vals = [t[k], 1e3 * x[k, 0], *deg[k], 1e3 * x[k, n + 1], *rates[k], f[k]]
        rows.append(";".join(repr(float(v)) for v in vals) + ";ok")
    (tmp_path / "log.csv").write_bytes(b"\xef\xbb\xbf" + "\r\n".join(rows).encode())
    (tmp_path / "rig.toml").write_text(
        'time = "time"\ncart = "pos_mm"\ncart_unit = "mm"\ncart_rate = "vel_mm"\ninput = false\nforce = "F"\n'
        'angles = ["a0", "a1", "a2"]\nrates = ["w0", "w1", "w2"]\nangle_kind = "absolute"\nangle_sign = -1\n'
        'angle_zero = "hanging"\nangle_unit = "deg"\nheld_out = []\n')
    design = str(ROOT / "trajectories" / "sequence.npz")
    assert main(["compare", str(tmp_path / "log.csv"), design, "--format", str(tmp_path / "rig.toml"),
                 "--start", "0.25", "-o", str(tmp_path / "out"), "--no-html"]) == 0
    data = json.loads((tmp_path / "out" / "comparison.json").read_text())
    for mine, theirs in zip(data["phases"], noisy_run.phases):
        assert mine["max_tracking_error"] == pytest.approx(theirs.max_tracking_error, abs=1e-9)
        assert mine["end_error"] == pytest.approx(theirs.final_state_error, abs=1e-9)
        assert mine["force_peak"] == pytest.approx(theirs.peak_force, abs=1e-9)
    figures = sorted(p.name for p in (tmp_path / "out").glob("compare*.png"))
    assert figures[0] == "compare.png" and len(figures) == 1 + len(sequence.phases)
    capsys.readouterr()
    (tmp_path / "two.toml").write_text((tmp_path / "rig.toml").read_text().replace('["a0", "a1", "a2"]', '["a0", "a1"]')
                                       .replace('["w0", "w1", "w2"]', '["w0", "w1"]'))
    assert main(["compare", str(tmp_path / "log.csv"), design, "--format", str(tmp_path / "two.toml"),
                 "-o", str(tmp_path / "out2")]) == 2
    assert "the record has 2 links, the design's robot 3" in capsys.readouterr().err
    assert not (tmp_path / "out2").exists()


@pytest.mark.long
def test_replay_shows_two_pendulums_in_headless_chromium(sequence, noisy_run, tmp_path):
    from test_viz import _chromium, _drawn_pixels, _screenshot
    from tripend_pin import viz

    exe = _chromium()
    p = sequence.robot.parameters
    plant = sequence.robot.with_parameters(m=tuple(np.array(p.m) * 1.04))  # loses the design: the two part
    run = run_sequence(plant, sequence, process_noise=0.02, seed=1).result
    cmp = compare_run(sequence, run.t[:1500], run.x[:1500], run.force[:1500], start=0.0)
    both = viz.write_comparison_html(cmp, tmp_path / "both.html").as_uri()
    one = viz.write_html(sequence.robot, cmp.t, cmp.x, tmp_path / "one.html", force=cmp.force).as_uri()
    shots = [_screenshot(exe, page + "#t=1.2", tmp_path / f"{k}.png", 400, tmp_path / "profile")
             for k, page in enumerate((both, one))]
    drawn_both, drawn_one = (int(_drawn_pixels(img).sum()) for img in shots)
    assert drawn_one > 1500 and drawn_both > drawn_one + 500, (drawn_both, drawn_one)
