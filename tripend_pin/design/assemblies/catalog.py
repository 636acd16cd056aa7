"""The report's manoeuvres (section 2.3): the manoeuvre catalogue users call.

Each function designs its manoeuvre at the arguments given (the boundary value
problems of :mod:`~tripend_pin.design.problems.maneuvers`); an ``"auto"``
argument is searched instead (:func:`~tripend_pin.design.search.auto.find`).
Called with the catalogue's defaults on a robot where they do not converge (another
robot than the bundled one), a function falls back to the automatic search of its
duration, so that any robot is designed without extra arguments; every
:class:`~tripend_pin.errors.DesignError` says what to try next.
Defaults were chosen by :func:`tripend_pin.design.search.search`
on the default robot; docs/design.md explains the choice and the measured numbers.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import Any, cast

import numpy as np

from ..._validate import as_vector
from ...errors import ArgumentError, DesignError
from ...model import CartPendulum, check_robot
from ..problems.defaults import DEFAULT_DURATIONS, default_turns
from ..problems.maneuvers import (
    DESIGNS,
    ManeuverSpec,
    check_orbit,
    design_defuse,
    design_entry,
    design_periodic,
    design_swing_down,
    design_swing_up,
    optimised,
    orbit_rates,
)
from ..results.maneuver import Maneuver
from ..search.auto import find
from ..search.options import AUTO, AutoOptions, is_auto
from ..solvers.bvp_problem import BVPOptions
from ..solvers.optimal import Objective, OptimalOptions

__all__ = ["periodic_orbit", "swing_up", "swing_down", "entry", "defuse", "MANEUVERS"]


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
        return optimised(_auto(robot, "periodic", {"duration": period, "theta_dot0": theta_dot0, "guess": guess},
                                auto), objective, optimal)
    defaults = (_same(period, DEFAULT_DURATIONS["periodic"]) and theta_dot0 is None and turns is None
                and _same(guess, 0.01))
    return _or_searched(robot, "periodic", defaults, {"duration": AUTO, "theta_dot0": AUTO, "guess": guess},
                        lambda: design_periodic(robot, cast(float, period), cast(Any, theta_dot0), turns,
                                                cast(Any, guess), objective=objective, optimal=optimal, bvp=bvp),
                        auto, objective, optimal)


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
        return optimised(_auto(robot, "swing_up", {"duration": duration, "directions": directions, "guess": guess},
                                auto), objective, optimal)
    defaults = (_same(duration, DEFAULT_DURATIONS["swing_up"]) and directions is None and _same(guess, 0.01)
                and initial is None)
    return _or_searched(robot, "swing_up", defaults, {"duration": AUTO, "directions": directions, "guess": guess},
                        lambda: design_swing_up(robot, cast(float, duration), cast(Any, directions),
                                                cast(Any, guess), objective=objective, optimal=optimal, bvp=bvp,
                                                initial=initial),
                        auto, objective, optimal)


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
        return optimised(_auto(robot, "swing_down", {"duration": duration, "directions": directions,
                                                      "guess": guess}, auto), objective, optimal)
    defaults = (_same(duration, DEFAULT_DURATIONS["swing_down"]) and directions is None and _same(guess, 0.01)
                and initial is None)
    return _or_searched(robot, "swing_down", defaults, {"duration": AUTO, "directions": directions, "guess": guess},
                        lambda: design_swing_down(robot, cast(float, duration), cast(Any, directions),
                                                  cast(Any, guess), objective=objective, optimal=optimal, bvp=bvp,
                                                  initial=initial),
                        auto, objective, optimal)


def _auto(robot: CartPendulum, kind: str, fixed: dict[str, Any], auto: AutoOptions | None) -> Maneuver:
    """The best design of the automatic search (:func:`~tripend_pin.design.search.auto.find`)."""
    return find(robot, kind, fixed, auto).maneuver


#: What to try when a design at explicit arguments does not converge (the end of the error message).
NEXT_TRY = {
    "periodic": "try period='auto' and theta_dot0='auto' (the automatic search), another period or guess",
    "swing_up": "try duration='auto' (with directions='auto'), another duration, guess or directions",
    "swing_down": "try duration='auto' (with directions='auto'), another duration, guess or directions",
    "entry": "try duration='auto' (the automatic search), another duration, or an orbit of periodic_orbit(robot, "
             "'auto', 'auto')",
    "defuse": "try duration='auto' (the automatic search), another duration, or an orbit of periodic_orbit(robot, "
              "'auto', 'auto')",
}


def _same(value: Any, default: float) -> bool:
    """``value`` is the plain number ``default`` (an argument left at the catalogue's default)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and float(value) == default


def _or_searched(robot: CartPendulum, kind: str, defaults: bool, searched: dict[str, Any],
                 explicit: Callable[[], Maneuver], auto: AutoOptions | None, objective: Objective | None,
                 optimal: OptimalOptions | None) -> Maneuver:
    """``explicit()``; when it does not converge at the catalogue's defaults, the automatic search of ``searched``.

    Away from the defaults (arguments the user chose) the error is raised with what to try next.
    """
    try:
        return explicit()
    except DesignError as exc:
        if not defaults:
            raise DesignError(f"{exc}; {NEXT_TRY[kind]}", result=exc.result) from exc
        first = exc
    try:
        return optimised(_auto(robot, kind, searched, auto), objective, optimal)
    except DesignError as exc:
        raise DesignError(f"{kind} at the catalogue's defaults did not converge ({first}), and then {exc}",
                          result=exc.result) from exc


def _from_orbit(robot: CartPendulum, duration: float | str, theta_dot0: Sequence[float] | np.ndarray | str | None,
                kind: str, orbit: Maneuver | None, bvp: BVPOptions | None, auto: AutoOptions | None,
                initial: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Maneuver:
    """Entry or defuse: searched when ``duration`` or ``theta_dot0`` is ``"auto"``, else continued from the orbit."""
    check_robot(robot)
    if is_auto(duration) or is_auto(theta_dot0):
        if orbit is not None and is_auto(theta_dot0):
            raise ArgumentError("theta_dot0='auto' searches the orbit's rate: pass no orbit with it")
        if orbit is not None:  # the orbit's own rates unless given
            rates = (np.asarray(orbit.state(0.0)[robot.nq + 1:], float) if theta_dot0 is None
                     and isinstance(orbit, Maneuver) else orbit_rates(robot, theta_dot0))
            orbit = check_orbit(robot, orbit, rates, square=False)
        return _auto(robot, kind, {"duration": duration, "theta_dot0": theta_dot0, "orbit": orbit}, auto)
    designer = design_entry if kind == "entry" else design_defuse
    defaults = _same(duration, DEFAULT_DURATIONS[kind]) and initial is None
    return _or_searched(robot, kind, defaults, {"duration": AUTO, "theta_dot0": theta_dot0, "orbit": orbit},
                        lambda: designer(robot, cast(float, duration), cast(Any, theta_dot0), orbit, bvp=bvp,
                                         initial=initial), auto, None, None)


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
    return optimised(_from_orbit(robot, duration, theta_dot0, "defuse", orbit, bvp, auto, initial), objective,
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
    return optimised(_from_orbit(robot, duration, theta_dot0, "entry", orbit, bvp, auto, initial), objective,
                      optimal)


#: The report's manoeuvres by name (read-only), ``"auto"`` arguments included: what the CLI and the
#: robustness study design (the scans design :data:`~tripend_pin.design.problems.maneuvers.DESIGNS`).
_FUNCTIONS: dict[str, Callable[..., Maneuver]] = {
    "periodic": periodic_orbit, "swing_up": swing_up, "swing_down": swing_down, "entry": entry, "defuse": defuse}
MANEUVERS: Mapping[str, ManeuverSpec] = MappingProxyType({
    name: dataclasses.replace(spec, function=_FUNCTIONS[name], options=(*spec.options, "auto"))
    for name, spec in DESIGNS.items()
})
