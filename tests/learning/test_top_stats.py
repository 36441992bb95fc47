"""Execution statistics per TOP: golden counts of a hand-built list of executions, the file
format, merging, and the finder over run, results and library folders."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rltops.learning.top_stats import (
    FILE_NAME,
    Execution,
    StatisticsError,
    StatisticsTable,
    TopStatistics,
    load_statistics,
)

PRE = (("room(2)", True), ("door_open", False))


def _executions() -> list[Execution]:
    """Five executions of go24 and one of go42, written by hand."""
    s = frozenset
    return [
        Execution("go24", "success", 3, s({"room(2)"}), s({"room(4)", "lit"}), PRE),
        Execution("go24", "success", 5, s({"room(2)"}), s({"room(4)", "lit"}), PRE),
        Execution("go24", "success", 3, s({"room(2)", "door_open"}), s({"room(4)"}), PRE),
        Execution("go24", "failure", 2, s({"room(2)"}), s({"room(1)"}), PRE),
        Execution("go24", "interrupted", 7, s({"room(2)"}), s({"room(2)"}), PRE),
        Execution("go42", "interrupted", 1, s({"room(4)"}), s({"room(4)"}), ()),
    ]


def test_golden_statistics_of_hand_built_executions() -> None:
    """Every field counted as the module's docstring says."""
    table = StatisticsTable.from_executions(_executions())
    go24 = table["go24"]
    assert go24 == TopStatistics(
        attempts=5,
        successes=3,
        failures=1,
        interrupted=1,
        failure_atoms={"room(2)": 1},
        durations={3: 2, 5: 1},
        steps=20,
        changed={"+lit": 2, "+room(4)": 3, "-door_open": 1, "-room(2)": 3},
        started_without={"not door_open": 1},
        succeeded_without={"not door_open": 1},
    )
    assert go24.success_rate == pytest.approx(0.75)
    assert go24.mean_duration == pytest.approx(11 / 3)
    assert go24.duration_quantile(0.5) == 3
    assert go24.duration_quantile(0.9) == 5
    assert go24.duration_quantile(0.0) == 3
    go42 = table["go42"]
    assert go42.success_rate is None and go42.mean_duration is None
    assert go42.duration_quantile(0.5) is None


def test_merge_is_exact_and_associative() -> None:
    """Statistics of parts merged equal those of the whole, in any grouping."""
    runs = _executions()
    a, b, c = (StatisticsTable.from_executions(part) for part in (runs[:2], runs[2:4], runs[4:]))
    whole = StatisticsTable.from_executions(runs)
    assert a.merge(b).merge(c) == whole == a.merge(b.merge(c)) == c.merge(a).merge(b)
    assert StatisticsTable.merge_all([a, b, c]) == whole


def test_round_trip_and_damage(tmp_path: Path) -> None:
    """save/load give the same table; a damaged, foreign or too-new file is a clear error."""
    table = StatisticsTable.from_executions(_executions())
    path = tmp_path / FILE_NAME
    table.save(path)
    assert StatisticsTable.load(path) == table
    assert json.loads(path.read_text())["version"] == 1
    path.write_text('{"format": "rltops-top-stats", "version": 1, "tops": {"go24": {"attem')
    with pytest.raises(StatisticsError, match="damaged statistics file"):
        StatisticsTable.load(path)
    path.write_text('{"format": "rltops-top-stats", "version": 99, "tops": {}}')
    with pytest.raises(StatisticsError, match="newer"):
        StatisticsTable.load(path)
    path.write_text('{"format": "rltops-top-stats", "version": 1, "tops": {"a": {"attempts": 2}}}')
    with pytest.raises(StatisticsError, match="attempts"):
        StatisticsTable.load(path)
    path.write_text("[]")
    with pytest.raises(StatisticsError, match="not an rltops statistics file"):
        StatisticsTable.load(path)
    with pytest.raises(StatisticsError, match="no such file"):
        StatisticsTable.load(tmp_path / "missing.json")


def test_finder_merges_runs_once(tmp_path: Path) -> None:
    """A library folder's run-NNN files are merged; a folder's own file stands alone."""
    runs = _executions()
    a = StatisticsTable.from_executions(runs[:3])
    b = StatisticsTable.from_executions(runs[3:])
    a.save(tmp_path / "save" / "run-000" / FILE_NAME)
    b.save(tmp_path / "save" / "run-001" / FILE_NAME)
    assert load_statistics(tmp_path / "save") == a.merge(b)
    assert load_statistics(tmp_path / "save" / "run-001") == b
    assert load_statistics(tmp_path / "save" / "run-001" / FILE_NAME) == b
    a.save(tmp_path / "out" / "runs" / "run-000" / FILE_NAME)
    b.save(tmp_path / "out" / "runs" / "run-001" / FILE_NAME)
    assert load_statistics(tmp_path / "out") == a.merge(b)
    a.merge(b).save(tmp_path / "out" / FILE_NAME)  # the merged file: the runs not added again
    assert load_statistics(tmp_path / "out") == a.merge(b)
    (tmp_path / "empty").mkdir()
    with pytest.raises(StatisticsError, match=FILE_NAME):
        load_statistics(tmp_path / "empty")
