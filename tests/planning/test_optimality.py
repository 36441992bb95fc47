"""Random small STRIPS domains: the universal tree's active depth is the optimal plan length.

Ground truth is a forward breadth-first search over every consistent state using
applicable_tops and progress; the tree must cover exactly the states that can
reach the goal, each at its optimal distance, and following it must take that
many steps.
"""

from __future__ import annotations

import random
from collections import deque
from itertools import product

import pytest

from rltops.model import Atom, Domain, Literal
from rltops.planning import (
    Status,
    applicable_tops,
    build_tree,
    holds,
    prescribed_plan,
    progress,
)

from .conftest import make_domain, top

PROPS = ("p", "q", "r", "s")
ROOMS = ("room(0)", "room(1)", "room(2)")


def _random_domain(rng: random.Random) -> Domain:
    tops = []
    for i in range(rng.randint(4, 9)):
        pool = [*PROPS]
        rng.shuffle(pool)
        pre = [(x if rng.random() < 0.7 else f"not {x}") for x in pool[: rng.randint(0, 2)]]
        post_atom = rng.choice([*PROPS, *ROOMS])
        post = [post_atom if post_atom in ROOMS or rng.random() < 0.8 else f"not {post_atom}"]
        if rng.random() < 0.5:
            pre.append(rng.choice(ROOMS))
        effects = []
        for x in pool[2:]:
            if rng.random() < 0.3 and x not in post_atom:
                effects.append(x if rng.random() < 0.5 else f"not {x}")
        tops.append(top(f"t{i}", pre=pre, post=post, effects=effects))
    # goals made of literals some TOP achieves, so most trees are not trivial
    made = sorted({str(lt) for t in tops for lt in t.post if lt.atom.predicate != "room"})
    goal = [rng.choice(made or [*PROPS])]
    if rng.random() < 0.6:
        goal.append(rng.choice(ROOMS))
    if rng.random() < 0.3:
        goal.append(f"not {rng.choice([x for x in PROPS if x not in goal[0]])}")
    return make_domain(tops, exclusive=["room"], goals={"g": goal}, rooms=3)


def _states() -> list[frozenset[Atom]]:
    out = []
    for bits in product((False, True), repeat=len(PROPS)):
        base = {Atom(p) for p, b in zip(PROPS, bits, strict=True) if b}
        for room in (None, "0", "1", "2"):
            out.append(frozenset(base | ({Atom("room", (room,))} if room else set())))
    return out


def _distances(domain: Domain, goal: frozenset[Literal]) -> dict[frozenset[Atom], int]:
    dist = {}
    for start in _states():
        seen, frontier, depth = {start}, deque([(start, 0)]), None
        while frontier:
            s, d = frontier.popleft()
            if holds(goal, s):
                depth = d
                break
            for t in applicable_tops(domain, s):
                n = progress(s, t, domain)
                if n not in seen:
                    seen.add(n)
                    frontier.append((n, d + 1))
        if depth is not None:
            dist[start] = depth
    return dist


@pytest.mark.parametrize(
    "seed", [s if s < 30 else pytest.param(s, marks=pytest.mark.slow) for s in range(150)]
)
def test_tree_depth_is_optimal(seed: int) -> None:
    domain = _random_domain(random.Random(seed))
    goal = frozenset(domain.goals[0].condition)
    tree = build_tree(domain, "g")
    assert tree.result.status in (Status.SOLVED, Status.UNREACHABLE, Status.GOAL_ALREADY_TRUE)
    dist = _distances(domain, goal)
    for state in _states():
        act = tree.active(state)
        if state in dist:
            assert act.covered and act.depth == dist[state], sorted(map(str, state))
            assert len(prescribed_plan(tree, state)) == dist[state]
        else:
            assert not act.covered, sorted(map(str, state))


@pytest.mark.parametrize("seed", range(0, 150, 3))
def test_lazy_tree_covers_what_is_reachable(seed: int) -> None:
    """Lazy growth covers a state at its optimal depth when it grows for it.

    A state the lazy tree already covers keeps its (possibly deeper) node: the
    planner is only called for uncovered states, as in the paper.
    """
    domain = _random_domain(random.Random(seed))
    goal = frozenset(domain.goals[0].condition)
    dist = _distances(domain, goal)
    tree = build_tree(domain, "g", mode="lazy")
    for state in _states():
        act = tree.active(state)
        if not act.covered:
            result = tree.grow(state)
            act = tree.active(state)
            if state in dist:
                assert result.ok and act.depth == dist[state]
        if state in dist:
            assert len(prescribed_plan(tree, state)) >= dist[state]
        else:
            assert not act.covered
            assert tree.grow(state).status is Status.UNREACHABLE
