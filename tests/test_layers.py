"""The package's layers, its doors to heavy dependencies and the absence of import circles.

An AST walk over every module (imports inside functions too, as the lazy ones are), so the
contracts hold whatever is installed.  Layers, lowest first: errors, model (and the leaf
utilities fileio, resources) → strips → lang, planning, learning, envs → exec, render → studies,
gym → cli.  A module imports only lower layers, or its own; no sibling edge is allowed (exec
imports neither render nor ray: whole studies, their plots and Ray are in studies).  Known breaks still to be undone would be listed in KNOWN, and the
test fails when one is fixed but not removed, as when a new one appears.  No module takes
another module's ``_private`` names either (KNOWN_PRIVATE lists the reaches still to be undone,
held the same way).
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
    "rltops.bt": 4,  # TR-trees as py_trees behaviour trees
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
    "torch": ("rltops.exec.neural",),  # the neural engine (rltops[deep]), lazily
    "safetensors": ("rltops.learning.library",),  # neural modules on disk, never pickled
    "stable_baselines3": (),  # tests only: the SB3 plug-in reads a model by its predict
    "py_trees": ("rltops.bt",),
    "tensorboardX": ("rltops.studies.tracking",),
}
KNOWN: set[tuple[str, str]] = set()
"""Breaks still to be undone (none: keep it so)."""


def _trees() -> dict[str, ast.Module]:
    """Every module of the package, by dotted name, parsed."""
    out: dict[str, ast.Module] = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = ast.parse(path.read_text(encoding="utf-8"))
    return out


TREES = _trees()


def _modules() -> dict[str, set[str]]:
    """Every module of the package and the absolute names it imports."""
    out: dict[str, set[str]] = {}
    for name, tree in TREES.items():
        found: set[str] = set()
        for node in ast.walk(tree):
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


KNOWN_PRIVATE: set[tuple[str, str, str]] = set()
"""(importer, module, name) reaches into another module's private names still to be undone:
delete an entry when its import goes (the test fails while a fixed one is still listed)."""


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _absolute(importer: str, node: ast.ImportFrom) -> str:
    """The absolute module a ``from … import`` names, relative ones resolved."""
    if node.level == 0:
        return node.module or ""
    is_package = any(other.startswith(importer + ".") for other in TREES)
    base = importer.split(".")[: None if is_package else -1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, *([node.module] if node.module else [])])


def _private_reaches(importer: str, tree: ast.Module) -> set[tuple[str, str, str]]:
    """The other package modules' private names ``importer`` takes: by ``from M import _x``,
    or by naming a module (``import M``, ``import M as m``, ``from P import M``) then ``m._x``."""
    found: set[tuple[str, str, str]] = set()
    bound: dict[str, str] = {}  # a local name → the package module it is
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            module = _absolute(importer, node)
            if not module.startswith("rltops"):
                continue
            for alias in node.names:
                if f"{module}.{alias.name}" in TREES:
                    bound[alias.asname or alias.name] = f"{module}.{alias.name}"
                elif _private(alias.name) and module != importer:
                    found.add((importer, module, alias.name))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("rltops"):
                    local = alias.asname or alias.name.split(".")[0]
                    bound[local] = alias.name if alias.asname else local
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and _private(node.attr)):
            continue
        chain: list[str] = []
        value: ast.expr = node.value
        while isinstance(value, ast.Attribute):
            chain.insert(0, value.attr)
            value = value.value
        if isinstance(value, ast.Name) and value.id in bound:
            module = ".".join([bound[value.id], *chain])
            if module in TREES and module != importer:
                found.add((importer, module, node.attr))
    return found


def test_no_module_takes_another_modules_private_names() -> None:
    """What other modules use is public, and says why it exists; ``_x`` stays in its module."""
    found = set().union(*(_private_reaches(name, tree) for name, tree in TREES.items()))
    assert sorted(found - KNOWN_PRIVATE) == [], "new private reaches"
    assert sorted(KNOWN_PRIVATE - found) == [], "fixed: delete these from KNOWN_PRIVATE"


def test_the_private_name_check_sees_both_forms() -> None:
    """The walk above catches ``from M import _x`` and ``import M`` … ``M._x`` (and not a
    module's own names, nor dunders)."""
    code = (
        "import rltops.fileio\n"
        "import rltops.render.dot as dot\n"
        "from rltops import model\n"
        "from rltops.lang.parser import _hidden, load\n"
        "x = rltops.fileio._umask() + dot._quote('') + model._x + model.__name__\n"
    )
    got = _private_reaches("rltops.gym.labelling", ast.parse(code))
    assert got == {
        ("rltops.gym.labelling", "rltops.lang.parser", "_hidden"),
        ("rltops.gym.labelling", "rltops.fileio", "_umask"),
        ("rltops.gym.labelling", "rltops.render.dot", "_quote"),
        ("rltops.gym.labelling", "rltops.model", "_x"),
    }
    assert (
        _private_reaches("rltops.fileio", ast.parse("import rltops.fileio\nrltops.fileio._umask"))
        == set()
    )
