"""The settings and the candidate scan of the equilibrium transitions.

:class:`TransitionOptions` holds the settings of :func:`~tripend_pin.design.transitions.transition`
and of the catalogue; :func:`scan` designs candidates ``(duration, directions, seed)`` in
order and chooses among them (the one place that does: it can be replaced by the shared
automatic-design engine); :func:`boundary_error` is the forward-integration check
(:meth:`Maneuver.verify`) a design must pass.

*Amplification gate.*  A converged candidate carries ``stats["amplification"]``
(:func:`~tripend_pin.design.least_norm.amplification`: the largest growth of a state error
from a shooting node to the end).  A forward integration in double precision misses the
goal by roughly 1e-16 to 1e-15 times it, so a candidate with an amplification above
:attr:`TransitionOptions.max_amplification` cannot pass the 1e-6 check: it is not
integrated (the Radau run costs more than the design) and counts as not exact.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable
from typing import Any

from ..._validate import as_count, positive
from ...errors import ArgumentError, DesignError, ParameterError
from ..results.maneuver import Maneuver
from .candidates import check_settings

__all__ = ["TransitionOptions", "scan", "boundary_error"]


#: One candidate of :func:`scan`: duration [s], turning directions, seed (a design or None).
Seeded = tuple[float, tuple[int, ...], Any]


@dataclasses.dataclass(frozen=True)
class TransitionOptions:
    """Settings of :func:`~tripend_pin.design.transitions.transition` and of the catalogue (validated on construction).

    Attributes
    ----------
    durations : tuple of float
        First scan: durations [s] tried in this order when ``duration=None``, for the bundled
        robot: they are scaled by :func:`~tripend_pin.design.auto.time_scale` (``sqrt`` of the
        chain length's ratio).
    max_direction_sets : int
        First scan: turning-direction sets tried per duration when ``directions=None`` (the
        default directions first, then those that differ from them in the fewest links;
        mirror images left out, see ``mirror``), >= 1.
    spare : int
        Cosine coefficients beyond the square design's ``2 n``, >= 0.
    segment : float
        Largest multiple-shooting segment [s].
    tol : float
        Shooting residual (max norm) at which the Levenberg-Marquardt iteration stops.
    max_iter : int
        Gauss-Newton / Levenberg-Marquardt steps at most, >= 1.
    stall_iter : int
        Steps after which a residual still above 1e-4 abandons the candidate, >= 1.
    rtol : float
        Integration tolerance of the iteration near the solution.
    coarse_rtol : float
        Integration tolerance of the first steps, far from the solution (tightened to ``rtol``
        as the residual falls: :func:`~tripend_pin.design.least_norm.least_norm_solve`).
    polish_rtol : float
        Integration tolerance of the final chord steps (DOP853, >= 2.3e-14, its floor): the
        precision of the coefficients, which the forward integration magnifies.
    stop_at_feasible : bool
        Scan: stop at the first feasible exact design (default) instead of trying every candidate.
    optimize : bool
        When no candidate is feasible, re-optimise the best one for least effort within the
        limits (:func:`~tripend_pin.design.optimal.optimize`, spare terms; default True).
    extra_durations : tuple of float
        Second scan [s] (scaled as ``durations``), every duration with each of up to
        ``extra_direction_sets`` direction sets (duration-major), run only when the first found
        no feasible design that passes ``max_boundary_error`` and ``directions`` is not given
        (with a given ``duration``: that duration with ``extra_direction_sets`` sets);
        candidates of the first scan are not repeated; empty: no second scan (unless
        ``duration`` is given).  Full turns of the links that stay upright take the hard transitions
        between the upright equilibria through less unstable poses.
    extra_direction_sets : int
        Direction sets of the second scan, >= 1 (9 covers every set of three links but their
        mirror images).
    max_boundary_error : float
        A feasible design is accepted by the scan only when the forward integration of its
        feedforward (:meth:`Maneuver.verify`) meets the goal to this (default 1e-6); otherwise
        the scan goes on to the next candidate (and keeps the most exact one if none passes).
    max_amplification : float
        Candidates whose amplification exceeds this are not integrated forward (they cannot
        pass ``max_boundary_error``; default 5e9, where the misses observed are 1e-6 to 1e-5).
    mirror : bool
        Leave out the mirror image ``-d`` of a direction set ``d`` when the robot is mirror
        symmetric (:func:`~tripend_pin.design.transitions.mirror_symmetric`; default True).

    Raises
    ------
    ParameterError
        A count, duration or tolerance out of range.
    """

    durations: tuple[float, ...] = (2.4, 2.0, 2.8)
    max_direction_sets: int = 1
    spare: int = 6
    segment: float = 0.25
    tol: float = 1e-10
    max_iter: int = 40
    stall_iter: int = 20
    rtol: float = 1e-9
    coarse_rtol: float = 1e-6
    polish_rtol: float = 3e-14
    stop_at_feasible: bool = True
    optimize: bool = True
    extra_durations: tuple[float, ...] = (2.2, 2.0, 1.8, 2.4, 2.6, 1.6, 2.8, 3.0, 1.4, 3.2)
    extra_direction_sets: int = 9
    max_boundary_error: float = 1e-6
    max_amplification: float = 5e9
    mirror: bool = True

    def __post_init__(self) -> None:
        durations = tuple(positive("durations", d) for d in self.durations)
        if not durations:
            raise ParameterError("durations must not be empty")
        object.__setattr__(self, "durations", durations)
        object.__setattr__(self, "max_direction_sets", as_count("max_direction_sets", self.max_direction_sets, 1))
        object.__setattr__(self, "spare", as_count("spare", self.spare, 0))
        object.__setattr__(self, "segment", positive("segment", self.segment))
        object.__setattr__(self, "tol", positive("tol", self.tol))
        object.__setattr__(self, "max_iter", as_count("max_iter", self.max_iter, 1))
        object.__setattr__(self, "stall_iter", as_count("stall_iter", self.stall_iter, 1))
        object.__setattr__(self, "rtol", positive("rtol", self.rtol))
        object.__setattr__(self, "coarse_rtol", positive("coarse_rtol", self.coarse_rtol))
        polish = positive("polish_rtol", self.polish_rtol)
        if polish < 2.3e-14:
            raise ParameterError(f"polish_rtol must be >= 2.3e-14 (DOP853's floor), got {polish:g}")
        object.__setattr__(self, "polish_rtol", polish)
        object.__setattr__(self, "stop_at_feasible", bool(self.stop_at_feasible))
        object.__setattr__(self, "optimize", bool(self.optimize))
        object.__setattr__(self, "extra_durations", tuple(positive("extra_durations", d) for d in self.extra_durations))
        object.__setattr__(self, "extra_direction_sets",
                           as_count("extra_direction_sets", self.extra_direction_sets, 1))
        object.__setattr__(self, "max_boundary_error", positive("max_boundary_error", self.max_boundary_error))
        object.__setattr__(self, "max_amplification", positive("max_amplification", self.max_amplification))
        object.__setattr__(self, "mirror", bool(self.mirror))


def boundary_error(m: Maneuver) -> float:
    """:meth:`Maneuver.verify`'s end-state error of ``m``, computed once and kept in ``m.stats["boundary_error"]``.

    Parameters
    ----------
    m : Maneuver
        A design.

    Returns
    -------
    float
        Largest end-state error of the forward integration (the automatic design's check,
        :func:`~tripend_pin.design.search.candidates.check_settings`) [mixed SI units].

    Raises
    ------
    ArgumentError
        ``m`` not a Maneuver.
    """
    if not isinstance(m, Maneuver):
        raise ArgumentError(f"m must be a Maneuver, got {type(m).__name__}")
    err = m.stats.get("boundary_error")
    if not isinstance(err, float) or not math.isfinite(err):
        err = float(m.verify(**check_settings(m)).boundary_error)
        m.stats["boundary_error"] = err
    return err


def _amplification(m: Maneuver) -> float:
    value = m.stats.get("amplification")
    return float(value) if isinstance(value, (int, float)) and math.isfinite(value) else math.inf


def scan(candidates: Iterable[Seeded], designer: Callable[[float, tuple[int, ...], Any], Maneuver], *,
         stop_at_feasible: bool = True, max_boundary_error: float = 1e-6,
         max_amplification: float = math.inf) -> tuple[Maneuver | None, list[dict[str, Any]]]:
    """Design the candidates ``(duration, directions, seed)`` in order; keep the best.

    A feasible candidate whose amplification (``stats["amplification"]``, inf when unknown
    counts as small enough) is at most ``max_amplification`` is checked by forward integration
    (:func:`boundary_error`); it is *exact* when that error is at most ``max_boundary_error``,
    and the scan stops (``stop_at_feasible``) at the first feasible exact one.  The ranking:
    feasible first, then exact, then (among feasible inexact ones) the smaller boundary error
    and amplification, (among infeasible ones) the smaller peak acceleration, then the shorter
    duration.

    Parameters
    ----------
    candidates : iterable of (float, tuple of int, object)
        Duration [s], turning directions, seed passed on to ``designer``.
    designer : callable
        ``designer(duration, directions, seed) -> Maneuver``; raises DesignError when it does
        not converge.
    stop_at_feasible : bool, optional
        Stop at the first feasible exact design (default True).
    max_boundary_error : float, optional
        Exactness threshold of the forward integration (default 1e-6).
    max_amplification : float, optional
        Candidates above it are not integrated forward (default inf: every feasible one is).

    Returns
    -------
    best : Maneuver or None
        None when no candidate converged.
    log : list of dict
        One entry per candidate tried (duration, directions, success, and for converged ones
        feasible, boundary_error (NaN when not integrated), amplification, peak_acceleration,
        violations).
    """
    best: tuple[tuple[bool, bool, float, float, float], Maneuver] | None = None
    log: list[dict[str, Any]] = []
    for T, d, seed in candidates:
        if best is not None and not best[0][0] and not best[0][1] and stop_at_feasible:
            break
        try:
            m = designer(T, d, seed)
        except DesignError as exc:
            log.append({"duration": T, "directions": list(d), "success": False, "message": str(exc)[:200]})
            continue
        feas = m.feasibility()
        amp = _amplification(m)
        checked = feas.ok and (amp <= max_amplification or math.isinf(amp) and "amplification" not in m.stats)
        err = boundary_error(m) if checked else m.stats.get("boundary_error", math.nan)
        err = float(err) if isinstance(err, float) else math.nan
        exact = bool(err <= max_boundary_error)
        log.append({"duration": T, "directions": list(d), "success": True, "feasible": feas.ok,
                    "boundary_error": err, "amplification": amp, "peak_acceleration": feas.peak_acceleration,
                    "violations": feas.violations})
        if feas.ok and not exact:
            key = (False, True, err if math.isfinite(err) else math.inf, amp, T)
        else:
            key = (not feas.ok, not exact, feas.peak_acceleration, 0.0, T)
        if best is None or key < best[0]:
            best = (key, m)
    return (None if best is None else best[1]), log
