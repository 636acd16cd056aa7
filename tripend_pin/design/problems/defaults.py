"""Defaults of the report's manoeuvres and how they scale to another robot.

The default durations (:data:`DEFAULT_DURATIONS`), the orbit's link rates and
turns (:func:`default_rates`, :func:`default_turns`), and :func:`time_scale`, how
much slower a chain swings than the bundled one.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

from ..._validate import as_count, as_scalar
from ...model import CartPendulum, check_robot

__all__ = ["default_rates", "default_turns", "DEFAULT_DURATIONS", "time_scale"]


TWO_PI = 2.0 * np.pi

#: Default duration (the period for ``"periodic"``) of each manoeuvre [s]: the functions' defaults.
DEFAULT_DURATIONS: Mapping[str, float] = MappingProxyType(
    {"periodic": 1.096, "swing_up": 2.1, "swing_down": 2.1, "entry": 1.5, "defuse": 1.6})


def default_rates(n_links: int, rate: float = 1.89) -> np.ndarray:
    """Orbit rates of the report: only the top link turns, at ``rate`` rad/s at the start of a period.

    Parameters
    ----------
    n_links : int
        Number of links, >= 1.
    rate : float, optional
        Rate of the top link [rad/s] (default 1.89, the report's).

    Returns
    -------
    ndarray, shape (n_links,)
        ``(0, ..., 0, rate)`` [rad/s].

    Raises
    ------
    ParameterError
        ``n_links`` not an integer >= 1.
    """
    out = np.zeros(as_count("n_links", n_links, 1))
    out[-1] = as_scalar("rate", rate)
    return out


def default_turns(n_links: int) -> np.ndarray:
    """Turns per period of the report's orbit: the top link once, the others none.

    Parameters
    ----------
    n_links : int
        Number of links, >= 1.

    Returns
    -------
    ndarray, shape (n_links,)
        ``(0, ..., 0, 1)``.

    Raises
    ------
    ParameterError
        ``n_links`` not an integer >= 1.
    """
    out = np.zeros(as_count("n_links", n_links, 1))
    out[-1] = 1.0
    return out

_BUNDLED_LENGTH = 0.319 + 0.419 + 0.480  # sum of the bundled robot's link lengths [m]


def time_scale(robot: CartPendulum) -> float:
    """``sqrt(sum(l) / sum(l_bundled))``: how much slower this chain swings than the bundled one.

    Parameters
    ----------
    robot : CartPendulum
        The robot.

    Returns
    -------
    float
        The factor (1 for the bundled robot).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    return float(np.sqrt(sum(robot.parameters.l) / _BUNDLED_LENGTH))
