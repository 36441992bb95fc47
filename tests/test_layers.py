"""The package's layers, its doors to heavy dependencies and the absence of import circles.

An AST walk over every module (imports inside functions too, as the lazy ones are), so the
contracts hold whatever is installed.  Layers, lowest first: errors, model (and the leaf
utilities fileio, resources) → strips → lang, planning, learning, envs → exec, render → studies,
gym → cli.  A module imports only lower layers, or its own; no sibling edge is allowed (exec
imports neither render nor ray: whole studies, their plots and Ray are in studies).  Known breaks still to be undone would be listed in KNOWN, and the
test fails when one is fixed but not removed, as when a new one appears.
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "rltops"

RANK = {
    "rltops.errors": -1,
    "rltops.model": 0,
    "rltops.fileio": 0,
    "rltops.resources": 0,
    "rltops.strips": 1,  # ground STRIPS: relaxed reachability, heuristics, mutexes
    "rltops.lang": 2,
    "rltops.planning": 2,
    "rltops.learning": 2,
    "rltops.envs": 2,
    "rltops": 2.5,  # the package's facade: load/loads from lang
    "rltops.exec": 3,
    "rltops.render": 3,
    "rltops.studies": 4,
    "rltops.gym": 4,
    "rltops.cli": 5,
    "rltops.__main__": 6,
}
SIBLINGS: set[tuple[str, str]] = set()
DOORS = {
    "lark": ("rltops.lang",),
    "networkx": ("rltops.planning", "rltops.render"),
    "pybullet": ("rltops.envs.hexapod.sim",),
    "numba": ("rltops.exec.compiled",),
    "ray": ("rltops.studies.ray_backend",),
    "matplotlib": ("rltops.render",),
    "graphviz": ("rltops.render",),
}
KNOWN: set[tuple[str, str]] = set()
"""Breaks still to be undone (none: keep it so)."""


def _modules() -> dict[str, set[str]]:
    """Every module of the package and the absolute names it imports."""
    out: dict[str, set[str]] = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found.add(node.module)
                found.update(f"{node.module}.{a.name}" for a in node.names)
        out[name] = found
    return out


MODULES = _modules()


def _layer(name: str) -> str:
    parts = name.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else name


def _resolve(target: str) -> str | None:
    """The package module an import names (``from x import y`` may name a module or a member)."""
    while target and target not in MODULES:
        target = target.rpartition(".")[0]
    return target or None


def test_every_module_imports_only_lower_layers() -> None:
    breaks = set()
    for name, targets in MODULES.items():
        for target in targets:
            if not target.startswith("rltops"):
                continue
            got = _resolve(target)
            if got is None or _layer(got) == _layer(name):
                continue
            a, b = _layer(name), _layer(got)
            if RANK[b] > RANK[a] or (RANK[b] == RANK[a] and (a, b) not in SIBLINGS):
                breaks.add((name, got))
    assert breaks == KNOWN


def test_heavy_dependencies_have_one_door_each() -> None:
    strays = sorted(
        (name, target)
        for name, targets in MODULES.items()
        for target in targets
        if (lib := target.split(".")[0]) in DOORS
        and not any(name == d or name.startswith(d + ".") for d in DOORS[lib])
    )
    assert strays == []


def test_there_is_no_import_circle() -> None:
    graph: dict[str, set[str]] = defaultdict(set)
    for name, targets in MODULES.items():
        for target in targets:
            got = _resolve(target) if target.startswith("rltops") else None
            if got is not None and got != name and not name.startswith(got + "."):
                graph[name].add(got)  # a module's own package __init__ is not a circle
    state: dict[str, int] = {}
    circles: list[list[str]] = []

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                circles.append([*path[path.index(nxt) :], nxt] if nxt in path else [node, nxt])
            elif nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for node in sorted(MODULES):
        if node not in state:
            visit(node, [node])
    assert circles == []


def test_the_language_loads_neither_the_planner_nor_networkx() -> None:
    import subprocess
    import sys

    code = (
        "import sys, rltops.lang, rltops.lang.pddl; "
        "print(sorted(m for m in ('networkx', 'rltops.planning') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_strips_is_standard_library_only() -> None:
    """The ground STRIPS layer imports nothing outside the standard library and the package."""
    for name, imported in MODULES.items():
        if name != "rltops.strips" and not name.startswith("rltops.strips."):
            continue
        foreign = {
            m.split(".")[0]
            for m in imported
            if m.split(".")[0] not in sys.stdlib_module_names and m.split(".")[0] != "rltops"
        }
        assert not foreign, f"{name} imports {sorted(foreign)}"
