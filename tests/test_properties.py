"""Property-based tests (hypothesis): coordinate maps, parameter <-> URDF, trajectory files."""

from __future__ import annotations

import functools
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

from tripend_pin import CartPendulum, Parameters, TrajectoryFileError, generate_urdf, trajio

SETTINGS = settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
KINDS = ("position", "velocity", "acceleration", "force")

finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


@st.composite
def parameters(draw, n=None):
    n = draw(st.integers(1, 4)) if n is None else n
    pos = functools.partial(st.floats, allow_nan=False, allow_infinity=False)
    l = [draw(pos(0.05, 1.0)) for _ in range(n)]
    a = [li * draw(pos(0.0, 1.0)) for li in l]
    return Parameters(l=l, a=a, m=[draw(pos(0.01, 5.0)) for _ in range(n)], J=[draw(pos(1e-4, 0.5)) for _ in range(n)],
                      d=[draw(pos(0.0, 0.1)) for _ in range(n)], m0=draw(pos(0.1, 10.0)), d0=draw(pos(0.0, 2.0)),
                      g=draw(pos(0.0, 20.0)), x_max=draw(pos(0.1, 5.0)), v_max=draw(pos(0.1, 10.0)),
                      u_max=draw(pos(1.0, 200.0)), f_max=draw(pos(1.0, 1000.0)))


def _relabelled_urdf(params: Parameters, signs, offsets) -> str:
    """The same robot with joint axes flipped (sign -1) and joint frames turned by ``offsets`` about the axis.

    Neither changes the physics: only the URDF joint coordinates differ.
    """
    root = ET.fromstring(generate_urdf(params))
    for k, (s, beta) in enumerate(zip(signs, offsets), start=1):
        joint = next(j for j in root.findall("joint") if j.get("name") == f"joint_{k}")
        joint.find("axis").set("xyz", "0 -1 0" if s > 0 else "0 1 0")
        joint.find("origin").set("rpy", f"0 {beta!r} 0")
    return ET.tostring(root, encoding="unicode")


@st.composite
def relabelled_robots(draw):
    p = draw(parameters())
    n = p.n_links
    signs = draw(st.lists(st.sampled_from((-1.0, 1.0)), min_size=n, max_size=n))
    offsets = draw(st.lists(st.floats(-3.0, 3.0, allow_nan=False), min_size=n, max_size=n))
    return p, signs, offsets, CartPendulum.from_urdf_text(_relabelled_urdf(p, signs, offsets), "relabelled")


@SETTINGS
@given(relabelled_robots(), st.data())
def test_coordinate_maps_round_trip_and_keep_power(case, data):
    p, signs, offsets, robot = case
    nq = robot.nq
    np.testing.assert_array_equal(robot.signs, signs)
    vec = st.lists(finite, min_size=nq, max_size=nq).map(np.array)
    for kind in KINDS:
        v = data.draw(vec)
        np.testing.assert_allclose(robot.to_absolute(robot.to_relative(v, kind), kind), v, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(robot.to_relative(robot.to_absolute(v, kind), kind), v, rtol=1e-12, atol=1e-12)
    tau, v = data.draw(vec), data.draw(vec)
    power = tau @ v
    assert abs(robot.to_relative(tau, "force") @ robot.to_relative(v, "velocity") - power) <= 1e-10 * (1 + abs(power))
    # theta_i = phi_i + sum_{j <= i} s_j q_j; a frame turned by beta about +y tilts its link by -beta
    # (theta is measured about -y), and the turns of the parent frames add up
    q_rel = data.draw(vec)
    theta = robot.to_absolute(q_rel, "position")[1:]
    expected = -np.cumsum(offsets) + np.cumsum(np.asarray(signs) * q_rel[1:])
    np.testing.assert_allclose(np.angle(np.exp(1j * (theta - expected))), 0.0, atol=1e-9)


@SETTINGS
@given(relabelled_robots(), st.data())
def test_relabelled_urdf_has_the_same_physics(case, data):
    """Axis signs and frame offsets are bookkeeping: M, h and the parameters in absolute angles do not change."""
    p, _, _, robot = case
    reference = CartPendulum.from_parameters(p)
    assert robot.parameters.allclose(reference.parameters, rtol=1e-9, atol=1e-12)
    nq = robot.nq
    q = np.array(data.draw(st.lists(st.floats(-4.0, 4.0, allow_nan=False), min_size=nq, max_size=nq)))
    v = np.array(data.draw(st.lists(st.floats(-3.0, 3.0, allow_nan=False), min_size=nq, max_size=nq)))
    np.testing.assert_allclose(robot.mass_matrix(q), reference.mass_matrix(q), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(robot.nonlinear_effects(q, v), reference.nonlinear_effects(q, v), rtol=1e-9, atol=1e-10)


@SETTINGS
@given(parameters())
def test_parameters_urdf_parameters_round_trip(p):
    back = CartPendulum.from_parameters(p).parameters
    for key in ("l", "a", "m", "J", "d", "m0", "d0", "g", "x_max", "v_max", "u_max", "f_max"):
        np.testing.assert_allclose(getattr(back, key), getattr(p, key), rtol=1e-12, atol=1e-14, err_msg=key)
    # and through the text: a second generation from the read-back parameters describes the same robot
    again = CartPendulum.from_urdf_text(generate_urdf(back)).parameters
    assert again.allclose(p, rtol=1e-12, atol=1e-14)
    assert Parameters.from_dict(p.to_dict()) == p


_ROBOTS = {n: CartPendulum.from_parameters(Parameters(l=[0.3] * n, a=[0.15] * n, m=[0.5] * n, J=[0.01] * n,
                                                      d=[0.01] * n)) for n in (1, 2, 3)}
json_value = st.recursive(st.none() | st.booleans() | st.integers(-10**9, 10**9) | finite | st.text(max_size=8),
                          lambda inner: st.lists(inner, max_size=3), max_leaves=6)


@st.composite
def records(draw):
    robot = _ROBOTS[draw(st.sampled_from(sorted(_ROBOTS)))]
    N = draw(st.integers(2, 40))
    t = np.cumsum(draw(st.lists(st.floats(1e-3, 1.0), min_size=N, max_size=N)))
    x = np.array(draw(st.lists(finite, min_size=N * robot.nx, max_size=N * robot.nx))).reshape(N, robot.nx)
    with_nan = st.floats(-10.0, 10.0, allow_infinity=False)  # NaN marks unknown u / force samples
    u = np.array(draw(st.lists(with_nan, min_size=N, max_size=N)))
    force = np.array(draw(st.lists(with_nan, min_size=N, max_size=N)))
    info = draw(st.dictionaries(st.text(min_size=1, max_size=6), json_value, max_size=4))
    return trajio.SimulationRecord(robot, t, x, u, force, info)


@SETTINGS
@given(records())
def test_trajectory_file_round_trip(rec):
    with tempfile.TemporaryDirectory() as tmp:
        back = trajio.load(trajio.save(rec, Path(tmp) / "rec.npz"))
    assert back.robot.urdf_hash == rec.robot.urdf_hash
    for key in ("t", "x", "u", "force"):
        np.testing.assert_array_equal(getattr(back, key), getattr(rec, key))  # bit-exact, NaN where NaN
    assert back.info == rec.info


@SETTINGS
@given(records(), st.data())
def test_any_corrupted_byte_is_refused_or_harmless(rec, data):
    """Flipping any byte of a trajectory file gives TrajectoryFileError, or (zip bookkeeping only) the same content."""
    with tempfile.TemporaryDirectory() as tmp:
        path = trajio.save(rec, Path(tmp) / "rec.npz")
        raw = bytearray(path.read_bytes())
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] ^= data.draw(st.integers(1, 255))
        path.write_bytes(bytes(raw))
        try:
            back = trajio.load(path)
        except TrajectoryFileError:
            return
    for key in ("t", "x", "u", "force"):
        np.testing.assert_array_equal(getattr(back, key), getattr(rec, key))
    assert back.info == rec.info
