"""The state layout, defined in this one place.

For a robot with ``nq = n_links + 1`` generalised coordinates in the report's
convention, ``q = [x_c, theta_1, ..., theta_n]`` and ``v = dq/dt``; the state is
``x = [q; v]`` (report eq. 2.13: ``[x_c, eta, x_c', eta']``).  Angles are
absolute, measured from the upward vertical, positive counter-clockwise.
"""

from __future__ import annotations

import math

import numpy as np

_TWO_PI = 2.0 * math.pi

__all__ = ["join_state", "split_state", "state_labels", "wrap_angle", "wrap_angle_error"]


def join_state(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Return ``x = [q; v]`` (works on stacked arrays along the last axis)."""
    return np.concatenate([np.asarray(q, float), np.asarray(v, float)], axis=-1)


def split_state(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`join_state`: ``(q, v)`` (views, last axis split in half)."""
    x = np.asarray(x, float)
    nq = x.shape[-1] // 2
    return x[..., :nq], x[..., nq:]


def state_labels(n_links: int) -> list[str]:
    """Human-readable names of the state components, in state order."""
    q = ["x_c"] + [f"theta_{i + 1}" for i in range(n_links)]
    return q + [name + "_dot" for name in q]


def wrap_angle_error(dx: np.ndarray, n_links: int) -> np.ndarray:
    """Wrap the angle components of a state difference to (-pi, pi].

    ``dx`` has the state on its last axis; the cart position and all
    velocities are left unchanged.  This is the circular error used by the
    feedback laws (report section 2.2), so that a link that made one more turn
    than the reference is not "2 pi away" from it.
    """
    out = np.array(dx, dtype=float, copy=True)
    sl = slice(1, 1 + n_links)
    out[..., sl] = -(np.mod(np.pi - out[..., sl], _TWO_PI) - np.pi)
    return out


def wrap_angle(value: float) -> float:
    """One angle difference wrapped to (-pi, pi]: the scalar twin of :func:`wrap_angle_error`.

    The same floating-point operations (Python's float ``%`` is numpy's ``mod``),
    for the per-step feedback laws that work on plain floats.

    >>> wrap_angle(3 * math.pi / 2) == -math.pi / 2
    True
    """
    return -((math.pi - value) % _TWO_PI - math.pi)
