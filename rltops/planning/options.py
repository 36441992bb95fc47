"""A tree's build options, checked once: defaults filled in, impossible combinations refused.

Every refusal is a one-line :class:`~rltops.errors.UsageError` (the command line prints it
as it is); the checks a strategy makes of its own (A*'s admissible heuristic, greedy
search's lazy trees) are its :meth:`~rltops.planning.search.Strategy.check`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

from rltops.errors import UsageError
from rltops.planning.choices import HEURISTICS, Heuristic, Mode, Search
from rltops.planning.search import Strategy, canonical, default_heuristic, strategy_named

__all__ = ["Options", "checked_options"]


@dataclass(frozen=True, slots=True)
class Options:
    """The options of one tree, after defaults and checks."""

    mode: Mode
    search: Search
    heuristic: Heuristic
    strategy: type[Strategy]
    max_nodes: int | None
    max_depth: int | None
    timeout: float | None
    mutexes: bool


def checked_options(
    *,
    mode: Mode,
    search: Search | None,
    heuristic: Heuristic | None,
    max_nodes: int | None,
    max_depth: int | None,
    timeout: float | None,
    mutexes: bool,
    has_initial: bool,
    priced: bool = False,
) -> Options:
    """The options with their defaults (A* for a lazy tree given a start, or for any tree
    whose TOP costs were overridden, else breadth-first; the search's own heuristic, ``blind``
    without a start); refuses what cannot be built."""
    if search is None:
        search = "astar" if priced or (mode == "lazy" and has_initial) else "bfs"
    elif priced and canonical(search) == "bfs":
        raise UsageError(
            "breadth-first search ignores the TOPs' costs: learnt costs need search='astar' "
            "(or gbfs)"
        )
    if heuristic is None and (default := default_heuristic(search)) is not None:
        heuristic = default if has_initial else "blind"
    if mode not in ("universal", "lazy"):
        raise UsageError(f"unknown planning mode {mode!r} (modes: universal, lazy)")
    if max_nodes is not None and max_nodes < 1:
        raise UsageError(f"max_nodes must be at least 1, not {max_nodes}")
    if max_depth is not None and max_depth < 0:
        raise UsageError(f"max_depth must be at least 0, not {max_depth}")
    strategy = strategy_named(search)
    assert heuristic is not None
    if heuristic not in HEURISTICS:
        raise UsageError(f"unknown heuristic {heuristic!r} (heuristics: {', '.join(HEURISTICS)})")
    if timeout is not None and not timeout > 0:
        raise UsageError(f"timeout must be a positive number of seconds, not {timeout}")
    strategy.check(mode, heuristic)
    if (strategy.needs_initial or mutexes or heuristic != "blind") and not has_initial:
        raise UsageError(
            "heuristics and mutex pruning are computed from an initial state: pass initial="
        )
    return Options(
        mode=mode,
        search=cast(Search, canonical(search)),  # a registry name
        heuristic=heuristic,
        strategy=strategy,
        max_nodes=max_nodes,
        max_depth=max_depth,
        timeout=timeout,
        mutexes=mutexes,
    )
