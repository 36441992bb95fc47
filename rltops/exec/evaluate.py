"""Greedy (ε = 0) evaluation on any environment, without learning.

:meth:`PlanExecutor.greedy_episode` runs one greedy episode on any
:class:`~rltops.envs.Env`; this module adds the hexapod ``legs`` mode's walking
distance.  Nothing here updates or adds a Q-module.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from rltops.exec.continuous import ContinuousExecutor
from rltops.exec.executor import GreedyPath, PlanExecutor

__all__ = ["greedy_episode", "walk_distance"]


def greedy_episode(
    executor: PlanExecutor | ContinuousExecutor,
    observation: Any,
    *,
    max_steps: int = 500,
    on_step: Callable[[int, str, Any], None] | None = None,
) -> GreedyPath:
    """One greedy episode from ``observation`` on either executor; ``on_step(step, top name,
    observation)`` before each action.  A continuous world's path records no state indices
    (``states`` counts the steps: ``-1`` each)."""
    if isinstance(executor, ContinuousExecutor):
        names = [t.name for t in executor.tops]
        tops: list[str] = []

        def hook(step: int, k: int, obs: Any) -> None:
            name = names[k] if k >= 0 else "-"
            tops.append(name)
            if on_step is not None:
                on_step(step, name, obs)

        ep = executor.greedy_episode(observation, cap=max_steps, on_step=hook)
        return GreedyPath((-1,) * (ep.steps + 1), tuple(tops), ep.reached)
    return executor.greedy_episode(observation, max_steps=max_steps, on_step=on_step)


def walk_distance(
    executor: PlanExecutor,
    *,
    seconds: float = 10.0,
    on_step: Callable[[int, str, Any], None] | None = None,
) -> float:
    """``legs`` mode: metres gained along the start heading in ``seconds`` of greedy walking.

    Each time the goal (``advanced``) holds the environment is rebased, as if the
    ``walk`` TOP were started again, and walking goes on.
    """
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
