"""Candidates of a search and how they rank: feasibility first, then utilisation, then duration.

A :class:`Candidate` is one grid point and what its design achieved;
:class:`SearchOutcome` ranks them (:attr:`SearchOutcome.ranked`).
:func:`exactness` decides whether a design meets its end state (one-sided, or
two-sided for manoeuvres too unstable for a forward integration), :func:`assess`
fills a candidate in, :func:`find_error` says why a search found nothing and what
to try next, :class:`AutoResult` is what the automatic design returns.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from ...errors import ArgumentError, DesignError
from ...model import CartPendulum, check_robot
from ...native import engine_for
from ..results.maneuver import Maneuver
from ..solvers.bvp_problem import BVPOptions
from ..solvers.least_norm import maneuver_amplification

__all__ = ["AutoResult", "find_error", "Candidate", "SearchOutcome", "KINDS", "SEARCH_BVP", "orbit_spec", "assess",
           "exactness", "TWO_SIDED_AMPLIFICATION", "CHECK", "EXTENDED_CHECK", "check_settings"]


@dataclass(frozen=True)
class AutoResult:
    """What an automatic design found.

    Attributes
    ----------
    maneuver : Maneuver
        The best design.
    candidate : Candidate
        Its grid point.
    outcome : SearchOutcome
        The whole grid.
    """

    maneuver: Maneuver
    candidate: Candidate
    outcome: SearchOutcome


def find_error(robot: CartPendulum, kind: str, outcome: SearchOutcome) -> DesignError:
    """The error of a search without a feasible design: it names the binding limit and the best design.

    When the best converged design is within the limits, its forward integration failed the
    check (:func:`~tripend_pin.design.search.exactness`), and the message says so instead.

    Parameters
    ----------
    robot : CartPendulum
        The robot searched.
    kind : str
        The manoeuvre.
    outcome : SearchOutcome
        The search.

    Returns
    -------
    DesignError
        To raise; ``.result`` is the best converged :class:`Candidate` (None if none converged).

    Raises
    ------
    ArgumentError
        ``robot`` is not a CartPendulum.
    """
    check_robot(robot)
    ranked = outcome.ranked
    n = len(outcome.results)
    if not ranked:
        first = outcome.results[0].message if outcome.results else ""
        return DesignError(f"automatic design of {kind!r}: none of the {n} grid points converged "
                           f"(durations {sorted({c.duration for c in outcome.results})}; first message: {first}); "
                           f"{NEXT_GRID}")
    c = ranked[0]
    lim = robot.parameters
    value = {"u_max": c.peak_acceleration, "f_max": c.peak_force}.get(c.binding)
    limit = getattr(lim, c.binding) if c.binding else float("nan")
    what = (f"{c.binding} = {limit:g} binds (best design reaches {value:.3g})" if value is not None
            else f"{c.binding} = {limit:g} binds ({c.utilisation:.3g} x the limit)")
    if c.utilisation <= 1.0 and c.boundary_error > 1e-6:  # within the limits: the forward integration failed
        two = "" if np.isnan(c.junction_error) else f", two-sided junction error {c.junction_error:.2g} > 1e-6"
        what = (f"the best design within the limits is not confirmed by forward integration (boundary error "
                f"{c.boundary_error:.2g} > 1e-6{two})")
    return DesignError(f"automatic design of {kind!r}: no feasible design among {n} grid points "
                       f"({len(ranked)} converged); {what}; best: duration {c.duration:g} s, "
                       f"utilisation {c.utilisation:.3g}, {c.message}; {NEXT_GRID}", result=c)

KINDS = ("periodic", "swing_up", "swing_down", "entry", "defuse")

#: What to try when the automatic design finds nothing (the end of its error messages).
NEXT_GRID = ("try a wider grid (AutoOptions(duration_factors=..., rate_factors=...) or durations=...), "
             "enough=None to search the whole grid, or check the robot's limits (u_max, f_max, v_max, x_max)")

#: Solver settings of every grid point: a smaller mesh limit than the default, so that
#: a grid point that does not converge fails in about a second instead of twenty.
SEARCH_BVP = BVPOptions(max_nodes=5000)


@dataclass(frozen=True)
class Candidate:
    """One grid point of a search and what its design gave.

    Attributes
    ----------
    kind : str
        Manoeuvre kind (one of :data:`KINDS`).
    duration : float
        Duration (period) [s].
    guess : float or None
        Initial guess of all free parameters (None: the kind takes none, entry and defuse).
    directions : tuple of float or None
        Turning directions (swing manoeuvres only).
    success : bool
        The BVP converged.
    feasible : bool
        Converged and within all limits.
    p : tuple of float
        Free series parameters of the design (empty when it did not converge).
    peak_acceleration, peak_force, boundary_error : float
        Peak ``|u|`` [m/s^2], peak ``|F|`` [N] and the verification's end-state
        error (NaN unless ``verify`` and within the limits); NaN when the design did not converge.
    message : str
        Limit violations, else the solver message or the error.
    rate : float or None
        Top link's rate of the orbit [rad/s] (orbit, entry and defuse), else None.
    utilisation : float
        :attr:`Feasibility.utilisation` of the design (NaN when it did not converge).
    binding : str
        The limit with the largest ratio (``"u_max"``, ``"f_max"``, ``"v_max"``, ``"x_max"``), or "".
    seconds : float
        Design time [s] (of the run that made it, when read from the cache).
    cached : bool
        Read from the disk cache.
    orbit : tuple or None
        Entry and defuse: the orbit continued from, ``(period, rates, turns, p)``.
    stretched_from : float or None
        Reached by stretching the converged design of this duration
        (:func:`stretch_search`), not designed from scratch.
    junction_error : float
        The two-sided check's error where the forward and the backward integration meet
        (:func:`exactness`), NaN unless the design needed it.
    """

    kind: str
    duration: float
    guess: float | None
    directions: tuple[float, ...] | None
    success: bool
    feasible: bool
    p: tuple[float, ...] = ()
    peak_acceleration: float = float("nan")
    peak_force: float = float("nan")
    boundary_error: float = float("nan")
    message: str = ""
    rate: float | None = None
    utilisation: float = float("nan")
    binding: str = ""
    seconds: float = float("nan")
    cached: bool = False
    orbit: tuple[Any, ...] | None = None
    stretched_from: float | None = None
    junction_error: float = float("nan")

    @property
    def two_sided(self) -> bool:
        """Feasible, but confirmed only by the two-sided check (:func:`exactness`)."""
        return self.feasible and not np.isnan(self.junction_error)

    @property
    def rank_key(self) -> tuple[bool, bool, bool, float, float]:
        """Sort key: feasible first (confirmed one-sided before two-sided), then converged, utilisation, duration."""
        u = self.utilisation if np.isfinite(self.utilisation) else np.inf
        return (not self.feasible, not self.success, self.two_sided, u, self.duration)


@dataclass(frozen=True)
class SearchOutcome:
    """All grid points (``results``, in grid order) and the candidates ranked (``ranked``).

    Attributes
    ----------
    results : list of Candidate
        Every grid point, in grid order (durations x guesses x directions x rates).
    seconds : float
        Wall time of the search [s].
    skipped : int
        Grid points not run because an earlier wave was good enough (``search(..., enough=)``).
    """

    results: list[Candidate] = field(default_factory=list)
    seconds: float = 0.0
    skipped: int = 0

    @property
    def ranked(self) -> list[Candidate]:
        """Converged candidates by :attr:`Candidate.rank_key`: feasible first, least utilisation first."""
        return sorted((c for c in self.results if c.success), key=lambda c: c.rank_key)

    @property
    def best(self) -> Candidate | None:
        """The feasible candidate with the smallest utilisation, if any."""
        ranked = self.ranked
        return ranked[0] if ranked and ranked[0].feasible else None


def orbit_spec(orbit: Maneuver) -> tuple[float, tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """``(period, rates, turns, p)`` of a periodic orbit: enough to design it again in a worker.

    Parameters
    ----------
    orbit : Maneuver
        A converged :func:`~tripend_pin.design.catalog.periodic_orbit`.

    Returns
    -------
    tuple
        Period [s], start rates [rad/s], turns per period, series parameters.

    Raises
    ------
    ArgumentError
        ``orbit`` is not a periodic manoeuvre.
    """
    if not isinstance(orbit, Maneuver) or not orbit.periodic:
        raise ArgumentError(f"orbit must be a periodic Maneuver, got {type(orbit).__name__}")
    s = orbit.settings
    turns = tuple(float(v) / (2.0 * np.pi) for v in np.subtract(s["eta_T"], s["eta0"]))
    return (float(orbit.duration), tuple(float(v) for v in s["eta_dot0"]), turns, tuple(float(v) for v in orbit.p))


#: Above this amplification (:func:`~tripend_pin.design.least_norm.maneuver_amplification`) a forward
#: integration in double precision misses the end state by more than 1e-6 (by 1e-16 .. 1e-15 times it)
#: whatever the design: :func:`exactness` then decides by the two-sided integration.
TWO_SIDED_AMPLIFICATION = 1e9

#: The integration of :func:`exactness` (:meth:`Maneuver.verify`) on the Pinocchio path: Radau at
#: rtol 1e-12, an implicit method independent of the design's explicit DOP853.  DOP853 in double
#: precision at rtol 1e-13 is 20-50 times faster and agrees on the triples' designs, but on the
#: quadruple's 1.132 s orbit it misses by 2.2e-4 where Radau misses by 1.2e-6 (docs/design.md "Ranking").
CHECK: Mapping[str, Any] = MappingProxyType({"method": "Radau", "rtol": 1e-12})

#: The integration of :func:`exactness` where the compiled engine serves the robot: DOP853 in extended
#: precision (64-bit mantissa) at rtol 1e-15, a thousand times below the double-precision design's
#: tolerance and round-off, so that what it reports is the design's own miss (docs/native.md).
EXTENDED_CHECK: Mapping[str, Any] = MappingProxyType({"method": "extended", "rtol": 1e-15})


def check_settings(m: Maneuver) -> Mapping[str, Any]:
    """The integration :func:`exactness` uses for ``m``: :data:`EXTENDED_CHECK`, else :data:`CHECK`.

    Parameters
    ----------
    m : Maneuver

    Returns
    -------
    Mapping
        Keyword arguments of :meth:`Maneuver.verify`.
    """
    engine = engine_for(m.robot)
    return EXTENDED_CHECK if engine is not None and engine.mantissa_bits > 53 else CHECK


def exactness(m: Maneuver) -> tuple[bool, float, float]:
    """Whether forward integration confirms a design: the one exactness check of the automatic design.

    Confirmed when :meth:`Maneuver.verify` (with :func:`check_settings`) meets the end state to
    1e-6.  When it does not and the manoeuvre's amplification exceeds
    :data:`TWO_SIDED_AMPLIFICATION` (no design could), the
    forward integration from the start and the backward one from the end must meet at half the
    duration to 1e-6 (:meth:`Maneuver.verify_two_sided`).

    Parameters
    ----------
    m : Maneuver
        A converged design.

    Returns
    -------
    confirmed : bool
    boundary_error : float
        The forward integration's end-state error.
    junction_error : float
        The two-sided check's error at the meeting time (NaN when not needed).
    """
    how = check_settings(m)
    err = m.verify(**how).boundary_error
    if err <= 1e-6 or maneuver_amplification(m) <= TWO_SIDED_AMPLIFICATION:
        return bool(err <= 1e-6), err, float("nan")
    junction = m.verify_two_sided(**how).boundary_error
    return bool(junction <= 1e-6), err, junction


def assess(c: Candidate, found: Maneuver | DesignError, verify: bool, seconds: float = float("nan")) -> Candidate:
    """The grid point ``c`` with what its design gave: converged, feasible, peaks, utilisation, boundary error.

    Parameters
    ----------
    c : Candidate
        The grid point (its kind, duration, ...).
    found : Maneuver or DesignError
        Its design, or why it failed.
    verify : bool
        Check a design within the limits by forward integration (:func:`exactness`); it is then
        feasible only when confirmed (a design beyond a limit keeps a NaN boundary error).
    seconds : float, optional
        Design time [s].

    Returns
    -------
    Candidate
        ``c`` with the results filled in.
    """
    if isinstance(found, DesignError):
        return Candidate(**{**asdict(c), "success": False, "feasible": False,
                            "message": str(found).splitlines()[0][:200], "seconds": seconds})
    feas = found.feasibility()
    # the forward integration only where it decides: a design beyond a limit is infeasible anyway (and
    # integrating its violent input at rtol 1e-12 can take longer than the design itself)
    exact, err, junction = exactness(found) if verify and feas.ok else (True, float("nan"), float("nan"))
    ok = feas.ok and exact
    if not feas.ok:
        msg = "; ".join(feas.violations)
    elif not exact:
        msg = f"boundary error {err:.2g} > 1e-6" + ("" if np.isnan(junction) else
                                                     f", two-sided junction error {junction:.2g} > 1e-6")
    else:
        msg = found.message + ("" if np.isnan(junction) else
                               f"; confirmed two-sided (junction error {junction:.2g}; boundary error {err:.2g})")
    return Candidate(**{**asdict(c), "success": True, "feasible": ok, "p": tuple(float(v) for v in found.p),
                        "peak_acceleration": feas.peak_acceleration, "peak_force": feas.peak_force,
                        "boundary_error": err, "message": msg, "utilisation": feas.utilisation,
                        "binding": feas.binding, "seconds": seconds, "junction_error": junction})
