"""Analyses of ground STRIPS operators from an initial state: reachability, h_add/h_max, h².

Pure functions over atoms; no graph library.  They serve the regression
planner (:mod:`rltops.planning.trtree`): atom (and atom pair) costs order the
frontier of a best-first search, mutexes prune conditions that no state
reachable from the initial state satisfies.  All of them ignore negative
preconditions and the implicit deletes of ``exclusive`` predicates, so they
over-approximate what is reachable: an atom called unreachable, or a pair
called a mutex, really is, and h_max and h² never overestimate a cost.
Operators carry their cost (a TOP's ``cost``, 1 unless declared).

An operator here is an :class:`Operator` (positive pre-image atoms, added atoms,
deleted atoms); :func:`operators_of` turns ground TOPs into operators.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal as TypingLiteral

from rltops.model import Atom, Top

__all__ = [
    "HeuristicKind",
    "Operator",
    "atom_costs",
    "best_supporters",
    "h2_mutexes",
    "operators_of",
    "reachable_atoms",
]

HeuristicKind = TypingLiteral["add", "max"]


@dataclass(frozen=True, slots=True)
class Operator:
    """A ground STRIPS operator: applicable when ``pre`` holds; deletes, then adds; ``cost``."""

    name: str
    pre: frozenset[Atom]
    add: frozenset[Atom]
    delete: frozenset[Atom]
    cost: float = 1
    """What applying it costs: a TOP's declared ``cost`` (an int), or a learnt one (a float)."""


def operators_of(tops: Iterable[Top], static: frozenset[str] = frozenset()) -> list[Operator]:
    """The STRIPS reading of ground TOPs: positive pre-image atoms, made-true and made-false atoms.

    Negative pre-image literals are dropped (a relaxation).  An atom both made
    true and made false counts as added, as in PDDL.
    """
    out: list[Operator] = []
    for top in tops:
        pre = frozenset(
            lit.atom for lit in top.pre if lit.positive and lit.atom.predicate not in static
        )
        add = frozenset(lit.atom for lit in top.makes_true if lit.positive)
        delete = frozenset(lit.atom for lit in top.makes_true if not lit.positive) - add
        out.append(Operator(top.name, pre, add, delete, top.cost))
    return out


def reachable_atoms(operators: Iterable[Operator], initial: Iterable[Atom]) -> frozenset[Atom]:
    """Atoms true in some state of the delete relaxation from ``initial``."""
    ops = list(operators)
    reached = set(initial)
    waiting: dict[Atom, list[int]] = {}
    missing = [0] * len(ops)
    ready: list[int] = []
    for i, op in enumerate(ops):
        need = [a for a in op.pre if a not in reached]
        missing[i] = len(need)
        for a in need:
            waiting.setdefault(a, []).append(i)
        if not need:
            ready.append(i)
    while ready:
        op = ops[ready.pop()]
        for a in op.add:
            if a in reached:
                continue
            reached.add(a)
            for j in waiting.pop(a, ()):
                missing[j] -= 1
                if not missing[j]:
                    ready.append(j)
    return frozenset(reached)


def atom_costs(
    operators: Iterable[Operator], initial: Iterable[Atom], kind: HeuristicKind = "add"
) -> dict[Atom, float]:
    """h_add or h_max cost of every reachable atom from ``initial``.

    ``cost(p) = 0`` for initial atoms, else the least ``cost(o) + agg(cost(pre))``
    over the operators ``o`` adding ``p``, ``agg`` being the sum (``add``) or the
    maximum (``max``).  Unreachable atoms are missing from the result.  A
    generalised Dijkstra: each operator fires once, when its last pre-image atom
    is settled.
    """
    return _atom_costs(operators, initial, kind)[0]


def best_supporters(
    operators: Iterable[Operator], initial: Iterable[Atom], kind: HeuristicKind = "add"
) -> tuple[dict[Atom, float], dict[Atom, Operator]]:
    """:func:`atom_costs` and, for each reachable non-initial atom, the operator that set its
    cost (its *best supporter*, the first to reach the least cost): what FF's relaxed plans
    are extracted from."""
    return _atom_costs(operators, initial, kind)


def _atom_costs(
    operators: Iterable[Operator], initial: Iterable[Atom], kind: HeuristicKind
) -> tuple[dict[Atom, float], dict[Atom, Operator]]:
    if kind not in ("add", "max"):
        raise ValueError(f"unknown heuristic {kind!r} (heuristics: add, max)")
    ops = list(operators)
    cost: dict[Atom, float] = {}
    best: dict[Atom, float] = {}
    support: dict[Atom, int] = {}
    heap: list[tuple[float, int, Atom]] = []
    tie = 0
    for a in set(initial):
        best[a] = 0
        heap.append((0, tie, a))
        tie += 1
    heapq.heapify(heap)
    waiting: dict[Atom, list[int]] = {}
    missing = [len(op.pre) for op in ops]
    acc: list[float] = [0] * len(ops)
    for i, op in enumerate(ops):
        for a in op.pre:
            waiting.setdefault(a, []).append(i)

    def fire(i: int) -> None:
        nonlocal tie
        value = ops[i].cost + acc[i]
        for a in ops[i].add:
            if a not in cost and value < best.get(a, value + 1):
                best[a] = value
                support[a] = i
                heapq.heappush(heap, (value, tie, a))
                tie += 1

    for i, op in enumerate(ops):
        if not op.pre:
            fire(i)
    while heap:
        value, _, a = heapq.heappop(heap)
        if a in cost:
            continue
        cost[a] = value
        for i in waiting.get(a, ()):
            acc[i] = acc[i] + value if kind == "add" else max(acc[i], value)
            missing[i] -= 1
            if not missing[i]:
                fire(i)
    return cost, {a: ops[i] for a, i in support.items() if a in cost and best[a] == cost[a]}


def h2_mutexes(
    operators: Iterable[Operator], initial: Iterable[Atom]
) -> tuple[frozenset[Atom], dict[Atom, frozenset[Atom]]]:
    """Reachable atoms and, for each, the reachable atoms it is never true with (h², Haslum 2000).

    A pair of atoms is *reachable* when it holds in the initial state or some
    operator, applicable where its pre-image atoms and their pairs are
    reachable, adds one atom while the other is added too or survives (is not
    deleted and is reachable together with the whole pre-image).  Every other
    pair of reachable atoms is a mutex: no state reachable from ``initial``
    holds both.  Polynomial: the fixpoint costs about operators × atoms per round.
    """
    ops = [op for op in operators]
    init = set(initial)
    codes: dict[Atom, int] = {}
    names: list[Atom] = []

    def code(a: Atom) -> int:
        c = codes.get(a)
        if c is None:
            c = codes[a] = len(names)
            names.append(a)
        return c

    coded = [
        (
            frozenset(code(a) for a in op.pre),
            frozenset(code(a) for a in op.add),
            frozenset(code(a) for a in op.delete),
        )
        for op in ops
    ]
    start = frozenset(code(a) for a in init)
    reached: set[int] = set(start)
    partners: dict[int, set[int]] = {c: set(start) for c in start}  # includes c itself
    changed = True
    while changed:
        changed = False
        for pre, add, delete in coded:
            if not pre <= reached:
                continue
            if any(not pre <= partners[p] for p in pre):
                continue
            # atoms that can hold together with the whole pre-image (and not deleted)
            if pre:
                it = iter(pre)
                keep = set(partners[next(it)])
                for p in it:
                    keep &= partners[p]
            else:
                keep = set(reached)
            keep -= delete
            for a in add:
                if a not in reached:
                    reached.add(a)
                    partners[a] = {a}
                    changed = True
            for a in add:
                mine = partners[a]
                new = (add | keep) - mine
                if new:
                    changed = True
                    mine |= new
                    for b in new:
                        partners[b].add(a)
    reached_atoms = frozenset(names[c] for c in reached)
    mutex: dict[Atom, frozenset[Atom]] = {}
    for c in reached:
        others = reached - partners[c]
        if others:
            mutex[names[c]] = frozenset(names[o] for o in others)
    return reached_atoms, mutex
