"""An external deep learner as one TOP's behaviour: a Stable-Baselines3 model, plugged in.

A model trained on :class:`rltops.gym.TopEnv` (one TOP as a Gymnasium task with the
reinforcement schema as its reward) answers ``model.predict(observation)``; wrapped by
:func:`sb3_policy` it drives that TOP inside a plan, beside neural and tabular modules::

    model = stable_baselines3.DQN("MlpPolicy", TopEnv(domain, "go24")).learn(20_000)
    executor.use_policy("go24", sb3_policy(model))   # NeuralExecutor or PlanExecutor

The TOP then acts as the model says (deterministic, no exploration) and learns nothing; the
other TOPs learn as before.  Nothing here imports SB3 or torch: a model is read by its
``predict`` (any object with SB3's ``predict(observation, deterministic=True)`` fits).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from rltops.errors import UsageError

__all__ = ["sb3_policy"]


def sb3_policy(model: Any) -> Callable[[Any], int]:
    """``observation → action``: the model's deterministic action (its ``predict``), checked
    to be one whole number; a model without ``predict`` is refused in one line."""
    predict = getattr(model, "predict", None)
    if not callable(predict):
        raise UsageError(
            f"{type(model).__name__} has no predict(observation, deterministic=True): "
            "not a Stable-Baselines3 model"
        )

    def policy(observation: Any) -> int:
        action, _state = predict(observation, deterministic=True)
        flat = np.asarray(action).reshape(-1)
        if flat.size != 1 or not np.issubdtype(flat.dtype, np.integer):
            raise UsageError(f"{type(model).__name__}.predict gave {action!r}, not one action")
        return int(flat[0])

    policy.__name__ = f"sb3_policy({type(model).__name__})"
    return policy
