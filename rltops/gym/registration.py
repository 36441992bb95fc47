"""Every shipped rltops environment as a registered Gymnasium environment.

``import rltops.gym`` registers them (or name the module in the id:
``gymnasium.make("rltops.gym:rltops/FiveRooms-v0")``):

``rltops/FiveRooms-v0``
    the paper's five-room gridworld (``domains/five_rooms.tops``): by default
    the goal ``room4`` as a :class:`~rltops.gym.GoalEnv`; ``goal="room3"`` for
    the other goal, ``top="go24"`` (any TOP of Table 1) for one behaviour as a
    :class:`~rltops.gym.TopEnv`; ``layout=`` another layout.  Episodes are
    truncated after 1,000 steps (``max_episode_steps`` to change it).

``rltops/FiveRoomsView-v0``
    the same world observed through the 7 × 7 window around the agent
    (``domains/five_rooms_view.tops``: observations ``Box(0, 1, (7, 7, 6), uint8)``,
    a :class:`~rltops.envs.LocalView`), the room atoms read from the agent's true
    cell: ``view=`` another odd window, ``goal=``/``top=``/``layout=`` as above, the
    same 1,000-step limit.  The flat agents of ``benchmarks/deep.py`` learn here.

``rltops/Hexapod-v0``
    the PyBullet hexapod walking to a beacon (``domains/hexapod.tops``, the
    ``hexapod`` extra): the goal ``at_beacon`` by default, ``goal=``/``top=`` as
    above, ``domain=`` another ``.tops`` file with a hexapod environment line.
    200 primitives (gait cycles) per episode.
"""

from __future__ import annotations

from typing import Any

import gymnasium

from rltops.envs import Gridworld, LocalView
from rltops.errors import UsageError
from rltops.gym.top_env import GoalEnv, TopEnv
from rltops.model import Domain
from rltops.resources import shipped_domain

__all__ = [
    "ENV_IDS",
    "FIVE_ROOMS_TOPS",
    "five_rooms_domain",
    "make_five_rooms",
    "make_five_rooms_view",
    "make_hexapod",
    "register_envs",
]

FIVE_ROOMS_TOPS = """\
domain five_rooms
type Room = {0, 1, 2, 3, 4}
predicate room(r: Room) exclusive
top go02 pre room(0) post room(2)
top go20 pre room(2) post room(0)
top go12 pre room(1) post room(2)
top go21 pre room(2) post room(1)
top go32 pre room(3) post room(2)
top go23 pre room(2) post room(3)
top go42 pre room(4) post room(2)
top go24 pre room(2) post room(4)
goal room4 = room(4)
goal room3 = room(3)
environment gridworld(layout = "five_rooms")
"""
"""``domains/five_rooms.tops`` (Table 1 of the paper), kept in the package."""

ENV_IDS: tuple[str, ...] = ("rltops/FiveRooms-v0", "rltops/FiveRoomsView-v0", "rltops/Hexapod-v0")
"""The ids :func:`register_envs` registers (the hexapod's needs pybullet when it is made:
``gymnasium.make`` then says so, with the install command)."""


def five_rooms_domain() -> Domain:
    """The bundled five-rooms domain, parsed from :data:`FIVE_ROOMS_TOPS`."""
    import rltops

    return rltops.loads(FIVE_ROOMS_TOPS, name="<rltops>/five_rooms.tops")


def make_five_rooms(
    goal: str | None = None,
    top: str | None = None,
    layout: str = "five_rooms",
    render_mode: str | None = None,
) -> GoalEnv | TopEnv:
    """The entry point of ``rltops/FiveRooms-v0``: a goal (default ``room4``) or one TOP."""
    domain = five_rooms_domain()
    env = Gridworld(layout)
    if top is not None:
        if goal is not None:
            raise UsageError("give a goal or a top, not both")
        return TopEnv(domain, top, env, render_mode=render_mode)
    return GoalEnv(domain, goal or "room4", env, render_mode=render_mode)


def make_five_rooms_view(
    goal: str | None = None,
    top: str | None = None,
    layout: str = "five_rooms",
    view: int = 7,
    render_mode: str | None = None,
) -> GoalEnv | TopEnv:
    """The entry point of ``rltops/FiveRoomsView-v0``: the local view's goal or one TOP."""
    domain = five_rooms_domain()
    env: Any = LocalView(layout, view=view)
    if top is not None:
        if goal is not None:
            raise UsageError("give a goal or a top, not both")
        return TopEnv(domain, top, env, render_mode=render_mode)
    return GoalEnv(domain, goal or "room4", env, render_mode=render_mode)


def _task(domain: Domain, goal: str | None, top: str | None, render_mode: str | None) -> Any:
    if top is not None:
        if goal is not None:
            raise UsageError("give a goal or a top, not both")
        return TopEnv(domain, top, render_mode=render_mode)
    return GoalEnv(domain, goal, render_mode=render_mode)


def make_hexapod(
    domain: str | None = None,
    goal: str | None = None,
    top: str | None = None,
    render_mode: str | None = None,
) -> GoalEnv | TopEnv:
    """The entry point of ``rltops/Hexapod-v0``: ``domains/hexapod.tops`` (or ``domain``)."""
    import rltops

    if domain is None:
        domain = str(shipped_domain("hexapod"))  # packaged, found without a source checkout
    return _task(rltops.load(domain), goal, top, render_mode)  # type: ignore[no-any-return]


def register_envs() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (again: no-op)."""
    registry: dict[str, Any] = gymnasium.registry
    if "rltops/FiveRooms-v0" not in registry:
        gymnasium.register(
            id="rltops/FiveRooms-v0",
            entry_point="rltops.gym.registration:make_five_rooms",
            max_episode_steps=1000,
        )
    if "rltops/FiveRoomsView-v0" not in registry:
        gymnasium.register(
            id="rltops/FiveRoomsView-v0",
            entry_point="rltops.gym.registration:make_five_rooms_view",
            max_episode_steps=1000,
        )
    if "rltops/Hexapod-v0" not in registry:
        gymnasium.register(
            id="rltops/Hexapod-v0",
            entry_point="rltops.gym.registration:make_hexapod",
            max_episode_steps=200,
        )
