"""Settings of the automatic design: the ``"auto"`` value and the grids it searches.

:data:`AUTO` in place of a catalogue argument asks for a search over a grid
(:class:`AutoOptions`): durations from the catalogue's defaults scaled to the robot
(:func:`duration_grid`), the orbit's top-link rate (:func:`rate_grid`) and the
turning directions (:func:`direction_grid`).
"""

from __future__ import annotations

import itertools
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..._validate import as_count, positive
from ...errors import ArgumentError
from ...model import CartPendulum, check_robot
from ..problems.defaults import DEFAULT_DURATIONS, time_scale

__all__ = ["AUTO", "AutoOptions", "is_auto", "duration_grid", "rate_grid", "direction_grid"]


#: The "find it" value of a catalogue argument.
AUTO = "auto"
_REPORT_RATE = 1.89  # the report's orbit rate of the top link [rad/s]


def is_auto(value: Any) -> bool:
    """True when ``value`` is :data:`AUTO`; any other string is refused.

    Parameters
    ----------
    value : object
        A catalogue argument.

    Returns
    -------
    bool
        ``value == "auto"``.

    Raises
    ------
    ArgumentError
        ``value`` is a string other than ``"auto"``.
    """
    if isinstance(value, str):
        if value != AUTO:
            raise ArgumentError(f"the only string accepted here is {AUTO!r} (search it), got {value!r}")
        return True
    return False


def _floats(name: str, values: Any) -> tuple[float, ...]:
    out = tuple(positive(name, v) for v in values)
    if not out:
        raise ArgumentError(f"{name} must not be empty")
    return out


@dataclass(frozen=True)
class AutoOptions:
    """Grids and machinery of the automatic design (validated on construction).

    Attributes
    ----------
    duration_factors : tuple of float
        Multiples of the scaled default duration to try (all > 0), in this order: the
        default first, then outwards (see ``enough``).
    durations : tuple of float or None
        Explicit durations [s] instead of the factors.
    rate_factors : tuple of float
        Multiples of the scaled report rate to try for the orbit's top link (all > 0), in this order.
    guesses : tuple of float
        Initial guesses tried when ``guess`` is :data:`AUTO`.
    executor : concurrent.futures.Executor or None
        Where the grid runs (default: a process pool, one worker per core).
    progress : bool
        tqdm progress bars.
    cache : path-like, bool or None
        Disk cache (:func:`~tripend_pin.design.cache.cache_dir`): None the default folder, False off.
    verify : bool
        Accept only designs that forward integration confirms (:func:`~tripend_pin.design.search.exactness`:
        the end state met to 1e-6, or for manoeuvres too unstable for that the two-sided check).
    orbits_tried : int
        Sequences: ranked orbits tried in turn until entry and defuse are feasible, >= 1.
    rescue : int
        When no grid point is feasible, the best this many converged ones are
        re-designed with ``n + 1`` spare series terms under the limits
        (:func:`~tripend_pin.design.optimal.optimize` to a tolerance of 1e-4: the least peak
        acceleration first when ``u_max`` binds, else the least effort; the aim is feasibility, and
        the Newton polish keeps the boundary conditions exact), >= 0.
    enough : float or None
        Early stop (:func:`~tripend_pin.design.search.search`): the grid runs in waves of
        ``wave`` points in grid order (durations outermost, so the default duration with every
        direction or rate first) and stops after the first wave holding a feasible design with
        a utilisation <= ``enough``; the best of the waves run is returned.  Default 1.0 (the
        first feasible wave); None searches the whole grid for its best design.
    wave : int
        Grid points per wave, >= 1 (default 4: one duration's turning directions of a
        triple pendulum's swing, or an orbit duration's rates and one more).
    spare_links : int
        Chains of this many links or more are designed with ``2 n + 6`` series terms by
        least-norm multiple shooting from the start
        (:func:`~tripend_pin.design.spare_scan.spare_find`), not on the square grid, >= 1
        (default 4: on the benchmarks' quadruple 2 of 64 square swing-ups and 0 of 24 square
        orbits converge).
    spare : bool
        Shorter chains: when neither the square grid, the stretch, the homotopy nor the
        re-design under the limits gives a feasible design, scan with spare terms too
        (default True).

    Raises
    ------
    ArgumentError, ParameterError
        Empty grids, factors not > 0, ``orbits_tried`` < 1.
    """

    duration_factors: tuple[float, ...] = (1.0, 0.9, 1.15, 0.8, 1.3, 0.7, 1.5, 1.75)
    durations: tuple[float, ...] | None = None
    rate_factors: tuple[float, ...] = (1.0, 0.85, 1.15)
    guesses: tuple[float, ...] = (0.01, -0.01, 0.1)
    executor: Executor | None = field(default=None, compare=False)
    progress: bool = True
    cache: Any = None
    verify: bool = True
    orbits_tried: int = 3
    rescue: int = 2
    enough: float | None = 1.0
    wave: int = 4
    spare_links: int = 4
    spare: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration_factors", _floats("duration_factors", self.duration_factors))
        if self.durations is not None:
            object.__setattr__(self, "durations", _floats("durations", self.durations))
        object.__setattr__(self, "rate_factors", _floats("rate_factors", self.rate_factors))
        gs = tuple(float(g) for g in self.guesses)
        if not gs or not all(np.isfinite(gs)):
            raise ArgumentError(f"guesses must be a non-empty sequence of finite numbers, got {self.guesses!r}")
        object.__setattr__(self, "guesses", gs)
        if self.executor is not None and not isinstance(self.executor, Executor):
            raise ArgumentError(f"executor must be a concurrent.futures.Executor, got {type(self.executor).__name__}")
        if int(self.orbits_tried) < 1 or int(self.rescue) < 0:
            raise ArgumentError(f"orbits_tried must be >= 1 and rescue >= 0, got {self.orbits_tried}, {self.rescue}")
        if self.enough is not None:
            object.__setattr__(self, "enough", positive("enough", self.enough))
        object.__setattr__(self, "wave", as_count("wave", self.wave, 1))
        object.__setattr__(self, "spare_links", as_count("spare_links", self.spare_links, 1))
        object.__setattr__(self, "spare", bool(self.spare))


def duration_grid(robot: CartPendulum, kind: str, options: AutoOptions | None = None) -> tuple[float, ...]:
    """The durations an automatic design of ``kind`` tries [s].

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    kind : str
        A key of :data:`~tripend_pin.design.catalog.DEFAULT_DURATIONS`.
    options : AutoOptions, optional
        Grids (default :class:`AutoOptions`).

    Returns
    -------
    tuple of float
        Explicit ``options.durations``, else the scaled default times the factors.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, or an unknown ``kind``.
    """
    check_robot(robot)
    if kind not in DEFAULT_DURATIONS:
        raise ArgumentError(f"kind must be one of {tuple(DEFAULT_DURATIONS)}, got {kind!r}")
    opts = AutoOptions() if options is None else options
    if opts.durations is not None:
        return opts.durations
    base = DEFAULT_DURATIONS[kind] * time_scale(robot)
    return tuple(round(base * f, 4) for f in opts.duration_factors)


def rate_grid(robot: CartPendulum, options: AutoOptions | None = None) -> tuple[float, ...]:
    """Top-link rates an automatic orbit design tries [rad/s].

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    options : AutoOptions, optional
        Grids (default :class:`AutoOptions`).

    Returns
    -------
    tuple of float
        The report's 1.89 rad/s over :func:`time_scale`, times ``options.rate_factors``.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    opts = AutoOptions() if options is None else options
    return tuple(round(_REPORT_RATE / time_scale(robot) * f, 4) for f in opts.rate_factors)


def direction_grid(n_links: int) -> list[tuple[float, ...]]:
    """Turning directions tried: base link -1, the others either way (``2**(n-1)`` patterns).

    Parameters
    ----------
    n_links : int
        Number of links.

    Returns
    -------
    list of tuple of float
        The patterns, all -1 first.
    """
    return [(-1.0, *rest) for rest in itertools.product((-1.0, 1.0), repeat=n_links - 1)]
