"""Execution statistics from every engine: the Python and compiled kernels give equal tables
for the same seed, the counts agree with the trials' own reward counts, and the continuous and
neural executors record theirs through the same contract."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import rltops
from rltops.envs import make_environment
from rltops.exec import ExecutorConfig
from rltops.exec.contract import Executor, TrialBatch
from rltops.exec.core import Engine, compiled_unavailable
from rltops.exec.factory import make_executor
from rltops.learning.top_stats import StatisticsTable

ROOT = Path(__file__).resolve().parents[2]
FIVE_ROOMS = ROOT / "domains" / "five_rooms.tops"
MOUNTAIN_CAR = ROOT / "domains" / "mountain_car.tops"

needs_numba = pytest.mark.skipif(compiled_unavailable() is not None, reason="needs numba")


def _run(path: Path, goal: str, config: ExecutorConfig, trials: int, seed: int) -> Any:
    domain = rltops.load(path)
    ex = make_executor(domain, goal, make_environment(domain), config, rng=seed)
    batch = ex.trial_batch(trials)
    return ex, batch


def _agrees_with_trials(table: StatisticsTable, batch: TrialBatch) -> None:
    """Every +1 and −1 a trial counted is one execution's success or failure; every step is
    in one execution."""
    assert sum(s.successes for s in table.values()) == int(batch.successes.sum())
    assert sum(s.failures for s in table.values()) == int(batch.failures.sum())
    assert sum(s.steps for s in table.values()) == int(batch.steps.sum())


@needs_numba
@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"concurrent": True, "learner": "q"},
        {"trq": True, "reselect": "on_termination"},
        {"epsilon": 0.6, "step_cap": 40},
    ],
)
def test_python_and_compiled_give_equal_tables(kw: dict[str, Any]) -> None:
    """A seeded five-room run: the two engines' statistics are equal, field by field."""
    tables = []
    for engine in (Engine.PYTHON, Engine.COMPILED):
        ex, batch = _run(FIVE_ROOMS, "room4", ExecutorConfig(engine=engine, **kw), 60, 3)
        table = ex.statistics()
        _agrees_with_trials(table, batch)
        tables.append(table)
    assert tables[0] == tables[1]
    assert tables[0].dumps() == tables[1].dumps()
    assert set(tables[0]) <= {"go02", "go12", "go24", "go32", "go42", "go23", "go20", "go21"}


def test_a_long_run_flushes_the_buffer_and_counts_every_execution() -> None:
    """More executions than the kernel's buffer holds at once: none lost (Python engine)."""
    from rltops.exec import core

    ex, batch = _run(
        FIVE_ROOMS, "room4", ExecutorConfig(engine=Engine.PYTHON, epsilon=0.9, step_cap=60), 80, 1
    )
    table = ex.statistics()
    _agrees_with_trials(table, batch)
    saved = core.SEGMENT_BLOCK
    try:
        core.SEGMENT_BLOCK = 4
        again, _ = _run(
            FIVE_ROOMS,
            "room4",
            ExecutorConfig(engine=Engine.PYTHON, epsilon=0.9, step_cap=60),
            80,
            1,
        )
    finally:
        core.SEGMENT_BLOCK = saved
    assert again.statistics() == table
    assert sum(s.attempts for s in table.values()) > 4


def test_the_outcomes_of_five_rooms() -> None:
    """Each TOP's successes change exactly its post-condition's room and nothing else."""
    ex, _ = _run(FIVE_ROOMS, "room4", ExecutorConfig(engine=Engine.PYTHON), 40, 0)
    table = ex.statistics()
    for top, stats in table.items():
        target = f"room({top[3]})"
        source = f"room({top[2]})"
        if stats.successes:
            assert stats.changed == {f"+{target}": stats.successes, f"-{source}": stats.successes}
        assert stats.started_without == {}
        assert stats.attempts == stats.successes + stats.failures + stats.interrupted


def test_the_monolithic_baseline_records_none() -> None:
    """The monolithic pseudo-TOP is no TOP of the domain: no statistics."""
    ex, _ = _run(FIVE_ROOMS, "room4", ExecutorConfig(engine=Engine.PYTHON, monolithic=True), 5, 0)
    assert len(ex.statistics()) == 0


def test_greedy_evaluation_records_none() -> None:
    """Only learning trials count: greedy paths leave the table as it was."""
    ex, _ = _run(FIVE_ROOMS, "room4", ExecutorConfig(engine=Engine.PYTHON), 10, 0)
    before = ex.statistics()
    ex.greedy_lengths(list(range(50)))
    ex.greedy_path(3)
    assert ex.statistics() == before


@pytest.mark.parametrize("engine", [Engine.PYTHON, Engine.COMPILED])
def test_the_continuous_loop_records_its_executions(engine: Engine) -> None:
    """Mountain Car's tile-coded run: the same contract, the same agreement with its trials,
    and the same table on both engines."""
    if engine is Engine.COMPILED and compiled_unavailable() is not None:
        pytest.skip("needs numba")
    ex, batch = _run(
        MOUNTAIN_CAR, "over_the_hill", ExecutorConfig(engine=engine, step_cap=300), 3, 2
    )
    assert isinstance(ex, Executor)
    table = ex.statistics()
    _agrees_with_trials(table, batch)
    assert sum(s.attempts for s in table.values()) >= 3
    other = Engine.PYTHON if engine is Engine.COMPILED else None
    if other is not None:
        again, _ = _run(
            MOUNTAIN_CAR, "over_the_hill", ExecutorConfig(engine=other, step_cap=300), 3, 2
        )
        assert again.statistics() == table


def test_the_neural_executor_records_its_executions() -> None:
    """``--learner dqn``: the same statistics from its Python loop."""
    pytest.importorskip("torch", reason="the neural engine needs torch (rltops[deep])")
    config = ExecutorConfig(
        learner="dqn", step_cap=40, dqn_hidden=8, dqn_layers=1, dqn_learning_starts=10,
        dqn_batch=4, engine=Engine.AUTO,
    )  # fmt: skip
    ex, batch = _run(FIVE_ROOMS, "room4", config, 4, 0)
    table = ex.statistics()
    _agrees_with_trials(table, batch)
    assert sum(s.attempts for s in table.values()) >= 4
