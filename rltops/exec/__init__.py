"""Execution: the loops — the plan executor, the TOP executor, concurrent learning, the engines.

Every executor keeps one contract (:class:`~rltops.exec.contract.Executor`, its
``capabilities`` declared); :func:`~rltops.exec.factory.make_executor` chooses the one a
world needs.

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
    from rltops.exec.contract import (
        Capabilities,
        Executor,
        ExecutorConfig,
        GreedyPath,
        TrialBatch,
        monolithic_top,
    )
    from rltops.exec.core import TrialRecord
    from rltops.exec.executor import PlanExecutor
    from rltops.exec.factory import make_executor

__all__ = [
    "DEFAULT_STEP_CAP",
    "Capabilities",
    "Engine",
    "Executor",
    "ExecutorConfig",
    "GreedyPath",
    "LearnerName",
    "MonolithicReward",
    "PlanExecutor",
    "Reselect",
    "Starts",
    "TreeMode",
    "TrialBatch",
    "TrialRecord",
    "make_executor",
    "monolithic_top",
]

_LAZY = {
    "Capabilities": "rltops.exec.contract",
    "Executor": "rltops.exec.contract",
    "ExecutorConfig": "rltops.exec.contract",
    "GreedyPath": "rltops.exec.contract",
    "PlanExecutor": "rltops.exec.executor",
    "TrialBatch": "rltops.exec.contract",
    "TrialRecord": "rltops.exec.core",
    "make_executor": "rltops.exec.factory",
    "monolithic_top": "rltops.exec.contract",
}


def __getattr__(name: str) -> object:
    """The executors' names, imported on first use (they bring numpy)."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'rltops.exec' has no attribute {name!r}")
