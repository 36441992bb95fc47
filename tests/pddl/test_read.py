"""Reading PDDL: the mapping to TOPs, types, statics, names, and the features that are accepted."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rltops
from rltops.lang.format import format_domain
from rltops.lang.parser import KEYWORDS
from rltops.lang.pddl import load_pddl, loads_pddl, pddl_name, tops_name
from rltops.model import Atom, Constraint, Literal, Param
from rltops.strips.grounding import reachable_domain

from .helpers import FIXTURE_TASKS, fixture_task, need_shared, shared_paths


def lit(text: str, positive: bool = True) -> Literal:
    pred, _, rest = text.partition("(")
    args = tuple(a.strip() for a in rest.rstrip(")").split(",") if a.strip())
    return Literal(Atom(pred, args), positive)


def test_an_action_becomes_a_top_schema() -> None:
    task = fixture_task("blocks", "blocks-3")
    d = task.domain
    assert d.name == "blocks"  # PDDL is case-insensitive: names are read lowercased
    stack = next(s for s in d.schemas if s.name == "stack")
    assert stack.params == (Param("x", "block"), Param("y", "block"))
    assert stack.where == ()
    assert stack.pre == (lit("holding(x)"), lit("clear(y)"))
    # add effects are the post-condition, delete effects the `not` side effects
    assert stack.post == (lit("clear(x)"), lit("handempty"), lit("on(x,y)"))
    assert stack.effects == (lit("holding(x)", False), lit("clear(y)", False))
    assert task.goal == task.init == "sussman"
    assert d.goal("sussman").condition == (lit("on(a,b)"), lit("on(b,c)"))
    assert task.initial == frozenset(
        {Atom("on", ("c", "a")), Atom("ontable", ("a",)), Atom("ontable", ("b",))}
        | {Atom("clear", ("c",)), Atom("clear", ("b",)), Atom("handempty")}
    )
    assert d.init("sussman").atoms[0] == Atom("on", ("c", "a"))  # in file order


def test_stack_on_itself_keeps_the_atom_it_adds_and_deletes() -> None:
    # stack(a,a) adds clear(a) and deletes it: PDDL deletes first, so clear(a) stays true
    # (it never applies from a real blocks state anyway: holding(a) and clear(a) are mutex)
    tops = {t.name: t for t in fixture_task("blocks", "blocks-3").domain.tops}
    stack = tops["stack(a,a)"]
    assert Literal(Atom("clear", ("a",))) in stack.makes_true
    assert Literal(Atom("clear", ("a",)), False) not in stack.makes_true
    assert Literal(Atom("holding", ("a",)), False) in stack.makes_true


def test_types_hold_the_objects_of_their_subtypes() -> None:
    d = fixture_task("logistics", "logistics-1").domain
    types = {t.name: t.constants for t in d.types}
    assert types["vehicle"] == ("plane", "t1", "t2")
    assert types["physobj"] == ("plane", "t1", "t2", "p1")
    assert types["place"] == ("ap1", "ap2", "po1", "po2")
    assert "object" not in types  # nothing is declared with the root type itself
    # parents before children, so a parameter of a supertype ranges over every subtype
    assert [t.name for t in d.types][:3] == ["physobj", "place", "city"]
    at = d.predicate("at")
    assert at.params == (Param("obj", "physobj"), Param("loc", "place"))


def test_types_without_objects_are_left_out_with_what_needs_them() -> None:
    d = fixture_task("logistics", "logistics-2").domain
    assert "airplane" not in {t.name for t in d.types}
    assert {s.name for s in d.schemas} == {"load-truck", "unload-truck", "drive-truck"}


def test_untyped_domains_use_object_and_static_predicates() -> None:
    d = fixture_task("gripper", "gripper-2").domain
    assert [t.name for t in d.types] == ["object"]
    static = {p.name for p in d.predicates if p.static}
    assert static == {"room", "ball", "gripper"}
    assert Atom("ball", ("ball1",)) in d.facts
    # static literals stay in the schema's pre-image and leave the ground one
    pick = next(t for t in d.tops if t.schema == "pick")
    assert {x.atom.predicate for x in pick.pre} == {"at", "at-robby", "free"}


def test_negative_preconditions_equality_constants_and_costs() -> None:
    task = fixture_task("lights", "lights-1")
    d = task.domain
    flip_on = next(s for s in d.schemas if s.name == "flip-on")
    assert flip_on.pre == (lit("on(s)", False), lit("broken(s)", False), lit("power"))
    light = next(s for s in d.schemas if s.name == "light")
    assert light.where == (Constraint("neq", left="s", right="main"),)
    assert d.type("switch").constants == ("main", "s1", "s2")  # constants come first
    # an action with only delete effects has them as post-condition
    flip_off = next(s for s in d.schemas if s.name == "flip-off")
    assert (flip_off.post, flip_off.effects) == ((lit("on(s)", False),), ())
    assert d.goal(task.goal).condition == (
        lit("lit(kitchen)"),
        lit("on(s1)", False),
        lit("lit(hall)", False),
    )
    assert task.initial == frozenset()


def test_reserved_words_and_encoded_names() -> None:
    d = fixture_task("names", "names-1").domain
    assert [t.name for t in d.types] == ["Init"]
    assert d.type("Init").constants == ("Top", "3", "E__x")
    assert [s.name for s in d.schemas] == ["Post"]
    assert d.schemas[0].params == (Param("Where", "Init"),)
    assert d.goals[0].name == "True"


@pytest.mark.parametrize(("domain", "problem"), FIXTURE_TASKS)
def test_every_fixture_converts_to_a_tops_file_that_loads(domain: str, problem: str) -> None:
    task = fixture_task(domain, problem)
    text = format_domain(task.domain)
    model = rltops.loads(text, name=f"{problem}.tops")
    # the .tops file grounds every TOP; cut to the reachable ones it is the PDDL task's domain
    assert reachable_domain(model, task.initial) == task.domain
    assert set(task.domain.tops) <= set(model.tops)


def test_only_reachable_tops_are_grounded() -> None:
    task = fixture_task("logistics", "logistics-1")
    full = rltops.loads(format_domain(task.domain))
    assert len(task.domain.tops) < len(full.tops)
    # no TOP loads a package into a truck in the other city
    assert "load-truck(p1,t2,po1)" not in {t.name for t in task.domain.tops}
    assert "load-truck(p1,t1,po1)" in {t.name for t in task.domain.tops}


@pytest.mark.slow
def test_shared_tasks_convert_and_ground() -> None:
    need_shared()
    for domain in ("blocks", "gripper", "logistics", "movie"):
        for number in range(1, 9):
            d, p = shared_paths(domain, number)
            task = load_pddl(d, p)
            model = rltops.loads(format_domain(task.domain))
            assert reachable_domain(model, task.initial) == task.domain, (domain, number)


NAMES = st.from_regex(r"[a-z][a-z0-9_\-]{0,8}", fullmatch=True) | st.sampled_from(
    [
        "n__3",
        "n__m7",
        "n__03",
        "n__m0",
        "e__x",
        "e___y",
        "e__when",
        "object",
        "top",
        "init",
        "e__top",
        "when",
        "e__n__3",
        "goal",
    ]
)


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(st.lists(NAMES, min_size=1, max_size=6, unique=True))
@pytest.mark.slow
def test_the_name_code_is_injective_and_round_trips(names: list[str]) -> None:
    tops = [tops_name(n) for n in names]
    assert len(set(tops)) == len(tops)  # distinct PDDL names stay distinct
    for _n, t in zip(names, tops, strict=True):
        assert t not in KEYWORDS
        back = pddl_name(t)
        assert back.lower() == back or tops_name(back.lower()) == t
        assert tops_name(back.lower()) == t  # PDDL → .tops → PDDL → .tops is exact


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(
    st.integers(-50, 50).map(str) | st.from_regex(r"[A-Za-z_][A-Za-z0-9_\-]{0,6}", fullmatch=True)
)
def test_tops_names_get_valid_pddl_names(name: str) -> None:
    if name in KEYWORDS:
        return
    out = pddl_name(name)
    assert out[0].isalpha() and all(c.isalnum() or c in "-_" for c in out)
    assert out.lower() not in {"and", "not", "or", "either", "when", "forall", "exists"}
    if name.lower() == name:  # PDDL ignores case, so only lowercase names come back exactly
        assert tops_name(out) == name


def test_integers_are_encoded_reversibly() -> None:
    assert [pddl_name(x) for x in ("0", "12", "-3")] == ["n__0", "n__12", "n__m3"]
    assert [tops_name(x) for x in ("n__0", "n__12", "n__m3")] == ["0", "12", "-3"]


def test_comments_case_and_layout_do_not_matter() -> None:
    domain = """; comment
    (DEFINE (DOMAIN Tiny) ; another
      (:PREDICATES (P ?X) (Q))
      (:ACTION Go :PARAMETERS (?X) :PRECONDITION (P ?X) :EFFECT (AND (Q) (NOT (P ?X)))))"""
    problem = "(define (problem one) (:domain tiny) (:objects a) (:init (p a)) (:goal (q)))"
    task = loads_pddl(domain, problem)
    assert [t.name for t in task.domain.tops] == ["go(a)"]
