"""Lifted modules: one network per TOP schema over a symmetry the world declares.

A domain such as ``domains/minigrid.tops`` grounds one TOP per colour ("go to the red key",
"go to the blue key", …), and MiniGrid's dynamics do not care which colour a thing has: the
behaviour "go to the key of colour c" is one behaviour with the colour as an argument.  A world
that knows such a symmetry says so per ground TOP (``env.lift(top)``): a :class:`Lift` names the
*group* the TOP's module belongs to (ground TOPs with the same :attr:`Lift.key` share one
network) and how the TOP's view is relabelled on its way into that network, so that the TOP's
own arguments read the same whatever they are (MiniGrid: the TOP's colours become colours 0,
1, … of the view; every other colour keeps its order after them).  With ``dqn_lifted``
(docs/minigrid.md) the neural engine ties the group's networks: they start equal, their
gradients are summed and every member takes the same Adam step, so the group is one network
that learns from every member's transitions — and a module learnt for "the yellow key" acts,
unchanged, for "the red key".

Nothing here imports torch: the worlds (``rltops.gym.minigrid``) build lifts, the neural
engine applies them (:func:`relabel`, and its torch twin in the engine).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Lift", "colour_lift", "group_key", "lookup_table", "relabel"]


@dataclass(frozen=True)
class Lift:
    """A ground TOP's place in a lifted module: its group and its view's relabelling.

    Where the image's channel :attr:`where_channel` holds one of :attr:`where_values` (MiniGrid:
    the cell's object is a key, ball, box or door), its channel :attr:`channel`'s value ``v``
    (the colour) is read as ``table[v]``; every other cell is left as it is.
    """

    key: str
    """The group: ground TOPs whose lifts have the same key share one network."""
    channel: int
    """The image channel relabelled (MiniGrid: 1, the colour)."""
    table: tuple[int, ...]
    """Value ``v`` of that channel becomes ``table[v]``: a permutation of ``range(len(table))``."""
    where_channel: int
    """The channel that says which cells are relabelled (MiniGrid: 0, the object)."""
    where_values: tuple[int, ...]
    """The values of :attr:`where_channel` whose cells are relabelled."""

    def __post_init__(self) -> None:
        if sorted(self.table) != list(range(len(self.table))):
            raise ValueError(f"a lift's table must permute 0..{len(self.table) - 1}: {self.table}")

    @property
    def identity(self) -> bool:
        """Whether the relabelling changes nothing (the group's canonical member)."""
        return all(v == i for i, v in enumerate(self.table))

    def lookup(self, size: int = 256) -> np.ndarray:
        """The relabelling as a table over every uint8 value (values past :attr:`table` kept)."""
        return lookup_table(self.table, size)

    def mask(self, size: int = 256) -> np.ndarray:
        """Which values of :attr:`where_channel` mark a relabelled cell (bool over ``size``)."""
        out = np.zeros(size, dtype=bool)
        out[list(self.where_values)] = True
        return out


def group_key(lift: Lift | None, top_name: str) -> str:
    """The group a ground TOP's module is in: its lift's key, or its own name (a module of its
    own)."""
    return lift.key if lift is not None else top_name


def lookup_table(table: Sequence[int], size: int = 256) -> np.ndarray:
    """A relabelling ``table`` (value ``v`` → ``table[v]``) over every value below ``size``,
    the values past it kept; ``()``: no relabelling."""
    out = np.arange(size, dtype=np.uint8)
    out[: len(table)] = table
    return out


def colour_lift(
    schema: str,
    args: Sequence[str],
    colours: Sequence[str],
    *,
    channel: int,
    where_channel: int,
    where_values: Sequence[int],
) -> Lift | None:
    """The lift of a ground TOP whose arguments include colours (``colours``: every colour's
    name in its code's order); None where it has none (its module is its own).

    The TOP's distinct colours, in the order its arguments name them, become codes 0, 1, …;
    the other colours follow in their own order.  The key replaces each colour argument by
    its new code (``go_to(key, #0)``; ``put_next(ball, #0, box, #1)``, or ``#0`` twice where
    both colours are one), so TOPs that differ only in their colours share a group.
    """
    index = {c: i for i, c in enumerate(colours)}
    mine: list[int] = []
    for a in args:
        if a in index and index[a] not in mine:
            mine.append(index[a])
    if not mine:
        return None
    order = mine + [i for i in range(len(colours)) if i not in mine]
    table = [0] * len(colours)
    for new, old in enumerate(order):
        table[old] = new
    shown = [f"#{table[index[a]]}" if a in index else a for a in args]
    return Lift(
        f"{schema}({', '.join(shown)})",
        channel,
        tuple(table),
        where_channel,
        tuple(sorted(set(where_values))),
    )


def relabel(image: np.ndarray, lift: Lift) -> np.ndarray:
    """``image`` (channels first: C × H × W, or any leading axes before C) as ``lift``'s TOP
    reads it; a new array (``image`` is left as it is)."""
    out = np.array(image, dtype=np.uint8, copy=True)
    values = out[..., lift.channel, :, :]
    where = lift.mask()[out[..., lift.where_channel, :, :]]
    values[where] = lift.lookup()[values[where]]
    return out
