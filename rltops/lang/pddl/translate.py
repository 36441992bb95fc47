"""The parts a :class:`~rltops.lang.pddl.reader.Reader` read → a lifted
:class:`~rltops.model.Domain` (types with their subtypes' objects, ``static`` and ``exclusive``
predicates, TOP schemas, the goal and ``init``) and the initial state."""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable

from rltops.errors import SourceError
from rltops.lang.diagnose import Unit
from rltops.lang.pddl.names import tops_name
from rltops.lang.pddl.reader import PAction, PAtom, Reader
from rltops.model import (
    Atom,
    Constraint,
    Domain,
    Goal,
    Init,
    Literal,
    Param,
    Predicate,
    TopSchema,
    TypeDef,
)


def translate(reader: Reader, problem: Unit, domain_path: str) -> tuple[Domain, frozenset[Atom]]:
    """The parts read → a Domain (no ground TOPs yet) and the initial state (public: the
    step :mod:`.task` takes after reading)."""
    # objects in declaration order: the domain's constants, then the problem's objects
    order = list(reader.objects)
    types: list[TypeDef] = []
    declared = sorted(
        reader.parents,
        key=lambda t: (
            _depth(reader, t),
            reader.type_order.index(t) if t in reader.type_order else 0,
        ),
    )
    # unions of types `(either a b)` used by parameters become types of their own, after the rest
    used = [t for p in reader.pred_order for _, t in reader.predicates[p]]
    used += [t for a in reader.actions for _, t in a.params]
    unions = list(dict.fromkeys(t for t in used if "|" in t))
    type_name = _type_namer(reader, unions)
    kept: set[str] = set()
    if reader.object_used or any(t == "object" for t in reader.objects.values()):
        types.append(TypeDef("object", tuple(tops_name(o) for o in order)))
        kept.add("object")
    for t in [*declared, *unions]:
        consts = tuple(tops_name(o) for o in order if reader.has_object(o, t))
        if consts:
            types.append(TypeDef(type_name(t), consts))
            kept.add(t)
    # predicates and actions that need a type without objects can do nothing: left out
    preds = [p for p in reader.pred_order if all(t in kept for _, t in reader.predicates[p])]
    pred_set = set(preds)
    actions = [
        a
        for a in reader.actions
        if all(t in kept for _, t in a.params)
        and all(x.pred in pred_set for x in [*(p for p, _ in a.pre), *a.adds, *a.dels])
    ]
    changed = {x.pred for a in actions for x in (*a.adds, *a.dels)}
    exclusive = _exclusive_predicates(reader, actions, order)
    for act in actions:  # exclusivity implies the deletes that spell it out
        act.dels = [
            x for x in act.dels if not (x.pred in exclusive and not any(v for _, v in x.args))
        ]
    predicates = tuple(
        Predicate(
            tops_name(p),
            tuple(Param(tops_name(v), type_name(t)) for v, t in reader.predicates[p]),
            exclusive=p in exclusive,
            static=p not in changed,
        )
        for p in preds
    )
    static = {p for p in preds if p not in changed}
    facts: set[Atom] = set()
    initial: dict[Atom, None] = {}  # in order, each once
    positive = set(reader.init)
    for atom, loc in reader.init_negative:
        if atom in positive:
            reader.error(loc, f"the initial state lists both ({atom.predicate} …) and its negation")
    for atom in reader.init:
        a = Atom(tops_name(atom.predicate), tuple(tops_name(x) for x in atom.args))
        if atom.predicate in static:
            facts.add(a)
        else:
            initial[a] = None
    unit = reader.domain_unit  # where a report about an action's TOP points
    assert unit is not None  # read_domain set it (its path is domain_path)
    schemas = [
        dataclasses.replace(x, span=unit.span(act.loc))
        for act, x in ((act, _schema(act, type_name, reader.metric)) for act in actions)
        if x is not None
    ]
    goal = _goal(reader, static, facts)
    name = tops_name(reader.problem_name)
    domain = Domain(
        name=tops_name(reader.domain_name),
        types=tuple(types),
        predicates=predicates,
        facts=frozenset(facts),
        schemas=tuple(schemas),
        goals=(Goal(name, goal),) if goal is not None else (),
        path=domain_path,
        inits=(Init(name, tuple(initial)),),
    )
    if goal is None:
        raise SourceError(reader.diags)
    return domain, frozenset(initial)


def _exclusive_predicates(reader: Reader, actions: list[PAction], order: list[str]) -> set[str]:
    """Predicates the PDDL keeps to at most one atom the way ``rltops export`` writes them.

    A predicate is read as ``exclusive`` when the initial state holds at most
    one of its atoms, every action that adds one of its atoms either deletes
    *every* atom of it (listed with objects) or requires and deletes the one that
    holds, and at least one action does the former.  Ordinary PDDL (an action
    deleting only the atom its precondition names) is never affected.
    """
    out: set[str] = set()
    for pred, params in reader.predicates.items():
        if not params:
            continue
        adders = [a for a in actions if any(x.pred == pred for x in a.adds)]
        if not adders or sum(1 for atom in reader.init if atom.predicate == pred) > 1:
            continue
        domains = [[o for o in order if reader.has_object(o, t)] for _, t in params]
        total = math.prod(len(values) for values in domains)
        every: set[tuple[str, ...]] | None = None  # built only when an action could list it all
        enumerated = False
        ok = True
        for act in adders:
            listed = {
                tuple(t for t, _ in x.args)
                for x in act.dels
                if x.pred == pred and not any(v for _, v in x.args)
            }
            if len(listed) >= total:
                if every is None:
                    every = set(itertools.product(*domains))
                if every <= listed:
                    enumerated = True
                    continue
            held = [x for x, positive in act.pre if positive and x.pred == pred]
            if not any(any(_same(h, d) for d in act.dels) for h in held):
                ok = False
                break
        if ok and enumerated:
            out.add(pred)
    return out


def _same(a: PAtom, b: PAtom) -> bool:
    return a.pred == b.pred and a.args == b.args


def _type_name(t: str) -> str:
    """PDDL's root type keeps its name; other types go through :func:`tops_name`."""
    return "object" if t == "object" else tops_name(t)


def _type_namer(reader: Reader, unions: list[str]) -> Callable[[str], str]:
    """The ``.tops`` type name of a PDDL type or union: ``a|b`` is ``either-a-b`` (with a
    ``-`` more while that is taken by a declared type or another union)."""
    taken = {_type_name(t) for t in reader.parents} | {"object"}
    names: dict[str, str] = {}
    for u in unions:
        name = "either-" + "-".join(tops_name(m) for m in u.split("|"))
        while name in taken:
            name += "-"
        taken.add(name)
        names[u] = name

    def type_name(t: str) -> str:
        return names[t] if "|" in t else _type_name(t)

    return type_name


def _depth(reader: Reader, t: str) -> int:
    """1 for a type directly below ``object``, one more per level (the longest way up)."""
    best = 1
    todo: list[tuple[str, int, frozenset[str]]] = [(t, 1, frozenset({t}))]
    while todo:
        u, depth, seen = todo.pop()
        best = max(best, depth)
        parent = reader.parents.get(u)
        if parent is not None:
            todo.extend((p, depth + 1, seen | {p}) for p in parent.split("|") if p not in seen)
    return best


def _lit(atom: PAtom, positive: bool, rename: dict[str, str]) -> Literal:
    args = tuple(rename[t] if is_var else tops_name(t) for t, is_var in atom.args)
    return Literal(Atom(tops_name(atom.pred), args), positive)


def _schema(
    act: PAction, type_name: Callable[[str], str] = _type_name, metric: bool = False
) -> TopSchema | None:
    """The action as a TOP schema; None when it can do nothing."""
    used = {
        tops_name(t)
        for x in [*(p for p, _ in act.pre), *act.adds, *act.dels]
        for t, v in x.args
        if not v
    }
    used |= {tops_name(t) for _, *terms in act.eqs for t, v in terms if not v}
    rename: dict[str, str] = {}
    taken: set[str] = set()
    for var, _ in act.params:
        name = tops_name(var)
        while name in used or name in taken:  # a parameter would shadow a constant it uses
            name += "_"
        rename[var] = name
        taken.add(name)
    params = tuple(Param(rename[v], type_name(t)) for v, t in act.params)
    where: list[Constraint] = []
    for positive, (lt, lv), (rt, rv) in act.eqs:
        left = rename[lt] if lv else tops_name(lt)
        right = rename[rt] if rv else tops_name(rt)
        con = Constraint("eq" if positive else "neq", left=left, right=right)
        if con not in where:
            where.append(con)
    pre: list[Literal] = []
    for atom, positive in act.pre:
        lit = _lit(atom, positive, rename)
        if lit not in pre:
            pre.append(lit)
    if any(lit.negate() in pre for lit in pre):
        return None  # a precondition that never holds
    adds = list(dict.fromkeys(_lit(a, True, rename) for a in act.adds))
    add_atoms = {lit.atom for lit in adds}
    dels = [
        lit
        for lit in dict.fromkeys(_lit(a, False, rename) for a in act.dels)
        if lit.atom not in add_atoms  # PDDL: an atom both added and deleted stays true
    ]
    if not adds and not dels:
        return None  # no effect: never a step towards anything
    post, effects = (tuple(adds), tuple(dels)) if adds else (tuple(dels), ())
    cost = act.cost if metric else 1  # PDDL: without the metric, plans are counted in steps
    return TopSchema(
        tops_name(act.name), params, tuple(where), tuple(pre), post, effects, cost=cost
    )


def _goal(reader: Reader, static: set[str], facts: set[Atom]) -> tuple[Literal, ...] | None:
    lits: list[Literal] = []
    seen: set[Literal] = set()  # beside the list: a 3,000-atom goal stays linear
    ok = True
    for positive, (lt, _), (rt, _), loc in reader.goal_eqs:
        if (lt == rt) != positive:
            reader.error(loc, "the goal can never hold: this (in)equality of objects is false")
            ok = False
    for patom, positive in reader.goal:
        lit = _lit(patom, positive, {})
        if patom.pred in static:
            if (lit.atom in facts) != positive:
                reader.error(
                    patom.loc,
                    f"the goal can never hold: '{patom.pred}' never changes and "
                    + ("this atom is not in the initial state" if positive else "this atom is"),
                )
                ok = False
            continue
        if lit.negate() in seen:
            reader.error(patom.loc, "the goal asks for an atom and its negation")
            ok = False
            continue
        if lit not in seen:
            seen.add(lit)
            lits.append(lit)
    return tuple(lits) if ok else None
