"""MiniGrid and BabyAI worlds: ``environment minigrid(id = "MiniGrid-DoorKey-5x5-v0", …)``.

The one module that imports ``minigrid`` (the ``minigrid`` extra: ``pip install
'rltops[minigrid]'``).  A :class:`MiniGridWorld` is an
:class:`~rltops.gym.environment.ObservedGymnasiumEnv`:

* the **modules observe** what MiniGrid's flat agents observe: the egocentric 7 × 7 view (the
  ``image`` observation, object / colour / state codes, uint8) and the heading (``direction``,
  0–3), as a ``Dict`` space; the mission text is not observed (the TR-tree reads it);
* the **labeller** reads the environment's full state (:func:`snapshot`: every grid object's
  kind and colour, doors open or locked, box contents, what is carried, the agent's cell and
  heading) and reports the atoms of ``domains/minigrid.tops`` (:func:`state_atoms`);
* the **mission** of each episode is ``env.unwrapped.mission``; :meth:`MiniGridWorld.mission_goals`
  turns it into the goals of its stages (:mod:`rltops.gym.missions`).

With ``observe = "state"`` a world whose layout is the same at every reset (a drawn one, or an
id that draws one layout) is a :class:`MiniGridStateWorld` instead: fully observed, its
observation the index of its whole state (:mod:`rltops.gym.minigrid_state`), a
:class:`~rltops.envs.TabularEnv` for the tabular learners.

The agent's *region* is the set of cells it can get to from its own: empty cells, floor, the
goal square, keys, balls and boxes (which it can carry out of its way) and doors that are open
or closed but not locked (a "go to" opens those on its way); walls, lava and locked doors bound
it.  A thing is *reachable* when it is in the region or borders it; a door is *blocked* when an
item lies next to it on the region's side.

Doors are named by colour, as the missions name them.  When a colour has a locked door and
another door as well (KeyCorridor draws colours at random, so the ball's locked door can share
its colour with an open one), "the door of colour c" is the locked one: ``open(c)``,
``facing(door, c)``, ``reachable(door, c)`` and ``blocked(c)`` speak of a colour's locked doors
while it has any (:func:`_named_doors`), so an open door of that colour does not make the tree
believe the locked one open.
"""

from __future__ import annotations

import hashlib
import json
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from rltops.envs.base import KnowsDistances, Seed, SettableState
from rltops.envs.binding import binding_error
from rltops.errors import RltopsError, UsageError
from rltops.exec.lifting import Lift, colour_lift
from rltops.gym.environment import GymnasiumEnv, ObservedGymnasiumEnv, make_failed
from rltops.gym.minigrid_layout import LayoutCell, MiniGridLayout, load_minigrid_layout
from rltops.gym.minigrid_state import (
    MOVABLE,
    Exploration,
    GridState,
    StateIndex,
    distances,
    explore,
)
from rltops.gym.missions import HEADINGS, Mission, WorldObject, parse_mission
from rltops.model import Atom, Domain, Environment, Goal, Literal, Top, condition_holds

__all__ = [
    "ACTIONS",
    "LAYOUT_PARAMETERS",
    "MAX_TABLE_ROWS",
    "OBSERVE",
    "PREDICATES",
    "Cell",
    "MiniGridStateWorld",
    "MiniGridWorld",
    "Snapshot",
    "from_binding",
    "grid_state",
    "labels",
    "layout_env",
    "snapshot",
    "state_atoms",
    "state_snapshot",
    "state_world",
    "view_space_id",
]

ACTIONS = ("left", "right", "forward", "pickup", "drop", "toggle", "done")
"""MiniGrid's seven actions, in its order."""

PREDICATES = frozenset(
    {
        "holding", "handempty", "facing", "reachable", "open", "locked", "blocked", "hidden",
        "beyond", "goal_reachable", "goal_beyond", "at_goal", "beside",
    }
)  # fmt: skip
"""The dynamic predicates of ``domains/minigrid.tops``, all evaluated by :func:`state_atoms`."""

_ITEMS = frozenset({"key", "ball", "box"})
_THINGS = _ITEMS | {"door"}
_IMAGE_HIGH = 10
"""The largest code in MiniGrid's view (OBJECT_TO_IDX's agent), the image space's ``high``:
the CNN divides by it."""


Cell = LayoutCell
"""One grid object as the labeller sees it: a drawn layout's cell type, so a layout's cells
and a snapshot's are one kind of value."""


@dataclass(frozen=True)
class Snapshot:
    """The full state of a MiniGrid episode: what the labeller reads (not what modules see)."""

    width: int
    height: int
    cells: dict[tuple[int, int], Cell]
    agent: tuple[int, int]
    direction: int
    carrying: tuple[str, str] | None = None
    objects: tuple[WorldObject, ...] = field(default=(), compare=False)
    carried_contents: tuple[str, str] | None = None
    """What a carried box holds (MiniGrid lets the agent carry a box with its contents)."""

    @property
    def front(self) -> tuple[int, int]:
        """The cell the agent faces."""
        dx, dy = HEADINGS[self.direction % 4]
        return self.agent[0] + dx, self.agent[1] + dy


def snapshot(env: Any) -> Snapshot:
    """Read a MiniGrid environment's full state (``env`` may be wrapped)."""
    raw = env.unwrapped
    cells: dict[tuple[int, int], Cell] = {}
    objects = []
    grid = raw.grid
    for y in range(grid.height):
        for x in range(grid.width):
            obj = grid.get(x, y)
            if obj is None:
                continue
            inside = getattr(obj, "contains", None)
            cell = Cell(
                str(obj.type),
                str(obj.color),
                bool(getattr(obj, "is_open", False)),
                bool(getattr(obj, "is_locked", False)),
                None if inside is None else (str(inside.type), str(inside.color)),
            )
            cells[(x, y)] = cell
            if cell.kind in _THINGS:
                objects.append(WorldObject(cell.kind, cell.colour, (x, y)))
    held = raw.carrying
    carrying = None if held is None else (str(held.type), str(held.color))
    inside = getattr(held, "contains", None)
    contents = None if inside is None else (str(inside.type), str(inside.color))
    ax, ay = (int(v) for v in raw.agent_pos)
    return Snapshot(
        int(grid.width), int(grid.height), cells, (ax, ay), int(raw.agent_dir), carrying,
        tuple(objects), contents,
    )  # fmt: skip


def _passable(cell: Cell | None, through: tuple[int, int] | None, at: tuple[int, int]) -> bool:
    if cell is None:
        return True
    if cell.kind in ("floor", "goal") or cell.kind in _ITEMS:
        return True
    if cell.kind == "door":
        return cell.is_open or not cell.is_locked or at == through
    return False


def _region(snap: Snapshot, through: tuple[int, int] | None = None) -> set[tuple[int, int]]:
    """Cells the agent can walk to (``through``: a locked door's cell counted passable)."""
    seen = {snap.agent}
    todo = deque([snap.agent])
    while todo:
        x, y = todo.popleft()
        for dx, dy in HEADINGS:
            n = (x + dx, y + dy)
            if n in seen or not (0 <= n[0] < snap.width and 0 <= n[1] < snap.height):
                continue
            if _passable(snap.cells.get(n), through, n):
                seen.add(n)
                todo.append(n)
    return seen


def _border(region: set[tuple[int, int]]) -> set[tuple[int, int]]:
    """Cells next to the region (and the region itself)."""
    out = set(region)
    for x, y in region:
        out.update((x + dx, y + dy) for dx, dy in HEADINGS)
    return out


def _named_doors(cells: dict[tuple[int, int], Cell]) -> set[tuple[int, int]]:
    """The doors that "the door of colour c" names: a colour's locked doors while it has any,
    else all its doors (so another door of a locked door's colour, open or not, is not it)."""
    locked = {c.colour for c in cells.values() if c.kind == "door" and c.is_locked}
    return {
        p for p, c in cells.items() if c.kind == "door" and (c.is_locked or c.colour not in locked)
    }


def state_atoms(snap: Snapshot) -> frozenset[Atom]:
    """The atoms of ``domains/minigrid.tops`` that hold in a MiniGrid state."""
    atoms: set[Atom] = set()
    cells = snap.cells
    if snap.carrying is None:
        atoms.add(Atom("handempty"))
    elif snap.carrying[0] in _ITEMS:
        atoms.add(Atom("holding", snap.carrying))
    if snap.carried_contents is not None and snap.carried_contents[0] in _ITEMS:
        atoms.add(Atom("hidden", snap.carried_contents))  # in the carried box: still hidden
    named = _named_doors(cells)
    front = cells.get(snap.front)
    if (
        front is not None
        and front.kind in _THINGS
        and (front.kind != "door" or snap.front in named)
    ):
        atoms.add(Atom("facing", (front.kind, front.colour)))
    here = cells.get(snap.agent)
    if here is not None and here.kind == "goal":
        atoms.add(Atom("at_goal"))
    region = _region(snap)
    near = _border(region)
    goal_cells = [p for p, c in cells.items() if c.kind == "goal"]
    goal_now = any(p in region for p in goal_cells)
    if goal_now:
        atoms.add(Atom("goal_reachable"))
    reach = {
        (c.kind, c.colour)
        for p, c in cells.items()
        if c.kind in _THINGS and p in near and (c.kind != "door" or p in named)
    }
    atoms.update(Atom("reachable", kc) for kc in reach)
    locked_doors = []
    for p, c in cells.items():
        if c.kind == "door":
            if c.is_locked:
                atoms.add(Atom("locked", (c.colour,)))
                if p in near:
                    locked_doors.append((p, c.colour))
            if p not in named:
                continue
            if c.is_open:
                atoms.add(Atom("open", (c.colour,)))
            for dx, dy in HEADINGS:
                n = (p[0] + dx, p[1] + dy)
                blocker = cells.get(n)
                if blocker is not None and blocker.kind in _ITEMS and n in region:
                    atoms.add(Atom("blocked", (c.colour,)))
        elif c.kind == "box" and c.contains is not None and c.contains[0] in _ITEMS and p in near:
            atoms.add(Atom("hidden", c.contains))  # a box within reach: opening it shows them
    for p, colour in locked_doors:  # what opening one locked door would bring within reach
        beyond = _border(_region(snap, through=p))
        if not goal_now and any(g in beyond for g in goal_cells):
            atoms.add(Atom("goal_beyond", (colour,)))
        for q, c in cells.items():
            if c.kind in _ITEMS and q in beyond and (c.kind, c.colour) not in reach:
                atoms.add(Atom("beyond", (c.kind, c.colour, colour)))
    items = [(p, c) for p, c in cells.items() if c.kind in _ITEMS]
    for p, c in items:
        for q, d in items:
            if p != q and abs(p[0] - q[0]) + abs(p[1] - q[1]) == 1:
                atoms.add(Atom("beside", (c.kind, c.colour, d.kind, d.colour)))
    return frozenset(atoms)


class MiniGridLabeller:
    """The labeller of ``domains/minigrid.tops``: MiniGrid's full state → atoms (it sees the
    environment, not only the observation)."""

    predicates = PREDICATES
    sees_environment = True
    __name__ = "rltops.gym.minigrid:labels"

    def __call__(self, observation: Any, env: Any = None) -> frozenset[Atom]:
        if env is None:
            raise UsageError("the MiniGrid labeller reads the environment: call it with (obs, env)")
        return state_atoms(snapshot(env))


labels = MiniGridLabeller()
"""The MiniGrid labeller (for ``environment gymnasium(…, labeller = "rltops.gym.minigrid:labels",
neural = true)`` too)."""


class _ViewAndHeading(gymnasium.ObservationWrapper[Any, Any, Any]):
    """MiniGrid's observation without the mission text: ``{"direction", "image"}``."""

    def __init__(self, env: gymnasium.Env[Any, Any]) -> None:
        super().__init__(env)
        image = env.observation_space["image"]  # type: ignore[index]
        self.observation_space = spaces.Dict(
            {
                "direction": spaces.Discrete(4),
                "image": spaces.Box(0, _IMAGE_HIGH, image.shape, np.uint8),
            }
        )

    def observation(self, observation: Any) -> dict[str, Any]:
        return {"direction": int(observation["direction"]), "image": observation["image"]}


class MiniGridWorld(ObservedGymnasiumEnv):
    """A MiniGrid or BabyAI environment as an rltops world (the module docstring)."""

    def __init__(self, env: gymnasium.Env[Any, Any], *, domain: Domain | None = None,
                 space_id: str | None = None) -> None:  # fmt: skip
        """``env``: a MiniGrid environment as ``gymnasium.make`` gives it."""
        super().__init__(
            _ViewAndHeading(env), labels, domain=domain, actions=ACTIONS, space_id=space_id
        )
        self._missions: dict[str, Mission] = {}

    @property
    def mission(self) -> str:
        """The mission text of the current episode."""
        return str(getattr(self.env.unwrapped, "mission", ""))

    def snapshot(self) -> Snapshot:
        """The current full state (what the labeller reads)."""
        return snapshot(self.env)

    def current_atoms(self) -> frozenset[Atom]:
        """The atoms of the current state."""
        return state_atoms(self.snapshot())

    def mission_goals(self) -> tuple[Goal, ...]:
        """The current mission as one goal per stage, its references resolved in this episode's
        layout (the mission's parse is cached per text)."""
        text = self.mission
        parsed = self._missions.get(text)
        if parsed is None:
            parsed = parse_mission(text)
            self._missions[text] = parsed
        snap = self.snapshot()
        return parsed.resolve(snap.objects, snap.agent, snap.direction)

    def lift(self, top: Top) -> Lift | None:
        """``top``'s place in a module lifted over colour (``dqn_lifted``): MiniGrid's
        dynamics ignore colours, so "go to the red key" and "go to the blue key" are one
        behaviour, each reading the view with its own colours first (:mod:`rltops.exec.lifting`);
        None for a TOP without a colour argument."""
        from minigrid.core.constants import COLOR_TO_IDX, OBJECT_TO_IDX

        colours = sorted(COLOR_TO_IDX, key=COLOR_TO_IDX.__getitem__)
        kinds = [OBJECT_TO_IDX[k] for k in sorted(_THINGS)]
        return colour_lift(
            top.schema, top.args, colours, channel=1, where_channel=0, where_values=kinds
        )

    def finish(self) -> None:
        """Say ``done`` (MiniGrid's action 6) where the mission is met but MiniGrid's episode
        goes on: the environments that reward only on ``done`` (GoToObject, GoToDoor)."""
        if not self.episode_over:
            self.step(ACTIONS.index("done"))


def _make(env_id: str, kwargs: dict[str, Any]) -> gymnasium.Env[Any, Any]:
    """``gymnasium.make`` of a MiniGrid or BabyAI id, MiniGrid's ids registered first."""
    try:
        if env_id not in gymnasium.registry:  # Gymnasium may have loaded MiniGrid's ids already
            import minigrid  # noqa: F401  - registers MiniGrid-* and BabyAI-* with Gymnasium
    except ImportError:
        raise UsageError(
            "environment minigrid needs the minigrid package: pip install 'rltops[minigrid]'"
        ) from None
    try:
        return gymnasium.make(env_id, **kwargs)
    except RltopsError:
        raise
    except Exception as exc:
        raise make_failed(env_id, kwargs, exc) from None


LAYOUT_PARAMETERS = (
    "layout", "mission", "observe", "max_steps", "agent_view_size", "see_through_walls",
)  # fmt: skip
"""What ``environment minigrid(layout = …)`` takes (``max_steps`` by default 10 × cells)."""

OBSERVE = ("view", "state")
"""``observe = …``: what the modules read — MiniGrid's egocentric view and heading (networks,
the default) or the whole state as one index (tables: :class:`MiniGridStateWorld`)."""

_VIEW_ONLY = ("agent_view_size", "see_through_walls")


def layout_env(
    layout: MiniGridLayout, mission: str, *, max_steps: int | None = None,
    agent_view_size: int = 7, see_through_walls: bool = False, render_mode: str | None = None,
) -> gymnasium.Env[Any, Any]:  # fmt: skip
    """A MiniGrid environment of a drawn layout and a mission (parsed here: a mission the
    grammar cannot read is an error now).  Every reset draws the same world; an episode
    ends with MiniGrid's reward ``1 − 0.9 · steps / max_steps`` when the mission's stages
    have held in order (or on the goal square, as MiniGrid's own), and is cut at
    ``max_steps``."""
    try:
        from minigrid.core.grid import Grid
        from minigrid.core.mission import MissionSpace
        from minigrid.core.world_object import Ball, Box, Door, Key, Lava, Wall
        from minigrid.core.world_object import Goal as GoalSquare
        from minigrid.minigrid_env import MiniGridEnv
    except ImportError:
        raise UsageError(
            "environment minigrid needs the minigrid package: pip install 'rltops[minigrid]'"
        ) from None
    parsed = parse_mission(mission)
    makers: dict[str, Any] = {
        "key": Key, "ball": Ball, "box": Box, "wall": Wall, "goal": GoalSquare, "lava": Lava,
    }  # fmt: skip

    def made(kind: str, colour: str) -> Any:
        return makers[kind]() if kind in ("goal", "lava") else makers[kind](colour)

    class LayoutEnv(MiniGridEnv):
        """The drawn world (``layout_env``)."""

        def __init__(self) -> None:
            self._stages: tuple[Goal, ...] = ()
            self._done = 0
            super().__init__(
                mission_space=MissionSpace(mission_func=lambda: mission),
                width=layout.width, height=layout.height,
                max_steps=max_steps if max_steps is not None else 10 * layout.width * layout.height,
                agent_view_size=agent_view_size, see_through_walls=see_through_walls,
                render_mode=render_mode,
            )  # fmt: skip

        def _gen_grid(self, width: int, height: int) -> None:
            self.grid = Grid(width, height)
            for (x, y), cell in layout.cells.items():
                obj: Any
                if cell.kind == "door":
                    obj = Door(cell.colour, is_open=cell.is_open, is_locked=cell.is_locked)
                elif cell.kind == "box" and cell.contains is not None:
                    obj = Box(cell.colour, contains=made(*cell.contains))
                else:
                    obj = made(cell.kind, cell.colour)
                self.grid.set(x, y, obj)
            self.agent_pos = layout.agent
            self.agent_dir = layout.heading
            self.mission = mission

        def reset(self, **kwargs: Any) -> Any:
            out = super().reset(**kwargs)
            snap = snapshot(self)
            self._stages, self._done = parsed.resolve(snap.objects, snap.agent, snap.direction), 0
            return out

        def step(self, action: Any) -> Any:
            obs, reward, terminated, truncated, info = super().step(action)
            if not terminated:
                atoms = state_atoms(snapshot(self))
                while self._done < len(self._stages) and condition_holds(
                    self._stages[self._done].condition, atoms
                ):
                    self._done += 1
                if self._done == len(self._stages):
                    terminated, reward = True, self._reward()
            return obs, reward, terminated, truncated, info

    return LayoutEnv()


def _observe(value: object) -> str:
    """``observe = "view" | "state"``, checked."""
    if value not in OBSERVE:
        raise UsageError(
            'minigrid observe must be "view" (the egocentric view and heading, for networks) '
            f'or "state" (the whole state as one index, for tables), not {value!r}'
        )
    return str(value)


def _layout_world(
    binding: Environment, domain: Domain, render_mode: str | None
) -> MiniGridWorld | MiniGridStateWorld:
    """``environment minigrid(layout = "path.txt", mission = "…", …)`` (the path from the
    domain's folder first)."""
    params = dict(binding.params)
    unknown = [k for k in params if k not in LAYOUT_PARAMETERS]
    if unknown:
        raise UsageError(
            f"minigrid with a layout has no parameter {unknown[0]!r} (parameters: "
            f"{', '.join(LAYOUT_PARAMETERS)}; id is for MiniGrid's own environments)"
        )
    observe = _observe(params.get("observe", "view"))
    if observe == "state":
        view = [k for k in _VIEW_ONLY if k in params]
        if view:
            raise UsageError(
                f'minigrid {view[0]} sets the egocentric view: observe = "state" reads the '
                "whole grid (leave it out, or observe the view)"
            )
    spec, mission = params.get("layout"), params.get("mission")
    if not isinstance(spec, str) or not spec:
        raise UsageError(
            'minigrid layout must be a file path in quotes: layout = "layouts/mine.txt"'
        )
    if not isinstance(mission, str) or not mission.strip():
        raise UsageError(
            'a drawn MiniGrid world needs its mission: mission = "pick up the purple ball"'
        )
    options: dict[str, Any] = {}
    for key, kind in (("max_steps", int), ("agent_view_size", int), ("see_through_walls", bool)):
        value = params.get(key)
        if value is not None:
            if not isinstance(value, kind) or (
                kind is int and (isinstance(value, bool) or value < 1)
            ):
                raise UsageError(
                    f"minigrid {key} must be {'a positive whole number' if kind is int else 'true or false'}, not {value!r}"
                )
            options[key] = value
    base = Path(domain.path).parent if Path(domain.path).is_file() else None
    try:
        layout = load_minigrid_layout(spec, base_dir=base)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    env = layout_env(layout, mission, render_mode=render_mode, **options)
    if observe == "state":
        return _state_world(env, layout, domain, layout.path, fixed_start=True)
    return MiniGridWorld(env, domain=domain, space_id=view_space_id(env))


# -- the fully observed world for tables: observe = "state" ----------------------------------------

_STATE_RESETS = (0, 1, 2)
"""The seeds a MiniGrid id is reset with to see whether it draws one layout (a table needs one)."""

MAX_TABLE_ROWS = 20_000_000
"""The most (state, ground TOP) pairs a fully observed world is built for: a table executor
keeps a row per state for every ground TOP of the domain — its Q-values and the schema's
tables (measured on domains/doorkey_tabular.tops, 1,800 states × 961 TOPs: 0.35 GB at the
peak, against 0.19 GB for the monolithic baseline's one module)."""


def grid_state(index: StateIndex, env: Any) -> GridState:
    """The state of a MiniGrid environment (``env`` may be wrapped) as ``index`` decodes it: its
    snapshot's agent, grid and carried thing, a drawn world's mission stages met."""
    snap = snapshot(env)
    stage = int(getattr(env.unwrapped, "_done", 0))
    return index.read(snap.agent, snap.direction, snap.cells, snap.carrying, stage)


def state_snapshot(index: StateIndex, state: GridState) -> Snapshot:
    """The full state a decoded index stands for (the layout's fixed grid and its changing
    parts), as :func:`snapshot` reads it from MiniGrid: what :func:`state_atoms` labels."""
    cells = dict(index.cells(state))
    held = index.carrying(state)
    carrying = None if held is None else (index.things[held].kind, index.things[held].colour)
    contents = None if held is None else index.held(state, held)
    objects = tuple(
        WorldObject(c.kind, c.colour, pos)
        for pos, c in sorted(cells.items(), key=lambda pc: (pc[0][1], pc[0][0]))
        if c.kind in _THINGS
    )
    return Snapshot(
        index.width, index.height, cells, state.agent, state.direction, carrying, objects,
        contents,
    )  # fmt: skip


class _StateObservation(gymnasium.ObservationWrapper[Any, Any, Any]):
    """MiniGrid's observation replaced by the index of its whole state (``Discrete``)."""

    def __init__(self, env: gymnasium.Env[Any, Any], index: StateIndex) -> None:
        super().__init__(env)
        self.index = index
        self.observation_space = spaces.Discrete(index.n_states)

    def observation(self, observation: Any) -> int:
        return self.index.encode(grid_state(self.index, self.env))


class _StateLabeller:
    """A state index → the atoms of the state it decodes to (none for an index no episode
    reaches)."""

    predicates = PREDICATES
    __name__ = "rltops.gym.minigrid:MiniGridStateWorld.decoded_atoms"

    def __init__(self, world: MiniGridStateWorld) -> None:
        self.world = world

    def __call__(self, observation: int) -> frozenset[Atom]:
        return self.world.decoded_atoms(int(observation))


class MiniGridStateWorld(GymnasiumEnv, SettableState, KnowsDistances):
    """A MiniGrid world whose layout is the same at every reset, fully observed: the
    observation is the index of its whole state (:mod:`rltops.gym.minigrid_state`), a
    :class:`~rltops.envs.TabularEnv` for tables (``observe = "state"``; docs/minigrid.md).

    The transition table is MiniGrid's dynamics on the decoded state, searched from the start
    (every index no episode reaches keeps every action in place and has no atoms); arriving
    on the goal square, in lava or with a drawn world's mission met ends the episode (every
    action then stays).  Executors on the table step no MiniGrid (nor its ``max_steps``:
    the step cap is theirs); ``step`` steps MiniGrid itself and reads the index back.  The
    labeller decodes an index and calls :func:`state_atoms`, once per state.
    """

    def __init__(
        self,
        env: gymnasium.Env[Any, Any],
        index: StateIndex,
        *,
        domain: Domain | None = None,
        stages: tuple[Goal, ...] = (),
        starts: tuple[GridState, ...] | None = None,
        space_id: str | None = None,
    ) -> None:
        """``env``: MiniGrid's environment of the layout ``index`` describes; ``stages``: a drawn
        world's mission (its episode ends when they have held in order); ``starts``: where
        MiniGrid's resets may put the agent (default: the layout's one start)."""
        self.index = index
        self.stages = stages
        self._grid_atoms: dict[int, frozenset[Atom]] = {}
        super().__init__(
            _StateObservation(env, index), _StateLabeller(self), domain=domain,
            predicates=PREDICATES, actions=ACTIONS,
            space_id=space_id or f"minigrid/state/{index.fingerprint()}",
        )  # fmt: skip
        self._features = index.features
        self._start_grid = starts if starts is not None else (index.start,)
        if len(stages) == 1 and any(
            condition_holds(stages[0].condition, self.grid_atoms(st)) for st in self._start_grid
        ):  # MiniGrid would end the episode at the first step: a start the table cannot tell
            raise UsageError(
                f"{index.name}: the mission ({' and '.join(map(str, stages[0].condition))}) "
                "already holds at the start: there is nothing to learn"
            )
        self._explored: Exploration = explore(
            index, self._start_grid, len(ACTIONS), self._progress if stages else None
        )
        self.terminal = self._explored.terminal
        """Whether arriving in each state ends MiniGrid's episode (every action then stays)."""
        self._start_ids = tuple(index.encode(st) for st in self._start_grid)
        self._starts: dict[tuple[Literal, ...] | None, tuple[int, ...]] = {}
        self._feature_table: np.ndarray | None = None
        self._off_table: int | None = None
        """The index set by :meth:`set_state` when no episode reaches it (no step from there)."""

    # -- labels -------------------------------------------------------------------------------

    def grid_atoms(self, state: GridState) -> frozenset[Atom]:
        """The atoms of a decoded state (they do not depend on the mission's stage), cached."""
        key = self.index.encode(GridState(state.agent, state.direction, state.doors, state.places))
        got = self._grid_atoms.get(key)
        if got is None:
            got = self._grid_atoms[key] = state_atoms(state_snapshot(self.index, state))
        return got

    def decoded_atoms(self, state: int) -> frozenset[Atom]:
        """The atoms of state index ``state``: decoded and labelled if an episode reaches it,
        none otherwise (an agent inside a wall, two things on one cell, …)."""
        if not self._explored.reached[state]:
            return frozenset()
        return self.grid_atoms(self.index.decode(state))

    def _progress(self, state: GridState) -> tuple[GridState, bool]:
        """A drawn world's mission after a step, as its episode counts it: the stages that now
        hold in order, and whether the last one does (the episode ends)."""
        stage, atoms = state.stage, self.grid_atoms(state)
        while stage < len(self.stages) and condition_holds(self.stages[stage].condition, atoms):
            stage += 1
        if stage == len(self.stages):
            return GridState(state.agent, state.direction, state.doors, state.places,
                             stage - 1), True  # fmt: skip
        return GridState(state.agent, state.direction, state.doors, state.places, stage), False

    # -- features -----------------------------------------------------------------------------

    def feature_table(self) -> np.ndarray:
        """Every state's value of every feature (``carrying`` read off the things' places)."""
        if self._feature_table is None:
            self._feature_table = self.index.feature_table()
        return self._feature_table

    # -- the TabularEnv members -----------------------------------------------------------------

    @property
    def next_state(self) -> np.ndarray:
        """``next_state[s * 7 + a]``: MiniGrid's dynamics on the decoded state."""
        return self._explored.next_state

    @property
    def reachable(self) -> tuple[int, ...]:
        """The states an episode can reach, the starts first, in breadth-first order."""
        return self._explored.order

    def start_states(self, avoid: Sequence[Literal] | None = None) -> tuple[int, ...]:
        """The states MiniGrid's reset can start in, where ``avoid`` does not hold."""
        key = None if avoid is None else tuple(avoid)
        got = self._starts.get(key)
        if got is None:
            got = tuple(
                s for s in self._start_ids
                if key is None or not condition_holds(key, self.state_atoms(s), self._facts)
            )  # fmt: skip
            if not got:
                text = " and ".join(map(str, key or ())) or "true"
                raise UsageError(
                    f"{self.index.name}: {text} holds at every start: no start outside it"
                )
            self._starts[key] = got
        return got

    def reset(self, seed: Seed = None, *, avoid: Sequence[Literal] | None = None) -> Any:
        """Reset MiniGrid (seeded from our generator); a start where ``avoid`` holds is refused at
        once when every start is one (a fixed layout's start is the same at every reset)."""
        if avoid is not None:
            self.start_states(tuple(avoid))  # refused here if no start is outside it
        obs = super().reset(seed, avoid=avoid)
        self._off_table = None
        if not self._explored.reached[int(obs)]:
            raise UsageError(
                f"{self.index.name}: MiniGrid's reset started in state {int(obs)}, which the "
                "table does not have (its starts differ from the layout's)"
            )
        return obs

    def set_state(self, state: int) -> int:
        """Put MiniGrid in ``state``: its grid, the agent, what it carries and the mission's
        stage, as the index decodes them.  An index no episode reaches is written as far as
        MiniGrid can hold it (for its picture, or an evaluation over every index), and the
        world refuses to step from it."""
        if not 0 <= state < self.n_states:
            raise UsageError(f"state {state} is not in range(0, {self.n_states})")
        if not self._started:
            self.reset()
        _put(self.env.unwrapped, self.index, self.index.decode(state))
        self.terminated = self.truncated = False
        self.steps = 0
        self._off_table = None if self._explored.reached[state] else state
        return state

    def step(self, action: int) -> Any:
        """Step MiniGrid and read the index back; refused from an index no episode reaches."""
        if self._off_table is not None:
            raise UsageError(
                f"state {self._off_table} is not one an episode of {self.index.name} reaches: "
                "reset, or set a state it reaches, before stepping"
            )
        return super().step(action)

    def distances_to(self, targets: Iterable[int]) -> list[int]:
        """Fewest actions from every state to any target, never through one that ends the
        episode: the optimum greedy paths are measured against."""
        return distances(self._explored, len(ACTIONS), targets)

    def __repr__(self) -> str:
        return (
            f"MiniGridStateWorld({self.index.name}: {self.n_states:,} states, "
            f"{len(self.reachable):,} reachable)"
        )


def _put(raw: Any, index: StateIndex, state: GridState) -> None:
    """Write a decoded state into MiniGrid's environment: the things re-made on their cells
    (a box with what it still holds), each door's state, the agent, the carried thing."""
    from minigrid.core.world_object import Ball, Box, Key

    makers: dict[str, Any] = {"key": Key, "ball": Ball, "box": Box}

    def made(kind: str, colour: str, contains: tuple[str, str] | None) -> Any:
        obj = makers[kind](colour)
        if contains is not None:
            obj.contains = makers[contains[0]](contains[1])
        return obj

    grid = raw.grid
    cells = index.cells(state)
    for pos in index.places:
        grid.set(*pos, None)
    for pos, _colour, _locked in index.doors:
        door, cell = grid.get(*pos), cells[pos]
        door.is_open, door.is_locked = cell.is_open, cell.is_locked
    for pos, cell in cells.items():
        if cell.kind in MOVABLE:
            obj = made(cell.kind, cell.colour, cell.contains)
            obj.cur_pos = np.array(pos)
            grid.set(*pos, obj)
    held = index.carrying(state)
    raw.carrying = None
    if held is not None:
        thing = index.things[held]
        raw.carrying = made(thing.kind, thing.colour, index.held(state, held))
        raw.carrying.cur_pos = np.array([-1, -1])
    raw.agent_pos = state.agent
    raw.agent_dir = state.direction
    raw.step_count = 0
    if hasattr(raw, "_done"):
        raw._done = state.stage


def state_world(
    layout: MiniGridLayout, mission: str, *, domain: Domain | None = None,
    max_steps: int | None = None, render_mode: str | None = None,
) -> MiniGridStateWorld:  # fmt: skip
    """The fully observed world of a drawn layout and its mission (``environment minigrid(layout
    = …, mission = …, observe = "state")`` without a ``.tops`` file): :func:`layout_env`'s
    MiniGrid seen as one state index.  With a ``domain``, an index too large for its ground
    TOPs' tables is refused."""
    env = layout_env(layout, mission, max_steps=max_steps, render_mode=render_mode)
    return _state_world(env, layout, domain, layout.path, fixed_start=True)


def _state_world(
    env: gymnasium.Env[Any, Any],
    layout: MiniGridLayout,
    domain: Domain | None,
    name: str,
    *,
    fixed_start: bool,
) -> MiniGridStateWorld:
    """The fully observed world of a layout MiniGrid draws at every reset (its mission's
    stages read from a reset of ``env``); ``fixed_start`` false: MiniGrid's reset puts the
    agent on any free cell, facing any way."""
    env.reset(seed=0)
    stages = tuple(getattr(env.unwrapped, "_stages", ()))
    index = StateIndex(layout, stages=len(stages), name=name)
    rows = index.n_states * len(domain.tops) if domain is not None else 0
    if domain is not None and rows > MAX_TABLE_ROWS:
        raise UsageError(
            f"{name}: {index.n_states:,} states × the {len(domain.tops):,} ground TOPs of "
            f"{domain.name} = {rows:,} table rows, more than the {MAX_TABLE_ROWS:,} a fully "
            "observed world is built for (a table executor keeps a row per state for every "
            "ground TOP): draw a smaller world, or learn it with --learner dqn "
            '(observe = "view")'
        )
    starts = None
    if not fixed_start:
        free = set(index.places) - {p for p, c in layout.cells.items() if c.kind in MOVABLE}
        starts = tuple(
            GridState(pos, d, index.start.doors, index.start.places)
            for pos in index.places
            if pos in free
            for d in range(4)
        )
    return MiniGridStateWorld(env, index, domain=domain, stages=stages, starts=starts)


def _id_state_world(
    env: gymnasium.Env[Any, Any], env_id: str, domain: Domain
) -> MiniGridStateWorld:
    """``environment minigrid(id = …, observe = "state")``: only an id that draws the same grid
    at every reset (its agent may start anywhere free) and keeps MiniGrid's own step."""
    from minigrid.minigrid_env import MiniGridEnv

    seen = []
    for seed in _STATE_RESETS:
        try:
            env.reset(seed=seed)
        except RltopsError:
            raise
        except Exception as exc:
            raise UsageError(f"{env_id}: reset failed: {type(exc).__name__}: {exc}") from None
        snap = snapshot(env)
        seen.append((snap, snap.agent, snap.direction))
    first = seen[0][0]
    if any(snap.cells != first.cells for snap, _a, _d in seen[1:]):
        raise UsageError(
            f"{env_id} draws a new layout at every reset: a table needs one layout; learn it "
            'with --learner dqn (observe = "view")'
        )
    own = type(env.unwrapped).step
    if own is not MiniGridEnv.step:
        raise UsageError(
            f"{env_id} steps by rules of its own ({own.__qualname__}): a table knows MiniGrid's "
            'own dynamics only; learn it with --learner dqn (observe = "view")'
        )
    layout = MiniGridLayout(
        first.width, first.height, dict(first.cells), first.agent, first.direction, env_id
    )
    fixed = all((a, d) == (first.agent, first.direction) for _s, a, d in seen)
    return _state_world(env, layout, domain, env_id, fixed_start=fixed)


def view_space_id(env: gymnasium.Env[Any, Any]) -> str:
    """The state space a MiniGrid world's modules learn over: the egocentric view (its size,
    whether walls hide what lies behind them) and the heading, the same for every id and
    drawn layout seen that way, so modules learnt in one world load into another."""
    world = env.unwrapped
    view = [
        int(getattr(world, "agent_view_size", 7)),
        bool(getattr(world, "see_through_walls", False)),
    ]
    desc = json.dumps(["egocentric image + heading", *view])
    return f"minigrid/view/{hashlib.sha256(desc.encode()).hexdigest()[:12]}"


def from_binding(
    binding: Environment, domain: Domain, *, render_mode: str | None = None
) -> MiniGridWorld | MiniGridStateWorld:
    """Build ``environment minigrid(id = "MiniGrid-…-v0", …)``: every key but ``id`` and
    ``observe`` goes to ``gymnasium.make`` (``max_steps = 100``, ``agent_view_size = 5``, …);
    or a drawn world, ``environment minigrid(layout = "layouts/parcel.txt", mission = "…")``
    (:mod:`rltops.gym.minigrid_layout`).  ``observe = "state"``: the fully observed world
    for tables (:class:`MiniGridStateWorld`)."""
    params = dict(binding.params)
    env_id = params.pop("id", None)
    try:
        if "layout" in params:
            if env_id is not None:
                raise UsageError("minigrid takes an id or a layout, not both")
            return _layout_world(binding, domain, render_mode)
        observe = _observe(params.pop("observe", "view"))
        if not isinstance(env_id, str) or not env_id:
            raise UsageError('minigrid needs id = "MiniGrid-…-v0" (or a BabyAI-… id)')
        made = params if render_mode is None else {**params, "render_mode": render_mode}
        env = _make(env_id, made)
        if not hasattr(env.unwrapped, "grid") or not hasattr(env.unwrapped, "mission"):
            raise UsageError(f"{env_id} is not a MiniGrid environment (no grid, no mission)")
        if observe == "state":
            return _id_state_world(env, env_id, domain)
        return MiniGridWorld(env, domain=domain, space_id=view_space_id(env))
    except UsageError as exc:
        raise binding_error(binding, str(exc)) from None
