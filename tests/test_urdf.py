"""URDF generation, parameter round trips, foreign URDFs and refused inputs."""

import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from closed_form import chain_terms
from conftest import random_state
from tripend_pin import CartPendulum, ParameterError, Parameters, URDFError, generate_urdf
from tripend_pin.model import DEFAULT_URDF
from tripend_pin.urdf import example_robot_data_urdf, normalize_urdf

PI = repr(math.pi)


def erd_urdf(name):
    return example_robot_data_urdf(name)


def test_bundled_urdf_is_the_generated_default():
    assert DEFAULT_URDF.read_text() == generate_urdf(Parameters.preset("adjusted"))
    robot = CartPendulum.from_urdf(DEFAULT_URDF)
    assert robot.parameters.allclose(Parameters.preset("adjusted"))


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_parameter_roundtrip_exact(n, rng):
    p = Parameters(l=rng.uniform(0.1, 1, n), a=rng.uniform(0.01, 0.1, n), m=rng.uniform(0.1, 2, n),
                   J=rng.uniform(1e-3, 1e-1, n), d=rng.uniform(0, 0.1, n), m0=rng.uniform(0.5, 3),
                   d0=rng.uniform(0, 1), g=9.80665, x_max=0.7, v_max=3.0, u_max=40.0, f_max=120.0)
    back = CartPendulum.from_parameters(p).parameters
    assert back.allclose(p, rtol=1e-12)


def _variant(text, old, new, count=1):
    assert text.count(old) >= count, old
    return text.replace(old, new, count)


def _variants():
    base = generate_urdf(Parameters.preset("adjusted"))
    p = Parameters.preset("adjusted")
    yield "base", base
    yield "flipped_axis", _variant(base, '<child link="link_2"/><origin xyz="0 0 0.319"/><axis xyz="0 -1 0"/>',
                                   '<child link="link_2"/><origin xyz="0 0 0.319"/><axis xyz="0 1 0"/>')
    yield "axial_offset", _variant(base, '<origin xyz="0 0 0.319"/>', '<origin xyz="0 0.07 0.319"/>')
    # link 2 frame turned upside down: its geometry is expressed along -z
    t = _variant(base, '<origin xyz="0 0 0.319"/><axis xyz="0 -1 0"/>', f'<origin xyz="0 0 0.319" rpy="0 {PI} 0"/><axis xyz="0 -1 0"/>')
    t = _variant(t, f'<origin xyz="0 0 {p.a[1]!r}"/><mass', f'<origin xyz="0 0 {-p.a[1]!r}"/><mass')
    t = _variant(t, '<parent link="link_2"/><child link="link_3"/><origin xyz="0 0 0.419"/>',
                 '<parent link="link_2"/><child link="link_3"/><origin xyz="0 0 -0.419" rpy="0 ' + PI + ' 0"/>')
    yield "rotated_frame", t
    # whole chain hangs at zero joint angles
    yield "hanging_zero", _variant(base, '<child link="link_1"/><origin xyz="0 0 0.0"/>',
                                   f'<child link="link_1"/><origin xyz="0 0 0.0" rpy="0 {PI} 0"/>')
    # cart axis reversed: x_c now measured along world -x
    yield "reversed_cart", _variant(base, '<axis xyz="1 0 0"/>', '<axis xyz="-1 0 0"/>')
    yield "continuous_as_revolute", base.replace('type="continuous">', 'type="revolute">\n    <limit lower="-100" upper="100" effort="0" velocity="0"/>')


@pytest.mark.parametrize("name,text", list(_variants()), ids=[v[0] for v in _variants()])
def test_urdf_variants_give_the_same_absolute_dynamics(name, text, tmp_path, rng):
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    robot = CartPendulum.from_urdf(path)
    ref = Parameters.preset("adjusted")
    assert robot.parameters.allclose(ref, rtol=1e-9, atol=1e-12)
    for _ in range(20):
        q, v = random_state(rng, 3)
        M, C, D, g = chain_terms(ref, q, v)
        assert np.allclose(robot.mass_matrix(q), M, rtol=1e-10, atol=1e-12)
        assert np.allclose(robot.coriolis_matrix(q, v), C, rtol=1e-10, atol=1e-12)
        assert np.allclose(robot.gravity(q), g, rtol=1e-10, atol=1e-12)
        assert np.allclose(robot.damping_matrix(), D, rtol=1e-10, atol=1e-12)
    if name == "hanging_zero":
        assert np.allclose(np.cos(robot.phi), -1.0)
    if name == "flipped_axis":
        assert list(robot.signs) == [1, -1, 1]


@pytest.mark.filterwarnings("ignore:.*which locks it:UserWarning")  # asserted in test_locking_limits_warn_*
def test_example_robot_data_double_pendulum_on_default_cart(rng):
    path = erd_urdf("double_pendulum_description/urdf/double_pendulum_simple.urdf")
    robot = CartPendulum.from_urdf(path)
    assert robot.n_links == 2
    # That file's own inertial data (axis +x, offsets along x, tip on a fixed joint):
    default_cart = Parameters.__dataclass_fields__["m0"].default
    p = Parameters(l=(0.1, 0.2), a=(0.05, 0.1), m=(0.2, 0.3), J=(0.000177083, 0.001015625), d=(0.05, 0.05),
                   m0=default_cart + 0.1, d0=Parameters.__dataclass_fields__["d0"].default)  # base_link rides on the cart
    assert robot.parameters.allclose(p, rtol=1e-12)
    for _ in range(50):
        q, v = random_state(rng, 2)
        M, C, D, g = chain_terms(p, q, v)
        assert np.allclose(robot.mass_matrix(q), M, rtol=1e-12, atol=1e-15)
        assert np.allclose(robot.gravity(q), g, rtol=1e-12, atol=1e-15)
        assert np.allclose(robot.coriolis_matrix(q, v), C, rtol=1e-12, atol=1e-15)
    # eq. 1.7 reduced to two links, entry by entry at one state
    q = np.array([0.0, 0.4, -0.3])
    M = robot.mass_matrix(q)
    k1 = 0.05 * 0.2 + 0.1 * 0.3
    assert M[0, 1] == pytest.approx(-k1 * np.cos(0.4), rel=1e-12)
    assert M[1, 2] == pytest.approx(0.1 * 0.1 * 0.3 * np.cos(0.7), rel=1e-12)
    assert M[2, 2] == pytest.approx(0.001015625 + 0.3 * 0.1**2, rel=1e-12)


# ---------------------------------------------------------------- refused URDFs
BASE = generate_urdf(Parameters.preset("adjusted"))
LINK = ('<link name="extra"><inertial><mass value="0.1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>'
        '</inertial></link>')


def _edited(edit) -> str:
    """BASE with one XML edit applied (through ElementTree)."""
    root = ET.fromstring(BASE)
    edit(root)
    return ET.tostring(root, encoding="unicode")


def _link(root, name):
    return next(el for el in root.findall("link") if el.get("name") == name)


def _joint(root, name):
    return next(el for el in root.findall("joint") if el.get("name") == name)


def _branch(root):  # a second pendulum hanging from the cart: not a serial chain
    link = ET.SubElement(root, "link", name="extra")
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "mass", value="0.1")
    ET.SubElement(inertial, "inertia", ixx="0.001", ixy="0", ixz="0", iyy="0.001", iyz="0", izz="0.001")
    j = ET.SubElement(root, "joint", name="extra_joint", type="continuous")
    ET.SubElement(j, "parent", link="cart")
    ET.SubElement(j, "child", link="extra")
    ET.SubElement(j, "axis", xyz="0 -1 0")


def _set_inertia(name, **values):
    def edit(root):
        el = _link(root, name).find("inertial/inertia")
        for k, v in values.items():
            el.set(k, v)
    return edit


def _set_mass(name, value):
    def edit(root):
        _link(root, name).find("inertial/mass").set("value", value)
    return edit


def _drop(path_in_link, name):
    def edit(root):
        link = _link(root, name)
        parent = link if "/" not in path_in_link else link.find(path_in_link.rsplit("/", 1)[0])
        parent.remove(link.find(path_in_link))
    return edit


def _joint_type(name, jtype):
    def edit(root):
        _joint(root, name).set("type", jtype)
    return edit


def _axis(name, xyz):
    def edit(root):
        _joint(root, name).find("axis").set("xyz", xyz)
    return edit


def _com_offset(root):
    _link(root, "link_2").find("inertial/origin").set("xyz", "0.05 0 0.2")


# name: (URDF text, part of the URDFError message); the one table of refused URDF files (the CLI cases
# of tests/test_bad_inputs.py take their bad file from it)
BAD_URDFS = {
    "not_xml": ("<robot><link name='a'>", "not well-formed XML"),
    "not_xml_unclosed": ("<robot name='x'><link name='a'></robot", "not well-formed XML"),
    "not_urdf": ("<sdf version='1.6'/>", "not a URDF"),
    "sdf_root": ("<sdf version='1.6'><model name='m'/></sdf>", "root element is <sdf>"),
    "branching_at_cart": (_edited(_branch), "the chain branches at link 'cart'"),
    "floating_link_joint": (_edited(_joint_type("joint_2", "floating")), "joint 'joint_2' is of type 'floating'"),
    "missing_inertia": (_edited(_drop("inertial/inertia", "link_2")), "'link_2' has a mass but no <inertia>"),
    "missing_inertial_top": (_edited(_drop("inertial", "link_3")), "'link_3' (moved by joint 'joint_3') has no inertial"),
    "negative_mass_link_1": (_edited(_set_mass("link_1", "-0.653")), "'link_1' has a negative or invalid mass"),
    "non_numeric_mass": (_edited(_set_mass("link_1", "heavy")), "'link_1' has a non-numeric mass"),
    "non_psd_inertia_large": (_edited(_set_inertia("link_2", ixy="1.0")),
                              "'link_2' has an inertia matrix that is not positive semi-definite"),
    "zero_link_inertia": (_edited(_set_inertia("link_3", ixx="0", iyy="0")), "inertia J of link 3 must be > 0"),
    "skew_axis": (_edited(_axis("joint_2", "0 -1 1")), "joint 'joint_2' axis"),
    "com_off_line_link_2": (_edited(_com_offset), "off the joint-to-joint line"),
    "branching": (BASE.replace("</robot>", LINK + '<joint name="extra_joint" type="continuous"><parent link="link_1"/>'
                               '<child link="extra"/><axis xyz="0 -1 0"/></joint></robot>'), "branches at link 'link_1'"),
    "non_parallel": (_variant(BASE, '<child link="link_2"/><origin xyz="0 0 0.319"/><axis xyz="0 -1 0"/>',
                              '<child link="link_2"/><origin xyz="0 0 0.319"/><axis xyz="1 0 0"/>'), "joint 'joint_2' axis"),
    "floating": (BASE.replace('type="prismatic"', 'type="floating"'), "joint 'cart_joint' is of type 'floating'"),
    "missing_inertial": (re.sub(r'(<link name="link_2">\s*)<inertial>.*?</inertial>', r"\1", BASE, flags=re.S),
                         "link 'link_2'"),
    "negative_mass": (BASE.replace('<mass value="0.852"/>', '<mass value="-0.852"/>'), "link 'link_2' has a negative"),
    "non_psd_inertia": (BASE.replace('ixx="0.024" ixy="0"', 'ixx="0.024" ixy="0.5"', 1), "not positive semi-definite"),
    "second_prismatic": (BASE.replace('<joint name="joint_3" type="continuous">', '<joint name="joint_3" type="prismatic">'),
                         "joint 'joint_3' is prismatic"),
    "tilted_cart": (BASE.replace('<axis xyz="1 0 0"/>', '<axis xyz="1 0 1"/>'), "cart joint 'cart_joint' is not horizontal"),
    "com_off_line": (BASE.replace('<origin xyz="0 0 0.225"/><mass', '<origin xyz="0.03 0 0.225"/><mass'), "off the joint-to-joint line"),
    "com_outside_link": (BASE.replace('<origin xyz="0 0 0.221"/><mass', '<origin xyz="0 0 0.5"/><mass'), "inside the link"),
    "unknown_link": (BASE.replace('<parent link="link_2"/>', '<parent link="link_9"/>'), "unknown parent link 'link_9'"),
    "no_revolute": ('<robot name="r"><link name="w"/><link name="c"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0"'
                    ' iyy="1" iyz="0" izz="1"/></inertial></link><joint name="j" type="prismatic"><parent link="w"/>'
                    '<child link="c"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>',
                    "no revolute joint"),
}


@pytest.mark.parametrize("case", sorted(BAD_URDFS))
def test_bad_urdf_refused_with_named_problem(case, tmp_path):
    text, message = BAD_URDFS[case]
    path = tmp_path / f"{case}.urdf"
    path.write_text(text)
    with pytest.raises(URDFError, match=re.escape(message)):
        CartPendulum.from_urdf(path)


def test_missing_file_and_vertical_axis(tmp_path):
    with pytest.raises(URDFError, match="not found"):
        CartPendulum.from_urdf(tmp_path / "nope.urdf")
    text = erd_urdf("double_pendulum_description/urdf/double_pendulum_simple.urdf").read_text()
    path = tmp_path / "vertical.urdf"
    path.write_text(text.replace('xyz="1 0 0" />', 'xyz="0 0 1" />'))
    with pytest.raises(URDFError, match="vertical axis"):
        CartPendulum.from_urdf(path)


def test_urdf_error_is_a_value_error():
    assert issubclass(URDFError, ValueError)
    with pytest.raises(ValueError):
        normalize_urdf("<robot/>")


# ---------------------------------------------------------------- refused parameters
BAD_PARAMS = {
    "negative_mass": ({"m": (-1, 1, 1)}, "mass m of link 1"),
    "zero_length": ({"l": (0.3, 0.0, 0.4)}, "length l of link 2"),
    "com_outside": ({"a": (0.221, 0.5, 0.185)}, "centre of mass of link 2"),
    "zero_inertia": ({"J": (0.009, 0.024, 0.0)}, "inertia J of link 3"),
    "negative_damping": ({"d": (0.1, -0.1, 0.0)}, "damping d of link 2"),
    "length_mismatch": ({"m": (1.0, 1.0)}, "same length"),
    "nan": ({"J": (np.nan, 0.1, 0.1)}, "must be finite"),
    "cart_mass": ({"m0": 0.0}, "cart mass m0"),
    "negative_limit": ({"x_max": -1.0}, "limit x_max"),
    "unknown_field": ({"mass": 1.0}, "unknown parameter"),
    "not_numbers": ({"l": ("a", "b", "c")}, "sequence of numbers"),
}


@pytest.mark.parametrize("case", sorted(BAD_PARAMS))
def test_bad_parameters_refused(case):
    changes, message = BAD_PARAMS[case]
    with pytest.raises(ParameterError, match=re.escape(message)):
        Parameters.preset("adjusted").replace(**changes)


def test_unknown_preset():
    with pytest.raises(ParameterError, match="unknown parameter preset"):
        Parameters.preset("nominal")


def test_scaled_and_dict_roundtrip():
    p = Parameters.preset("experimental")
    assert Parameters.from_dict(p.to_dict()) == p
    s = p.scaled(mass=1.1, length=0.9)
    assert np.allclose(s.m, np.array(p.m) * 1.1) and np.allclose(s.J, np.array(p.J) * 1.1 * 0.81)


# ---------------------------------------------------------------- limits that would lock a joint
def _erd_double_simple():
    return erd_urdf("double_pendulum_description/urdf/double_pendulum_simple.urdf")


def test_locking_limits_warn_naming_the_joint(tmp_path):
    import warnings

    path = _erd_double_simple()
    text = path.read_text()
    assert text.count('lower="0"\n      upper="0"') == 2  # both revolute joints: lower = upper = 0
    with pytest.warns(UserWarning) as record:
        robot = CartPendulum.from_urdf(path)
    messages = [str(w.message) for w in record if issubclass(w.category, UserWarning)]
    assert len(messages) == 2
    for joint, message in zip(("joint1", "joint2"), messages):
        assert f"joint {joint!r}" in message and "lower=0 upper=0" in message and "free" in message
        assert str(path) in message
    assert all(w.filename == __file__ for w in record)  # points at the caller of from_urdf
    # The joints are free all the same: the same robot as with the limits widened, which loads silently.
    wide = text.replace('lower="0"\n      upper="0"', 'lower="-1e9"\n      upper="1e9"')
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        free = CartPendulum.from_urdf_text(wide, "widened")
    assert robot.parameters.allclose(free.parameters, rtol=0, atol=0)
    q, v = np.array([0.1, 2.0, -1.5]), np.array([0.3, -0.2, 0.4])
    assert np.allclose(robot.forward_dynamics(q, v, tau=1.0), free.forward_dynamics(q, v, tau=1.0), rtol=1e-13)
    # A missing bound counts as 0 (URDF specification): lower = 0 >= upper = 0 again.
    one = _variant(wide, 'lower="-1e9"\n      upper="1e9"', "", 1)
    with pytest.warns(UserWarning, match=r"joint 'joint1' has <limit lower=0 upper=0>") as record:
        CartPendulum.from_urdf_text(one, "no bounds")
    assert len(record) == 1


def test_locked_cart_gets_the_default_track():
    base = generate_urdf(Parameters.preset("adjusted").replace(x_max=0.7))
    text = _variant(base, 'lower="-0.7" upper="0.7"', 'lower="0.0" upper="0.0"')
    with pytest.warns(UserWarning, match=r"joint 'cart_joint' has <limit lower=0 upper=0>.*default track") as record:
        robot = CartPendulum.from_urdf_text(text, "locked cart")
    assert len(record) == 1
    assert robot.parameters.x_max == Parameters.__dataclass_fields__["x_max"].default


@pytest.mark.parametrize("name,text", list(_variants()), ids=[v[0] for v in _variants()])
def test_urdfs_with_free_joints_load_without_warnings(name, text):
    import warnings

    narrow = text.replace('lower="-100" upper="100"', 'lower="-0.5" upper="0.5"')  # a range, not a lock
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        CartPendulum.from_urdf_text(narrow, name)
        assert normalize_urdf(narrow, name).locked == ()
