"""The replay animation: a meshcat (three.js) animation clip of a trajectory, and its standalone HTML file.

Frames are sampled at ``fps`` per second of playback time, each advancing ``speed / fps`` of trajectory
time; the same commands go to a live server (:mod:`~tripend_pin.viz.replay`) or into one HTML file that
embeds meshcat's JavaScript (:func:`write_html`).
"""

from __future__ import annotations

import base64
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write_text
from .._validate import as_array, positive
from ..errors import ArgumentError, ShapeError
from ..model import CartPendulum, check_robot
from .scene import (
    CAMERA_ASPECT,
    CAMERA_HALF_FOV,
    CAMERA_HEIGHT_MARGIN,
    CAMERA_LIFT,
    CAMERA_TRACK_MARGIN,
    CAMERA_WIDTH_MARGIN,
    CART_BOX,
    CART_RGBA,
    FORCE_ARROW_LENGTH,
    FORCE_ARROW_MIN,
    FORCE_ARROW_OFFSET,
    FORCE_HEAD,
    FORCE_RGBA,
    FORCE_SHAFT_RADIUS,
    RAIL_DROP,
    RAIL_MARGIN,
    RAIL_RGBA,
    RAIL_SECTION,
    ROOT,
    STICK_RADIUS,
    STICK_RGBA,
    UP,
    Kinematics,
    axis_rotation,
    clean,
    geometry_shapes,
    material,
    translation,
    visual_model,
)

__all__ = ["RobotAnimation", "animate", "write_html", "GHOST_OPACITY"]


#: Colour (0xRRGGBB) and line width [px] of the tip trace.
TRACE_COLOR, TRACE_WIDTH = 0x7F3FBF, 2
#: Opacity of the second, translucent robot drawn with ``ghost=`` (e.g. the design beside a recorded run).
GHOST_OPACITY = 0.3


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


# ---------------------------------------------------------------------------------------- scene
def _validate(robot: CartPendulum, t: Any, X: Any, force: Any,
              ghost: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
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
    G = None if ghost is None else as_array("ghost", ghost, X.shape)
    keep = np.append(np.diff(t) > 0, True)  # at a repeated time (a phase junction) the later sample wins
    return t[keep], X[keep], None if force is None else force[keep], None if G is None else G[keep]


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
            package_dirs: Sequence[str | Path] | None = None, ghost: Any = None) -> RobotAnimation:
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
    ghost : array_like, shape (N, nx), optional
        A second motion at the same times ``t``, drawn as a translucent copy of the
        robot's moving bodies (opacity :data:`GHOST_OPACITY`) on the same track: e.g.
        the design beside a recorded run.

    Returns
    -------
    RobotAnimation

    Raises
    ------
    ArgumentError
        ``robot`` is not a :class:`~tripend_pin.model.CartPendulum`.
    ShapeError, NonFiniteError
        ``t`` not (N,) non-decreasing, ``X`` or ``ghost`` not (N, nx), ``force`` not (N,), or NaN/inf
        in them.
    ParameterError
        ``fps``, ``speed`` or ``force_scale`` not > 0.
    URDFError
        The URDF's visuals cannot be built (e.g. a missing mesh file) or drawn.
    """
    import meshcat.geometry as mg
    from meshcat.animation import Animation, AnimationFrameVisualizer
    from meshcat.commands import SetAnimation, SetObject, SetProperty, SetTransform
    from meshcat.path import Path as MPath

    t, X, force, G = _validate(robot, t, X, force, ghost)
    fps = positive("fps", fps)
    speed = positive("speed", speed)
    kin = Kinematics(robot)
    geom_model = visual_model(robot, package_dirs)
    cmds: list = []

    def path(*parts: str) -> Any:
        return MPath(ROOT + tuple(clean(p) for p in parts))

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
        for i, (shape, extra) in enumerate(geometry_shapes(obj.geometry, obj.name)):
            put(path(*groups[j], f"{obj.name}_{i}"), shape, material(obj.meshColor), offset @ extra)
        drawn.add(j)
    p = robot.parameters
    if 0 not in drawn:  # rail along the track at the cart's zero position
        off = translation(kin.origin0 - RAIL_DROP * UP, np.column_stack([kin.e_c, np.cross(UP, kin.e_c), UP]))
        put(path("world", "rail_standin"), mg.Box([2 * p.x_max + RAIL_MARGIN, *RAIL_SECTION]), material(RAIL_RGBA),
            off)
    if 1 not in drawn:
        put(path(*groups[1], "cart_standin"), mg.Box(list(CART_BOX)), material(CART_RGBA), np.eye(4))
    for i, end in enumerate(kin.link_ends):
        if i + 2 not in drawn:
            off = translation(end / 2, axis_rotation(end / np.linalg.norm(end)))
            put(path(*groups[i + 2], "stick"), mg.Cylinder(float(np.linalg.norm(end)), STICK_RADIUS),
                material(STICK_RGBA), off)
    if G is not None:  # the moving bodies again, translucent, under "ghost"
        def ghostly(rgba: Sequence[float]) -> Any:
            return material((*tuple(rgba)[:3], GHOST_OPACITY))

        for obj in geom_model.geometryObjects:
            j = int(obj.parentJoint)
            if j > 0:
                for i, (shape, extra) in enumerate(geometry_shapes(obj.geometry, obj.name)):
                    put(path("ghost", *groups[j], f"{obj.name}_{i}"), shape, ghostly(obj.meshColor),
                        obj.placement.homogeneous @ extra)
        if 1 not in drawn:
            put(path("ghost", *groups[1], "cart_standin"), mg.Box(list(CART_BOX)), ghostly(CART_RGBA), np.eye(4))
        for i, end in enumerate(kin.link_ends):
            if i + 2 not in drawn:
                off = translation(end / 2, axis_rotation(end / np.linalg.norm(end)))
                put(path("ghost", *groups[i + 2], "stick"), mg.Cylinder(float(np.linalg.norm(end)), STICK_RADIUS),
                    ghostly(STICK_RGBA), off)

    # --- frames
    k, times = _frames(t, fps, speed)
    states = np.column_stack([np.interp(times, t, X[:, i]) for i in range(X.shape[1])])
    ghosts = None if G is None else np.column_stack([np.interp(times, t, G[:, i]) for i in range(G.shape[1])])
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
        if ghosts is not None:
            oMg = kin.placements(ghosts[i])
            for j in range(1, njoints):
                fv[path("ghost", *groups[j]).lower()].set_transform(oMg[j])
        tips[i] = oMi[-1][:3, :3] @ kin.link_ends[-1] + oMi[-1][:3, 3]
        carts[i] = oMi[1][:3, 3]
        if force is not None:
            d = kin.e_c if f[i] >= 0 else -kin.e_c
            length = max(abs(f[i]) * scale, FORCE_ARROW_MIN)
            R = axis_rotation(d)
            fv[path("force", "shaft").lower()].set_transform(translation(carts[i] + arrow_origin, R))
            fv[path("force", "shaft").lower()].set_property("scale", "vector3", [1.0, length, 1.0])
            fv[path("force", "head").lower()].set_transform(translation(carts[i] + arrow_origin + length * d, R))
    if force is not None:
        red = material(FORCE_RGBA)  # unit shaft along y from the group origin, scaled per frame
        put(path("force", "shaft", "geometry"), mg.Cylinder(1.0, FORCE_SHAFT_RADIUS), red, translation([0, 0.5, 0]))
        head_length, head_radius = FORCE_HEAD
        put(path("force", "head", "geometry"), mg.Cylinder(head_length, radiusTop=0.0, radiusBottom=head_radius), red,
            translation([0, head_length / 2, 0]))
    if trace and times.size > 1:
        line = mg.PointsGeometry(tips.T.astype(np.float32))
        put(path("trace"), line, mg.LineBasicMaterial(color=TRACE_COLOR, linewidth=TRACE_WIDTH), np.eye(4))
    # Camera on the side from which +theta turns counter-clockwise, framing track and links.
    half_height = CAMERA_HEIGHT_MARGIN * float(np.sum(p.l))
    half_width = CAMERA_WIDTH_MARGIN * (p.x_max + CAMERA_TRACK_MARGIN)
    distance = max(half_height, half_width / CAMERA_ASPECT) / np.tan(np.radians(CAMERA_HALF_FOV))
    cam = distance * kin.normal + CAMERA_LIFT * UP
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


def animation_of(obj: Any, robot: CartPendulum | None, *, speed: float, fps: float, trace: bool,
                  show_force: bool, package_dirs: Sequence[str | Path] | None) -> RobotAnimation:
    """The animation of a manoeuvre, sequence or simulation record (what :func:`replay` and :func:`show` play)."""
    robot, t, X, force = _unpack(obj, robot)
    return animate(robot, t, X, force=force if show_force else None, trace=trace, fps=fps, speed=speed,
                   package_dirs=package_dirs)
