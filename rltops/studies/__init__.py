"""Studies: what runs jobs and writes results — ``learn``, experiments, sweeps, records, reports.

The layer above :mod:`rltops.exec` (the loops): one job body, one seeding scheme, dispatch to
local processes or Ray, and the files a study leaves (docs/development.md).
"""

from __future__ import annotations

from rltops.studies.learn import (
    GreedySummary,
    LearningResult,
    RunResult,
    learn,
    library_dir,
    write_outputs,
)

__all__ = ["GreedySummary", "LearningResult", "RunResult", "learn", "library_dir", "write_outputs"]
