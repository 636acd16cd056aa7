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

Modules: :mod:`~tripend_pin.viz.scene` (what is drawn), :mod:`~tripend_pin.viz.animation` (the clip and
its HTML file), :mod:`~tripend_pin.viz.replay` (the live server), :mod:`~tripend_pin.viz.inline` (Jupyter),
:mod:`~tripend_pin.viz.comparison` (a recorded run beside its design).
"""

from ..errors import MissingDependencyError
from .animation import RobotAnimation, animate, write_html
from .comparison import comparison_animation, write_comparison_html
from .inline import show, show_figure
from .replay import Replay, replay

__all__ = ["RobotAnimation", "Replay", "animate", "write_html", "replay", "show", "show_figure",
           "comparison_animation", "write_comparison_html", "MissingDependencyError"]
