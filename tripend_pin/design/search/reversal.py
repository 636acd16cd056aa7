"""The opposite manoeuvre from a design's time reversal: swing-down from swing-up, defuse from entry.

Two symmetries of the frictionless dynamics (:func:`~tripend_pin.design.continuation.reversed_mesh`):
time reversal maps a swing-up onto the swing-down with the same turning directions, and time
reversal combined with the mirror ``eta -> -eta, x_c -> -x_c`` maps an entry onto the defuse of
the same orbit.  With the robots' small joint damping the reversal is not a solution any more
but a close starting point: :func:`reversed_design` solves the opposite manoeuvre's boundary
value problem from it, by collocation for a square design (``2 n`` coefficients) and by
least-norm multiple-shooting Newton (:func:`~tripend_pin.design.bvp.shooting_newton`) for a
design with spare terms.  The automatic sequence (:func:`~tripend_pin.design.sequence.auto_phases`)
tries it before the opposite manoeuvre's own grid.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from ...errors import ArgumentError, DesignError
from ...model import CartPendulum, check_robot
from ..problems.maneuvers import DESIGNS
from ..results.maneuver import Maneuver
from ..results.series import CartSeries
from ..solvers.bvp_problem import BVPProblem
from ..solvers.continuation import reversed_mesh
from ..solvers.least_norm import least_norm_shooting
from ..solvers.shooting import dense_reference, shooting_newton, shooting_nodes
from .cache import cache_dir, read_design
from .candidates import SEARCH_BVP, AutoResult, SearchOutcome
from .engine import cached_candidate, candidate_key, record_candidate
from .options import AutoOptions

__all__ = ["REVERSED", "reversed_design", "reversed_spare"]


#: The manoeuvre each kind's time reversal gives, and whether it is mirrored too.
REVERSED = {"swing_up": ("swing_down", False), "swing_down": ("swing_up", False),
            "entry": ("defuse", True), "defuse": ("entry", True)}


def reversed_spare(seed: Maneuver, kind: str, mirror: bool, segment: float = 0.25) -> Maneuver:
    """The opposite manoeuvre of a design with any number of coefficients, by least-norm shooting Newton.

    The boundary states are the seed's, reversed (and mirrored): exact, since the maps take
    boundary conditions onto boundary conditions.  The interior node states and the
    coefficients start at the reversal and are corrected by the smallest steps that meet
    the shooting equations (:func:`~tripend_pin.design.least_norm.least_norm_shooting`, then
    a Newton polish to 1e-11 at the integration tolerance 1e-12).

    Parameters
    ----------
    seed : Maneuver
        A converged design whose cart starts and ends at rest at ``x_c = 0``.
    kind : str
        Name of the result (the opposite manoeuvre).
    mirror : bool
        Reflect it too (entry <-> defuse).
    segment : float, optional
        Largest shooting segment [s] (default 0.25).

    Returns
    -------
    Maneuver
        The opposite manoeuvre (same series basis and size, same duration).

    Raises
    ------
    ArgumentError
        ``seed`` is not a Maneuver whose cart rests at 0 at both ends.
    DesignError
        The iteration did not meet the shooting equations to 1e-9 (``.result`` is the
        last iterate's manoeuvre).
    """
    robot = seed.robot
    n = robot.n_links
    T = seed.duration
    nodes = shooting_nodes(T, segment)
    _, y, p = reversed_mesh(seed, nodes.size, mirror=mirror)  # sampled at the nodes themselves
    series = CartSeries(seed.series.basis, T, seed.series.n_params)
    ya, yb = y[:, 0].copy(), y[:, -1].copy()
    prob = BVPProblem(robot, series, ya, yb)
    o = (nodes.size - 2) * 2 * n
    z0 = np.concatenate([y[:, 1:-1].T.ravel(), p])
    scale = np.r_[np.ones(o), 1.0 / series.omegas[-p.size:] ** 2]  # least-norm in the acceleration amplitudes
    z, residual, steps = least_norm_shooting(prob, nodes, z0, scale)
    iterations = 0
    if residual < 1e-6:
        z, residual, iterations = shooting_newton(prob, nodes, z, tol=1e-11, max_iter=4)
    p_new = np.asarray(z[o:], float)
    success = bool(residual < 1e-9 and np.all(np.isfinite(p_new)))
    t_grid = np.linspace(0.0, T, max(int(np.ceil(T / 1e-3)) + 1, 3))
    y_grid, gap = dense_reference(prob, p_new, t_grid, success, nodes,
                                  [ya] + [z[i * 2 * n:(i + 1) * 2 * n] for i in range(nodes.size - 2)])
    settings = {"duration": T, "eta0": ya[:n].tolist(), "eta_dot0": ya[n:].tolist(), "eta_T": yb[:n].tolist(),
                "eta_dot_T": yb[n:].tolist(), "cart": [0.0, 0.0, 0.0, 0.0], "basis": series.basis,
                "n_params": series.n_params, "method": "reversal", "reversed_from": seed.name, "mirror": mirror}
    stats = {"shooting_residual": residual, "iterations": steps, "polish_iterations": iterations,
             "segments": nodes.size - 1,
             "two_sided_gap": gap}
    message = "converged" if success else f"shooting residual {residual:.3g} after {steps} steps"
    man = Maneuver(robot, series, p_new, t_grid, y_grid.T, settings=settings, stats=stats, success=success,
                   status=0 if success else 1, message=message, periodic=False, name=kind)
    if not success:
        raise DesignError(f"{kind} from the time reversal of {seed.name!r} did not converge: {message}", result=man)
    return man


def reversed_design(robot: CartPendulum, source: AutoResult, options: AutoOptions | None = None) -> AutoResult | None:
    """The opposite manoeuvre of a found one, started from its time reversal (same duration, directions, orbit).

    A square source (``2 n`` coefficients) gives a square design solved by collocation from
    the reversal (the catalogue function with ``initial=``); a source with spare terms (a
    re-design under the limits) gives a design with as many terms, by :func:`reversed_spare`.
    Cached like a grid point.

    Parameters
    ----------
    robot : CartPendulum
        The robot.
    source : AutoResult
        A found swing-up, swing-down, entry or defuse (see :data:`REVERSED`).
    options : AutoOptions, optional
        Cache and verification (``verify``).

    Returns
    -------
    AutoResult or None
        The opposite manoeuvre when it converged and is feasible (its ``outcome`` holds just
        its candidate), else None.

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, ``source`` not the AutoResult of one of those kinds.
    """
    check_robot(robot)
    opts = AutoOptions() if options is None else options
    if not isinstance(source, AutoResult) or source.candidate.kind not in REVERSED:
        raise ArgumentError(f"source must be the AutoResult of one of {tuple(REVERSED)}")
    kind, mirror = REVERSED[source.candidate.kind]
    seed = source.maneuver
    c = dataclasses.replace(source.candidate, kind=kind, guess=None, success=False, feasible=False, p=(),
                            stretched_from=None, cached=False)
    extra = {"reversed_from": [float(v) for v in seed.p]}
    known = cached_candidate(robot, c, opts.verify, opts.cache, extra)
    m: Maneuver | None = None
    if known is None:
        args: dict[str, Any] = {"directions": c.directions} if c.directions is not None else {}
        if c.orbit is not None:
            args["theta_dot0"] = list(c.orbit[1])
        t0 = time.perf_counter()
        found: Maneuver | DesignError
        try:
            if seed.p.size == 2 * robot.n_links:
                found = DESIGNS[kind].design(robot, seed.duration, initial=reversed_mesh(seed, mirror=mirror),
                                               bvp=SEARCH_BVP, **args)
            else:
                found = reversed_spare(seed, kind, mirror, min(0.25, float(seed.settings.get("segment", 0.25))))
        except DesignError as exc:
            found = exc
        known = record_candidate(robot, c, found, opts.verify, opts.cache, time.perf_counter() - t0, extra)
        m = found if isinstance(found, Maneuver) else None
    if not known.feasible:
        return None
    if m is None:
        m = read_design(cache_dir(opts.cache), candidate_key(robot, c, extra), robot)
        if m is None:  # the record without its design (removed by hand): design it again
            return reversed_design(robot, source, dataclasses.replace(opts, cache=False))
    known = dataclasses.replace(known, message=f"time reversal of the {source.candidate.kind}; {known.message}")
    return AutoResult(m, known, SearchOutcome([known]))
