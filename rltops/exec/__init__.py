"""Execution: the loops — the plan executor, the TOP executor, concurrent learning, the engines.

Whole studies (runs, experiments, sweeps, records) are one layer up, in :mod:`rltops.studies`.
The settings table (:mod:`rltops.exec.settings`) loads without numpy; the executors load on
first use, so that ``rltops --help`` stays quick.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from rltops.exec.settings import (
    DEFAULT_STEP_CAP,
    Engine,
    LearnerName,
    MonolithicReward,
    Reselect,
    Starts,
    TreeMode,
)

if TYPE_CHECKING:
    from rltops.exec.executor import (
        ExecutorConfig,
        GreedyPath,
        PlanExecutor,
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
    "Starts",
    "TreeMode",
    "TrialRecord",
    "monolithic_top",
]

_LAZY = {
    "ExecutorConfig": "rltops.exec.executor",
    "GreedyPath": "rltops.exec.executor",
    "PlanExecutor": "rltops.exec.executor",
    "TrialRecord": "rltops.exec.executor",
    "monolithic_top": "rltops.exec.executor",
}


def __getattr__(name: str) -> object:
    """The executors' names, imported on first use (they bring numpy)."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'rltops.exec' has no attribute {name!r}")
