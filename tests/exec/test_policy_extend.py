"""``TRPolicy.extend``: a policy over a growing set of TOPs (``--goal mission``'s) takes new
TOPs after the old ones without renumbering them, and refuses anything else."""

from __future__ import annotations

from collections.abc import Sequence

import pytest

import rltops
from rltops.exec.core import TRPolicy
from rltops.learning.schema import StateTables
from rltops.model import Atom, Top
from rltops.planning import build_tree

ROOMS = rltops.load("domains/five_rooms.tops")
FIRST = ("go24", "go02")
ORDERED = tuple(ROOMS.top(n) for n in FIRST) + tuple(t for t in ROOMS.tops if t.name not in FIRST)


def tables(tops: Sequence[Top]) -> StateTables:
    goal = ROOMS.goal("room4").condition
    return StateTables(tops, goal, ROOMS.facts, 1, monolithic=False)


def policy(n_tops: int, *, candidates: bool = False) -> TRPolicy:
    tops = ORDERED[:n_tops]
    tree = build_tree(ROOMS, "room4")
    return TRPolicy(tree, tops, tables(tops), 1, candidates=candidates)


def room(r: int) -> frozenset[Atom]:
    return frozenset({Atom("room", (str(r),))})


def test_extend_keeps_the_old_codes_and_numbers_the_new_tops_after_them() -> None:
    grown = policy(2)
    assert (grown.code(room(2)), grown.code(room(0))) == (0, 1)
    full = tables(ORDERED)
    grown.extend(ORDERED, full)
    assert (grown.code(room(2)), grown.code(room(0))) == (0, 1)
    assert grown.code(room(3)) == ORDERED.index(ROOMS.top("go32"))
    assert grown.width == len(ORDERED) + 1
    assert grown.tables is full


def test_extend_refuses_a_reordering_and_trq_rows() -> None:
    grown = policy(3)
    with pytest.raises(ValueError, match="first and in their order"):
        grown.extend(ORDERED[1:], tables(ORDERED[1:]))
    trq = policy(3, candidates=True)
    with pytest.raises(ValueError, match="candidates"):
        trq.extend(ORDERED, tables(ORDERED))
