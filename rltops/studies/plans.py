"""``rltops.plan``: a TR-tree priced by what the behaviours were seen to do.

The planner (:func:`rltops.planning.build_tree`) takes cost overrides; the statistics
(:mod:`rltops.learning.top_stats`) and the costs read off them (:mod:`rltops.learning.costs`)
sit beside it in the layer below, so the one call that joins them is here (docs/models.md).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from typing import Any

from rltops.errors import UsageError
from rltops.learning.costs import DECLARED, checked_learnt_cost, learnt_costs
from rltops.learning.top_stats import TopStatistics, load_statistics
from rltops.model import Domain, Goal, Literal
from rltops.planning import TRTree, build_tree

__all__ = ["plan", "statistics_of"]

StatisticsSource = str | os.PathLike[str] | Mapping[str, TopStatistics]
"""A ``top_stats.json`` file, a run, results or library folder, or a table in memory."""


def statistics_of(stats: StatisticsSource) -> Mapping[str, TopStatistics]:
    """The table ``stats`` stands for (a path is read by
    :func:`~rltops.learning.top_stats.load_statistics`)."""
    if isinstance(stats, str | os.PathLike):
        return load_statistics(stats)
    return stats


def plan(
    domain: Domain,
    goal: str | Goal | Iterable[Literal],
    *,
    stats: StatisticsSource | None = None,
    learnt_cost: str = DECLARED,
    **options: Any,
) -> TRTree:
    """The TR-tree of ``goal``, its TOPs priced by ``learnt_cost`` (``declared``, the file's
    costs and :func:`~rltops.planning.build_tree` as it is; ``duration`` or ``failure`` from
    ``stats``); ``options`` are ``build_tree``'s (A* unless a search is given)."""
    kind = checked_learnt_cost(learnt_cost)
    if kind == DECLARED:
        return build_tree(domain, goal, **options)
    if stats is None:
        raise UsageError(
            f"learnt_cost={kind} prices the TOPs from execution statistics: give stats= "
            "(a run folder, or a top_stats.json)"
        )
    table = statistics_of(stats)
    costs = learnt_costs(domain.tops, table, kind)
    return build_tree(domain, goal, costs=costs, **options)
