"""Traces from rltops's own runs (`rltops learn --traces`, rltops.studies.run_traces): the file
`rltops induce` reads, its successes only, reproducible, and the loop closed on five_rooms and on
lantern, whose induced go01 has the `not lit` effect the shipped domain misses."""

from __future__ import annotations

from pathlib import Path

import pytest

from rltops.cli import main
from rltops.lang import load
from rltops.learning.traces import read_traces
from rltops.model import Atom, Literal
from rltops.studies import learn
from rltops.studies.run_traces import run_traces, write_run_traces

DOMAINS = Path(__file__).resolve().parents[2] / "domains"
FIVE_ROOMS = str(DOMAINS / "five_rooms.tops")
LANTERN = str(DOMAINS / "lantern.tops")


def _learn(tmp_path: Path, domain: str, *extra: str, name: str = "t.jsonl") -> Path:
    out = tmp_path / name
    code = main(["learn", domain, "--no-eval", "--traces", str(out), *extra])
    assert code == 0
    return out


def _induce(tmp_path: Path, traces: Path, domain: str) -> dict[str, object]:
    """Induced without and with --constants: TOPs without parameters turn it on by themselves."""
    plain, flagged = tmp_path / "learnt.tops", tmp_path / "learnt_constants.tops"
    assert main(["induce", str(traces), "--domain", domain, "--out", str(plain)]) == 0
    assert (
        main(["induce", str(traces), "--domain", domain, "--out", str(flagged), "--constants"]) == 0
    )
    assert plain.read_bytes() == flagged.read_bytes()
    return {t.name: t for t in load(str(plain)).tops}


def test_five_rooms_loop_recovers_the_tops_it_executed(tmp_path: Path) -> None:
    traces = _learn(tmp_path, FIVE_ROOMS, "--goal", "room4", "--trials", "20", "--runs", "2")
    shipped = {t.name: t for t in load(FIVE_ROOMS).tops}
    read = read_traces(traces)
    assert read.domain == "five_rooms" and read.traces
    for trace in read.traces:  # successes only: each ends where the TOP's post-condition holds
        assert trace.kind == "run" and len(trace.actions) == 1
        top = shipped[str(trace.actions[0])]
        assert all((lit.atom in trace.states[1]) == lit.positive for lit in top.post)
        assert all((lit.atom in trace.states[0]) == lit.positive for lit in top.pre)
    learnt = _induce(tmp_path, traces, FIVE_ROOMS)
    assert set(learnt) == {"go02", "go12", "go32", "go24"}  # the room4 tree's TOPs
    for name, top in learnt.items():
        assert top.pre_set == shipped[name].pre_set  # type: ignore[attr-defined]
        assert top.post_set == shipped[name].post_set  # type: ignore[attr-defined]
        assert not top.effects  # type: ignore[attr-defined]


def test_lantern_go01_is_induced_with_the_effect_the_domain_misses(tmp_path: Path) -> None:
    traces = _learn(tmp_path, LANTERN, "--trials", "3", "--runs", "2", "--seed", "1")
    shipped = {t.name: t for t in load(LANTERN).tops}
    not_lit = Literal(Atom("lit"), False)
    assert not_lit not in shipped["go01"].effects
    learnt = _induce(tmp_path, traces, LANTERN)
    go01 = learnt["go01"]
    assert not_lit in go01.effects + go01.post  # type: ignore[attr-defined]
    assert Literal(Atom("room", ("1",)), True) in go01.post  # type: ignore[attr-defined]


def test_the_file_is_the_same_for_a_seed_and_any_jobs(tmp_path: Path) -> None:
    flags = ["--goal", "room4", "--trials", "10", "--runs", "3", "--seed", "5"]
    one = _learn(tmp_path, FIVE_ROOMS, *flags, "--jobs", "1", name="one.jsonl")
    two = _learn(tmp_path, FIVE_ROOMS, *flags, "--jobs", "2", name="two.jsonl")
    assert one.read_bytes() == two.read_bytes()
    assert len(read_traces(one).traces) >= 4  # every run's TOPs of the room4 tree


def test_the_library_writes_what_the_command_writes(tmp_path: Path) -> None:
    flags = ["--goal", "room4", "--trials", "10", "--runs", "2", "--seed", "2"]
    cli = _learn(tmp_path, FIVE_ROOMS, *flags)
    result = learn(
        load(FIVE_ROOMS), "room4", trials=10, runs=2, seed=2, evaluate=False, traces=True
    )
    found = write_run_traces(tmp_path / "lib.jsonl", result)
    assert (tmp_path / "lib.jsonl").read_bytes() == cli.read_bytes()
    executions = [e for r in result.runs for e in r.executions]
    assert found.successes == sum(e.count for e in executions if e.outcome == "success")
    assert found.failures == sum(e.count for e in executions if e.outcome == "failure")
    assert len(found.traces) == sum(e.outcome == "success" for e in executions)
    plain = learn(load(FIVE_ROOMS), "room4", trials=10, runs=2, seed=2, evaluate=False)
    assert all(not r.executions for r in plain.runs)  # only when asked for
    assert not run_traces(plain).traces
    assert plain.steps.tolist() == result.steps.tolist()  # recording changes no trial


def test_bad_traces_paths_are_refused_before_learning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["learn", FIVE_ROOMS, "--goal", "room4", "--traces", str(tmp_path)])
    assert code == 1
    assert "it is a folder, not a file" in capsys.readouterr().err


def test_the_file_is_the_same_on_either_engine(tmp_path: Path) -> None:
    flags = ["--trials", "2", "--runs", "2"]
    python = _learn(tmp_path, LANTERN, *flags, "--engine", "python", name="python.jsonl")
    compiled = _learn(tmp_path, LANTERN, *flags, "--engine", "compiled", name="compiled.jsonl")
    assert python.read_bytes() == compiled.read_bytes()
