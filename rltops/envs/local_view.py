"""The gridworld seen through a window: the agent observes the k × k cells around it, not its cell.

``environment gridworld(layout = "five_rooms", view = 7)`` makes a :class:`LocalView`: the
same cells, moves and ``room(r)`` atoms as :class:`~rltops.envs.gridworld.Gridworld`, but the
observation is a ``uint8`` array of shape ``(k, k, 1 + rooms)`` — an image of one-hot
channels, the agent in its centre cell, north up: channel 0 is 1 on a wall (or beyond the
grid's edge), channel ``1 + i`` is 1 on a free cell of the ``i``-th room (rooms in increasing
order).  The agent has no heading (its moves are N, S, E, W), so this window centred on it is
both its egocentric and its north-up (allocentric) view.

Cells far from every wall and door look alike, so no table over positions exists: only a
function of the view (a network) can learn here.  The labels need more than the agent sees:
:meth:`LocalView.atoms` and :meth:`LocalView.current_atoms` read the agent's true cell
(:class:`~rltops.envs.base.LabelsOwnState`), as a planner's sensors may see what the
learner does not.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rltops.envs.base import Seed, condition_holds
from rltops.envs.gridworld import Gridworld
from rltops.envs.layout import Layout
from rltops.errors import UsageError
from rltops.model import Atom, Literal

__all__ = [
    "MAX_VIEW",
    "LocalView",
    "greedy_reach_fraction",
    "policy_episode",
]

MAX_VIEW = 63
"""The widest window (cells per side) a local view may have."""

Observation = np.ndarray[Any, np.dtype[np.uint8]]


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
        """The room atom of the agent's true cell (:class:`~rltops.envs.base.LabelsOwnState`)."""
        return self.grid.state_atoms(self._cell)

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


def policy_episode(
    world: LocalView, act: Callable[[Observation], int], goal: Sequence[Literal], cap: int
) -> Callable[[Observation], bool]:
    """An episode runner for :func:`greedy_reach_fraction` from a per-step policy ``act``
    (observation → action, e.g. a flat agent's greedy choice): whether ``goal`` holds
    within ``cap`` steps."""

    def run(observation: Observation) -> bool:
        obs = observation
        for _ in range(cap):
            if world.holds(goal):
                return True
            obs = world.step(int(act(obs)))
        return world.holds(goal)

    return run


def greedy_reach_fraction(
    world: LocalView,
    episode: Callable[[Observation], bool],
    goal: Sequence[Literal],
    starts: Sequence[int] | None = None,
) -> float:
    """The fraction of start cells (default: every cell outside ``goal``) from which
    ``episode`` (run from the view there, stepping ``world``) reaches the goal.

    The measure of benchmarks/deep.py: a learner has learnt the task once its greedy
    policy reaches the goal from 90 % of the starts.
    """
    cells = world.start_cells(goal) if starts is None else starts
    if not cells:
        raise UsageError("no start cell to evaluate from")
    reached = sum(bool(episode(world.set_state(s))) for s in cells)
    return reached / len(cells)
