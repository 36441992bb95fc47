"""The contradiction report: one seeded mistake of each kind is reported at its TOP with its
evidence and fix, the correct domain gives none; ``rltops check --against`` on run folders,
statistics files, traces and PDDL; ``rltops learn`` prints it; saves add up over re-use."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import rltops
from rltops.lang.pddl.task import load_pddl
from rltops.learning.library import QLibrary
from rltops.learning.top_stats import Execution, StatisticsTable, load_statistics
from rltops.learning.traces import Trace, read_traces, write_traces
from rltops.model import Atom
from rltops.studies.contradictions import (
    ReportSettings,
    contradictions,
    render_report,
    trace_statistics,
)

ROOT = Path(__file__).resolve().parents[2]
FIVE_ROOMS = ROOT / "domains" / "five_rooms.tops"

HEADER = """domain seeded
type Room = {0, 1, 2, 3}
predicate room(r: Room) exclusive
predicate lit
predicate door_open
"""
CORRECT = (
    HEADER
    + """top go01 pre room(0) post room(1) effects lit
top go12 pre room(1) post room(2)
top go20 pre room(2) post room(0)
goal back = room(0)
"""
)
SEEDED = (
    HEADER
    + """top go01 pre room(0) post room(1)
top go12 pre room(1) and door_open post room(2)
top go20 pre room(2) post room(0) effects not door_open
top go13 pre room(1) post room(3)
goal back = room(0)
"""
)


def _world() -> list[Execution]:
    """What the world did, the same whichever domain describes it: go01 lights the lamp,
    go12 succeeds with the door shut, go20 leaves the door alone, go13 never arrives."""
    s = frozenset
    pre12 = (("room(1)", True), ("door_open", True))
    return [
        *[Execution("go01", "success", 4, s({"room(0)"}), s({"room(1)", "lit"}), (("room(0)", True),))] * 6,
        *[Execution("go12", "success", 3, s({"room(1)", "lit"}), s({"room(2)", "lit"}), pre12)] * 5,
        *[Execution("go20", "success", 2, s({"room(2)"}), s({"room(0)"}), (("room(2)", True),))] * 5,
        *[Execution("go13", "failure", 9, s({"room(1)"}), s({"room(0)"}), (("room(1)", True),))] * 5,
    ]  # fmt: skip


def _domain(tmp_path: Path, text: str, name: str) -> rltops.Domain:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return rltops.load(path)


def test_one_seeded_mistake_of_each_kind(tmp_path: Path) -> None:
    """Each kind once, at the TOP's line, with its evidence and the fixing clause."""
    domain = _domain(tmp_path, SEEDED, "seeded.tops")
    found = contradictions(StatisticsTable.from_executions(_world()), domain)
    by_kind = {c.kind: c for c in found}
    assert sorted(by_kind) == sorted(
        ["side-effect", "unneeded-pre", "unseen-effect", "never-reached"]
    )
    assert len(found) == 4
    side = by_kind["side-effect"]
    assert (side.top, side.evidence, side.out_of) == ("go01", 6, 6)
    assert side.fix == "top go01 pre room(0) post room(1) effects lit"
    assert side.span is not None and (side.span.line, side.span.column) == (6, 5)
    pre = by_kind["unneeded-pre"]
    assert (pre.top, pre.evidence) == ("go12", 5)
    assert pre.fix == "top go12 pre room(1) post room(2)"
    unseen = by_kind["unseen-effect"]
    assert (unseen.top, unseen.out_of) == ("go20", 5)
    assert unseen.fix == "top go20 pre room(2) post room(0)"
    never = by_kind["never-reached"]
    assert (never.top, never.evidence) == ("go13", 5)
    text = render_report(found)
    assert f"{domain.path}:6:5: warning: TOP go01: undeclared side effect: lit after 6 of 6" in text
    assert "note: fix: top go01 pre room(0) post room(1) effects lit" in text


def test_the_correct_domain_gives_no_report(tmp_path: Path) -> None:
    """The same executions against the domain that says what the world does: nothing (go13,
    which the correct domain has not, is left out)."""
    domain = _domain(tmp_path, CORRECT, "correct.tops")
    assert contradictions(StatisticsTable.from_executions(_world()), domain) == []


def test_thin_evidence_says_nothing(tmp_path: Path) -> None:
    """Below the thresholds nothing is reported; lowering them reports again."""
    domain = _domain(tmp_path, SEEDED, "seeded.tops")
    few = StatisticsTable.from_executions(_world()[:4] + _world()[6:8])
    assert contradictions(few, domain) == []
    low = ReportSettings(min_successes=2, min_attempts=2)
    assert {c.kind for c in contradictions(few, domain, low)} == {"side-effect", "unneeded-pre"}


def test_five_rooms_learning_agrees_with_its_domain() -> None:
    """An exclusive predicate's other atoms going false is declared: the shipped domain's own
    run has no contradiction."""
    result = rltops.learn(rltops.load(FIVE_ROOMS), "room4", trials=30, runs=1, seed=0)
    assert len(result.statistics) >= 2
    assert result.contradictions == []
    assert result.summary()["contradictions"] == []


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rltops", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )


def test_learn_prints_the_report_and_saves_statistics_that_add_up(tmp_path: Path) -> None:
    """A domain that forgets ``exclusive``: ``learn`` prints the side effects, ``summary.json``
    lists them, the library and the results folder keep top_stats.json, and ``--load`` then
    ``--save`` adds the new executions to the old."""
    text = FIVE_ROOMS.read_text(encoding="utf-8").replace(") exclusive", ")")
    domain = tmp_path / "rooms.tops"
    domain.write_text(text, encoding="utf-8")
    first = _cli("learn", str(domain), "--goal", "room4", "--trials", "20", "--runs", "1",
                 "--out", str(tmp_path / "out"), "--save", str(tmp_path / "lib"))  # fmt: skip
    assert first.returncode == 0, first.stderr
    assert "contradiction(s) between the executions and the domain" in first.stdout
    assert "undeclared side effect: not room(2)" in first.stdout
    assert f"{domain}:16:5: warning: TOP go24" in first.stdout
    summary = json.loads((tmp_path / "out" / "summary.json").read_text(encoding="utf-8"))
    assert {c["kind"] for c in summary["contradictions"]} == {"side-effect"}
    assert summary["top_stats"]["go24"]["successes"] >= 1
    saved = load_statistics(tmp_path / "lib")
    assert saved == load_statistics(tmp_path / "out" / "top_stats.json")
    assert QLibrary.load(tmp_path / "lib" / "run-000").statistics == saved
    again = _cli("learn", str(domain), "--goal", "room4", "--trials", "10", "--runs", "1",
                 "--seed", "4", "--load", str(tmp_path / "lib"), "--save", str(tmp_path / "lib2"),
                 "--out", str(tmp_path / "out2"))  # fmt: skip
    assert again.returncode == 0, again.stderr
    new = load_statistics(tmp_path / "out2")
    assert load_statistics(tmp_path / "lib2") == saved.merge(new)


def test_check_against_a_run_folder_and_a_statistics_file(tmp_path: Path) -> None:
    """Exit 1 and the diagnostics against the wrong domain; 0 and one line against the right."""
    out = tmp_path / "out"
    run = _cli("learn", str(FIVE_ROOMS), "--goal", "room4", "--trials", "15", "--out", str(out))
    assert run.returncode == 0, run.stderr
    good = _cli("check", str(FIVE_ROOMS), "--against", str(out))
    assert good.returncode == 0, good.stderr
    assert good.stdout.startswith(f"{FIVE_ROOMS}: no contradiction with {out} (")
    wrong = tmp_path / "rooms.tops"
    wrong.write_text(FIVE_ROOMS.read_text(encoding="utf-8").replace(") exclusive", ")"), "utf-8")
    bad = _cli("check", str(wrong), "--against", str(out / "top_stats.json"))
    assert bad.returncode == 1
    assert f"{wrong}:16:5: warning: TOP go24: undeclared side effect: not room(2)" in bad.stdout
    assert "note: fix: top go24 pre room(2) post room(4) effects not room(2)" in bad.stdout
    assert bad.stdout.rstrip().splitlines()[-1].startswith(f"{wrong}: ")
    missing = _cli("check", str(FIVE_ROOMS), "--against", str(tmp_path / "nowhere"))
    assert missing.returncode == 1 and "no such file or folder" in missing.stderr
    assert "Traceback" not in missing.stderr


def test_check_against_traces_of_a_pddl_domain(tmp_path: Path) -> None:
    """Traces (docs/induce.md's JSONL) against a PDDL domain: gripper's ``move`` said to make
    ``free`` false where it starts is an unseen effect at the action's line."""
    pddl = Path("/work/shared/pddl/gripper")
    if not pddl.is_dir():
        pytest.skip("the shared PDDL domains are not here")
    domain_text = (pddl / "domain.pddl").read_text(encoding="utf-8")
    seeded = domain_text.replace(
        "(not (at-robby ?from))))", "(not (at-robby ?from)) (not (free ?from))))", 1
    )
    assert seeded != domain_text
    (tmp_path / "domain.pddl").write_text(seeded, encoding="utf-8")
    task = load_pddl(tmp_path / "domain.pddl", pddl / "task01.pddl")
    robby = "at-robby"
    here = next(a.args[0] for a in task.initial if a.predicate == robby)
    move = next(
        t for t in task.domain.tops if t.schema == "move" and t.args[0] == here != t.args[1]
    )
    there = move.args[1]
    states = [frozenset(task.initial)]
    steps = []
    for i in range(6):
        src, dst = (here, there) if i % 2 == 0 else (there, here)
        steps.append(Atom("move", (src, dst)))
        states.append((states[-1] - {Atom(robby, (src,))}) | {Atom(robby, (dst,))})
    traces = tmp_path / "traces.jsonl"
    write_traces(traces, task.domain.name, [Trace("t1", tuple(states), tuple(steps))])
    table, unknown = trace_statistics(read_traces(traces), task.domain)
    assert unknown == 0 and sum(s.successes for s in table.values()) == 6
    res = _cli("check", str(tmp_path / "domain.pddl"), "--problem", str(pddl / "task01.pddl"),
               "--against", str(traces), "--min-successes", "3")  # fmt: skip
    assert res.returncode == 1, res.stdout + res.stderr
    assert f"declared effect not free({here}) never seen in 3 successful executions" in res.stdout
    assert f"{tmp_path / 'domain.pddl'}:10:" in res.stdout
    no_problem = _cli("check", str(tmp_path / "domain.pddl"), "--against", str(traces))
    assert no_problem.returncode == 1 and "add --problem" in no_problem.stderr
