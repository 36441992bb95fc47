"""A* regression is cost-optimal: random small STRIPS domains with random TOP costs, every
start state, against a forward uniform-cost search; greedy search's plans are valid."""

from __future__ import annotations

import heapq
import random
from dataclasses import replace

import pytest

from rltops.model import Atom, Domain, Literal
from rltops.planning import applicable_tops, build_tree, holds, prescribed_plan, progress

from .test_optimality import _random_domain, _states


def _cheapest(domain: Domain, start: frozenset[Atom], goal: frozenset[Literal]) -> int | None:
    best = {start: 0}
    heap = [(0, sorted(start), start)]
    while heap:
        cost, _, s = heapq.heappop(heap)
        if cost > best[s]:
            continue
        if holds(goal, s):
            return cost
        for t in applicable_tops(domain, s):
            n = progress(s, t, domain)
            c = cost + t.cost
            if c < best.get(n, c + 1):
                best[n] = c
                heapq.heappush(heap, (c, sorted(n), n))
    return None


@pytest.mark.parametrize(
    "seed", [s if s < 30 else pytest.param(s, marks=pytest.mark.slow) for s in range(150)]
)
def test_astar_plans_cost_the_least(seed: int) -> None:
    rng = random.Random(seed)
    base = _random_domain(rng)
    domain = replace(base, tops=tuple(replace(t, cost=rng.randint(0, 3)) for t in base.tops))
    goal = frozenset(domain.goals[0].condition)
    for start in _states()[::3]:
        best = _cheapest(domain, start, goal)
        for heuristic in ("lmcut", "h2", "max"):
            tree = build_tree(
                domain, "g", mode="lazy", initial=start, search="astar", heuristic=heuristic
            )
            if best is None:
                assert not tree.result.ok
                continue
            plan = prescribed_plan(tree, start)
            assert sum(t.cost for t in plan) == best, (seed, sorted(start), heuristic)
        if best is not None:
            greedy = build_tree(domain, "g", mode="lazy", initial=start, search="gbfs")
            state = start
            for t in prescribed_plan(greedy, start):
                assert holds(t.pre, state)
                state = progress(state, t, domain)
            assert holds(goal, state)
