"""The labeller of Gymnasium's ``MountainCar-v0`` on raw observations: the car's energy atoms.

The same atoms as rltops's own Mountain Car (:mod:`rltops.envs.mountain_car`,
whose :func:`~rltops.envs.mountain_car.energy_atoms` it calls), read off each
actual observation ``(position, velocity)``: ``swinging`` and ``charged`` when
the car's mechanical energy reaches 0.35 and 0.9 of the climb from the valley
floor to the goal's height, ``at_goal`` at position ≥ 0.5.
``domains/mountain_car_gym.tops`` names it::

    environment gymnasium(id = "MountainCar-v0", labeller = "rltops.gym.mountain_car:labels",
                          continuous = true, max_episode_steps = 0)
"""

from __future__ import annotations

from typing import Any

from rltops.envs.mountain_car import ATOMS, energy_atoms
from rltops.model import Atom

__all__ = ["labels"]


def labels(observation: Any) -> frozenset[Atom]:
    """The atoms of one raw observation ``(position, velocity)``, at the default energy levels."""
    return energy_atoms(observation)


labels.predicates = frozenset(a.predicate for a in ATOMS)  # type: ignore[attr-defined]
