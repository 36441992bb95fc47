"""Teleo-reactive trees built by goal regression: the tree model and its queries.

A TR-tree's root is the goal condition; an edge ``child -> parent`` is labelled
with the TOP whose execution while the child's condition holds achieves the
parent's condition (Nilsson 1994; Ryan & Pendrith 1998, section 2).

Graph schema (``tree.graph`` / ``tree.to_networkx()``, built on demand)
----------------------------------------------------------------------
* nodes are ``int`` ids, ``0`` is the root; ids are given in generation order
  (breadth-first unless a best-first search grew the tree), so they are stable
  across processes and, breadth-first, a lower id never has a greater depth;
* node attributes: ``condition`` (``frozenset[Literal]``), ``depth`` (``int``,
  number of TOPs to the root), ``cost`` (the cost-to-go: an ``int``, a ``float`` with
  learnt costs) and ``id``
  (the node's own id, for exports that lose keys);
* edge ``(child, parent)`` attribute ``top``: the ground :class:`~rltops.model.Top`.

A new node is pruned when its condition is a superset of (is implied by) a node
already generated: that node is at a depth no greater than the new one, so
any state the new node would cover is covered at least as shallowly.  Loops
back to an ancestor are the special case of an equal condition.

Two modes: ``universal`` grows until no node can be added (or a limit stops
it); ``lazy`` (the paper's planner) starts with the root and :meth:`TRTree.grow`
adds, each time the executor meets a state the tree does not cover, only the
branch from the root to the best node covering that state.  The lazy tree
continues one search, so breadth-first its nodes and ids are exactly those the
universal tree would have.

The jobs are split by module: :mod:`~rltops.planning.options` checks the
options, :mod:`~rltops.planning.encoding` and :mod:`~rltops.planning.settrie`
are the coded conditions and the subsumption index,
:mod:`~rltops.planning.estimates` the heuristics and mutexes,
:mod:`~rltops.planning.space` generates nodes, :mod:`~rltops.planning.search`
orders the frontier (one module per strategy) and
:mod:`~rltops.planning.results` words the outcomes.  Pictures live in
:mod:`rltops.render` (the planner sits below the renderers and never imports
them): ``rltops.render.Picture(tree)`` shows a tree as SVG in Jupyter.
"""

from __future__ import annotations

import bisect
import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

from rltops.errors import UsageError
from rltops.model import Atom, Domain, Goal, Literal, Top, format_condition
from rltops.planning.choices import HEURISTICS as HEURISTICS
from rltops.planning.choices import Heuristic, Mode, Search
from rltops.planning.encoding import Engine
from rltops.planning.estimates import H2_MAX_OPERATORS as H2_MAX_OPERATORS
from rltops.planning.estimates import Estimates
from rltops.planning.options import checked_options
from rltops.planning.regression import (
    Condition,
    State,
    holds,
    inconsistency,
    normalize_goal,
    progress,
)
from rltops.planning.results import (
    BuildResult,
    LimitReachedError,
    Outcomes,
    PlanError,
    Status,
    TreeStats,
    UnreachableGoalError,
)
from rltops.planning.search import DEFAULT_HEURISTIC
from rltops.planning.search import SEARCHES as SEARCHES
from rltops.planning.space import NO_PARENT, ROOT, SearchSpace
from rltops.strips.gcpause import paused_gc

if TYPE_CHECKING:
    import networkx as nx

__all__ = [
    "DEFAULT_HEURISTIC",
    "Activation",
    "ActiveKind",
    "BuildResult",
    "Heuristic",
    "LimitReachedError",
    "Mode",
    "PlanError",
    "Search",
    "Status",
    "TRTree",
    "TreeStats",
    "UnreachableGoalError",
    "build_tree",
    "prescribed_plan",
]


class ActiveKind(Enum):
    """What :meth:`TRTree.active` found."""

    GOAL_ACHIEVED = "goal_achieved"
    EXECUTE = "execute"
    NOT_COVERED = "not_covered"


@dataclass(frozen=True, slots=True)
class Activation:
    """The active node of a state, and the TOP to execute there.

    ``candidates`` are the nodes tied with ``node`` (same depth, condition
    holds) in insertion order, ``node`` first; it holds only ``node`` unless
    ``ties=True`` was asked.
    """

    kind: ActiveKind
    node: int | None = None
    top: Top | None = None
    depth: int | None = None
    candidates: tuple[int, ...] = ()
    candidate_tops: tuple[Top, ...] = ()
    cost: float | None = None
    """The node's cost-to-go: the summed costs of the TOPs from it to the root (an int
    with the declared costs, a float with learnt ones)."""

    @property
    def covered(self) -> bool:
        """Whether some node of the tree holds in the state (else no TOP applies)."""
        return self.kind is not ActiveKind.NOT_COVERED

    @property
    def goal_achieved(self) -> bool:
        """Whether the state satisfies the goal itself (nothing to execute)."""
        return self.kind is ActiveKind.GOAL_ACHIEVED


class TRTree:
    """A teleo-reactive tree over one domain and goal; build it with :func:`build_tree`.

    The search state lives in the tree's :class:`~rltops.planning.space.SearchSpace` so a
    lazy tree can keep growing.  Every generated node keeps its id; only the nodes on a
    branch that covered a requested state (all of them, universal) are *visible*.
    """

    def __init__(
        self,
        domain: Domain,
        goal: Iterable[Literal],
        *,
        mode: Mode = "universal",
        goal_name: str | None = None,
        max_nodes: int | None = None,
        max_depth: int | None = None,
        search: Search | None = None,
        heuristic: Heuristic | None = None,
        timeout: float | None = None,
        mutexes: bool = False,
        initial: Iterable[Atom] | None = None,
        costs: Mapping[str, float] | None = None,
    ) -> None:
        costs = checked_costs(costs)
        options = checked_options(
            mode=mode,
            search=search,
            heuristic=heuristic,
            max_nodes=max_nodes,
            max_depth=max_depth,
            timeout=timeout,
            mutexes=mutexes,
            has_initial=initial is not None,
            priced=costs is not None,
        )
        self.domain = domain
        self.costs: Mapping[str, float] | None = costs
        """The cost per ground TOP name that overrode the declared ones (learnt costs), or None."""
        self.mode: Mode = options.mode
        self.max_nodes = max_nodes
        self.max_depth = max_depth
        self.search: Search = options.search
        self.heuristic: Heuristic = options.heuristic
        self.timeout = timeout
        self.mutexes = mutexes
        self.goal: Condition = normalize_goal(goal, domain)
        self.goal_name = goal_name or format_condition(self.goal)
        start = time.perf_counter()
        with paused_gc():
            engine = Engine(domain, costs)
        self._engine = engine
        self._by_cost = options.strategy.by_cost
        # the visible tree (the search's other nodes only prune)
        self._cond: dict[int, Condition] = {ROOT: self.goal}  # decoded on first use
        self._children: dict[int, list[int]] = {}
        self._shown: set[int] = set()
        self._visible: list[int] = []  # sorted ids
        self._max_visible_depth = 0
        self._graph: tuple[int, nx.DiGraph] | None = None  # (visible nodes, graph): see graph
        self._inconsistent = inconsistency(self.goal, domain)
        root_code = engine.encode(sorted(self.goal))
        self._estimates = Estimates(
            engine,
            domain,
            options.heuristic,
            None if initial is None else frozenset(initial),
            mutexes,
        )
        self.notes: list[str] = self._estimates.notes
        """What the planner left out to stay within bounds (h² on a very large task), to be told."""
        self._space = SearchSpace(engine, self._estimates, options.strategy, max_nodes, max_depth)
        self._seconds = time.perf_counter() - start  # indexing the TOPs is part of the build
        self._space.new(root_code, 0, NO_PARENT, None)
        self._show(ROOT)
        if self._inconsistent is not None:
            self._space.frontier.clear()
        self._outcomes = Outcomes(domain, self.goal, self.goal_name, self._inconsistent, self.stats)
        self.result = self._outcomes.nothing_planned()

    @property
    def analysis_seconds(self) -> float:
        """Time spent computing atom costs and mutexes (part of ``stats().seconds``)."""
        return self._estimates.seconds

    # -- growing ---------------------------------------------------------------------------

    def _show(self, node: int) -> int:
        """Make ``node`` and its ancestors visible; returns how many nodes were added."""
        shown, parents = self._shown, self._space.parent
        branch: list[int] = []
        n = node
        while n >= 0 and n not in shown:
            branch.append(n)
            n = parents[n]
        depth, children = self._space.depth, self._children
        for n in reversed(branch):
            shown.add(n)
            if depth[n] > self._max_visible_depth:
                self._max_visible_depth = depth[n]
            parent = parents[n]
            if parent >= 0:
                kids = children.get(parent)
                if kids is None:
                    children[parent] = [n]
                else:
                    _insert_sorted(kids, n)
            _insert_sorted(self._visible, n)
        return len(branch)

    def _grow_all(self, deadline: float | None) -> None:
        space = self._space
        frontier = space.frontier
        while frontier:
            if space.out_of_time(deadline):
                return
            for child in space.expand(frontier.pop()):
                self._show(child)

    def grow(self, atoms: Iterable[Atom]) -> BuildResult:
        """Make the tree cover ``atoms`` (a state), adding only the branch it needs.

        In lazy mode this continues the search until the best node covering the
        state is known (breadth-first: the shallowest), then shows that node and
        its path to the root.  In universal mode the tree is already grown; the
        result only says whether the state is covered.  Sets :attr:`result`.
        """
        state = frozenset(atoms)
        start = time.perf_counter()
        deadline = None if self.timeout is None else start + self.timeout
        try:
            with paused_gc():
                self.result = self._grow(state, deadline)
        finally:
            self._seconds += time.perf_counter() - start
        self.result = self._outcomes.refreshed(self.result)  # the timing, brought up to date
        return self.result

    def _grow(self, atoms: State, deadline: float | None) -> BuildResult:
        outcomes = self._outcomes
        if holds(self.goal, atoms):
            return outcomes.goal_holds()
        if self._inconsistent is not None:
            return outcomes.unreachable_goal()
        space = self._space
        state = self._engine.state(atoms)
        if space.first_holding(state, self._visible) is not None:
            return outcomes.state_covered()
        frontier = space.frontier
        best = frontier.pick(state, range(len(space)), None)
        while True:
            if best is not None and frontier.settled(best):
                added = self._show(best)
                return outcomes.covered(space.depth[best], space.g[best], added)
            if not frontier:
                break
            if space.out_of_time(deadline):
                return outcomes.timeout(self.timeout, len(space))
            best = frontier.pick(state, space.expand(frontier.pop()), best)
        if space.limit_hit:
            return outcomes.limit(space.limits, len(space))
        return outcomes.unreachable_from(atoms)

    def build(self, initial: Iterable[Atom] | None = None) -> BuildResult:
        """Run the construction for the tree's mode (called by :func:`build_tree`)."""
        start = time.perf_counter()
        if self.mode == "universal":
            deadline = None if self.timeout is None else start + self.timeout
            with paused_gc():
                self._grow_all(deadline)
        self._seconds += time.perf_counter() - start
        space = self._space
        if space.timed_out and self.mode == "universal":
            self.result = self._outcomes.timeout(self.timeout, len(space))
            return self.result
        if initial is not None:
            return self.grow(initial)
        if self.mode == "universal":
            self.result = self._outcomes.universal(space.limits, space.limit_hit, len(space))
        else:
            self.result = self._outcomes.lazy()
        return self.result

    # -- queries ---------------------------------------------------------------------------

    def stats(self) -> TreeStats:
        """Current size and work counters."""
        return TreeStats(
            nodes=len(self._visible),
            edges=len(self._visible) - 1,
            depth=self._max_visible_depth,
            expansions=self._space.expansions,
            explored=len(self._space),
            seconds=self._seconds,
        )

    def to_networkx(self) -> nx.DiGraph:
        """A new DiGraph of the visible tree (schema in the module docstring)."""
        import networkx as nx

        space = self._space
        graph = nx.DiGraph(domain=self.domain.name, goal=self.goal_name, mode=self.mode)
        for n in self._visible:
            graph.add_node(
                n, condition=self.condition(n), depth=space.depth[n], cost=space.g[n], id=n
            )
            parent = space.parent[n]
            if parent >= 0:
                graph.add_edge(n, parent, top=space.top[n])
        return graph

    @property
    def graph(self) -> nx.DiGraph:
        """The visible tree as a DiGraph (:meth:`to_networkx`, built again once the tree grew);
        do not mutate it."""
        if self._graph is None or self._graph[0] != len(self._visible):
            self._graph = (len(self._visible), self.to_networkx())
        return self._graph[1]

    @property
    def limit_reached(self) -> bool:
        """True when ``max_nodes`` or ``max_depth`` refused a node: the tree is incomplete."""
        return self._space.limit_hit

    @property
    def pruned(self) -> int:
        """Regressed conditions dropped because no state reachable from the initial one holds them."""
        return self._space.pruned

    @property
    def root(self) -> int:
        """The root's node id: the goal, at depth 0."""
        return ROOT

    def __len__(self) -> int:
        return len(self._visible)

    def __contains__(self, node: object) -> bool:
        return isinstance(node, int) and 0 <= node < len(self._space) and node in self._shown

    def nodes(self) -> tuple[int, ...]:
        """Visible node ids in id order."""
        return tuple(self._visible)

    def activation_order(self) -> tuple[int, ...]:
        """Visible node ids in the order :meth:`active` prefers them: the first whose
        condition holds is the active node (id order breadth-first; least cost-to-go, then
        shallowest, then id, best-first), as a behaviour tree's Selector tries its children."""
        if not self._by_cost:
            return tuple(self._visible)
        space = self._space
        return tuple(sorted(self._visible, key=lambda n: (space.g[n], space.depth[n], n)))

    def condition(self, node: int) -> Condition:
        """The node's condition as literals (decoded from its codes on first use)."""
        cond = self._cond.get(node)
        if cond is None:
            cond = self._cond[node] = self._engine.decode(self._space.code[node])
        return cond

    def depth(self, node: int) -> int:
        """How many TOPs separate the node from the goal."""
        return self._space.depth[node]

    def cost(self, node: int) -> float:
        """The node's cost-to-go: the summed costs of the TOPs on its path to the root (an
        int with the declared costs, a float with learnt ones)."""
        return self._space.g[node]

    def parent(self, node: int) -> int | None:
        """The parent's id, ``None`` for the root."""
        p = self._space.parent[node]
        return None if p < 0 else p

    def top(self, node: int) -> Top | None:
        """The TOP on the edge from ``node`` to its parent, ``None`` for the root."""
        return self._space.top[node]

    def children(self, node: int) -> tuple[int, ...]:
        """Visible children in id order (none for a hidden node)."""
        return tuple(self._children.get(node, ()))

    def path_to_root(self, node: int) -> tuple[int, ...]:
        """``node``, its parent, ..., the root."""
        parents = self._space.parent
        path = [node]
        while parents[path[-1]] >= 0:
            path.append(parents[path[-1]])
        return tuple(path)

    def active(self, atoms: Iterable[Atom], *, ties: bool = False) -> Activation:
        """The visible node whose condition holds in ``atoms`` and is nearest the goal, and its TOP.

        Nearest: the shallowest in a breadth-first tree, the least cost-to-go (then the
        shallowest) in a best-first one.  Ties go to the node inserted first (lowest id,
        i.e. the earliest in search order, which follows the domain's TOP order);
        ``ties=True`` also lists every tied node in ``candidates``.
        """
        state = self._engine.state(atoms)
        space = self._space
        code, depths, holds_in = space.code, space.depth, Engine.holds
        found: list[int] = []
        depth = -1
        if not self._by_cost:  # ids never decrease with depth: the first hit is shallowest
            for n in self._visible:
                if found and depths[n] > depth:
                    break
                if holds_in(code[n], state):
                    if not found:
                        depth = depths[n]
                    found.append(n)
                    if not ties:
                        break
        else:  # best-first: the least cost-to-go, then the shallowest
            g = space.g
            key: tuple[float, int] | None = None
            for n in self._visible:
                mine = (g[n], depths[n])
                if (key is None or mine <= key) and holds_in(code[n], state):
                    if key is not None and mine < key:
                        found.clear()
                    key = mine
                    depth = depths[n]
                    found.append(n)
        if not found:
            return Activation(ActiveKind.NOT_COVERED)
        if not ties:
            found = found[:1]
        node = found[0]
        kind = ActiveKind.GOAL_ACHIEVED if node == ROOT else ActiveKind.EXECUTE
        tops = tuple(t for t in (space.top[n] for n in found) if t is not None)
        return Activation(kind, node, space.top[node], depth, tuple(found), tops, space.g[node])

    def __repr__(self) -> str:
        s = self.stats()
        return (
            f"<TRTree {self.domain.name} {self._outcomes.goal_text()} {self.mode}: "
            f"{s.nodes} nodes, depth {s.depth}, {self.result.status.value}>"
        )


def checked_costs(costs: Mapping[str, float] | None) -> dict[str, float] | None:
    """Cost overrides as a plain dict (``None`` for none given), each a finite number ≥ 0, or
    a one-line :class:`~rltops.errors.UsageError` naming the TOP."""
    if costs is None:
        return None
    out: dict[str, float] = {}
    for name, value in costs.items():
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
            or value < 0
        ):
            raise UsageError(f"the cost of TOP {name} must be a finite number ≥ 0, got {value!r}")
        out[str(name)] = value
    return out


def _insert_sorted(items: list[int], item: int) -> None:
    """Keep id lists sorted; universal trees only ever append."""
    if not items or item > items[-1]:
        items.append(item)
    else:
        bisect.insort(items, item)


def _goal_of(domain: Domain, goal: str | Goal | Iterable[Literal]) -> tuple[str | None, Condition]:
    if isinstance(goal, str):
        g = domain.goal(goal)
        return g.name, frozenset(g.condition)
    if isinstance(goal, Goal):
        return goal.name, frozenset(goal.condition)
    return None, frozenset(goal)


def build_tree(
    domain: Domain,
    goal: str | Goal | Iterable[Literal],
    *,
    mode: Mode = "universal",
    initial: Iterable[Atom] | None = None,
    max_nodes: int | None = None,
    max_depth: int | None = None,
    search: Search | None = None,
    heuristic: Heuristic | None = None,
    timeout: float | None = None,
    mutexes: bool = False,
    costs: Mapping[str, float] | None = None,
) -> TRTree:
    """Plan a TR-tree for ``goal`` (a goal name, a :class:`Goal` or literals).

    ``universal`` grows the whole tree (bounded by ``max_nodes`` / ``max_depth``);
    ``lazy`` starts from the root and, given ``initial``, grows just enough to
    cover it.  The outcome is in ``tree.result`` (call ``tree.result.check()`` to
    turn a failure into an exception); nothing is raised for an unreachable goal
    so callers can still inspect the tree.

    Search control: ``search="astar"`` (the default for a lazy tree given
    ``initial``) expands the node of least cost-to-go plus ``heuristic`` (``"lmcut"``
    by default, or ``"h2"``, ``"max"``; computed once from ``initial``), so the plan from
    ``initial`` is as cheap as possible (the TOPs' ``cost``); ``"bfs"`` (the
    default otherwise) expands breadth-first, so it is as short as possible;
    ``"gbfs"`` expands the node of least ``heuristic`` (``"ff"`` by default, or
    ``"add"``, ``"max"``, ``"h2"``) and takes the first node that covers
    ``initial``: faster, not optimal (``"heuristic"`` is its old name, with
    h_add).  ``DEFAULT_HEURISTIC`` holds the defaults.
    ``mutexes=True`` drops regressed conditions that no state reachable from
    ``initial`` satisfies (an unreachable atom or an h² mutex pair); the plan
    from ``initial`` stays the same, the tree just gets smaller.  ``timeout``
    (seconds, per build or ``grow``) stops the search with status ``TIMEOUT``.
    ``costs`` (ground TOP name -> a finite cost ≥ 0) overrides the declared costs of the TOPs
    it names, e.g. :func:`rltops.learning.costs.learnt_costs` from execution statistics
    (docs/models.md); the search is then A* unless told (breadth-first ignores costs).
    """
    name, condition = _goal_of(domain, goal)
    start = None if initial is None else frozenset(initial)
    tree = TRTree(
        domain,
        condition,
        mode=mode,
        goal_name=name,
        max_nodes=max_nodes,
        max_depth=max_depth,
        search=search,
        heuristic=heuristic,
        timeout=timeout,
        mutexes=mutexes,
        initial=start,
        costs=costs,
    )
    tree.build(start)
    return tree


def prescribed_plan(
    tree: TRTree, atoms: Iterable[Atom], domain: Domain | None = None
) -> tuple[Top, ...]:
    """The TOPs the tree executes from ``atoms`` if each TOP has its STRIPS effects.

    Follows :meth:`TRTree.active` and :func:`~rltops.planning.regression.progress`
    until the goal holds.  Raises :class:`PlanError` when a state is not covered
    (grow a lazy tree first) or a state repeats (the TOPs' effects disagree with
    the tree, which regression rules out for STRIPS domains).
    """
    dom = tree.domain if domain is None else domain
    state = frozenset(atoms)
    seen = {state}
    plan: list[Top] = []
    while True:
        act = tree.active(state)
        if act.kind is ActiveKind.GOAL_ACHIEVED:
            return tuple(plan)
        if act.top is None:
            where = format_condition(frozenset(Literal(a) for a in state))
            after = f" after {', '.join(t.name for t in plan)}" if plan else ""
            raise PlanError(f"the tree does not cover the state {where}{after}")
        plan.append(act.top)
        state = progress(state, act.top, dom)
        if state in seen:
            steps = ", ".join(t.name for t in plan)
            raise PlanError(f"following the tree loops: {steps} returns to an earlier state")
        seen.add(state)
