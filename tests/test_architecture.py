"""The layering of docs/architecture.md, checked by an AST scan of the package.

* no module reads a ``_private`` member of another object (``self._x`` and ``cls._x`` are fine);
* no module imports another module's private name;
* every import goes to the same layer or a lower one.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "tripend_pin"

LAYERS = ["base", "model", "design", "control", "simulation", "viz", "app"]
LAYER_OF = {
    "errors": "base", "_validate": "base", "_io": "base", "state": "base",
    "trajectory": "model",  # a protocol over a robot's states
    "trajio": "design",  # files of design objects: above design, below control
    "parameters": "model", "urdf": "model", "loader": "model", "kernels": "model", "model": "model",
    "sensors": "model",  # the measurement model: encoders of the relative joint angles, cart encoder
    "records": "model",  # a rig's record files read into the model's convention
    "estimation": "control",  # state estimators (EKF, linear Kalman filter, dirty derivative)
    "identification": "simulation", "rig": "simulation",  # excitation, identification, the rig pipeline
    "rig_study": "simulation",  # its Monte Carlo
    "design": "design", "control": "control",
    "simulate": "simulation", "closed_loop": "simulation", "robustness": "simulation",
    "transitions_catalog": "simulation",  # the transition catalogue's closed loop (issue 14)
    "robustness_results": "simulation", "robustness_settings": "simulation", "simulation_result": "simulation",
    "viz": "viz", "figures": "viz",
    "cli": "app", "demo": "app", "info": "app", "__init__": "app",
}


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py"))


def _layer(path: Path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix("")
    return LAYER_OF[rel.parts[0]]


def _target(path: Path, node: ast.ImportFrom) -> str | None:
    """The first package-level name (module or subpackage) an import refers to, or None outside the package."""
    if node.level == 0:
        parts = (node.module or "").split(".")
        return parts[1] if parts[0] == "tripend_pin" and len(parts) > 1 else None
    base = path.relative_to(PACKAGE).parent.parts[: len(path.relative_to(PACKAGE).parent.parts) - (node.level - 1)]
    parts = list(base) + (node.module.split(".") if node.module else [])
    if not parts:  # "from . import x" at the top
        return node.names[0].name
    return parts[0]


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_private_reach_ins(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            if not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                bad.append(f"line {node.lineno}: {ast.unparse(node)}")
        if isinstance(node, ast.ImportFrom):
            target = _target(path, node)
            for alias in node.names:
                private = alias.name.startswith("_") and not alias.name.startswith("__")
                # the base layer's private helpers (_validate, _io) are the package's own toolbox
                if private and target not in ("_validate", "_io"):
                    bad.append(f"line {node.lineno}: imports {node.module}.{alias.name}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_go_down_the_layers(path):
    own = LAYERS.index(_layer(path))
    tree = ast.parse(path.read_text(encoding="utf-8"))
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            target = _target(path, node)
            if target is None or target not in LAYER_OF:
                continue
            if LAYERS.index(LAYER_OF[target]) > own:
                bad.append(f"line {node.lineno}: {_layer(path)} imports {target} ({LAYER_OF[target]})")
    assert not bad, "\n".join(bad)
