"""TR-trees: the paper's figures, the blocks world, modes, limits, edge cases, determinism."""

from __future__ import annotations

import os
import subprocess
import sys
from collections import deque

import pytest

from rltops.model import Atom, Domain
from rltops.planning import (
    ActiveKind,
    LimitReachedError,
    PlanError,
    Status,
    TRTree,
    UnreachableGoalError,
    build_tree,
    prescribed_plan,
    progress,
    regress,
)
from rltops.render import render_text

from .conftest import DOMAINS, ROOT, atoms, cond, make_domain, top

GOLDENS = ROOT / "tests" / "goldens"
FIGURE_3 = (GOLDENS / "figure3_room4.txt").read_text(encoding="utf-8")
FIGURE_4 = (GOLDENS / "figure4_room3.txt").read_text(encoding="utf-8")


# -- the paper's figures -----------------------------------------------------------------


def test_figure_3_room4(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4")
    assert render_text(tree) == FIGURE_3
    assert tree.result.status is Status.SOLVED
    s = tree.result.stats
    assert (s.nodes, s.edges, s.depth) == (5, 4, 2)


def test_figure_4_room3(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room3")
    assert render_text(tree) == FIGURE_4
    assert {tree.top(n).name for n in tree.nodes() if tree.top(n)} == {  # type: ignore[union-attr]
        "go23",
        "go02",
        "go12",
        "go42",
    }


def test_graph_schema(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4")
    g = tree.graph
    assert sorted(g.nodes) == [0, 1, 2, 3, 4]
    assert g.nodes[0] == {"condition": cond("room(4)"), "depth": 0, "cost": 0, "id": 0}
    assert g.nodes[3]["cost"] == tree.cost(3) == 2  # cost-to-go: two TOPs of cost 1
    assert g.nodes[3]["condition"] == cond("room(1)")
    assert g.nodes[3]["depth"] == 2
    # edges child -> parent labelled with the ground TOP
    assert g.edges[1, 0]["top"] is five_rooms.top("go24")
    assert g.edges[3, 1]["top"].name == "go12"
    assert g.out_degree(0) == 0
    assert all(g.out_degree(n) == 1 for n in g.nodes if n != 0)
    assert tree.path_to_root(3) == (3, 1, 0)
    assert tree.children(1) == (2, 3, 4)


def test_every_edge_is_a_regression(blocks: Domain) -> None:
    """The integer-coded search agrees with the public regress() on every edge."""
    tree = build_tree(blocks, "tower")
    for n in tree.nodes():
        parent, t = tree.parent(n), tree.top(n)
        if parent is None or t is None:
            continue
        assert regress(tree.condition(parent), t, blocks) == tree.condition(n)
        assert tree.depth(n) == tree.depth(parent) + 1


def test_no_node_implies_an_earlier_one(blocks: Domain) -> None:
    tree = build_tree(blocks, "tower")
    conds = [tree.condition(n) for n in tree.nodes()]
    for i, c in enumerate(conds):
        assert not any(earlier <= c for earlier in conds[:i]), i


# -- activation ------------------------------------------------------------------------------


def test_active(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4")
    act = tree.active(atoms("room(1)"))
    assert act.kind is ActiveKind.EXECUTE
    assert (act.node, act.top.name if act.top else None, act.depth) == (3, "go12", 2)
    done = tree.active(atoms("room(4)"))
    assert done.goal_achieved and done.node == 0 and done.top is None
    lost = tree.active(frozenset())
    assert not lost.covered and lost.node is None


def test_ties_broken_by_insertion_order() -> None:
    d = make_domain(
        [top("via_p", pre=["p"], post=["g"]), top("via_q", pre=["q"], post=["g"])],
        goals={"g": ["g"]},
    )
    tree = build_tree(d, "g")
    act = tree.active(atoms("p", "q"))
    assert act.top is not None and act.top.name == "via_p"
    assert act.candidates == (act.node,)
    both = tree.active(atoms("p", "q"), ties=True)
    assert both.node == act.node
    assert [t.name for t in both.candidate_tops] == ["via_p", "via_q"]
    assert len(both.candidates) == 2


# -- the blocks world: every reachable state, optimally ------------------------------------

Blocks = tuple[frozenset[tuple[str, str]], str | None]  # (x, under) pairs, held block


def _to_atoms(state: Blocks) -> frozenset[Atom]:
    on, held = state
    out = set()
    below = {x: u for x, u in on}
    for x in "abc":
        if x == held:
            out.add(Atom("holding", (x,)))
            continue
        if below[x] == "table":
            out.add(Atom("ontable", (x,)))
        else:
            out.add(Atom("on", (x, below[x])))
        if all(u != x for _, u in on):
            out.add(Atom("clear", (x,)))
    if held is None:
        out.add(Atom("handempty"))
    return frozenset(out)


def _moves(state: Blocks) -> list[Blocks]:
    """Successors by the physics of three blocks and a hand, independent of the planner."""
    on, held = state
    below = dict(on)
    clear = [x for x in below if all(u != x for _, u in on)]
    if held is None:
        return [(frozenset((y, u) for y, u in on if y != x), x) for x in clear]
    return [(on | {(held, u)}, None) for u in ["table", *clear]]


def _reachable() -> dict[frozenset[Atom], int]:
    """Every reachable state with its optimal distance to on(a,b) and on(b,c)."""
    start: Blocks = (frozenset({("a", "table"), ("b", "table"), ("c", "table")}), None)
    seen = {start}
    queue = deque([start])
    while queue:
        s = queue.popleft()
        for t in _moves(s):
            if t not in seen:
                seen.add(t)
                queue.append(t)
    goal = {Atom("on", ("a", "b")), Atom("on", ("b", "c"))}
    dist: dict[frozenset[Atom], int] = {}
    for s in seen:
        frontier, depth, visited = [s], 0, {s}
        while not any(goal <= _to_atoms(f) for f in frontier):
            nxt = [t for f in frontier for t in _moves(f) if t not in visited]
            visited.update(nxt)
            frontier, depth = nxt, depth + 1
        dist[_to_atoms(s)] = depth
    return dist


def test_blocks_every_reachable_state_reaches_the_tower_optimally(blocks: Domain) -> None:
    dist = _reachable()
    assert len(dist) == 22
    tree = build_tree(blocks, "tower")
    assert tree.result.status is Status.SOLVED
    for state, optimal in dist.items():
        plan = prescribed_plan(tree, state)
        assert len(plan) == optimal, (sorted(map(str, state)), [t.name for t in plan])
        act = tree.active(state)
        assert act.depth == optimal
        # each step is also a physical move
        s = state
        for t in plan:
            s = progress(s, t, blocks)
            assert s in dist
        assert {Atom("on", ("a", "b")), Atom("on", ("b", "c"))} <= s


def test_blocks_lazy_tree_covers_each_state_optimally(blocks: Domain) -> None:
    dist = _reachable()
    tree = build_tree(blocks, "tower", mode="lazy")
    assert len(tree) == 1
    for state, optimal in sorted(dist.items(), key=lambda kv: sorted(kv[0])):
        if not tree.active(state).covered:
            assert tree.grow(state).ok
        assert len(prescribed_plan(tree, state)) == optimal
    assert len(tree) < len(build_tree(blocks, "tower"))


# -- modes -----------------------------------------------------------------------------------


def test_lazy_grows_only_the_missing_branch(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4", mode="lazy", initial=atoms("room(0)"))
    assert tree.result.status is Status.SOLVED
    assert render_text(tree) == "room(4)\n└── go24 ← room(2)\n    └── go02 ← room(0)\n"
    before = tree.result.stats.expansions
    result = tree.grow(atoms("room(3)"))
    assert result.status is Status.SOLVED
    assert result.stats.nodes == 4  # one node more: room(3) under room(2)
    assert render_text(tree) == (
        "room(4)\n└── go24 ← room(2)\n    ├── go02 ← room(0)\n    └── go32 ← room(3)\n"
    )
    assert result.stats.expansions == before  # already explored: nothing new to search
    # covered states change nothing
    assert tree.grow(atoms("room(0)")).stats.nodes == 4
    assert tree.grow(atoms("room(4)")).status is Status.GOAL_ALREADY_TRUE
    tree.grow(atoms("room(1)"))
    assert render_text(tree) == FIGURE_3


def test_lazy_without_state_is_the_root(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4", mode="lazy")
    assert len(tree) == 1 and tree.result.status is Status.SOLVED
    assert not tree.active(atoms("room(0)")).covered


def test_lazy_ids_match_universal_ids(blocks: Domain) -> None:
    full = build_tree(blocks, "tower")
    lazy = build_tree(
        blocks,
        "tower",
        mode="lazy",
        search="bfs",
        initial=atoms(
            "ontable(a)",
            "ontable(b)",
            "ontable(c)",
            "clear(a)",
            "clear(b)",
            "clear(c)",
            "handempty",
        ),
    )
    for n in lazy.nodes():
        assert lazy.condition(n) == full.condition(n)
        assert lazy.depth(n) == full.depth(n)


# -- limits ----------------------------------------------------------------------------------


def test_max_nodes_limit(blocks: Domain) -> None:
    tree = build_tree(blocks, "tower", max_nodes=10)
    assert tree.result.status is Status.LIMIT_REACHED
    assert len(tree) == 10 and tree.limit_reached
    assert "max_nodes=10" in tree.result.message
    with pytest.raises(LimitReachedError):
        tree.result.check()


def test_max_depth_limit(five_rooms: Domain) -> None:
    shallow = build_tree(five_rooms, "room4", max_depth=1)
    assert shallow.result.status is Status.LIMIT_REACHED
    assert len(shallow) == 2
    # depth 2 is the whole tree: nothing is refused, so it is solved
    assert build_tree(five_rooms, "room4", max_depth=2).result.status is Status.SOLVED


def test_lazy_limit(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4", mode="lazy", max_depth=1, initial=atoms("room(0)"))
    assert tree.result.status is Status.LIMIT_REACHED
    assert not tree.active(atoms("room(0)")).covered


# -- edge cases ------------------------------------------------------------------------------


def test_goal_already_true_is_the_root_only(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4", mode="lazy", initial=atoms("room(4)"))
    assert tree.result.status is Status.GOAL_ALREADY_TRUE
    assert len(tree) == 1 and render_text(tree) == "room(4)\n"
    assert prescribed_plan(tree, atoms("room(4)")) == ()
    empty = build_tree(five_rooms, [])
    assert empty.result.status is Status.GOAL_ALREADY_TRUE
    assert render_text(empty) == "true\n"


def test_unreachable_goal_names_the_literal() -> None:
    d = make_domain(
        [top("go01", pre=["room(0)"], post=["room(1)"])],
        exclusive=["room"],
        goals={"far": ["room(2)"], "keyed": ["room(1)", "key"]},
    )
    tree = build_tree(d, "far")
    assert tree.result.status is Status.UNREACHABLE
    assert len(tree) == 1
    assert tree.result.message == "goal far (room(2)) is unreachable: no TOP achieves room(2)"
    with pytest.raises(UnreachableGoalError) as info:
        tree.result.check()
    assert [str(x) for x in info.value.literals] == ["room(2)"]
    # reachable only from states that already have the key: said, not "solved"
    keyed = build_tree(d, "keyed")
    assert keyed.result.status is Status.UNREACHABLE
    assert keyed.result.message.startswith(
        "goal keyed (key and room(1)) is unreachable: no TOP achieves key (the tree covers"
    )
    assert len(keyed) > 1  # the tree is still there, for the states that have the key
    assert build_tree(d, "keyed", initial=atoms("room(0)", "key")).result.ok
    from_start = build_tree(d, "keyed", initial=atoms("room(0)"))
    assert from_start.result.status is Status.UNREACHABLE
    assert "from room(0): no TOP achieves key" in from_start.result.message


def test_inconsistent_goal_is_unreachable(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, cond("room(1)", "room(2)"))
    assert tree.result.status is Status.UNREACHABLE
    assert "can never hold: room(1) and room(2) (exclusive room)" in tree.result.message


def test_clobbering_top_is_not_used() -> None:
    d = make_domain(
        [
            top("fast", pre=["a"], post=["b"], effects=["not a"]),
            top("get_a", pre=["c"], post=["a"]),
            top("get_b", pre=["c"], post=["b"]),
        ],
        goals={"ab": ["a", "b"]},
    )
    tree = build_tree(d, "ab")
    used = {t.name for t in (tree.top(n) for n in tree.nodes()) if t is not None}
    assert "fast" not in used
    assert render_text(tree) == (
        "a and b\n├── get_a ← b and c\n│   └── get_b ← c\n└── get_b ← a and c\n"
    )


def test_exclusive_pruning() -> None:
    d = make_domain(
        [
            top("go01", pre=["room(0)"], post=["room(1)"]),
            top("go12", pre=["room(1)"], post=["room(2)"]),
            top("grab", pre=["room(0)"], post=["key"]),
            top("fall", pre=["room(1)"], post=["room(0)"], effects=["key"]),
        ],
        exclusive=["room"],
        goals={"g": ["room(2)", "key"]},
    )
    tree = build_tree(d, "g")
    # grab from the goal would need room(0) and room(2); fall makes room(0) true,
    # contradicting room(2): neither hangs from the root
    assert [tree.top(c).name for c in tree.children(0)] == ["go12"]  # type: ignore[union-attr]
    assert render_text(tree) == (
        "key and room(2)\n"
        "└── go12 ← key and room(1)\n"
        "    └── go01 ← key and room(0)\n"
        "        ├── grab ← room(0)\n"
        "        └── fall ← room(1)\n"
    )
    # fall under key and room(0) is fine: it makes both true

    assert [t.name for t in prescribed_plan(tree, atoms("room(0)"))] == ["grab", "go01", "go12"]


def test_static_goal_literals(five_rooms: Domain) -> None:
    d = make_domain(
        [top("go01", pre=["room(0)"], post=["room(1)"])],
        exclusive=["room"],
        static=["lit"],
        facts=["lit(1)"],
        goals={"ok": ["room(1)", "lit(1)"], "bad": ["room(1)", "lit(0)"]},
    )
    assert render_text(build_tree(d, "ok")) == "room(1)\n└── go01 ← room(0)\n"
    bad = build_tree(d, "bad")
    assert bad.result.status is Status.UNREACHABLE
    assert "lit(0) is contrary to the facts" in bad.result.message


def test_prescribed_plan_errors(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4", mode="lazy", initial=atoms("room(0)"))
    with pytest.raises(PlanError, match="does not cover the state room\\(3\\)"):
        prescribed_plan(tree, atoms("room(3)"))
    assert [t.name for t in prescribed_plan(tree, atoms("room(0)"))] == ["go02", "go24"]


def test_prescribed_plan_detects_loops(five_rooms: Domain, monkeypatch: pytest.MonkeyPatch) -> None:
    # regression is sound for STRIPS TOPs, so only TOPs that do not do what the tree
    # assumes loop: simulate one that never leaves its room
    import rltops.planning.trtree as trtree

    monkeypatch.setattr(trtree, "progress", lambda state, top, domain: state)
    tree = build_tree(five_rooms, "room4")
    with pytest.raises(PlanError, match="loops: go02 returns to an earlier state"):
        prescribed_plan(tree, atoms("room(0)"))


def test_bad_arguments(five_rooms: Domain) -> None:
    from rltops.errors import UsageError

    with pytest.raises(UsageError, match="no goal 'nope'"):
        build_tree(five_rooms, "nope")
    with pytest.raises(UsageError, match="mode"):
        TRTree(five_rooms, cond("room(4)"), mode="eager")  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="max_nodes"):
        build_tree(five_rooms, "room4", max_nodes=0)


def test_repr(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4")
    assert (
        repr(tree) == "<TRTree five_rooms goal room4 (room(4)) universal: 5 nodes, depth 2, solved>"
    )


# -- determinism -----------------------------------------------------------------------------

_SCRIPT = """
import sys
import rltops
from rltops.planning import build_tree
from rltops.render import render_text, to_dot
d = rltops.load(sys.argv[1])
t = build_tree(d, "tower")
sys.stdout.write(render_text(t) + to_dot(t))
"""


@pytest.mark.slow
def test_same_tree_in_every_process(blocks: Domain) -> None:
    from rltops.render import to_dot

    tree = build_tree(blocks, "tower")
    here = render_text(tree) + to_dot(tree)
    for seed in ("1", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        out = subprocess.run(
            [sys.executable, "-c", _SCRIPT, str(DOMAINS / "blocks.tops")],
            capture_output=True,
            text=True,
            env=env,
            cwd=ROOT,
            timeout=1200,  # a cap against a hang only, ≥ 10 × a loaded run (cold compile included): not a clock
            check=True,
        )
        assert out.stdout == here
