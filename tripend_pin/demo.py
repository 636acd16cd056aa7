"""``tripend demo``: the complete show on one robot, written to an output folder.

Designs the complete sequence (swing-up, entry, periodic cycles, defuse,
swing-down), stabilises every phase with its TV-LQR, simulates the closed loop
at 1 kHz with the cart force as input, and writes

* ``full_sequence.npz`` (the design) and ``closed_loop.npz`` (the simulation),
* ``summary.json`` (per-phase table, Floquet multipliers, Riccati convergence, timings),
* PNG figures (closed-loop overview, design, gains and their periodicity error),
* ``replay.html`` (standalone meshcat animation of the closed loop).

``tripend demo --tour`` runs :func:`run_tour_demo` instead: the tour through every
equilibrium.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from . import trajio
from ._io import atomic_write_text, json_dumps, to_jsonable
from .closed_loop import run_sequence, stabilize
from .design.assemblies.sequence import full_sequence
from .design.search.options import AutoOptions
from .model import CartPendulum, check_robot

__all__ = ["run_demo", "run_tour_demo"]


def run_demo(robot: CartPendulum, out: Path, *, cycles: int = 5, html: bool = True, figures: bool = True,
             say: Callable[[str], None] = print, durations: str | None = None,
             auto: AutoOptions | None = None) -> int:
    """Run the demonstration; returns 0 on success, 1 when the closed loop failed.

    Parameters
    ----------
    robot : CartPendulum
        Robot used for design, control and as the simulated plant.
    out : Path
        Output folder (created).
    cycles : int
        Periodic cycles of the sequence.
    html, figures : bool
        Write the replay HTML / the PNG figures.
    say : callable
        Where progress lines go.
    durations : {None, "report", "auto"}, optional
        As in :func:`~tripend_pin.design.sequence.full_sequence`: None the catalogue's
        defaults (the report's on the bundled robot; the search where they fail),
        ``"report"`` the catalogue's only, ``"auto"`` every phase searched
        (the sequence then ends with one second held at the hanging rest, ``settle=1.0``).
    auto : AutoOptions, optional
        Grids, executor and cache of the automatic design.

    Returns
    -------
    int
        0 when the closed-loop run succeeded, 1 otherwise.  The files written
        (``full_sequence.npz``, ``closed_loop.npz``, ``summary.json``, and the
        figures and ``replay.html`` when asked for) are listed through ``say``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say(f"robot: {robot!r}")
    t0 = time.perf_counter()
    design_times: dict[str, float] = {}

    def progress(name: str, seconds: float) -> None:
        design_times[name] = seconds
        say(f"  designed {name:<11} in {seconds:6.2f} s")

    say("designing the complete sequence (BVP + multiple-shooting polish) ...")
    # an automatic design ends held 1 s at the hanging rest (the balancing LQR takes the tracking error out)
    seq = full_sequence(robot, cycles=cycles, progress=progress, durations=durations, auto=auto,
                        settle=1.0 if durations == "auto" else 0.0)
    trajio.save(seq, out / "full_sequence.npz",
                settings={"command": "tripend demo", "cycles": cycles, "durations": durations or "report"})
    t1 = time.perf_counter()
    say("stabilising each phase with its TV-LQR ...")
    ctl = stabilize(robot, seq)
    t2 = time.perf_counter()
    periodic = [c for c in ctl.controllers if c.periodic]
    floquet = {}
    if periodic:
        c = periodic[0]
        mu, mu_open = c.floquet_multipliers(), c.open_loop_floquet_multipliers()
        floquet = {"closed_loop_max_modulus": float(np.max(np.abs(mu))), "open_loop_max_modulus":
                   float(np.max(np.abs(mu_open))), "closed_loop": mu.astype(complex),  # [re, im] pairs
                   "open_loop": mu_open.astype(complex),
                   "riccati_period_changes": to_jsonable(c.riccati_changes, nonfinite_as_null=True)}
        say(f"  periodic Riccati: {len(c.riccati_changes)} backward passes, last change {c.riccati_changes[-1]:.2e}")
        say(f"  Floquet multipliers: closed loop max |mu| = {floquet['closed_loop_max_modulus']:.4f}, "
            f"open loop max |mu| = {floquet['open_loop_max_modulus']:.3g}")
    say(f"simulating {seq.duration:.2f} s at 1 kHz (cart force input) ...")
    run = run_sequence(robot, seq, ctl)
    t3 = time.perf_counter()
    res = run.result
    say(run.summary_table())
    say(f"{'success' if res.success else 'FAILED'}: {res.message}; final state error {run.final_error:.2e}")
    trajio.save(trajio.SimulationRecord(robot, res.t, res.x, res.u, res.force,
                                        {"controller": "switched TV-LQR", "success": res.success}),
                out / "closed_loop.npz")
    summary = {
        "robot": robot.parameters.to_dict(), "urdf_hash": robot.urdf_hash, "success": bool(res.success),
        "message": res.message, "duration": seq.duration, "final_state_error": run.final_error,
        "phases": [p.as_dict() for p in run.phases], "floquet": floquet,
        "junction_errors": seq.junction_errors(),
        "timings": {"design": t1 - t0, "design_per_phase": design_times, "riccati": t2 - t1, "simulation": t3 - t2,
                    "real_time_factor": seq.duration / (t3 - t2)},
    }
    atomic_write_text(out / "summary.json", json_dumps(summary, indent=2) + "\n")
    written = [out / "full_sequence.npz", out / "closed_loop.npz", out / "summary.json"]
    if figures:
        from .figures import trajectory as ft

        phases = [(p.name, p.start, p.end) for p in seq.phases]
        written.append(ft.plot_overview(res.t, res.x, out / "closed_loop_overview.png", u=res.u, force=res.force,
                                        phases=phases, title="complete sequence, closed loop (1 kHz)"))
        written += list(ft.plot_trajectory(res.t, res.x, out, name="closed_loop", u=res.u, force=res.force,
                                           phases=phases, reference=(seq.t, seq.x), limits=robot.parameters))
        written += list(ft.plot_trajectory(seq.t, seq.x, out, name="design", u=seq.u, phases=phases,
                                           limits=robot.parameters))
        seen = set()
        for ph in seq.phases:  # each manoeuvre once (report figures 2.2, 2.5-2.8)
            m = ph.maneuver
            if m.name in seen:
                continue
            seen.add(m.name)
            m = m.with_offset(np.zeros(robot.nq))  # as designed, without the sequence's 2 pi shifts
            written += list(ft.plot_trajectory(m.t, m.x, out, name=f"maneuver_{m.name}", u=m.u, force=m.forces(m.t),
                                               limits=robot.parameters, title=f"{m.name} (designed)"))
        if periodic:
            c = periodic[0]
            written.append(ft.plot_gains(c.times, c.gains, out / "gains_periodic.png", title="periodic TV-LQR gains"))
            te, err = c.periodicity_error()  # one more backward Riccati period (report fig. 2.3b)
            written.append(ft.plot_periodicity_error(te, err, out / "gains_periodicity_error.png",
                                                     title="gain change over one more Riccati period"))
    if html:
        from . import viz

        written.append(viz.write_html(robot, res.t, res.x, out / "replay.html", force=res.force))
    for p in written:
        say(f"wrote {p}")
    return 0 if res.success else 1


def run_tour_demo(robot: CartPendulum, out: Path, *, hold_time: float = 0.5, html: bool = True,
                  figures: bool = True, say: Callable[[str], None] = print) -> int:
    """``tripend demo --tour``: the tour through every equilibrium, designed, stabilised and simulated.

    Designs the ``2^n`` transitions of :func:`~tripend_pin.design.transition_table.tour` (one
    link changing per step, hanging first and last), holds each equilibrium for
    ``hold_time`` with its balancing LQR, simulates at 1 kHz with the cart force as input
    and writes ``tour_design.npz``, ``tour_closed_loop.npz``, ``tour_summary.json`` and
    (when asked for) ``tour_overview.png`` and ``tour.html``.

    Parameters
    ----------
    robot : CartPendulum
        Robot used for design, control and as the simulated plant.
    out : Path
        Output folder (created).
    hold_time : float
        Hold at each equilibrium [s].
    html, figures : bool
        Write the replay HTML / the overview figure.
    say : callable
        Where progress lines go.

    Returns
    -------
    int
        0 when the closed loop ends within 1e-3 of hanging at rest, 1 otherwise.
    """
    from .design.assemblies.transition_table import tour

    check_robot(robot)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say(f"robot: {robot!r}")
    t0 = time.perf_counter()
    say(f"designing the tour through all {2 ** robot.n_links} equilibria ...")
    seq = tour(robot, hold_time=hold_time)
    t1 = time.perf_counter()
    say(f"  designed in {t1 - t0:.1f} s: {seq!r}")
    trajio.save(seq, out / "tour_design.npz", settings={"command": "tripend demo --tour"})
    say(f"simulating {seq.duration:.2f} s at 1 kHz (cart force input), TV-LQR and balancing LQR ...")
    run = run_sequence(robot, seq)
    t2 = time.perf_counter()
    res = run.result
    say(run.summary_table())
    ok = bool(res.success and run.final_error <= 1e-3)
    say(f"{'success' if ok else 'FAILED'}: {res.message}; final state error {run.final_error:.2e}")
    trajio.save(trajio.SimulationRecord(robot, res.t, res.x, res.u, res.force,
                                        {"controller": "switched TV-LQR / balancing LQR", "success": ok}),
                out / "tour_closed_loop.npz")
    summary = {"robot": robot.parameters.to_dict(), "success": ok, "message": res.message,
               "duration": seq.duration, "final_state_error": run.final_error,
               "phases": [p.as_dict() for p in run.phases], "junction_errors": seq.junction_errors(),
               "timings": {"design": t1 - t0, "simulation": t2 - t1}}
    atomic_write_text(out / "tour_summary.json", json_dumps(summary, indent=2) + "\n")
    written = [out / "tour_design.npz", out / "tour_closed_loop.npz", out / "tour_summary.json"]
    if figures:
        from .figures import trajectory as ft

        phases = [(p.name, p.start, p.end) for p in seq.phases if not p.name.startswith("hold")]
        written.append(ft.plot_overview(res.t, res.x, out / "tour_overview.png", u=res.u, force=res.force,
                                        phases=phases, title="tour through every equilibrium, closed loop (1 kHz)"))
    if html:
        from . import viz

        written.append(viz.write_html(robot, res.t, res.x, out / "tour.html", force=res.force))
    for p in written:
        say(f"wrote {p}")
    return 0 if ok else 1
