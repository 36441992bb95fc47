"""The gridworld of the paper's section 5: rooms of free cells, four moves, ``room(r)`` atoms.

Everything is precomputed when the world is built, so a step is one list lookup:
the observation *is* the state index (free cells numbered row by row), and
``next_state[s * 4 + a]`` its successor.  The agent senses its cell (``xy``); the
planner sees only ``room(r)``.

:class:`LocalView` is the same world seen through a window: the agent observes the k × k
cells around it, not its cell (``environment gridworld(layout = "five_rooms", view = 7)``).
The observation is a ``uint8`` array of shape ``(k, k, 1 + rooms)``, an image of one-hot
channels with the agent in its centre cell, north up: channel 0 is 1 on a wall (or beyond
the grid's edge), channel ``1 + i`` is 1 on a free cell of the ``i``-th room (rooms in
increasing order).  The agent has no heading (its moves are N, S, E, W), so this window
centred on it is both its egocentric and its north-up (allocentric) view.  Cells far from
every wall and door look alike, so no table over positions exists: only a function of the
view (a network) can learn there.  Its labels need more than the agent sees:
``atoms`` and ``current_atoms`` read the agent's true cell
(:class:`~rltops.envs.arrays.LabelsOwnState`), as a planner's sensors may see what the
learner does not.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rltops.envs.arrays import Box
from rltops.envs.base import (
    IndexesHighLevel,
    KnowsDistances,
    SamplesStarts,
    Seed,
    SettableState,
    TextPicture,
    bfs_distances,
    condition_holds,
)
from rltops.envs.binding import binding_error
from rltops.envs.features import DescribesFeatures, Feature
from rltops.envs.flags import NO_FLAGS, FlagMarks
from rltops.envs.layout import Layout, LayoutError, load_layout
from rltops.errors import UsageError
from rltops.model import Atom, Domain, Environment, Literal

__all__ = ["ACTIONS", "MAX_VIEW", "Gridworld", "LocalView", "check_view", "from_binding"]

ACTIONS: tuple[str, ...] = ("N", "S", "E", "W")
_MOVES: tuple[tuple[int, int], ...] = ((0, -1), (0, 1), (1, 0), (-1, 0))
_ARROWS = {(0, -1): "^", (0, 1): "v", (1, 0): ">", (-1, 0): "<"}

Observation = np.ndarray[Any, np.dtype[np.uint8]]
"""A local view: ``(k, k, channels)`` of 0/1 (:class:`LocalView`)."""


@dataclass(frozen=True, eq=False)
class _Built:
    """What a layout, a predicate and flags determine, shared by every world built from them.

    State ``s`` is cell ``s % len(cells)`` with the flags of plane ``s // len(cells)`` (bit
    ``i`` of the plane is flag ``flags[i]``); without flags the states are the cells.
    """

    cells: tuple[tuple[int, int], ...]
    index: dict[tuple[int, int], int]
    room_of: tuple[int, ...]
    rooms: tuple[int, ...]
    next_state: tuple[int, ...]
    atoms: tuple[frozenset[Atom], ...]
    which: tuple[int, ...]
    distinct: tuple[frozenset[Atom], ...]
    flags: tuple[str, ...]
    entry: tuple[int, ...]
    starts: dict[tuple[Literal, ...] | None, tuple[int, ...]] = field(default_factory=dict)
    distances: dict[tuple[int, ...], tuple[int, ...]] = field(default_factory=dict)


_BUILT: dict[tuple[str, str, frozenset[Atom], str], _Built] = {}


def _built(
    lay: Layout, predicate: str, facts: frozenset[Atom], marks: FlagMarks = NO_FLAGS
) -> _Built:
    """The cells, successor table and atoms of a layout (built once per process and layout)."""
    key = (lay.fingerprint, predicate, facts, marks.text)
    found = _BUILT.get(key)
    if found is not None:
        return found
    cells: list[tuple[int, int]] = []
    index: dict[tuple[int, int], int] = {}
    for y in range(lay.height):
        for x in range(lay.width):
            if not lay.is_wall(x, y):
                index[(x, y)] = len(cells)
                cells.append((x, y))
    cell_room = tuple(lay.room(x, y) for x, y in cells)
    rooms = tuple(sorted(set(cell_room)))
    flags = marks.names
    sets, clears = marks.masks(tuple(cells), cell_room, lay.name) if marks else ((), ())
    n, planes = len(cells), 1 << len(flags)

    def enter(cell: int, plane: int) -> int:
        """The state after stepping onto ``cell`` with flags ``plane``: its marks applied."""
        if sets:
            plane = (plane | sets[cell]) & ~clears[cell]
        return plane * n + cell

    table: list[int] = []
    for plane in range(planes):
        for c, (x, y) in enumerate(cells):
            for dx, dy in _MOVES:
                table.append(enter(index.get((x + dx, y + dy), c), plane))
    flag_atoms = [
        frozenset(Atom(f) for i, f in enumerate(flags) if plane >> i & 1) for plane in range(planes)
    ]
    by_room = {
        (r, plane): frozenset({Atom(predicate, (str(r),))}) | flag_atoms[plane]
        for r in rooms
        for plane in range(planes)
    }
    room_of = cell_room * planes
    atoms = tuple(by_room[(cell_room[s % n], s // n)] for s in range(n * planes))
    distinct = tuple(by_room[(r, plane)] for r in rooms for plane in range(planes))
    which = tuple(rooms.index(cell_room[s % n]) * planes + s // n for s in range(n * planes))
    entry = tuple(enter(c, 0) for c in range(n))
    found = _BUILT[key] = _Built(
        tuple(cells), index, room_of, rooms, tuple(table), atoms, which, distinct, flags, entry
    )
    return found


class Gridworld(
    SettableState, SamplesStarts, IndexesHighLevel, KnowsDistances, TextPicture, DescribesFeatures
):
    """A deterministic grid: each move succeeds unless a wall (or the edge) is in the way.

    With ``flags`` (:class:`~rltops.envs.flags.FlagMarks`), cells also switch named nullary
    atoms on or off when the agent steps onto them, and a state is a cell and its flags.
    """

    def __init__(
        self,
        layout: Layout | str,
        *,
        predicate: str = "room",
        rng: np.random.Generator | None = None,
        facts: frozenset[Atom] = frozenset(),
        base_dir: str | Path | None = None,
        flags: FlagMarks = NO_FLAGS,
    ) -> None:
        if not isinstance(layout, Layout):
            layout = load_layout(layout, base_dir=base_dir)
        self.layout = layout
        self.predicate = predicate
        self.marks = flags
        """The cells that set and clear each flag (empty: a world of rooms only)."""
        self._facts = facts
        built = _built(layout, predicate, facts, flags)
        self.flags: tuple[str, ...] = built.flags
        """The flags' names, sorted: nullary atoms the world evaluates beside ``room(r)``."""
        self._entry = built.entry
        self._cells = built.cells
        self._index = built.index
        self.room_of: tuple[int, ...] = built.room_of
        self.rooms: tuple[int, ...] = built.rooms
        self._next: tuple[int, ...] = built.next_state
        self._atoms: tuple[frozenset[Atom], ...] = built.atoms
        self._starts = built.starts
        self._distances = built.distances
        self._built = built
        self._rng = rng if rng is not None else np.random.default_rng()
        self._state = 0

    # -- the Env protocol ---------------------------------------------------------

    @property
    def actions(self) -> tuple[str, ...]:
        """The four moves, in the order ``step`` indexes them."""
        return ACTIONS

    @property
    def n_states(self) -> int:
        """One state per free cell of the layout and combination of its flags."""
        return len(self._next) // 4

    @property
    def predicates(self) -> frozenset[str]:
        """The dynamic predicate whose atoms name the agent's room, and the flags."""
        return frozenset({self.predicate, *self.flags})

    @property
    def state_space_id(self) -> str:
        """Tied to the layout's fingerprint (and the flags' marks): another layout, or other
        marks, means other states."""
        lay = f"gridworld/{self.layout.fingerprint}"
        if not self.marks:
            return lay
        digest = hashlib.sha256(self.marks.text.encode("utf-8")).hexdigest()[:16]
        return f"{lay}/flags-{digest}"

    def reset(self, seed: Seed = None, *, avoid: Sequence[Literal] | None = None) -> int:
        """Draw a start uniformly from the free cells where ``avoid`` (the goal) does not hold."""
        if seed is not None:
            self._rng = (
                seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
            )
        return self.sample_starts(self._rng, 1, avoid)[0]

    def sample_starts(
        self, rng: np.random.Generator, n: int, avoid: Sequence[Literal] | None = None
    ) -> list[int]:
        """``n`` starts drawn as ``n`` calls of ``reset(rng, avoid=avoid)`` draw them: one
        bounded integer each (numpy draws a block of them identically to one at a time)."""
        self._rng = rng
        starts = self.start_states(avoid)
        drawn = [starts[i] for i in rng.integers(len(starts), size=n).tolist()]
        if drawn:
            self._state = drawn[-1]
        return drawn

    def step(self, action: int) -> int:
        """Move the agent by one table lookup; returns its new cell."""
        self._state = self._next[self._state * 4 + action]
        return self._state

    def state_index(self, observation: int) -> int:
        """The observation is the state index already."""
        return observation

    def atoms(self, observation: int) -> frozenset[Atom]:
        """The room atom of a cell and the flags that are on, precomputed."""
        return self._atoms[observation]

    # -- the TabularEnv extension ---------------------------------------------------

    @property
    def next_state(self) -> tuple[int, ...]:
        """The successor table ``next_state[s * 4 + a]``, for tabular executors."""
        return self._next

    def state_atoms(self, state: int) -> frozenset[Atom]:
        """The room atom and flags of state ``state`` (the table :meth:`atoms` reads too)."""
        return self._atoms[state]

    def high_level_index(self) -> tuple[tuple[int, ...], tuple[frozenset[Atom], ...]]:
        """Which room (and flags) each state has, and their atoms: ``(which, distinct)``."""
        return self._built.which, self._built.distinct

    def start_states(self, avoid: Sequence[Literal] | None = None) -> tuple[int, ...]:
        """The free cells where ``avoid`` does not hold (cached per condition); with flags, each
        cell with every flag off but those its own marks switch on."""
        key = None if avoid is None else tuple(avoid)
        starts = self._starts.get(key)
        if starts is None:
            if key is None:
                starts = self._entry
            else:
                starts = tuple(
                    s for s in self._entry if not condition_holds(key, self._atoms[s], self._facts)
                )
            if not starts:
                text = " and ".join(str(lit) for lit in key or ()) or "true"
                raise UsageError(
                    f"no start state: {text} holds in every free cell of layout {self.layout.name}"
                )
            self._starts[key] = starts
        return starts

    # -- cells, distances and pictures ------------------------------------------------

    @property
    def state(self) -> int:
        """The agent's current cell."""
        return self._state

    def set_state(self, state: int) -> int:
        """Put the agent on a given cell (greedy runs from every cell, tests)."""
        if not 0 <= state < self.n_states:
            raise UsageError(f"state {state} is not in range(0, {self.n_states})")
        self._state = state
        return state

    @property
    def features(self) -> tuple[Feature, ...]:
        """``x`` (column) and ``y`` (row) of the agent's cell, then each flag (0 off, 1 on)."""
        return (
            Feature("x", self.layout.width),
            Feature("y", self.layout.height),
            *(Feature(f, 2) for f in self.flags),
        )

    def feature_table(self) -> np.ndarray:
        """Every state's ``(x, y)`` and flags."""
        n = len(self._cells)
        return np.asarray(
            [
                (*self.xy(s), *((s // n) >> i & 1 for i in range(len(self.flags))))
                for s in range(self.n_states)
            ],
            dtype=np.int64,
        )

    def xy(self, state: int) -> tuple[int, int]:
        """The (column, row) of a state's cell, 0-based from the top-left."""
        return self._cells[state % len(self._cells)]

    def flags_of(self, state: int) -> frozenset[str]:
        """The flags that are on in ``state``."""
        plane = state // len(self._cells)
        return frozenset(f for i, f in enumerate(self.flags) if plane >> i & 1)

    def state_at(self, x: int, y: int, flags: Iterable[str] | None = None) -> int:
        """The state of cell ``(x, y)`` with ``flags`` on (by default the start there: every
        flag off but those the cell's own marks switch on); a wall or an outside cell, or an
        unknown flag, is a usage error."""
        try:
            cell = self._index[(x, y)]
        except KeyError:
            name = self.layout.name
            raise UsageError(f"({x}, {y}) is not a free cell of layout {name}") from None
        if flags is None:
            return self._entry[cell]
        plane = 0
        for f in flags:
            if f not in self.flags:
                known = ", ".join(self.flags) or "none"
                raise UsageError(f"layout {self.layout.name} has no flag {f!r} (flags: {known})")
            plane |= 1 << self.flags.index(f)
        return plane * len(self._cells) + cell

    def states_in_room(self, room: int) -> tuple[int, ...]:
        """The states of room ``room`` (any flags), in index order."""
        return tuple(s for s, r in enumerate(self.room_of) if r == room)

    def distances_to(self, targets: Iterable[int]) -> list[int]:
        """Fewest moves from every state to any target (0 on a target, -1 if unreachable)."""
        key = tuple(sorted(set(targets)))
        found = self._distances.get(key)
        if found is None:
            found = self._distances[key] = tuple(bfs_distances(self._next, 4, key))
        return list(found)

    def distances_to_room(self, room: int) -> list[int]:
        """BFS distance to the nearest cell of ``room``: the optimum a learner is measured by."""
        targets = self.states_in_room(room)
        if not targets:
            raise UsageError(f"layout {self.layout.name} has no room {room}")
        return self.distances_to(targets)

    def mean_distance_to_room(self, room: int) -> float:
        """Mean BFS distance to ``room`` from the starts outside it: the optimal mean trial."""
        dist = self.distances_to_room(room)
        starts = [s for s in self._entry if self.room_of[s] != room]
        if not starts or any(dist[s] < 0 for s in starts):
            raise UsageError(
                f"room {room} cannot be reached from every start in {self.layout.name}"
            )
        return sum(dist[s] for s in starts) / len(starts)

    def render(
        self,
        path: Sequence[int] = (),
        *,
        marks: Mapping[int, str] | None = None,
        rooms: bool = False,
    ) -> str:
        """The map as text: ``#`` walls, ``.`` free cells (room digits with ``rooms=True``).

        A path of states is drawn with an arrow on each cell for the move made
        from it, ``S`` at the start and ``G`` at the end; ``marks`` overrides
        single cells (one character each).
        """
        grid = [list(row) for row in self.layout.rows]
        if not rooms:
            for x, y in self._cells:
                grid[y][x] = "."
        for i in range(len(path) - 1):
            (x0, y0), (x1, y1) = self.xy(path[i]), self.xy(path[i + 1])
            arrow = _ARROWS.get((x1 - x0, y1 - y0))
            if arrow is not None:
                grid[y0][x0] = arrow
        if path:
            x, y = self.xy(path[0])
            grid[y][x] = "S"
            x, y = self.xy(path[-1])
            grid[y][x] = "G"
        for s, ch in (marks or {}).items():
            x, y = self.xy(s)
            grid[y][x] = ch[:1] or " "
        return "\n".join("".join(row) for row in grid)

    def __repr__(self) -> str:
        lay = self.layout
        flags = f", flags {list(self.flags)}" if self.flags else ""
        return (
            f"Gridworld({lay.name!r}: {lay.width}x{lay.height}, {len(self._cells)} free cells, "
            f"rooms {list(self.rooms)}{flags})"
        )


MAX_VIEW = 63
"""The widest window (cells per side) a local view may have."""


def check_view(view: object) -> int:
    """``view`` as a window side: an odd whole number from 3 to :data:`MAX_VIEW`."""
    if isinstance(view, bool) or not isinstance(view, int):
        raise UsageError(f"view must be an odd whole number of cells (3, 5, 7, …), not {view!r}")
    if view < 3 or view > MAX_VIEW or view % 2 == 0:
        raise UsageError(
            f"view must be odd, from 3 to {MAX_VIEW} (the window is centred on the agent), "
            f"not {view}"
        )
    return view


def _channels(grid: Gridworld, radius: int) -> np.ndarray:
    """The whole layout as one-hot channels, padded by ``radius`` cells of wall on every side."""
    lay = grid.layout
    rooms = grid.rooms
    out = np.zeros(
        (lay.height + 2 * radius, lay.width + 2 * radius, 1 + len(rooms)), dtype=np.uint8
    )
    out[:, :, 0] = 1
    for x, y in (grid.xy(s) for s in range(grid.n_states)):
        out[y + radius, x + radius, 0] = 0
        out[y + radius, x + radius, 1 + rooms.index(lay.room(x, y))] = 1
    out.setflags(write=False)
    return out


class LocalView:
    """The gridworld observed as the k × k window around the agent (one-hot channels)."""

    def __init__(
        self,
        layout: Layout | str | Gridworld,
        *,
        view: int = 7,
        predicate: str = "room",
        rng: np.random.Generator | None = None,
        facts: frozenset[Atom] = frozenset(),
        base_dir: str | Path | None = None,
    ) -> None:
        self.view = check_view(view)
        self.grid = (
            layout
            if isinstance(layout, Gridworld)
            else Gridworld(layout, predicate=predicate, rng=rng, facts=facts, base_dir=base_dir)
        )
        """The world underneath: cells, distances, pictures (for evaluation, not the learner)."""
        self._facts = facts
        self._padded = _channels(self.grid, view // 2)
        self._views: dict[int, Observation] = {}
        self._cell_of: dict[int, int] = {}
        self._cell = 0

    # -- the ArrayEnv protocol -------------------------------------------------------------------

    @property
    def actions(self) -> tuple[str, ...]:
        """The gridworld's four moves."""
        return self.grid.actions

    @property
    def predicates(self) -> frozenset[str]:
        """``room``, as the gridworld's."""
        return self.grid.predicates

    @property
    def state_space_id(self) -> str:
        """The window's size and the layout: another of either means other observations."""
        return f"gridworld-view{self.view}/{self.grid.layout.fingerprint}"

    @property
    def observation_shape(self) -> tuple[int, int, int]:
        """``(view, view, 1 + rooms)``: rows, columns, channels (wall, then one per room)."""
        return (self.view, self.view, self._padded.shape[2])

    @property
    def observation_dtype(self) -> np.dtype[Any]:
        """``uint8``: the view is an image of 0/1 channels."""
        return np.dtype(np.uint8)

    @property
    def observation_high(self) -> int:
        """1: every channel is one-hot."""
        return 1

    @property
    def observation_space(self) -> Box:
        """Shape, dtype and bounds in one (Gymnasium's ``Box`` fields, numpy only)."""
        return Box.of(self)

    @property
    def channels(self) -> tuple[str, ...]:
        """What each channel marks: ``"wall"``, then ``"room 0"``, ``"room 1"``, …"""
        return ("wall", *(f"room {r}" for r in self.grid.rooms))

    def reset(self, seed: Seed = None, *, avoid: Sequence[Literal] | None = None) -> Observation:
        """A cell drawn as the gridworld draws it (uniform outside ``avoid``); its view."""
        self._cell = self.grid.reset(seed, avoid=avoid)
        return self.view_at(self._cell)

    def step(self, action: int) -> Observation:
        """The gridworld's move; the view from the new cell."""
        self._cell = self.grid.step(action)
        return self.view_at(self._cell)

    def atoms(self, observation: Observation) -> frozenset[Atom]:
        """The atoms at the cell ``observation`` was seen from: read from the world's state,
        since two cells may look alike (an array this world returned knows its cell)."""
        cell = self._cell_of.get(id(observation))
        if cell is not None and self._views[cell] is observation:
            return self.grid.state_atoms(cell)
        if np.array_equal(observation, self.view_at(self._cell)):
            return self.current_atoms()
        raise UsageError(
            "a local view does not say which room the agent is in: the world labels the "
            "views it returned and the current one (current_atoms), not another array"
        )

    # -- the labels' hook and evaluation ------------------------------------------------------------

    def current_atoms(self) -> frozenset[Atom]:
        """The room atom of the agent's true cell (:class:`~rltops.envs.arrays.LabelsOwnState`)."""
        return self.grid.state_atoms(self._cell)

    @property
    def facts(self) -> frozenset[Atom]:
        """The domain's static facts, read with the atoms wherever a condition is evaluated."""
        return self._facts

    @property
    def cell(self) -> int:
        """The agent's cell (the gridworld's state index): for evaluation and pictures."""
        return self._cell

    def set_state(self, state: int) -> Observation:
        """Put the agent on cell ``state``; returns the view there (evaluation from every start)."""
        self._cell = self.grid.set_state(state)
        return self.view_at(self._cell)

    def start_cells(self, avoid: Sequence[Literal] | None = None) -> tuple[int, ...]:
        """The cells :meth:`reset` draws from (outside ``avoid``)."""
        return self.grid.start_states(avoid)

    def view_at(self, cell: int) -> Observation:
        """The (read-only) view from ``cell``: the same array object each time."""
        found = self._views.get(cell)
        if found is None:
            x, y = self.grid.xy(cell)
            found = self._padded[y : y + self.view, x : x + self.view]
            self._views[cell] = found
            self._cell_of[id(found)] = cell
        return found

    def holds(self, condition: Sequence[Literal]) -> bool:
        """Whether ``condition`` holds at the agent's cell (the domain's facts included)."""
        return condition_holds(condition, self.current_atoms(), self._facts)

    def render_view(self, observation: Observation) -> str:
        """A view as text: ``#`` wall, the room digit on a free cell, ``@`` the agent."""
        rooms = self.grid.rooms
        rows = []
        for y, row in enumerate(np.asarray(observation)):
            line = ""
            for x, cell in enumerate(row):
                if y == x == self.view // 2:
                    line += "@"
                elif cell[0]:
                    line += "#"
                else:
                    hot = np.flatnonzero(cell[1:])
                    line += str(rooms[int(hot[0])]) if len(hot) else "?"
            rows.append(line)
        return "\n".join(rows)

    def __repr__(self) -> str:
        lay = self.grid.layout
        k, _, c = self.observation_shape
        return f"LocalView({lay.name!r}: {k}x{k}x{c} views of {self.grid.n_states} cells)"


_PARAMETERS = ("layout", "view", "set", "clear")


def from_binding(binding: Environment, domain: Domain) -> Gridworld | LocalView:
    """``environment gridworld(layout = "five_rooms" | "path/to/file.txt", view = k, set =
    "FLAG: (x, y), room R; …", clear = "…")``: with ``view``, the world observed through the
    k × k window around the agent (a :class:`LocalView`); with ``set`` / ``clear``, flags that
    cells switch on and off (:mod:`rltops.envs.flags`)."""
    for key, _ in binding.params:
        if key not in _PARAMETERS:
            raise binding_error(
                binding,
                f"gridworld has no parameter {key!r} (parameters: {', '.join(_PARAMETERS)})",
            )
    env = _grid_from_binding(binding, domain)
    view = binding.get("view")
    if view is None:
        return env
    if env.flags:
        raise binding_error(
            binding,
            "gridworld view shows the rooms only, not flags (set, clear): learn a world with "
            "flags without a view",
        )
    try:
        side = check_view(view)
    except UsageError as exc:
        raise binding_error(binding, f"gridworld {exc}") from None
    return LocalView(env, view=side, facts=domain.facts)


def _grid_from_binding(binding: Environment, domain: Domain) -> Gridworld:
    """The gridworld of the line's layout, checked against the domain's ``room`` predicate."""
    spec = binding.get("layout", "five_rooms")
    if not isinstance(spec, str) or not spec:
        raise binding_error(
            binding, f"gridworld layout must be a name or a file path in quotes, not {spec!r}"
        )
    base = Path(domain.path).parent if Path(domain.path).is_file() else None
    specs: dict[str, str | None] = {}
    for key in ("set", "clear"):
        value = binding.get(key)
        if value is not None and not isinstance(value, str):
            raise binding_error(
                binding, f'gridworld {key} must be a string such as "lit: (2, 5), room 1"'
            )
        specs[key] = value
    try:
        marks = FlagMarks.parse(specs["set"], specs["clear"])
        env = Gridworld(spec, facts=domain.facts, base_dir=base, flags=marks)
    except LayoutError:
        raise
    except UsageError as exc:  # the flags' marks
        raise binding_error(binding, f"gridworld {exc}") from None
    except (OSError, ValueError) as exc:
        raise binding_error(binding, str(exc)) from None
    for flag in env.flags:
        try:
            declared = domain.predicate(flag)
        except UsageError:
            continue  # the domain does not use it: a flag no condition reads
        if declared.arity != 0:
            raise binding_error(
                binding,
                f"gridworld flag {flag} is a nullary atom, but the domain declares "
                f"{flag} with {declared.arity} argument{'s' if declared.arity > 1 else ''}",
            )
    try:
        pred = domain.predicate(env.predicate)
    except UsageError:
        return env  # the domain does not use room(r); the predicate check decides
    if pred.arity != 1:
        raise binding_error(
            binding,
            f"gridworld evaluates {env.predicate}(r) with one argument, "
            f"but the domain declares it with {pred.arity}",
        )
    try:
        constants = set(domain.type(pred.params[0].type).constants)
    except UsageError:
        return env
    stray = [str(r) for r in env.rooms if str(r) not in constants]
    if stray:
        raise binding_error(
            binding,
            f"layout {env.layout.name!r} has room{'s' if len(stray) > 1 else ''} "
            f"{', '.join(stray)}, not constant{'s' if len(stray) > 1 else ''} of type "
            f"{pred.params[0].type} ({', '.join(sorted(constants)) or 'empty'})",
        )
    return env
