"""``init NAME = atoms``: parsed, resolved, formatted and round-tripped; subtypes by inclusion."""

from __future__ import annotations

from pathlib import Path

import pytest

import rltops
from rltops.cli import main
from rltops.lang.format import format_domain, format_file
from rltops.lang.parser import parse_file_text
from rltops.model import Atom, Init

SOURCE = """domain rooms
type Room = {0, 1, 2}
predicate room(r: Room) exclusive
predicate lit
predicate door(a: Room, b: Room) static
fact door(0, 1), door(1, 2)
top go(a: Room, b: Room)
    where door(a, b)
    pre   room(a)
    post  room(b)
top switch pre room(2) post lit
goal bright = lit
init start = room(0) and door(0, 1)
init nowhere = true
"""


def test_inits_are_resolved() -> None:
    domain = rltops.loads(SOURCE)
    assert domain.inits == (
        Init("start", (Atom("room", ("0",)),)),  # the fact door(0,1) is dropped
        Init("nowhere", ()),
    )
    assert domain.init("start").atoms == (Atom("room", ("0",)),)
    with pytest.raises(rltops.UsageError, match="initial states: start, nowhere"):
        domain.init("elsewhere")


def test_inits_round_trip_through_both_formatters() -> None:
    domain = rltops.loads(SOURCE)
    text = format_domain(domain)
    assert "init start = room(0)\ninit nowhere = true\n" in text
    assert rltops.loads(text) == domain
    once = format_file(parse_file_text(SOURCE, "rooms.tops"))
    assert "init start = room(0) and door(0, 1)" in once
    assert format_file(parse_file_text(once, "rooms.tops")) == once


def test_long_inits_are_wrapped() -> None:
    atoms = " and ".join(f"p{i}" for i in range(30))
    preds = "\n".join(f"predicate p{i}" for i in range(30))
    text = format_domain(rltops.loads(f"domain d\n{preds}\ninit s = {atoms}\n"))
    lines = [x for x in text.split("\n") if x.startswith(("init", "    p"))]
    assert len(lines) > 1 and all(len(x) <= 100 for x in lines)
    assert lines[0].endswith(" and") and lines[1].startswith("    p")
    assert rltops.loads(text).inits[0].atoms == tuple(Atom(f"p{i}") for i in range(30))


def test_plan_from_an_init(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "rooms.tops"
    path.write_text(SOURCE)
    assert main(["plan", str(path), "--init", "start"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("go(0,1)\ngo(1,2)\nswitch\n; plan length 3")  # the file's names
    plan = tmp_path / "plan.txt"
    assert main(["plan", str(path), "--init", "start", "--plan-out", str(plan)]) == 0
    assert plan.read_text().startswith("(go n__0 n__1)\n(go n__1 n__2)\n(switch)\n")  # PDDL
    assert main(["plan", str(path), "--init"]) == 1
    assert "several initial states; choose one with --init: start, nowhere" in (
        capsys.readouterr().err
    )


def test_a_subtype_parameter_fits_a_supertype_argument() -> None:
    domain = rltops.loads(
        "domain d\ntype Thing = {a, b, t}\ntype Truck = {t}\n"
        "predicate at(x: Thing)\ntop go(v: Truck) pre true post at(v)\n"
    )
    assert [t.name for t in domain.tops] == ["go(t)"]
    with pytest.raises(rltops.SourceError, match="parameter 'v' has type Thing"):
        rltops.loads(
            "domain d\ntype Thing = {a, b, t}\ntype Truck = {t}\n"
            "predicate at(x: Truck)\ntop go(v: Thing) pre true post at(v)\n"
        )
