"""Search control of lazy trees (breadth-first, heuristic, limits) and the relaxed analyses."""

from __future__ import annotations

from collections import deque

import pytest

from rltops.errors import UsageError
from rltops.model import Atom
from rltops.planning import LimitReachedError, Status, build_tree, prescribed_plan
from rltops.strips.grounding import ground_reachable
from rltops.strips.relaxed import atom_costs, h2_mutexes, operators_of, reachable_atoms

from .helpers import FIXTURE_TASKS, applicable, apply, fixture_task


def reachable_states(domain_name: str, problem: str) -> list[frozenset[Atom]]:
    task = fixture_task(domain_name, problem)
    facts = task.domain.facts
    seen = {task.initial}
    todo = deque([task.initial])
    while todo:
        state = todo.popleft()
        for top in task.domain.tops:
            if applicable(top, state, facts):
                nxt = apply(top, state)
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
    return list(seen)


SMALL = [
    t
    for t in FIXTURE_TASKS
    if t[1] in ("blocks-3", "gripper-2", "logistics-2", "movie-1", "lights-1")
]


@pytest.mark.parametrize(("domain", "problem"), SMALL)
def test_h2_mutexes_never_hold_together_in_a_reachable_state(domain: str, problem: str) -> None:
    task = fixture_task(domain, problem)
    ops = operators_of(task.domain.tops, task.domain.static_predicates)
    reached, mutex = h2_mutexes(ops, task.initial)
    relaxed = reachable_atoms(ops, task.initial)
    assert reached <= relaxed
    for state in reachable_states(domain, problem):
        assert state <= reached
        for a in state:
            assert not (mutex.get(a, frozenset()) & state), a
    if domain in ("blocks", "gripper", "logistics"):
        assert mutex  # there is something to prune


def test_costs_h_max_below_h_add_and_zero_in_the_initial_state() -> None:
    task = fixture_task("gripper", "gripper-2")
    ops = operators_of(task.domain.tops, task.domain.static_predicates)
    hadd, hmax = atom_costs(ops, task.initial, "add"), atom_costs(ops, task.initial, "max")
    assert set(hadd) == set(hmax) == set(reachable_atoms(ops, task.initial))
    assert all(hmax[a] <= hadd[a] for a in hadd)
    assert all(hadd[a] == 0 for a in task.initial)
    goal = Atom("at", ("ball1", "roomb"))  # drop after pick (1) and move (1)
    assert (hmax[goal], hadd[goal]) == (2, 3)
    with pytest.raises(ValueError):
        atom_costs(ops, task.initial, "ff")  # type: ignore[arg-type]


def test_ground_reachable_is_the_reachable_part_of_full_grounding() -> None:
    import rltops
    from rltops.lang.format import format_domain

    for domain, problem in FIXTURE_TASKS:
        task = fixture_task(domain, problem)
        full = rltops.loads(format_domain(task.domain))
        ops = operators_of(full.tops, full.static_predicates)
        reached = reachable_atoms(ops, task.initial)
        expected = tuple(t for t, op in zip(full.tops, ops, strict=True) if op.pre <= reached)
        assert ground_reachable(full, task.initial).tops == expected


def test_statuses_name_the_limit() -> None:
    task = fixture_task("gripper", "gripper-3")
    args = {"mode": "lazy", "initial": task.initial}
    tree = build_tree(task.domain, task.goal, max_nodes=10, **args)  # type: ignore[arg-type]
    assert tree.result.status is Status.LIMIT_REACHED
    assert tree.result.limits == ("max_nodes",)
    tree = build_tree(task.domain, task.goal, timeout=1e-9, **args)  # type: ignore[arg-type]
    assert tree.result.status is Status.TIMEOUT
    assert tree.result.limits == ("timeout",)
    with pytest.raises(LimitReachedError):
        tree.result.check()
    tree.timeout = None  # a timed-out lazy tree can keep growing
    assert tree.grow(task.initial).status is Status.SOLVED


def test_heuristic_search_needs_a_lazy_tree_and_a_state() -> None:
    task = fixture_task("blocks", "blocks-3")
    with pytest.raises(UsageError, match="lazy"):
        build_tree(task.domain, task.goal, search="heuristic", initial=task.initial)
    with pytest.raises(UsageError, match="initial"):
        build_tree(task.domain, task.goal, mode="lazy", search="heuristic")
    with pytest.raises(UsageError, match="initial"):
        build_tree(task.domain, task.goal, mutexes=True)
    with pytest.raises(UsageError, match="timeout"):
        build_tree(task.domain, task.goal, timeout=0)


@pytest.mark.slow
def test_heuristic_trees_activate_the_shallowest_visible_node() -> None:
    task = fixture_task("blocks", "blocks-4")
    tree = build_tree(task.domain, task.goal, mode="lazy", initial=task.initial, search="heuristic")
    plan = prescribed_plan(tree, task.initial)
    state = task.initial
    for top in plan:
        act = tree.active(state)
        depths = [
            tree.depth(n)
            for n in tree.nodes()
            if tree.condition(n)
            <= {*(lit for lit in tree.condition(n) if (lit.atom in state) == lit.positive)}
        ]
        assert act.depth == min(depths)
        assert act.top == top
        state = apply(top, state)
    assert tree.stats().depth == max(tree.depth(n) for n in tree.nodes())


@pytest.mark.slow
def test_mutex_pruning_keeps_the_plan_of_every_fixture() -> None:
    for domain, problem in FIXTURE_TASKS:
        task = fixture_task(domain, problem)
        plans = []
        for mutexes in (False, True):
            tree = build_tree(
                task.domain,
                task.goal,
                mode="lazy",
                initial=task.initial,
                mutexes=mutexes,
                max_nodes=50_000,
                search="bfs",
            )
            if not tree.result.ok:
                break
            plans.append(prescribed_plan(tree, task.initial))
        if len(plans) == 2:
            assert plans[0] == plans[1], problem
