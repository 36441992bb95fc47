"""``rltops learn`` and ``rltops run`` on the gridworld, end to end on the command line."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

from rltops.cli import main

ROOT = Path(__file__).resolve().parents[2]
FIVE = str(ROOT / "domains" / "five_rooms.tops")


@pytest.fixture(scope="module")
def learnt(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two runs of 30 trials, seed 3, with one job: outputs in out/, Q-libraries in q/."""
    base = tmp_path_factory.mktemp("learn")
    argv = ["learn", FIVE, "--goal", "room4", "--trials", "30", "--runs", "2", "--seed", "3"]
    assert main([*argv, "--jobs", "1", "--out", str(base / "out"), "--save", str(base / "q")]) == 0
    return base


def test_learn_writes_its_files(learnt: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines = (learnt / "out" / "trials.csv").read_text().splitlines()
    assert lines[0] == "run,trial,steps,capped,successes,failures,tops_used"
    assert len(lines) == 1 + 2 * 30
    summary = json.loads((learnt / "out" / "summary.json").read_text())
    assert summary["runs"] == 2 and summary["trials"] == 30
    if importlib.util.find_spec("matplotlib") is not None:  # the curve needs the plot extra
        assert (learnt / "out" / "curve.png").stat().st_size > 0
    else:
        assert not (learnt / "out" / "curve.png").exists()
    for run in ("run-000", "run-001"):
        manifest = json.loads((learnt / "q" / run / "manifest.json").read_text())
        assert {m["top"] for m in manifest["modules"]} <= {"go02", "go12", "go24", "go32"}


def test_learn_is_independent_of_jobs(learnt: Path, tmp_path: Path) -> None:
    argv = ["learn", FIVE, "--goal", "room4", "--trials", "30", "--runs", "2", "--seed", "3"]
    assert main([*argv, "--jobs", "2", "--out", str(tmp_path), "--no-eval"]) == 0
    assert (tmp_path / "trials.csv").read_bytes() == (learnt / "out" / "trials.csv").read_bytes()


def test_run_prints_the_path_and_the_shortest_one(
    learnt: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", FIVE, "--goal", "room4", "--load", str(learnt / "q" / "run-000")]
    code = main([*argv, "--start", "3,2"])
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"{learnt / 'q' / 'run-000'}: 4 of 4 Q-module(s) match TOPs of five_rooms"
    assert out[1].startswith("#" * 30)  # then the ASCII map
    assert re.fullmatch(r"\s+0\s+\(3, 2\)\s+go02", next(line for line in out if "(3, 2)" in line))
    # seeded: after 30 trials the greedy walk arrives, 8 steps longer than the shortest path
    # ((3, 2) → door (7, 7) → door (22, 13))
    assert out[-1] == "39 steps: reached the goal room4 (shortest path: 31 steps)"
    assert code == 0


def test_run_says_when_the_walk_does_not_arrive(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Two trials leave a greedy loop from (3, 2) (seed 3): the walk runs to its 1,000-step
    bound, says so, and exits 1."""
    argv = ["learn", FIVE, "--goal", "room4", "--trials", "2", "--runs", "1", "--seed", "3"]
    assert main([*argv, "--jobs", "1", "--save", str(tmp_path), "--no-eval"]) == 0
    capsys.readouterr()
    run = ["run", FIVE, "--goal", "room4", "--load", str(tmp_path / "run-000"), "--start", "3,2"]
    assert main(run) == 1
    last = capsys.readouterr().out.splitlines()[-1]
    assert last == "1000 steps: did NOT reach the goal room4 (shortest path: 31 steps)"


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--load", "/nonexistent/q"], "no Q-library at /nonexistent/q"),
        (["--start", "0,0"], "(0, 0) is not a free cell of layout five_rooms"),
        (["--gui"], "--gui is for the hexapod environment"),
    ],
)
def test_run_errors_are_one_line(
    learnt: Path, extra: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", FIVE, "--goal", "room4", "--load", str(learnt / "q" / "run-000")]
    assert main([*argv, *extra]) == 1
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1


def test_on_policy_learners_refuse_concurrency(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["learn", FIVE, "--goal", "room4", "--learner", "sarsa-lambda", "--concurrent"]
    assert main([*argv, "--trials", "2"]) == 2  # two flags that do not go together: usage
    assert "is on-policy" in capsys.readouterr().err
