"""The resolved domain model: frozen dataclasses, standard library only.

Everything the planner, the learners and the executors need is here; nothing
here knows about syntax or files.  Constants are strings (``"0"`` for the
integer constant ``0``): identifiers cannot start with a digit, so the two
never collide.

Semantics (STRIPS, as used by the planner):

* a *condition* is a conjunction of literals; ``true`` is the empty conjunction;
* a ground :class:`Top` ``T`` *makes true* every literal of its post-condition
  and of its side effects; a positive literal ``p`` made true also makes false
  every other atom of ``p``'s predicate when that predicate is ``exclusive``;
* static predicates never change; their atoms are the domain's ``facts``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal as TypingLiteral
from typing import TypeVar

from rltops.errors import Diagnostic, Span, UsageError

__all__ = [
    "TILE_MINIMUM",
    "Atom",
    "Constraint",
    "Domain",
    "EnvValue",
    "Environment",
    "Goal",
    "Init",
    "Literal",
    "Param",
    "Predicate",
    "Top",
    "TopSchema",
    "TypeDef",
    "condition_holds",
    "format_condition",
]

EnvValue = str | int | float | bool

TILE_MINIMUM: Mapping[str, int] = {"tilings": 1, "resolution": 1, "memory": 0}
"""The keys that choose a tile coding (on an ``environment`` line or a TOP's ``tiles(…)``) and
the least whole number each takes (``memory = 0``: the default size): the one statement of the
rule that the ``.tops`` resolver, the executor and the tile coding each check at their point."""


@dataclass(frozen=True, slots=True, order=True)
class Atom:
    """A predicate applied to arguments: ground (constants) or lifted (parameters too)."""

    predicate: str
    args: tuple[str, ...] = ()

    def __str__(self) -> str:
        if not self.args:
            return self.predicate
        return f"{self.predicate}({','.join(self.args)})"


@dataclass(frozen=True, slots=True, order=True)
class Literal:
    """An atom or its negation."""

    atom: Atom
    positive: bool = True

    def negate(self) -> Literal:
        """The opposite literal on the same atom (``p`` ↔ ``not p``)."""
        return Literal(self.atom, not self.positive)

    def __str__(self) -> str:
        return str(self.atom) if self.positive else f"not {self.atom}"


def condition_holds(
    condition: Iterable[Literal], atoms: AbstractSet[Atom], facts: AbstractSet[Atom] = frozenset()
) -> bool:
    """Closed-world truth of a conjunction over dynamic ``atoms`` and static ``facts``.

    The one definition shared by the planner, the environments and the
    reinforcement schema.
    """
    return all(((lit.atom in atoms) or (lit.atom in facts)) == lit.positive for lit in condition)


def format_condition(literals: tuple[Literal, ...] | frozenset[Literal]) -> str:
    """Text of a conjunction, ``true`` when empty; sets are sorted so text is deterministic."""
    items = sorted(literals) if isinstance(literals, frozenset) else list(literals)
    return " and ".join(str(lit) for lit in items) if items else "true"


@dataclass(frozen=True, slots=True)
class Param:
    """A typed parameter of a predicate or a TOP schema."""

    name: str
    type: str


@dataclass(frozen=True, slots=True)
class TypeDef:
    """A finite type: an ordered set of constants."""

    name: str
    constants: tuple[str, ...]
    span: Span | None = field(default=None, compare=False)


@dataclass(frozen=True, slots=True)
class Predicate:
    """A predicate declaration; ``exclusive``: at most one atom holds; ``static``: given by facts.

    ``keys`` are functional dependencies (``exclusive(x)``): for each tuple of
    argument positions, at most one atom with the same values there holds
    (``on(x, y) exclusive(x)``: a block is on one thing).  ``exclusive`` is the
    key of no position.
    """

    name: str
    params: tuple[Param, ...] = ()
    exclusive: bool = False
    static: bool = False
    span: Span | None = field(default=None, compare=False)
    keys: tuple[tuple[int, ...], ...] = ()

    @property
    def arity(self) -> int:
        """How many arguments its atoms take."""
        return len(self.params)


@dataclass(frozen=True, slots=True)
class Constraint:
    """A ``where`` test used when grounding: a static literal, or ``left = right`` / ``left != right``."""

    kind: TypingLiteral["literal", "eq", "neq"]
    literal: Literal | None = None
    left: str = ""
    right: str = ""

    def __str__(self) -> str:
        if self.kind == "literal":
            assert self.literal is not None
            return str(self.literal)
        return f"{self.left} {'=' if self.kind == 'eq' else '!='} {self.right}"


@dataclass(frozen=True, slots=True)
class TopSchema:
    """A TOP as written: parameters, ``where`` filter, lifted pre/post/effects, and its cost.

    ``cost`` (a non-negative integer, 1 unless declared) is what executing one
    of its ground TOPs costs a plan; cost-optimal planning minimises the sum.
    """

    name: str
    params: tuple[Param, ...]
    where: tuple[Constraint, ...]
    pre: tuple[Literal, ...]
    post: tuple[Literal, ...]
    effects: tuple[Literal, ...] = ()
    span: Span | None = field(default=None, compare=False)
    cost: int = 1
    sees: tuple[str, ...] = ()
    """The features its behaviour depends on (``sees``); () = the whole low-level state."""
    sees_spans: tuple[Span, ...] = field(default=(), compare=False)
    """Where each of ``sees`` is written, for diagnostics."""
    tiles: tuple[tuple[str, EnvValue], ...] = ()
    """Its own tile coding (``tiles(tilings = …, resolution = …, memory = …)``), as written;
    a key not given keeps the ``environment`` line's choice."""
    tiles_span: Span | None = field(default=None, compare=False)
    """Where the ``tiles(…)`` clause is written, for diagnostics."""


@dataclass(frozen=True)
class Top:
    """A ground teleo-operator: executing it while ``pre`` holds eventually makes ``post`` true.

    ``pre`` holds only dynamic literals: static ones were checked when grounding.
    ``cost`` is its schema's (1 unless declared); ``sees`` its schema's abstraction and
    ``tiles`` its schema's tile coding.
    """

    name: str
    schema: str
    args: tuple[str, ...]
    pre: tuple[Literal, ...]
    post: tuple[Literal, ...]
    effects: tuple[Literal, ...] = ()
    cost: int = 1
    sees: tuple[str, ...] = ()
    """The low-level features its behaviour depends on (its Q-module's state); () = all."""
    tiles: tuple[tuple[str, EnvValue], ...] = ()
    """Its schema's own tile coding on a continuous world (``tiles(…)``); () = the defaults."""

    @cached_property
    def pre_set(self) -> frozenset[Literal]:
        """The pre-image as a set, built once (regression unions it with what remains)."""
        return frozenset(self.pre)

    @cached_property
    def post_set(self) -> frozenset[Literal]:
        """The post-condition as a set, computed once."""
        return frozenset(self.post)

    @cached_property
    def makes_true(self) -> frozenset[Literal]:
        """Literals true after the TOP succeeds: its post-condition and its side effects."""
        return frozenset(self.post) | frozenset(self.effects)

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True, slots=True)
class Goal:
    """A named goal condition."""

    name: str
    condition: tuple[Literal, ...]
    span: Span | None = field(default=None, compare=False)


@dataclass(frozen=True, slots=True)
class Init:
    """A named initial state: the dynamic atoms that hold (every other dynamic atom is false)."""

    name: str
    atoms: tuple[Atom, ...]
    span: Span | None = field(default=None, compare=False)


@dataclass(frozen=True, slots=True)
class Environment:
    """The ``environment NAME(key = value, ...)`` binding of a domain to an executor."""

    name: str
    params: tuple[tuple[str, EnvValue], ...] = ()
    span: Span | None = field(default=None, compare=False)

    def get(self, key: str, default: EnvValue | None = None) -> EnvValue | None:
        """The value given for ``key``, else ``default`` (params are kept in order, as written)."""
        for k, v in self.params:
            if k == key:
                return v
        return default


_T = TypeVar("_T")


def _lookup(
    domain: Domain, table: Mapping[str, _T], name: str, what: str, listing: str | None = None
) -> _T:
    """``table[name]``, or an error naming the domain (and, with ``listing``, what there is)."""
    try:
        return table[name]
    except KeyError:
        known = f" ({listing}: {', '.join(table) or 'none'})" if listing else ""
        raise UsageError(f"domain {domain.name!r} has no {what} {name!r}{known}") from None


@dataclass(frozen=True)
class Domain:
    """A resolved, grounded domain: the single input of planning, learning and execution."""

    name: str
    types: tuple[TypeDef, ...] = ()
    predicates: tuple[Predicate, ...] = ()
    facts: frozenset[Atom] = frozenset()
    schemas: tuple[TopSchema, ...] = ()
    tops: tuple[Top, ...] = ()
    goals: tuple[Goal, ...] = ()
    environment: Environment | None = None
    path: str = field(default="<string>", compare=False)
    inits: tuple[Init, ...] = ()
    warnings: tuple[Diagnostic, ...] = field(default=(), compare=False)
    """What the resolver accepted but doubts (``path:line:col: warning: …``): a command shows them."""

    @cached_property
    def _predicates(self) -> dict[str, Predicate]:
        return {p.name: p for p in self.predicates}

    @cached_property
    def _tops(self) -> dict[str, Top]:
        return {t.name: t for t in self.tops}

    @cached_property
    def _goals(self) -> dict[str, Goal]:
        return {g.name: g for g in self.goals}

    @cached_property
    def _inits(self) -> dict[str, Init]:
        return {i.name: i for i in self.inits}

    @cached_property
    def _types(self) -> dict[str, TypeDef]:
        return {t.name: t for t in self.types}

    @cached_property
    def exclusive_predicates(self) -> frozenset[str]:
        """Names of the predicates declared ``exclusive`` (one atom true at a time)."""
        return frozenset(p.name for p in self.predicates if p.exclusive)

    @cached_property
    def functional(self) -> dict[str, tuple[tuple[int, ...], ...]]:
        """Predicate -> its keys (argument positions, see :class:`Predicate`), ``()`` for an
        exclusive one; only predicates with some."""
        out: dict[str, tuple[tuple[int, ...], ...]] = {}
        for p in self.predicates:
            keys: tuple[tuple[int, ...], ...] = ((),) if p.exclusive else ()
            keys += tuple(k for k in p.keys if k)
            if keys:
                out[p.name] = keys
        return out

    @cached_property
    def static_predicates(self) -> frozenset[str]:
        """Names of the ``static`` predicates: facts only, no TOP changes them."""
        return frozenset(p.name for p in self.predicates if p.static)

    def predicate(self, name: str) -> Predicate:
        """The predicate called ``name``; the error names the domain."""
        return _lookup(self, self._predicates, name, "predicate")

    def type(self, name: str) -> TypeDef:
        """The type called ``name``; the error names the domain."""
        return _lookup(self, self._types, name, "type")

    def top(self, name: str) -> Top:
        """The ground TOP called ``name``; the error names the domain."""
        return _lookup(self, self._tops, name, "TOP")

    def goal(self, name: str) -> Goal:
        """The goal called ``name``; the error lists the goals there are."""
        return _lookup(self, self._goals, name, "goal", listing="goals")

    def init(self, name: str) -> Init:
        """The initial state called ``name``; the error lists the ones there are."""
        return _lookup(self, self._inits, name, "initial state", listing="initial states")

    def ground_atoms(self, predicate: str) -> tuple[Atom, ...]:
        """Every ground atom of a predicate, in type order."""
        pred = self.predicate(predicate)
        combos: list[tuple[str, ...]] = [()]
        for param in pred.params:
            consts = self.type(param.type).constants
            combos = [(*c, k) for c in combos for k in consts]
        return tuple(Atom(pred.name, c) for c in combos)

    def summary(self) -> str:
        """One line: counts of types, predicates, ground TOPs and goals."""
        return (
            f"domain {self.name}: {len(self.types)} types, {len(self.predicates)} predicates, "
            f"{len(self.facts)} facts, {len(self.tops)} ground TOPs "
            f"({len(self.schemas)} schemas), {len(self.goals)} goals"
        )
