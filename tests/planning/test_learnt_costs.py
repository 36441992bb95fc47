"""Learnt costs: the values read off statistics (golden), and the branch they make A* keep."""

from __future__ import annotations

import heapq
import itertools
import math
import random
from pathlib import Path

import pytest

import rltops
from rltops.errors import UsageError
from rltops.learning.costs import (
    failure_cost,
    learnt_costs,
    smoothed_success_rate,
)
from rltops.learning.top_stats import StatisticsTable, TopStatistics
from rltops.model import Atom, Domain
from rltops.planning import build_tree, prescribed_plan, progress
from rltops.planning.regression import applicable_tops, holds

# two branches to the goal from room 0: through room 1 (a then b) or room 2 (c then d);
# the declared costs tie, so the tree keeps the first TOP's branch (a, b)
TWO = """\
domain two

type Room = {0, 1, 2, 3}

predicate room(r: Room) exclusive

top a  pre room(0)  post room(1)
top c  pre room(0)  post room(2)
top b  pre room(1)  post room(3)
top d  pre room(2)  post room(3)

goal g = room(3)
"""


def seen(successes: int, failures: int = 0, *, steps: int = 1) -> TopStatistics:
    """Statistics of ``successes`` executions of ``steps`` steps each and ``failures`` more."""
    durations = {steps: successes} if successes else {}
    return TopStatistics(
        attempts=successes + failures,
        successes=successes,
        failures=failures,
        durations=durations,
        steps=steps * (successes + failures),
    )


@pytest.fixture
def two() -> Domain:
    return rltops.loads(TWO, "two.tops")


def room(n: int) -> frozenset[Atom]:
    return frozenset({Atom("room", (str(n),))})


def test_the_declared_tree_keeps_the_first_branch(two: Domain) -> None:
    tree = build_tree(two, "g")
    assert [t.name for t in prescribed_plan(tree, room(0))] == ["a", "b"]
    assert tree.costs is None
    assert all(isinstance(tree.cost(n), int) for n in tree.nodes())  # as before: ints


def test_duration_costs_change_the_branch(two: Domain) -> None:
    stats = StatisticsTable(
        {
            "a": seen(10, steps=5),
            "b": seen(10, steps=20),
            "c": seen(4, steps=6),
            "d": seen(8, steps=9),
        }
    )
    costs = learnt_costs(two.tops, stats, "duration")
    assert costs == {"a": 5.0, "c": 6.0, "b": 20.0, "d": 9.0}
    tree = build_tree(two, "g", costs=costs)  # universal: uniform-cost search
    assert tree.search == "astar"
    assert [t.name for t in prescribed_plan(tree, room(0))] == ["c", "d"]
    assert tree.cost(tree.active(room(0)).node or 0) == pytest.approx(15.0)
    lazy = build_tree(two, "g", mode="lazy", initial=room(0), costs=costs)  # A* with LM-cut
    assert [t.name for t in prescribed_plan(lazy, room(0))] == ["c", "d"]
    # rltops.plan: the same tree from the statistics, the declared one without them
    via = rltops.plan(two, "g", stats=stats, learnt_cost="duration")
    assert [t.name for t in prescribed_plan(via, room(0))] == ["c", "d"]
    assert [t.name for t in prescribed_plan(rltops.plan(two, "g"), room(0))] == ["a", "b"]


def test_failure_costs_change_the_branch(two: Domain, tmp_path: Path) -> None:
    # b fails half the time: the branch through room 2 is the more likely to work
    stats = StatisticsTable({"a": seen(9), "b": seen(5, 5), "c": seen(9), "d": seen(9)})
    stats.save(tmp_path / "top_stats.json")
    tree = rltops.plan(two, "g", stats=tmp_path, learnt_cost="failure")
    assert [t.name for t in prescribed_plan(tree, room(0))] == ["c", "d"]
    # by duration (all 1 step) the branches tie again and the first TOP's is kept
    tree = rltops.plan(two, "g", stats=tmp_path, learnt_cost="duration")
    assert [t.name for t in prescribed_plan(tree, room(0))] == ["a", "b"]


def test_failure_cost_values_golden() -> None:
    assert smoothed_success_rate(None) == 0.5
    assert failure_cost(None) == pytest.approx(math.log(2))
    assert smoothed_success_rate(seen(8, 2)) == pytest.approx(9 / 12)
    assert failure_cost(seen(8, 2)) == pytest.approx(0.2876820724517809)
    assert failure_cost(seen(0, 3)) == pytest.approx(math.log(5))  # never succeeded: finite
    assert failure_cost(seen(98)) == pytest.approx(math.log(100 / 99))  # never failed: > 0
    interrupted = TopStatistics(attempts=4, interrupted=4, steps=12)
    assert failure_cost(interrupted) == pytest.approx(math.log(2))  # tells neither


def test_duration_cost_values_and_fallback_golden(two: Domain) -> None:
    mixed = TopStatistics(
        attempts=5, successes=4, failures=1, durations={3: 1, 5: 2, 11: 1}, steps=30
    )
    stats = StatisticsTable({"a": mixed, "b": seen(4, steps=12), "c": seen(0, 2, steps=7)})
    costs = learnt_costs(two.tops, stats, "duration")
    assert costs["a"] == 6.0  # (3 + 5 + 5 + 11) / 4
    assert costs["b"] == 12.0
    # c never succeeded, d never ran: the pooled mean over successes, (24 + 48) / 8 = 9
    assert costs["c"] == costs["d"] == 9.0
    assert learnt_costs(two.tops, StatisticsTable(), "duration") == {
        "a": 1,
        "c": 1,
        "b": 1,
        "d": 1,
    }  # nothing seen: the declared costs
    assert learnt_costs(two.tops, stats, "declared") == {"a": 1, "c": 1, "b": 1, "d": 1}
    with pytest.raises(UsageError, match="learnt_cost must be one of declared, duration"):
        learnt_costs(two.tops, stats, "speed")


def test_costs_are_checked_and_bfs_refuses_them(two: Domain) -> None:
    with pytest.raises(UsageError, match="the cost of TOP a must be a finite number ≥ 0"):
        build_tree(two, "g", costs={"a": -1.0})
    with pytest.raises(UsageError, match="the cost of TOP a must be a finite number ≥ 0"):
        build_tree(two, "g", costs={"a": math.nan})
    with pytest.raises(UsageError, match="breadth-first search ignores the TOPs' costs"):
        build_tree(two, "g", search="bfs", costs={"a": 2.0})
    with pytest.raises(UsageError, match="give stats="):
        rltops.plan(two, "g", learnt_cost="failure")


def _cheapest(domain: Domain, start: frozenset[Atom], costs: dict[str, float]) -> float:
    """Dijkstra over the STRIPS states: the least summed cost from ``start`` to the goal."""
    goal = domain.goal("g").condition
    tie = itertools.count()
    frontier = [(0.0, next(tie), start)]
    done: set[frozenset[Atom]] = set()
    while frontier:
        g, _, state = heapq.heappop(frontier)
        if state in done:
            continue
        done.add(state)
        if holds(frozenset(goal), state):
            return g
        for top in applicable_tops(domain, state):
            heapq.heappush(frontier, (g + costs[top.name], next(tie), progress(state, top, domain)))
    return math.inf


def _grid() -> str:
    """A 3 × 3 grid of cells (moves both ways between neighbours) and two long jumps."""
    moves = [
        (a, b)
        for a in range(9)
        for b in range(9)
        if abs(a - b) == 3 or (abs(a - b) == 1 and a // 3 == b // 3)
    ] + [(0, 8), (2, 6)]
    tops = "\n".join(f"top m{a}_{b}  pre at({a})  post at({b})" for a, b in moves)
    cells = ", ".join(map(str, range(9)))
    return f"domain grid\n\ntype Cell = {{{cells}}}\n\npredicate at(c: Cell) exclusive\n\n{tops}\n\ngoal g = at(8)\n"


@pytest.mark.parametrize("heuristic", ["lmcut", "max", "h2", "blind"])
def test_astar_stays_optimal_with_real_valued_costs(heuristic: str) -> None:
    """The heuristics are priced with the same costs as g, so A* stays cost-optimal."""
    domain = rltops.loads(_grid(), "grid.tops")
    rng = random.Random(7)
    for trial in range(6):
        costs = {t.name: round(rng.uniform(0.05, 4.0), 3) for t in domain.tops}
        start = frozenset({Atom("at", (str(rng.randrange(8)),))})
        tree = build_tree(domain, "g", mode="lazy", initial=start, heuristic=heuristic, costs=costs)
        plan = prescribed_plan(tree, start)
        assert sum(costs[t.name] for t in plan) == pytest.approx(_cheapest(domain, start, costs)), (
            trial,
            heuristic,
        )
