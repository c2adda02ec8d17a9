"""The layers of docs/architecture.md hold: imports point down, lazy ones included, and no
modules import each other in a circle."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "traj_gen"
# Lowest first; a module may import its own layer and those below it.
LAYERS = [
    ("traj_gen.errors", "traj_gen.trajectory", "traj_gen.request"),
    ("traj_gen.model",),
    ("traj_gen.io",),
    ("traj_gen.optimize",),
    ("traj_gen.tasks",),
    ("traj_gen.analysis", "traj_gen.stitch"),
    ("traj_gen.planning",),
    ("traj_gen.experiments",),
    ("traj_gen.cli", "traj_gen.ros"),
]


def _name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_name(p): p for p in PACKAGE.rglob("*.py")}


def _rank(module: str) -> int:
    for i, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return i
    return len(LAYERS)


def _owner(name: str) -> str | None:
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(module: str, path: Path | None = None) -> set[str]:
    """The package modules ``module`` (at ``path``, default its file) imports anywhere,
    except under ``if TYPE_CHECKING``."""
    path = path or MODULES[module]
    tree = ast.parse(path.read_text())
    typing_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                   and "TYPE_CHECKING" in ast.unparse(node.test)
                   for sub in node.body for n in ast.walk(sub)}
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package
                for _ in range(node.level - 1):
                    up = up.rpartition(".")[0]
                base = f"{up}.{base}" if base else up
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                       for a in node.names]
        for target in targets:
            owner = _owner(target) if target.startswith("traj_gen") else None
            # A module's own package face (its __init__) is not an edge.
            if owner and owner != module and not module.startswith(owner + "."):
                found.add(owner)
    return found


EDGES = {m: _imports(m) for m in MODULES}


def test_every_module_has_a_layer():
    assert [m for m in MODULES if m != "traj_gen" and _rank(m) == len(LAYERS)] == []


def test_imports_point_down():
    upward = [f"{m} -> {t}" for m, targets in EDGES.items() for t in targets
              if _rank(t) > _rank(m)]
    assert upward == []


def test_no_import_cycles():
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in EDGES[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in EDGES:
        if v not in index:
            visit(v)
    assert cycles == []


def test_the_check_sees_lazy_and_relative_imports(tmp_path):
    # Lazy imports inside functions are the kind that hid the circles before.
    probe = tmp_path / "probe.py"
    probe.write_text("from typing import TYPE_CHECKING\n"
                     "from .ladder import schedule\n"
                     "if TYPE_CHECKING:\n    from traj_gen.ros import convert\n"
                     "def f():\n    from traj_gen.planning.serve import serve\n"
                     "    return serve, schedule\n")
    found = _imports("traj_gen.optimize.probe", probe)
    assert found == {"traj_gen.optimize.ladder", "traj_gen.planning.serve"}
    assert _rank("traj_gen.planning.serve") > _rank("traj_gen.optimize.ladder")
