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

The agent's *region* is the set of cells it can get to from its own: empty cells, floor, the
goal square, keys, balls and boxes (which it can carry out of its way) and doors that are open
or closed but not locked (a "go to" opens those on its way); walls, lava and locked doors bound
it.  A thing is *reachable* when it is in the region or borders it; a door is *blocked* when an
item lies next to it on the region's side.
"""

from __future__ import annotations

import hashlib
import json
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from rltops.envs.binding import binding_error
from rltops.errors import RltopsError, UsageError
from rltops.exec.lifting import Lift, colour_lift
from rltops.gym.environment import ObservedGymnasiumEnv, make_failed
from rltops.gym.minigrid_layout import MiniGridLayout, load_minigrid_layout
from rltops.gym.missions import HEADINGS, Mission, WorldObject, parse_mission
from rltops.model import Atom, Domain, Environment, Goal, Top, condition_holds

__all__ = [
    "ACTIONS",
    "LAYOUT_PARAMETERS",
    "PREDICATES",
    "Cell",
    "MiniGridWorld",
    "Snapshot",
    "from_binding",
    "labels",
    "layout_env",
    "snapshot",
    "state_atoms",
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


@dataclass(frozen=True)
class Cell:
    """One grid object as the labeller sees it."""

    kind: str
    colour: str
    is_open: bool = False
    is_locked: bool = False
    contains: tuple[str, str] | None = None
    """A box's contents, (kind, colour)."""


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
    ax, ay = (int(v) for v in raw.agent_pos)
    return Snapshot(
        int(grid.width), int(grid.height), cells, (ax, ay), int(raw.agent_dir), carrying,
        tuple(objects),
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


def state_atoms(snap: Snapshot) -> frozenset[Atom]:
    """The atoms of ``domains/minigrid.tops`` that hold in a MiniGrid state."""
    atoms: set[Atom] = set()
    cells = snap.cells
    if snap.carrying is None:
        atoms.add(Atom("handempty"))
    elif snap.carrying[0] in _ITEMS:
        atoms.add(Atom("holding", snap.carrying))
    front = cells.get(snap.front)
    if front is not None and front.kind in _THINGS:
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
    reach = {(c.kind, c.colour) for p, c in cells.items() if c.kind in _THINGS and p in near}
    atoms.update(Atom("reachable", kc) for kc in reach)
    locked_doors = []
    for p, c in cells.items():
        if c.kind == "door":
            if c.is_open:
                atoms.add(Atom("open", (c.colour,)))
            if c.is_locked:
                atoms.add(Atom("locked", (c.colour,)))
                if p in near:
                    locked_doors.append((p, c.colour))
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


LAYOUT_PARAMETERS = ("layout", "mission", "max_steps", "agent_view_size", "see_through_walls")
"""What ``environment minigrid(layout = …)`` takes (``max_steps`` by default 10 × cells)."""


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


def _layout_world(binding: Environment, domain: Domain, render_mode: str | None) -> MiniGridWorld:
    """``environment minigrid(layout = "path.txt", mission = "…", …)`` (the path from the
    domain's folder first)."""
    params = dict(binding.params)
    unknown = [k for k in params if k not in LAYOUT_PARAMETERS]
    if unknown:
        raise UsageError(
            f"minigrid with a layout has no parameter {unknown[0]!r} (parameters: "
            f"{', '.join(LAYOUT_PARAMETERS)}; id is for MiniGrid's own environments)"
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
    return MiniGridWorld(env, domain=domain, space_id=view_space_id(env))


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
) -> MiniGridWorld:
    """Build ``environment minigrid(id = "MiniGrid-…-v0", …)``: every key but ``id`` goes to
    ``gymnasium.make`` (``max_steps = 100``, ``agent_view_size = 5``, …); or a drawn world,
    ``environment minigrid(layout = "layouts/parcel.txt", mission = "…")``
    (:mod:`rltops.gym.minigrid_layout`)."""
    params = dict(binding.params)
    env_id = params.pop("id", None)
    try:
        if "layout" in params:
            if env_id is not None:
                raise UsageError("minigrid takes an id or a layout, not both")
            return _layout_world(binding, domain, render_mode)
        if not isinstance(env_id, str) or not env_id:
            raise UsageError('minigrid needs id = "MiniGrid-…-v0" (or a BabyAI-… id)')
        made = params if render_mode is None else {**params, "render_mode": render_mode}
        env = _make(env_id, made)
        if not hasattr(env.unwrapped, "grid") or not hasattr(env.unwrapped, "mission"):
            raise UsageError(f"{env_id} is not a MiniGrid environment (no grid, no mission)")
        return MiniGridWorld(env, domain=domain, space_id=view_space_id(env))
    except UsageError as exc:
        raise binding_error(binding, str(exc)) from None
