"""Monte Carlo of the rig pipeline: :func:`~tripend_pin.rig.commission`'s stages and the nominal controller per plant.

:func:`study_plants` draws the plants (the robustness study's draws, only ``a, m, J, d``
perturbed); :func:`monte_carlo` runs, on each, the pipeline (excite, identify with the
nominal masses, redesign, TV-LQR + EKF on the identified model) and the nominal controller
(orbit, TV-LQR and EKF of the nominal robot), both through the same sensors, and judges
both with :func:`~tripend_pin.robustness.orbit_verdict`.  Plant ``k`` is the same draw at
every spread (common random numbers).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from ._validate import as_count, positive
from .control.tvlqr import TVLQR, tvlqr
from .design.assemblies.catalog import periodic_orbit
from .design.results.maneuver import Maneuver
from .errors import ArgumentError, ParameterError, TripendError
from .identification import Excitation, excitation
from .model import CartPendulum, check_robot
from .rig import RigSettings, closed_loop, controller_for, identify_plant, nominal_loop, record_on, redesign
from .robustness import SIGMA_MAX, perturbed_parameters, plant_draws

__all__ = ["RigOutcome", "RigStudy", "study_plants", "monte_carlo", "acceleration_error"]


@dataclasses.dataclass(frozen=True)
class RigOutcome:
    """One plant of :func:`monte_carlo`: the pipeline's outcome next to the nominal controller's.

    Attributes
    ----------
    sigma : float
        Relative spread of the plant's ``a, m, J, d``.
    index : int
        Plant number (the same plant draw at every spread).
    success : bool
        The pipeline kept the orbit.
    reason : str
        ``"ok"``, the stage that raised (``"identification"``, ``"design"``, ``"control"``)
        or the verdict's reason (``"track_end"``, ``"lost_turn"``, ``"angle"``, ...).
    design : str
        The design of :func:`~tripend_pin.rig.redesign` (``"report"``, ``"stretched x1.025"``,
        ``"auto"``, ...) or "" (none).
    end_error : float
        Pipeline: largest link-angle error over the last period [rad] (NaN without a loop).
    nominal_success : bool
        The nominal controller kept the orbit on the same plant.
    nominal_reason : str
        Its reason.
    detail : str
        The pipeline's error message or verdict detail.
    model_error : float
        Median relative link-acceleration error of the identified model against the plant
        near upright (:func:`acceleration_error`; NaN without an identified model).
    """

    sigma: float
    index: int
    success: bool
    reason: str
    design: str
    end_error: float
    nominal_success: bool
    nominal_reason: str
    detail: str = ""
    model_error: float = math.nan


@dataclasses.dataclass(frozen=True)
class RigStudy:
    """Result of :func:`monte_carlo`.

    Attributes
    ----------
    outcomes : list of RigOutcome
        Sorted by spread and plant.
    seed : int
        Root seed of the plant draws.
    """

    outcomes: list[RigOutcome]
    seed: int

    def table(self) -> str:
        """A markdown table: success rates of the pipeline and of the nominal controller per spread.

        Returns
        -------
        str
        """
        lines = ["| spread | plants | pipeline success | nominal success | pipeline failures "
                 "| stretched / auto designs |", "|---|---|---|---|---|---|"]
        for sigma in sorted({o.sigma for o in self.outcomes}):
            rows = [o for o in self.outcomes if o.sigma == sigma]
            ok, nom = sum(o.success for o in rows), sum(o.nominal_success for o in rows)
            fails: dict[str, int] = {}
            for o in rows:
                if not o.success:
                    fails[o.reason] = fails.get(o.reason, 0) + 1
            fail_text = ", ".join(f"{k} {v}" for k, v in sorted(fails.items())) or "-"
            lines.append(f"| {sigma:.0%} | {len(rows)} | {ok} ({ok / len(rows):.0%}) | {nom} ({nom / len(rows):.0%}) "
                         f"| {fail_text} | {sum(o.design.startswith('stretched') for o in rows)} / "
                         f"{sum(o.design == 'auto' for o in rows)} |")
        return "\n".join(lines)


@functools.lru_cache(maxsize=1)
def _nominal_design(urdf: str) -> tuple[CartPendulum, Maneuver, TVLQR]:
    robot = CartPendulum.from_urdf_text(urdf, "rig study nominal robot")
    orbit = periodic_orbit(robot)
    return robot, orbit, tvlqr(robot, orbit)


def _evaluate(task: tuple[str, RigSettings, Excitation, float, int, dict[str, Any]]) -> RigOutcome:
    urdf, s, exc, sigma, index, fields = task
    robot, orbit0, ctl0 = _nominal_design(urdf)
    plant = robot.with_parameters(**fields)
    nominal = nominal_loop(plant, robot, s, orbit=orbit0, controller=ctl0)
    nom_reason = "controller_error" if nominal.error else nominal.verdict.reason
    stage, design, model_error = "identification", "", math.nan
    try:
        record = record_on(plant, exc, s)
        ide, _ = identify_plant(robot, record, s)
        model = CartPendulum.from_parameters(ide.parameters)
        model_error = acceleration_error(model, plant)
        stage = "design"
        orbit, design = redesign(model, s)
        stage = "control"
        loop = closed_loop(plant, model, orbit, controller_for(model, orbit, s), s)
    except TripendError as exc_:
        return RigOutcome(sigma, index, False, stage, design, math.nan, nominal.success, nom_reason,
                          str(exc_).splitlines()[0][:200], model_error)
    reason = "controller_error" if loop.error else loop.verdict.reason
    return RigOutcome(sigma, index, loop.success, reason, design, loop.end_error, nominal.success, nom_reason,
                      loop.error or loop.verdict.detail, model_error)


def acceleration_error(model: CartPendulum, plant: CartPendulum, near: str = "upright", samples: int = 100,
                       seed: int = 0) -> float:
    """Median relative error of a model's link accelerations against the plant's, at random states.

    The states are ``theta = base + N(0, 0.2)`` rad (``base`` 0 upright, ``-pi`` hanging),
    link rates ``N(0, 1)`` rad/s and cart accelerations ``N(0, 3)`` m/s^2 (seeded);
    the error of one state is ``|eta''_model - eta''_plant| / |eta''_plant|``
    (:meth:`CartPendulum.internal_dynamics`).

    Parameters
    ----------
    model : CartPendulum
        The model (e.g. identified).
    plant : CartPendulum
        The reference (the true plant).
    near : {"upright", "hanging"}
        Where the states are drawn.
    samples : int
        Number of states (>= 1).
    seed : int
        Seed of the states.

    Returns
    -------
    float
        The median relative error.

    Raises
    ------
    ArgumentError
        ``model`` or ``plant`` not a robot, different link counts, an unknown ``near``.
    ParameterError
        ``samples < 1``.
    """
    check_robot(model, "model")
    check_robot(plant, "plant")
    if model.n_links != plant.n_links:
        raise ArgumentError(f"model has {model.n_links} links, the plant {plant.n_links}")
    if near not in ("upright", "hanging"):
        raise ArgumentError(f"near must be 'upright' or 'hanging', got {near!r:.40}")
    count = as_count("samples", samples, 1)
    base = 0.0 if near == "upright" else -math.pi
    rng = np.random.default_rng(seed)
    n = plant.n_links
    errs = np.empty(count)
    for k in range(count):
        eta, eta_dot, u = base + rng.normal(0, 0.2, n), rng.normal(0, 1.0, n), float(rng.normal(0, 3))
        ref = plant.internal_dynamics(eta, eta_dot, u)
        errs[k] = np.linalg.norm(model.internal_dynamics(eta, eta_dot, u) - ref) / np.linalg.norm(ref)
    return float(np.median(errs))


def study_plants(robot: CartPendulum, sigma: float, plants: int, seed: int = 0) -> list[dict[str, Any]]:
    """The plants of a rig study: ``a, m, J, d`` of every link times ``1 + sigma z`` (robustness draws).

    The draws are the robustness study's (:func:`~tripend_pin.robustness.plant_draws`, plant
    ``k`` the same at every spread); ``l`` and the cart values are kept (measured; the cart
    does not enter with the acceleration input).

    Parameters
    ----------
    robot : CartPendulum
        The nominal robot.
    sigma : float
        Relative spread, ``0 <= sigma <= 0.3``.
    plants : int
        Number of plants (>= 1).
    seed : int
        Root seed (>= 0).

    Returns
    -------
    list of dict
        Keyword arguments of :meth:`CartPendulum.with_parameters`, one per plant.

    Raises
    ------
    ArgumentError
        ``robot`` not a robot.
    ParameterError
        ``sigma`` outside ``[0, 0.3]``, ``plants < 1``, ``seed < 0``.
    """
    check_robot(robot)
    sigma = positive("sigma", sigma, strict=False)
    if sigma > SIGMA_MAX:
        raise ParameterError(f"sigma must be in [0, {SIGMA_MAX}], got {sigma}")
    out = []
    for d in plant_draws(seed, plants, robot.parameters):
        z = {k: (v if k in ("a", "m", "J", "d") else tuple(0.0 for _ in v)) for k, v in d.z.items()}
        out.append(perturbed_parameters(robot.parameters, z, sigma))
    return out


def monte_carlo(robot: CartPendulum | None = None, sigmas: Sequence[float] = (0.02, 0.05, 0.10),
                plants: int | Sequence[int] = 100, settings: RigSettings | None = None, *, seed: int = 0,
                exc: Excitation | None = None, executor: Executor | None = None, max_workers: int | None = None,
                progress: bool = True) -> RigStudy:
    """The pipeline and the nominal controller on seeded plants per spread (:func:`study_plants`).

    Parameters
    ----------
    robot : CartPendulum, optional
        The nominal robot (default :meth:`CartPendulum.default`).
    sigmas : sequence of float
        Relative spreads of ``a, m, J, d``.
    plants : int or sequence of int
        Plants per spread: one number for all, or one per spread.
    settings : RigSettings, optional
        Pipeline settings (default :class:`RigSettings` ``()``).
    seed : int
        Root seed of the plants.
    exc : Excitation, optional
        The excitation (default designed on ``robot`` here, once).
    executor : concurrent.futures.Executor, optional
        Where the plants run (default a process pool of ``max_workers``, one per core).
    max_workers : int, optional
        Workers of the default pool.
    progress : bool
        tqdm progress bar.

    Returns
    -------
    RigStudy

    Raises
    ------
    ArgumentError
        ``robot`` not a robot, ``settings`` not a RigSettings, ``plants`` of another length
        than ``sigmas``.
    ParameterError
        A spread outside ``[0, 0.3]``, a plant count < 1, ``seed`` < 0.
    """
    robot = CartPendulum.default() if robot is None else check_robot(robot)
    s = RigSettings() if settings is None else settings
    if not isinstance(s, RigSettings):
        raise ArgumentError(f"settings must be a RigSettings, got {type(s).__name__}")
    sig = [positive("sigmas", v, strict=False) for v in sigmas]
    counts = [plants] * len(sig) if isinstance(plants, (int, np.integer)) else list(plants)
    if len(counts) != len(sig):
        raise ArgumentError(f"plants must be one count or one per spread ({len(sig)}), got {plants!r}")
    tasks_fields = [(v, k, f) for v, c in zip(sig, counts) for k, f in enumerate(study_plants(robot, v, c, seed))]
    if exc is None:
        exc = excitation(robot, s.duration, s.excitation)
    tasks = [(robot.urdf, s, exc, v, k, f) for v, k, f in tasks_fields]
    own = executor is None
    pool = ProcessPoolExecutor(max_workers=max_workers or os.cpu_count() or 1) if executor is None else executor
    out: list[RigOutcome] = []
    try:
        futures = [pool.submit(_evaluate, t) for t in tasks]
        with tqdm(total=len(tasks), desc="rig study", disable=not progress, leave=False) as bar:
            for fut in as_completed(futures):
                out.append(fut.result())
                bar.update()
    finally:
        if own:
            pool.shutdown(cancel_futures=True)
    return RigStudy(sorted(out, key=lambda o: (o.sigma, o.index)), int(seed))
