"""The labeller of Gymnasium's ``MountainCar-v0`` on raw observations: the car's energy atoms.

The same atoms as rltops's own Mountain Car (:mod:`rltops.envs.mountain_car`),
read off each actual observation ``(position, velocity)``: ``swinging`` and
``charged`` when the car's mechanical energy reaches 0.35 and 0.9 of the climb
from the valley floor to the goal's height, ``at_goal`` at position ≥ 0.5.
``domains/mountain_car_gym.tops`` names it::

    environment gymnasium(id = "MountainCar-v0", labeller = "rltops.gym.mountain_car:labels",
                          continuous = true, max_episode_steps = 0)
"""

from __future__ import annotations

from typing import Any

from rltops.envs.mountain_car import GOAL_POSITION, energy_fraction
from rltops.model import Atom

__all__ = ["CHARGED", "SWINGING", "labels"]

SWINGING = 0.35
"""The energy fraction at which ``swinging`` holds (as the native world's default)."""
CHARGED = 0.9
"""The energy fraction at which ``charged`` holds."""

_AT_GOAL, _SWINGING, _CHARGED = Atom("at_goal"), Atom("swinging"), Atom("charged")


def labels(observation: Any) -> list[Atom]:
    """The atoms of one raw observation ``(position, velocity)``."""
    x, v = float(observation[0]), float(observation[1])
    out = []
    if x >= GOAL_POSITION:
        out.append(_AT_GOAL)
    e = energy_fraction(x, v)
    if e >= SWINGING:
        out.append(_SWINGING)
    if e >= CHARGED:
        out.append(_CHARGED)
    return out


labels.predicates = frozenset({"at_goal", "swinging", "charged"})  # type: ignore[attr-defined]
