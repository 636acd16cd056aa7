"""The layering of docs/architecture.md, checked by an AST scan of the package.

* no module reads a ``_private`` member of another object (``self._x`` and ``cls._x`` are fine);
* no module imports another module's private name;
* every import goes to the same layer or a lower one, and inside the design layer to the same
  group or a lower one (results -> solvers -> problems -> search -> assemblies);
* no import cycle anywhere in the package, imports deferred into functions included;
* no module over :data:`MAX_LINES` lines (:data:`TOO_LONG_FOR_NOW` lists the exceptions).
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "tripend_pin"

LAYERS = ["base", "model", "design", "control", "simulation", "viz", "app"]
LAYER_OF = {
    "errors": "base", "_validate": "base", "_io": "base", "state": "base", "_threads": "base",
    "trajectory": "model",  # a protocol over a robot's states
    "trajio": "design",  # files of design objects: above design, below control
    "parameters": "model", "urdf": "model", "loader": "model", "kernels": "model", "model": "model",
    "coordinates": "model", "kernels_linearize": "model",
    "native": "model",  # the compiled chain: closed form, DOP853, plant steps
    "sensors": "model",  # the measurement model: encoders of the relative joint angles, cart encoder
    "records": "model",  # a rig's record files read into the model's convention
    "estimation": "control",  # state estimators (EKF, linear Kalman filter, dirty derivative)
    "identification": "simulation", "rig": "simulation",  # excitation, identification, the rig pipeline
    "rig_study": "simulation",  # its Monte Carlo
    "rig_settings": "simulation",  # the pipeline's settings
    "design": "design", "control": "control",
    "simulate": "simulation", "simulate_step": "simulation",  # the step loop (compiled plant or RK4 on Pinocchio)
    "closed_loop": "simulation", "robustness": "simulation",
    "transitions_catalog": "simulation",  # the transition catalogue's closed loop
    "robustness_results": "simulation", "robustness_settings": "simulation", "simulation_result": "simulation",
    "export": "simulation",  # the switched controller as tables and C, compiled in the loop
    "comparison": "simulation",  # a recorded run against its design
    "viz": "viz", "figures": "viz",
    "cli": "app", "cli_export": "app", "demo": "app", "info": "app", "__init__": "app",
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


#: The design layer's groups, bottom up; the modules directly in ``design/`` (re-exports of the names
#: first published there) sit on top.
DESIGN_GROUPS = ["results", "solvers", "problems", "search", "assemblies", "reexports"]


def _design_group(parts: tuple[str, ...]) -> str | None:
    """The design group of a module (path parts under the package), None outside the design layer."""
    if not parts or parts[0] != "design":
        return None
    return parts[1] if len(parts) > 2 else "reexports"


@pytest.mark.parametrize("path", [p for p in _modules() if _design_group(p.relative_to(PACKAGE).parts)],
                         ids=lambda p: str(p.relative_to(PACKAGE)))
def test_design_imports_go_down_the_groups(path):
    rel = path.relative_to(PACKAGE).parts
    own = DESIGN_GROUPS.index(_design_group(rel))
    bad = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = list(rel[:-1])[: len(rel) - node.level] + (node.module.split(".") if node.module else [])
            group = _design_group(tuple(base) + ("x",)) if base[:1] == ["design"] and len(base) > 1 else None
            if group is not None and group != "reexports" and DESIGN_GROUPS.index(group) > own:
                bad.append(f"line {node.lineno}: {DESIGN_GROUPS[own]} imports {'.'.join(base)} ({group})")
    assert not bad, "\n".join(bad)


def _import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports, deferred imports included (TYPE_CHECKING blocks aside).

    The same rules as the developers' cycle tool: ``from a import b`` counts as an import of ``a``
    and, when ``a.b`` is a module, of ``a.b``; a package's ``__init__`` is the package's module.
    """
    modules = {}
    for f in _modules():
        parts = ["tripend_pin", *f.relative_to(PACKAGE).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = f
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for m, f in modules.items():
        tree = ast.parse(f.read_text(encoding="utf-8"))
        base = m.split(".") if f.name == "__init__.py" else m.split(".")[:-1]
        skip = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.dump(node.test):
                skip.update(id(n) for b in node.body for n in ast.walk(b))
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            targets = []
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    mod = ".".join(base[: len(base) - (node.level - 1)] + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            graph[m].update(t for t in targets if t in modules and t != m)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_cycle_finder_finds_a_cycle():
    """The check below is not vacuous: a two-module ring and a three-module ring are found, a chain is not."""
    ring = {"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"e"}, "e": {"c"}, "f": {"a"}, "g": set()}
    assert sorted(_cycles(ring)) == [["a", "b"], ["c", "d", "e"]]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_graph_sees_deferred_imports():
    """A deferred import (inside a function) is an edge of the graph: the cache's of the package version."""
    graph = _import_graph()
    assert "tripend_pin" in graph["tripend_pin.design.search.cache"]
    assert "tripend_pin.design.search.engine" in graph["tripend_pin.design.search"]  # a package's __init__


def test_no_import_cycle():
    cycles = _cycles(_import_graph())
    assert not cycles, "\n".join(f"import cycle of {len(c)} modules: " + ", ".join(c) for c in cycles)


#: Longest module allowed [lines]: one job per module.
MAX_LINES = 600
#: Modules allowed over :data:`MAX_LINES` until they are split (none: keep it empty).
TOO_LONG_FOR_NOW: set[str] = set()


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_module_size(path):
    rel = str(path.relative_to(PACKAGE))
    lines = len(path.read_text(encoding="utf-8").splitlines())
    if rel in TOO_LONG_FOR_NOW:
        pytest.skip(f"{rel}: {lines} lines, allowed until it is split")
    assert lines <= MAX_LINES, f"{rel} has {lines} lines (at most {MAX_LINES}): split it by concept"


def test_every_subpackage_is_installed():
    """pyproject's ``[tool.setuptools] packages`` lists every folder of the package (all a wheel installs)."""
    import tomllib

    listed = set(tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    folders = {".".join(p.parent.relative_to(PACKAGE.parent).parts) for p in PACKAGE.rglob("__init__.py")}
    assert folders == listed, f"missing: {sorted(folders - listed)}, not a package: {sorted(listed - folders)}"
