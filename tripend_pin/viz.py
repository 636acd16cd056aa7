"""meshcat replay of trajectories: a live server on localhost, standalone HTML files, inline in Jupyter.

The robot is drawn from the visual elements of its own URDF (``robot.urdf``,
read by Pinocchio's geometry builder), so parameter-swapped robots draw with
their own link lengths.  Bodies without visuals get a simple stand-in (a stick
for a link, a box for the cart, a rail along the track).

Scene layout under ``/meshcat/tripend``: one group node per moving Pinocchio
joint (``joints/<joint name>``) whose transform is animated, with the geometry
on child nodes that keep their fixed URDF offsets; world-fixed visuals under
``world``; the top link's tip trace under ``trace``; the cart force arrow under
``force`` (a shaft scaled along its axis and a head moved to its end).

The animation is a meshcat (three.js) animation clip: frames are sampled at
``fps`` per second of *playback* time, each frame advancing ``speed / fps`` of
trajectory time, so the browser plays the motion at ``speed`` times real time.
The same list of meshcat commands is either sent to a live server
(:func:`replay`) or packed into one HTML file that embeds meshcat's JavaScript
(:func:`write_html`); no server or network is needed to open that file.
:func:`show` puts that page inline in a Jupyter notebook and :func:`show_figure`
embeds the package's figures there (both need IPython).
"""

from __future__ import annotations

import base64
import contextlib
import html as htmllib
import io
import re
import time
import webbrowser
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ._io import atomic_write_text
from ._validate import as_array, as_count, positive
from .errors import ArgumentError, MissingDependencyError, ShapeError, URDFError
from .model import CartPendulum, check_robot
from .state import split_state

__all__ = ["RobotAnimation", "Replay", "animate", "write_html", "replay", "show", "show_figure",
           "MissingDependencyError"]

ROOT = ("meshcat", "tripend")
_UP = np.array([0.0, 0.0, 1.0])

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
#: Colour (0xRRGGBB) and line width [px] of the tip trace.
TRACE_COLOR, TRACE_WIDTH = 0x7F3FBF, 2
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


# ---------------------------------------------------------------------------------------- results
@dataclass
class RobotAnimation:
    """A robot motion as a list of meshcat commands, plus the sampled arrays.

    Attributes
    ----------
    times : ndarray, shape (F,)
        Trajectory time of each animation frame [s].
    states : ndarray, shape (F, nx)
        Interpolated states at ``times`` (report order, absolute angles).
    tip : ndarray, shape (F, 3)
        World position of the top link's tip at each frame [m].
    cart : ndarray, shape (F, 3)
        World position of the cart joint frame at each frame [m].
    force : ndarray, shape (F,)
        Cart force at each frame [N] (zeros when no force was given).
    fps : float
        Animation frames per second of playback time.
    speed : float
        Playback speed factor (1 = real time).
    commands : list
        meshcat command objects (``SetObject``, ``SetTransform``, ``SetProperty``,
        ``SetAnimation``) in the order they must be applied.
    """

    times: np.ndarray
    states: np.ndarray
    tip: np.ndarray
    cart: np.ndarray
    force: np.ndarray
    fps: float
    speed: float
    commands: list = field(repr=False)

    @property
    def duration(self) -> float:
        """Playback duration of the animation [s] (trajectory duration / speed)."""
        return float((self.times[-1] - self.times[0]) / self.speed)

    def html(self) -> str:
        """Standalone HTML text of the scene (embeds meshcat's ``main.min.js``, ~0.9 MB).

        The page plays the animation once when opened.  With ``#t=SECONDS``
        after the file name it shows, paused, the pose at that trajectory time.
        """
        return _html(self.commands, float(self.times[0]), self.speed)

    def send(self, visualizer: Any) -> None:
        """Apply the commands to a connected ``meshcat.Visualizer``.

        Parameters
        ----------
        visualizer : meshcat.Visualizer
            A client connected to a running meshcat server.
        """
        for cmd in self.commands:
            visualizer.window.send(cmd)


@dataclass
class Replay:
    """Handle of a replay: the URL of the live server and/or the written HTML file.

    The server lives until :meth:`close` (or the end of the ``with`` block, or
    the end of the Python process: meshcat kills it at exit).

    Attributes
    ----------
    animation : RobotAnimation
        What was drawn.
    url : str or None
        ``http://127.0.0.1:PORT/static/`` of the live meshcat server, None when no server was started.
    html : Path or None
        The standalone HTML file written, if any.
    visualizer : meshcat.Visualizer or None
        The client connected to the live server (send your own meshcat commands
        with it, e.g. ``rep.visualizer["extra"].set_object(...)``); None when no
        server was started, and again after :meth:`close`.
    """

    animation: RobotAnimation
    url: str | None
    html: Path | None
    visualizer: Any = field(default=None, repr=False)

    @property
    def running(self) -> bool:
        """True while the meshcat server subprocess is alive."""
        proc = self.server_process
        return proc is not None and proc.poll() is None

    @property
    def server_process(self) -> Any:
        """The meshcat server's ``subprocess.Popen`` (None without a server or after :meth:`close`)."""
        return getattr(getattr(self.visualizer, "window", None), "server_proc", None)

    def close(self) -> None:
        """Stop the meshcat server subprocess (``Visualizer.close`` is broken in meshcat 0.3.2)."""
        vis, self.visualizer = self.visualizer, None
        if vis is None:
            return
        window = vis.window
        with contextlib.suppress(Exception):
            window.zmq_socket.close(linger=0)
        proc = window.server_proc
        if proc is not None and proc.poll() is None:
            proc.kill()
        if proc is not None:
            proc.wait(timeout=10)
            for stream in (proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()

    def serve_forever(self) -> None:
        """Block until Ctrl-C (or the server dies), then stop the server."""
        try:
            while self.running:
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def __enter__(self) -> Replay:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------------- geometry
def _color(rgba: Sequence[float]) -> tuple[int, float]:
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b, float(rgba[3]) if len(rgba) > 3 else 1.0


def _material(rgba: Sequence[float]) -> Any:
    import meshcat.geometry as mg

    color, opacity = _color(rgba)
    return mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)


def _translation(offset: Sequence[float] | np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = offset
    if rotation is not None:
        T[:3, :3] = rotation
    return T


def _rot_x90() -> np.ndarray:
    T = np.eye(4)
    T[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]  # three.js cylinders lie along y; coal's along z
    return T


def _shape(geom: Any, name: str) -> list[tuple[Any, np.ndarray]]:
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
        return out + [(mg.Sphere(float(geom.radius)), _translation([0, 0, s * geom.halfLength])) for s in (-1, 1)]
    if hasattr(geom, "num_tris") and hasattr(geom, "vertices"):
        vertices = np.asarray(geom.vertices(), dtype=np.float32)
        faces = np.empty((geom.num_tris, 3), dtype=np.uint32)
        for i in range(geom.num_tris):
            tri = geom.tri_indices(i)
            faces[i] = (tri[0], tri[1], tri[2])
        return [(mg.TriangularMeshGeometry(vertices, faces), eye)]
    raise URDFError(f"cannot draw visual {name!r}: unsupported geometry type {kind}")


def _visual_model(robot: CartPendulum, package_dirs: Sequence[str | Path] | None) -> Any:
    dirs = [str(p) for p in package_dirs or ()]
    source = Path(robot.source)
    if source.is_file():
        dirs += [str(source.parent), *[str(p) for p in source.parents[1:4]]]
    try:
        return pin.buildGeomFromUrdfString(robot.model, robot.urdf, pin.GeometryType.VISUAL, package_dirs=dirs)
    except Exception as exc:  # Pinocchio raises plain RuntimeError / ValueError for missing meshes
        raise URDFError(f"cannot build the visual model of {robot.source}: {exc}") from exc


def _clean(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "_"


def _axis_rotation(d: np.ndarray) -> np.ndarray:
    """Rotation whose local y axis is the unit vector ``d``."""
    side = np.cross(d, _UP)
    if np.linalg.norm(side) < 1e-9:
        side = np.array([1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    return np.column_stack([side, d, np.cross(side, d)])


class _Kinematics:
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
        self.normal = np.cross(self.e_c, _UP)  # rotation axis of positive theta; the camera sits on its side
        n = robot.n_links
        phi, lengths = robot.phi, robot.parameters.l
        ends = [origins0[j + 3].translation for j in range(n - 1)]
        u_last = -np.sin(phi[-1]) * self.e_c + np.cos(phi[-1]) * _UP
        ends.append(origins0[n + 1].translation + lengths[-1] * u_last)
        # Link end points in their own joint frames (stand-in sticks and the tip trace).
        self.link_ends = [origins0[j + 2].actInv(ends[j]) for j in range(n)]
        self.origin0 = origins0[1].translation.copy()

    def placements(self, x: np.ndarray) -> list[np.ndarray]:
        q, _ = split_state(x)
        pin.forwardKinematics(self.model, self.data, self.robot.to_relative(q))
        return [self.data.oMi[j].homogeneous.copy() for j in range(self.model.njoints)]


# ---------------------------------------------------------------------------------------- scene
def _validate(robot: CartPendulum, t: Any, X: Any, force: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    check_robot(robot)
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 1:
        raise ShapeError(f"t must have shape (N,) with N >= 1, got shape {t.shape}")
    t = as_array("t", t, t.shape)
    if np.any(np.diff(t) < 0):
        raise ShapeError("t must be non-decreasing")
    X = as_array("X", X, (t.size, robot.nx))
    if force is not None:
        force = np.asarray(force, dtype=float)
        if force.shape == (t.size, 1):
            force = force[:, 0]
        force = as_array("force", force, (t.size,))
    keep = np.append(np.diff(t) > 0, True)  # at a repeated time (a phase junction) the later sample wins
    return t[keep], X[keep], None if force is None else force[keep]


def _frames(t: np.ndarray, fps: float, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Frame indices (playback frames, last one possibly fractional) and their trajectory times."""
    span = t[-1] - t[0]
    count = int(np.floor(span * fps / speed + 1e-9))
    k = np.arange(count + 1, dtype=float)
    if span > 0 and count * speed / fps < span - 1e-12:
        k = np.append(k, span * fps / speed)
    return k, t[0] + k * speed / fps


def animate(robot: CartPendulum, t: Sequence[float] | np.ndarray, X: Sequence[Sequence[float]] | np.ndarray, *,
            force: Sequence[float] | np.ndarray | None = None, trace: bool = True, fps: float = 30.0,
            speed: float = 1.0, force_scale: float | None = None,
            package_dirs: Sequence[str | Path] | None = None) -> RobotAnimation:
    """Build the meshcat scene and animation of a trajectory.

    Parameters
    ----------
    robot : CartPendulum
        The robot drawn (its URDF visuals).
    t : array_like, shape (N,)
        Non-decreasing times [s]; at a repeated time (a junction of phases)
        the later sample is drawn.
    X : array_like, shape (N, nx)
        States in the report's order and absolute angles; linearly interpolated
        to the animation frames.
    force : array_like, shape (N,), optional
        Cart force [N], drawn as an arrow along the track (none when omitted).
    trace : bool
        Draw the path of the top link's tip as a line.
    fps : float
        Animation frames per second of playback.
    speed : float
        Playback speed factor (2 = twice real time).
    force_scale : float, optional
        Arrow length per newton [m/N]; default: the largest force gives
        :data:`FORCE_ARROW_LENGTH` (0.4 m).
    package_dirs : sequence of path, optional
        Extra folders to resolve ``package://`` mesh file names.

    Returns
    -------
    RobotAnimation

    Raises
    ------
    ArgumentError
        ``robot`` is not a :class:`~tripend_pin.model.CartPendulum`.
    ShapeError, NonFiniteError
        ``t`` not (N,) non-decreasing, ``X`` not (N, nx), ``force`` not (N,), or NaN/inf in them.
    ParameterError
        ``fps``, ``speed`` or ``force_scale`` not > 0.
    URDFError
        The URDF's visuals cannot be built (e.g. a missing mesh file) or drawn.
    """
    import meshcat.geometry as mg
    from meshcat.animation import Animation, AnimationFrameVisualizer
    from meshcat.commands import SetAnimation, SetObject, SetProperty, SetTransform
    from meshcat.path import Path as MPath

    t, X, force = _validate(robot, t, X, force)
    fps = positive("fps", fps)
    speed = positive("speed", speed)
    kin = _Kinematics(robot)
    geom_model = _visual_model(robot, package_dirs)
    cmds: list = []

    def path(*parts: str) -> Any:
        return MPath(ROOT + tuple(_clean(p) for p in parts))

    def put(node: Any, geometry: Any, material: Any, offset: np.ndarray) -> None:
        obj = mg.Line(geometry, material) if isinstance(material, mg.LineBasicMaterial) else mg.Mesh(geometry, material)
        cmds.append(SetObject(obj, path=node))
        cmds.append(SetTransform(offset, node))

    # --- robot bodies: geometry on child nodes of the joint groups, with their fixed offsets
    njoints = robot.model.njoints
    groups = [("world",)] + [("joints", robot.model.names[j]) for j in range(1, njoints)]
    drawn = set()
    for obj in geom_model.geometryObjects:
        j = int(obj.parentJoint)
        offset = obj.placement.homogeneous
        for i, (shape, extra) in enumerate(_shape(obj.geometry, obj.name)):
            put(path(*groups[j], f"{obj.name}_{i}"), shape, _material(obj.meshColor), offset @ extra)
        drawn.add(j)
    p = robot.parameters
    if 0 not in drawn:  # rail along the track at the cart's zero position
        off = _translation(kin.origin0 - RAIL_DROP * _UP, np.column_stack([kin.e_c, np.cross(_UP, kin.e_c), _UP]))
        put(path("world", "rail_standin"), mg.Box([2 * p.x_max + RAIL_MARGIN, *RAIL_SECTION]), _material(RAIL_RGBA),
            off)
    if 1 not in drawn:
        put(path(*groups[1], "cart_standin"), mg.Box(list(CART_BOX)), _material(CART_RGBA), np.eye(4))
    for i, end in enumerate(kin.link_ends):
        if i + 2 not in drawn:
            off = _translation(end / 2, _axis_rotation(end / np.linalg.norm(end)))
            put(path(*groups[i + 2], "stick"), mg.Cylinder(float(np.linalg.norm(end)), STICK_RADIUS),
                _material(STICK_RGBA), off)

    # --- frames
    k, times = _frames(t, fps, speed)
    states = np.column_stack([np.interp(times, t, X[:, i]) for i in range(X.shape[1])])
    f = np.interp(times, t, force) if force is not None else np.zeros(times.size)
    anim = Animation(default_framerate=fps)
    tips = np.empty((times.size, 3))
    carts = np.empty((times.size, 3))
    peak = float(np.max(np.abs(f))) if force is not None else 0.0
    if force_scale is not None:
        scale = positive("force_scale", force_scale)
    else:
        scale = FORCE_ARROW_LENGTH / peak if peak > 0 else 0.0
    arrow_origin = FORCE_ARROW_OFFSET * kin.normal  # in front of the links, towards the camera
    for i, (frame, x) in enumerate(zip(k, states)):
        oMi = kin.placements(x)
        fv = AnimationFrameVisualizer(anim, MPath(()), float(frame))
        for j in range(1, njoints):
            fv[path(*groups[j]).lower()].set_transform(oMi[j])
        tips[i] = oMi[-1][:3, :3] @ kin.link_ends[-1] + oMi[-1][:3, 3]
        carts[i] = oMi[1][:3, 3]
        if force is not None:
            d = kin.e_c if f[i] >= 0 else -kin.e_c
            length = max(abs(f[i]) * scale, FORCE_ARROW_MIN)
            R = _axis_rotation(d)
            fv[path("force", "shaft").lower()].set_transform(_translation(carts[i] + arrow_origin, R))
            fv[path("force", "shaft").lower()].set_property("scale", "vector3", [1.0, length, 1.0])
            fv[path("force", "head").lower()].set_transform(_translation(carts[i] + arrow_origin + length * d, R))
    if force is not None:
        red = _material(FORCE_RGBA)  # unit shaft along y from the group origin, scaled per frame
        put(path("force", "shaft", "geometry"), mg.Cylinder(1.0, FORCE_SHAFT_RADIUS), red, _translation([0, 0.5, 0]))
        head_length, head_radius = FORCE_HEAD
        put(path("force", "head", "geometry"), mg.Cylinder(head_length, radiusTop=0.0, radiusBottom=head_radius), red,
            _translation([0, head_length / 2, 0]))
    if trace and times.size > 1:
        line = mg.PointsGeometry(tips.T.astype(np.float32))
        put(path("trace"), line, mg.LineBasicMaterial(color=TRACE_COLOR, linewidth=TRACE_WIDTH), np.eye(4))
    # Camera on the side from which +theta turns counter-clockwise, framing track and links.
    half_height = CAMERA_HEIGHT_MARGIN * float(np.sum(p.l))
    half_width = CAMERA_WIDTH_MARGIN * (p.x_max + CAMERA_TRACK_MARGIN)
    distance = max(half_height, half_width / CAMERA_ASPECT) / np.tan(np.radians(CAMERA_HALF_FOV))
    cam = distance * kin.normal + CAMERA_LIFT * _UP
    cmds.append(SetProperty("position", [float(cam[0]), float(cam[2]), float(-cam[1])],
                            MPath(("Cameras", "default", "rotated", "<object>"))))
    cmds.append(SetProperty("visible", False, MPath(("Grid",))))
    cmds.append(SetProperty("visible", False, MPath(("Axes",))))
    cmds.append(SetAnimation(anim, play=True, repetitions=1))
    return RobotAnimation(times=times, states=states, tip=tips, cart=carts, force=f, fps=fps, speed=speed,
                          commands=cmds)


# ---------------------------------------------------------------------------------------- output
_TEMPLATE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{mainjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var tripendCommands = [
{commands}
];
for (const data of tripendCommands) {{
  const bin = atob(data);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  viewer.handle_command_bytearray(bytes);
}}
// "#t=1.5": show the pose at trajectory time 1.5 s, paused.
function tripendSeek() {{
  const m = /(?:^#|&)t=([-+0-9.eE]+)/.exec(window.location.hash);
  if (!m) return;
  viewer.animator.pause();
  viewer.animator.seek((parseFloat(m[1]) - {t0!r}) / {speed!r});
}}
tripendSeek();
window.addEventListener("hashchange", tripendSeek);
</script>
</body>
</html>
"""


def _html(commands: list, t0: float, speed: float, title: str = "tripend-pin replay") -> str:
    import meshcat
    import umsgpack

    js = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
    encoded = ",\n".join('"' + base64.b64encode(umsgpack.packb(c.lower())).decode("ascii") + '"' for c in commands)
    return _TEMPLATE.format(title=title, mainjs=js.read_text(encoding="utf-8"), commands=encoded, t0=float(t0),
                            speed=float(speed))


def write_html(robot: CartPendulum, t: Sequence[float] | np.ndarray, X: Sequence[Sequence[float]] | np.ndarray,
               path: str | Path, *, force: Sequence[float] | np.ndarray | None = None, trace: bool = True,
               fps: float = 30.0, speed: float = 1.0,
               package_dirs: Sequence[str | Path] | None = None) -> Path:
    """Write a standalone HTML file that plays the trajectory (no server, no network).

    The file embeds meshcat's viewer (~0.9 MB) plus about 18 KB per second of a
    30 fps triple-pendulum animation (28 KB with the force arrow).

    Parameters
    ----------
    robot : CartPendulum
        The robot drawn (its URDF visuals).
    t : array_like, shape (N,)
        Non-decreasing times [s].
    X : array_like, shape (N, nx)
        States (absolute angles).
    path : str or Path
        The output file, written atomically.
    force : array_like, shape (N,), optional
        Cart force [N], drawn as an arrow.
    trace : bool
        Draw the path of the top link's tip.
    fps : float
        Animation frames per second of playback.
    speed : float
        Playback speed factor.
    package_dirs : sequence of path, optional
        Extra folders to resolve ``package://`` mesh file names.

    All but ``path`` are as in :func:`animate`.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ArgumentError, ShapeError, NonFiniteError, ParameterError, URDFError
        As :func:`animate`.
    """
    anim = animate(robot, t, X, force=force, trace=trace, fps=fps, speed=speed, package_dirs=package_dirs)
    out = Path(path)
    atomic_write_text(out, anim.html())
    return out


def _unpack(obj: Any, robot: CartPendulum | None) -> tuple[CartPendulum, np.ndarray, np.ndarray, np.ndarray | None]:
    for name in ("t", "x"):
        if not hasattr(obj, name):
            raise ArgumentError("replay needs an object with attributes .t and .x; "
                                f"{type(obj).__name__} has no .{name}")
    robot = robot if robot is not None else getattr(obj, "robot", None)
    if robot is None:
        raise ArgumentError(f"{type(obj).__name__} has no .robot; pass robot=...")
    check_robot(robot)
    t = np.asarray(obj.t, dtype=float)
    X = np.asarray(obj.x, dtype=float)

    def signal(name: str) -> np.ndarray | None:
        value = getattr(obj, name, None)
        if value is None or callable(value):  # e.g. Maneuver.force(t) is a method
            return None
        arr = np.asarray(value, dtype=float).reshape(-1)
        return arr if arr.shape == t.shape and np.all(np.isfinite(arr)) else None

    force = signal("force")
    u = signal("u") if force is None else None
    if u is not None and X.shape == (t.size, robot.nx) and np.all(np.isfinite(X)):
        force = np.array([robot.cart_force(x, ui) for x, ui in zip(X, u)])
    return robot, t, X, force


def _animation_of(obj: Any, robot: CartPendulum | None, *, speed: float, fps: float, trace: bool,
                  show_force: bool, package_dirs: Sequence[str | Path] | None) -> RobotAnimation:
    robot, t, X, force = _unpack(obj, robot)
    return animate(robot, t, X, force=force if show_force else None, trace=trace, fps=fps, speed=speed,
                   package_dirs=package_dirs)


def replay(obj: Any, *, robot: CartPendulum | None = None, speed: float = 1.0, html: str | Path | None = None,
           serve: bool | None = None, open_browser: bool = False, fps: float = 30.0, trace: bool = True,
           show_force: bool = True, package_dirs: Sequence[str | Path] | None = None) -> Replay:
    """Replay a saved trajectory or simulation result in meshcat.

    Parameters
    ----------
    obj : object
        Anything with ``.t`` (shape (N,)) and ``.x`` (shape (N, nx)); the robot is
        ``obj.robot`` unless ``robot`` is given.  The cart force arrow uses
        ``obj.force`` (shape (N,)) or, failing that, the force producing the cart
        acceleration ``obj.u`` (shape (N,)).
    robot : CartPendulum, optional
        Robot to draw (overrides ``obj.robot``).
    speed : float
        Playback speed factor.
    html : path, optional
        Also write a standalone HTML file there.
    serve : bool, optional
        Start a live meshcat server on localhost (default: only when ``html`` is None).
        Its URL is printed and stored in ``Replay.url``; stop it with
        ``Replay.close()`` (or use the result as a context manager).
    open_browser : bool
        Open the live URL (or the HTML file) in the default browser.
    fps : float
        Animation frames per second of playback (as in :func:`animate`).
    trace : bool
        Draw the path of the top link's tip.
    show_force : bool
        Draw the cart force arrow (``False`` hides it).
    package_dirs : sequence of path, optional
        Extra folders to resolve ``package://`` mesh file names.

    Returns
    -------
    Replay

    Raises
    ------
    ArgumentError
        ``obj`` lacks ``.t`` or ``.x``, or there is no robot (neither ``robot``
        nor ``obj.robot``), or the robot is not a CartPendulum.
    ShapeError, NonFiniteError, ParameterError, URDFError
        As :func:`animate`.
    """
    anim = _animation_of(obj, robot, speed=speed, fps=fps, trace=trace, show_force=show_force,
                         package_dirs=package_dirs)
    out = None
    if html is not None:
        out = Path(html)
        atomic_write_text(out, anim.html())
    result = Replay(animation=anim, url=None, html=out)
    if serve if serve is not None else html is None:
        import meshcat

        with contextlib.redirect_stdout(io.StringIO()):
            vis = meshcat.Visualizer()
        result.visualizer = vis
        try:
            anim.send(vis)
        except BaseException:
            result.close()
            raise
        result.url = vis.url()
        print(f"meshcat: replay served at {result.url} (Ctrl-C to stop)", flush=True)
    if open_browser:
        target = result.url or (out.resolve().as_uri() if out is not None else None)
        if target is not None:
            webbrowser.open(target, new=2)
    return result


# ---------------------------------------------------------------------------------------- Jupyter
def _ipython_display() -> Any:
    """``IPython.display``, or a :class:`MissingDependencyError` saying what to install."""
    try:
        from IPython import display
    except ImportError as exc:
        raise MissingDependencyError(
            "inline display needs IPython (it comes with Jupyter): pip install ipython, or use "
            "viz.write_html / viz.replay outside a notebook"
        ) from exc
    return display


def show(obj: Any, *, robot: CartPendulum | None = None, speed: float = 1.0, fps: float = 30.0, trace: bool = True,
         show_force: bool = True, height: int = 480, package_dirs: Sequence[str | Path] | None = None) -> Any:
    """Display the standalone replay inline in a Jupyter notebook (no server, no network).

    The page is the one :func:`write_html` writes (:meth:`RobotAnimation.html`,
    meshcat's viewer embedded), placed in an ``<iframe srcdoc=...>``, so the
    notebook keeps working offline and the replay stays in the saved notebook.

    Parameters
    ----------
    obj : object or RobotAnimation
        What :func:`replay` accepts (``.t``, ``.x``, optionally ``.robot``,
        ``.force`` or ``.u``), or an animation from :func:`animate`.
    robot : CartPendulum, optional
        Robot to draw (overrides ``obj.robot``).
    speed : float
        Playback speed factor.
    fps : float
        Animation frames per second of playback.
    trace : bool
        Draw the path of the top link's tip.
    show_force : bool
        Draw the cart force arrow.
    height : int
        Height of the inline view [px]; it takes the cell's full width.
    package_dirs : sequence of path, optional
        Extra folders to resolve ``package://`` mesh file names.

    ``robot``, ``speed``, ``fps``, ``trace``, ``show_force`` and ``package_dirs``
    are as in :func:`replay` and ignored for a ``RobotAnimation``.

    Returns
    -------
    IPython.display.HTML
        Shows itself as the last expression of a cell (or pass it to
        ``IPython.display.display``); its ``.data`` is the ``<iframe>`` HTML.

    Raises
    ------
    MissingDependencyError
        If IPython is not installed.
    ParameterError
        ``height`` is not an integer >= 1.
    ArgumentError, ShapeError, NonFiniteError, URDFError
        As :func:`replay`.
    """
    display = _ipython_display()
    pixels = as_count("height", height, 1)
    if isinstance(obj, RobotAnimation):
        anim = obj
    else:
        anim = _animation_of(obj, robot, speed=speed, fps=fps, trace=trace, show_force=show_force,
                             package_dirs=package_dirs)
    page = htmllib.escape(anim.html(), quote=True)
    # sandbox: the page's scripts run in an opaque origin, without access to the notebook's page
    return display.HTML(f'<div class="tripend-replay"><iframe sandbox="allow-scripts" srcdoc="{page}" '
                        f'title="tripend-pin replay" style="width: 100%; height: {pixels}px; border: 0;">'
                        '</iframe></div>')


def show_figure(figure: Any, *, dpi: int = 110) -> Any:
    """Display figures inline in a Jupyter notebook.

    The package's figure functions (:mod:`tripend_pin.figures.trajectory`,
    :mod:`tripend_pin.figures.ceic`) write PNG files and return their paths;
    they draw on a bare :class:`matplotlib.figure.Figure`, which Jupyter shows
    only as text.  This embeds the images in the notebook.

    Parameters
    ----------
    figure : matplotlib Figure, path, or sequence of them
        A figure (rendered to PNG at ``dpi``) or the path of a PNG file, or
        several (e.g. the list :func:`tripend_pin.figures.trajectory.plot_trajectory` returns).
    dpi : int
        Resolution of rendered figures [dots per inch].

    Returns
    -------
    IPython.display.Image or IPython.display.HTML
        The image of one figure; for several, one HTML block with each image embedded.

    Raises
    ------
    MissingDependencyError
        If IPython is not installed.
    ArgumentError
        For something that is neither a figure nor the path of a file.
    """
    display = _ipython_display()
    items = list(figure) if isinstance(figure, (list, tuple)) else [figure]
    if not items:
        raise ArgumentError("show_figure needs at least one figure or PNG path")
    dots = as_count("dpi", dpi, 1)
    images = []
    for item in items:
        if hasattr(item, "savefig"):
            buf = io.BytesIO()
            item.savefig(buf, format="png", dpi=dots)
            images.append(buf.getvalue())
        elif isinstance(item, (str, Path)) and Path(item).is_file():
            images.append(Path(item).read_bytes())
        else:
            raise ArgumentError(f"show_figure needs matplotlib figures or paths of PNG files, got {item!r}")
    if len(images) == 1:
        return display.Image(data=images[0], format="png")
    tags = "".join(f'<img src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}" '
                   'style="display: block; max-width: 100%;"/>' for png in images)
    return display.HTML(f"<div>{tags}</div>")
