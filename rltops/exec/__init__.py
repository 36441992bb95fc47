"""Execution: the loops — the plan executor, the TOP executor, concurrent learning, the engines.

Whole studies (runs, experiments, sweeps, records) are one layer up, in :mod:`rltops.studies`.
"""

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
