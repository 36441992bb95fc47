"""The figures of a study, each computed here once under one name.

``rltops learn``'s ``summary.json``, an experiment's ``summary.json`` and
``table.md`` and a sweep's ``results.csv`` all read these functions, so a
figure means the same wherever it is printed; docs/experiments.md, "Figures",
is the one table of their names.  A run's greedy evaluation
(:func:`greedy_summary`) follows the learnt policy with ε = 0 from every state
outside the goal and compares each path with its BFS distance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rltops.exec.contract import Executor, GreedySuccess

__all__ = [
    "HELD_OUT",
    "PASS_RATIO",
    "GreedySummary",
    "curve_figures",
    "greedy_figures",
    "greedy_summary",
    "held_out_figures",
    "run_figures",
    "standard_error",
]

HELD_OUT = 20
"""Greedy episodes from held-out starts a continuous world's run is evaluated on (the same
starts for every run of a seed: ``ContinuousExecutor.greedy_success``)."""

PASS_RATIO = 1.2
"""``greedy_pass``'s bar on the greedy over BFS path length (issue 4's)."""

FIRST = 20
"""The trials ``first_20`` sums and ``last_20_mean_length`` averages."""


@dataclass(frozen=True)
class GreedySummary:
    """Greedy (ε = 0) paths from every state outside the goal, against BFS distances."""

    states: int
    reached: int
    within_3x: int
    mean_length: float
    """Mean greedy path length over the states from which the goal was reached."""
    mean_optimal: float
    """Mean BFS distance over those same states."""
    mean_optimal_all: float
    """Mean BFS distance over every state outside the goal."""

    @property
    def ratio(self) -> float:
        """Greedy over optimal length, over the states that reached the goal: ``greedy_ratio``."""
        return self.mean_length / self.mean_optimal if self.mean_optimal else math.nan

    @property
    def all_reached(self) -> bool:
        """Whether the greedy policy reached the goal from every state."""
        return self.reached == self.states

    @property
    def passed(self) -> bool:
        """No state beyond 3 × its BFS distance and the ratio at most :data:`PASS_RATIO`."""
        return self.states == self.within_3x and self.ratio <= PASS_RATIO


def greedy_summary(executor: Executor) -> GreedySummary | None:
    """Greedy paths from every non-goal state, when the world knows its BFS distances
    (``None`` otherwise: a continuous world is evaluated from held-out starts instead)."""
    found = executor.goal_distances() if executor.capabilities.every_state else None
    if found is None:
        return None
    dist = np.asarray(found, dtype=np.int64)
    starts = np.flatnonzero(dist > 0)
    if not starts.size:
        return None
    everyone = dist[starts]
    lengths = np.asarray(executor.greedy_lengths(starts.tolist()), dtype=np.int64)
    reached = lengths >= 0
    length, optimal = lengths[reached], everyone[reached]
    within = int(np.count_nonzero(length <= 3 * optimal))
    mean_len = float(np.mean(length)) if length.size else math.nan
    mean_opt = float(np.mean(optimal)) if optimal.size else math.nan
    return GreedySummary(
        len(everyone), int(length.size), within, mean_len, mean_opt, float(np.mean(everyone))
    )


def standard_error(values: np.ndarray) -> float:
    """The standard error of the mean (0 for one value)."""
    n = len(values)
    return float(values.std(ddof=1) / math.sqrt(n)) if n > 1 else 0.0


def run_figures(
    steps: Sequence[int], capped: int, greedy: GreedySummary | None
) -> dict[str, int | float | None]:
    """One run's figures (a sweep's ``results.csv`` row): its recorded trials and its greedy
    evaluation at the end (``None`` where the world has none)."""
    a = np.asarray(steps, dtype=np.int64)
    return {
        "steps": int(a.sum()),
        "first_20": int(a[:FIRST].sum()),
        "last_20_mean_length": float(a[-FIRST:].mean()) if a.size else None,
        "capped": int(capped),
        "greedy_reached": None if greedy is None else greedy.reached,
        "greedy_fail": None if greedy is None else greedy.states - greedy.within_3x,
        "greedy_ratio": None if greedy is None else greedy.ratio,
        "greedy_pass": None if greedy is None else int(greedy.passed),
    }


def curve_figures(steps: np.ndarray) -> dict[str, Any]:
    """Figures of ``runs × trials`` recorded steps: the mean over runs of each run's total
    (``steps_mean``), of its first 20 trials (``first_20_mean``, with its standard error), and
    the mean length of the last 20 trials."""
    if steps.size == 0:
        return {}
    first = steps[:, : min(FIRST, steps.shape[1])].sum(axis=1)
    return {
        "steps_mean": float(steps.sum(axis=1).mean()),
        "first_20_mean": float(first.mean()),
        "first_20_se": standard_error(first),
        "last_20_mean_length": float(steps[:, -FIRST:].mean()),
    }


def greedy_figures(greedy: Sequence[GreedySummary]) -> dict[str, Any]:
    """The runs' greedy evaluations, as means over runs (empty without any)."""
    if not greedy:
        return {}
    return {
        "greedy_states": greedy[0].states,
        "greedy_reached_mean": float(np.mean([g.reached for g in greedy])),
        "greedy_within_3x_mean": float(np.mean([g.within_3x for g in greedy])),
        "greedy_reached_all_runs": sum(g.all_reached for g in greedy),
        "greedy_mean_length": float(np.mean([g.mean_length for g in greedy])),
        "greedy_mean_bfs_distance": float(np.mean([g.mean_optimal for g in greedy])),
        "greedy_ratio": float(np.mean([g.ratio for g in greedy])),
        "greedy_pass_runs": sum(g.passed for g in greedy),
    }


def held_out_figures(held: Sequence[GreedySuccess]) -> dict[str, Any]:
    """Continuous worlds: the runs' greedy episodes from held-out starts (empty without any)."""
    if not held:
        return {}
    lengths = [h.mean_length for h in held if h.reached]
    return {
        "held_out_episodes": held[0].episodes,
        "held_out_reached_mean": float(np.mean([h.reached for h in held])),
        "held_out_mean_length": float(np.mean(lengths)) if lengths else None,
    }
