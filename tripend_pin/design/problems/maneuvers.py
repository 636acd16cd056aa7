"""The report's manoeuvres (section 2.3) as boundary value problems, designed at explicit arguments.

All boundary states are in absolute angles.  Hanging is theta = -pi; the
swing manoeuvres are designed between upright and theta = -pi * direction
(direction = -1: the link turns clockwise on the way up, i.e. starts at +pi),
and the sequence shifts each phase by multiples of 2 pi so that states are
continuous at every junction.  Entry and defuse are continued from the
periodic orbit.  The registry :data:`DESIGNS` is what the scans design;
the catalogue functions users call, with their ``"auto"`` arguments, are in
:mod:`~tripend_pin.design.assemblies.catalog`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, cast

import numpy as np

from ..._validate import as_vector, positive
from ...errors import ArgumentError, DesignError
from ...model import CartPendulum, check_robot
from ..results.maneuver import Maneuver
from ..solvers.bvp import design
from ..solvers.bvp_problem import BVPOptions
from ..solvers.continuation import continue_path, solution_mesh, sweep_durations
from ..solvers.optimal import Objective, OptimalOptions, optimize
from .defaults import DEFAULT_DURATIONS, TWO_PI, default_rates, default_turns

__all__ = ["design_periodic", "design_swing_up", "design_swing_down", "design_entry", "design_defuse",
           "check_orbit", "orbit_rates", "optimised", "sweep_from_orbit", "ManeuverSpec", "DESIGNS"]


def orbit_rates(robot: CartPendulum, theta_dot0: Any) -> np.ndarray:
    """The orbit's link rates: ``theta_dot0`` checked, or :func:`~tripend_pin.design.problems.defaults.default_rates`.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    theta_dot0 : array_like, shape (n_links,), or None
        Link rates [rad/s].

    Returns
    -------
    ndarray, shape (n_links,)
        The rates.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    ShapeError, NonFiniteError
        Bad ``theta_dot0``.
    """
    check_robot(robot)
    return default_rates(robot.n_links) if theta_dot0 is None else as_vector("theta_dot0", theta_dot0, robot.n_links)


def _directions(robot: CartPendulum, directions: Any) -> np.ndarray:
    d = -np.ones(robot.n_links) if directions is None else as_vector("directions", directions, robot.n_links)
    if not np.all(np.isin(d, (-1.0, 1.0))):
        raise ArgumentError(f"directions must be +1 or -1 per link, got {d.tolist()}")
    return d


def optimised(m: Maneuver, objective: Objective | None, optimal: OptimalOptions | None) -> Maneuver:
    """``m`` itself (``objective`` None) or its optimal re-design (:func:`optimize`).

    Parameters
    ----------
    m : Maneuver
        A converged design.
    objective : {"effort", "peak"}, callable or None
        What to minimise; None: ``m`` as it is.
    optimal : OptimalOptions or None
        Settings of the optimiser.

    Returns
    -------
    Maneuver
        ``m`` or its optimal re-design.
    """
    return m if objective is None else optimize(m, objective, optimal)


def check_orbit(robot: CartPendulum, orbit: Maneuver | None, rates: np.ndarray, square: bool = True) -> Maneuver:
    """The periodic orbit to continue from: ``orbit`` (checked) or a new :func:`design_periodic`.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    orbit : Maneuver or None
        A converged periodic orbit of ``robot`` (None: designed at ``rates``).
    rates : ndarray, shape (n_links,)
        The link rates the orbit must start with [rad/s].
    square : bool
        True: the orbit must be the square one (no spare terms); False (the automatic design)
        also takes an orbit with spare terms.

    Returns
    -------
    Maneuver
        The orbit.

    Raises
    ------
    ArgumentError
        ``orbit`` is not a converged periodic orbit of ``robot`` starting at ``rates``.
    DesignError
        The orbit had to be designed and did not converge.
    """
    check_robot(robot)
    if orbit is None:
        return design_periodic(robot, theta_dot0=rates)
    if not isinstance(orbit, Maneuver):
        raise ArgumentError(f"orbit must be a Maneuver from periodic_orbit, got {type(orbit).__name__}")
    if orbit.robot.urdf_hash != robot.urdf_hash or not orbit.periodic or not orbit.success:
        raise ArgumentError("orbit must be a converged periodic manoeuvre designed for this robot")
    if orbit.series.basis != "sine" or (square and orbit.series.n_params != 2 * robot.n_links):
        raise ArgumentError("orbit must be the square orbit (periodic_orbit with objective=None): entry and defuse "
                            "are continued from its series; pass objective= to entry/defuse to optimise them")
    n = robot.n_links
    x0 = orbit.state(0.0)
    if np.max(np.abs(x0[robot.nq + 1:] - rates)) > 1e-9 or np.max(np.abs(x0[1:robot.nq] - orbit.offset[1:])) > 1e-9:
        raise ArgumentError(f"orbit starts at link rates {x0[robot.nq + 1:].tolist()}, expected {rates.tolist()} "
                            f"(upright, {n} links)")
    return orbit


def _orbit_bcs(kind: str, rates: np.ndarray) -> Callable[[float], tuple[np.ndarray, ...]]:
    """Boundary angles and rates of entry/defuse with the rest end's rates ``(1 - lam) * rates`` (lam = 1: at rest)."""
    n = rates.size
    turn = TWO_PI * default_turns(n)
    zero = np.zeros(n)
    if kind == "defuse":
        return lambda lam: (zero, rates, turn, rates * (1.0 - lam))
    return lambda lam: (-turn, rates * (1.0 - lam), zero, rates)


def design_periodic(robot: CartPendulum, period: float = DEFAULT_DURATIONS["periodic"],
                    theta_dot0: Sequence[float] | np.ndarray | None = None, turns: Sequence[float] | None = None,
                    guess: float | Sequence[float] = 0.01, *, objective: Objective | None = None,
                    optimal: OptimalOptions | None = None, bvp: BVPOptions | None = None) -> Maneuver:
    """The periodic orbit at explicit arguments (``periodic_orbit``'s BVP).

    Parameters
    ----------
    robot, period, theta_dot0, turns, guess, objective, optimal, bvp : see periodic_orbit
        As :func:`~tripend_pin.design.assemblies.catalog.periodic_orbit`, explicit values only.

    Returns
    -------
    Maneuver
        The orbit (optimised when ``objective`` is given).

    Raises
    ------
    ArgumentError, ParameterError, ShapeError, NonFiniteError, DesignError
        As :func:`~tripend_pin.design.assemblies.catalog.periodic_orbit`.
    """
    check_robot(robot)
    n = robot.n_links
    rates = orbit_rates(robot, theta_dot0)
    k = default_turns(n) if turns is None else as_vector("turns", turns, n)
    zero = np.zeros(n)
    m = design(robot, period, zero, rates, TWO_PI * k, rates, basis="sine",
               guess=cast(Any, guess), periodic=True, name="periodic", options=bvp)
    return optimised(m, objective, optimal)


def _swing(robot: CartPendulum, kind: str, duration: float, directions: Any, guess: Any,
           objective: Objective | None, optimal: OptimalOptions | None, bvp: BVPOptions | None,
           initial: Maneuver | tuple[np.ndarray, np.ndarray, np.ndarray] | None) -> Maneuver:
    """Swing-up (hanging to upright) or swing-down (upright to hanging), cosine basis."""
    check_robot(robot)
    d = _directions(robot, directions)
    zero = np.zeros(robot.n_links)
    hanging = -np.pi * d
    a, b = (hanging, zero) if kind == "swing_up" else (zero, hanging)
    m = design(robot, duration, a, zero, b, zero, basis="cosine", guess=guess,
               initial=initial, name=kind, options=bvp)
    return optimised(m, objective, optimal)


def design_swing_up(robot: CartPendulum, duration: float = DEFAULT_DURATIONS["swing_up"],
                    directions: Sequence[float] | None = None, guess: float | Sequence[float] = 0.01, *,
                    objective: Objective | None = None, optimal: OptimalOptions | None = None,
                    bvp: BVPOptions | None = None,
                    initial: Maneuver | tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Maneuver:
    """The swing-up at explicit arguments (the BVP of :func:`~tripend_pin.design.assemblies.catalog.swing_up`).

    Parameters
    ----------
    robot, duration, directions, guess, objective, optimal, bvp, initial : see swing_up
        As :func:`~tripend_pin.design.assemblies.catalog.swing_up`, explicit values only.

    Returns
    -------
    Maneuver
        Hanging to upright.

    Raises
    ------
    ArgumentError, ParameterError, ShapeError, NonFiniteError, DesignError
        As :func:`~tripend_pin.design.assemblies.catalog.swing_up`.
    """
    return _swing(robot, "swing_up", duration, directions, guess, objective, optimal, bvp, initial)


def design_swing_down(robot: CartPendulum, duration: float = DEFAULT_DURATIONS["swing_down"],
                      directions: Sequence[float] | None = None, guess: float | Sequence[float] = 0.01, *,
                      objective: Objective | None = None, optimal: OptimalOptions | None = None,
                      bvp: BVPOptions | None = None,
                      initial: Maneuver | tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Maneuver:
    """The swing-down at explicit arguments (the BVP of :func:`~tripend_pin.design.assemblies.catalog.swing_down`).

    Parameters
    ----------
    robot, duration, directions, guess, objective, optimal, bvp, initial : see swing_down
        As :func:`~tripend_pin.design.assemblies.catalog.swing_down`, explicit values only.

    Returns
    -------
    Maneuver
        Upright to hanging.

    Raises
    ------
    ArgumentError, ParameterError, ShapeError, NonFiniteError, DesignError
        As :func:`~tripend_pin.design.assemblies.catalog.swing_down`.
    """
    return _swing(robot, "swing_down", duration, directions, guess, objective, optimal, bvp, initial)


def _from_orbit(robot: CartPendulum, kind: str, duration: float, theta_dot0: Any, orbit: Maneuver | None,
                objective: Objective | None, optimal: OptimalOptions | None, bvp: BVPOptions | None,
                initial: tuple[np.ndarray, np.ndarray, np.ndarray] | None) -> Maneuver:
    """Entry or defuse by continuation from the periodic orbit (same rates, same period at first).

    The rates at the rest end are lowered from ``theta_dot0`` to zero at
    T = period, then the duration is stretched to ``duration``: a linear-mesh
    initial guess does not converge for these manoeuvres (docs/design.md).  With
    ``initial`` (a starting solution) the design is solved from it directly.
    """
    check_robot(robot)
    if initial is not None:
        rates = orbit_rates(robot, theta_dot0) if orbit is None else np.asarray(orbit.state(0.0)[robot.nq + 1:], float)
        if orbit is not None:
            check_orbit(robot, orbit, rates)
        a, a_dot, b, b_dot = _orbit_bcs(kind, rates)(1.0)
        m = design(robot, positive("duration", duration), a, a_dot, b, b_dot, basis="sine", initial=initial,
                   name=kind, options=bvp)
        return optimised(m, objective, optimal)
    T = positive("duration", duration)
    found = sweep_from_orbit(robot, kind, check_orbit(robot, orbit, orbit_rates(robot, theta_dot0)), [T], bvp)[0]
    if isinstance(found, DesignError):
        raise found
    return optimised(found, objective, optimal)


def design_entry(robot: CartPendulum, duration: float = DEFAULT_DURATIONS["entry"],
                 theta_dot0: Sequence[float] | np.ndarray | None = None, orbit: Maneuver | None = None, *,
                 objective: Objective | None = None, optimal: OptimalOptions | None = None,
                 bvp: BVPOptions | None = None,
                 initial: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Maneuver:
    """The entry at explicit arguments (the continuation of :func:`~tripend_pin.design.assemblies.catalog.entry`).

    Parameters
    ----------
    robot, duration, theta_dot0, orbit, objective, optimal, bvp, initial : see entry
        As :func:`~tripend_pin.design.assemblies.catalog.entry`, explicit values only.

    Returns
    -------
    Maneuver
        Upright at rest to the orbit's initial state.

    Raises
    ------
    ArgumentError, ParameterError, ShapeError, NonFiniteError, DesignError
        As :func:`~tripend_pin.design.assemblies.catalog.entry`.
    """
    return _from_orbit(robot, "entry", duration, theta_dot0, orbit, objective, optimal, bvp, initial)


def design_defuse(robot: CartPendulum, duration: float = DEFAULT_DURATIONS["defuse"],
                  theta_dot0: Sequence[float] | np.ndarray | None = None, orbit: Maneuver | None = None, *,
                  objective: Objective | None = None, optimal: OptimalOptions | None = None,
                  bvp: BVPOptions | None = None,
                  initial: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Maneuver:
    """The defuse at explicit arguments (the continuation of :func:`~tripend_pin.design.assemblies.catalog.defuse`).

    Parameters
    ----------
    robot, duration, theta_dot0, orbit, objective, optimal, bvp, initial : see defuse
        As :func:`~tripend_pin.design.assemblies.catalog.defuse`, explicit values only.

    Returns
    -------
    Maneuver
        The orbit's final state to upright at rest.

    Raises
    ------
    ArgumentError, ParameterError, ShapeError, NonFiniteError, DesignError
        As :func:`~tripend_pin.design.assemblies.catalog.defuse`.
    """
    return _from_orbit(robot, "defuse", duration, theta_dot0, orbit, objective, optimal, bvp, initial)

def sweep_from_orbit(robot: CartPendulum, kind: str, orbit: Maneuver, durations: Sequence[float],
                     bvp: BVPOptions | None = None) -> list[Maneuver | DesignError]:
    """Entry or defuse at several durations from one continuation of the orbit.

    The rates at the rest end are lowered from the orbit's to zero at T = period
    (eight steps), then the duration is stretched (steps of at most 0.05 s) up
    through the durations above the period and, from the period again, down
    through those below; each duration reached is designed in full (polished,
    dense).  A linear-mesh initial guess does not converge for these manoeuvres
    (docs/design.md).  With one duration this is exactly what :func:`entry` and
    :func:`defuse` do.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    kind : {"entry", "defuse"}
        The manoeuvre.
    orbit : Maneuver
        A converged square :func:`periodic_orbit` of ``robot``.
    durations : sequence of float
        Durations [s], each > 0.
    bvp : BVPOptions, optional
        Settings of the full designs.

    Returns
    -------
    list of Maneuver or DesignError
        Per duration (in the given order), the design or why it failed.

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, ``kind`` not entry or defuse, ``orbit`` not a
        converged square orbit of ``robot``.
    ParameterError
        A duration not > 0.
    """
    check_robot(robot)
    if kind not in ("entry", "defuse"):
        raise ArgumentError(f"kind must be 'entry' or 'defuse', got {kind!r}")
    n = robot.n_links
    rates = np.asarray(orbit.state(0.0)[robot.nq + 1:], float) if isinstance(orbit, Maneuver) else np.zeros(n)
    orbit = check_orbit(robot, orbit, rates)
    Ts = [positive("durations", d) for d in durations]
    turn = TWO_PI * default_turns(n)
    shift = 0.0 if kind == "defuse" else -turn  # entry: the links start one turn back, end at the orbit's start
    bcs = _orbit_bcs(kind, rates)
    P = orbit.duration
    try:
        rest = continue_path(robot, solution_mesh(orbit, shift=shift), [(k / 8, P) for k in range(1, 9)], bcs, kind)
    except DesignError as exc:
        return [exc for _ in Ts]
    return sweep_durations(robot, kind, rest, P, Ts, bcs, "sine", bvp)


# ---------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class ManeuverSpec:
    """One entry of a manoeuvre registry (:data:`DESIGNS`, the catalogue's ``MANEUVERS``).

    Attributes
    ----------
    name : str
        Registry key (also the designed manoeuvre's ``name``).
    function : callable
        ``function(robot, duration, **options) -> Maneuver``; the duration (the
        period for ``"periodic"``) is its second positional argument.
    duration : float
        Default duration [s], the function's own default (:data:`DEFAULT_DURATIONS`).
    options : tuple of str
        Keyword options of ``function`` that :meth:`design` passes on.
    """

    name: str
    function: Callable[..., Maneuver]
    duration: float
    options: tuple[str, ...] = ()

    def design(self, robot: CartPendulum, duration: float | None = None, **options: Any) -> Maneuver:
        """Design the manoeuvre: ``function(robot, duration, **options)``.

        ``duration`` None means :attr:`duration`.  Options that are None or that
        the manoeuvre does not take (not in :attr:`options`) are left out, so the
        function's defaults apply.

        Parameters
        ----------
        robot : CartPendulum
            Model the manoeuvre is designed on.
        duration : float, optional
            Duration (period for ``"periodic"``) [s]; default :attr:`duration`.
        **options : dict
            Keyword options of :attr:`function` (e.g. ``guess``, ``directions``,
            ``theta_dot0``, ``orbit``).

        Returns
        -------
        Maneuver
            The designed manoeuvre.

        Raises
        ------
        ArgumentError, ParameterError, ShapeError, NonFiniteError, DesignError
            As :attr:`function`.
        """
        kw = {k: v for k, v in options.items() if k in self.options and v is not None}
        return self.function(robot, self.duration if duration is None else duration, **kw)


#: The report's manoeuvres by name at explicit arguments (read-only): what the scans design.  The catalogue
#: users call, with ``"auto"`` arguments, is :data:`~tripend_pin.design.assemblies.catalog.MANEUVERS`.
DESIGNS: Mapping[str, ManeuverSpec] = MappingProxyType({spec.name: spec for spec in (
    ManeuverSpec("periodic", design_periodic, DEFAULT_DURATIONS["periodic"],
                 ("theta_dot0", "turns", "guess", "objective", "optimal", "bvp")),
    ManeuverSpec("swing_up", design_swing_up, DEFAULT_DURATIONS["swing_up"],
                 ("directions", "guess", "objective", "optimal", "bvp", "initial")),
    ManeuverSpec("swing_down", design_swing_down, DEFAULT_DURATIONS["swing_down"],
                 ("directions", "guess", "objective", "optimal", "bvp", "initial")),
    ManeuverSpec("entry", design_entry, DEFAULT_DURATIONS["entry"],
                 ("theta_dot0", "orbit", "objective", "optimal", "bvp", "initial")),
    ManeuverSpec("defuse", design_defuse, DEFAULT_DURATIONS["defuse"],
                 ("theta_dot0", "orbit", "objective", "optimal", "bvp", "initial")),
)})
