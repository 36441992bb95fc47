"""Learnt TOP costs: what each behaviour's execution statistics say it costs a plan.

The planner's A* regression minimises the summed ``cost`` of a branch's TOPs; a ``.tops`` file
declares those costs (1 unless told), and this module replaces them with what the TOPs were
seen to do (:mod:`rltops.learning.top_stats`), by the ``learnt_cost`` setting
(:data:`LEARNT_COSTS`, docs/models.md):

* ``declared`` — the file's costs, unchanged (the default: no statistics read);
* ``duration`` — the mean length in primitive steps of the TOP's successful executions, so the
  tree prefers the branch that reaches the goal in fewest steps;
* ``failure`` — ``−log p̂``, ``p̂`` the TOP's success rate smoothed by Laplace's rule,
  ``(successes + 1) / (successes + failures + 2)`` (interrupted executions tell neither):
  summed along a branch this is ``−log`` of the chance that every TOP on it succeeds, so the
  tree prefers the branch most likely to work.  The prior keeps every cost finite and above
  0: a TOP never seen costs ``log 2`` (p̂ = ½), one that never failed in ``n`` executions
  ``log((n + 2) / (n + 1))``.

A TOP without the evidence a cost needs — no statistics at all, or (``duration``) no
successful execution — gets the *fallback*: for ``duration``, its declared cost times the mean
steps per unit of declared cost over the TOPs that have durations (the pooled mean of those
executions: an unseen TOP is taken to be as long as the average one seen, in the same units
as the others), or its declared cost when no TOP has one; for ``failure``, the prior itself
(``log 2``).  Every value is finite and ≥ 0, as A* needs.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Literal, TypeGuard

from rltops.errors import UsageError
from rltops.learning.top_stats import TopStatistics
from rltops.model import Top

__all__ = [
    "DECLARED",
    "LEARNT_COSTS",
    "PRIOR_FAILURES",
    "PRIOR_SUCCESSES",
    "LearntCostName",
    "checked_learnt_cost",
    "duration_cost",
    "failure_cost",
    "learnt_costs",
    "smoothed_success_rate",
]

LearntCostName = Literal["declared", "duration", "failure"]
"""What a TOP's cost is read from: the file, its mean duration, or its failures."""
LEARNT_COSTS: tuple[LearntCostName, ...] = ("declared", "duration", "failure")
"""The ``learnt_cost`` setting's values, the default first."""
DECLARED: LearntCostName = "declared"
PRIOR_SUCCESSES = 1
PRIOR_FAILURES = 1
"""Laplace's rule of succession: one success and one failure imagined before any evidence."""


def _known(value: str) -> TypeGuard[LearntCostName]:
    return value in LEARNT_COSTS


def checked_learnt_cost(value: str) -> LearntCostName:
    """``value`` as a :data:`LearntCostName`, or a one-line :class:`~rltops.errors.UsageError`."""
    if not _known(value):
        raise UsageError(f"learnt_cost must be one of {', '.join(LEARNT_COSTS)}, got {value!r}")
    return value


def smoothed_success_rate(stats: TopStatistics | None) -> float:
    """``(successes + 1) / (successes + failures + 2)``: never 0 or 1, ½ without evidence."""
    successes = 0 if stats is None else stats.successes
    failures = 0 if stats is None else stats.failures
    return (successes + PRIOR_SUCCESSES) / (successes + failures + PRIOR_SUCCESSES + PRIOR_FAILURES)


def failure_cost(stats: TopStatistics | None) -> float:
    """``−log`` of the smoothed success rate: finite and > 0, ``log 2`` for a TOP not seen."""
    return -math.log(smoothed_success_rate(stats))


def duration_cost(stats: TopStatistics | None) -> float | None:
    """The mean length in primitive steps of the successful executions; None without one."""
    return None if stats is None else stats.mean_duration


def learnt_costs(
    tops: Iterable[Top], stats: Mapping[str, TopStatistics], kind: str
) -> dict[str, float]:
    """Each ground TOP's cost by ``kind`` (:data:`LEARNT_COSTS`) from ``stats`` (by TOP name),
    with the documented fallback for the TOPs without evidence; ``declared`` gives the declared
    costs.  What :func:`rltops.planning.build_tree` takes as ``costs=``."""
    which = checked_learnt_cost(kind)
    ground = list(tops)
    if which == "declared":
        return {t.name: float(t.cost) for t in ground}
    if which == "failure":
        return {t.name: failure_cost(stats.get(t.name)) for t in ground}
    seen: dict[str, float] = {}
    steps = 0.0
    units = 0.0
    for t in ground:
        mean = duration_cost(stats.get(t.name))
        if mean is not None:
            seen[t.name] = mean
            successes = stats[t.name].successes
            steps += mean * successes
            units += t.cost * successes
    per_unit = steps / units if units > 0 else 1.0
    return {t.name: seen.get(t.name, t.cost * per_unit) for t in ground}
