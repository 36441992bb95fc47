"""TR-trees as indented Unicode text: the goal on the first line, children below.

Each child line reads as the rest of ``parent ← TOP ← child``: executing the
TOP while the child's condition holds achieves the parent's condition.
Children appear in id (breadth-first, then domain TOP) order, so the text is
the same in every process and fit for golden tests.
"""

from __future__ import annotations

from rltops.model import format_condition
from rltops.planning.trtree import TRTree
from rltops.render.stats import Statistics, stats_text

__all__ = ["render_text"]

_TEE, _ELBOW, _PIPE, _BLANK = "├── ", "└── ", "│   ", "    "


def render_text(
    tree: TRTree, *, highlight: int | None = None, stats: Statistics | None = None
) -> str:
    """The tree as text ending in a newline; ``highlight`` marks a node and its path with ``◀``.

    ``stats`` (execution statistics by TOP name) appends each node's TOP's success rate and
    mean duration, ``[95% of 40, 7.3 steps]``; a tree planned with learnt costs appends each
    node's cost-to-go.  Iterative, so a 10,000-deep chain does not hit the recursion limit.
    """
    path = set(tree.path_to_root(highlight)) if highlight is not None else set()

    def mark(node: int) -> str:
        if node == highlight:
            return "  ◀ active"
        return "  ◀" if node in path else ""

    priced = tree.costs is not None

    def notes(node: int, name: str | None) -> str:
        parts = []
        if stats is not None and name is not None:
            parts.append(stats_text(stats.get(name)))
        if priced:
            parts.append(f"cost {tree.cost(node):.3g}")
        return f"  [{'; '.join(parts)}]" if parts else ""

    lines = [format_condition(tree.condition(tree.root)) + notes(tree.root, None) + mark(tree.root)]
    # stack of (node, prefix, is_last), children pushed in reverse to pop in order
    stack: list[tuple[int, str, bool]] = []
    kids = tree.children(tree.root)
    stack.extend((k, "", i == len(kids) - 1) for i, k in reversed(list(enumerate(kids))))
    while stack:
        node, prefix, last = stack.pop()
        top = tree.top(node)
        name = top.name if top is not None else "?"
        cond = format_condition(tree.condition(node))
        extra = notes(node, top.name if top is not None else None)
        lines.append(f"{prefix}{_ELBOW if last else _TEE}{name} ← {cond}{extra}{mark(node)}")
        child_prefix = prefix + (_BLANK if last else _PIPE)
        kids = tree.children(node)
        stack.extend(
            (k, child_prefix, i == len(kids) - 1) for i, k in reversed(list(enumerate(kids)))
        )
    return "\n".join(lines) + "\n"
