"""Grounding TOP schemas into ground TOPs: every combination, or only what can happen.

:func:`ground_schemas` (:func:`ground_schema` for one schema) grounds every
combination of constants that passes the static tests, within a
:class:`GroundingBudget`: past it, :class:`GroundingLimitError` names the
schema it stopped at, and the caller (:mod:`rltops.lang`, which resolves the
lifted domain and calls this module) reports it where that schema is declared.

At PDDL scale most of those groundings can never apply.  :func:`ground_reachable`
instead joins each schema's positive pre-image literals against the atoms
reachable so far (the *delete relaxation*: effects only ever add atoms,
negative pre-image literals are taken to hold) and against the facts, grows the
reachable atoms with what the new TOPs make true, and repeats until nothing
changes.  The result is exactly the subset of :func:`ground_schema`'s TOPs whose
positive pre-image atoms are all relaxed-reachable, as the same
:class:`~rltops.model.Top` objects in the same order (schema order, then
constants in type order), so a domain grounded either way plans the same from
that state.

Standard library and :mod:`rltops.model` only (no Lark): ground STRIPS below
the language and the planner.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from enum import Enum

from rltops.model import Atom, Domain, Literal, Top, TopSchema, TypeDef

__all__ = [
    "MAX_GROUND_TOPS",
    "WORK_PER_TOP",
    "Grounding",
    "GroundingBudget",
    "GroundingLimit",
    "GroundingLimitError",
    "coherent",
    "ground_reachable",
    "ground_schema",
    "ground_schemas",
    "least_groundings",
    "reachable_domain",
    "strips_effects",
]

# ---------------------------------------------------------------------------
# the budget

MAX_GROUND_TOPS = 1_000_000
"""Ground TOPs a domain may have by default; past it grounding stops with an error at the TOP
that crossed it (``rltops.load(path, max_ground_tops=N)`` to change it)."""

WORK_PER_TOP = 50
"""Parameter bindings tried per ground TOP allowed, so a schema whose ``where`` rejects almost
every binding is stopped too, before the enumeration runs away."""


@dataclass
class GroundingBudget:
    """What grounding may still spend: ground TOPs made and parameter bindings tried."""

    limit: int = MAX_GROUND_TOPS
    tops: int = 0
    tries: int = 0
    deadline: float | None = None
    """``time.monotonic()`` past which grounding stops (a command's ``--timeout``)."""
    timeout: float | None = None

    @classmethod
    def start(cls, limit: int = MAX_GROUND_TOPS, timeout: float | None = None) -> GroundingBudget:
        """A budget of ``limit`` ground TOPs whose ``timeout`` (seconds), if any, runs from now."""
        deadline = None if timeout is None else time.monotonic() + timeout
        return cls(limit, deadline=deadline, timeout=timeout)

    def exceeded(self) -> str | None:
        """Why grounding must stop now, or None."""
        spent = self.spent()
        return None if spent is None else spent[1]

    def spent(self) -> tuple[GroundingLimit, str] | None:
        """Which limit stops grounding now and why, in words; None while within all."""
        if self.tops > self.limit:
            return GroundingLimit.TOPS, f"more than {self.limit:,} ground TOPs"
        if self.deadline is not None and time.monotonic() > self.deadline:
            return GroundingLimit.TIME, f"the --timeout of {self.timeout:g} s ran out"
        if self.tries > WORK_PER_TOP * self.limit:
            why = f"{self.tries:,} parameter bindings tried ({WORK_PER_TOP} × the {self.limit:,} TOPs allowed)"
            return GroundingLimit.BINDINGS, why
        return None


class GroundingLimit(Enum):
    """The limit that stopped grounding, so a caller can say which setting to raise."""

    TOPS = "ground TOPs"
    TIME = "timeout"
    BINDINGS = "parameter bindings"


class GroundingLimitError(Exception):
    """Raised inside grounding when its budget runs out: ``why``, the ``schema`` (its name) it
    stopped at and the ground TOPs ``made`` so far, for the caller to report where it is declared."""

    def __init__(
        self,
        why: str,
        schema: str = "",
        made: int = 0,
        limit: GroundingLimit = GroundingLimit.TOPS,
    ) -> None:
        super().__init__(why)
        self.why = why
        self.schema = schema
        self.made = made
        self.limit = limit


# ---------------------------------------------------------------------------
# every combination


def ground_schemas(
    schemas: Iterable[TopSchema],
    types: Mapping[str, TypeDef],
    facts: Iterable[Atom],
    static: frozenset[str],
    exclusive: frozenset[str],
    budget: GroundingBudget | None = None,
) -> list[Top]:
    """Every ground TOP of ``schemas``, schema by schema (see :func:`ground_schema`); a spent
    ``budget`` raises :class:`GroundingLimitError` naming the schema it stopped at."""
    listed = list(facts)
    fact_set = frozenset(listed)
    grouped = _by_predicate(listed)
    tops: list[Top] = []
    for schema in schemas:
        tops.extend(ground_schema(schema, types, fact_set, static, exclusive, grouped, budget))
    return tops


def ground_schema(
    schema: TopSchema,
    types: Mapping[str, TypeDef],
    facts: frozenset[Atom],
    static: frozenset[str],
    exclusive: frozenset[str],
    facts_by_predicate: dict[str, list[Atom]] | None = None,
    budget: GroundingBudget | None = None,
) -> list[Top]:
    """Every ground TOP of a schema, in type order (``budget``: stop with
    :class:`GroundingLimitError` once it is spent).

    Parameters are bound left to right; each ``where`` constraint and each
    static literal of the pre-image is tested as soon as its parameters are
    bound, so filtered combinations are never enumerated.  A parameter that is
    the last one bound in a positive static literal (``where door(a, b)``)
    takes its values from the matching facts rather than from its whole type,
    so a sparse relation over a large type grounds in time proportional to its
    facts.  Groundings whose pre-image or post-condition is inconsistent (``p``
    with ``not p``, two atoms of an exclusive predicate) or whose side effects
    contradict the post-condition are dropped.  Static literals leave the
    ground pre-image.  ``facts_by_predicate`` (``facts`` grouped by predicate)
    may be passed to save regrouping them for every schema.
    """
    if not schema.params:
        return _ground_plain(schema, facts, static, exclusive)
    names = [p.name for p in schema.params]
    index = {n: i for i, n in enumerate(names)}
    checks: list[list[Callable[[dict[str, str]], bool]]] = [[] for _ in range(len(names) + 1)]
    sources: list[list[Callable[[dict[str, str]], set[str]]]] = [[] for _ in names]

    def level(terms: Iterable[str]) -> int:
        return max((index[t] + 1 for t in terms if t in index), default=0)

    def literal_check(lit: Literal) -> Callable[[dict[str, str]], bool]:
        def check(env: dict[str, str]) -> bool:
            atom = Atom(lit.atom.predicate, tuple(env.get(a, a) for a in lit.atom.args))
            return (atom in facts) == lit.positive

        return check

    def fact_source(atom: Atom, var: str) -> Callable[[dict[str, str]], set[str]]:
        """The values of ``var`` that make ``atom`` a fact, given the terms bound before it."""
        at = [j for j, a in enumerate(atom.args) if a == var]
        rest = [j for j, a in enumerate(atom.args) if a != var]
        table: dict[tuple[str, ...], set[str]] = {}
        grouped = facts_by_predicate if facts_by_predicate is not None else _by_predicate(facts)
        for fact in grouped.get(atom.predicate, ()):
            value = fact.args[at[0]]
            if all(fact.args[j] == value for j in at):
                table.setdefault(tuple(fact.args[j] for j in rest), set()).add(value)
        terms = [atom.args[j] for j in rest]
        empty: set[str] = set()
        return lambda env: table.get(tuple(env.get(t, t) for t in terms), empty)

    static_literals: list[Literal] = []
    for con in schema.where:
        if con.kind == "literal":
            assert con.literal is not None
            static_literals.append(con.literal)
        else:
            left, right, want = con.left, con.right, con.kind == "eq"
            checks[level((left, right))].append(_equality_check(left, right, want))
    static_literals.extend(lit for lit in schema.pre if lit.atom.predicate in static)
    for lit in static_literals:
        n = level(lit.atom.args)
        checks[n].append(literal_check(lit))
        if lit.positive and n:
            sources[n - 1].append(fact_source(lit.atom, names[n - 1]))

    dynamic_pre = [lit for lit in schema.pre if lit.atom.predicate not in static]
    domains = [types[p.type].constants for p in schema.params]
    order = [{c: k for k, c in enumerate(d)} for d in domains]
    out: list[Top] = []
    env: dict[str, str] = {}
    if not all(check(env) for check in checks[0]):
        return out
    if budget is not None:
        facts_of = facts_by_predicate if facts_by_predicate is not None else _by_predicate(facts)
        _refuse_by_count(
            schema, [len(d) for d in domains], static_literals, facts_of, exclusive, budget
        )

    def subst(lits: list[Literal] | tuple[Literal, ...]) -> tuple[Literal, ...]:
        seen: dict[Literal, None] = {}
        for lit in lits:
            args = tuple(env.get(a, a) for a in lit.atom.args)
            seen[Literal(Atom(lit.atom.predicate, args), lit.positive)] = None
        return tuple(seen)

    def emit() -> None:
        pre, post, effects = subst(dynamic_pre), subst(schema.post), subst(schema.effects)
        args = tuple(env[n] for n in names)
        top = _ground_top(
            schema, f"{schema.name}({','.join(args)})", args, pre, post, effects, exclusive
        )
        if top is not None:
            out.append(top)
            if budget is not None:
                budget.tops += 1
                spent = budget.spent()
                if spent is not None:
                    raise GroundingLimitError(spent[1], schema.name, budget.tops, spent[0])

    def candidates(i: int) -> Iterable[str]:
        if not sources[i]:
            return domains[i]
        values = set.intersection(*(source(env) for source in sources[i]))
        rank = order[i]
        return sorted((v for v in values if v in rank), key=rank.__getitem__)

    def bind(i: int) -> None:
        if i == len(names):
            emit()
            return
        for const in candidates(i):
            env[names[i]] = const
            if budget is not None:
                budget.tries += 1
                if budget.tries > WORK_PER_TOP * budget.limit or (
                    budget.deadline is not None and budget.tries % 4096 == 0
                ):
                    spent = budget.spent()
                    if spent is not None:
                        raise GroundingLimitError(spent[1], schema.name, budget.tops, spent[0])
            if all(check(env) for check in checks[i + 1]):
                bind(i + 1)
        env.pop(names[i], None)

    bind(0)
    return out


def least_groundings(
    schema: TopSchema,
    sizes: Sequence[int],
    static_literals: Iterable[Literal],
    facts_by_predicate: Mapping[str, Sequence[Atom]],
) -> tuple[int, list[int]]:
    """How many bindings of ``schema``'s parameters pass its ``where`` at least, counted
    without enumerating any, and each parameter's least count of values (``sizes``: its
    type's constants).

    A lower bound, so that refusing on it is never wrong: ``x != y`` removes at most one value
    of the later parameter (all of them for ``x != x``), a negative static literal at most as
    many as its predicate has facts; a parameter an equality or a positive static literal
    narrows (values taken from the facts) counts 0, which leaves the schema to the budget.
    """
    index = {p.name: i for i, p in enumerate(schema.params)}

    def level(terms: Iterable[str]) -> int:
        return max((index[t] for t in terms if t in index), default=-1)

    least = list(sizes)
    for con in schema.where:
        if con.kind == "literal":
            continue
        at = level((con.left, con.right))
        if at < 0:
            continue
        if con.kind == "eq" or con.left == con.right:  # one value at most, or none
            least[at] = 0
        else:
            least[at] -= 1
    for lit in static_literals:
        at = level(lit.atom.args)
        if at < 0:
            continue
        if lit.positive:
            least[at] = 0
        else:
            least[at] -= len(facts_by_predicate.get(lit.atom.predicate, ()))
    least = [max(n, 0) for n in least]
    return math.prod(least), least


def _may_drop(schema: TopSchema, exclusive: frozenset[str]) -> bool:
    """Whether some grounding of ``schema`` could be dropped as incoherent (two literals of one
    predicate in its pre-image or post-condition with opposite signs, or both of an exclusive
    predicate): only then may its groundings make fewer TOPs than bindings."""
    for lits in (schema.pre, schema.post):
        seen: dict[str, set[bool]] = {}
        for lit in lits:
            signs = seen.setdefault(lit.atom.predicate, set())
            if (not lit.positive) in signs or (
                lit.positive and True in signs and lit.atom.predicate in exclusive
            ):
                return True
            signs.add(lit.positive)
    return False


def _refuse_by_count(
    schema: TopSchema,
    sizes: Sequence[int],
    static_literals: Iterable[Literal],
    facts_by_predicate: Mapping[str, Sequence[Atom]],
    exclusive: frozenset[str],
    budget: GroundingBudget,
) -> None:
    """Refuse ``schema`` at once, before making any of its TOPs, when its least count of
    groundings (:func:`least_groundings`) already passes what the budget has left."""
    count, least = least_groundings(schema, sizes, static_literals, facts_by_predicate)
    if count <= budget.limit - budget.tops and count <= WORK_PER_TOP * budget.limit - budget.tries:
        return
    shown = " × ".join(f"{n:,}" for n in least)
    tops_certain = not _may_drop(schema, exclusive)
    if tops_certain and count > budget.limit - budget.tops:
        why = (
            f"its parameters give at least {count:,} ground TOPs ({shown}, counted before "
            f"making any), more than the {budget.limit:,} allowed"
        )
        raise GroundingLimitError(why, schema.name, budget.tops, GroundingLimit.TOPS)
    if count > WORK_PER_TOP * budget.limit - budget.tries:
        why = (
            f"its parameters give at least {count:,} bindings to try ({shown}, counted before "
            f"trying any), more than {WORK_PER_TOP} × the {budget.limit:,} TOPs allowed"
        )
        raise GroundingLimitError(why, schema.name, budget.tops, GroundingLimit.BINDINGS)


def _equality_check(left: str, right: str, want: bool) -> Callable[[dict[str, str]], bool]:
    """``left = right`` (``want``) or ``left != right`` once its parameters are bound."""

    def check(env: dict[str, str]) -> bool:
        return (env.get(left, left) == env.get(right, right)) == want

    return check


def _ground_plain(
    schema: TopSchema, facts: frozenset[Atom], static: frozenset[str], exclusive: frozenset[str]
) -> list[Top]:
    """The one ground TOP of a schema without parameters, unless a static test fails."""
    for con in schema.where:
        if con.kind == "literal":
            assert con.literal is not None
            if (con.literal.atom in facts) != con.literal.positive:
                return []
        elif (con.left == con.right) != (con.kind == "eq"):
            return []
    pre: dict[Literal, None] = {}
    for lit in schema.pre:
        if lit.atom.predicate not in static:
            pre[lit] = None
        elif (lit.atom in facts) != lit.positive:
            return []
    post, effects = tuple(dict.fromkeys(schema.post)), tuple(dict.fromkeys(schema.effects))
    top = _ground_top(schema, schema.name, (), tuple(pre), post, effects, exclusive)
    return [] if top is None else [top]


def _ground_top(
    schema: TopSchema,
    name: str,
    args: tuple[str, ...],
    pre: tuple[Literal, ...],
    post: tuple[Literal, ...],
    effects: tuple[Literal, ...],
    exclusive: frozenset[str],
) -> Top | None:
    """One ground TOP of ``schema`` with its literals substituted, or None where they contradict
    each other: the one place a schema's cost, ``sees`` and ``tiles`` pass to its ground TOPs."""
    if not coherent(pre, post, effects, exclusive):
        return None
    effects = strips_effects(post, effects)
    return Top(name, schema.name, args, pre, post, effects, schema.cost, schema.sees, schema.tiles)


def coherent(
    pre: tuple[Literal, ...],
    post: tuple[Literal, ...],
    effects: tuple[Literal, ...],
    exclusive: frozenset[str],
) -> bool:
    """Whether a ground TOP is kept by grounding: its pre-image and post-condition are consistent.

    A side effect undoing a literal of the post-condition does not drop the
    grounding: STRIPS applies deletes before adds, so the post-condition wins
    (:func:`strips_effects` leaves such side effects out).
    """
    return _consistent(pre, exclusive) and _consistent(post, exclusive)


def strips_effects(post: tuple[Literal, ...], effects: tuple[Literal, ...]) -> tuple[Literal, ...]:
    """The side effects of a ground TOP without those that undo its post-condition.

    ``post q(a)`` with ``effects not q(b)`` grounded at ``a = b`` keeps ``q(a)``
    true, as PDDL does for an atom both added and deleted (deletes first).
    """
    if not effects:
        return effects
    made = {(lit.atom, lit.positive) for lit in post}
    if not any((lit.atom, not lit.positive) in made for lit in effects):
        return effects
    return tuple(lit for lit in effects if (lit.atom, not lit.positive) not in made)


def _by_predicate(facts: Iterable[Atom]) -> dict[str, list[Atom]]:
    grouped: dict[str, list[Atom]] = {}
    for fact in facts:
        grouped.setdefault(fact.predicate, []).append(fact)
    return grouped


def _consistent(lits: tuple[Literal, ...], exclusive: frozenset[str]) -> bool:
    if len(lits) < 2:
        return True
    signs: dict[Atom, bool] = {}
    seen: dict[str, Atom] = {}
    for lit in lits:
        if signs.setdefault(lit.atom, lit.positive) != lit.positive:
            return False
        if lit.positive and lit.atom.predicate in exclusive:
            prev = seen.setdefault(lit.atom.predicate, lit.atom)
            if prev != lit.atom:
                return False
    return True


# ---------------------------------------------------------------------------
# only what can happen


@dataclass(frozen=True, slots=True)
class Grounding:
    """The reachable ground TOPs and the relaxed-reachable atoms."""

    tops: tuple[Top, ...]
    reached: frozenset[Atom]


def reachable_domain(domain: Domain, initial: Iterable[Atom]) -> Domain:
    """``domain`` with only the TOPs that are relaxed-reachable from ``initial``."""
    return replace(domain, tops=ground_reachable(domain, initial).tops)


class _Index:
    """Atoms of one kind (facts, or reachable dynamic atoms) by predicate and by argument."""

    def __init__(self, atoms: Iterable[Atom]) -> None:
        self.by_pred: dict[str, list[tuple[str, ...]]] = {}
        self.by_arg: dict[tuple[str, int, str], list[tuple[str, ...]]] = {}
        for atom in atoms:
            self.add(atom)

    def add(self, atom: Atom) -> None:
        self.by_pred.setdefault(atom.predicate, []).append(atom.args)
        for i, value in enumerate(atom.args):
            self.by_arg.setdefault((atom.predicate, i, value), []).append(atom.args)

    def candidates(
        self, atom: Atom, env: dict[str, str], params: set[str]
    ) -> list[tuple[str, ...]]:
        """The stored argument tuples that might match ``atom`` under ``env`` (a superset)."""
        best = self.by_pred.get(atom.predicate, [])
        for i, term in enumerate(atom.args):
            value = env.get(term) if term in params else term
            if value is not None:
                found = self.by_arg.get((atom.predicate, i, value), [])
                if len(found) < len(best):
                    best = found
        return best


def _order(literals: list[tuple[Atom, bool]], params: set[str]) -> list[tuple[Atom, bool]]:
    """Join order: each next literal shares the most parameters with those before it."""
    out: list[tuple[Atom, bool]] = []
    bound: set[str] = set()
    rest = list(literals)
    while rest:
        i = max(
            range(len(rest)),
            key=lambda k: (
                len({a for a in rest[k][0].args if a in params} & bound),
                rest[k][1],  # facts first on ties: usually fewer
                -len(rest[k][0].args),
            ),
        )
        lit = rest.pop(i)
        out.append(lit)
        bound.update(a for a in lit[0].args if a in params)
    return out


def _bindings(
    schema: TopSchema,
    constants: dict[str, frozenset[str]],
    domains: list[tuple[str, ...]],
    facts: frozenset[Atom],
    fact_index: _Index,
    reach_index: _Index,
    static: frozenset[str],
) -> Iterator[dict[str, str]]:
    """Parameter bindings passing the static tests whose positive dynamic pre-image is reached."""
    names = [p.name for p in schema.params]
    params = set(names)
    types = {p.name: constants[p.type] for p in schema.params}
    positives: list[tuple[Atom, bool]] = []  # (atom, is a fact)
    negatives: list[Atom] = []  # static atoms that must be false
    tests: list[tuple[str, str, bool]] = []
    for con in schema.where:
        if con.kind == "literal":
            assert con.literal is not None
            if con.literal.positive:
                positives.append((con.literal.atom, True))
            else:
                negatives.append(con.literal.atom)
        else:
            tests.append((con.left, con.right, con.kind == "eq"))
    for lit in schema.pre:
        is_static = lit.atom.predicate in static
        if lit.positive:
            positives.append((lit.atom, is_static))
        elif is_static:
            negatives.append(lit.atom)
    order = _order(positives, params)
    env: dict[str, str] = {}

    def match(k: int) -> Iterator[None]:
        if k == len(order):
            yield from fill(0)
            return
        atom, is_fact = order[k]
        index = fact_index if is_fact else reach_index
        for args in index.candidates(atom, env, params):
            added: list[str] = []
            ok = True
            for term, value in zip(atom.args, args, strict=True):
                if term in params:
                    have = env.get(term)
                    if have is None:
                        if value not in types[term]:
                            ok = False
                            break
                        env[term] = value
                        added.append(term)
                    elif have != value:
                        ok = False
                        break
                elif term != value:
                    ok = False
                    break
            if ok:
                yield from match(k + 1)
            for term in added:
                del env[term]

    def fill(i: int) -> Iterator[None]:
        while i < len(names) and names[i] in env:
            i += 1
        if i == len(names):
            if all((env.get(a, a) == env.get(b, b)) == want for a, b, want in tests) and all(
                Atom(n.predicate, tuple(env.get(t, t) for t in n.args)) not in facts
                for n in negatives
            ):
                yield None
            return
        name = names[i]
        for value in domains[i]:
            env[name] = value
            yield from fill(i + 1)
        del env[name]

    for _ in match(0):
        yield dict(env)


def _subst(lits: Iterable[Literal], env: dict[str, str]) -> tuple[Literal, ...]:
    seen: dict[Literal, None] = {}
    for lit in lits:
        args = tuple(env.get(a, a) for a in lit.atom.args)
        seen[Literal(Atom(lit.atom.predicate, args), lit.positive)] = None
    return tuple(seen)


def _check(budget: GroundingBudget, schema: str) -> None:
    """Raise :class:`GroundingLimitError` at ``schema`` when ``budget`` is spent."""
    spent = budget.spent()
    if spent is not None:
        raise GroundingLimitError(spent[1], schema, budget.tops, spent[0])


def ground_reachable(
    domain: Domain, initial: Iterable[Atom], budget: GroundingBudget | None = None
) -> Grounding:
    """The TOPs of ``domain.schemas`` that can apply in some relaxed-reachable state.

    ``initial`` holds the dynamic atoms of the state (static atoms are the
    domain's facts).  Also returns the reachable atoms.  A side effect undoing
    the post-condition is left out of that grounding (STRIPS: deletes first).
    A spent ``budget`` (TOPs made, bindings tried, time) raises
    :class:`GroundingLimitError` naming the schema it stopped at.
    """
    static = domain.static_predicates
    exclusive = domain.exclusive_predicates
    constants = {t.name: frozenset(t.constants) for t in domain.types}
    ranks = {t.name: {c: i for i, c in enumerate(t.constants)} for t in domain.types}
    facts = domain.facts
    fact_index = _Index(facts)
    reached = {a for a in initial if a.predicate not in static}
    reach_index = _Index(sorted(reached))
    found: dict[tuple[int, tuple[int, ...]], Top] = {}
    seen: list[set[tuple[str, ...]]] = [set() for _ in domain.schemas]
    changed = True
    while changed:
        changed = False
        for si, schema in enumerate(domain.schemas):
            names = [p.name for p in schema.params]
            domains = [domain.type(p.type).constants for p in schema.params]
            dynamic_pre = [lit for lit in schema.pre if lit.atom.predicate not in static]
            new: list[Atom] = []
            for env in _bindings(
                schema, constants, domains, facts, fact_index, reach_index, static
            ):
                if budget is not None:
                    budget.tries += 1
                    if budget.tries % 4096 == 0:
                        _check(budget, schema.name)
                args = tuple(env[n] for n in names)
                if args in seen[si]:
                    continue
                seen[si].add(args)
                key = (
                    si,
                    tuple(ranks[p.type][a] for p, a in zip(schema.params, args, strict=True)),
                )
                pre = _subst(dynamic_pre, env)
                post, effects = _subst(schema.post, env), _subst(schema.effects, env)
                name = f"{schema.name}({','.join(args)})" if names else schema.name
                top = _ground_top(schema, name, args, pre, post, effects, exclusive)
                if top is None:
                    continue
                found[key] = top
                if budget is not None:
                    budget.tops += 1
                    _check(budget, schema.name)
                for lit in top.makes_true:
                    if lit.positive and lit.atom not in reached:
                        new.append(lit.atom)
            for atom in new:
                if atom not in reached:
                    reached.add(atom)
                    reach_index.add(atom)
                    changed = True
    tops = tuple(found[k] for k in sorted(found))
    return Grounding(tops, frozenset(reached))
