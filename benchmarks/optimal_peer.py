"""Optimal manoeuvres beside pydrake's DirectCollocation: ``python benchmarks/optimal_peer.py [--quick] [--json f]``.

For the periodic orbit and the swing-up of ``CartPendulum.default()``, one
process measures (benchmarks/README.md, "Optimal manoeuvres beside Drake",
holds the last measured table):

* *square*: the package's square BVP design (``periodic_orbit`` / ``swing_up``);
* *effort*: ``tripend_pin.design.optimal.optimize(square, "effort")``;
* *Drake N*: when ``pydrake`` is importable, the same problem solved by
  ``pydrake.planning.DirectCollocation`` with SNOPT at ``N`` nodes: a small
  scalar-convertible ``LeafSystem`` (:func:`cart_acceleration_system`) whose
  input is the cart acceleration ``u`` and whose state is the package's
  absolute-angle state ``[x_c, theta_1..n, x_c', theta_1..n']``; its link
  accelerations come from Drake's MultibodyPlant parsed from ``robot.urdf``
  (``drake_peer.py``), ``M[1:,1:] a_links = -(h[1:] + M[1:,0] u)`` in URDF
  joint coordinates with ``h`` = bias - gravity + joint damping, mapped to
  absolute angles.  Fixed duration (the package's ``T``, equal time steps), the
  square design's boundary states, ``|x_c| <= x_max``, ``|x_c'| <= v_max`` and
  ``|u| <= u_max`` at the knots, cost ``integral u^2`` (DirectCollocation's
  running cost: trapezoid over the knots), initial guess the square design's
  states and controls at the knots.

Every solution is assessed the same way (:func:`assess`): its input ``u(t)``
(the package's series; Drake's first-order hold through its knot values, the
input trajectory DirectCollocation defines) is integrated on the tripend-pin
model (``robot.dynamics``, ``solve_ivp`` Radau, rtol = atol = 1e-12, piecewise
between the knots of a first-order hold) from the start state; the replay error
is the max-norm of the end state minus the goal state.  ``integral u^2`` is the
trapezoid on a fine grid (knots included), the peak ``|u|`` and the cart travel
(min, max ``x_c`` of the replay; the cart row is exact, ``x_c'' = u``) on the
same grid.  The peak cart force (not a constraint of the Drake problem) is
taken along each solution's own motion: the package's reference, Drake's
cubic state trajectory.  Without pydrake the Drake rows are replaced by
"Drake: absent (reason)" and the run still succeeds.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import drake_peer  # noqa: E402
from tripend_pin import CartPendulum  # noqa: E402
from tripend_pin._io import atomic_write_text, to_jsonable  # noqa: E402
from tripend_pin.design import periodic_orbit, swing_up  # noqa: E402
from tripend_pin.design.maneuver import Maneuver  # noqa: E402
from tripend_pin.design.optimal import optimize  # noqa: E402

MANOEUVRES: dict[str, Callable[[CartPendulum], Maneuver]] = {"orbit": periodic_orbit, "swing_up": swing_up}
FINE = 20001  # points of the fine grid on [0, T] (plus the knots of a first-order hold)


# ---------------------------------------------------------------------------- the Drake system
def drake_status() -> tuple[bool, str]:
    """``(True, "pydrake <version>, SNOPT")`` when DirectCollocation and SNOPT can be used, else ``(False, reason)``."""
    try:
        import pydrake
        from pydrake.planning import DirectCollocation  # noqa: F401
        from pydrake.solvers import SnoptSolver
    except ImportError as exc:
        return False, f"absent (pydrake not importable: {exc})"
    if not (SnoptSolver().available() and SnoptSolver().enabled()):
        return False, "absent (pydrake has no usable SNOPT)"
    try:
        version = importlib.metadata.version("drake")
    except importlib.metadata.PackageNotFoundError:  # a source build: no distribution metadata
        version = getattr(pydrake, "__version__", "(version unknown)")
    return True, f"pydrake {version}, SNOPT"


class _Plants:
    """Drake's plant from ``robot.urdf`` in both scalar types, with the maps to the package's absolute state."""

    def __init__(self, robot: CartPendulum) -> None:
        from pydrake.autodiffutils import AutoDiffXd

        peer = drake_peer.DrakePeer(robot)
        self.robot = robot
        self.nq = robot.nq
        self.plants = {float: peer.plant, AutoDiffXd: peer.ad_plant}
        # Drake coordinate index of each Pinocchio (URDF joint order) coordinate
        self.pq, self.pv = peer._pq, peer._pv
        self.damping = peer._damping  # Drake velocity order
        m = robot.maps
        self.T, self.Tinv, self.phi = m.T.copy(), m.Tinv.copy(), m.phi.copy()
        self.cart = int(self.pv[0])
        self.links = np.delete(np.arange(self.nq), self.cart)

    def derivatives(self, plant: Any, ctx: Any, x: np.ndarray, u: Any) -> np.ndarray:
        """``x'`` of the absolute state for the cart acceleration ``u`` (float or AutoDiffXd entries)."""
        nq = self.nq
        qa, va = x[:nq], x[nq:]
        qr = self.Tinv.dot(qa - self.phi)  # URDF joint coordinates, Pinocchio order
        vr = self.Tinv.dot(va)
        q = np.empty(nq, dtype=x.dtype)
        v = np.empty(nq, dtype=x.dtype)
        q[self.pq], v[self.pv] = qr, vr
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        M = plant.CalcMassMatrix(ctx)
        h = plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx) + self.damping * v
        c, r = self.cart, self.links
        rhs = -(h[r] + M[r, c] * u)
        Mrr = M[np.ix_(r, r)]
        if x.dtype == object:  # AutoDiffXd: Drake's inverse (the block is small and positive definite)
            from pydrake.math import inv

            a_links = inv(Mrr).dot(rhs)
        else:
            a_links = np.linalg.solve(Mrr, rhs)
        a = np.empty(nq, dtype=x.dtype)
        a[c], a[r] = u, a_links
        return np.concatenate([va, self.T.dot(a[self.pv])])


def _template() -> Any:
    """The ``CartAcceleration_`` system template (defined on first use: pydrake is imported lazily)."""
    global _TEMPLATE
    if _TEMPLATE is not None:
        return _TEMPLATE
    from pydrake.autodiffutils import AutoDiffXd
    from pydrake.systems.framework import LeafSystem_
    from pydrake.systems.scalar_conversion import TemplateSystem

    @TemplateSystem.define("CartAcceleration_", T_list=(float, AutoDiffXd))
    def CartAcceleration_(T: Any) -> type:
        class Impl(LeafSystem_[T]):
            """Input: cart acceleration u (1,); continuous state: the absolute state (2 nq,)."""

            def _construct(self, plants: _Plants, converter: Any = None) -> None:
                LeafSystem_[T].__init__(self, converter)
                self.plants = plants
                self._plant = plants.plants[T]
                self._ctx = self._plant.CreateDefaultContext()
                self.DeclareVectorInputPort("u", 1)
                self.DeclareContinuousState(2 * plants.nq)

            def _construct_copy(self, other: Any, converter: Any = None) -> None:
                Impl._construct(self, other.plants, converter=converter)

            def DoCalcTimeDerivatives(self, context: Any, derivatives: Any) -> None:
                x = context.get_continuous_state_vector().CopyToVector()
                u = self.get_input_port(0).Eval(context)[0]
                xdot = self.plants.derivatives(self._plant, self._ctx, x, u)
                derivatives.get_mutable_vector().SetFromVector(xdot)

        return Impl

    _TEMPLATE = CartAcceleration_
    return _TEMPLATE


_TEMPLATE: Any = None


def cart_acceleration_system(robot: CartPendulum) -> Any:
    """Drake ``LeafSystem`` (float, convertible to AutoDiffXd) of the cart-acceleration dynamics of ``robot``.

    Input port 0: ``u`` [m/s^2], shape (1,); continuous state: ``[x_c, theta, x_c', theta']``
    (absolute angles, the package's convention), shape (2 nq,).
    """
    return _template()[float](_Plants(robot))


def system_derivatives(system: Any, x: np.ndarray, u: float) -> np.ndarray:
    """``x'`` of a (float) :func:`cart_acceleration_system` through its context, shape (nx,)."""
    ctx = system.CreateDefaultContext()
    ctx.SetContinuousState(np.asarray(x, float))
    system.get_input_port(0).FixValue(ctx, np.array([float(u)]))
    return system.EvalTimeDerivatives(ctx).CopyToVector()


def drake_solve(system: Any, square: Maneuver, nodes: int) -> dict[str, Any]:
    """DirectCollocation + SNOPT on the problem of ``square`` (module docstring); knots and solver report."""
    from pydrake.planning import DirectCollocation
    from pydrake.solvers import SnoptSolver

    robot, T = square.robot, square.duration
    prm = robot.parameters
    nq = robot.nq
    x0, xT = square.state(0.0), square.state(T)
    h = T / (nodes - 1)
    started = time.perf_counter()
    context = system.CreateDefaultContext()
    dircol = DirectCollocation(system, context, num_time_samples=nodes, minimum_time_step=h, maximum_time_step=h)
    prog = dircol.prog()
    dircol.AddEqualTimeIntervalsConstraints()
    dircol.AddDurationBounds(T, T)
    prog.AddBoundingBoxConstraint(x0, x0, dircol.initial_state())
    prog.AddBoundingBoxConstraint(xT, xT, dircol.final_state())
    u = dircol.input()
    x = dircol.state()
    dircol.AddConstraintToAllKnotPoints(x[0] <= prm.x_max)
    dircol.AddConstraintToAllKnotPoints(x[0] >= -prm.x_max)
    dircol.AddConstraintToAllKnotPoints(x[nq] <= prm.v_max)
    dircol.AddConstraintToAllKnotPoints(x[nq] >= -prm.v_max)
    dircol.AddConstraintToAllKnotPoints(u[0] <= prm.u_max)
    dircol.AddConstraintToAllKnotPoints(u[0] >= -prm.u_max)
    dircol.AddRunningCost(u[0] * u[0])
    ts = np.linspace(0.0, T, nodes)
    X0, U0 = square.states(ts), square.controls(ts)
    for i in range(nodes):
        prog.SetInitialGuess(dircol.state(i), X0[i])
        prog.SetInitialGuess(dircol.input(i), U0[i:i + 1])
        if i < nodes - 1:
            prog.SetInitialGuess(dircol.time_step(i), [h])
    built = time.perf_counter()
    result = SnoptSolver().Solve(prog)
    solved = time.perf_counter()
    times = np.asarray(dircol.GetSampleTimes(result), float)
    uk = np.asarray(dircol.GetInputSamples(result), float)[0]
    xk = np.asarray(dircol.GetStateSamples(result), float).T
    utraj = dircol.ReconstructInputTrajectory(result)
    mid = 0.5 * (times[1:] + times[:-1])
    foh_gap = float(np.max(np.abs(np.asarray(utraj.vector_values(mid))[0] - np.interp(mid, times, uk))))
    # cart force along Drake's own motion (its cubic state trajectory): f_max is not a constraint of the peer
    t_fine = np.linspace(0.0, T, FINE)
    X = np.asarray(dircol.ReconstructStateTrajectory(result).vector_values(t_fine), float).T
    U = np.asarray(utraj.vector_values(t_fine), float)[0]
    peak_force = float(np.max(np.abs(robot.kernels().cart_forces(X, U))))
    details = result.get_solver_details()
    return {
        "nodes": nodes, "build_s": built - started, "solve_s": solved - built, "time_s": solved - started,
        "success": bool(result.is_success()), "result": str(result.get_solution_result()).split(".")[-1],
        "snopt_info": int(getattr(details, "info", -1)), "cost": float(result.get_optimal_cost()),
        "t": times, "u": uk, "x": xk, "foh_vs_interp": foh_gap,
        "knot_travel": (float(xk[:, 0].min()), float(xk[:, 0].max())), "peak_force": peak_force,
    }


# ---------------------------------------------------------------------------- assessment (every solution alike)
def replay(robot: CartPendulum, u_of_t: Callable[[float], float], breaks: np.ndarray, x0: np.ndarray,
           t_eval: np.ndarray) -> np.ndarray:
    """States on ``t_eval`` (sorted, within ``[breaks[0], breaks[-1]]``, ending at ``breaks[-1]``) from ``u``.

    Radau, rtol = atol = 1e-12, Jacobian from ``robot.linearize``, one ``solve_ivp`` per interval of
    ``breaks`` (where a first-order-hold input has its kinks).  Returns shape (len(t_eval), nx); rows after
    a failed interval are NaN.
    """
    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return robot.dynamics(x, u_of_t(t))

    def jac(t: float, x: np.ndarray) -> np.ndarray:
        return robot.linearize(x, u_of_t(t))[0]

    out = np.full((t_eval.size, robot.nx), np.nan)
    x = np.asarray(x0, float)
    for a, b in zip(breaks[:-1], breaks[1:]):
        sel = (t_eval >= a) & (t_eval < b)
        with np.errstate(all="ignore"):
            sol = solve_ivp(rhs, (a, b), x, method="Radau", rtol=1e-12, atol=1e-12, jac=jac,
                            t_eval=np.r_[t_eval[sel], b])
        if not sol.success or not np.all(np.isfinite(sol.y)):
            break
        out[sel] = sol.y[:, :-1].T
        x = sol.y[:, -1]
    else:
        out[t_eval >= breaks[-1]] = x
    return out


def assess(robot: CartPendulum, u_fine: np.ndarray, u_of_t: Callable[[float], float], breaks: np.ndarray,
           t_fine: np.ndarray, x0: np.ndarray, goal: np.ndarray) -> dict[str, Any]:
    """Replay error, integral u^2, peak |u| and cart travel of one solution (module docstring)."""
    started = time.perf_counter()
    X = replay(robot, u_of_t, breaks, x0, t_fine)
    end = X[-1] - goal
    nq = robot.nq
    ok = np.isfinite(X[:, 0])
    return {
        "replay_error": float(np.max(np.abs(end))) if np.all(np.isfinite(end)) else float("inf"),
        "replay_angle_error": float(np.max(np.abs(end[1:nq]))),
        "replay_rate_error": float(np.max(np.abs(end[nq + 1:]))),
        "replay_cart_error": float(max(abs(end[0]), abs(end[nq]))),
        "effort": float(np.trapezoid(u_fine ** 2, t_fine)), "peak_u": float(np.max(np.abs(u_fine))),
        "travel": (float(X[ok, 0].min()), float(X[ok, 0].max())), "peak_cart_speed": float(np.max(np.abs(X[ok, nq]))),
        "replay_s": time.perf_counter() - started,
    }


def assess_maneuver(m: Maneuver, x0: np.ndarray, goal: np.ndarray) -> dict[str, Any]:
    """:func:`assess` of a package design (its series input, one smooth interval)."""
    T = m.duration
    t = np.linspace(0.0, T, FINE)
    c, w = m.series.coefficients(m.p), m.series.omegas
    trig = np.sin if m.series.basis == "sine" else np.cos
    w2 = w ** 2

    def u_of_t(s: float) -> float:  # the operations of Maneuver.controls, without the per-call validation
        return float(-(trig(w * min(max(s, 0.0), T)) * w2) @ c)

    out = assess(m.robot, m.controls(t), u_of_t, np.array([0.0, T]), t, x0, goal)
    feas = m.feasibility()
    out["peak_force"] = feas.peak_force
    return out


def assess_foh(robot: CartPendulum, times: np.ndarray, uk: np.ndarray, x0: np.ndarray,
               goal: np.ndarray) -> dict[str, Any]:
    """:func:`assess` of a first-order-hold input through the knots ``(times, uk)``."""
    t = np.union1d(np.linspace(times[0], times[-1], FINE), times)
    return assess(robot, np.interp(t, times, uk), lambda s: float(np.interp(s, times, uk)), times, t, x0, goal)


# ---------------------------------------------------------------------------- the run
def run(robot: CartPendulum, nodes: list[int], use_drake: bool) -> dict[str, Any]:
    """All rows of both manoeuvres (see the module docstring)."""
    system = cart_acceleration_system(robot) if use_drake else None
    out: dict[str, Any] = {}
    for name, design in MANOEUVRES.items():
        t0 = time.perf_counter()
        square = design(robot)
        t_square = time.perf_counter() - t0
        t0 = time.perf_counter()
        opt = optimize(square, "effort")
        t_opt = time.perf_counter() - t0
        T = square.duration
        x0, goal = square.state(0.0), square.state(T)
        rows: list[dict[str, Any]] = []
        rows.append({"method": "tripend-pin square", "nodes": None, "time_s": t_square, "success": square.success,
                     "status": "converged" if square.success else square.message,
                     **assess_maneuver(square, x0, goal)})
        rows.append({"method": "tripend-pin effort", "nodes": None, "time_s": t_opt, "success": opt.success,
                     "status": f"SLSQP {opt.stats['optimizer']['iterations']} it", "objective": opt.stats["objective"],
                     "spare": opt.settings["spare"], **assess_maneuver(opt, x0, goal)})
        print(f"   {name}: square {t_square:.2f} s, effort {t_opt:.2f} s", flush=True)
        for N in nodes if system is not None else []:
            try:
                sol = drake_solve(system, square, N)
            except Exception as exc:  # a failing peer is a result, not a crash of the benchmark
                rows.append({"method": f"Drake DirCol N={N}", "nodes": N, "success": False,
                             "status": f"error: {type(exc).__name__}: {exc}"})
                continue
            row = {"method": f"Drake DirCol N={N}", "nodes": N, "time_s": sol["time_s"], "solve_s": sol["solve_s"],
                   "build_s": sol["build_s"], "success": sol["success"],
                   "status": f"{sol['result']} (SNOPT {sol['snopt_info']})", "cost": sol["cost"],
                   "foh_vs_interp": sol["foh_vs_interp"], "knot_travel": sol["knot_travel"],
                   "knots": {"t": sol["t"], "u": sol["u"]}, "peak_force": sol["peak_force"],
                   **assess_foh(robot, sol["t"], sol["u"], x0, goal)}
            rows.append(row)
            print(f"   {name}: Drake N={N} {sol['time_s']:.1f} s, {row['status']}, cost {sol['cost']:.1f}, "
                  f"replay error {row['replay_error']:.3g}", flush=True)
        out[name] = {"duration": T, "start": x0, "goal": goal, "rows": rows}
    return out


def _fmt(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def table(results: dict[str, Any]) -> str:
    """The printed table."""
    head = (f"{'manoeuvre':<10} {'method':<20} {'time [s]':>9} {'replay err':>11} {'int u^2':>9} "
            f"{'peak |u|':>9} {'peak |F|':>9} {'cart travel [m]':>17}  status")
    lines = [f"Drake: {results['meta']['drake']}", head, "-" * (len(head) + 12)]
    for name, block in results["manoeuvres"].items():
        for r in block["rows"]:
            if "replay_error" not in r:
                lines.append(f"{name:<10} {r['method']:<20} {'':>61}  {r['status']}")
                continue
            lo, hi = r["travel"]
            lines.append(f"{name:<10} {r['method']:<20} {_fmt(r.get('time_s'), '9.2f')} {r['replay_error']:11.2e} "
                         f"{r['effort']:9.1f} {r['peak_u']:9.1f} {_fmt(r.get('peak_force'), '9.1f')} "
                         f"{f'{lo:+.3f}..{hi:+.3f}':>17}  {r['status']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="Drake at 41 nodes only")
    ap.add_argument("--nodes", type=int, nargs="+", default=None, help="Drake node counts (default 41 81)")
    ap.add_argument("--json", type=Path, default=HERE / "optimal_results.json", help="where to write the results")
    args = ap.parse_args(argv)
    nodes = args.nodes or ([41] if args.quick else [41, 81])
    if min(nodes) < 2:
        ap.error("--nodes must be >= 2")
    use_drake, note = drake_status()
    robot = CartPendulum.default()
    meta = {"quick": bool(args.quick), "nodes": nodes if use_drake else [], "drake": note,
            "cpus": os.cpu_count(), "load_before": [round(x, 2) for x in os.getloadavg()],
            "python": platform.python_version(), "numpy": np.__version__,
            "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    print(f"Drake: {note}", flush=True)
    t0 = time.perf_counter()
    results = {"meta": meta, "manoeuvres": run(robot, nodes, use_drake)}
    meta["load_after"] = [round(x, 2) for x in os.getloadavg()]
    meta["wall_s"] = time.perf_counter() - t0
    print()
    print(table(results))
    print(f"\n(wall time {meta['wall_s']:.1f} s; JSON: {args.json})")
    atomic_write_text(args.json, json.dumps(to_jsonable(results), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
