"""A TR-tree as a runnable ``py_trees`` behaviour tree.

The tree rltops builds by goal regression is a list of nodes tried in one order
(:meth:`rltops.planning.TRTree.activation_order`): the first whose condition holds is
active, and its TOP acts.  As a behaviour tree that is::

    Selector "TR-tree GOAL" (memory off: re-read from the top every tick)
    ├── Condition "goal room(4)"                      SUCCESS ends the run
    ├── Sequence "node 1 go24"  (memory off)
    │   ├── Condition "room(2)"                       SUCCESS / FAILURE
    │   └── Act "go24"                                one greedy action, RUNNING
    ├── Sequence "node 2 go02"
    …

One tick is one primitive step: the Selector re-reads the conditions from the top (the
paper's every-step TR execution), the first Sequence whose condition holds lets its
``Act`` take its TOP's greedy action — the first of the argmax of that TOP's Q-module
(learnt by rltops, read through the module's own view of the state, ``sees``) — and step
the world.  No condition holding is FAILURE (the tree does not cover the state).  So the
tree takes the actions rltops's own executor takes greedily (ε = 0, ties to the first
action, reselect every step, no TRQ): a test holds it on the five rooms.

``py_trees`` (the ``bt`` extra) is imported here only, when a tree is built.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rltops.envs import is_tabular
from rltops.errors import UsageError
from rltops.exec.executor import abstraction
from rltops.learning import QLibrary
from rltops.model import Literal, Top, condition_holds, format_condition
from rltops.planning import TRTree

__all__ = ["BehaviourRun", "TRBehaviourTree", "behaviour_tree", "require_py_trees"]


def require_py_trees() -> Any:
    """The ``py_trees`` module, or a one-line error saying how to install it."""
    try:
        import py_trees
    except ImportError:
        raise UsageError("behaviour trees need py_trees: pip install 'rltops[bt]'") from None
    return py_trees


@dataclass
class BehaviourRun:
    """What one run of a behaviour tree did: the states, the TOP acting and its action per
    step, and whether the goal check succeeded."""

    states: list[int] = field(default_factory=list)
    tops: list[str] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    reached: bool = False

    @property
    def length(self) -> int:
        """Primitive steps taken."""
        return len(self.actions)


@dataclass
class _World:
    """What every behaviour of one tree reads and writes: the world, where it is, the run."""

    env: Any = None
    library: QLibrary | None = None
    rows: np.ndarray | None = None
    """``rows[k, s]``: state ``s`` as TOP ``k``'s module sees it (``None``: every module sees
    the whole state)."""
    observation: Any = None
    run: BehaviourRun = field(default_factory=BehaviourRun)

    def holds(self, condition: frozenset[Literal]) -> bool:
        """Whether ``condition`` holds where the world is."""
        return condition_holds(condition, self.env.atoms(self.observation))

    def act(self, k: int, top: Top) -> None:
        """TOP ``k``'s greedy action where the world is (the first of the argmax of its
        module; a TOP the library has no module for acts as a zero table would: action 0),
        then one step of the world."""
        s = int(self.env.state_index(self.observation))
        module = None if self.library is None else self.library.get(top.name)
        action = 0
        if module is not None:
            row = s if self.rows is None else int(self.rows[k, s])
            action = int(np.argmax(module.q[row]))
        self.run.states.append(s)
        self.run.tops.append(top.name)
        self.run.actions.append(action)
        self.observation = self.env.step(action)


@functools.cache
def _behaviours() -> tuple[type, type]:
    """The two leaf behaviours, defined once py_trees is imported: a condition check and a
    TOP's action."""
    require_py_trees()
    import py_trees

    status = py_trees.common.Status

    class Condition(py_trees.behaviour.Behaviour):
        """SUCCESS where the condition holds, else FAILURE."""

        def __init__(self, name: str, condition: frozenset[Literal], world: _World) -> None:
            super().__init__(name)
            self.condition = condition
            self.world = world

        def update(self) -> py_trees.common.Status:
            """Check the condition where the world is now."""
            return status.SUCCESS if self.world.holds(self.condition) else status.FAILURE

    class Act(py_trees.behaviour.Behaviour):
        """The TOP's greedy action from its learnt module, one step per tick: RUNNING."""

        def __init__(self, name: str, index: int, top: Top, world: _World) -> None:
            super().__init__(name)
            self.index = index
            self.top = top
            self.world = world

        def update(self) -> py_trees.common.Status:
            """Take one greedy step of the TOP."""
            self.world.act(self.index, self.top)
            self.feedback_message = f"action {self.world.run.actions[-1]}"
            return status.RUNNING

    return Condition, Act


def _check_tables(tree: TRTree, env: Any, library: QLibrary) -> None:
    """Refuse, in one line, a world or a library the action leaves cannot read: they act on
    a tabular world from Q-tables (rows: states as the module sees them, columns: actions)."""
    if not is_tabular(env):
        raise UsageError(
            f"a behaviour tree acts from Q-tables on a tabular world; {tree.domain.environment} "
            "is not one (a continuous world's modules are linear: run them with rltops run)"
        )
    for node in tree.nodes():
        top = tree.top(node)
        module = None if top is None else library.get(top.name)
        q = getattr(module, "q", None)
        if module is not None and not (
            isinstance(q, np.ndarray) and q.ndim == 2 and q.shape[1] == len(env.actions)
        ):
            raise UsageError(
                f"the library's module for {module.name} is not a Q-table over this world's "
                f"{len(env.actions)} actions: a behaviour tree's actions read tables"
            )


class TRBehaviourTree:
    """A TR-tree as a py_trees tree: :attr:`root` to tick or render, :meth:`run` to run it."""

    def __init__(self, tree: TRTree, env: Any = None, library: QLibrary | None = None) -> None:
        """Build the Selector of ``tree``; with ``env`` and ``library`` it can run."""
        py_trees = require_py_trees()
        condition_leaf, act_leaf = _behaviours()
        self.tree = tree
        self.world = _World(env, library)
        tops = list(tree.domain.tops)
        index = {t.name: k for k, t in enumerate(tops)}
        if env is not None and library is not None:
            _check_tables(tree, env, library)
            self.world.rows = abstraction(tops, env, tree.domain)[1]
        goal = tree.condition(tree.root)
        children = [condition_leaf(f"goal {format_condition(goal)}", goal, self.world)]
        for node in tree.activation_order():
            top = tree.top(node)
            if top is None:  # the root: the goal check above
                continue
            condition = tree.condition(node)
            check = condition_leaf(format_condition(condition), condition, self.world)
            act = act_leaf(top.name, index[top.name], top, self.world)
            children.append(
                py_trees.composites.Sequence(
                    f"node {node} {top.name}", memory=False, children=[check, act]
                )
            )
        self.root = py_trees.composites.Selector(
            f"TR-tree {tree.goal_name}", memory=False, children=children
        )

    def ascii(self) -> str:
        """py_trees' own ASCII rendering (``py_trees.display.ascii_tree``)."""
        text: str = require_py_trees().display.ascii_tree(self.root)
        return text

    def dot(self) -> str:
        """py_trees' own Graphviz rendering (``py_trees.display.dot_tree``), as DOT text."""
        graph = require_py_trees().display.dot_tree(self.root)
        text: str = graph.to_string()
        return text

    def run(self, observation: Any = None, *, max_steps: int = 1000) -> BehaviourRun:
        """Tick the tree from ``observation`` (None: reset the world) until the goal check
        succeeds, no node covers the state, or ``max_steps`` steps."""
        world = self.world
        if world.env is None or world.library is None:
            raise UsageError("running a behaviour tree needs its world and learnt modules")
        status = require_py_trees().common.Status
        world.run = BehaviourRun()
        world.observation = world.env.reset() if observation is None else observation
        while True:
            self.root.tick_once()
            if self.root.status != status.RUNNING or world.run.length >= max_steps:
                break
        world.run.reached = self.root.status == status.SUCCESS
        world.run.states.append(int(world.env.state_index(world.observation)))
        return world.run


def behaviour_tree(
    tree: TRTree, env: Any = None, library: QLibrary | None = None
) -> TRBehaviourTree:
    """``tree`` as a py_trees behaviour tree; with the world ``env`` and a learnt ``library``
    (tabular Q-modules, as ``rltops learn --save`` writes them) it runs."""
    return TRBehaviourTree(tree, env, library)
