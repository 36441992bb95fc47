"""What every search strategy provides: a frontier and the rule that ends a lazy search.

A strategy is a class with one instance per tree (a lazy tree keeps growing, so its search
goes on across calls): :meth:`Strategy.push` and :meth:`Strategy.pop` order the generated
nodes, :meth:`Strategy.settled` says when the best node found for a state cannot be beaten,
and a few class attributes say how the tree it grows is read.  :class:`BestFirst` is the
shared part of the heap-ordered strategies (LM-cut evaluated when a node is popped).
"""

from __future__ import annotations

import heapq
from abc import ABC, abstractmethod
from collections.abc import Iterable
from typing import ClassVar, Protocol

from rltops.planning.choices import Heuristic, Mode
from rltops.planning.estimates import Estimates

__all__ = ["BestFirst", "Nodes", "Strategy"]


class Nodes(Protocol):
    """What a strategy reads of the search's nodes (:class:`~rltops.planning.space.SearchSpace`)."""

    code: list[frozenset[int]]
    depth: list[int]
    g: list[float]
    estimates: Estimates

    def first_holding(self, state: frozenset[int], nodes: Iterable[int]) -> int | None:
        """The first of ``nodes`` whose condition holds in the coded state."""

    def cheapest_holding(self, state: frozenset[int], nodes: Iterable[int]) -> int | None:
        """The node of least cost-to-go (then lowest id) among ``nodes`` holding in ``state``."""


class Strategy(ABC):
    """One order of the regression frontier, and when the best covering node is final."""

    name: ClassVar[str]
    """The name users choose it by (``search=`` and ``--search``); the registry's key."""
    default_heuristic: ClassVar[Heuristic]
    """The heuristic it uses unless told (``DEFAULT_HEURISTIC`` is built from these)."""
    by_cost: ClassVar[bool] = False
    """Whether the active node is the one of least cost-to-go (else the shallowest)."""
    cost_bounded: ClassVar[bool] = False
    """Whether subsumption prunes only by conditions reached at no more cost."""
    needs_initial: ClassVar[bool] = False
    """Whether it cannot run without an initial state (it orders by the heuristic alone)."""

    def __init__(self, space: Nodes) -> None:
        self._space = space

    @classmethod
    def check(cls, mode: Mode, heuristic: Heuristic) -> None:
        """Raise :class:`~rltops.errors.UsageError` when it cannot grow this kind of tree."""
        return None  # every mode and heuristic, unless a strategy says otherwise

    @abstractmethod
    def push(self, node: int) -> None:
        """Add a generated node to the frontier."""

    @abstractmethod
    def pop(self) -> int:
        """Remove and return the node to expand next (the frontier is not empty)."""

    @abstractmethod
    def __bool__(self) -> bool:
        """Whether some generated node still waits to be expanded."""

    @abstractmethod
    def clear(self) -> None:
        """Forget every waiting node (a limit or an impossible goal ends the search)."""

    @abstractmethod
    def settled(self, best: int) -> bool:
        """Whether no node left to expand can lead to a better covering node than ``best``."""

    def pick(self, state: frozenset[int], nodes: Iterable[int], best: int | None) -> int | None:
        """The best covering node after ``nodes`` were generated: the first found is kept."""
        if best is None:
            return self._space.first_holding(state, nodes)
        return best


class BestFirst(Strategy):
    """A heap of ``(f, tie, id)``; with LM-cut, a node's exact value is computed when popped."""

    def __init__(self, space: Nodes) -> None:
        super().__init__(space)
        self._heap: list[tuple[float, float, int]] = []
        self._exact: set[int] = set()  # nodes whose heap entry holds their LM-cut value

    @abstractmethod
    def relabel(self, node: int, value: float, tie: float) -> tuple[float, float]:
        """The ``(f, tie)`` of a popped node whose LM-cut ``value`` is now known."""

    def pop(self) -> int:
        """The node of least ``(f, tie, id)``; with LM-cut, one whose f its LM-cut confirmed."""
        estimates = self._space.estimates
        if estimates.lm is None:
            return heapq.heappop(self._heap)[2]
        # LM-cut is evaluated only for the nodes that reach the top of the queue (with their
        # cheaper estimate until then, a lower bound); a node whose f grows goes back in
        heap, exact, code = self._heap, self._exact, self._space.code
        while True:
            f, tie, node = heapq.heappop(heap)
            if node in exact or not heap:
                return node
            if estimates.lmcut_idle():
                return node  # it hardly ever beats the cheaper estimate here: not worth its time
            new_f, new_tie = self.relabel(node, estimates.lmcut(code[node]), tie)
            exact.add(node)
            if new_f <= f:
                return node
            estimates.lm_raised += 1
            heapq.heappush(heap, (new_f, new_tie, node))

    def __bool__(self) -> bool:
        """Whether the heap holds a node."""
        return bool(self._heap)

    def clear(self) -> None:
        """Empty the heap."""
        self._heap.clear()
