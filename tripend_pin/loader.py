"""Build a Pinocchio model from a URDF and read its planar geometry (private).

The output, :class:`PlanarChain`, holds everything the absolute-angle layer of
:class:`tripend_pin.CartPendulum` needs: the Pinocchio model, the axis signs
``s_j`` and zero-configuration angles ``phi_i`` that map relative URDF joint
angles to the report's absolute angles, ``theta_i = phi_i + sum_{j<=i} s_j q_j``,
and the physical parameters read back from the model.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .errors import ParameterError, URDFError
from .parameters import Parameters
from .urdf import ChainTopology, normalize_urdf

_UP = np.array([0.0, 0.0, 1.0])
_TOL = 1e-9


@dataclass(frozen=True)
class PlanarChain:
    """A validated planar n-link chain on a cart (see module docstring).

    Attributes
    ----------
    model : pinocchio.Model
        The Pinocchio model (relative URDF joint coordinates).
    topology : ChainTopology
        What :func:`tripend_pin.urdf.normalize_urdf` learned about the URDF.
    signs : ndarray, shape (n,)
        +1/-1: joint axis along / against the reference axis ``e_c x z``.
    phi : ndarray, shape (n,)
        Absolute angle of each link at zero URDF joint angles [rad].
    parameters : Parameters
        Physical parameters read back from the model.
    cart_axis : ndarray, shape (3,)
        World direction of ``+x_c``.
    plane_normal : ndarray, shape (3,)
        Reference rotation axis ``e_c x z``.
    """

    model: pin.Model
    topology: ChainTopology
    signs: np.ndarray  # (n,) +1/-1: joint axis along / against the reference axis e_c x z
    phi: np.ndarray  # (n,) absolute angle of each link at zero URDF joint angles
    parameters: Parameters
    cart_axis: np.ndarray  # (3,) world direction of +x_c
    plane_normal: np.ndarray  # (3,) reference rotation axis e_c x z


def _build(xml: str, source: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(xml)
    except Exception as exc:  # Pinocchio raises plain RuntimeError / ValueError
        raise URDFError(f"{source}: Pinocchio could not build a model: {exc}") from exc


def _world_axes(model: pin.Model) -> tuple[pin.Data, list[np.ndarray], list[np.ndarray]]:
    """Joint axes (angular part for revolute, linear for prismatic) in the world at q = 0."""
    data = model.createData()
    q0 = np.zeros(model.nq)
    pin.computeJointJacobians(model, data, q0)
    pin.updateFramePlacements(model, data)
    lin, ang = [], []
    for jid in range(1, model.njoints):
        J = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        col = J[:, model.joints[jid].idx_v]
        lin.append(col[:3].copy())
        ang.append(col[3:].copy())
    return data, lin, ang


def load_chain(text: str, source: str, g: float | None = None) -> PlanarChain:
    """Validate ``text`` as a planar cart-pendulum URDF and build its Pinocchio model.

    Parameters
    ----------
    text : str
        URDF XML.
    source : str
        Name used in error messages.
    g : float, optional
        Gravity; defaults to the ``<tripend g=...>`` attribute, else 9.81.

    Returns
    -------
    PlanarChain

    Raises
    ------
    URDFError
        ``text`` is not a planar cart-pendulum URDF (see
        :func:`tripend_pin.urdf.normalize_urdf`), Pinocchio cannot build it, its
        joint axes are not parallel and perpendicular to a horizontal cart axis, a
        link has zero length or its CoM off the joint-to-joint line, or the
        parameters read back are non-physical.

    Warns
    -----
    UserWarning
        Naming the joint, for a ``revolute`` joint whose ``<limit>`` has
        ``lower >= upper`` (e.g. ``lower = upper = 0`` in example-robot-data's
        ``double_pendulum_simple.urdf``): tools that enforce limits read it as
        locked, while tripend-pin ignores the position limits of the links and
        treats the joint as free.  Likewise for such a cart joint, which gets
        the default track ``x_max`` instead.
    """
    topo = normalize_urdf(text, source)
    if topo.cart_joint is None:
        # Mount the chain on a cart moving along z x n (n: first joint axis), so that
        # positive rotation about n tilts the links towards -x_c as in the report.
        bare = _build(topo.xml, source)
        _, _, ang = _world_axes(bare)
        n = ang[0] / np.linalg.norm(ang[0])
        e = np.cross(_UP, n)
        if np.linalg.norm(e) < 1e-6:
            raise URDFError(f"{source}: joint {topo.joints[0]!r} has a vertical axis; "
                            "the pendulum must swing in a vertical plane")
        topo = normalize_urdf(text, source, cart_axis=tuple(e / np.linalg.norm(e)))
    model = _build(topo.xml, source)
    names = [model.names[j] for j in range(1, model.njoints)]
    expected = [topo.cart_joint, *topo.joints]
    if names != expected or model.nq != model.nv or model.nv != len(expected):
        raise URDFError(f"{source}: unexpected joint structure {names} (expected {expected}) after loading")
    data, lin, ang = _world_axes(model)

    e_c = lin[0] / np.linalg.norm(lin[0])
    if abs(e_c @ _UP) > 1e-6:
        raise URDFError(f"{source}: cart joint {topo.cart_joint!r} is not horizontal "
                        f"(axis {np.round(e_c, 6)} in the world)")
    ref = np.cross(e_c, _UP)
    signs = []
    for name, axis in zip(topo.joints, ang[1:]):
        axis = axis / np.linalg.norm(axis)
        if np.linalg.norm(np.cross(axis, ref)) > 1e-6:
            raise URDFError(
                f"{source}: joint {name!r} axis {np.round(axis, 6)} is not parallel to the other joints and "
                f"perpendicular to the cart axis {np.round(e_c, 6)} (expected +-{np.round(ref, 6)})"
            )
        signs.append(1.0 if axis @ ref > 0 else -1.0)

    def plane(p: np.ndarray) -> np.ndarray:
        return np.array([p @ e_c, p @ _UP])

    n = len(topo.joints)
    origins = [plane(data.oMi[j + 2].translation) for j in range(n)]
    coms = [plane(data.oMi[j + 2].act(model.inertias[j + 2].lever)) for j in range(n)]
    if topo.tip_link is not None and model.existFrame(topo.tip_link):
        tip = plane(data.oMf[model.getFrameId(topo.tip_link)].translation)
    else:
        tip = None
    l, a, m, J, phi = [], [], [], [], []
    for i, name in enumerate(topo.joints):
        if i + 1 < n:
            end = origins[i + 1]
        elif tip is not None and np.linalg.norm(tip - origins[i]) > _TOL:
            end = tip
        else:  # no tip frame: the last link ends at twice its CoM distance
            end = origins[i] + 2.0 * (coms[i] - origins[i])
        vec = end - origins[i]
        length = float(np.linalg.norm(vec))
        if length <= _TOL:
            raise URDFError(f"{source}: the link moved by joint {name!r} has zero length in the plane of motion")
        u = vec / length  # = (-sin phi, cos phi)
        r = coms[i] - origins[i]
        off = float(u[0] * r[1] - u[1] * r[0])
        if abs(off) > 1e-9 * max(1.0, length):
            raise URDFError(
                f"{source}: the centre of mass of the link moved by joint {name!r} is {off:.3g} m off the "
                "joint-to-joint line; tripend-pin models links whose CoM lies on that line"
            )
        inertia = model.inertias[i + 2]
        R = data.oMi[i + 2].rotation
        l.append(length)
        a_i = float(u @ r)
        if abs(a_i) <= 1e-12 * length or abs(a_i - length) <= 1e-12 * length:
            # a CoM at the joint or at the tip: snap the round-off of the frame products, so that
            # 0 <= a <= l holds exactly when the URDF says so (Parameters checks it)
            a_i = 0.0 if abs(a_i) <= 1e-12 * length else length
        a.append(a_i)
        m.append(float(inertia.mass))
        J.append(float(ref @ R @ inertia.inertia @ R.T @ ref))
        phi.append(float(np.arctan2(-u[0], u[1])))
    extra = topo.extra
    try:
        gval = float(extra.get("g", 9.81)) if g is None else float(g)
        lower, upper = float(model.lowerPositionLimit[0]), float(model.upperPositionLimit[0])
        params = Parameters(
            l=tuple(l), a=tuple(a), m=tuple(m), J=tuple(J), d=tuple(float(v) for v in model.damping[1:]),
            m0=float(model.inertias[1].mass), d0=float(model.damping[0]),
            c=tuple(float(v) for v in model.friction[1:]), c0=float(model.friction[0]), g=gval,
            x_max=min(-lower, upper) if upper > lower else Parameters.x_max,  # class attributes: the defaults
            v_max=float(model.velocityLimit[0]) or Parameters.v_max,
            u_max=float(extra.get("u_max", Parameters.u_max)),
            f_max=float(model.effortLimit[0]) or Parameters.f_max,
            name=model.name,
        )
    except ParameterError as exc:
        joint_names = ", ".join(f"link {i + 1} = joint {j!r}" for i, j in enumerate(topo.joints))
        raise URDFError(f"{source}: {exc} ({joint_names})") from exc
    except ValueError as exc:
        raise URDFError(f"{source}: invalid <tripend> attribute: {exc}") from exc
    model.gravity = pin.Motion(np.array([0.0, 0.0, -params.g]), np.zeros(3))
    _warn_locked(topo, source, params)
    return PlanarChain(model, topo, np.array(signs), np.array(phi), params, e_c, ref)


def _warn_locked(topo: ChainTopology, source: str, params: Parameters) -> None:
    """One ``UserWarning`` per joint whose URDF limit would lock it (see :func:`load_chain`)."""
    for name, lower, upper in topo.locked:
        if name == topo.cart_joint:
            what = f"tripend-pin uses the default track |x_c| <= {params.x_max:g} m instead"
        else:
            what = "tripend-pin ignores the position limits of revolute joints and treats it as free"
        # stacklevel 4: the caller of CartPendulum.from_urdf / from_urdf_text (via load_chain)
        warnings.warn(f"{source}: joint {name!r} has <limit lower={lower:g} upper={upper:g}>, which locks it in "
                      f"tools that enforce limits; {what}", UserWarning, stacklevel=4)
