"""Every CLI subcommand end to end on small inputs, with bad-input cases."""

import json

import numpy as np
import pytest

from tripend_pin import CartPendulum, trajio
from tripend_pin.cli import main
from tripend_pin.design.catalog import periodic_orbit


def png_not_blank(path):
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    gray = img[..., :3].mean(axis=2)
    assert gray.std() > 0.02 and (gray < 0.9).mean() > 0.005, f"{path} looks blank"


@pytest.fixture(scope="module")
def orbit_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "orbit.npz"
    trajio.save(periodic_orbit(CartPendulum.default()), path)
    return path


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(err):
    lines = [l for l in err.strip().splitlines() if l]
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in err, err
    return lines[0]


def test_info(capsys):
    code, out, _ = run(capsys, "info", "--preset", "experimental")
    assert code == 0 and "UUU: 3 unstable" in out and "0.870" in out


def test_info_bad_urdf(capsys, tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'>")
    code, _, err = run(capsys, "info", "--urdf", str(bad))
    assert code == 2 and "not well-formed XML" in one_line_error(err)


def test_design_periodic_and_custom_errors(capsys, tmp_path):
    out = tmp_path / "p.npz"
    code, text, _ = run(capsys, "design", "periodic", "-o", str(out))
    assert code == 0 and out.exists() and "feasible: True" in text
    m = trajio.load(out)
    assert np.max(np.abs(m.p - [-0.0138, 0.0912, 0.0258, -0.0104, -0.0127, -0.0165])) < 5e-4
    code, _, err = run(capsys, "design", "custom", "--duration", "1.0", "-o", str(tmp_path / "c.npz"))
    assert code == 2 and "--eta0" in one_line_error(err)
    assert not (tmp_path / "c.npz").exists()
    code, _, err = run(capsys, "design", "periodic", "--guess", "abc")
    assert code == 2 and "invalid float value" in one_line_error(err)
    code, _, err = run(capsys, "design", "wobble")
    assert code == 2 and "invalid choice" in one_line_error(err)


def test_simulate_tvlqr_and_ceic(capsys, orbit_file, tmp_path):
    rec = tmp_path / "sim.npz"
    code, out, _ = run(capsys, "simulate", str(orbit_file), "--periods", "1", "--perturb", "0.02", "-o", str(rec))
    assert code == 0 and "success" in out and "Floquet" in out
    back = trajio.load(rec)
    assert back.x.shape[1] == 8 and back.t[-1] == pytest.approx(1.096, abs=1e-9)
    code, out, _ = run(capsys, "simulate", "--controller", "ceic", "--duration", "1.0")
    assert code == 0 and "max |theta|" in out
    code, _, err = run(capsys, "simulate", str(tmp_path / "missing.npz"))
    assert code == 2 and "not found" in one_line_error(err)
    code, _, err = run(capsys, "simulate", "--controller", "tvlqr")
    assert code == 2 and "needs a trajectory FILE" in one_line_error(err)
    code, _, err = run(capsys, "simulate", str(orbit_file), "--impulse", "0.5")
    assert code == 2 and "TIME:P0" in one_line_error(err)


def test_replay_html_and_live(capsys, orbit_file, tmp_path):
    html = tmp_path / "r.html"
    code, out, _ = run(capsys, "replay", str(orbit_file), "--html", str(html), "--speed", "2")
    assert code == 0 and html.exists() and html.stat().st_size > 100_000
    code, out, _ = run(capsys, "replay", str(orbit_file), "--no-wait")
    assert code == 0 and "http://127.0.0.1" in out
    broken = tmp_path / "broken.npz"
    broken.write_bytes(orbit_file.read_bytes()[:1000])
    code, _, err = run(capsys, "replay", str(broken), "--html", str(tmp_path / "x.html"))
    assert code == 2 and "truncated or corrupted" in one_line_error(err)
    assert not (tmp_path / "x.html").exists()


def test_plot(capsys, orbit_file, tmp_path):
    code, out, _ = run(capsys, "plot", str(orbit_file), "-o", str(tmp_path / "fig"))
    assert code == 0
    pngs = sorted((tmp_path / "fig").glob("*.png"))
    assert len(pngs) == 2
    for p in pngs:
        png_not_blank(p)
    code, _, err = run(capsys, "plot", str(tmp_path / "nothing.npz"))
    assert code == 2 and "not found" in one_line_error(err)


def test_plot_sequence_file(capsys, tmp_path):
    """A sequence file: phases marked, forces from every phase's inverse dynamics, and the overview."""
    from pathlib import Path

    seq = Path(__file__).resolve().parent.parent / "trajectories" / "sequence.npz"
    code, out, _ = run(capsys, "plot", str(seq), "-o", str(tmp_path / "fig"))
    assert code == 0
    assert sorted(p.name for p in (tmp_path / "fig").glob("*.png")) == [
        "sequence_cart.png", "sequence_links.png", "sequence_overview.png"]


def test_design_choices_and_durations_come_from_the_registry(capsys):
    from tripend_pin.cli import build_parser
    from tripend_pin.design import MANEUVERS, periodic_orbit, swing_up

    with pytest.raises(SystemExit):
        build_parser().parse_args(["design", "--help"])
    usage = " ".join(capsys.readouterr().out.split())
    assert "{" + ",".join([*MANEUVERS, "sequence", "custom"]) + "}" in usage
    assert MANEUVERS["periodic"].duration == periodic_orbit.__defaults__[0] == 1.096
    assert MANEUVERS["swing_up"].duration == swing_up.__defaults__[0] == 2.1


@pytest.mark.long
def test_demo_end_to_end(capsys, tmp_path):
    out = tmp_path / "demo"
    code, text, _ = run(capsys, "demo", "--out", str(out), "--cycles", "1")
    assert code == 0, text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] and summary["final_state_error"] < 1e-3
    assert [p["name"] for p in summary["phases"]] == ["swing_up", "entry", "periodic_1", "defuse", "swing_down"]
    assert summary["floquet"]["closed_loop_max_modulus"] < 1 < summary["floquet"]["open_loop_max_modulus"]
    mu = summary["floquet"]["closed_loop"]  # complex multipliers as [re, im] pairs
    assert len(mu) == 8 and all(len(z) == 2 for z in mu)
    assert max(np.hypot(*z) for z in mu) == pytest.approx(summary["floquet"]["closed_loop_max_modulus"], rel=1e-12)
    pngs = sorted(out.glob("*.png"))
    assert len(pngs) >= 5
    for p in pngs:
        png_not_blank(p)
    assert (out / "replay.html").stat().st_size > 100_000
    seq = trajio.load(out / "full_sequence.npz")
    assert np.max(seq.junction_errors()) < 1e-9
