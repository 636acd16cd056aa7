"""meshcat replay: scene contents against closed-form kinematics, the standalone HTML in a real
headless browser, and the live server on localhost."""

import base64
import html
import os
import re
import shutil
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tripend_pin import ArgumentError, CartPendulum, ParameterError, ShapeError, TripendError, viz

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--no-first-run", "--disable-quic", "--hide-scrollbars", "--window-size=480,360"]


def _cart_input(t):
    return 1.5 * np.sin(2.0 * np.pi * t)


def _falling(robot, duration=1.2, samples=61):
    """The robot released from a tilted state while the cart oscillates (cart-acceleration input)."""
    x0 = robot.upright_state()
    x0[1:robot.nq] = np.linspace(0.3, -0.2, robot.n_links)
    t = np.linspace(0.0, duration, samples)
    sol = solve_ivp(lambda s, x: robot.dynamics(x, _cart_input(s)), (0.0, duration), x0, t_eval=t,
                    rtol=1e-9, atol=1e-9)
    assert sol.success
    return t, sol.y.T


@pytest.fixture(scope="module")
def motion(robot):
    t, X = _falling(robot)
    force = np.array([robot.cart_force(x, _cart_input(s)) for s, x in zip(t, X)])
    return t, X, force


def _closed_form_tip(params, X):
    """Tip of the top link in the report's plane: [x_c - sum l_i sin th_i, sum l_i cos th_i]."""
    th = X[:, 1:1 + params.n_links]
    l = np.asarray(params.l)
    return X[:, 0] - np.sin(th) @ l, np.cos(th) @ l


def _boxes(anim):
    """Sizes of the box visuals per scene path."""
    out = {}
    for cmd in anim.commands:
        if type(cmd).__name__ == "SetObject":
            geo = cmd.object.geometry
            if type(geo).__name__ == "Box":
                out[cmd.path.lower()] = list(geo.lengths)
    return out


def _track(anim, path, prop):
    clip = next(c for cmd in anim.commands if type(cmd).__name__ == "SetAnimation"
                for p, c in cmd.animation.clips.items() if p.lower() == path)
    return np.array(clip.tracks[prop].frames), np.array(clip.tracks[prop].values)


def test_frames_follow_the_trajectory_and_the_closed_form_kinematics(robot, motion):
    t, X, force = motion
    anim = viz.animate(robot, t, X, force=force, fps=25, speed=0.5)
    # 0.5x speed at 25 fps: each frame advances 0.02 s of trajectory time.
    assert np.allclose(np.diff(anim.times), 0.02, atol=1e-12)
    assert anim.times[0] == t[0] and abs(anim.times[-1] - t[-1]) < 1e-12
    assert anim.duration == pytest.approx(2.4, abs=1e-12)
    for i in (1, 3, 5):
        assert np.allclose(anim.states[:, i], np.interp(anim.times, t, X[:, i]))
    tip_x, tip_z = _closed_form_tip(robot.parameters, anim.states)
    assert np.allclose(anim.tip[:, 0], tip_x, atol=1e-12)
    assert np.allclose(anim.tip[:, 2], tip_z, atol=1e-12)
    assert np.allclose(anim.tip[:, 1], 0.0, atol=1e-12)
    assert np.allclose(anim.cart[:, 0], anim.states[:, 0], atol=1e-12)
    # The cart group's animated position is x_c along world x.
    frames, pos = _track(anim, "/meshcat/tripend/joints/cart_joint", "position")
    assert np.allclose(frames, np.arange(frames.size))
    assert np.allclose(pos[:, 0], anim.states[:, 0], atol=1e-12)


def test_force_arrow_scales_with_the_cart_force(robot, motion):
    t, X, force = motion
    anim = viz.animate(robot, t, X, force=force, fps=20)
    f = np.interp(anim.times, t, force)
    assert np.allclose(anim.force, f)
    _, scale = _track(anim, "/meshcat/tripend/force/shaft", "scale")
    assert np.allclose(scale[:, 1], np.maximum(np.abs(f) * 0.4 / np.abs(f).max(), 1e-4))
    # The head sits at the end of the shaft, on the side of the force's sign.
    _, head = _track(anim, "/meshcat/tripend/force/head", "position")
    assert np.allclose(head[:, 0] - anim.cart[:, 0], np.sign(f) * scale[:, 1], atol=1e-12)
    without = viz.animate(robot, t, X, fps=20)
    assert not any("force" in cmd.path.lower() for cmd in without.commands if hasattr(cmd, "path"))
    assert np.all(without.force == 0.0)


def test_parameter_swapped_robot_draws_its_own_link_lengths(robot):
    lengths = (0.2, 0.55, 0.7)
    swapped = robot.with_parameters(l=lengths, a=(0.1, 0.25, 0.3))
    X = swapped.upright_state(0.25)[None, :]
    anim = viz.animate(swapped, [0.0], X, trace=False)
    boxes = _boxes(anim)
    for k, length in enumerate(lengths, start=1):
        assert boxes[f"/meshcat/tripend/joints/joint_{k}/link_{k}_0_0"][2] == pytest.approx(length, rel=1e-12)
    assert anim.tip[0] == pytest.approx([0.25, 0.0, sum(lengths)], abs=1e-12)
    # Rail length from the URDF's generated rail: 2 x_max + 0.3.
    assert boxes["/meshcat/tripend/world/rail_0_0"][0] == pytest.approx(2 * swapped.parameters.x_max + 0.3)


def test_urdf_without_visuals_gets_stand_ins_of_the_right_length(tmp_path, robot):
    text = re.sub(r"<visual>.*?</visual>", "", robot.urdf)
    path = tmp_path / "bare.urdf"
    path.write_text(text)
    bare = CartPendulum.from_urdf(path)
    anim = viz.animate(bare, [0.0], bare.upright_state()[None, :], trace=False)
    sticks = {c.path.lower(): c.object.geometry for c in anim.commands
              if type(c).__name__ == "SetObject" and c.path.lower().endswith("/stick")}
    assert [sticks[f"/meshcat/tripend/joints/joint_{k}/stick"].height for k in (1, 2, 3)] == \
        pytest.approx(robot.parameters.l, rel=1e-12)
    boxes = _boxes(anim)
    assert "/meshcat/tripend/joints/cart_joint/cart_standin" in boxes
    assert boxes["/meshcat/tripend/world/rail_standin"][0] == pytest.approx(2 * robot.parameters.x_max + 0.3)


def test_bad_inputs_name_the_argument(robot, motion):
    t, X, _ = motion
    with pytest.raises(ShapeError, match="X must have shape"):
        viz.animate(robot, t, X[:, :5])
    with pytest.raises(ShapeError, match="non-decreasing"):
        viz.animate(robot, t[::-1], X)
    with pytest.raises(ShapeError, match="force must have shape"):
        viz.animate(robot, t, X, force=np.ones(3))
    with pytest.raises(ParameterError, match="speed"):
        viz.animate(robot, t, X, speed=0.0)
    with pytest.raises(TypeError, match=r"\.t"):
        viz.replay(SimpleNamespace(x=X, robot=robot), serve=False)
    with pytest.raises(TypeError, match="robot"):
        viz.replay(SimpleNamespace(t=t, x=X), serve=False)


def test_duck_typed_results_junctions_and_unknown_forces(robot, motion):
    t, X, force = motion
    # A junction of two phases repeats a time: the later sample is drawn.
    t2 = np.concatenate([t[:31], t[30:]])
    X2 = np.concatenate([X[:31], X[30:]])
    X2[30, 0] = 5.0  # the earlier sample at the junction, not drawn
    anim = viz.animate(robot, t2, X2, fps=30)
    assert np.allclose(anim.states, viz.animate(robot, t, X, fps=30).states)
    # A manoeuvre-like object whose .force is a method and .u an array: force from u (eq. 1.6).
    class Designed:
        def __init__(self):
            self.t, self.x, self.u, self.robot = t, X, _cart_input(t), robot

        def force(self, s):
            raise AssertionError("replay must not call methods")

    rep = viz.replay(Designed(), serve=False)
    assert rep.url is None and rep.html is None and not rep.running
    assert np.allclose(rep.animation.force, np.interp(rep.animation.times, t, force))
    # A record with unknown (NaN) forces and unknown cart accelerations: no arrow.
    record = SimpleNamespace(t=t, x=X, robot=robot, u=np.full(t.size, np.nan), force=np.full(t.size, np.nan))
    assert np.all(viz.replay(record, serve=False).animation.force == 0.0)


def test_standalone_html_has_no_external_resources(tmp_path, robot, motion):
    t, X, force = motion
    out = viz.write_html(robot, t, X, tmp_path / "sub" / "replay.html", force=force)
    text = out.read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=|<img[^>]+src=", text)
    assert "new MeshCat.Viewer" in text
    assert 0.8e6 < out.stat().st_size < 2.0e6
    assert [p.name for p in out.parent.iterdir()] == ["replay.html"]  # atomic write left no temp file


# ---------------------------------------------------------------------------------------- browser
def _chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is required in CI for the browser tests (.ci/run installs Debian's chromium)")
        pytest.skip("chromium is not installed")
    return exe


def _screenshot(exe, url, png, budget_ms, profile):
    cmd = [exe, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", f"--virtual-time-budget={budget_ms}",
           f"--screenshot={png}", url]
    subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    assert png.is_file(), f"chromium wrote no screenshot for {url}"
    from matplotlib.image import imread

    return imread(png)[..., :3]


def _drawn_pixels(img):
    """Pixels that differ from meshcat's background (a vertical gradient: each row is one colour)."""
    body = img[30:]  # below the "Open Controls" bar
    background = np.median(body, axis=1, keepdims=True)
    return np.abs(body - background).max(axis=2) > 0.1


@pytest.mark.long
def test_standalone_html_renders_and_plays_in_headless_chromium(tmp_path, robot, motion):
    exe = _chromium()
    t, X, force = motion
    page = viz.write_html(robot, t, X, tmp_path / "replay.html", force=force).as_uri()
    profile = tmp_path / "profile"
    # "#t=..." pauses at a trajectory time: deterministic screenshots of two poses.
    start = _screenshot(exe, page + "#t=0", tmp_path / "start.png", 300, profile)
    middle = _screenshot(exe, page + "#t=0.6", tmp_path / "middle.png", 300, profile)
    end = _screenshot(exe, page + f"#t={t[-1]}", tmp_path / "end.png", 300, profile)
    # Without it the page plays the animation once (1.2 s) and stays on the last frame.
    played = _screenshot(exe, page, tmp_path / "played.png", 4000, profile)
    # Control: the same viewer with nothing drawn (grid and axes hidden like in the replay).
    settings = [c for c in viz.animate(robot, t[:1], X[:1]).commands if type(c).__name__ == "SetProperty"]
    empty = viz.RobotAnimation(t[:1], X[:1], np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), 30.0, 1.0, settings)
    (tmp_path / "empty.html").write_text(empty.html(), encoding="utf-8")
    blank = _screenshot(exe, (tmp_path / "empty.html").as_uri(), tmp_path / "blank.png", 300, profile)

    def changed(a, b):
        return int((np.abs(a - b).max(axis=2) > 0.1).sum())

    assert _drawn_pixels(blank).sum() < 50
    for img in (start, middle, end, played):
        assert _drawn_pixels(img).sum() > 1500, "the 3D canvas is blank"
    assert changed(start, middle) > 300 and changed(middle, end) > 300, "the poses do not change with time"
    assert changed(played, end) < 50, "the animation did not play to its last frame"
    assert changed(played, start) > 300


def test_live_server_serves_the_replay_on_localhost(tmp_path, robot, motion, capsys):
    t, X, _ = motion
    result = SimpleNamespace(t=t, x=X, robot=robot, u=_cart_input(t))  # duck-typed saved result, force from u
    with viz.replay(result, speed=2.0, html=tmp_path / "also.html", serve=True) as rep:
        assert rep.url.startswith("http://127.0.0.1:") and rep.running
        assert rep.url in capsys.readouterr().out
        with urllib.request.urlopen(rep.url, timeout=20) as resp:
            assert resp.status == 200
            assert "MeshCat.Viewer" in resp.read().decode("utf-8")
        with urllib.request.urlopen(rep.url + "main.min.js", timeout=20) as resp:
            assert len(resp.read()) > 500_000
        assert rep.html.is_file()
        expected = [robot.cart_force(x, u) for x, u in zip(X, _cart_input(t))]
        assert np.allclose(rep.animation.force, np.interp(rep.animation.times, t, expected))
        proc = rep.server_process
        if shutil.which("chromium") or os.environ.get("CI"):
            live = _screenshot(_chromium(), rep.url, tmp_path / "live.png", 1500, tmp_path / "profile")
            assert _drawn_pixels(live).sum() > 1500  # the scene reached the browser over the websocket
    assert proc.poll() is not None, "the meshcat server subprocess is still running after close()"
    with pytest.raises(urllib.error.URLError):
        urllib.request.urlopen(rep.url, timeout=5)


def test_mesh_visuals_are_drawn_from_their_triangles(tmp_path, robot):
    from tripend_pin.urdf import example_robot_data_urdf

    description = example_robot_data_urdf("double_pendulum_description/urdf/double_pendulum.urdf").parents[1]
    stl = description / "meshes" / "link1.stl"
    text = robot.urdf.replace('<geometry><box size="0.025 0.012 0.319"/></geometry>',
                              '<geometry><mesh filename="package://meshes/link1.stl"/></geometry>', 1)
    assert text != robot.urdf
    path = tmp_path / "mesh.urdf"
    path.write_text(text)
    with_mesh = CartPendulum.from_urdf(path)
    anim = viz.animate(with_mesh, [0.0], with_mesh.upright_state()[None, :], package_dirs=[stl.parents[1]])
    meshes = [c.object.geometry for c in anim.commands
              if type(c).__name__ == "SetObject" and type(c.object.geometry).__name__ == "TriangularMeshGeometry"]
    assert len(meshes) == 1
    n_triangles = int(np.frombuffer(stl.read_bytes()[80:84], dtype="<u4")[0])  # binary STL header
    assert meshes[0].faces.shape == (n_triangles, 3)
    assert meshes[0].faces.max() < meshes[0].vertices.shape[0]


# ---------------------------------------------------------------------------------------- Jupyter
def _srcdoc(data):
    """The page inside the one ``<iframe srcdoc="...">`` of viz.show's HTML, unescaped."""
    frames = re.findall(r"<iframe\b[^>]*>", data)
    assert len(frames) == 1 and not re.search(r"\ssrc=", frames[0]), "one iframe, its page inline"
    raw = re.search(r'\ssrcdoc="([^"]*)"', data).group(1)
    assert "<" not in raw and ">" not in raw and "'" not in raw  # escaped: the attribute cannot end early
    return html.unescape(raw)


def _decoded_commands(page):
    import umsgpack

    block = re.search(r"var tripendCommands = \[\n(.*?)\n\];", page, flags=re.S).group(1)
    return [umsgpack.unpackb(base64.b64decode(item.strip().strip('"'))) for item in block.split(",\n")]


def test_inline_show_embeds_the_standalone_replay(robot, motion):
    t, X, force = motion
    shown = viz.show(SimpleNamespace(t=t, x=X, robot=robot, force=force), speed=0.5, height=320)
    assert type(shown).__name__ == "HTML" and "height: 320px" in shown.data
    page = _srcdoc(shown.data)
    # The trajectory is in the page: the cart group's animated positions are x_c at the frame times.
    anim = viz.animate(robot, t, X, force=force, speed=0.5)
    clips = {a["path"]: a["clip"] for cmd in _decoded_commands(page) if cmd["type"] == "set_animation"
             for a in cmd["animations"]}
    keys = next(tr["keys"] for tr in clips["/meshcat/tripend/joints/cart_joint"]["tracks"] if tr["name"] == ".position")
    assert np.allclose([k["value"][0] for k in keys], anim.states[:, 0], atol=1e-12)
    assert np.allclose([k["time"] for k in keys], np.arange(anim.times.size))
    assert "/meshcat/tripend/force/shaft" in clips
    # Self-contained like the standalone file: no external scripts, styles or images, and no URL
    # other than those inside meshcat's embedded viewer script.
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=|<img[^>]+src=", page)
    import meshcat

    mainjs = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
    assert mainjs in page
    assert not re.findall(r"https?://", page.replace(mainjs, ""))
    assert not re.findall(r"https?://", shown.data.replace(html.escape(mainjs, quote=True), ""))
    # An animation is shown as is: the page is exactly RobotAnimation.html(), the one write_html writes.
    assert _srcdoc(viz.show(anim).data) == anim.html()


def test_inline_show_renders_in_headless_chromium(tmp_path, robot, motion):
    exe = _chromium()
    t, X, force = motion
    shown = viz.show(SimpleNamespace(t=t, x=X, robot=robot, force=force), height=300)
    notebook_like = tmp_path / "cell.html"
    notebook_like.write_text(f"<!DOCTYPE html><html><body style='margin: 0'>{shown.data}</body></html>",
                             encoding="utf-8")
    img = _screenshot(exe, notebook_like.as_uri(), tmp_path / "cell.png", 2000, tmp_path / "profile")
    inside, below = img[:300], img[300:]
    assert _drawn_pixels(inside).sum() > 1500, "the inline replay is blank"
    assert np.abs(below - 1.0).max() < 0.05, "the iframe is not 300 px high"  # white page below it


def test_show_figure_embeds_figures_and_png_files(tmp_path, robot, motion):
    from matplotlib.figure import Figure

    from tripend_pin.figures import trajectory as ft

    t, X, force = motion
    fig = Figure(figsize=(2, 1))
    fig.subplots().plot(t, X[:, 1])
    image = viz.show_figure(fig, dpi=50)
    assert type(image).__name__ == "Image" and image.data.startswith(b"\x89PNG")
    paths = ft.plot_trajectory(t, X, tmp_path, name="fall", force=force)
    assert len(paths) == 2  # links and cart
    assert viz.show_figure(paths[0]).data == paths[0].read_bytes()
    both = viz.show_figure(paths)
    encoded = re.findall(r'<img src="data:image/png;base64,([^"]+)"', both.data)
    assert [base64.b64decode(e) for e in encoded] == [p.read_bytes() for p in paths]
    with pytest.raises(ArgumentError, match="PNG"):
        viz.show_figure(tmp_path / "missing.png")
    with pytest.raises(ArgumentError):
        viz.show_figure([])


def test_inline_display_without_ipython_says_what_to_install(monkeypatch, robot, motion):
    t, X, _ = motion
    monkeypatch.setitem(sys.modules, "IPython", None)  # import IPython now raises ImportError
    with pytest.raises(viz.MissingDependencyError, match="pip install ipython") as err:
        viz.show(SimpleNamespace(t=t, x=X, robot=robot))
    assert isinstance(err.value, ImportError) and isinstance(err.value, TripendError)
    with pytest.raises(ImportError, match="IPython"):
        viz.show_figure(Path("any.png"))
