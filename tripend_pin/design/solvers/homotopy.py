"""Parameter homotopy: carry a design from one robot to another through the robots in between.

A BVP that does not converge from a linear initial mesh on a new robot usually
does from the solution of a neighbouring robot.  :func:`continue_design` follows
the straight path ``P(lam) = (1 - lam) P_source + lam P_target`` of the link
parameters (``l, a, m, J, d``; the cart's ``m0, d0`` too), rebuilding the model
through the URDF at every step (:meth:`CartPendulum.from_parameters`), and solves
the BVP at each ``lam`` from the previous solution (:func:`~.bvp.continuation_step`).

Step control: the step in ``lam`` grows by :attr:`HomotopyOptions.grow` after a
converged step and is halved after a failed one.  Fold detection: a turning point
of the solution path in ``lam`` shows as the series parameters' rate ``|dp/dlam|``
growing without bound; a step whose secant rate exceeds
:attr:`HomotopyOptions.fold_ratio` times the previous one is treated as a failed
step (halved), and when the step shrinks below :attr:`HomotopyOptions.min_step` the
error says whether a fold was seen.  The end is designed in full at ``lam = 1``
(polished, dense) on the target robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._validate import as_count, positive
from ...errors import ArgumentError, DesignError
from ...model import CartPendulum, check_robot
from ...parameters import Parameters
from ..results.maneuver import Maneuver
from .bvp import continuation_step, design
from .bvp_problem import BVPOptions
from .continuation import solution_mesh

__all__ = ["HomotopyOptions", "continue_design", "parameter_path"]


_FIELDS = ("l", "a", "m", "J", "d")


@dataclass(frozen=True)
class HomotopyOptions:
    """Step control of :func:`continue_design` (validated on construction).

    Attributes
    ----------
    first_step : float
        Initial step in ``lam``, in (0, 1].
    min_step : float
        Smallest step before giving up, > 0.
    grow : float
        Step growth after a converged step, >= 1.
    fold_ratio : float
        A secant rate ``|dp/dlam|`` this many times the previous one marks a fold, > 1.
    tol : float
        :func:`scipy.integrate.solve_bvp` tolerance of the intermediate steps.
    max_nodes : int
        Mesh limit of the intermediate steps.
    max_steps : int
        Most steps attempted (converged or not).

    Raises
    ------
    ParameterError
        A value out of range.
    """

    first_step: float = 0.25
    min_step: float = 1.0 / 256
    grow: float = 1.5
    fold_ratio: float = 20.0
    tol: float = 2e-3
    max_nodes: int = 5000
    max_steps: int = 200

    def __post_init__(self) -> None:
        for name in ("first_step", "min_step", "tol"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        if self.first_step > 1.0:
            raise ArgumentError(f"first_step must be in (0, 1], got {self.first_step}")
        if float(self.grow) < 1.0 or float(self.fold_ratio) <= 1.0:
            raise ArgumentError(f"grow must be >= 1 and fold_ratio > 1, got {self.grow}, {self.fold_ratio}")
        object.__setattr__(self, "max_nodes", as_count("max_nodes", self.max_nodes, 3))
        object.__setattr__(self, "max_steps", as_count("max_steps", self.max_steps, 1))


def parameter_path(source: Parameters, target: Parameters, lam: float) -> Parameters:
    """The robot at ``lam`` on the straight path from ``source`` (0) to ``target`` (1).

    Parameters
    ----------
    source, target : Parameters
        End points (same number of links); limits are the target's.
    lam : float
        Path position in [0, 1].

    Returns
    -------
    Parameters
        Link and cart parameters interpolated linearly, the target's limits.

    Raises
    ------
    ArgumentError
        Not Parameters, or different numbers of links.
    """
    if not isinstance(source, Parameters) or not isinstance(target, Parameters):
        raise ArgumentError("source and target must be Parameters")
    if source.n_links != target.n_links:
        raise ArgumentError(f"a parameter homotopy needs the same number of links, got {source.n_links} "
                            f"and {target.n_links}")
    lam = float(lam)
    changes: dict[str, object] = {
        f: tuple(float(v) for v in (1 - lam) * np.asarray(getattr(source, f)) + lam * np.asarray(getattr(target, f)))
        for f in _FIELDS}
    changes.update(m0=(1 - lam) * source.m0 + lam * target.m0, d0=(1 - lam) * source.d0 + lam * target.d0)
    return target.replace(**changes)


def continue_design(maneuver: Maneuver, robot: CartPendulum, options: HomotopyOptions | None = None,
                    bvp: BVPOptions | None = None) -> Maneuver:
    """Carry ``maneuver`` (designed on another robot) to ``robot`` along the straight parameter path.

    The boundary states, duration, cart conditions and series of ``maneuver`` are kept.

    Parameters
    ----------
    maneuver : Maneuver
        A converged design on the source robot (same number of links as ``robot``).
    robot : CartPendulum
        The target robot.
    options : HomotopyOptions, optional
        Step control.
    bvp : BVPOptions, optional
        Settings of the final design on ``robot``.

    Returns
    -------
    Maneuver
        The design on ``robot`` (named as ``maneuver``); its ``stats["homotopy_steps"]``
        counts the converged steps.

    Raises
    ------
    ArgumentError
        ``robot`` not a CartPendulum, ``maneuver`` not a converged Maneuver with a
        cart at rest at 0 at both ends, another number of links, or bad options.
    DesignError
        The path could not be followed: the message names the manoeuvre, the path
        position reached, whether a fold was detected and the last solver message.
    """
    check_robot(robot)
    if not isinstance(maneuver, Maneuver) or not maneuver.success:
        raise ArgumentError(f"maneuver must be a converged Maneuver, got {type(maneuver).__name__}")
    opts = HomotopyOptions() if options is None else options
    if not isinstance(opts, HomotopyOptions):
        raise ArgumentError(f"options must be a HomotopyOptions, got {type(opts).__name__}")
    src = maneuver.robot.parameters
    dst = robot.parameters
    parameter_path(src, dst, 0.0)  # checks the link counts
    s = maneuver.settings
    if any(float(c) != 0.0 for c in s["cart"]):
        raise ArgumentError("continue_design handles manoeuvres with the cart at rest at 0 at both ends")
    n, T, basis = robot.n_links, float(maneuver.duration), maneuver.series.basis
    ya = np.concatenate([s["eta0"], s["eta_dot0"]])
    yb = np.concatenate([s["eta_T"], s["eta_dot_T"]])
    prev = solution_mesh(maneuver)
    lam, step, fold, last, steps = 0.0, opts.first_step, False, "", 0
    rate_prev: float | None = None
    rate = 0.0
    for _ in range(opts.max_steps):
        if lam >= 1.0:
            break
        nxt = min(1.0, lam + step)
        rob = CartPendulum.from_parameters(parameter_path(src, dst, nxt))
        try:
            sol = continuation_step(rob, T, ya, yb, prev, tol=opts.tol, max_nodes=opts.max_nodes, basis=basis)
        except DesignError as exc:
            ok, last = False, str(exc)
        else:
            rate = float(np.linalg.norm(sol[2] - prev[2])) / (nxt - lam)
            ok = rate_prev is None or rate <= opts.fold_ratio * max(rate_prev, 1e-9)
            if not ok:
                fold, last = True, f"|dp/dlam| jumped from {rate_prev:.3g} to {rate:.3g}"
        if ok:
            prev, lam, steps = sol, nxt, steps + 1
            rate_prev = rate
            step = min(step * opts.grow, 1.0)
        else:
            step /= 2.0
            if step < opts.min_step:
                break
    if lam < 1.0:
        raise DesignError(f"parameter homotopy of {maneuver.name!r} stopped at lambda = {lam:.4g} of 1"
                          f"{' (fold detected)' if fold else ''} after {steps} steps; last: {last}")
    out = design(robot, T, ya[:n], ya[n:], yb[:n], yb[n:], basis=basis, initial=prev, name=maneuver.name,
                 periodic=maneuver.periodic, options=bvp)
    out.stats["homotopy_steps"] = steps
    return out
