"""The one factory: the executor a world needs, chosen by what each executor says it runs.

Callers hold the :class:`~rltops.exec.contract.Executor` it returns and ask its
``capabilities``, never its type; adding an executor is one branch here
(docs/development.md, "The executor contract").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rltops.errors import UsageError
from rltops.exec.continuous import ContinuousExecutor
from rltops.exec.contract import Executor, ExecutorConfig
from rltops.exec.executor import PlanExecutor
from rltops.learning import QLibrary
from rltops.model import Domain, Goal

__all__ = ["make_executor"]


def make_executor(
    domain: Domain,
    goal: str | Goal,
    env: Any,
    config: ExecutorConfig | None = None,
    *,
    rng: np.random.Generator | int | None = None,
    library: QLibrary | None = None,
) -> Executor:
    """The executor for ``goal`` in ``env``: networks for ``--learner dqn`` (the neural
    engine, imported only then), linear modules over a continuous world, tables (on the
    configuration's engine) otherwise; ``library`` is adopted, checked, before any trial
    (:meth:`~rltops.exec.contract.Executor.adopt`).  A world only a network can read (raw
    observations) with another learner is refused in one line."""
    if config is not None and config.neural:
        from rltops.exec.neural.executor import NeuralExecutor

        return NeuralExecutor(domain, goal, env, config, library=library, rng=rng)
    if getattr(env, "needs_network", False):
        raise UsageError(
            f"{type(env).__name__} gives raw observations (neural = true): learn it with a "
            "neural learner, --learner dqn"
        )
    if ContinuousExecutor.runs(env):
        return ContinuousExecutor(domain, goal, env, config, library=library, rng=rng)
    return PlanExecutor(domain, goal, env, config, library=library, rng=rng)
