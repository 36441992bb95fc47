"""Traces generated in a known domain — random walks and plans — for action-model learning.

:func:`generate_traces` makes ``n`` traces over some tasks (a grounded
:class:`~rltops.model.Domain`, its initial state and a goal): trace ``i`` is observed in task
``i mod len(tasks)``; walks choose among the applicable ground TOPs with a random generator
seeded by ``(seed, i)`` alone, so a trace does not depend on ``n`` and the same seed gives the
same file.  A plan trace starts after ``i // len(tasks)`` random steps from the initial state
(so repeated plans in one task differ) and follows the planner's plan (greedy best-first on
h_FF, bounded by ``max_nodes``, so it is deterministic) to the goal; a task without a goal, or
whose goal the planner does not reach from there, gives a walk instead.  Each state holds the
task's static facts too: a learner sees everything that is true.
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal as TypingLiteral

from rltops.learning.traces import Trace
from rltops.model import Atom, Domain, Literal, Top
from rltops.planning import PlanError, applicable_tops, build_tree, prescribed_plan, progress

__all__ = ["KINDS", "TraceTask", "generate_traces", "plan_from", "random_walk"]

Kind = TypingLiteral["walk", "plan", "both"]
KINDS: tuple[Kind, ...] = ("walk", "plan", "both")
"""``--kind``'s choices: walks only, plans only (walks where no plan is found), or alternating."""

PLAN_MAX_NODES = 200_000
"""The planner's node bound for a plan trace (a bound, not a clock: the file is reproducible)."""


@dataclass(frozen=True)
class TraceTask:
    """A task traces are observed in: its grounded domain, initial state and goal (if any)."""

    name: str
    domain: Domain
    initial: frozenset[Atom]
    goal: tuple[Literal, ...] | None = None


def _action(top: Top) -> Atom:
    return Atom(top.schema, top.args)


def random_walk(
    task: TraceTask, length: int, rng: random.Random, start: frozenset[Atom] | None = None
) -> tuple[list[frozenset[Atom]], list[Top]]:
    """Up to ``length`` steps, each a ground TOP applicable in the state chosen by ``rng``
    (stops early where none applies); the dynamic states visited and the TOPs taken."""
    state = task.initial if start is None else start
    states, tops = [state], []
    for _ in range(length):
        options = applicable_tops(task.domain, state)
        if not options:
            break
        top = options[rng.randrange(len(options))]
        state = progress(state, top, task.domain)
        states.append(state)
        tops.append(top)
    return states, tops


def plan_from(
    task: TraceTask, start: frozenset[Atom], max_nodes: int = PLAN_MAX_NODES
) -> tuple[Top, ...] | None:
    """The planner's plan from ``start`` to the task's goal (greedy best-first on h_FF, at
    most ``max_nodes`` nodes), or None when there is none found."""
    if task.goal is None:
        return None
    try:
        tree = build_tree(
            task.domain,
            task.goal,
            mode="lazy",
            initial=start,
            search="gbfs",
            mutexes=True,
            max_nodes=max_nodes,
        )
        tree.result.check()
        return prescribed_plan(tree, start)
    except PlanError:
        return None


def generate_traces(
    tasks: Sequence[TraceTask],
    n: int,
    seed: int,
    *,
    length: int = 20,
    kind: Kind = "both",
) -> list[Trace]:
    """``n`` traces over ``tasks`` (the module's docstring): walks of ``length`` steps, plans,
    or both alternating (even ``i`` a walk, odd ``i`` a plan)."""
    if not tasks:
        raise ValueError("generate_traces needs at least one task")
    out: list[Trace] = []
    for i in range(n):
        task = tasks[i % len(tasks)]
        rng = random.Random(f"rltops-traces:{seed}:{i}")
        want_plan = kind == "plan" or (kind == "both" and i % 2 == 1)
        made = "walk"
        states: list[frozenset[Atom]]
        tops: list[Top]
        if want_plan:
            prefix_states, prefix = random_walk(task, i // len(tasks), rng)
            plan = plan_from(task, prefix_states[-1])
            if plan is not None:
                states, tops = prefix_states, list(prefix)
                for top in plan:
                    states.append(progress(states[-1], top, task.domain))
                    tops.append(top)
                made = "plan"
        if made == "walk":
            states, tops = random_walk(task, length, rng)
        facts = task.domain.facts
        out.append(
            Trace(
                name=f"{task.name}-{made}-{i}",
                states=tuple(facts | s for s in states),
                actions=tuple(_action(t) for t in tops),
                problem=task.name,
                kind=made,
            )
        )
    return out
