"""SAM learning (rltops.learning.sam): a tiny known domain recovered exactly from enough traces,
safe from one; ambiguous bindings, noise and unseen operators left out; exclusive predicates."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import pytest

import rltops
from rltops.errors import UsageError
from rltops.lang.pddl import PddlTask, load_pddl
from rltops.learning.sam import learn_sam, model_scores, schema_sets
from rltops.learning.traces import Transition
from rltops.model import Atom, Domain
from rltops.planning import applicable_tops, build_tree, prescribed_plan, progress
from rltops.strips.grounding import ground_reachable
from rltops.studies.traces import TraceTask, generate_traces

FIXTURES = Path(__file__).resolve().parent / "fixtures"
DOMAIN = FIXTURES / "lamps-domain.pddl"


def _task(problem: str) -> PddlTask:
    return load_pddl(DOMAIN, FIXTURES / problem)


def _trace_task(task: PddlTask, name: str) -> TraceTask:
    return TraceTask(name, task.domain, task.initial, task.domain.goal(task.goal).condition)


TASKS = [_task("lamps-1.pddl"), _task("lamps-2.pddl")]
TRACE_TASKS = [_trace_task(t, f"p{i}") for i, t in enumerate(TASKS)]


def _learn(n: int, seed: int = 0) -> Domain:
    traces = generate_traces(TRACE_TASKS, n, seed, length=15)
    return learn_sam((tr for t in traces for tr in t.transitions()), TASKS[0].domain).domain


def _with_schemas(task: PddlTask, learnt: Domain) -> Domain:
    """The task's domain (its objects, facts) with the learnt schemas, grounded from its start."""
    from dataclasses import replace

    domain = replace(task.domain, schemas=learnt.schemas, tops=())
    return replace(domain, tops=ground_reachable(domain, task.initial).tops)


def test_enough_traces_recover_the_domain_exactly() -> None:
    learnt = _learn(10)
    true = TASKS[0].domain
    for schema in true.schemas:
        got = next(s for s in learnt.schemas if s.name == schema.name)
        assert schema_sets(got) == schema_sets(schema), schema.name
    scores = model_scores(learnt, true)
    assert all(s.precision == 1.0 and s.recall == 1.0 for s in scores.values())


def _reachable(task: PddlTask) -> list[frozenset[Atom]]:
    seen = {task.initial}
    todo = deque([task.initial])
    while todo:
        state = todo.popleft()
        for top in applicable_tops(task.domain, state):
            nxt = progress(state, top, task.domain)
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return sorted(seen, key=sorted)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_one_trace_gives_a_safe_model(seed: int) -> None:
    """From a single walk: pre-images a superset of the true ones, effects a subset, and in
    every reachable state each learnt action that applies applies truly, with the same result."""
    learnt = _learn(1, seed)
    true = TASKS[0].domain
    for schema in learnt.schemas:
        truth = schema_sets(next(s for s in true.schemas if s.name == schema.name))
        mine = schema_sets(schema)
        assert mine["pre"] >= truth["pre"]
        assert mine["add"] <= truth["add"] and mine["del"] <= truth["del"]
    for task in TASKS:
        model = _with_schemas(task, learnt)
        truth_tops = {(t.schema, t.args): t for t in task.domain.tops}
        for state in _reachable(task):
            for top in applicable_tops(model, state):
                real = truth_tops[(top.schema, top.args)]
                assert set(applicable_tops(task.domain, state)) >= {real}
                assert progress(state, top, model) == progress(state, real, task.domain)


def test_plans_of_the_learnt_model_are_valid_in_the_true_domain() -> None:
    learnt = _learn(10)
    for task in TASKS:
        model = _with_schemas(task, learnt)
        goal = task.domain.goal(task.goal).condition
        tree = build_tree(model, goal, mode="lazy", initial=task.initial)
        plan = prescribed_plan(tree, task.initial)
        truth = {(t.schema, t.args): t for t in task.domain.tops}
        state = task.initial
        for top in plan:
            real = truth[(top.schema, top.args)]
            assert real in applicable_tops(task.domain, state)
            state = progress(state, real, task.domain)
        assert all((lit.atom in state) == lit.positive for lit in goal)


def _t(before: set[str], action: str, after: set[str]) -> Transition:
    from rltops.learning.traces import parse_atom

    return Transition(
        frozenset(parse_atom(a) for a in before),
        parse_atom(action),
        frozenset(parse_atom(a) for a in after),
    )


FACTS = {"door(r1,r2)", "door(r2,r1)", "in(l1,r1)"}


def test_an_unseen_operator_is_left_out_and_reported() -> None:
    result = learn_sam([_t({"at(r1)"} | FACTS, "go(r1,r2)", {"at(r2)"} | FACTS)], TASKS[0].domain)
    assert result.learnt == ("go",)
    report = {r.name: r for r in result.reports}
    assert report["switch-on"].status == "unseen"
    go = result.domain.schemas[0]
    assert [str(x) for x in go.where] == ["a != b"]
    assert sorted(str(x) for x in go.pre) == ["at(a)", "door(a,b)", "door(b,a)"]  # both held


def test_a_change_the_effects_cannot_reproduce_leaves_the_operator_out() -> None:
    noisy = [
        _t({"at(r1)", "dark(l1)"} | FACTS, "go(r1,r2)", {"at(r2)", "dark(l1)"} | FACTS),
        _t({"at(r2)", "dark(l1)"} | FACTS, "go(r2,r1)", {"at(r1)"} | FACTS),  # l1 lit itself
    ]
    result = learn_sam(noisy, TASKS[0].domain)
    report = {r.name: r for r in result.reports}["go"]
    assert report.status == "inconsistent" and "dark(l1)" in report.reason
    assert result.domain.schemas == ()


def test_a_binding_of_one_object_twice_is_ambiguous_and_resolved_elsewhere() -> None:
    """go(r1, r1) deletes and adds at(r1): nothing changes, so it teaches no effect; with only
    that observation no `a != b` is learnt either, and the operator changes nothing: left out."""
    loop = _t({"at(r1)", "door(r1,r1)"}, "go(r1,r1)", {"at(r1)", "door(r1,r1)"})
    alone = learn_sam([loop], TASKS[0].domain)
    assert {r.name: r.status for r in alone.reports}["go"] == "no-effect"
    both = learn_sam(
        [loop, _t({"at(r1)", "door(r1,r2)"}, "go(r1,r2)", {"at(r2)", "door(r1,r2)"})],
        TASKS[0].domain,
    )
    (go,) = both.domain.schemas
    assert go.where == ()  # seen with a = b
    assert sorted(str(x) for x in (*go.post, *go.effects)) == ["at(b)", "not at(a)"]


def test_an_ambiguous_add_is_learnt_when_only_one_lifting_survives() -> None:
    """switch-on(l1, r1) where ... a change lifting two ways is resolved by the refutations."""
    sig = rltops.loads(
        "domain d\ntype T = {a, b}\npredicate p(x: T)\npredicate q(x: T)\n"
        "top t(x: T, y: T) pre q(x) post p(y)\ninit s = q(a)\n"
    )
    # t(a, a): p(a) lifts as p(x) or p(y); t(b, a) from q(b): p(a) is p(y) only, refuting p(x)
    result = learn_sam(
        [
            _t({"q(a)"}, "t(a,a)", {"q(a)", "p(a)"}),
            _t({"q(b)"}, "t(b,a)", {"q(b)", "p(a)"}),
        ],
        sig,
    )
    (t,) = result.domain.schemas
    assert [str(x) for x in t.post] == ["p(y)"]
    assert {r.name: r.ambiguous for r in result.reports}["t"] == 1


def test_exclusive_predicates_imply_their_deletes() -> None:
    domain = rltops.load(FIXTURES / "corridor.tops")
    task = TraceTask(
        "start", domain, frozenset(domain.init("start").atoms), domain.goals[0].condition
    )
    traces = generate_traces([task], 4, 0, length=10)
    result = learn_sam((tr for t in traces for tr in t.transitions()), domain)
    move = next(s for s in result.domain.schemas if s.name == "move")
    assert sorted(str(x) for x in move.pre) == [
        "at(x)",
        "link(x,y)",
        "link(y,x)",
    ]  # links go both ways
    assert [str(x) for x in move.post] == ["at(y)"] and move.effects == ()
    assert result.learnt == ("move", "look")


def test_errors_name_the_transition() -> None:
    with pytest.raises(UsageError, match=r"t\.jsonl:3: error: trace x, step 1: action fly\(r1\)"):
        learn_sam(
            [_t(set(), "fly(r1)", set())],
            TASKS[0].domain,
            names=["t.jsonl:3: error: trace x, step 1"],
        )
    with pytest.raises(UsageError, match="go takes 2"):
        learn_sam([_t(set(), "go(r1)", set())], TASKS[0].domain)
    with pytest.raises(UsageError, match="names no predicate"):
        learn_sam([_t({"nope(r1)"}, "go(r1,r2)", set())], TASKS[0].domain)
    with pytest.raises(UsageError, match="declares static"):
        learn_sam([_t({"at(r1)"}, "go(r1,r2)", {"at(r1)", "door(r1,r2)"})], TASKS[0].domain)


ROOMS = (
    "domain rooms\ntype Room = {0, 1, 2}\npredicate room(r: Room) exclusive\n"
    "top go01 pre room(0) post room(1)\ntop go12 pre room(1) post room(2)\n"
    "top go10 pre room(1) post room(0)\ninit s = room(0)\ngoal g = room(2)\n"
)


def test_constants_are_learnt_only_when_asked() -> None:
    """TOPs over constants (the paper's rooms): without --constants their changes cannot be
    lifted, so they are left out as inconsistent; with it they are recovered exactly."""
    domain = rltops.loads(ROOMS)
    task = TraceTask("s", domain, frozenset(domain.init("s").atoms), domain.goal("g").condition)
    traces = generate_traces([task], 6, 0, length=8)
    steps = [tr for t in traces for tr in t.transitions()]
    plain = learn_sam(steps, domain)
    assert {r.status for r in plain.reports} == {"inconsistent"} and plain.domain.schemas == ()
    learnt = learn_sam(steps, domain, constants=True)
    assert learnt.learnt == ("go01", "go12", "go10")
    for schema in domain.schemas:
        got = next(s for s in learnt.domain.schemas if s.name == schema.name)
        assert schema_sets(got) == schema_sets(schema)


TAPE = (
    "domain tape\npredicate rewound\npredicate zero\n"
    "top rewind pre true post rewound effects not zero\ntop reset pre true post zero\n"
)


def test_a_delete_never_seen_is_required_false() -> None:
    """movie's rewind deletes counter-at-zero; seen only where it was false already, the delete
    is invisible: the learnt rewind requires `not zero`, so it never applies where it would
    wrongly keep `zero` (a plan `reset, rewind` for `rewound and zero` is never made)."""
    domain = rltops.loads(TAPE)
    seen = [_t(set(), "rewind", {"rewound"}), _t({"rewound"}, "reset", {"rewound", "zero"})]
    learnt = learn_sam(seen, domain).domain
    rewind = next(s for s in learnt.schemas if s.name == "rewind")
    assert [str(x) for x in rewind.pre] == ["not zero"] and rewind.effects == ()
    true = {t.name: t for t in domain.tops}
    states = [frozenset(x) for x in ([], [Atom("zero")], [Atom("rewound")])]
    states.append(frozenset({Atom("zero"), Atom("rewound")}))
    model = _with_learnt(domain, learnt)
    for state in states:
        for top in applicable_tops(model, state):
            assert progress(state, top, model) == progress(state, true[top.name], domain)


def _with_learnt(domain: Domain, learnt: Domain) -> Domain:
    from dataclasses import replace

    made = replace(domain, schemas=learnt.schemas, tops=())
    return replace(made, tops=ground_reachable(made, frozenset()).tops)
