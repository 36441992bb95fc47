"""The PyBullet hexapod: a six-legged robot that learns to walk to a beacon (paper, section 5).

Pure modules (no pybullet): :mod:`.spec` (the robot's description),
:mod:`.urdf` (the URDF generator), :mod:`.gait` (primitives → joint targets),
:mod:`.task` (beacons, bins, the labeller, the continuous mode's real features).
:mod:`.sim` is the only module that imports pybullet; :mod:`.env` (the
environments: :class:`HexapodEnv` with bins, :class:`ContinuousHexapodEnv` without)
uses it and is imported here only on first use, so ``import rltops.envs.hexapod``
works without pybullet installed.  Greedy evaluation lives with the executor (:mod:`rltops.exec.evaluate`),
the greedy runner with the CLI (:mod:`rltops.cli.hexapod_run`).
"""

from __future__ import annotations

import importlib.util
from typing import TYPE_CHECKING, Any

from rltops.envs.hexapod.gait import GAIT_PRIMITIVES, LEG_MOVES, GaitParams, LegConfig
from rltops.envs.hexapod.spec import LEGS, TRIPOD_A, TRIPOD_B, HexapodSpec
from rltops.envs.hexapod.task import BeaconTask, Bins
from rltops.envs.hexapod.urdf import joint_names, urdf_text

if TYPE_CHECKING:
    from rltops.envs.hexapod.env import (
        ContinuousHexapodEnv,
        HexapodEnv,
        HexapodObs,
        HexapodWorld,
        from_binding,
    )

__all__ = [
    "GAIT_PRIMITIVES",
    "LEGS",
    "LEG_MOVES",
    "TRIPOD_A",
    "TRIPOD_B",
    "BeaconTask",
    "Bins",
    "ContinuousHexapodEnv",
    "GaitParams",
    "HexapodEnv",
    "HexapodObs",
    "HexapodSpec",
    "HexapodWorld",
    "LegConfig",
    "from_binding",
    "joint_names",
    "pybullet_available",
    "urdf_text",
]

_LAZY = {"ContinuousHexapodEnv", "HexapodEnv", "HexapodObs", "HexapodWorld", "from_binding"}


def pybullet_available() -> bool:
    """Whether the ``hexapod`` extra (pybullet) is installed."""
    return importlib.util.find_spec("pybullet") is not None


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from rltops.envs.hexapod import env

        return getattr(env, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
