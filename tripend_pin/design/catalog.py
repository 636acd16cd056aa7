"""The report's manoeuvres (section 2.3): the manoeuvre catalogue.

All boundary states are in absolute angles.  Hanging is theta = -pi; the
swing manoeuvres are designed between upright and theta = -pi * direction
(direction = -1: the link turns clockwise on the way up, i.e. starts at +pi),
and the sequence shifts each phase by multiples of 2 pi so that states are
continuous at every junction.  Defaults were chosen by :func:`tripend_pin.design.search.search`
on the default robot; docs/design.md explains the choice and the measured numbers.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, cast

import numpy as np

from .._validate import as_count, as_scalar, as_vector, positive
from ..errors import ArgumentError, DesignError
from ..model import CartPendulum, check_robot
from .auto import AutoOptions, is_auto
from .bvp import BVPOptions, design
from .continuation import continue_path, solution_mesh, sweep_durations
from .maneuver import Maneuver
from .optimal import Objective, OptimalOptions, optimize

__all__ = ["periodic_orbit", "swing_up", "swing_down", "entry", "defuse", "default_rates", "default_turns",
           "sweep_from_orbit",
           "ManeuverSpec", "MANEUVERS", "DEFAULT_DURATIONS"]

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


def _rates(robot: CartPendulum, theta_dot0: Any) -> np.ndarray:
    return default_rates(robot.n_links) if theta_dot0 is None else as_vector("theta_dot0", theta_dot0, robot.n_links)


def _directions(robot: CartPendulum, directions: Any) -> np.ndarray:
    d = -np.ones(robot.n_links) if directions is None else as_vector("directions", directions, robot.n_links)
    if not np.all(np.isin(d, (-1.0, 1.0))):
        raise ArgumentError(f"directions must be +1 or -1 per link, got {d.tolist()}")
    return d


def periodic_orbit(robot: CartPendulum, period: float | str = DEFAULT_DURATIONS["periodic"],
                   theta_dot0: Sequence[float] | np.ndarray | str | None = None, turns: Sequence[float] | None = None,
                   guess: float | Sequence[float] | str = 0.01, *, objective: Objective | None = None,
                   optimal: OptimalOptions | None = None, bvp: BVPOptions | None = None,
                   auto: AutoOptions | None = None) -> Maneuver:
    """The report's periodic orbit: links start upright with rates ``theta_dot0`` and come back after ``period``.

    Parameters
    ----------
    robot : CartPendulum
        Model the orbit is designed on.
    period : float or "auto", optional
        T [s] (report and default: 1.096); ``"auto"``: searched.
    theta_dot0 : array_like, shape (n_links,), or "auto", optional
        Link rates at the start (and end) of a period; default ``(0, ..., 0, 1.89)``;
        ``"auto"``: the top link's rate is searched.
    turns : array_like, shape (n_links,), optional
        Full turns per period of each link; default ``(0, ..., 0, 1)``.
    guess : float, array_like, shape (2 n_links,), or "auto", optional
        Initial guess of the series parameters (report and default: 0.01 for all six).

    objective : {"effort", "peak"} or callable, optional
        None (default): the square design of the report.  Otherwise the design is
        re-optimised with spare series terms (:func:`~tripend_pin.design.optimal.optimize`).
    optimal : OptimalOptions, optional
        Settings of the optimisation (spare terms, basis, grid).
    bvp : BVPOptions, optional
        Solver settings (default :class:`~tripend_pin.design.bvp.BVPOptions`).
    auto : AutoOptions, optional
        Grids and machinery of the automatic design (:mod:`tripend_pin.design.auto`), used
        when an argument is ``"auto"``.

    Returns
    -------
    Maneuver
        Sine series (eq. 2.8) with cart at rest at both ends; ``periodic`` is True.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    ParameterError
        ``period`` not > 0.
    ShapeError, NonFiniteError
        Bad ``theta_dot0``, ``turns`` or ``guess``.
    DesignError
        The BVP did not converge; with ``"auto"`` arguments: no grid point converged or
        none is feasible (the message names the binding limit).
    """
    check_robot(robot)
    n = robot.n_links
    if any(is_auto(v) for v in (period, theta_dot0, guess)):
        if turns is not None and not np.array_equal(as_vector("turns", turns, n), default_turns(n)):
            raise ArgumentError("the automatic design searches the default turns (the top link once per period)")
        return _optimised(_auto(robot, "periodic", {"duration": period, "theta_dot0": theta_dot0, "guess": guess},
                                auto), objective, optimal)
    rates = _rates(robot, theta_dot0)
    k = default_turns(n) if turns is None else as_vector("turns", turns, n)
    zero = np.zeros(n)
    m = design(robot, cast(float, period), zero, rates, TWO_PI * k, rates, basis="sine", guess=cast(Any, guess),
               periodic=True,
               name="periodic", options=bvp)
    return _optimised(m, objective, optimal)


def swing_up(robot: CartPendulum, duration: float | str = DEFAULT_DURATIONS["swing_up"],
             directions: Sequence[float] | str | None = None, guess: float | Sequence[float] | str = 0.01, *,
             objective: Objective | None = None, optimal: OptimalOptions | None = None,
             bvp: BVPOptions | None = None, auto: AutoOptions | None = None,
             initial: Maneuver | tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Maneuver:
    """From hanging at rest to upright at rest (cosine series, cart rest-to-rest at x_c = 0).

    ``directions`` (+-1 per link, default all -1) is the sense in which each link
    turns on the way up: the design starts at ``theta = -pi * directions``.

    Parameters
    ----------
    robot : CartPendulum
        Model the manoeuvre is designed on.
    duration : float or "auto", optional
        T [s] (default ``DEFAULT_DURATIONS["swing_up"]``, 2.1); ``"auto"``: searched.
    directions : array_like, shape (n_links,), or "auto", optional
        +1 or -1 per link (default all -1); ``"auto"``: searched.
    guess : float, array_like, shape (2 n_links,), or "auto", optional
        Initial guess of the series parameters (default 0.01); ``"auto"``: searched.

    objective : {"effort", "peak"} or callable, optional
        None (default): the square design of the report.  Otherwise the design is
        re-optimised with spare series terms (:func:`~tripend_pin.design.optimal.optimize`).
    optimal : OptimalOptions, optional
        Settings of the optimisation (spare terms, basis, grid).
    bvp : BVPOptions, optional
        Solver settings (default :class:`~tripend_pin.design.bvp.BVPOptions`).
    auto : AutoOptions, optional
        Grids and machinery of the automatic design (:mod:`tripend_pin.design.auto`), used
        when an argument is ``"auto"``.
    initial : Maneuver or tuple (t, y, p), optional
        A starting solution instead of ``guess`` (as in :func:`~tripend_pin.design.bvp.design`),
        e.g. :func:`~tripend_pin.design.continuation.reversed_mesh` of a swing-down.

    Returns
    -------
    Maneuver
        Hanging at rest to upright at rest.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, or a direction other than +-1.
    ParameterError
        ``duration`` not > 0.
    ShapeError, NonFiniteError
        Bad ``directions`` or ``guess``.
    DesignError
        The BVP did not converge; with ``"auto"`` arguments: no grid point converged or
        none is feasible (the message names the binding limit).
    """
    check_robot(robot)
    if any(is_auto(v) for v in (duration, directions, guess)):
        return _optimised(_auto(robot, "swing_up", {"duration": duration, "directions": directions, "guess": guess},
                                auto), objective, optimal)
    d = _directions(robot, directions)
    zero = np.zeros(robot.n_links)
    m = design(robot, cast(float, duration), -np.pi * d, zero, zero, zero, basis="cosine", guess=cast(Any, guess),
               initial=initial, name="swing_up", options=bvp)
    return _optimised(m, objective, optimal)


def swing_down(robot: CartPendulum, duration: float | str = DEFAULT_DURATIONS["swing_down"],
               directions: Sequence[float] | str | None = None, guess: float | Sequence[float] | str = 0.01, *,
               objective: Objective | None = None, optimal: OptimalOptions | None = None,
               bvp: BVPOptions | None = None, auto: AutoOptions | None = None,
               initial: Maneuver | tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Maneuver:
    """From upright at rest to hanging at rest (cosine series); ends at ``theta = -pi * directions``.

    ``directions`` (default all -1) is the sense opposite to the links' turning on the way down,
    so that the defaults of :func:`swing_up` and :func:`swing_down` use the same hanging angles.

    Parameters
    ----------
    robot : CartPendulum
        Model the manoeuvre is designed on.
    duration : float or "auto", optional
        T [s] (default ``DEFAULT_DURATIONS["swing_down"]``, 2.1); ``"auto"``: searched.
    directions : array_like, shape (n_links,), or "auto", optional
        +1 or -1 per link (default all -1); ``"auto"``: searched.
    guess : float, array_like, shape (2 n_links,), or "auto", optional
        Initial guess of the series parameters (default 0.01); ``"auto"``: searched.

    objective : {"effort", "peak"} or callable, optional
        None (default): the square design of the report.  Otherwise the design is
        re-optimised with spare series terms (:func:`~tripend_pin.design.optimal.optimize`).
    optimal : OptimalOptions, optional
        Settings of the optimisation (spare terms, basis, grid).
    bvp : BVPOptions, optional
        Solver settings (default :class:`~tripend_pin.design.bvp.BVPOptions`).
    auto : AutoOptions, optional
        Grids and machinery of the automatic design (:mod:`tripend_pin.design.auto`), used
        when an argument is ``"auto"``.
    initial : Maneuver or tuple (t, y, p), optional
        A starting solution instead of ``guess`` (as in :func:`~tripend_pin.design.bvp.design`),
        e.g. :func:`~tripend_pin.design.continuation.reversed_mesh` of a swing-up.

    Returns
    -------
    Maneuver
        Upright at rest to hanging at rest.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, or a direction other than +-1.
    ParameterError
        ``duration`` not > 0.
    ShapeError, NonFiniteError
        Bad ``directions`` or ``guess``.
    DesignError
        The BVP did not converge; with ``"auto"`` arguments: no grid point converged or
        none is feasible (the message names the binding limit).
    """
    check_robot(robot)
    if any(is_auto(v) for v in (duration, directions, guess)):
        return _optimised(_auto(robot, "swing_down", {"duration": duration, "directions": directions,
                                                      "guess": guess}, auto), objective, optimal)
    d = _directions(robot, directions)
    zero = np.zeros(robot.n_links)
    m = design(robot, cast(float, duration), zero, zero, -np.pi * d, zero, basis="cosine", guess=cast(Any, guess),
               initial=initial, name="swing_down", options=bvp)
    return _optimised(m, objective, optimal)


def _auto(robot: CartPendulum, kind: str, fixed: dict[str, Any], auto: AutoOptions | None) -> Maneuver:
    """The best design of the automatic search (:func:`tripend_pin.design.auto.find`)."""
    from .auto import find  # the search designs through this module: imported when used

    return find(robot, kind, fixed, auto).maneuver


def _optimised(m: Maneuver, objective: Objective | None, optimal: OptimalOptions | None) -> Maneuver:
    """``m`` itself (``objective`` None) or its optimal re-design."""
    return m if objective is None else optimize(m, objective, optimal)


def _check_orbit(robot: CartPendulum, orbit: Maneuver | None, rates: np.ndarray, square: bool = True) -> Maneuver:
    """The periodic orbit to continue from: ``orbit`` (checked) or a new :func:`periodic_orbit`.

    ``square=False`` (the automatic design) also takes an orbit with spare terms.
    """
    if orbit is None:
        return periodic_orbit(robot, theta_dot0=rates)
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


def _from_orbit(robot: CartPendulum, duration: float | str, theta_dot0: Sequence[float] | np.ndarray | str | None,
                kind: str, orbit: Maneuver | None, bvp: BVPOptions | None, auto: AutoOptions | None,
                initial: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Maneuver:
    """Entry or defuse by continuation from the periodic orbit (same rates, same period at first).

    The rates at the rest end are lowered from ``theta_dot0`` to zero at
    T = period, then the duration is stretched to ``duration``: a linear-mesh
    initial guess does not converge for these manoeuvres (docs/design.md).  With
    ``initial`` (a starting solution) the design is solved from it directly.
    """
    check_robot(robot)
    if initial is not None and not (is_auto(duration) or is_auto(theta_dot0)):
        rates = _rates(robot, theta_dot0) if orbit is None else np.asarray(orbit.state(0.0)[robot.nq + 1:], float)
        if orbit is not None:
            _check_orbit(robot, orbit, rates)
        a, a_dot, b, b_dot = _orbit_bcs(kind, rates)(1.0)
        return design(robot, positive("duration", duration), a, a_dot, b, b_dot, basis="sine", initial=initial,
                      name=kind, options=bvp)
    if is_auto(duration) or is_auto(theta_dot0):
        if orbit is not None and is_auto(theta_dot0):
            raise ArgumentError("theta_dot0='auto' searches the orbit's rate: pass no orbit with it")
        if orbit is not None:  # the orbit's own rates unless given
            rates = (np.asarray(orbit.state(0.0)[robot.nq + 1:], float) if theta_dot0 is None
                     and isinstance(orbit, Maneuver) else _rates(robot, theta_dot0))
            orbit = _check_orbit(robot, orbit, rates, square=False)
        return _auto(robot, kind, {"duration": duration, "theta_dot0": theta_dot0, "orbit": orbit}, auto)
    T = positive("duration", duration)
    found = sweep_from_orbit(robot, kind, _check_orbit(robot, orbit, _rates(robot, theta_dot0)), [T], bvp)[0]
    if isinstance(found, DesignError):
        raise found
    return found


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
    orbit = _check_orbit(robot, orbit, rates)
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


def defuse(robot: CartPendulum, duration: float | str = DEFAULT_DURATIONS["defuse"],
           theta_dot0: Sequence[float] | np.ndarray | str | None = None, orbit: Maneuver | None = None, *,
           objective: Objective | None = None, optimal: OptimalOptions | None = None,
           bvp: BVPOptions | None = None, auto: AutoOptions | None = None,
           initial: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Maneuver:
    """From the orbit's final state (upright, rates ``theta_dot0``) to upright at rest; the top link turns once more.

    Designed by continuation from :func:`periodic_orbit` (docs/design.md); pass
    ``orbit`` (a result of :func:`periodic_orbit` with the same rates) to reuse
    it instead of designing it again.  The default duration keeps the peak cart
    acceleration near the orbit's (about 31 m/s^2).

    Parameters
    ----------
    robot : CartPendulum
        Model the manoeuvre is designed on.
    duration : float or "auto", optional
        T [s] (default ``DEFAULT_DURATIONS["defuse"]``, 1.6); ``"auto"``: searched.
    theta_dot0 : array_like, shape (n_links,), or "auto", optional
        Link rates of the orbit [rad/s] (default :func:`default_rates`); ``"auto"``
        (without ``orbit``): the orbit's top-link rate is searched.
    orbit : Maneuver, optional
        A converged :func:`periodic_orbit` of this robot with the rates
        ``theta_dot0``; default: designed here.  With ``duration="auto"`` also an orbit with
        spare terms (:func:`~tripend_pin.design.spare.spare_design`), whose rates are taken.

    objective : {"effort", "peak"} or callable, optional
        None (default): the square design of the report.  Otherwise the design is
        re-optimised with spare series terms (:func:`~tripend_pin.design.optimal.optimize`).
    optimal : OptimalOptions, optional
        Settings of the optimisation (spare terms, basis, grid).
    bvp : BVPOptions, optional
        Solver settings (default :class:`~tripend_pin.design.bvp.BVPOptions`).
    auto : AutoOptions, optional
        Grids and machinery of the automatic design (:mod:`tripend_pin.design.auto`), used
        when an argument is ``"auto"``.
    initial : tuple (t, y, p), optional
        A starting solution (e.g. :func:`~tripend_pin.design.continuation.reversed_mesh` of an
        entry, mirrored): solved from it directly instead of by continuation from the orbit
        (which is then needed only for its rates).

    Returns
    -------
    Maneuver
        Orbit's final state to upright at rest.

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum, or ``orbit`` is not a converged periodic
        manoeuvre of this robot starting upright with the rates ``theta_dot0``.
    ParameterError
        ``duration`` not > 0.
    ShapeError, NonFiniteError
        Bad ``theta_dot0``.
    DesignError
        The continuation stalled or the final BVP did not converge.
    """
    return _optimised(_from_orbit(robot, duration, theta_dot0, "defuse", orbit, bvp, auto, initial), objective,
                      optimal)


def entry(robot: CartPendulum, duration: float | str = DEFAULT_DURATIONS["entry"],
          theta_dot0: Sequence[float] | np.ndarray | str | None = None, orbit: Maneuver | None = None, *,
          objective: Objective | None = None, optimal: OptimalOptions | None = None,
          bvp: BVPOptions | None = None, auto: AutoOptions | None = None,
          initial: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Maneuver:
    """From upright at rest to the orbit's initial state (upright, rates ``theta_dot0``); the top link turns once.

    The links start at ``-2 pi`` turns (the same upright pose) so that the end
    state is exactly the orbit's start.  Designed by continuation from
    :func:`periodic_orbit`; ``orbit`` as in :func:`defuse`.

    Parameters
    ----------
    robot : CartPendulum
        Model the manoeuvre is designed on.
    duration : float or "auto", optional
        T [s] (default ``DEFAULT_DURATIONS["entry"]``, 1.5); ``"auto"``: searched.
    theta_dot0 : array_like, shape (n_links,), or "auto", optional
        Link rates of the orbit [rad/s] (default :func:`default_rates`); ``"auto"``
        (without ``orbit``): the orbit's top-link rate is searched.
    orbit : Maneuver, optional
        A converged :func:`periodic_orbit` of this robot with the rates
        ``theta_dot0``; default: designed here.  With ``duration="auto"`` also an orbit with
        spare terms (:func:`~tripend_pin.design.spare.spare_design`), whose rates are taken.

    objective : {"effort", "peak"} or callable, optional
        None (default): the square design of the report.  Otherwise the design is
        re-optimised with spare series terms (:func:`~tripend_pin.design.optimal.optimize`).
    optimal : OptimalOptions, optional
        Settings of the optimisation (spare terms, basis, grid).
    bvp : BVPOptions, optional
        Solver settings (default :class:`~tripend_pin.design.bvp.BVPOptions`).
    auto : AutoOptions, optional
        Grids and machinery of the automatic design (:mod:`tripend_pin.design.auto`), used
        when an argument is ``"auto"``.
    initial : tuple (t, y, p), optional
        A starting solution (e.g. the mirrored :func:`~tripend_pin.design.continuation.reversed_mesh`
        of a defuse): solved from it directly instead of by continuation from the orbit.

    Returns
    -------
    Maneuver
        Upright at rest to the orbit's initial state.

    Raises
    ------
    ArgumentError, ParameterError, ShapeError, NonFiniteError, DesignError
        As :func:`defuse`.
    """
    return _optimised(_from_orbit(robot, duration, theta_dot0, "entry", orbit, bvp, auto, initial), objective,
                      optimal)


# ---------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class ManeuverSpec:
    """One entry of the manoeuvre catalogue :data:`MANEUVERS`.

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


#: The report's manoeuvres by name (read-only): what the CLI, :func:`~tripend_pin.design.search.search`
#: and the robustness study design.
MANEUVERS: Mapping[str, ManeuverSpec] = MappingProxyType({spec.name: spec for spec in (
    ManeuverSpec("periodic", periodic_orbit, DEFAULT_DURATIONS["periodic"],
                 ("theta_dot0", "turns", "guess", "objective", "optimal", "bvp", "auto")),
    ManeuverSpec("swing_up", swing_up, DEFAULT_DURATIONS["swing_up"],
                 ("directions", "guess", "objective", "optimal", "bvp", "auto", "initial")),
    ManeuverSpec("swing_down", swing_down, DEFAULT_DURATIONS["swing_down"],
                 ("directions", "guess", "objective", "optimal", "bvp", "auto", "initial")),
    ManeuverSpec("entry", entry, DEFAULT_DURATIONS["entry"],
                 ("theta_dot0", "orbit", "objective", "optimal", "bvp", "auto", "initial")),
    ManeuverSpec("defuse", defuse, DEFAULT_DURATIONS["defuse"],
                 ("theta_dot0", "orbit", "objective", "optimal", "bvp", "auto", "initial")),
)})
