"""The trace file format (rltops.learning.traces) and the commands `rltops traces` and
`rltops induce`: errors at `path:line`, reproducible files, round trips through PDDL and .tops."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import rltops
from rltops.cli import main
from rltops.learning.sam import schema_sets
from rltops.learning.traces import (
    Trace,
    TraceError,
    dumps_traces,
    loads_traces,
    parse_atom,
    read_traces,
)
from rltops.model import Atom

FIXTURES = Path(__file__).resolve().parent / "fixtures"
DOMAIN = str(FIXTURES / "lamps-domain.pddl")
PROBLEMS = [str(FIXTURES / "lamps-1.pddl"), str(FIXTURES / "lamps-2.pddl")]
HEADER = '{"format": "rltops-traces", "version": 1, "domain": "lamps"}'


def test_atoms_read_in_both_spellings() -> None:
    assert parse_atom("door(r1, r2)") == Atom("door", ("r1", "r2"))
    assert parse_atom("(door r1 r2)") == Atom("door", ("r1", "r2"))
    assert parse_atom("handempty") == parse_atom("(handempty)") == Atom("handempty")
    with pytest.raises(ValueError, match="not an atom"):
        parse_atom("door(r1 r2")


def test_a_file_round_trips_with_facts_written_once() -> None:
    s0 = frozenset({Atom("at", ("r1",)), Atom("door", ("r1", "r2"))})
    s1 = frozenset({Atom("at", ("r2",)), Atom("door", ("r1", "r2"))})
    trace = Trace("t", (s0, s1), (Atom("go", ("r1", "r2")),), "p", "walk")
    text = dumps_traces("lamps", [trace])
    assert json.loads(text.splitlines()[1])["facts"] == ["door(r1,r2)"]
    back = loads_traces(text)
    assert back.domain == "lamps" and back.traces == (trace,)
    assert back.places("f") == ["f:2: error: trace t, step 1"]


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        ([], "f:1: error: empty trace file"),
        (['{"format": "other"}'], "f:1: error: the first line must be the header"),
        (['{"format": "rltops-traces", "version": 9}'], "f:1: error: format version 9 is newer"),
        ([HEADER, "{not json"], "f:2: error: not JSON"),
        ([HEADER, "[1]"], "f:2: error: a trace line must be a JSON object"),
        ([HEADER, '{"states": [[]]}'], "f:2: error: a trace needs 'actions'"),
        ([HEADER, '{"states": [[]], "actions": ["go(a,b)"]}'], "f:2: error: 1 states and 1"),
        ([HEADER, "", '{"states": [["at("]], "actions": []}'], "f:3: error: state 0: 'at('"),
        ([HEADER, '{"states": [[1]], "actions": []}'], "f:2: error: state 0: 1 is not a string"),
        ([HEADER, '{"states": [[],[]], "actions": [7]}'], "f:2: error: action 0: 7 is not"),
        ([HEADER, '{"states": [[]], "actions": [], "x": 1}'], "f:2: error: unknown key 'x'"),
        ([HEADER, '{"states": [], "actions": []}'], "f:2: error: 'states' must be a non-empty"),
    ],
)
def test_bad_lines_are_errors_at_their_line(lines: list[str], message: str) -> None:
    with pytest.raises(TraceError) as err:
        loads_traces("\n".join(lines), "f")
    assert str(err.value).startswith(message), str(err.value)


def test_unreadable_files_are_one_line_errors(tmp_path: Path) -> None:
    with pytest.raises(TraceError, match="no such file"):
        read_traces(tmp_path / "missing.jsonl")
    (tmp_path / "bin.jsonl").write_bytes(b"\xff\xfe")
    with pytest.raises(TraceError, match="not UTF-8"):
        read_traces(tmp_path / "bin.jsonl")


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def test_traces_are_reproducible_for_a_seed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b, c = (tmp_path / f"{x}.jsonl" for x in "abc")
    for out, seed in ((a, "3"), (b, "3"), (c, "4")):
        code, err = _run(
            capsys, "traces", DOMAIN, *PROBLEMS, "--n", "6", "--seed", seed, "--out", str(out)
        )
        assert code == 0 and "6 traces (3 walks, 3 plans)" in err
    assert a.read_bytes() == b.read_bytes() != c.read_bytes()
    kinds = [t.kind for t in read_traces(a).traces]
    assert kinds == ["walk", "plan"] * 3


def test_induce_round_trips_through_pddl_and_tops(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    traces = tmp_path / "t.jsonl"
    assert _run(capsys, "traces", DOMAIN, *PROBLEMS, "--n", "10", "--out", str(traces))[0] == 0
    learnt_pddl = tmp_path / "learnt.pddl"
    code, err = _run(capsys, "induce", str(traces), "--domain", DOMAIN, "--out", str(learnt_pddl))
    assert code == 0 and "2 of 2 operators learnt" in err
    assert main(["plan", str(learnt_pddl), PROBLEMS[1]]) == 0  # the learnt domain plans
    assert "(switch-on " in capsys.readouterr().out
    learnt_tops = tmp_path / "learnt.tops"
    code, _ = _run(
        capsys, "induce", str(traces), "--domain", DOMAIN, PROBLEMS[0], "--out", str(learnt_tops)
    )
    assert code == 0
    true = rltops.lang.pddl.load_pddl(DOMAIN, PROBLEMS[0]).domain
    read = rltops.load(learnt_tops)
    assert main(["fmt", "--check", str(learnt_tops)]) == 0
    for schema in true.schemas:
        got = next(s for s in read.schemas if s.name == schema.name)
        assert schema_sets(got) == schema_sets(schema)


def test_induce_from_a_tops_domain(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    corridor = str(FIXTURES / "corridor.tops")
    traces, out = tmp_path / "c.jsonl", tmp_path / "c.tops"
    assert _run(capsys, "traces", corridor, "--n", "4", "--out", str(traces))[0] == 0
    code, err = _run(capsys, "induce", str(traces), "--domain", corridor, "--out", str(out))
    assert code == 0 and "move: learnt" in err
    assert main(["check", str(out)]) == 0


@pytest.mark.parametrize(
    ("argv", "message", "code"),
    [
        (["--domain", DOMAIN, "--out", "x.txt"], "ends in .tops or .pddl", 2),
        (["--domain", DOMAIN, "--out", "x.tops"], "give one of the PDDL domain's problems", 2),
        (["--domain", DOMAIN, *PROBLEMS, "--out", "x.pddl"], "at most one problem", 2),
    ],
)
def test_induce_refuses_what_cannot_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str, code: int
) -> None:
    traces = tmp_path / "t.jsonl"
    traces.write_text(HEADER + "\n")
    got, err = _run(capsys, "induce", str(traces), *argv)
    assert got == code and message in err


def test_a_bad_trace_file_is_reported_at_its_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    traces = tmp_path / "t.jsonl"
    traces.write_text(
        HEADER + '\n{"trace": "x", "states": [["at(r1)"], ["at(r2)"]], "actions": ["fly(r1)"]}\n'
    )
    code, err = _run(
        capsys, "induce", str(traces), "--domain", DOMAIN, "--out", str(tmp_path / "o.pddl")
    )
    assert code == 1
    assert err.startswith(f"{traces}:2: error: trace x, step 1: action fly(r1) names no operator")
    assert not (tmp_path / "o.pddl").exists()
    traces.write_text(HEADER + "\n{oops\n")
    code, err = _run(
        capsys, "induce", str(traces), "--domain", DOMAIN, "--out", str(tmp_path / "o.pddl")
    )
    assert code == 1 and err.startswith(f"{traces}:2: error: not JSON")


def test_traces_refuses_what_cannot_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "t.jsonl")
    code, err = _run(capsys, "traces", DOMAIN, "--out", out)
    assert code == 2 and "needs at least one PROBLEM" in err
    no_init = tmp_path / "d.tops"
    no_init.write_text(
        "domain d\ntype T = {a}\npredicate p(x: T)\ntop t(x: T) pre true post p(x)\n"
    )
    code, err = _run(capsys, "traces", str(no_init), "--out", out)
    assert code == 2 and "no `init` declaration" in err
    code, err = _run(capsys, "traces", DOMAIN, PROBLEMS[0], "--goal", "g", "--out", out)
    assert code == 2 and "--goal is for a .tops domain" in err
    assert not (tmp_path / "t.jsonl").exists()
