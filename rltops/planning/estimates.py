"""What the planner knows from a start state: heuristic values and h² mutexes, by atom code.

The analyses themselves are :mod:`rltops.strips` (pure functions over ground operators); this
module computes the ones a search asked for once, re-indexes them by the codes of
:mod:`rltops.planning.encoding`, and evaluates them on coded conditions.  h² is one table:
when the heuristic needs its pair costs, the mutexes are read off the same table
(:func:`mutexes_from_pairs`) instead of running h²'s fixpoint a second time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

from rltops.model import Atom, Domain
from rltops.planning.choices import Heuristic
from rltops.planning.encoding import (
    NO_ATOM,
    UNREACHABLE,
    Engine,
    asserted_atoms,
    marks_unreachable,
    positive_atoms,
    positive_code,
)
from rltops.planning.pair_costs import h2_costs
from rltops.planning.regression import State
from rltops.strips.lmcut import LMCut
from rltops.strips.relaxed import (
    Operator,
    atom_costs,
    best_supporters,
    h2_mutexes,
    operators_of,
)

__all__ = [
    "H2_MAX_OPERATORS",
    "LMCUT_H2_AFTER",
    "LMCUT_TRIAL",
    "LMCUT_WORTH",
    "Estimates",
    "mutexes_from_pairs",
]

H2_MAX_OPERATORS = 2_000
"""Ground TOPs up to which h² (its mutexes and pair costs) is computed; past it the planner says
so and goes on without (measured: 8,000 TOPs took 12 s and 2.8 GB)."""
LMCUT_H2_AFTER = 300
LMCUT_TRIAL = 2000
LMCUT_WORTH = 50
"""A* with LM-cut orders nodes by h_max until they are popped; after ``LMCUT_H2_AFTER``
LM-cut evaluations (a long search) by h² (its table costs little, importing numpy for it
more than a small task's whole search).  LM-cut is dropped (h² goes on, still admissible)
when after ``LMCUT_TRIAL`` evaluations fewer than one in ``LMCUT_WORTH`` raised a node's f."""


def mutexes_from_pairs(
    atoms: list[Atom], pairs: list[list[float]]
) -> tuple[frozenset[Atom], dict[Atom, frozenset[Atom]]]:
    """:func:`~rltops.strips.relaxed.h2_mutexes` read off an h² table (:func:`h2_costs`'s).

    An atom is reachable when its own cost is finite; two reachable atoms are mutex when their
    pair's cost is infinite.  Same result as ``h2_mutexes`` (both are h²'s fixpoint; the tests
    compare them), without computing h² a second time when its costs are already there.
    """
    inf = math.inf
    reached = [i for i, row in enumerate(pairs) if row[i] < inf]
    mutex: dict[Atom, frozenset[Atom]] = {}
    for i in reached:
        row = pairs[i]
        others = [j for j in reached if row[j] == inf]
        if others:
            mutex[atoms[i]] = frozenset(atoms[j] for j in others)
    return frozenset(atoms[i] for i in reached), mutex


class Estimates:
    """The heuristic and the mutexes of one search, computed once from its initial state.

    Without an initial state (or with ``blind`` and no mutexes) nothing is computed:
    :attr:`guided` is false, :meth:`h` is 0 and :attr:`mutex` is ``None``.  With ``lmcut`` the
    search asks :meth:`lmcut` for a node's exact value when it is popped; :meth:`h` is then
    h_max, and h² once the search turns out long (``LMCUT_H2_AFTER`` evaluations).
    """

    def __init__(
        self,
        engine: Engine,
        domain: Domain,
        heuristic: Heuristic,
        initial: State | None,
        mutexes: bool,
    ) -> None:
        self._engine = engine
        self._domain = domain
        self.cost: list[float] | None = None
        """Atom code -> its cost (math.inf: unreachable); ``None``: no heuristic."""
        self._pair: list[list[float]] | None = None  # h²: atom code x atom code -> cost
        self._support: list[tuple[float, frozenset[int]] | None] = []  # FF: (cost, pre atoms)
        self.mutex: list[frozenset[int]] | None = None
        """Atom code -> the atom codes it is mutex with (:data:`UNREACHABLE`: never holds)."""
        self.top_dead: list[bool] = []
        """Per coded TOP: whether its pre-image never holds in a reachable state."""
        self.top_mutex: list[frozenset[int]] = []
        """Per coded TOP: the positive literal codes mutex with some atom of its pre-image."""
        self.lm: LMCut | None = None
        """LM-cut, evaluated lazily when a node is popped (``None``: not used, or dropped)."""
        self._lm_code: list[int] = []
        self.lm_calls = 0
        self.lm_raised = 0
        """LM-cut evaluations that raised a node's f: LM-cut stops when they are rare."""
        self._later_h2: tuple[list[Operator], State] | None = None
        self.notes: list[str] = []
        """What was left out to stay within bounds (h² on a very large task), to be told."""
        self.seconds = 0.0
        """Time spent computing atom costs and mutexes."""
        self.h: Callable[[frozenset[int]], float] = self._zero
        """The heuristic value of a coded condition (its asserted atoms) from the initial state."""
        if initial is not None and (heuristic != "blind" or mutexes):
            began = time.perf_counter()
            self._analyse(initial, heuristic, mutexes)
            self.seconds = time.perf_counter() - began

    @property
    def guided(self) -> bool:
        """Whether a heuristic was computed (conditions of infinite value are then dropped)."""
        return self.cost is not None

    def _analyse(self, initial: State, heuristic: Heuristic, mutexes: bool) -> None:
        """Atom (pair) costs and h² mutexes from ``initial``, indexed by atom code."""
        engine = self._engine
        ops = operators_of((t.top for t in engine.tops), self._domain.static_predicates)
        if engine.priced:  # learnt costs: the heuristics price what g prices, so stay admissible
            ops = [replace(op, cost=t.cost) for op, t in zip(ops, engine.tops, strict=True)]
        atoms = engine.atoms
        if heuristic in ("add", "max"):
            table = atom_costs(ops, initial, heuristic)
            self.cost = [float(table.get(a, math.inf)) for a in atoms]
            self.h = self._h_max if heuristic == "max" else self._h_add
        elif heuristic == "ff":
            table, support = best_supporters(ops, initial, "add")
            self.cost = [float(table.get(a, math.inf)) for a in atoms]
            self._support = [self._supporter(support.get(a), initial) for a in atoms]
            self.h = self._h_ff
        if heuristic == "lmcut":  # h_max (its first round) orders nodes until they are popped
            lm = self.lm = LMCut(ops, initial)
            self._lm_code = [lm.atom_code(a) for a in atoms]
            self.cost = [lm.value[c] if c >= 0 else math.inf for c in self._lm_code]
            self.h = self._h_max
        large = len(ops) > H2_MAX_OPERATORS  # h² costs operators × atoms² per round
        if large and (mutexes or heuristic == "h2"):
            self.notes.append(
                f"h² skipped: {len(ops):,} ground TOPs, more than the {H2_MAX_OPERATORS:,} it is "
                "computed for (its pairs would cost gigabytes); planning goes on without "
                + ("mutexes" if mutexes else "h², with h_max")
            )
            mutexes = False
            if heuristic == "h2":
                table = atom_costs(ops, initial, "max")
                self.cost = [float(table.get(a, math.inf)) for a in atoms]
                self.h = self._h_max
        pairs: tuple[list[Atom], list[list[float]]] | None = None
        if heuristic == "h2" and not large:
            pairs = h2_costs(ops, initial)
            self._use_pairs(*pairs)
        elif heuristic == "lmcut" and not large:
            # computed if the search turns out long; the mutexes below do not wait for it
            # (h²'s fixpoint alone is cheaper than importing numpy for its costs)
            self._later_h2 = (ops, initial)
        if mutexes:
            reached, mutex = mutexes_from_pairs(*pairs) if pairs else h2_mutexes(ops, initial)
            codes = engine.atom_codes
            mutex_of = self.mutex = [
                frozenset(codes[b] for b in mutex.get(a, ()) if b in codes)
                if a in reached
                else UNREACHABLE
                for a in atoms
            ]
            for coded in engine.tops:
                pre_atoms = positive_atoms(coded.pre)
                clash: set[int] = set()
                for a in pre_atoms:
                    clash.update(mutex_of[a])
                self.top_dead.append(marks_unreachable(clash) or not clash.isdisjoint(pre_atoms))
                self.top_mutex.append(frozenset(positive_code(b) for b in clash if b != NO_ATOM))

    def _use_pairs(self, names: list[Atom], pairs: list[list[float]]) -> None:
        """Adopt an h² table (and its atom costs), re-indexed by atom code."""
        atoms = self._engine.atoms
        where = {a: i for i, a in enumerate(names)}
        index = [where.get(a, -1) for a in atoms]
        inf = math.inf
        self._pair = [
            [pairs[i][j] if i >= 0 and j >= 0 else inf for j in index]
            if i >= 0
            else [inf] * len(atoms)
            for i in index
        ]
        self.cost = [self._pair[c][c] for c in range(len(atoms))]
        self.h = self._h_pairs

    def _supporter(
        self, op: Operator | None, initial: State
    ) -> tuple[float, frozenset[int]] | None:
        """An atom's best supporter as (cost, codes of its pre-image atoms); None: initial."""
        if op is None:
            return None
        known = self._engine.atom_codes
        return op.cost, frozenset(known[a] for a in op.pre if a in known and a not in initial)

    # -- the heuristics, one method each (``h`` is bound to the one in use) ------------------

    @staticmethod
    def _zero(code: frozenset[int]) -> float:
        """blind (or nothing computed): every condition is 0."""
        return 0.0

    def _h_max(self, code: frozenset[int]) -> float:
        """h_max: the largest cost of an asserted atom."""
        cost = self.cost
        assert cost is not None
        atoms = asserted_atoms(code)
        return max(cost[a] for a in atoms) if atoms else 0.0

    def _h_add(self, code: frozenset[int]) -> float:
        """h_add: the summed costs of the asserted atoms."""
        cost = self.cost
        assert cost is not None
        atoms = asserted_atoms(code)
        return sum(cost[a] for a in atoms) if atoms else 0.0

    def _h_pairs(self, code: frozenset[int]) -> float:
        """h²: the largest cost of a pair of asserted atoms (an atom with itself included)."""
        pair = self._pair
        assert pair is not None
        atoms = asserted_atoms(code)
        best = 0.0
        for i, a in enumerate(atoms):
            row = pair[a]
            for b in atoms[i:]:
                v = row[b]
                if v > best:
                    best = v
        return best

    def _h_ff(self, code: frozenset[int]) -> float:
        """FF's estimate: the cost of a relaxed plan of best supporters reaching the atoms."""
        cost = self.cost
        assert cost is not None
        support = self._support
        seen: set[int] = set()
        total = 0.0
        todo = asserted_atoms(code)
        while todo:
            a = todo.pop()
            if a in seen:
                continue
            seen.add(a)
            if math.isinf(cost[a]):
                return math.inf
            entry = support[a]
            if entry is None:
                continue  # an initial atom
            c, pre = entry
            total += c
            todo.extend(pre)
        return total

    # -- LM-cut on demand and the mutexes --------------------------------------------------

    def lmcut(self, code: frozenset[int]) -> float:
        """LM-cut's value of a coded condition (counted; the ``LMCUT_H2_AFTER``-th call
        computes the h² table, which orders the nodes not yet popped from then on)."""
        lm = self.lm
        assert lm is not None
        lm_codes = self._lm_code
        value = lm([lm_codes[a] for a in asserted_atoms(code)])
        self.lm_calls += 1
        if self.lm_calls == LMCUT_H2_AFTER and self._later_h2 is not None:
            began = time.perf_counter()
            self._use_pairs(*h2_costs(*self._later_h2))
            self._later_h2 = None
            self.seconds += time.perf_counter() - began
        return value

    def lmcut_idle(self) -> bool:
        """Drop LM-cut when, after ``LMCUT_TRIAL`` evaluations, it hardly ever raised f; whether
        it is dropped (the search goes on with :meth:`h`, still a lower bound)."""
        if self.lm_calls >= LMCUT_TRIAL and self.lm_raised * LMCUT_WORTH < self.lm_calls:
            self.lm = None
            return True
        return False

    def impossible(self, code: frozenset[int]) -> bool:
        """Whether no state reachable from the initial state satisfies the condition (h²)."""
        mutex = self.mutex
        assert mutex is not None
        atoms = positive_atoms(code)
        for a in atoms:
            m = mutex[a]
            if m and (marks_unreachable(m) or not m.isdisjoint(atoms)):
                return True
        return False
