"""Human-readable summary of a model: parameters, equilibria, linearisation."""

from __future__ import annotations

import itertools

import numpy as np

from .design.assemblies.sequence import auto_phases
from .design.search.options import AutoOptions
from .model import CartPendulum, check_robot
from .native import build_failure, engine_for

__all__ = ["equilibria", "describe", "feasibility_report"]


def equilibria(robot: CartPendulum) -> list[dict]:
    """All 2**n equilibria (each link up or down) with their open-loop stability.

    Parameters
    ----------
    robot : CartPendulum
        The model.

    Returns
    -------
    list of dict
        ``{"name", "x", "eigenvalues", "max_real"}`` per equilibrium, with the
        eigenvalues of ``A`` of the cart-acceleration model (:meth:`CartPendulum.linearize`)
        at zero input.  The cart double integrator contributes two zero eigenvalues.
        ``name`` spells the links ``U`` (up, theta = 0) or ``D`` (down, theta = -pi);
        ``x`` is the state (cart at 0, at rest); eigenvalues are sorted by
        decreasing real part.

    Raises
    ------
    ArgumentError
        ``robot`` is not a :class:`CartPendulum`.
    """
    check_robot(robot)
    out = []
    for combo in itertools.product((0.0, -np.pi), repeat=robot.n_links):
        x = robot.upright_state()
        x[1:robot.nq] = combo
        A, _ = robot.linearize(x, 0.0)
        eig = np.linalg.eigvals(A)
        eig = eig[np.lexsort((eig.imag, -eig.real))]
        name = "".join("U" if c == 0.0 else "D" for c in combo)
        out.append({"name": name, "x": x, "eigenvalues": eig, "max_real": float(eig.real.max())})
    return out


def describe(robot: CartPendulum) -> str:
    """Multi-line text summary of ``robot`` (used by ``tripend info``).

    Parameters
    ----------
    robot : CartPendulum
        The model.

    Returns
    -------
    str
        Source and URDF hash, what computes the designs (:func:`tripend_pin.native.engine_for`),
        the link and cart parameters, the limits, and the
        equilibria of :func:`equilibria` with their number of unstable eigenvalues.

    Raises
    ------
    ArgumentError
        ``robot`` is not a :class:`CartPendulum`.
    """
    check_robot(robot)
    p = robot.parameters
    coulomb = any(p.c) or p.c0 > 0  # the Coulomb columns only for a robot that has it
    engine = engine_for(robot)
    compute = (f"compiled engine (closed form checked against Pinocchio; extended precision {engine.mantissa_bits}-bit "
               f"mantissa)" if engine is not None else f"Pinocchio ({build_failure() or 'no compiled engine'})")
    lines = [f"{robot!r}", f"URDF sha256 {robot.urdf_hash[:16]}...", f"designs computed by: {compute}", "",
             "link     l [m]    a [m]    m [kg]   J [kg m2]  d [N m s]" + ("    c [N m]" if coulomb else "")]
    for i in range(p.n_links):
        lines.append(f"{i + 1:>4}  {p.l[i]:8.4f} {p.a[i]:8.4f} {p.m[i]:8.4f} {p.J[i]:10.5f} {p.d[i]:9.4f}"
                     + (f" {p.c[i]:10.5f}" if coulomb else ""))
    lines += [
        f"cart  m0 = {p.m0} kg, d0 = {p.d0} N s/m" + (f", c0 = {p.c0} N" if coulomb else "") + f", g = {p.g} m/s^2",
        f"limits  |x_c| <= {p.x_max} m, |x_c'| <= {p.v_max} m/s, |u| <= {p.u_max} m/s^2, |F| <= {p.f_max} N",
        "",
        "equilibria (U = link up, D = link down), eigenvalues of A (cart acceleration input):",
    ]
    for eq in equilibria(robot):
        unstable = np.sum(eq["eigenvalues"].real > 1e-9)
        eig = ", ".join(f"{z.real:+.3f}{z.imag:+.3f}j" if abs(z.imag) > 1e-9 else f"{z.real:+.3f}"
                        for z in eq["eigenvalues"])
        lines.append(f"  {eq['name']}: {unstable} unstable  [{eig}]")
    return "\n".join(lines)


def feasibility_report(robot: CartPendulum, options: AutoOptions | None = None) -> str:
    """Which manoeuvres of the complete sequence the automatic design finds feasible, and with what durations.

    Runs :func:`~tripend_pin.design.sequence.auto_phases` (cached on disk: a second call is a lookup).

    Parameters
    ----------
    robot : CartPendulum
        The model.
    options : AutoOptions, optional
        Grids, executor and cache of the automatic design.

    Returns
    -------
    str
        A table: phase, feasible or not, duration, top-link rate (orbit), utilisation (largest
        peak-to-limit ratio) and the binding limit, peak acceleration and force, and the grid
        counts (feasible / converged / tried, and the points the early stop left out); a line
        per phase without a design says why.

    Raises
    ------
    ArgumentError
        ``robot`` is not a :class:`CartPendulum` or bad ``options``.
    """
    check_robot(robot)
    ps = auto_phases(robot, options)
    lines = ["automatic design (feasible within x_max, v_max, u_max, f_max; ranked by utilisation, then duration)",
             "phase        feasible  T [s]   rate    util.  binding  |u|max   |F|max   grid f/c/n"]
    for kind in ("swing_up", "periodic", "entry", "defuse", "swing_down"):
        if kind in ps.found:
            r = ps.found[kind]
            f = r.maneuver.feasibility()
            grid = r.outcome.results
            counts = f"{sum(c.feasible for c in grid)}/{sum(c.success for c in grid)}/{len(grid)}"
            if r.outcome.skipped:
                counts += f" ({r.outcome.skipped} not needed)"
            rate = "" if r.candidate.rate is None else f"{r.candidate.rate:.3f}"
            spare = "" if r.maneuver.p.size == 2 * robot.n_links else " (spare terms)"
            lines.append(f"{kind:<12} {'yes':<8} {r.maneuver.duration:6.3f} {rate:>7} {f.utilisation:6.2f}  "
                         f"{f.binding:<7} {f.peak_acceleration:7.1f} {f.peak_force:8.1f}   {counts}{spare}")
        else:
            lines.append(f"{kind:<12} {'no':<8} {ps.errors[kind]}")
    return "\n".join(lines)
