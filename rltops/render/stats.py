"""How a TR-tree's pictures show execution statistics: one wording and one colour scale.

``rltops plan --stats RUN_DIR`` annotates each node's TOP with what its executions did
(:class:`~rltops.learning.top_stats.TopStatistics`): the text tree and the Graphviz picture
read their labels and colours from here, so both say the same (docs/models.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rltops.learning.top_stats import TopStatistics

__all__ = ["UNSEEN_COLOR", "penwidth", "stats_text", "success_color"]

UNSEEN_COLOR = "#7f8c8d"
"""A TOP without a decided execution: grey (no evidence either way)."""

_FAILED = (0xC0, 0x39, 0x2B)  # success rate 0: red
_SUCCEEDED = (0x1E, 0x84, 0x49)  # success rate 1: green

Statistics = Mapping[str, "TopStatistics"]
"""Execution statistics by ground TOP name (a :class:`~rltops.learning.top_stats.StatisticsTable`)."""


def stats_text(stats: TopStatistics | None) -> str:
    """``95% of 40, 7.3 steps``: the success rate over decided executions and the mean
    duration of the successful ones; ``not seen`` without an execution."""
    if stats is None or stats.attempts == 0:
        return "not seen"
    rate = stats.success_rate
    parts = [
        f"{rate:.0%} of {stats.decided}" if rate is not None else f"0 of {stats.attempts} decided"
    ]
    mean = stats.mean_duration
    parts.append(f"{mean:.1f} steps" if mean is not None else "no success")
    return ", ".join(parts)


def success_color(rate: float | None) -> str:
    """A hex colour from red (rate 0) to green (rate 1); grey for None."""
    if rate is None:
        return UNSEEN_COLOR
    mixed = (round(a + (b - a) * rate) for a, b in zip(_FAILED, _SUCCEEDED, strict=True))
    return "#" + "".join(f"{c:02x}" for c in mixed)


def penwidth(rate: float | None) -> float:
    """An edge's line width: 1 (never succeeded, or unseen) to 4 (always succeeded)."""
    return 1.0 if rate is None else 1.0 + 3.0 * rate
