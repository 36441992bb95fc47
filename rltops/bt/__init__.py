"""TR-trees as py_trees behaviour trees (the ``bt`` extra): build, tick, render.

A teleo-reactive tree is a Selector (memory off) of condition–action Sequences, the goal
check first (Colledanchise & Ögren, IROS 2016); :func:`behaviour_tree` builds that tree in
``py_trees`` from a TR-tree, each action backed by its TOP's learnt Q-module.  The only
package that imports ``py_trees``, lazily (docs/behaviour-trees.md).
"""

from __future__ import annotations

from rltops.bt.behaviour_tree import (
    BehaviourRun,
    TRBehaviourTree,
    behaviour_tree,
    require_py_trees,
)

__all__ = ["BehaviourRun", "TRBehaviourTree", "behaviour_tree", "require_py_trees"]
