"""Execution: the plan executor, the TOP executor, concurrent learning and multi-run learning."""

from __future__ import annotations

from rltops.exec.core import Engine
from rltops.exec.executor import (
    DEFAULT_STEP_CAP,
    ExecutorConfig,
    GreedyPath,
    LearnerName,
    MonolithicReward,
    PlanExecutor,
    Reselect,
    TreeMode,
    TrialRecord,
    monolithic_top,
)

__all__ = [
    "DEFAULT_STEP_CAP",
    "Engine",
    "ExecutorConfig",
    "GreedyPath",
    "LearnerName",
    "MonolithicReward",
    "PlanExecutor",
    "Reselect",
    "TreeMode",
    "TrialRecord",
    "monolithic_top",
]

from rltops.exec.learn import (
    GreedySummary,
    LearningResult,
    RunResult,
    learn,
    library_dir,
    write_outputs,
)

__all__ += ["GreedySummary", "LearningResult", "RunResult", "learn", "library_dir", "write_outputs"]
