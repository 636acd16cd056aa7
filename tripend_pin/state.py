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
    """Return ``x = [q; v]`` (works on stacked arrays along the last axis).

    Parameters
    ----------
    q : array_like, shape (..., nq)
        Generalised coordinates ``[x_c [m], theta_1..theta_n [rad]]``.
    v : array_like, shape (..., nq)
        Generalised velocities ``dq/dt`` [m/s, rad/s].

    Returns
    -------
    x : ndarray, shape (..., 2 * nq)
        The state, ``q`` and ``v`` concatenated along the last axis (float copy).
    """
    return np.concatenate([np.asarray(q, float), np.asarray(v, float)], axis=-1)


def split_state(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`join_state`: ``(q, v)`` (views, last axis split in half).

    Parameters
    ----------
    x : array_like, shape (..., 2 * nq)
        State ``[q; v]`` on the last axis.

    Returns
    -------
    q, v : ndarray, shape (..., nq)
        Coordinates and velocities (views of ``x`` as a float array).
    """
    x = np.asarray(x, float)
    nq = x.shape[-1] // 2
    return x[..., :nq], x[..., nq:]


def state_labels(n_links: int) -> list[str]:
    """Human-readable names of the state components, in state order.

    Parameters
    ----------
    n_links : int
        Number of pendulum links.

    Returns
    -------
    list of str
        ``["x_c", "theta_1", ..., "theta_n", "x_c_dot", "theta_1_dot", ...]``,
        of length ``2 * (n_links + 1)``.
    """
    q = ["x_c"] + [f"theta_{i + 1}" for i in range(n_links)]
    return q + [name + "_dot" for name in q]


def wrap_angle_error(dx: np.ndarray, n_links: int) -> np.ndarray:
    """Wrap the angle components of a state difference to (-pi, pi].

    ``dx`` has the state on its last axis; the cart position and all
    velocities are left unchanged.  This is the circular error used by the
    feedback laws (report section 2.2), so that a link that made one more turn
    than the reference is not "2 pi away" from it.

    Parameters
    ----------
    dx : array_like, shape (..., 2 * nq)
        State difference(s), state on the last axis.
    n_links : int
        Number of links: components ``1 .. n_links`` of the last axis are wrapped.

    Returns
    -------
    ndarray, shape (..., 2 * nq)
        A float copy of ``dx`` with the angle components wrapped.
    """
    out = np.array(dx, dtype=float, copy=True)
    sl = slice(1, 1 + n_links)
    out[..., sl] = -(np.mod(np.pi - out[..., sl], _TWO_PI) - np.pi)
    return out


def wrap_angle(value: float) -> float:
    """One angle difference wrapped to (-pi, pi]: the scalar twin of :func:`wrap_angle_error`.

    The same floating-point operations (Python's float ``%`` is numpy's ``mod``),
    for the per-step feedback laws that work on plain floats.

    Parameters
    ----------
    value : float
        Angle difference [rad].

    Returns
    -------
    float
        ``value`` wrapped to (-pi, pi] [rad].

    Examples
    --------
    >>> wrap_angle(3 * math.pi / 2) == -math.pi / 2
    True
    """
    return -((math.pi - value) % _TWO_PI - math.pi)
