"""Trajectory figures: every PNG is written, has the expected size and is not blank; the
periodicity error against its closed form; bad inputs are refused by name."""

import numpy as np
import pytest
from matplotlib.image import imread
from scipy.integrate import solve_ivp

from tripend_pin import ParameterError, Parameters, ShapeError
from tripend_pin.figures import trajectory as ft


def _cart_input(t):
    return 2.0 * np.sin(3.0 * t)


@pytest.fixture(scope="module")
def run(robot):
    x0 = robot.upright_state()
    x0[1:robot.nq] = (0.2, -0.1, 0.3)
    t = np.linspace(0.0, 1.5, 76)
    sol = solve_ivp(lambda s, x: robot.dynamics(x, _cart_input(s)), (0.0, 1.5), x0, t_eval=t, rtol=1e-9, atol=1e-9)
    X = sol.y.T
    u = _cart_input(t)
    force = np.array([robot.cart_force(x, ui) for x, ui in zip(X, u)])
    return t, X, u, force


PHASES = [("swing-up", 0.0, 0.5), ("entry", 0.5, 1.0), ("orbit", 1.0, 1.5)]


def _check_png(path, size):
    img = imread(path)
    assert img.shape[:2] == size[::-1]
    gray = img[..., :3].mean(axis=2)
    assert gray.var() > 1e-3, f"{path.name} is blank"
    assert (gray < 0.5).mean() > 0.005, f"{path.name} has almost no ink"  # axes, ticks, lines
    return img


def test_trajectory_figures_are_written_and_not_blank(tmp_path, run):
    t, X, u, force = run
    links, cart = ft.plot_trajectory(t, X, tmp_path / "out", name="swing", u=u, force=force, phases=PHASES,
                                     reference=(t, X + 0.05), limits=Parameters.preset(), title="test")
    assert links.name == "swing_links.png" and cart.name == "swing_cart.png"
    _check_png(links, (880, 616))  # 8.0 x 5.6 in at 110 dpi
    _check_png(cart, (880, 946))  # 4 panels: 8.0 x (4 * 1.9 + 1.0) in
    over = ft.plot_overview(t, X, tmp_path / "overview.png", u=u[:-1], force=force, phases=PHASES)
    _check_png(over, (990, 990))  # 9.0 x (4 * 2.0 + 1.0) in
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == \
        ["overview.png", "swing_cart.png", "swing_links.png"]  # atomic writes left no temp files


def test_cart_figure_without_optional_signals_has_two_panels(tmp_path, run):
    t, X, _, _ = run
    _check_png(ft.plot_cart(t, X, tmp_path / "cart.png"), (880, 528))  # 8.0 x (2 * 1.9 + 1.0) in


def test_phase_marks_change_the_figure(tmp_path, run):
    t, X, _, _ = run
    plain = imread(ft.plot_links(t, X, tmp_path / "a.png"))
    marked = imread(ft.plot_links(t, X, tmp_path / "b.png", phases=PHASES))
    assert plain.shape == marked.shape
    assert np.abs(plain - marked).max(axis=2).mean() > 1e-3


def test_signal_period_change_matches_closed_form():
    # K(t) = periodic part + drift: the error over one period is exactly drift * T.
    T = 1.096
    t = np.linspace(0.0, 2 * T, 401)
    drift = np.array([0.0, 1.0, -2.0, 0.5])
    K = np.sin(2 * np.pi * t / T)[:, None] * np.array([1.0, 2.0, 3.0, 4.0]) + t[:, None] * drift
    s, err = ft.signal_period_change(t, K[:, None, :], T)
    assert s.shape == (201,) and err.shape == (201, 4)
    assert np.allclose(s, t[:201])
    assert np.allclose(err, drift * T, atol=1e-12)
    # Repeated boundary times (phases glued together) are accepted.
    t2 = np.concatenate([t[:200], t[199:]])
    K2 = np.concatenate([K[:200], K[199:]])
    _, err2 = ft.signal_period_change(t2, K2, T)
    assert np.allclose(err2, drift * T, atol=1e-12)


def test_gain_figures(tmp_path):
    T = 1.1
    t = np.linspace(0.0, 2 * T, 221)
    K = np.column_stack([np.cos(2 * np.pi * t / T + i) * (1 + np.exp(-2 * t)) for i in range(8)])
    _check_png(ft.plot_gains(t, K, tmp_path / "gains.png", phases=[("period 1", 0, T), ("period 2", T, 2 * T)]),
               (880, 495))
    s, err = ft.signal_period_change(t, K, T)
    _check_png(ft.plot_periodicity_error(s, err, tmp_path / "gain_error.png"), (880, 495))


def test_bad_inputs_name_the_argument(tmp_path, run):
    t, X, u, _ = run
    with pytest.raises(ShapeError, match="X must have shape"):
        ft.plot_links(t, X[:, :5], tmp_path / "x.png")
    with pytest.raises(ShapeError, match="u must have shape"):
        ft.plot_cart(t, X, tmp_path / "x.png", u=u[:10])
    with pytest.raises(ShapeError, match=r"phases\[1\]"):
        ft.plot_links(t, X, tmp_path / "x.png", phases=[("a", 0, 1), ("b", 1, 0.5)])
    with pytest.raises(ShapeError, match="non-decreasing"):
        ft.plot_links(t[::-1], X, tmp_path / "x.png")
    with pytest.raises(ShapeError, match="labels"):
        ft.plot_gains(t, X, tmp_path / "x.png", labels=["a"])
    with pytest.raises(ShapeError, match="less than one period"):
        ft.signal_period_change(t, X, 10.0)
    with pytest.raises(ParameterError, match="period"):
        ft.signal_period_change(t, X, -1.0)
    assert not list(tmp_path.iterdir())
