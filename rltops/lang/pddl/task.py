"""A PDDL task: read (:func:`load_pddl`), translated and grounded to its relaxed-reachable TOPs;
or made from a ``.tops`` domain (:func:`task_from_domain`)."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field, replace

from rltops.errors import SourceError, UsageError
from rltops.lang.diagnose import Unit
from rltops.lang.pddl.names import pddl_name, tops_name
from rltops.lang.pddl.reader import Reader
from rltops.lang.pddl.translate import translate
from rltops.lang.source import read_source
from rltops.model import Atom, Domain, Predicate, Top
from rltops.strips.grounding import (
    MAX_GROUND_TOPS,
    GroundingBudget,
    GroundingLimit,
    GroundingLimitError,
    ground_reachable,
    reachable_domain,
)
from rltops.strips.relaxed import h2_mutexes, operators_of

__all__ = ["PddlTask", "functional_dependencies", "load_pddl", "loads_pddl", "task_from_domain"]


@dataclass(frozen=True)
class PddlTask:
    """A planning task: a domain, the initial state, and the names of its goal and ``init``.

    ``domain.tops`` holds only the TOPs relaxed-reachable from ``initial``
    (see :mod:`rltops.strips.grounding`).  ``initial`` holds the dynamic atoms;
    static ones are ``domain.facts``.  Made by :func:`load_pddl` from PDDL, or by
    :func:`task_from_domain` from a ``.tops`` domain with an ``init``.
    """

    domain: Domain
    initial: frozenset[Atom]
    goal: str
    init: str
    parse_seconds: float = field(default=0.0, compare=False)
    ground_seconds: float = field(default=0.0, compare=False)


def load_pddl(
    domain_path: str | os.PathLike[str],
    problem_path: str | os.PathLike[str],
    *,
    infer_functional: bool = False,
    max_ground_tops: int = MAX_GROUND_TOPS,
    timeout: float | None = None,
) -> PddlTask:
    """Read a PDDL domain and problem into a :class:`PddlTask` (or raise :class:`SourceError`).

    ``infer_functional`` declares the functional dependencies the h² mutexes
    prove from the initial state (see :func:`functional_dependencies`).  Grounding stops
    with a :class:`~rltops.errors.UsageError` past ``max_ground_tops`` ground actions or
    ``timeout`` seconds.
    """
    texts: list[str] = []
    for p in (os.fspath(domain_path), os.fspath(problem_path)):
        try:
            texts.append(read_source(p))  # a regular file, bounded, UTF-8 (BOM dropped)
        except OSError as exc:
            raise UsageError(f"cannot read {p}: {exc.strerror or exc}") from None
    return loads_pddl(
        texts[0],
        texts[1],
        os.fspath(domain_path),
        os.fspath(problem_path),
        infer_functional=infer_functional,
        max_ground_tops=max_ground_tops,
        timeout=timeout,
    )


def loads_pddl(
    domain_text: str,
    problem_text: str,
    domain_name: str = "<domain>",
    problem_name: str = "<problem>",
    *,
    infer_functional: bool = False,
    max_ground_tops: int = MAX_GROUND_TOPS,
    timeout: float | None = None,
) -> PddlTask:
    """:func:`load_pddl` on texts; the names stand for the paths in diagnostics."""
    start = time.perf_counter()
    reader = Reader()
    reader.read_domain(Unit(domain_name, domain_text))
    if reader.diags:
        raise SourceError(reader.diags)
    problem = Unit(problem_name, problem_text)
    reader.read_problem(problem)
    if reader.diags:
        raise SourceError(reader.diags)
    domain, initial = translate(reader, problem, domain_name)
    parsed = time.perf_counter()
    try:
        grounding = ground_reachable(
            domain, initial, GroundingBudget.start(max_ground_tops, timeout)
        )
    except GroundingLimitError as exc:
        advice = "--timeout" if exc.limit is GroundingLimit.TIME else "--max-ground-tops N"
        raise UsageError(
            f"{problem_name}: grounding stopped at action '{pddl_name(exc.schema)}': {exc.why} "
            f"({exc.made:,} made so far); raise {advice}"
        ) from None
    tops = grounding.tops
    if reader.metric and any(a.cost_terms for a in reader.actions):
        tops = _function_costs(reader, tops)
    domain = replace(domain, tops=tops)
    if infer_functional:
        domain = functional_dependencies(domain, initial)
    done = time.perf_counter()
    name = domain.goals[0].name
    return PddlTask(domain, initial, name, name, parsed - start, done - parsed)


def functional_dependencies(domain: Domain, initial: frozenset[Atom]) -> Domain:
    """``domain`` with the functional dependencies h² mutexes prove from ``initial``.

    A dynamic predicate of two or more arguments gets ``exclusive(x)`` for an
    argument ``x`` when every two reachable atoms of it that agree on ``x`` are
    an h² mutex (never true together in a state reachable from ``initial``) and
    some two do agree: the blocks world's ``on(x, y)`` gets ``exclusive(x)`` and
    ``exclusive(y)``.  Planning from ``initial`` gains nothing (mutex pruning
    drops those conditions anyway); a universal tree of the converted domain
    does, for the states the task can reach.
    """
    reached, mutex = h2_mutexes(operators_of(domain.tops, domain.static_predicates), initial)
    by_pred: dict[str, list[Atom]] = {}
    for atom in reached:
        by_pred.setdefault(atom.predicate, []).append(atom)
    preds: list[Predicate] = []
    for p in domain.predicates:
        atoms = by_pred.get(p.name, [])
        keys = list(p.keys)
        if not p.static and len(p.params) >= 2:
            for i in range(len(p.params)):
                groups: dict[str, list[Atom]] = {}
                for atom in atoms:
                    groups.setdefault(atom.args[i], []).append(atom)
                shared = [g for g in groups.values() if len(g) > 1]
                if (
                    shared
                    and (i,) not in keys
                    and all(
                        b in mutex.get(a, frozenset())
                        for g in shared
                        for j, a in enumerate(g)
                        for b in g[j + 1 :]
                    )
                ):
                    keys.append((i,))
        preds.append(replace(p, keys=tuple(keys)))
    return replace(domain, predicates=tuple(preds))


def _function_costs(reader: Reader, tops: tuple[Top, ...]) -> tuple[Top, ...]:
    """Each ground TOP's cost with its cost functions' values added; a grounding whose
    function has no value in ``:init`` is left out (PDDL: an undefined value makes the
    action inapplicable)."""
    values = {
        (f, tuple(tops_name(x) for x in args)): v for (f, args), v in reader.function_values.items()
    }
    terms = {tops_name(a.name): (a.params, a.cost_terms) for a in reader.actions if a.cost_terms}
    out: list[Top] = []
    for top in tops:
        entry = terms.get(top.schema)
        if entry is None:
            out.append(top)
            continue
        params, cost_terms = entry
        position = {v: i for i, (v, _) in enumerate(params)}
        extra = 0
        defined = True
        for f, args, _ in cost_terms:
            key = (f, tuple(top.args[position[t]] if var else tops_name(t) for t, var in args))
            if key not in values:
                defined = False
                break
            extra += values[key]
        if defined:
            out.append(replace(top, cost=top.cost + extra))
    return tuple(out)


def task_from_domain(domain: Domain, goal: str | None = None, init: str | None = None) -> PddlTask:
    """The task of a ``.tops`` domain for one goal and one ``init`` (each may be left out
    when there is only one), its TOPs cut down to those reachable from the initial state."""
    start = time.perf_counter()
    goal_name = _only(domain.name, "goal", [g.name for g in domain.goals], goal, "--goal")
    if goal is not None:
        domain.goal(goal)
    init_name = _only(domain.name, "initial state", [i.name for i in domain.inits], init, "--init")
    if init is not None:
        domain.init(init)
    initial = frozenset(domain.init(init_name).atoms)
    reduced = reachable_domain(domain, initial)
    return PddlTask(reduced, initial, goal_name, init_name, 0.0, time.perf_counter() - start)


def _only(domain: str, what: str, names: list[str], chosen: str | None, option: str) -> str:
    if chosen is not None:
        return chosen
    if len(names) == 1:
        return names[0]
    if not names:
        raise UsageError(
            f"domain {domain!r} has no {what}s"
            if what == "goal"
            else f"domain {domain!r} has no `init` declaration: add one, or give a state with --from"
        )
    known = ", ".join(names)
    raise UsageError(f"domain {domain!r} has several {what}s; choose one with {option}: {known}")
