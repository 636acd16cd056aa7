"""Regenerate docs/api.md from the docstrings: ``python docs/make_api.py`` (a test checks it is current)."""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path

MODULES = [
    "tripend_pin", "tripend_pin.parameters", "tripend_pin.model", "tripend_pin.kernels", "tripend_pin.coordinates",
    "tripend_pin.kernels_linearize", "tripend_pin.urdf", "tripend_pin.records",
    "tripend_pin.state", "tripend_pin.errors", "tripend_pin.design",
    "tripend_pin.design.results.series", "tripend_pin.design.results.maneuver", "tripend_pin.design.results.sequence",
    "tripend_pin.design.solvers.bvp_problem", "tripend_pin.design.solvers.bvp", "tripend_pin.design.solvers.shooting",
    "tripend_pin.design.solvers.least_norm", "tripend_pin.design.solvers.spare_solver",
    "tripend_pin.design.solvers.continuation", "tripend_pin.design.solvers.homotopy",
    "tripend_pin.design.solvers.optimal",
    "tripend_pin.design.problems.defaults", "tripend_pin.design.problems.maneuvers",
    "tripend_pin.design.problems.spare_guess", "tripend_pin.design.problems.spare",
    "tripend_pin.design.search.options", "tripend_pin.design.search.candidates", "tripend_pin.design.search.engine",
    "tripend_pin.design.search.cache", "tripend_pin.design.search.auto", "tripend_pin.design.search.spare_scan",
    "tripend_pin.design.search.reversal", "tripend_pin.design.search.transition_scan",
    "tripend_pin.design.search.transitions",
    "tripend_pin.design.assemblies.catalog", "tripend_pin.design.assemblies.sequence",
    "tripend_pin.design.assemblies.transition_table",
    "tripend_pin.trajectory", "tripend_pin.trajio",
    "tripend_pin.control", "tripend_pin.control.riccati", "tripend_pin.control.balance", "tripend_pin.control.schedule",
    "tripend_pin.control.tvlqr",
    "tripend_pin.control.cascade",
    "tripend_pin.control.bem", "tripend_pin.control.ceic",
    "tripend_pin.control.ceic_settings", "tripend_pin.sensors", "tripend_pin.estimation",
    "tripend_pin.simulate", "tripend_pin.simulate_step", "tripend_pin.closed_loop", "tripend_pin.transitions_catalog",
    "tripend_pin.simulation_result", "tripend_pin.robustness", "tripend_pin.robustness_settings",
    "tripend_pin.robustness_results", "tripend_pin.identification", "tripend_pin.identification.excitation",
    "tripend_pin.identification.settings", "tripend_pin.identification.solver", "tripend_pin.identification.regressors",
    "tripend_pin.identification.records", "tripend_pin.identification.consistency",
    "tripend_pin.identification.validation",
    "tripend_pin.rig", "tripend_pin.rig_settings", "tripend_pin.rig_study",
    "tripend_pin.export", "tripend_pin.export.tables", "tripend_pin.export.chain", "tripend_pin.export.c_source",
    "tripend_pin.export.writers", "tripend_pin.export.compiled", "tripend_pin.comparison",
    "tripend_pin.viz", "tripend_pin.viz.animation", "tripend_pin.viz.replay", "tripend_pin.viz.inline",
    "tripend_pin.viz.comparison",
    "tripend_pin.figures.trajectory",
    "tripend_pin.figures.ceic", "tripend_pin.figures.transitions", "tripend_pin.figures.validation",
    "tripend_pin.figures.comparison", "tripend_pin.info", "tripend_pin.demo",
    "tripend_pin.cli", "tripend_pin.cli_export",
]


def _first_line(obj: object) -> str:
    doc = inspect.getdoc(obj) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def render() -> str:
    out = ["# API reference", "",
           "Generated from the docstrings by `python docs/make_api.py`; read the full numpydoc text with",
           "`help(...)` or `python -m pydoc tripend_pin.<module>`.", ""]
    for name in MODULES:
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue
        out += [f"## `{name}`", "", _first_line(mod), ""]
        names = getattr(mod, "__all__", None)
        if name != "tripend_pin" and names:
            for attr in names:
                obj = getattr(mod, attr, None)
                if obj is None or inspect.ismodule(obj):
                    continue
                kind = "class" if inspect.isclass(obj) else ("function" if callable(obj) else "constant")
                line = _first_line(obj) if kind != "constant" else ""
                out.append(f"- `{attr}` ({kind}){': ' + line if line else ''}")
            out.append("")
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":
    Path(__file__).with_name("api.md").write_text(render())
