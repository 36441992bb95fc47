"""The planner's encoding: a domain's literals as small ints, its TOPs indexed by them.

Internal to :mod:`rltops.planning` (the tree answers in literals, never in codes).  Atoms are
numbered from 0 in first-seen order; a literal's *code* is ``2 * atom + positive``, so the
two literals on one atom are neighbours and a condition is a ``frozenset[int]`` whose hashing
is an int's, not a dataclass's.  The arithmetic on codes lives in the helpers below (and in
the per-code tables of :class:`Engine`, for the inner loop of :meth:`Engine.regress`); no
other module of the planner touches the bits.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from rltops.model import Atom, Domain, Literal, Top
from rltops.planning.regression import Condition, Group, atom_groups

__all__ = [
    "NO_ATOM",
    "UNREACHABLE",
    "CodedTop",
    "Engine",
    "asserted_atoms",
    "atom_of",
    "is_positive",
    "literal_code",
    "marks_unreachable",
    "opposite",
    "positive_atoms",
    "positive_code",
]


def literal_code(atom: int, positive: bool) -> int:
    """The code of the literal on atom code ``atom``: ``2 * atom + positive``."""
    return 2 * atom + positive


def positive_code(atom: int) -> int:
    """The code of the positive literal on atom code ``atom`` (mutex sets hold atoms, nodes codes)."""
    return literal_code(atom, True)


def atom_of(code: int) -> int:
    """The atom code a literal code is about (either polarity)."""
    return code >> 1


def is_positive(code: int) -> bool:
    """Whether a literal code asserts its atom (rather than its negation)."""
    return code & 1 == 1


def opposite(code: int) -> int:
    """The code of the literal's negation (the other literal on the same atom)."""
    return code ^ 1


def positive_atoms(code: Iterable[int]) -> set[int]:
    """The atom codes a condition asserts (mutexes look at these only)."""
    return {atom_of(c) for c in code if is_positive(c)}


def asserted_atoms(code: Iterable[int]) -> list[int]:
    """The atom codes a condition asserts, as a list (heuristics look at these only)."""
    return [atom_of(c) for c in code if is_positive(c)]


NO_ATOM = -1
"""Not an atom code: stands in a mutex set for "mutex with everything" (see :data:`UNREACHABLE`)."""

UNREACHABLE: frozenset[int] = frozenset([NO_ATOM])
"""The mutex set of an atom that no state reachable from the initial state holds.

Any condition asserting such an atom is impossible; a TOP needing it is dead.  Real mutex
sets hold atom codes only (>= 0), so :func:`marks_unreachable` tells this marker apart."""


def marks_unreachable(mutex: frozenset[int] | set[int]) -> bool:
    """Whether a mutex set is (or was merged with) the :data:`UNREACHABLE` marker."""
    return NO_ATOM in mutex


@dataclass(frozen=True, slots=True)
class CodedTop:
    """A ground TOP as codes: what it makes true, its dynamic pre-image, its exclusive groups."""

    top: Top
    made: frozenset[int]
    pre: frozenset[int]
    exclusive: dict[int, int]  # exclusive group -> the atom code the TOP makes true
    index: int = 0  # position in Engine.tops
    cost: float = 1
    """What one execution costs a plan: the TOP's declared ``cost``, or the override given."""


class Engine:
    """The domain's literals as small ints and its TOPs indexed by the codes they make true.

    :meth:`regress` is :func:`~rltops.planning.regression.regress` on codes (same rules; the
    tests check one against the other).  Planner conditions hold no static literals (goals
    are normalised and pre-images are dynamic), so no facts are needed.  ``costs`` overrides
    the declared cost of the ground TOPs it names (learnt costs, docs/models.md).
    """

    def __init__(self, domain: Domain, costs: Mapping[str, float] | None = None) -> None:
        self.domain = domain
        self.priced = bool(costs)
        """Whether some TOP's cost was overridden (the heuristics then read the overrides)."""
        self._functional = domain.functional
        self.atom_codes: dict[Atom, int] = {}
        """Atom -> its code, for every atom some TOP or the goal mentions."""
        self.atoms: list[Atom] = []
        # the groups of each atom code (an exclusive predicate, a key of equal values): ids
        self.groups: list[tuple[int, ...]] = []
        # per literal code, for the inner loop of regress (see the helpers above)
        self._negation: list[int] = []  # opposite(code)
        self._code_groups: list[tuple[int, ...]] = []  # groups[atom_of(code)]
        self._asserted_groups: list[tuple[int, ...]] = []  # the same when positive, else ()
        self._groups: dict[Group, int] = {}
        self.tops: list[CodedTop] = []
        self._by_code: dict[int, list[int]] = {}
        self._by_group: dict[int, list[int]] = {}
        static = domain.static_predicates
        asserted_groups = self._asserted_groups
        # codes are handed out in the order of the TOPs' own tuples (post, effects,
        # pre), so they are the same in every process; int sets iterate deterministically
        for top in domain.tops:
            pre_lits = top.pre
            if static:
                if any(
                    lit.atom.predicate in static and lit.positive != (lit.atom in domain.facts)
                    for lit in pre_lits
                ):
                    continue  # a false static pre-image: the TOP never applies
                pre_lits = tuple(lit for lit in pre_lits if lit.atom.predicate not in static)
            made = self.encode((*top.post, *top.effects))  # == top.makes_true
            pre = self.encode(pre_lits)
            excl = {g: atom_of(c) for c in made for g in asserted_groups[c]}
            i = len(self.tops)
            cost = top.cost if costs is None else costs.get(top.name, top.cost)
            self.tops.append(CodedTop(top, made, pre, excl, i, cost))
            for c in made:  # each list stays in TOP order
                self._by_code.setdefault(c, []).append(i)
            for g in excl:
                self._by_group.setdefault(g, []).append(i)

    def atom(self, atom: Atom) -> int:
        """The atom's code, handed out (with its exclusive groups) on first sight."""
        code = self.atom_codes.get(atom)
        if code is None:
            code = len(self.atoms)
            self.atom_codes[atom] = code
            self.atoms.append(atom)
            if atom.predicate in self._functional:
                ids = self._groups
                mine = tuple(ids.setdefault(g, len(ids)) for g in atom_groups(atom, self.domain))
            else:
                mine = ()
            self.groups.append(mine)
            # the entries of its two literal codes: negative, then positive
            self._negation += (literal_code(code, True), literal_code(code, False))
            self._code_groups += (mine, mine)
            self._asserted_groups += ((), mine)
        return code

    def encode(self, literals: Iterable[Literal]) -> frozenset[int]:
        """The codes of ``literals`` (atoms seen for the first time get codes)."""
        return frozenset(literal_code(self.atom(lit.atom), lit.positive) for lit in literals)

    def decode(self, code: frozenset[int]) -> Condition:
        """The condition a set of codes stands for."""
        return frozenset(Literal(self.atoms[atom_of(c)], is_positive(c)) for c in code)

    def state(self, atoms: Iterable[Atom]) -> frozenset[int]:
        """Atom codes of a state; atoms no condition mentions are left out (they never matter)."""
        known = self.atom_codes
        return frozenset(known[a] for a in atoms if a in known)

    @staticmethod
    def holds(code: frozenset[int], state: frozenset[int]) -> bool:
        """Whether the coded condition holds in the coded state (closed world)."""
        return all((atom_of(c) in state) == is_positive(c) for c in code)

    def candidates(self, code: frozenset[int]) -> list[CodedTop]:
        """TOPs making some literal of ``code`` true, in the domain's order."""
        ids: set[int] = set()
        for c in code:  # order-independent: a set, sorted below
            found = self._by_code.get(c)
            if found:
                ids.update(found)
            if not is_positive(c):
                atom = atom_of(c)
                positive = positive_code(atom)
                for g in self.groups[atom]:
                    # not p(y) is also made true by any TOP making another atom of its group true
                    ids.update(
                        i for i in self._by_group.get(g, ()) if positive not in self.tops[i].made
                    )
        return [self.tops[i] for i in sorted(ids)]

    def regress(self, code: frozenset[int], top: CodedTop) -> frozenset[int] | None:
        """The pre-image of ``code`` through ``top`` (None: it does not achieve or it clashes)."""
        made = top.made
        excl = top.exclusive
        # the planner's hottest loop: per-code tables instead of helper calls
        negation, code_groups = self._negation, self._code_groups
        achieved = False
        rest: list[int] = []
        for c in code:  # order-independent: a set and a boolean
            if c in made:
                achieved = True
                continue
            if negation[c] in made:
                return None  # the TOP makes the literal's negation true
            if excl:
                shared = False
                for g in code_groups[c]:
                    if g in excl:
                        shared = True
                        break
                if shared:
                    if is_positive(c):
                        return None  # p(y) while the TOP makes p(x) of its group true
                    achieved = True  # not p(y): implied by p(x)
                    continue
            rest.append(c)
        if not achieved:
            return None
        result = top.pre.union(rest)
        asserted_groups = self._asserted_groups
        seen: set[int] = set()
        for c in result:  # order-independent: a boolean
            if negation[c] in result:
                return None
            for g in asserted_groups[c]:  # two asserted atoms of one group clash
                if g in seen:
                    return None
                seen.add(g)
        return result
