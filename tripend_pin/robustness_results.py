"""Results of a robustness study (:mod:`tripend_pin.robustness`): outcomes, summary table, plot, files.

:class:`RobustnessStudy` holds one :class:`PlantOutcome` per simulated plant,
the :class:`ImpulseLimit` of the nominal plant and the settings that reproduce
the run.  :meth:`RobustnessStudy.save` writes the results (JSON, non-finite
numbers as ``null``), the table (Markdown) and the plot (PNG), each atomically;
:func:`load` reads the JSON back.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ._io import json_dumps, to_jsonable
from .errors import TrajectoryFileError
from .urdf import urdf_hash

__all__ = ["RobustnessStudy", "PlantOutcome", "ImpulseLimit", "SigmaSummary", "load", "FORMAT", "FORMAT_VERSION"]

FORMAT = "tripend-pin robustness"
FORMAT_VERSION = 1


@dataclasses.dataclass(frozen=True)
class PlantOutcome:
    """What one simulated plant gave.

    Attributes
    ----------
    sigma : float
        Relative standard deviation the plant was drawn with.
    index : int
        Plant number ``k`` (its seed is child ``k`` of the study's seed).
    success : bool
    reason : str
        ``"ok"`` or why it failed: ``"track_end"``, ``"runaway"``, ``"nonfinite"``,
        ``"controller_error"``, ``"lost_turn"`` (tvlqr), ``"angle"``, ``"cart"``.
    t_end : float
        Last simulated time [s].
    angle_error : float
        tvlqr: largest wrapped link-angle tracking error over the last simulated period;
        ceic: largest ``|theta_i|`` over the simulated run [rad].
    cart_error : float
        Largest cart tracking error in the judged window [m]: tvlqr the last simulated period,
        ceic the second half of the horizon (NaN if the run stopped before it).
    turns : int
        tvlqr: periods completed with the top link phase-locked; ceic: 0.
    peak_force : float
        Largest applied cart force [N].
    impulse : tuple of float
        ``(time, signed magnitude)`` of the impulse applied (magnitude 0 when none).
    parameters : dict
        The perturbed fields of the plant (``PERTURBED``), plain lists/floats.
    detail : str
        Message of the terminal event or controller error.
    """

    sigma: float
    index: int
    success: bool
    reason: str
    t_end: float
    angle_error: float
    cart_error: float
    turns: int
    peak_force: float
    impulse: tuple[float, float]
    parameters: dict[str, Any]
    detail: str = ""


@dataclasses.dataclass(frozen=True)
class SigmaSummary:
    """Success statistics at one sigma (``rate`` with its 95 % Wilson interval).

    Attributes
    ----------
    sigma : float
        Relative standard deviation of the parameters.
    plants : int
        Plants simulated at this sigma.
    successes : int
        Plants that succeeded.
    rate : float
        ``successes / plants`` (NaN without plants).
    ci_low, ci_high : float
        95 % Wilson score interval of ``rate`` (:func:`wilson_interval`).
    reasons : dict of str to int
        Number of plants per :attr:`PlantOutcome.reason` (``"ok"`` included).
    median_angle_error : float
        Median ``angle_error`` of the successful plants [rad] (NaN if none succeeded).
    """

    sigma: float
    plants: int
    successes: int
    rate: float
    ci_low: float
    ci_high: float
    reasons: dict[str, int]
    median_angle_error: float


@dataclasses.dataclass(frozen=True)
class ImpulseLimit:
    """Largest impulse survived on the nominal plant (see module docstring).

    Attributes
    ----------
    axis : int
        Generalised coordinate the impulse acts on (0 cart [N s], i link i [N m s]).
    time : float
        Impulse time [s].
    positive, negative : float
        Largest magnitude survived with each sign (``inf`` if the doubling never failed).
    positive_failed, negative_failed : float
        Smallest magnitude found to fail (``inf`` if none did).
    limit : float
        ``min(positive, negative)``.
    """

    axis: int
    time: float
    positive: float
    negative: float
    positive_failed: float
    negative_failed: float

    @property
    def limit(self) -> float:
        """``min(positive, negative)``: the largest magnitude survived with both signs."""
        return min(self.positive, self.negative)


@dataclasses.dataclass
class RobustnessStudy:
    """Result of :func:`run`.

    Attributes
    ----------
    controller : str
    seed : int
    settings : dict
        The :class:`~tripend_pin.robustness.StudySettings` of the run, resolved for
        the robot (:meth:`~tripend_pin.robustness.StudySettings.resolved`:
        ``impulse_axis``, ``impulse_window`` and the tolerances filled in), as
        JSON-compatible values; :func:`~tripend_pin.robustness.rerun` uses them.
    outcomes : list of PlantOutcome
        Sigma-major, plant index minor (``len(sigmas) * plants`` entries).
    impulse_limit : ImpulseLimit or None
    urdf : str
        Nominal robot's URDF text.
    files : dict
        Paths written (``json``, ``png``, ``md``), empty when nothing was saved.
    """

    controller: str
    seed: int
    settings: dict[str, Any]
    outcomes: list[PlantOutcome]
    impulse_limit: ImpulseLimit | None
    urdf: str
    files: dict[str, str] = dataclasses.field(default_factory=dict)

    @property
    def sigmas(self) -> tuple[float, ...]:
        """The studied relative standard deviations, from ``settings``."""
        return tuple(self.settings["sigmas"])

    def success_rates(self) -> np.ndarray:
        """Success rate per sigma, shape (len(sigmas),)."""
        return np.array([s.rate for s in self.summary()])

    def summary(self) -> list[SigmaSummary]:
        """Per-sigma statistics, in the order of ``sigmas``."""
        out = []
        for sigma in self.sigmas:
            rows = [o for o in self.outcomes if o.sigma == sigma]
            k, n = sum(o.success for o in rows), len(rows)
            lo, hi = wilson_interval(k, n)
            reasons: dict[str, int] = {}
            for o in rows:
                reasons[o.reason] = reasons.get(o.reason, 0) + 1
            errs = [o.angle_error for o in rows if o.success]
            out.append(SigmaSummary(sigma, n, k, k / n if n else math.nan, lo, hi, reasons,
                                    float(np.median(errs)) if errs else math.nan))
        return out

    def table(self) -> str:
        """Markdown table of :meth:`summary` (and the impulse limit below it)."""
        metric = "median final angle error [rad]" if self.controller == "tvlqr" else "median max abs(theta) [rad]"
        lines = [f"| sigma | plants | success | rate | 95 % interval | {metric} | failures |",
                 "|---|---|---|---|---|---|---|"]
        for s in self.summary():
            fails = ", ".join(f"{k} {v}" for k, v in sorted(s.reasons.items()) if k != "ok") or "-"
            lines.append(f"| {100 * s.sigma:g} % | {s.plants} | {s.successes} | {100 * s.rate:.0f} % | "
                         f"{100 * s.ci_low:.0f}-{100 * s.ci_high:.0f} % | {s.median_angle_error:.3g} | {fails} |")
        imp = self.impulse_limit
        if imp is not None:
            unit = "N s" if imp.axis == 0 else "N m s"
            lines.append("")
            lines.append(f"Largest impulse survived (nominal plant, coordinate {imp.axis}, t = {imp.time:.4g} s): "
                         f"{imp.limit:.4g} {unit} (+: {imp.positive:.4g}, fails at {imp.positive_failed:.4g}; "
                         f"-: {imp.negative:.4g}, fails at {imp.negative_failed:.4g})")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-compatible content of the results file (non-finite floats become None)."""
        from . import __version__

        return to_jsonable({
            "format": FORMAT, "version": FORMAT_VERSION, "package_version": __version__,
            "controller": self.controller, "seed": self.seed, "settings": self.settings,
            "robot": {"urdf": self.urdf, "urdf_hash": urdf_hash(self.urdf)},
            "summary": self.summary(), "impulse_limit": self.impulse_limit, "outcomes": self.outcomes,
        }, nonfinite_as_null=True)

    def save(self, folder: str | os.PathLike) -> dict[str, str]:
        """Write ``robustness_<controller>.png`` (plot), ``.md`` (table) and ``.json`` (results) into ``folder``.

        All three are rendered in memory first, then each is written atomically
        (temporary file, then rename); the JSON comes last, so a results file on
        disk always belongs to a complete save.  Returns the paths by kind.

        Parameters
        ----------
        folder : path-like
            Output folder (created if missing).

        Returns
        -------
        dict of str to str
            ``{"png": ..., "md": ..., "json": ...}``; also stored in :attr:`files`.
        """
        from ._io import atomic_write_bytes

        blobs = {"png": _plot(self), "md": (self.table() + "\n").encode("utf-8"),
                 "json": (json_dumps(self.to_dict(), indent=1, nonfinite_as_null=True) + "\n").encode("utf-8")}
        stem = Path(folder) / f"robustness_{self.controller}"
        self.files = {kind: str(atomic_write_bytes(f"{stem}.{kind}", data)) for kind, data in blobs.items()}
        return self.files


def wilson_interval(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval ``(lo, hi)`` of a success rate ``k / n`` (``z = 1.96``: 95 %); NaN for ``n = 0``.

    Parameters
    ----------
    k : int
        Successes.
    n : int
        Trials.
    z : float, optional
        Standard-normal quantile of the confidence level.

    Returns
    -------
    lo, hi : float
        Bounds of the interval, clipped to [0, 1].
    """
    if n == 0:
        return math.nan, math.nan
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def _plot(study: RobustnessStudy) -> bytes:
    """The plot as PNG bytes: success rate against sigma, and the per-plant angle errors."""
    from matplotlib.figure import Figure

    summ = study.summary()
    sig = np.array([100 * s.sigma for s in summ])
    rate = np.array([100 * s.rate for s in summ])
    err = np.clip([[100 * (s.rate - s.ci_low) for s in summ], [100 * (s.ci_high - s.rate) for s in summ]], 0.0, None)
    fig = Figure(figsize=(9.0, 3.6))
    a0, a1 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    a0.errorbar(sig, rate, yerr=err, marker="o", capsize=3)
    a0.set_xlabel("sigma [%]")
    a0.set_ylabel("success rate [%] (95 % interval)")
    a0.set_ylim(-5, 105)
    a0.grid(alpha=0.3)
    for ok, color, label in ((True, "tab:green", "success"), (False, "tab:red", "failure")):
        pts = [(100 * o.sigma, o.angle_error) for o in study.outcomes
               if o.success == ok and math.isfinite(o.angle_error)]
        if pts:
            xs, ys = np.array(pts).T
            a1.scatter(xs, np.maximum(ys, 1e-6), s=10, color=color, alpha=0.6, label=label)
    a1.set_yscale("log")
    a1.set_xlabel("sigma [%]")
    a1.set_ylabel("final angle error [rad]" if study.controller == "tvlqr" else "max abs(theta) [rad]")
    a1.legend(loc="best", fontsize=8)
    a1.grid(alpha=0.3)
    title = {"tvlqr": "periodic orbit under TV-LQR", "ceic": "CEIC tracking"}[study.controller]
    fig.suptitle(f"{title}: {study.settings['plants']} plants per sigma, seed {study.seed}")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def load(path: str | os.PathLike) -> RobustnessStudy:
    """Read a results file written by :meth:`RobustnessStudy.save`.

    Parameters
    ----------
    path : path-like
        The ``.json`` results file.

    Returns
    -------
    RobustnessStudy
        With ``files = {"json": path}``; ``inf`` impulse magnitudes (stored as
        ``null``) are restored.

    Raises
    ------
    TrajectoryFileError
        Missing file, not JSON, another format or version, or missing fields.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise TrajectoryFileError(f"robustness results file not found: {path}") from exc
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TrajectoryFileError(f"{path}: not a readable robustness results file: {exc}") from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise TrajectoryFileError(f"{path}: not a tripend-pin robustness results file")
    if data.get("version") != FORMAT_VERSION:
        raise TrajectoryFileError(f"{path}: robustness format version {data.get('version')!r} is not supported "
                                  f"(expected {FORMAT_VERSION})")

    def num(v: Any) -> float:
        return math.nan if v is None else float(v)

    try:
        outcomes = [PlantOutcome(o["sigma"], o["index"], o["success"], o["reason"], num(o["t_end"]),
                                 num(o["angle_error"]), num(o["cart_error"]), o["turns"], num(o["peak_force"]),
                                 tuple(o["impulse"]), o["parameters"], o.get("detail", ""))
                    for o in data["outcomes"]]
        imp = data["impulse_limit"]
        limit = None if imp is None else ImpulseLimit(
            imp["axis"], imp["time"], *(math.inf if imp[k] is None else imp[k]
                                        for k in ("positive", "negative", "positive_failed", "negative_failed")))
        return RobustnessStudy(data["controller"], data["seed"], data["settings"], outcomes, limit,
                               data["robot"]["urdf"], {"json": str(path)})
    except (KeyError, TypeError, ValueError) as exc:
        raise TrajectoryFileError(f"{path}: robustness results file lacks or mangles a field: {exc!r}") from exc
