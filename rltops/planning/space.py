"""The regression search's nodes: every condition generated, visible in the tree or not.

One :class:`SearchSpace` per tree.  It generates a node's children by regression
(:meth:`SearchSpace.expand`) and drops the ones a node already generated subsumes, the
impossible ones (mutexes, infinite heuristic) and those past a limit; the frontier order is
its :class:`~rltops.planning.search.Strategy`'s.  Nodes are ints in generation order, their
data kept in parallel lists (``code``, ``depth``, ``g``, ``parent``, ``top``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable

from rltops.model import Top
from rltops.planning.encoding import Engine
from rltops.planning.estimates import Estimates
from rltops.planning.search import Strategy
from rltops.planning.settrie import SetTrie

__all__ = ["NO_PARENT", "ROOT", "SearchSpace"]

ROOT = 0
"""The root's id: the goal, the first node generated."""
NO_PARENT = -1
"""The root's entry in :attr:`SearchSpace.parent`."""


class SearchSpace:
    """Every node the search generated, the frontier, and how children are generated."""

    def __init__(
        self,
        engine: Engine,
        estimates: Estimates,
        strategy: type[Strategy],
        max_nodes: int | None,
        max_depth: int | None,
    ) -> None:
        self.engine = engine
        self.estimates = estimates
        self.max_nodes = max_nodes
        self.max_depth = max_depth
        # one entry per generated node, indexed by id
        self.code: list[frozenset[int]] = []
        self.depth: list[int] = []
        self.g: list[float] = []
        """Cost-to-go: the costs of the TOPs from the node to the root."""
        self.parent: list[int] = []
        self.top: list[Top | None] = []
        self._subsumption = SetTrie()
        self.expansions = 0
        self.pruned = 0
        """Regressed conditions dropped because no state reachable from the start holds them."""
        self.limit_hit = False
        self.limits: dict[str, None] = {}
        """The limits that refused a node (``"max_nodes=N"``), in order."""
        self.timed_out = False
        self.frontier = strategy(self)

    def __len__(self) -> int:
        return len(self.code)

    def new(
        self, code: frozenset[int], depth: int, parent: int, top: Top | None, g: float = 0
    ) -> int:
        """Record a generated node and put it on the frontier; its id."""
        node = len(self.code)
        self.code.append(code)
        self.depth.append(depth)
        self.g.append(g)
        self.parent.append(parent)
        self.top.append(top)
        self._subsumption.add(code, g)
        self.frontier.push(node)
        return node

    def expand(self, node: int) -> list[int]:
        """Generate the children of ``node``; sets ``limit_hit`` when a limit refuses one."""
        self.expansions += 1
        code = self.code[node]
        depth = self.depth[node]
        g = self.g[node]
        bounded = self.frontier.cost_bounded  # prune only by conditions reached at no more cost
        engine = self.engine
        estimates = self.estimates
        new: list[int] = []
        prune = estimates.mutex is not None
        guided = estimates.guided
        dead, clashes = estimates.top_dead, estimates.top_mutex
        for top in engine.candidates(code):
            if prune and dead[top.index]:
                continue  # its pre-image never holds in a reachable state
            child = engine.regress(code, top)
            if child is None:
                continue
            # the rest of the condition came from a node that was not pruned, so only
            # pairs of a pre-image atom and another atom can be new mutexes
            if (
                prune
                and (
                    not clashes[top.index].isdisjoint(child)
                    or (node == ROOT and estimates.impossible(child))
                )
            ) or (guided and math.isinf(estimates.h(child))):
                self.pruned += 1
                continue
            child_g = g + top.cost
            if self._subsumption.has_subset_of(child, child_g if bounded else math.inf):
                continue
            if self.max_depth is not None and depth >= self.max_depth:
                self.limit_hit = True
                self.limits[f"max_depth={self.max_depth}"] = None
                break
            if self.max_nodes is not None and len(self.code) >= self.max_nodes:
                self.limit_hit = True
                self.limits[f"max_nodes={self.max_nodes}"] = None
                self.frontier.clear()
                break
            new.append(self.new(child, depth + 1, node, top.top, child_g))
        return new

    def out_of_time(self, deadline: float | None) -> bool:
        """Whether ``deadline`` (a ``perf_counter`` time) has passed; remembered."""
        if deadline is not None and time.perf_counter() > deadline:
            self.timed_out = True
            return True
        return False

    def first_holding(self, state: frozenset[int], nodes: Iterable[int]) -> int | None:
        """The first of ``nodes`` whose condition holds in the coded state."""
        code = self.code
        holds = Engine.holds
        for n in nodes:
            if holds(code[n], state):
                return n
        return None

    def cheapest_holding(self, state: frozenset[int], nodes: Iterable[int]) -> int | None:
        """The node of least cost-to-go (then lowest id) among ``nodes`` holding in ``state``."""
        code, g = self.code, self.g
        holds = Engine.holds
        best: int | None = None
        for n in nodes:
            if (best is None or g[n] < g[best]) and holds(code[n], state):
                best = n
        return best
