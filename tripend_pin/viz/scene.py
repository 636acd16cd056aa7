"""The replay scene: the robot drawn from its URDF visuals, stand-ins for bodies without visuals, sizes and colours.

One group node per moving Pinocchio joint under ``/meshcat/tripend/joints``, world-fixed visuals under
``world``; :class:`Kinematics` gives the placements of those nodes along a trajectory.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import URDFError
from ..model import CartPendulum
from ..state import split_state

__all__: list[str] = []  # helpers of the viz package: animation.py draws with them


ROOT = ("meshcat", "tripend")
UP = np.array([0.0, 0.0, 1.0])

# Scene constants (metres unless stated; colours RGBA in [0, 1]), named like Pinocchio's
# meshcat_visualizer names FORCE_SCALE and CAMERA_PRESETS.
#: Drop of the stand-in rail below the cart joint's zero position (the generated URDF's rail sits there too).
RAIL_DROP = 0.06
#: Stand-in rail length beyond the track: ``2 x_max + RAIL_MARGIN`` (as the generated URDF's rail).
RAIL_MARGIN = 0.3
#: Stand-in rail cross-section: width across the plane of motion, height.
RAIL_SECTION = (0.04, 0.02)
#: Colour of the stand-in rail.
RAIL_RGBA = (0.6, 0.6, 0.6, 1.0)
#: Stand-in cart box: length along the track, width across the plane, height (the generated URDF's cart).
CART_BOX = (0.16, 0.08, 0.06)
#: Colour of the stand-in cart.
CART_RGBA = (0.2, 0.2, 0.2, 1.0)
#: Radius of the stand-in stick drawn for a link without visuals.
STICK_RADIUS = 0.012
#: Colour of the stand-in sticks.
STICK_RGBA = (0.53, 0.53, 0.53, 1.0)
#: Length of the force arrow for the largest force of the trajectory, when no ``force_scale`` is given.
FORCE_ARROW_LENGTH = 0.4
#: Distance of the force arrow in front of the cart, towards the camera (along the plane normal).
FORCE_ARROW_OFFSET = 0.16
#: Shortest drawn force shaft (a zero scale would make three.js's matrices singular).
FORCE_ARROW_MIN = 1e-4
#: Radius of the force arrow's shaft.
FORCE_SHAFT_RADIUS = 0.008
#: Force arrow head: cone length and base radius.
FORCE_HEAD = (0.05, 0.02)
#: Colour of the force arrow.
FORCE_RGBA = (0.84, 0.15, 0.16, 1.0)
#: Half of the vertical field of view of meshcat's default camera (75 degrees) [deg].
CAMERA_HALF_FOV = 37.5
#: Width / height of the window the camera frames (meshcat's default pane is about 4:3).
CAMERA_ASPECT = 1.33
#: Framed half height as a multiple of the chain length ``sum(l)``.
CAMERA_HEIGHT_MARGIN = 1.15
#: Framed half width as a multiple of ``x_max + CAMERA_TRACK_MARGIN``.
CAMERA_WIDTH_MARGIN = 1.1
#: Half width added to ``x_max`` so that the cart at the track end stays in view.
CAMERA_TRACK_MARGIN = 0.15
#: Height of the camera above the cart joint's plane.
CAMERA_LIFT = 0.1


# ---------------------------------------------------------------------------------------- geometry
def _color(rgba: Sequence[float]) -> tuple[int, float]:
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b, float(rgba[3]) if len(rgba) > 3 else 1.0


def material(rgba: Sequence[float]) -> Any:
    """A meshcat Phong material of colour ``rgba`` (components in [0, 1])."""
    import meshcat.geometry as mg

    color, opacity = _color(rgba)
    return mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)


def translation(offset: Sequence[float] | np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
    """A 4x4 homogeneous transform: ``offset`` and an optional 3x3 ``rotation``."""
    T = np.eye(4)
    T[:3, 3] = offset
    if rotation is not None:
        T[:3, :3] = rotation
    return T


def _rot_x90() -> np.ndarray:
    T = np.eye(4)
    T[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]  # three.js cylinders lie along y; coal's along z
    return T


def geometry_shapes(geom: Any, name: str) -> list[tuple[Any, np.ndarray]]:
    """meshcat geometries (with an extra local transform) for one coal shape."""
    import meshcat.geometry as mg

    kind = type(geom).__name__
    eye = np.eye(4)
    if kind == "Box":
        return [(mg.Box(list(2.0 * np.asarray(geom.halfSide, float))), eye)]
    if kind == "Sphere":
        return [(mg.Sphere(float(geom.radius)), eye)]
    if kind == "Ellipsoid":
        return [(mg.Ellipsoid(list(np.asarray(geom.radii, float))), eye)]
    if kind == "Cylinder":
        return [(mg.Cylinder(2.0 * geom.halfLength, float(geom.radius)), _rot_x90())]
    if kind == "Cone":
        return [(mg.Cylinder(2.0 * geom.halfLength, radiusTop=0.0, radiusBottom=float(geom.radius)), _rot_x90())]
    if kind == "Capsule":
        out = [(mg.Cylinder(2.0 * geom.halfLength, float(geom.radius)), _rot_x90())]
        return out + [(mg.Sphere(float(geom.radius)), translation([0, 0, s * geom.halfLength])) for s in (-1, 1)]
    if hasattr(geom, "num_tris") and hasattr(geom, "vertices"):
        vertices = np.asarray(geom.vertices(), dtype=np.float32)
        faces = np.empty((geom.num_tris, 3), dtype=np.uint32)
        for i in range(geom.num_tris):
            tri = geom.tri_indices(i)
            faces[i] = (tri[0], tri[1], tri[2])
        return [(mg.TriangularMeshGeometry(vertices, faces), eye)]
    raise URDFError(f"cannot draw visual {name!r}: unsupported geometry type {kind}")


def visual_model(robot: CartPendulum, package_dirs: Sequence[str | Path] | None) -> Any:
    """The Pinocchio visual geometry model of ``robot``'s URDF (meshes looked up in ``package_dirs``)."""
    dirs = [str(p) for p in package_dirs or ()]
    source = Path(robot.source)
    if source.is_file():
        dirs += [str(source.parent), *[str(p) for p in source.parents[1:4]]]
    try:
        return pin.buildGeomFromUrdfString(robot.model, robot.urdf, pin.GeometryType.VISUAL, package_dirs=dirs)
    except Exception as exc:  # Pinocchio raises plain RuntimeError / ValueError for missing meshes
        raise URDFError(f"cannot build the visual model of {robot.source}: {exc}") from exc


def clean(name: str) -> str:
    """``name`` as a meshcat path element (characters other than letters, digits, ``_.-`` replaced)."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "_"


def axis_rotation(d: np.ndarray) -> np.ndarray:
    """Rotation whose local y axis is the unit vector ``d``."""
    side = np.cross(d, UP)
    if np.linalg.norm(side) < 1e-9:
        side = np.array([1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    return np.column_stack([side, d, np.cross(side, d)])


class Kinematics:
    """Joint placements of a robot for absolute-angle states."""

    def __init__(self, robot: CartPendulum) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        zero = np.zeros(self.model.nq)
        pin.forwardKinematics(self.model, self.data, zero)
        origins0 = [self.data.oMi[j].copy() for j in range(self.model.njoints)]
        unit = zero.copy()
        unit[0] = 1.0
        pin.forwardKinematics(self.model, self.data, unit)
        e_c = self.data.oMi[1].translation - origins0[1].translation
        self.e_c = e_c / np.linalg.norm(e_c)
        self.normal = np.cross(self.e_c, UP)  # rotation axis of positive theta; the camera sits on its side
        n = robot.n_links
        phi, lengths = robot.phi, robot.parameters.l
        ends = [origins0[j + 3].translation for j in range(n - 1)]
        u_last = -np.sin(phi[-1]) * self.e_c + np.cos(phi[-1]) * UP
        ends.append(origins0[n + 1].translation + lengths[-1] * u_last)
        # Link end points in their own joint frames (stand-in sticks and the tip trace).
        self.link_ends = [origins0[j + 2].actInv(ends[j]) for j in range(n)]
        self.origin0 = origins0[1].translation.copy()

    def placements(self, x: np.ndarray) -> list[np.ndarray]:
        """4x4 placements of the moving joints at the state ``x`` (absolute angles)."""
        q, _ = split_state(x)
        pin.forwardKinematics(self.model, self.data, self.robot.to_relative(q))
        return [self.data.oMi[j].homogeneous.copy() for j in range(self.model.njoints)]
