"""Safe action-model learning (SAM; Juba, Le & Stern, KR 2021): lifted TOP schemas from traces.

Given a *signature* — a :class:`~rltops.model.Domain` whose predicates, types and TOP schemas'
names and parameters are taken, its pre-images and effects ignored — and observed transitions
(:mod:`rltops.learning.traces`), :func:`learn_sam` learns each schema the way SAM does:

* the action's arguments bind its parameters; a ground atom is *lifted* by writing each
  argument bound to a parameter as that parameter (every parameter bound to it when two
  arguments are the same object), and — with ``constants`` — an argument no parameter binds
  as itself; atoms with an unbound argument are not liftable without ``constants``;
* **pre-image** = the lifted atoms that held before in *every* observed transition (so it is a
  superset of the true one), plus ``x != y`` for each two parameters never bound to the same
  object, plus ``not p`` for each atom of a dynamic predicate over the parameters that was
  false before every use and is not a learnt effect (it may be a delete never seen: deleting
  a false atom shows nothing);
* **add effects** = the lifted atoms that became true, **delete effects** = those that became
  false.  A change whose atom lifts more than one way (two arguments the same object) is
  ambiguous: it is not learnt from, but it is *explained* when one of its liftings is learnt
  from another transition, or is the only lifting no transition refutes (an add effect is
  refuted by a transition after which its atom is false).  Atoms an ``exclusive`` predicate's
  addition removes are implied, never learnt as deletes.

Safety net: every learnt schema is replayed on every transition it was learnt from; a schema
that does not reproduce one exactly (an unexplained change: noise, a constant the signature
cannot lift, a non-STRIPS world) is left out, as is a schema never observed (``unseen``) or
that never changed anything.  A left-out schema can never apply, so every plan the learnt
domain makes uses only schemas whose pre-image held in every observation and whose effects
were seen: the learnt model is safe (SAM's guarantee) when the world is lifted STRIPS.

:func:`model_scores` compares a learnt domain with the true one syntactically (AMLGym's
precision and recall of pre-conditions, add and delete effects).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal as TypingLiteral

from rltops.errors import UsageError
from rltops.learning.traces import Transition
from rltops.model import Atom, Constraint, Domain, Literal, Param, Predicate, TopSchema

__all__ = [
    "ActionReport",
    "Component",
    "SamResult",
    "Score",
    "learn_sam",
    "model_scores",
    "schema_sets",
]

Status = TypingLiteral["learnt", "unseen", "no-effect", "inconsistent"]


@dataclass(frozen=True)
class ActionReport:
    """What became of one schema of the signature: learnt, or why it was left out."""

    name: str
    observations: int
    status: Status
    reason: str = ""
    ambiguous: int = 0
    """Changes it observed that lifted more than one way (two arguments the same object)."""


@dataclass(frozen=True)
class SamResult:
    """The learnt domain (the signature with its schemas replaced) and a report per schema."""

    domain: Domain
    reports: tuple[ActionReport, ...]
    transitions: int

    @property
    def learnt(self) -> tuple[str, ...]:
        """The names of the schemas learnt (the others are left out: never applicable)."""
        return tuple(r.name for r in self.reports if r.status == "learnt")


@dataclass
class _Evidence:
    """What the transitions of one schema showed."""

    schema: TopSchema
    pre: set[Atom] | None = None
    absent: set[Atom] | None = None
    """The lifted atoms over the parameters (dynamic predicates) false before every use."""
    distinct: set[tuple[int, int]] = field(default_factory=set)
    adds: set[Atom] = field(default_factory=set)
    dels: set[Atom] = field(default_factory=set)
    ambiguous_adds: list[tuple[Atom, ...]] = field(default_factory=list)
    ambiguous_dels: list[tuple[Atom, ...]] = field(default_factory=list)
    seen: list[tuple[Transition, dict[str, str]]] = field(default_factory=list)
    ambiguous: int = 0


class _Lifter:
    """Lifts ground atoms over a schema's parameters, type-correctly."""

    def __init__(self, signature: Domain, constants: bool) -> None:
        self.constants = constants
        self.preds: dict[str, Predicate] = {p.name: p for p in signature.predicates}
        self.members = {t.name: frozenset(t.constants) for t in signature.types}

    def fits(self, param_type: str, arg_type: str) -> bool:
        """A parameter of ``param_type`` may stand where ``arg_type`` is asked (inclusion)."""
        inner = self.members.get(param_type)
        outer = self.members.get(arg_type)
        return param_type == arg_type or (
            inner is not None and outer is not None and inner <= outer
        )

    def universe(self, params: Sequence[Param], static: frozenset[str]) -> set[Atom]:
        """Every type-correct atom of a dynamic predicate over the parameters alone."""
        out: set[Atom] = set()
        for pred in self.preds.values():
            if pred.name in static:
                continue
            options = [[p.name for p in params if self.fits(p.type, a.type)] for a in pred.params]
            out.update(Atom(pred.name, combo) for combo in itertools.product(*options))
        return out

    def lift(
        self,
        atom: Atom,
        bound: Mapping[str, list[Param]],
        *,
        effect: bool,
    ) -> list[Atom]:
        """Every lifting of ``atom``: a bound argument as each parameter bound to it (and, for a
        pre-image with ``constants``, as itself), an unbound one as itself with ``constants``."""
        pred = self.preds[atom.predicate]
        options: list[list[str]] = []
        for arg, slot in zip(atom.args, pred.params, strict=True):
            here = [p.name for p in bound.get(arg, ()) if self.fits(p.type, slot.type)]
            if self.constants and (not bound.get(arg) or not effect):
                here.append(arg)
            if not here:
                return []
            options.append(here)
        return [Atom(atom.predicate, combo) for combo in itertools.product(*options)]


def _ground(atom: Atom, env: Mapping[str, str]) -> Atom:
    return Atom(atom.predicate, tuple(env.get(a, a) for a in atom.args))


def _groups(
    atom: Atom, functional: Mapping[str, tuple[tuple[int, ...], ...]]
) -> set[tuple[object, ...]]:
    keys = functional.get(atom.predicate, ())
    return {(atom.predicate, k, tuple(atom.args[i] for i in k)) for k in keys}


def _apply(
    state: frozenset[Atom],
    adds: Iterable[Atom],
    dels: Iterable[Atom],
    functional: Mapping[str, tuple[tuple[int, ...], ...]],
) -> frozenset[Atom]:
    """STRIPS: deletes first, then adds; an added atom of a group (an ``exclusive`` predicate,
    or a key's values) removes the group's other atoms (the semantics of
    :func:`rltops.planning.progress`)."""
    added = set(adds)
    cleared: set[tuple[object, ...]] = set()
    for a in added:
        cleared |= _groups(a, functional)
    gone = set(dels)
    kept = {
        a for a in state if a not in gone and not (cleared and _groups(a, functional) & cleared)
    }
    return frozenset(kept | added)


def _check_atoms(
    atoms: Iterable[Atom], preds: Mapping[str, Predicate], where: str, signature: Domain
) -> None:
    for atom in atoms:
        pred = preds.get(atom.predicate)
        if pred is None:
            raise UsageError(
                f"{where}: atom {atom} names no predicate of domain {signature.name!r}"
            )
        if pred.arity != len(atom.args):
            raise UsageError(
                f"{where}: atom {atom} has {len(atom.args)} arguments, but predicate "
                f"{pred.name} takes {pred.arity}"
            )


def learn_sam(
    transitions: Iterable[Transition],
    signature: Domain,
    *,
    constants: bool = False,
    names: Sequence[str] = (),
) -> SamResult:
    """Learn the signature's schemas from ``transitions`` (SAM; the module's docstring).

    ``names`` (one per transition, optional) name each in errors, as ``trace t1, step 3``.
    An action or atom the signature does not know is a :class:`UsageError`.
    """
    lifter = _Lifter(signature, constants)
    schemas = {s.name: s for s in signature.schemas}
    evidence = {s.name: _Evidence(s) for s in signature.schemas}
    functional = signature.functional
    count = 0
    for index, tr in enumerate(transitions):
        count += 1
        where = names[index] if index < len(names) else f"transition {index + 1}"
        schema = schemas.get(tr.action.predicate)
        if schema is None:
            raise UsageError(
                f"{where}: action {tr.action} names no operator of domain {signature.name!r} "
                f"(it has {', '.join(schemas) or 'none'})"
            )
        if len(tr.action.args) != len(schema.params):
            raise UsageError(
                f"{where}: action {tr.action} has {len(tr.action.args)} arguments, but "
                f"{schema.name} takes {len(schema.params)}"
            )
        _check_atoms(tr.before, lifter.preds, where, signature)
        _check_atoms(tr.after, lifter.preds, where, signature)
        _observe(evidence[schema.name], tr, lifter, functional, signature.static_predicates)
    reports: list[ActionReport] = []
    learnt: list[TopSchema] = []
    for schema in signature.schemas:
        ev = evidence[schema.name]
        report, made = _conclude(ev, functional, lifter)
        reports.append(report)
        if made is not None:
            learnt.append(made)
    changed = {lit.atom.predicate for s in learnt for lit in (*s.post, *s.effects)}
    static = sorted(changed & signature.static_predicates)
    if static:
        raise UsageError(
            f"the traces change {', '.join(static)}, which domain {signature.name!r} declares "
            "static: the signature disagrees with the traces"
        )
    domain = replace(signature, schemas=tuple(learnt), tops=(), warnings=())
    return SamResult(domain, tuple(reports), count)


def _observe(
    ev: _Evidence,
    tr: Transition,
    lifter: _Lifter,
    functional: Mapping[str, tuple[tuple[int, ...], ...]],
    static: frozenset[str] = frozenset(),
) -> None:
    schema = ev.schema
    env = {p.name: arg for p, arg in zip(schema.params, tr.action.args, strict=True)}
    bound: dict[str, list[Param]] = {}
    for p, arg in zip(schema.params, tr.action.args, strict=True):
        bound.setdefault(arg, []).append(p)
    lifted: set[Atom] = set()
    for atom in tr.before:
        lifted.update(lifter.lift(atom, bound, effect=False))
    ev.pre = lifted if ev.pre is None else ev.pre & lifted
    candidates = ev.absent if ev.absent is not None else lifter.universe(schema.params, static)
    ev.absent = {a for a in candidates if _ground(a, env) not in tr.before}
    for i, j in itertools.combinations(range(len(schema.params)), 2):
        if tr.action.args[i] == tr.action.args[j]:
            ev.distinct.add((i, j))  # seen equal: no `x != y`
    added = tr.after - tr.before
    implied: set[tuple[object, ...]] = set()
    for a in added:
        implied |= _groups(a, functional)
    deleted = {a for a in tr.before - tr.after if not (_groups(a, functional) & implied)}
    for atoms, sure, unsure in (
        (added, ev.adds, ev.ambiguous_adds),
        (deleted, ev.dels, ev.ambiguous_dels),
    ):
        for atom in sorted(atoms):
            options = lifter.lift(atom, bound, effect=True)
            if len(options) == 1:
                sure.add(options[0])
            elif options:
                unsure.append(tuple(options))
                ev.ambiguous += 1
    ev.seen.append((tr, env))


def _conclude(
    ev: _Evidence,
    functional: Mapping[str, tuple[tuple[int, ...], ...]],
    lifter: _Lifter,
) -> tuple[ActionReport, TopSchema | None]:
    schema = ev.schema
    n = len(ev.seen)
    if n == 0 or ev.pre is None:
        return ActionReport(schema.name, 0, "unseen", "never observed: left out"), None

    def refuted_add(atom: Atom) -> bool:
        return any(_ground(atom, env) not in tr.after for tr, env in ev.seen)

    adds = {a for a in ev.adds if not refuted_add(a)}
    for options in ev.ambiguous_adds:
        if not adds.intersection(options):
            alive = [o for o in options if not refuted_add(o)]
            if len(alive) == 1:
                adds.add(alive[0])

    def refuted_del(atom: Atom) -> bool:
        for tr, env in ev.seen:
            g = _ground(atom, env)
            if g in tr.after and all(_ground(a, env) != g for a in adds):
                return True
        return False

    dels = {a for a in ev.dels if not refuted_del(a)} - adds
    for options in ev.ambiguous_dels:
        if not dels.intersection(options):
            alive = [o for o in options if not refuted_del(o) and o not in adds]
            if len(alive) == 1:
                dels.add(alive[0])
    for tr, env in ev.seen:
        got = _apply(
            tr.before,
            (_ground(a, env) for a in adds),
            (_ground(a, env) for a in dels),
            functional,
        )
        if got != tr.after:
            extra = sorted(str(a) for a in got - tr.after)
            missing = sorted(str(a) for a in tr.after - got)
            why = (
                f"its learnt effects do not reproduce {tr.action}: "
                + (f"{', '.join(missing)} became true unexplained" if missing else "")
                + ("; " if missing and extra else "")
                + (f"{', '.join(extra)} predicted but not observed" if extra else "")
                + ": left out"
            )
            return ActionReport(schema.name, n, "inconsistent", why, ev.ambiguous), None
    if not adds and not dels:
        return ActionReport(schema.name, n, "no-effect", "never changed anything: left out"), None
    order = {p.name: i for i, p in enumerate(lifter.preds.values())}

    def key(atom: Atom) -> tuple[int, tuple[str, ...]]:
        return (order.get(atom.predicate, 0), atom.args)

    pre = tuple(Literal(a) for a in sorted(ev.pre, key=key))
    # an atom false before every use may be a delete never seen (deleting a false atom shows
    # nothing): required false, so the learnt model never applies where it would be wrong
    unseen = sorted((ev.absent or set()) - adds - dels, key=key)
    pre += tuple(Literal(a, False) for a in unseen)
    post_adds = tuple(Literal(a) for a in sorted(adds, key=key))
    post_dels = tuple(Literal(a, False) for a in sorted(dels, key=key))
    post, effects = (post_adds, post_dels) if post_adds else (post_dels, ())
    where = tuple(
        Constraint("neq", left=schema.params[i].name, right=schema.params[j].name)
        for i, j in itertools.combinations(range(len(schema.params)), 2)
        if (i, j) not in ev.distinct
        and _overlap(lifter, schema.params[i].type, schema.params[j].type)
    )
    made = TopSchema(schema.name, schema.params, where, pre, post, effects, cost=schema.cost)
    return ActionReport(schema.name, n, "learnt", "", ev.ambiguous), made


def _overlap(lifter: _Lifter, a: str, b: str) -> bool:
    """Whether two parameter types share an object (else ``x != y`` says nothing)."""
    ma, mb = lifter.members.get(a), lifter.members.get(b)
    return a == b or ma is None or mb is None or not ma.isdisjoint(mb)


Component = TypingLiteral["pre", "add", "del"]


@dataclass(frozen=True)
class Score:
    """Counts for one component: literals in both, in the learnt model, in the true one."""

    both: int
    learnt: int
    true: int

    @property
    def precision(self) -> float:
        """Share of the learnt literals that are true ones (1.0 when nothing was learnt)."""
        return self.both / self.learnt if self.learnt else 1.0

    @property
    def recall(self) -> float:
        """Share of the true literals that were learnt (1.0 when there are none)."""
        return self.both / self.true if self.true else 1.0


def schema_sets(schema: TopSchema) -> dict[Component, frozenset[Literal]]:
    """A schema's pre-image literals, add effects and delete effects (post-condition and side
    effects together, split by sign), the three sets AMLGym's syntactic metrics compare."""
    made = (*schema.post, *schema.effects)
    return {
        "pre": frozenset(schema.pre),
        "add": frozenset(lit for lit in made if lit.positive),
        "del": frozenset(lit for lit in made if not lit.positive),
    }


def model_scores(learnt: Domain, true: Domain) -> dict[Component, Score]:
    """Syntactic precision and recall (AMLGym's): per component, the literals summed over
    every schema of the true domain (micro-average); a schema the learnt domain left out
    counts as learnt empty.  Parameters are matched by name (the signature's)."""
    mine = {s.name: schema_sets(s) for s in learnt.schemas}
    totals: dict[Component, list[int]] = {"pre": [0, 0, 0], "add": [0, 0, 0], "del": [0, 0, 0]}
    for schema in true.schemas:
        truth = schema_sets(schema)
        got = mine.get(schema.name, {"pre": frozenset(), "add": frozenset(), "del": frozenset()})
        for comp in ("pre", "add", "del"):
            t = totals[comp]
            t[0] += len(got[comp] & truth[comp])
            t[1] += len(got[comp])
            t[2] += len(truth[comp])
    return {c: Score(*v) for c, v in totals.items()}
