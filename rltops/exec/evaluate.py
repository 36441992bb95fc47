"""Greedy (ε = 0) evaluation on any environment, without learning.

:meth:`~rltops.exec.contract.Executor.greedy_episode` runs one greedy episode on
any executor and world; this module adds the hexapod ``legs`` mode's walking
distance.  Nothing here updates or adds a Q-module.
"""

from __future__ import annotations

import math
from typing import Any

from rltops.errors import UsageError
from rltops.exec.contract import Executor, GreedyPath, StepHook

__all__ = ["greedy_episode", "walk_distance"]


def greedy_episode(
    executor: Executor,
    observation: Any,
    *,
    max_steps: int = 500,
    on_step: StepHook | None = None,
) -> GreedyPath:
    """One greedy episode from ``observation`` on any executor (500 steps at most by default);
    ``on_step(step, top name, observation)`` before each action.  A continuous world's path
    records no state indices (``states`` counts the steps: ``-1`` each)."""
    return executor.greedy_episode(observation, max_steps=max_steps, on_step=on_step)


def walk_distance(
    executor: Executor,
    *,
    seconds: float = 10.0,
    on_step: StepHook | None = None,
) -> float:
    """``legs`` mode: metres gained along the start heading in ``seconds`` of greedy walking.

    Each time the goal (``advanced``) holds the environment is rebased, as if the
    ``walk`` TOP were started again, and walking goes on.  Needs an executor that makes
    one greedy choice per observation (``capabilities.stepwise``).
    """
    if not executor.capabilities.stepwise:
        raise UsageError("walking the legs mode needs one greedy choice per step (a tabular world)")
    env: Any = executor.env
    obs = env.reset_to(())
    start = obs.pose
    moves = max(1, round(seconds / env.gait.move_time))
    for step in range(moves):
        choice = executor.greedy_choice(obs)
        if choice is None:  # the goal holds: start the walk TOP again from here
            obs = env.rebase()
            choice = executor.greedy_choice(obs)
            if choice is None:
                continue
        top, action = choice
        if on_step is not None:
            on_step(step, top, obs)
        obs = env.step(action)
    end = obs.pose
    return float((end.x - start.x) * math.cos(start.yaw) + (end.y - start.y) * math.sin(start.yaw))
