"""PDDL → .tops → PDDL → .tops gives equal models; exports read back in rltops and pyperplan."""

from __future__ import annotations

from pathlib import Path

import pytest

import rltops
from rltops.cli import main
from rltops.lang.format import format_domain
from rltops.lang.pddl import (
    PddlTask,
    domain_to_pddl,
    load_pddl,
    loads_pddl,
    plan_lines,
    problem_to_pddl,
)
from rltops.model import Domain
from rltops.planning import build_tree, prescribed_plan

from . import pyperplan_check
from .helpers import FIXTURE_TASKS, ROOT, fixture_paths, need_shared, shared_paths

SHIPPED = ROOT / "domains"


def round_trip(task: PddlTask, compile_static: bool) -> tuple[Domain, Domain, PddlTask]:
    """m1 = the .tops of the task; m2 = the .tops of m1 written as PDDL and read back."""
    m1 = rltops.loads(format_domain(task.domain), name="m1.tops")
    dp = domain_to_pddl(m1, compile_static=compile_static)
    pp = problem_to_pddl(m1, m1.goals[0], m1.inits[0].atoms, compile_static=compile_static)
    again = loads_pddl(dp, pp, "domain.pddl", "problem.pddl")
    m2 = rltops.loads(format_domain(again.domain), name="m2.tops")
    return m1, m2, again


@pytest.mark.parametrize(("domain", "problem"), FIXTURE_TASKS)
def test_fixture_round_trips_are_exact(domain: str, problem: str) -> None:
    task = load_pddl(*fixture_paths(domain, problem))
    m1, m2, again = round_trip(task, compile_static=False)
    assert m2 == m1
    assert m2.tops == m1.tops
    assert again == task  # the task read back is the task: reachable TOPs, state, names
    assert format_domain(m2) == format_domain(m1)


@pytest.mark.slow
def test_shared_round_trips_are_exact() -> None:
    need_shared()
    for domain in ("blocks", "gripper", "logistics", "movie"):
        for number in range(1, 9):
            task = load_pddl(*shared_paths(domain, number))
            for compile_static in (True, False):  # no equalities there: the same text
                m1, m2, again = round_trip(task, compile_static)
                assert (m2, again) == (m1, task), (domain, number)


def test_compiling_equalities_keeps_the_plans() -> None:
    task = load_pddl(*fixture_paths("lights", "lights-1"))
    _, m2, again = round_trip(task, compile_static=True)
    assert "same" in {p.name for p in m2.predicates} or "different" in {
        p.name for p in m2.predicates
    }
    lengths = []
    for t in (task, again):
        tree = build_tree(t.domain, t.goal, mode="lazy", initial=t.initial, mutexes=True)
        lengths.append(len(prescribed_plan(tree, t.initial)))
    assert lengths == [5, 5]  # power up, both switches on, light the kitchen, s1 off


def test_export_cli_writes_domain_and_problem(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    d, p = fixture_paths("logistics", "logistics-1")
    tops = tmp_path / "l.tops"
    assert main(["convert", str(d), str(p), "-o", str(tops)]) == 0
    out = tmp_path / "pddl"
    assert main(["export", str(tops), "--pddl", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out / 'domain.pddl'}\nwrote {out / 'problem.pddl'}\n"
    again = load_pddl(out / "domain.pddl", out / "problem.pddl")
    assert again == load_pddl(d, p)


def test_export_without_a_state_writes_only_the_domain(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert main(["export", str(SHIPPED / "five_rooms.tops"), "--pddl", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert captured.out == f"wrote {tmp_path / 'domain.pddl'}\n"
    assert "no problem.pddl" in captured.err
    assert "(:constants n__0 n__1 n__2 n__3 n__4 - Room)" in (tmp_path / "domain.pddl").read_text()


SHIPPED_TASKS = [
    ("five_rooms.tops", "room4", "room(0)", 2),
    ("five_rooms_param.tops", "room4", "room(1)", 2),
    (
        "blocks.tops",
        "tower",
        "ontable(a) and ontable(b) and ontable(c) and clear(a) and clear(b) and clear(c)"
        " and handempty",
        4,
    ),
]


@pytest.mark.parametrize(("name", "goal", "start", "length"), SHIPPED_TASKS)
def test_shipped_domains_export_to_plain_strips(
    name: str, goal: str, start: str, length: int, tmp_path: Path
) -> None:
    args = ["export", str(SHIPPED / name), "--pddl", str(tmp_path), "--goal", goal]
    assert main([*args, "--from", start]) == 0
    dp, pp = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
    text = dp.read_text()
    assert ":negative-preconditions" not in text and ":equality" not in text
    task = load_pddl(dp, pp)
    tree = build_tree(task.domain, task.goal, mode="lazy", initial=task.initial)
    assert len(prescribed_plan(tree, task.initial)) == length
    ground = pyperplan_check.ground(dp, pp)  # pyperplan reads what we write
    assert pyperplan_check.optimal_length(ground) == length


def test_exclusive_predicates_get_explicit_deletes(tmp_path: Path) -> None:
    domain = rltops.load(str(SHIPPED / "five_rooms_param.tops"))
    text = domain_to_pddl(domain)
    assert "(room ?b) (not (room ?a))" in text


def test_exclusivity_deletes_come_before_those_of_keys() -> None:
    domain = rltops.loads(
        "domain d\ntype T = {a, b}\npredicate at(x: T) exclusive\n"
        "predicate on(x: T, y: T) exclusive(x)\npredicate q(x: T)\n"
        "top m(x: T, y: T) pre q(x) post on(x, y) and at(y)\n"
    )
    effect = domain_to_pddl(domain).split(":effect ", 1)[1]
    assert effect == (
        "(and (on ?x ?y) (at ?y) (not (at a)) (not (at b)) (not (on ?x a)) (not (on ?x b)))))\n"
    )


def test_overlapping_types_become_type_predicates() -> None:
    domain = rltops.loads(
        "domain d\ntype A = {x, y}\ntype B = {y, z}\npredicate p(v: A)\npredicate q(v: B)\n"
        "top t(v: A) pre p(v) post q(y)\n"
    )
    text = domain_to_pddl(domain)
    assert "(type-A ?v)" in text
    problem = problem_to_pddl(
        domain,
        rltops.loads("domain d\ntype A = {x}\npredicate p(v: A)\ngoal g = p(x)\n").goals[0],
        [],
    )
    assert "(:init" in problem


# the first IPC task of each domain pyperplan reads, and the length of its shortest plan
SHARED_OPTIMA = {"blocks": 6, "gripper": 11, "logistics": 20, "movie": 7}


@pytest.mark.parametrize(
    ("domain", "optimum"),
    [
        pytest.param(d, n, marks=pytest.mark.slow) if d == "logistics" else (d, n)
        for d, n in SHARED_OPTIMA.items()
    ],
)
def test_shared_exports_are_read_by_pyperplan(domain: str, optimum: int, tmp_path: Path) -> None:
    """The exported files are the same task to both readers: rltops plans them as it plans the
    original files (the same optimal plan), and pyperplan, grounding them itself, finds that
    plan valid step by step and no shorter one."""
    need_shared()
    task = load_pddl(*shared_paths(domain, 1))
    m1 = rltops.loads(format_domain(task.domain))
    dp, pp = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
    dp.write_text(domain_to_pddl(m1))
    pp.write_text(problem_to_pddl(m1, m1.goals[0], m1.inits[0].atoms))
    plans = []
    for t in (task, load_pddl(dp, pp)):
        tree = build_tree(t.domain, t.goal, mode="lazy", initial=t.initial)  # A*: optimal
        plans.append(plan_lines(prescribed_plan(tree, t.initial)))
    assert plans[1] == plans[0] and len(plans[1]) == optimum
    ground = pyperplan_check.ground(dp, pp)
    assert pyperplan_check.simulate(ground, plans[1])
    assert not pyperplan_check.simulate(ground, plans[1][:-1])  # the goal needs the last step
    assert pyperplan_check.optimal_length(ground) == optimum


def test_exclusive_predicates_come_back_exclusive(tmp_path: Path) -> None:
    domain = rltops.load(str(SHIPPED / "blocks.tops"))
    start = "ontable(a) and ontable(b) and ontable(c) and clear(a) and clear(b) and clear(c)"
    args = ["export", str(SHIPPED / "blocks.tops"), "--pddl", str(tmp_path), "--from"]
    assert main([*args, start + " and handempty"]) == 0
    task = load_pddl(tmp_path / "domain.pddl", tmp_path / "problem.pddl")
    assert task.domain.predicate("holding").exclusive
    pickup = next(s for s in task.domain.schemas if s.name == "pickup")
    original = next(s for s in domain.schemas if s.name == "pickup")
    assert set(pickup.effects) == set(original.effects)
