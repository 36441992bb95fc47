"""``rltops plan --stats RUN_DIR [--learnt-cost]``: golden text, JSON, DOT, pictures, errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from rltops.cli import main
from rltops.learning.top_stats import StatisticsTable, TopStatistics

ROOT = Path(__file__).resolve().parents[2]
TWO_ROUTES = str(ROOT / "domains" / "two_routes.tops")
HAS_DOT = shutil.which("dot") is not None


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(["plan", *args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def run_dir(tmp_path: Path) -> Path:
    """A run folder whose statistics make the route through room 2 the cheaper (go02 + go23 =
    20 steps, go01 + go13 = 26) and the less likely to fail."""
    table = StatisticsTable(
        {
            "go01": TopStatistics(attempts=10, successes=10, durations={8: 10}, steps=80),
            "go13": TopStatistics(
                attempts=10, successes=9, failures=1, durations={18: 9}, steps=170
            ),
            "go02": TopStatistics(attempts=5, successes=5, durations={9: 5}, steps=45),
            "go23": TopStatistics(attempts=4, successes=4, durations={11: 4}, steps=44),
        }
    )
    folder = tmp_path / "run-000"
    folder.mkdir()
    table.save(folder / "top_stats.json")
    return tmp_path  # a results folder: its runs' files are found and merged


def test_stats_annotate_the_declared_tree(
    capsys: pytest.CaptureFixture[str], run_dir: Path
) -> None:
    assert run(capsys, TWO_ROUTES, "--stats", str(run_dir)) == (
        0,
        "room(3)\n"
        "├── go13 ← room(1)  [90% of 10, 18.0 steps]\n"
        "│   └── go01 ← room(0)  [100% of 10, 8.0 steps]\n"
        "└── go23 ← room(2)  [100% of 4, 11.0 steps]\n",
        "",
    )


def test_learnt_duration_costs_choose_the_other_branch(
    capsys: pytest.CaptureFixture[str], run_dir: Path
) -> None:
    code, out, err = run(capsys, TWO_ROUTES, "--stats", str(run_dir), "--learnt-cost", "duration")
    assert (code, err) == (0, "")
    assert out == (
        "room(3)  [cost 0]\n"
        "├── go13 ← room(1)  [90% of 10, 18.0 steps; cost 18]\n"
        "└── go23 ← room(2)  [100% of 4, 11.0 steps; cost 11]\n"
        "    └── go02 ← room(0)  [100% of 5, 9.0 steps; cost 20]\n"
        "learnt costs (duration: mean steps of its successful executions):\n"
        "  go01  8.000\n"
        "  go02  9.000\n"
        "  go13  18.000\n"
        "  go23  11.000\n"
    )
    code, out, _ = run(
        capsys,
        TWO_ROUTES,
        "--stats",
        str(run_dir),
        "--learnt-cost",
        "duration",
        "--from",
        "room(0)",
    )
    assert (code, out) == (0, "go02\ngo23\n")


def test_learnt_failure_costs_and_fallback(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    # go02 never ran: the prior's log 2 keeps it dearer than go01's near-certain success
    StatisticsTable(
        {
            "go01": TopStatistics(attempts=8, successes=8, durations={4: 8}, steps=32),
            "go13": TopStatistics(attempts=8, successes=8, durations={9: 8}, steps=72),
        }
    ).save(tmp_path / "top_stats.json")
    code, out, _ = run(
        capsys, TWO_ROUTES, "--stats", str(tmp_path / "top_stats.json"), "--learnt-cost", "failure"
    )
    assert code == 0
    assert "│   └── go01 ← room(0)  [100% of 8, 4.0 steps; cost 0.211]" in out
    assert "└── go23 ← room(2)  [not seen; cost 0.693]" in out
    assert "  go02  0.693  (no evidence: fallback)" in out
    assert "  go01  0.105\n" in out


def test_json_carries_the_statistics_and_costs(
    capsys: pytest.CaptureFixture[str], run_dir: Path
) -> None:
    code, out, _ = run(
        capsys, TWO_ROUTES, "--stats", str(run_dir), "--learnt-cost", "duration", "--format", "json"
    )
    doc = json.loads(out)
    assert code == 0
    assert doc["costs"] == {"go01": 8.0, "go02": 9.0, "go13": 18.0, "go23": 11.0}
    by_top = {n["top"]: n for n in doc["nodes"] if n["top"]}
    assert by_top["go02"]["cost"] == 20.0
    assert by_top["go02"]["success_rate"] == 1.0 and by_top["go02"]["mean_duration"] == 9.0
    assert by_top["go13"]["success_rate"] == 0.9 and by_top["go13"]["attempts"] == 10
    # no --stats: the JSON as before (no statistics keys, integer costs)
    plain = json.loads(run(capsys, TWO_ROUTES, "--format", "json")[1])
    assert "costs" not in plain and all("success_rate" not in n for n in plain["nodes"])
    assert {n["cost"] for n in plain["nodes"]} == {0, 1, 2}


def test_dot_and_render_with_stats(
    capsys: pytest.CaptureFixture[str], run_dir: Path, tmp_path: Path
) -> None:
    target = tmp_path / "tree.dot"
    code, out, _ = run(
        capsys, TWO_ROUTES, "--stats", str(run_dir), "--format", "dot", "--render", str(target)
    )
    assert code == 0 and target.read_text(encoding="utf-8") == out
    assert 'n1 -> n0 [label="go13\\n90% of 10, 18.0 steps", color="#2e7c46", penwidth=3.70];' in out
    if not HAS_DOT:
        pytest.skip("needs Graphviz's dot program")
    pytest.importorskip("graphviz")
    svg = tmp_path / "tree.svg"
    assert run(capsys, TWO_ROUTES, "--stats", str(run_dir), "--render", str(svg))[0] == 0
    text = svg.read_text(encoding="utf-8")
    assert "<svg" in text and "90% of 10, 18.0 steps" in text


def test_errors_are_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, err = run(capsys, TWO_ROUTES, "--learnt-cost", "failure")
    assert (code, out) == (2, "")
    assert "--learnt-cost failure prices the TOPs from execution statistics" in err
    code, _, err = run(capsys, TWO_ROUTES, "--stats", str(tmp_path / "missing"))
    assert code == 1 and err.strip().endswith("missing: no such file or folder")
    assert len(err.strip().splitlines()) == 1
    (tmp_path / "top_stats.json").write_text("{not json", encoding="utf-8")
    code, _, err = run(capsys, TWO_ROUTES, "--stats", str(tmp_path))
    assert code == 1 and "damaged statistics file" in err and "Traceback" not in err
    StatisticsTable().save(tmp_path / "top_stats.json")
    code, _, err = run(
        capsys, TWO_ROUTES, "--stats", str(tmp_path), "--learnt-cost", "duration", "--search", "bfs"
    )
    assert code == 2 and "--search bfs ignores the TOPs' costs" in err
    with pytest.raises(SystemExit) as exit_info:
        main(["plan", TWO_ROUTES, "--learnt-cost", "speed"])
    assert exit_info.value.code == 2
    assert "invalid choice: 'speed'" in capsys.readouterr().err
