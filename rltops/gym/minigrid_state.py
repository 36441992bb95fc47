"""A fixed MiniGrid world's whole state as one number: what tables learn over
(``environment minigrid(…, observe = "state")``, docs/minigrid.md).

A :class:`StateIndex` is built from a :class:`~rltops.gym.minigrid_layout.MiniGridLayout` (a
drawn layout, or the one layout a MiniGrid id draws at every reset).  What cannot change in
an episode — walls, floor, the goal square, lava, where the doors are — is the layout's; what
can is a **mixed-radix number** of these digits, most significant first:

* ``x`` (``width`` values), ``y`` (``height``), ``dir`` (4: MiniGrid's 0 east … 3 north);
* one digit per door, ``door_red`` (``door_red_2`` for a second red door, in reading order):
  0 closed, 1 open, 2 locked (a door drawn unlocked has the first two only);
* one digit per movable thing (key, ball, box, a box's contents too), ``key_red``: the
  *place* it lies on (0 … P−1, the cells without a wall, floor, goal, lava or door, in
  reading order), then P carried, then "in its box" (a thing a box holds at the start), then
  "opened" (a box: MiniGrid's toggle replaces a box by its contents);
* ``stage`` (a drawn world whose mission has more than one stage): how many of its stages
  have held in order, as MiniGrid's episode counts them.

``carrying`` (0 nothing, 1 + i the i-th thing) is a named feature too, read off the things'
places: it costs the index nothing.  Things are told apart by kind and colour, as the domain
names them, so a layout with two red balls is refused.

:meth:`StateIndex.step` restates the rules of MiniGrid's ``MiniGridEnv.step`` on the decoded
state (left, right, forward, pickup, drop, toggle, done; the goal square and lava end the
episode), so a
world's transition table is computed without stepping MiniGrid (:func:`explore`; a test checks
it step by step against MiniGrid).  This module reads no ``minigrid`` package: it works on the
layout alone.
"""

from __future__ import annotations

import hashlib
import json
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, replace

import numpy as np

from rltops.envs.features import Feature, mixed_radix_table
from rltops.errors import UsageError
from rltops.gym.minigrid_layout import LayoutCell, MiniGridLayout
from rltops.gym.missions import HEADINGS

__all__ = [
    "CLOSED",
    "LOCKED",
    "MAX_STATES",
    "MOVABLE",
    "OPEN",
    "STATIC",
    "Exploration",
    "GridState",
    "StateIndex",
    "Thing",
    "distances",
    "explore",
]

MAX_STATES = 1_000_000
"""The largest state index a MiniGrid world may have (the product of its digits' sizes): every
array a table learns with has a row per index."""

CLOSED, OPEN, LOCKED = 0, 1, 2
"""A door digit's values."""

MOVABLE = ("key", "ball", "box")
"""What the agent can pick up: a thing of the index, with a place."""

STATIC = ("wall", "floor", "goal", "lava")
"""What never changes: the layout's (floor, goal and lava can be walked on)."""

_WALKABLE = frozenset({"floor", "goal", "lava"})
_ENDS = frozenset({"goal", "lava"})
_LEFT, _RIGHT, _FORWARD, _PICKUP, _DROP, _TOGGLE = range(6)


@dataclass(frozen=True, slots=True)
class Thing:
    """A movable object of the layout: its kind and colour, and the thing (a box) that holds
    it at the start, by index (None: it lies on the grid)."""

    kind: str
    colour: str
    holder: int | None = None


@dataclass(frozen=True, slots=True)
class GridState:
    """What can change in an episode, decoded: the agent's cell and heading, each door's digit,
    each thing's place digit, the mission stages met."""

    agent: tuple[int, int]
    direction: int
    doors: tuple[int, ...]
    places: tuple[int, ...]
    stage: int = 0


class StateIndex:
    """The mixed-radix index of a fixed MiniGrid layout's states (the module docstring)."""

    def __init__(
        self, layout: MiniGridLayout, *, stages: int = 0, name: str = "the layout"
    ) -> None:
        """``stages``: the mission's stages (a ``stage`` digit when more than one); ``name``:
        the world in messages."""
        self.name = name
        self.width, self.height = layout.width, layout.height
        self.stages = stages
        static: dict[tuple[int, int], LayoutCell] = {}
        doors: list[tuple[tuple[int, int], str, bool]] = []
        door_start: list[int] = []
        things: list[Thing] = []
        start_places: list[tuple[int, int] | None] = []
        for pos in sorted(layout.cells, key=lambda p: (p[1], p[0])):  # reading order
            cell = layout.cells[pos]
            if cell.kind in STATIC:
                static[pos] = cell
            elif cell.kind == "door":
                doors.append((pos, cell.colour, cell.is_locked))
                door_start.append(LOCKED if cell.is_locked else OPEN if cell.is_open else CLOSED)
            elif cell.kind in MOVABLE:
                self._add_thing(things, start_places, cell, pos, None)
            else:
                raise UsageError(
                    f"{name} has a {cell.kind}: a state index knows walls, floor, the goal, "
                    "lava, doors, keys, balls and boxes"
                )
        seen: dict[tuple[str, str], int] = {}
        for t in things:
            seen[(t.kind, t.colour)] = seen.get((t.kind, t.colour), 0) + 1
        twins = [f"{n} {c} {k}s" for (k, c), n in seen.items() if n > 1]
        if twins:
            raise UsageError(
                f"{name} has {twins[0]}: a state index tells things apart by kind and colour, as "
                "the domain names them; give each its own colour"
            )
        self.static = static
        self.doors = tuple(doors)
        self.things = tuple(things)
        self._door_at = {pos: j for j, (pos, _c, _l) in enumerate(doors)}
        occupied = set(static) | set(self._door_at)
        self.places = tuple(
            (x, y) for y in range(self.height) for x in range(self.width) if (x, y) not in occupied
        )
        """The cells a thing can lie on (and the agent stand on), in reading order."""
        self._place_of = {pos: p for p, pos in enumerate(self.places)}
        n_places = len(self.places)
        self.carried = n_places
        """The place digit of a carried thing."""
        self._in_box: list[int] = []
        self._opened: list[int] = []
        sizes = [n_places + 1] * len(things)
        for i, t in enumerate(things):
            self._in_box.append(sizes[i] if t.holder is not None else -1)
            sizes[i] += t.holder is not None
            self._opened.append(sizes[i] if t.kind == "box" else -1)
            sizes[i] += t.kind == "box"
        self._contents: list[list[int]] = [[] for _ in things]
        for i, t in enumerate(things):
            if t.holder is not None:
                self._contents[t.holder].append(i)
        digits = [Feature("x", self.width), Feature("y", self.height), Feature("dir", 4)]
        names: dict[str, int] = {}
        for _pos, colour, locked in doors:
            names[colour] = names.get(colour, 0) + 1
            count = names[colour]
            digits.append(
                Feature(f"door_{colour}" + (f"_{count}" if count > 1 else ""), 3 if locked else 2)
            )
        digits += [Feature(f"{t.kind}_{t.colour}", s) for t, s in zip(things, sizes, strict=True)]
        if stages > 1:
            digits.append(Feature("stage", stages))
        self.digits = tuple(digits)
        """The index's digits, most significant first."""
        self.sizes = tuple(f.size for f in digits)
        n = 1
        for size in self.sizes:
            n *= size
        self.n_states = n
        if n > MAX_STATES:
            shown = " × ".join(f"{f.name} {f.size}" for f in digits)
            raise UsageError(
                f"the state index of {name} would have {n:,} states ({shown}), more than the "
                f"{MAX_STATES:,} a table may index: draw a smaller world (fewer free cells, "
                'doors or movable things), or learn it with --learner dqn (observe = "view")'
            )
        self.features = (*digits[:3], Feature("carrying", len(things) + 1), *digits[3:])
        """The named features a TOP may ``sees``: the digits and ``carrying``."""
        self._n_doors = len(doors)
        self.start = GridState(
            layout.agent,
            layout.heading,
            tuple(door_start),
            tuple(
                self._place_of[pos] if pos is not None else self._in_box[i]
                for i, pos in enumerate(start_places)
            ),
        )
        """The layout's own state: where every episode starts (unless the world moves the agent)."""

    def _add_thing(
        self,
        things: list[Thing],
        start_places: list[tuple[int, int] | None],
        cell: LayoutCell,
        pos: tuple[int, int] | None,
        holder: int | None,
    ) -> None:
        """A movable object and, after it, what it holds (a box's contents, in the box)."""
        things.append(Thing(cell.kind, cell.colour, holder))
        start_places.append(pos)
        me = len(things) - 1
        if cell.contains is not None:
            kind, colour = cell.contains
            if kind not in MOVABLE:
                raise UsageError(f"{self.name}: a box holds a {kind}, which cannot be carried")
            self._add_thing(things, start_places, LayoutCell(kind, colour), None, me)

    # -- the number ----------------------------------------------------------------------------

    def encode(self, state: GridState) -> int:
        """The index of a state (its digits, most significant first)."""
        (x, y), sizes = state.agent, self.sizes
        s = (x * self.height + y) * 4 + state.direction
        k = 3
        for d in state.doors:
            s = s * sizes[k] + d
            k += 1
        for p in state.places:
            s = s * sizes[k] + p
            k += 1
        if self.stages > 1:
            s = s * self.stages + state.stage
        return s

    def decode(self, s: int) -> GridState:
        """The state of an index (any index in ``range(n_states)`` decodes, reachable or not)."""
        if not 0 <= s < self.n_states:
            raise UsageError(f"state {s} is not in range(0, {self.n_states})")
        sizes = self.sizes
        stage = 0
        if self.stages > 1:
            s, stage = divmod(s, self.stages)
        k = len(sizes) - (1 if self.stages > 1 else 0)
        places: list[int] = []
        for _ in self.things:
            k -= 1
            s, p = divmod(s, sizes[k])
            places.append(p)
        doors: list[int] = []
        for _ in range(self._n_doors):
            k -= 1
            s, d = divmod(s, sizes[k])
            doors.append(d)
        s, direction = divmod(s, 4)
        x, y = divmod(s, self.height)
        return GridState((x, y), direction, tuple(reversed(doors)), tuple(reversed(places)), stage)

    def feature_table(self) -> np.ndarray:
        """Every index's value of every feature (:attr:`features`' order)."""
        digits = mixed_radix_table(self.sizes, self.n_states)
        carrying = np.zeros(self.n_states, dtype=np.int64)
        first = 3 + self._n_doors
        for i in range(len(self.things)):
            carrying = np.where(digits[:, first + i] == self.carried, i + 1, carrying)
        return np.column_stack((digits[:, :3], carrying, digits[:, 3:]))

    def fingerprint(self) -> str:
        """A digest of what the index means (the layout's fixed grid, its doors and things, the
        digits): two worlds with the same one share a state space."""
        desc = json.dumps(
            [
                self.width,
                self.height,
                sorted((list(p), c.kind, c.colour) for p, c in self.static.items()),
                [[list(p), c, locked] for p, c, locked in self.doors],
                [[t.kind, t.colour, t.holder] for t in self.things],
                [str(f) for f in self.digits],
            ]
        )
        return hashlib.sha256(desc.encode()).hexdigest()[:12]

    # -- what a state looks like -----------------------------------------------------------------

    def carrying(self, state: GridState) -> int | None:
        """The index of the thing carried, or None."""
        for i, p in enumerate(state.places):
            if p == self.carried:
                return i
        return None

    def cells(self, state: GridState) -> dict[tuple[int, int], LayoutCell]:
        """The grid of a state, as a layout draws it: the fixed cells, each door in its state,
        each thing on its place (a box with what it still holds)."""
        out = dict(self.static)
        for (pos, colour, _l), d in zip(self.doors, state.doors, strict=True):
            out[pos] = LayoutCell("door", colour, is_open=d == OPEN, is_locked=d == LOCKED)
        for i, (t, p) in enumerate(zip(self.things, state.places, strict=True)):
            if p < self.carried:
                out[self.places[p]] = LayoutCell(t.kind, t.colour, contains=self.held(state, i))
        return out

    def held(self, state: GridState, i: int) -> tuple[str, str] | None:
        """What box ``i`` still holds, as (kind, colour)."""
        for c in self._contents[i]:
            if state.places[c] == self._in_box[c]:
                return self.things[c].kind, self.things[c].colour
        return None

    def read(
        self,
        agent: tuple[int, int],
        direction: int,
        cells: Mapping[tuple[int, int], LayoutCell],
        carrying: tuple[str, str] | None,
        stage: int = 0,
    ) -> GridState:
        """The state a MiniGrid snapshot shows (its grid objects by cell, what is carried);
        a grid this index cannot describe is an error naming what differs."""
        doors = []
        for pos, colour, _l in self.doors:
            cell = cells.get(pos)
            if cell is None or cell.kind != "door" or cell.colour != colour:
                raise UsageError(f"{self.name}: the {colour} door at {pos} is gone")
            doors.append(LOCKED if cell.is_locked else OPEN if cell.is_open else CLOSED)
        where: dict[tuple[str, str], tuple[int, int]] = {
            (c.kind, c.colour): pos for pos, c in cells.items() if c.kind in MOVABLE
        }  # things are unique by kind and colour
        places = []
        for t in self.things:
            lies = where.pop((t.kind, t.colour), None)
            if carrying == (t.kind, t.colour):
                places.append(self.carried)
            elif lies is not None:
                if lies not in self._place_of:
                    raise UsageError(f"{self.name}: the {t.colour} {t.kind} lies on a fixed cell")
                places.append(self._place_of[lies])
            else:
                places.append(-1)  # in its box, or an opened box: decided below
        for i, t in enumerate(self.things):
            if places[i] >= 0:
                continue
            holder = t.holder
            if holder is not None and places[holder] != self._opened[holder]:
                places[i] = self._in_box[i]
            elif t.kind == "box":
                places[i] = self._opened[i]
            else:
                raise UsageError(f"{self.name}: the {t.colour} {t.kind} is nowhere in the grid")
        if where:
            kind, colour = next(iter(where))
            raise UsageError(f"{self.name}: a {colour} {kind} the layout does not have")
        stage = min(stage, self.stages - 1) if self.stages > 1 else 0
        return GridState(agent, direction % 4, tuple(doors), tuple(places), stage)

    # -- MiniGrid's dynamics ------------------------------------------------------------------------

    def _ahead(self, state: GridState, pos: tuple[int, int]) -> tuple[str, int]:
        """What lies on ``pos``: ("", -1) nothing, ("wall" | "floor" | "goal" | "lava", -1),
        ("door", j) or ("thing", i).  Outside the grid is a wall."""
        x, y = pos
        if not (0 <= x < self.width and 0 <= y < self.height):
            return "wall", -1
        cell = self.static.get(pos)
        if cell is not None:
            return cell.kind, -1
        j = self._door_at.get(pos)
        if j is not None:
            return "door", j
        p = self._place_of[pos]
        for i, q in enumerate(state.places):
            if q == p:
                return "thing", i
        return "", -1

    def step(self, state: GridState, action: int) -> tuple[GridState, bool]:
        """The rules of MiniGrid's ``MiniGridEnv.step`` on a state: the next state and whether the episode
        ended (the agent walked onto the goal square or lava); ``stage`` is left as it is."""
        x, y = state.agent
        d = state.direction
        if action == _LEFT:
            return replace(state, direction=(d - 1) % 4), False
        if action == _RIGHT:
            return replace(state, direction=(d + 1) % 4), False
        dx, dy = HEADINGS[d]
        front = (x + dx, y + dy)
        kind, i = self._ahead(state, front)
        if action == _FORWARD:
            if kind in ("", *_WALKABLE) or (kind == "door" and state.doors[i] == OPEN):
                return replace(state, agent=front), kind in _ENDS
            return state, False
        places = list(state.places)
        held = self.carrying(state)
        if action == _PICKUP:
            if kind == "thing" and held is None:
                places[i] = self.carried
                return replace(state, places=tuple(places)), False
        elif action == _DROP:
            if kind == "" and held is not None:
                places[held] = self._place_of[front]
                return replace(state, places=tuple(places)), False
        elif action == _TOGGLE:
            if kind == "door":
                doors = list(state.doors)
                if doors[i] == LOCKED:
                    t = self.things[held] if held is not None else None
                    if t is None or t.kind != "key" or t.colour != self.doors[i][1]:
                        return state, False
                    doors[i] = OPEN
                else:
                    doors[i] = CLOSED if doors[i] == OPEN else OPEN
                return replace(state, doors=tuple(doors)), False
            if kind == "thing" and self.things[i].kind == "box":
                here = places[i]
                places[i] = self._opened[i]
                for c in self._contents[i]:  # MiniGrid puts what it held where the box was
                    if places[c] == self._in_box[c]:
                        places[c] = here
                return replace(state, places=tuple(places)), False
        return state, False


@dataclass(frozen=True)
class Exploration:
    """A world's transition table, found from its starts: ``next_state[s * actions + a]``,
    which indices an episode reaches (``reached``, in the order found), and which end it."""

    next_state: np.ndarray
    reached: np.ndarray
    """Whether each index is reachable from a start (the others keep every action in place)."""
    order: tuple[int, ...]
    """The reachable indices, starts first, in the order the search found them."""
    terminal: np.ndarray
    """Whether arriving in each index ends the episode (every action keeps it there)."""


def explore(
    index: StateIndex,
    starts: Iterable[GridState],
    n_actions: int,
    progress: Callable[[GridState], tuple[GridState, bool]] | None = None,
) -> Exploration:
    """Breadth-first search from ``starts`` with :meth:`StateIndex.step`: the transition table
    of every reachable index.  ``progress(state)`` (a mission's stages) is applied after a step
    that did not end the episode: the state with its stage and whether the mission is now met.
    An index that some step arrives in ending the episode and another without is an error: the
    table could not say whether it is over."""
    n = index.n_states
    nxt = np.repeat(np.arange(n, dtype=np.int64), n_actions)
    reached = np.zeros(n, dtype=bool)
    terminal = np.zeros(n, dtype=bool)
    plain = np.zeros(n, dtype=bool)
    order: list[int] = []
    todo: deque[tuple[int, GridState]] = deque()
    for state in starts:
        s = index.encode(state)
        if not reached[s]:
            reached[s] = plain[s] = True
            order.append(s)
            todo.append((s, state))
    while todo:
        s, state = todo.popleft()
        if terminal[s]:
            continue  # the episode is over: every action stays
        base = s * n_actions
        for a in range(n_actions):
            after, over = index.step(state, a)
            if not over and progress is not None:
                after, over = progress(after)
            t = index.encode(after)
            nxt[base + a] = t
            if over:
                terminal[t] = True
            else:
                plain[t] = True
            if terminal[t] and plain[t]:
                raise UsageError(
                    f"{index.name}: state {t} is arrived in both ending the episode and not: "
                    "whether it is over is not in the state index; learn it with "
                    '--learner dqn (observe = "view")'
                )
            if not reached[t]:
                reached[t] = True
                order.append(t)
                todo.append((t, after))
    for t in order:
        if terminal[t]:
            nxt[t * n_actions : (t + 1) * n_actions] = t
    return Exploration(nxt, reached, tuple(order), terminal)


def distances(exploration: Exploration, n_actions: int, targets: Iterable[int]) -> list[int]:
    """Fewest actions from every index to any target (0 on one, −1 if unreachable), over the
    reachable indices and never through one that ends the episode."""
    nxt, reached, terminal = exploration.next_state, exploration.reached, exploration.terminal
    n = len(reached)
    preds: dict[int, list[int]] = {}
    for s in exploration.order:
        if terminal[s]:
            continue
        for t in set(nxt[s * n_actions : (s + 1) * n_actions].tolist()):
            if t != s:
                preds.setdefault(t, []).append(s)
    dist = [-1] * n
    queue: deque[int] = deque()
    for t in targets:
        if 0 <= t < n and dist[t] != 0:
            dist[t] = 0
            queue.append(t)
    while queue:
        t = queue.popleft()
        for s in preds.get(t, ()):
            if dist[s] < 0:
                dist[s] = dist[t] + 1
                queue.append(s)
    return dist
