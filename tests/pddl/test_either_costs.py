"""`either` unions, atoms both added and deleted, action costs, and A* against breadth-first."""

from __future__ import annotations

from pathlib import Path

import pytest

import rltops
from rltops.cli import main
from rltops.lang.format import format_domain
from rltops.lang.pddl import domain_to_pddl, load_pddl, plan_lines, problem_to_pddl
from rltops.model import Atom, Literal
from rltops.planning import build_tree, prescribed_plan

from .helpers import fixture_paths, fixture_task, need_shared, shared_paths, validate


def plan_of(task_name: tuple[str, str], **kw: object) -> tuple[list[str], int]:
    task = fixture_task(*task_name)
    tree = build_tree(task.domain, task.goal, mode="lazy", initial=task.initial, **kw)  # type: ignore[arg-type]
    plan = prescribed_plan(tree, task.initial)
    validate(task, plan)
    return plan_lines(plan), sum(t.cost for t in plan)


# -- either -------------------------------------------------------------------------------


def test_either_parameters_ground_over_both_types() -> None:
    d = fixture_task("either", "either-1").domain
    types = {t.name: t.constants for t in d.types}
    assert types["either-person-aircraft"] == ("ann", "kim", "plane")
    assert d.predicate("at").params[0].type == "either-person-aircraft"
    waves = [t.args for t in d.tops if t.schema == "wave"]
    assert {x for x, _ in waves} == {"ann", "kim", "plane"}  # people and the aircraft
    # a constant declared (either city base) is of both types; pilot is below person and crew
    assert "hq" in types["city"] and types["base"] == ("hq",)
    assert types["pilot"] == ("kim",) and "kim" in types["person"] and types["crew"] == ("kim",)


def test_either_task_plans_optimally() -> None:
    lines, cost = plan_of(("either", "either-1"))
    assert len(lines) == cost == 8
    assert "(brief kim)" in lines and "(wave kim paris)" in lines


def test_either_converts_and_exports(tmp_path: Path) -> None:
    task = fixture_task("either", "either-1")
    text = format_domain(task.domain)
    again = rltops.loads(text, "either.tops")
    assert [t.name for t in again.types][-1] == "either-person-aircraft"
    (tmp_path / "d.pddl").write_text(domain_to_pddl(again), encoding="utf-8")
    goal = again.goal(task.goal)
    (tmp_path / "p.pddl").write_text(
        problem_to_pddl(again, goal, task.initial, task.goal), encoding="utf-8"
    )
    back = load_pddl(tmp_path / "d.pddl", tmp_path / "p.pddl")
    assert {t.name: set(t.constants) for t in back.domain.types} == {
        t.name: set(t.constants) for t in task.domain.types
    }
    assert {t.name for t in back.domain.tops} == {t.name for t in task.domain.tops}


# -- an atom both added and deleted ----------------------------------------------------------


def test_an_atom_added_and_deleted_stays_true() -> None:
    task = fixture_task("feast", "feast-1")
    tops = {t.name: t for t in task.domain.tops}
    assert Literal(Atom("has", ("a",))) in tops["pass(a,a)"].makes_true
    assert Literal(Atom("has", ("a",)), False) not in tops["pass(a,a)"].makes_true
    assert Literal(Atom("has", ("a",)), False) in tops["pass(a,b)"].makes_true
    assert plan_of(("feast", "feast-1")) == (["(pass a a)"], 1)


# -- action costs ----------------------------------------------------------------------------


def test_costs_are_read_from_increase_and_metric() -> None:
    d = fixture_task("toll", "toll-1").domain
    assert {s.name: s.cost for s in d.schemas} == {"drive": 1, "speed": 5, "look": 0}
    assert {t.cost for t in d.tops if t.schema == "speed"} == {5}


def test_the_cheapest_plan_is_not_the_shortest() -> None:
    cheapest, cost = plan_of(("toll", "toll-1"))
    assert cost == 3 and cheapest == [
        "(look home)",
        "(drive home x)",
        "(drive x y)",
        "(drive y town)",
    ]
    shortest, bfs_cost = plan_of(("toll", "toll-1"), search="bfs")
    assert (len(shortest), bfs_cost) == (3, 10)
    assert plan_of(("toll", "toll-1"), search="astar", heuristic="max")[1] == 3
    assert plan_of(("toll", "toll-1"), search="astar", heuristic="blind")[1] == 3


def test_nodes_carry_their_cost_to_go() -> None:
    task = fixture_task("toll", "toll-1")
    tree = build_tree(task.domain, task.goal, mode="lazy", initial=task.initial)
    act = tree.active(task.initial)
    assert act.node is not None and act.cost == tree.cost(act.node) == 3
    assert tree.cost(tree.root) == 0
    for n in tree.nodes():
        parent, top = tree.parent(n), tree.top(n)
        if parent is not None and top is not None:
            assert tree.cost(n) == tree.cost(parent) + top.cost


def test_cost_round_trips_through_tops_and_pddl(tmp_path: Path) -> None:
    task = fixture_task("toll", "toll-1")
    text = format_domain(task.domain)
    assert "    cost    5\n" in text and "    cost 0\n" in text
    again = rltops.loads(text, "toll.tops")
    assert again.schemas == task.domain.schemas
    dom = domain_to_pddl(again)
    assert ":action-costs" in dom and "(increase (total-cost) 5)" in dom
    assert "(increase (total-cost) 0)" not in dom
    prob = problem_to_pddl(again, again.goal(task.goal), task.initial, task.goal)
    assert "(= (total-cost) 0)" in prob and "(:metric minimize (total-cost))" in prob
    (tmp_path / "d.pddl").write_text(dom, encoding="utf-8")
    (tmp_path / "p.pddl").write_text(prob, encoding="utf-8")
    back = load_pddl(tmp_path / "d.pddl", tmp_path / "p.pddl")
    assert back.domain.schemas == task.domain.schemas


def test_plan_prints_the_cost(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d, p = fixture_paths("toll", "toll-1")
    out_file = tmp_path / "plan.txt"
    assert main(["plan", str(d), str(p), "--plan-out", str(out_file)]) == 0
    out = capsys.readouterr().out.split("\n")
    assert out[4].startswith("; plan length 4, cost 3, status solved")
    assert out_file.read_text(encoding="utf-8").endswith("; cost = 3 (general cost)\n")
    assert main(["plan", str(d), str(p), "--search", "bfs", "--compare"]) == 0
    out = capsys.readouterr().out.split("\n")
    assert out[3].startswith("; plan length 3, cost 10,")
    assert out[6].startswith("; astar (LM-cut): plan length 4, cost 3 (this plan: 3, cost 10)")


def test_no_metric_means_unit_costs(tmp_path: Path) -> None:
    d, p = fixture_paths("toll", "toll-1")
    text = p.read_text(encoding="utf-8").replace("(:metric minimize (total-cost))", "")
    (tmp_path / "p.pddl").write_text(text, encoding="utf-8")
    task = load_pddl(d, tmp_path / "p.pddl")
    assert {s.cost for s in task.domain.schemas} == {1}


# -- A* against breadth-first ------------------------------------------------------------------

# the shared tasks breadth-first solves in well under a second each
QUICK_SHARED = [
    *(("blocks", k) for k in range(1, 9)),
    ("gripper", 1),
    pytest.param("gripper", 2, marks=pytest.mark.slow),
    pytest.param("logistics", 3, marks=pytest.mark.slow),
    pytest.param("logistics", 6, marks=pytest.mark.slow),
    ("movie", 1),
    ("movie", 8),
]


@pytest.mark.parametrize(("domain", "number"), QUICK_SHARED)
def test_astar_lengths_equal_breadth_first(domain: str, number: int) -> None:
    need_shared()
    task = load_pddl(*shared_paths(domain, number))
    lengths = {}
    for search, heuristic in (("bfs", None), ("astar", "lmcut"), ("astar", "h2"), ("astar", "max")):
        tree = build_tree(
            task.domain,
            task.goal,
            mode="lazy",
            initial=task.initial,
            search=search,  # type: ignore[arg-type]
            heuristic=heuristic,  # type: ignore[arg-type]
            mutexes=True,
        )
        plan = prescribed_plan(tree, task.initial)
        validate(task, plan)
        lengths[search, heuristic] = len(plan)
    assert len(set(lengths.values())) == 1, lengths


@pytest.mark.parametrize(
    ("domain", "problem"),
    [pytest.param("blocks", "blocks-4", marks=pytest.mark.slow), ("gripper", "gripper-3")],
)
def test_greedy_search_plans_are_valid(domain: str, problem: str) -> None:
    for heuristic in ("ff", "add"):
        lines, _ = plan_of((domain, problem), search="gbfs", heuristic=heuristic)
        assert lines


def test_an_astar_tree_grows_on_demand_for_other_states() -> None:
    task = fixture_task("toll", "toll-1")
    tree = build_tree(task.domain, task.goal, mode="lazy", initial=task.initial)
    assert tree.search == "astar" and tree.heuristic == "lmcut"
    before = len(tree)
    other = frozenset({Atom("at", ("mid",))})
    assert not tree.active(other).covered
    assert tree.grow(other).ok and len(tree) > before
    plan = prescribed_plan(tree, other)
    assert [t.name for t in plan] == ["speed(mid,town)", "look(town)"]
    # the first branch is untouched: the start still gets the cheapest plan
    assert sum(t.cost for t in prescribed_plan(tree, task.initial)) == 3


def test_uniform_cost_universal_trees_hold_the_cheapest_costs_to_go() -> None:
    task = fixture_task("toll", "toll-1")
    tree = build_tree(task.domain, task.goal, search="astar")
    act = tree.active(task.initial)
    assert act.cost == 3 and tree.result.ok


def test_cost_functions_give_each_grounding_its_cost(capsys: pytest.CaptureFixture[str]) -> None:
    task = fixture_task("roads", "roads-1")
    costs = {t.name: t.cost for t in task.domain.tops}
    assert costs == {
        "drive(home,town)": 10,
        "drive(home,x)": 2,
        "drive(x,y)": 2,
        "drive(y,town)": 3,
    }
    # drive(y,home) has no road-length: PDDL leaves it inapplicable, so it has no TOP
    assert plan_of(("roads", "roads-1")) == (
        ["(drive home x)", "(drive x y)", "(drive y town)"],
        7,
    )
    assert plan_of(("roads", "roads-1"), search="bfs") == (["(drive home town)"], 10)
    d, p = fixture_paths("roads", "roads-1")
    assert main(["convert", str(d), str(p)]) == 1
    assert "the cost of drive depends on its arguments" in capsys.readouterr().err


# -- functional dependencies inferred from the mutexes ---------------------------------------


def test_functional_dependencies_are_inferred_from_the_mutexes(
    capsys: pytest.CaptureFixture[str],
) -> None:
    keys = {
        name: {
            p.name: p.keys
            for p in load_pddl(*fixture_paths(*name), infer_functional=True).domain.predicates
            if p.keys
        }
        for name in (("blocks", "blocks-3"), ("logistics", "logistics-1"), ("gripper", "gripper-2"))
    }
    assert keys[("blocks", "blocks-3")] == {"on": ((0,), (1,))}
    assert keys[("logistics", "logistics-1")] == {"at": ((0,),), "in": ((0,),)}
    assert keys[("gripper", "gripper-2")]["carry"] == ((0,), (1,))
    assert not any(p.keys for p in fixture_task("blocks", "blocks-3").domain.predicates)
    d, p = fixture_paths("blocks", "blocks-3")
    assert main(["convert", str(d), str(p), "--functional"]) == 0
    text = capsys.readouterr().out
    assert "predicate on(x: block, y: block) exclusive(x) exclusive(y)\n" in text
    # the universal tree of the converted task shrinks; the plan from the start stays optimal
    inferred, plain = rltops.loads(text), fixture_task("blocks", "blocks-3").domain
    small, full = build_tree(inferred, "sussman"), build_tree(plain, "sussman")
    assert small.result.ok and full.result.ok and len(small) < len(full)
    start = fixture_task("blocks", "blocks-3").initial
    assert len(prescribed_plan(small, start)) == len(prescribed_plan(full, start)) == 6
