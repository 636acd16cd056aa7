"""Replay on a live meshcat server on localhost: :func:`replay` and the :class:`Replay` handle it returns."""

from __future__ import annotations

import contextlib
import io
import time
import webbrowser
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._io import atomic_write_text
from ..model import CartPendulum
from .animation import RobotAnimation, animation_of

__all__ = ["Replay", "replay"]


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
    anim = animation_of(obj, robot, speed=speed, fps=fps, trace=trace, show_force=show_force,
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
