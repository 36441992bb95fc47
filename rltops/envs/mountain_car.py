"""Mountain Car (Moore 1990; Sutton & Barto's Example 10.1) simulated in numpy, with energy atoms.

The dynamics are Gymnasium's ``MountainCar-v0`` step for step (float64, the
same clipping and the inelastic left wall), without its 200-step time limit, as
in Sutton & Barto: ``v ← clip(v + 0.001 (a − 1) − 0.0025 cos 3x, ±0.07)``,
``x ← clip(x + v, −1.2, 0.6)``; the car starts at rest at ``x ~ U[−0.6, −0.4)``
and the episode ends at ``x ≥ 0.5``.  Actions: push left, coast, push right.

The high-level state is read off the car's mechanical energy ``E = v²/2 +
(0.0025/3) sin 3x`` (the potential whose slope is the gravity term), as a
fraction ``e`` of the climb from the valley floor to the goal's height:

* ``swinging`` — ``e ≥ swinging`` (default 0.35): the car has been rocked;
* ``charged`` — ``e ≥ charged`` (default 0.9): enough energy to reach the goal;
* ``at_goal`` — ``x ≥ 0.5``.

This is the decomposition a person explains Mountain Car with — rock to gain
energy, then drive over the top — and ``domains/mountain_car.tops`` plans it.
The step, label and feature functions are plain Python over a numpy state, so
the compiled engine runs them inside its trial loop (:meth:`MountainCar.kernel_world`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rltops.envs.base import Seed
from rltops.envs.binding import binding_error
from rltops.envs.features import TILING_KEYS, RealFeature
from rltops.model import Atom, Domain, Environment, Literal

__all__ = [
    "ACTIONS",
    "ATOMS",
    "CHARGED",
    "FEATURES",
    "SWINGING",
    "KernelWorld",
    "MountainCar",
    "energy_atoms",
    "energy_fraction",
    "from_binding",
    "mc_label",
    "mc_step",
    "mc_values",
]

ACTIONS = ("push_left", "coast", "push_right")
FEATURES = (
    RealFeature("position", -1.2, 0.6, 8),
    RealFeature("velocity", -0.07, 0.07, 8),
)
"""Sutton & Barto's tiling: eight tiles across each of position and velocity."""

ATOMS = (Atom("at_goal"), Atom("swinging"), Atom("charged"))
"""The atoms a label reports, bit ``i`` of :func:`mc_label`'s mask for ``ATOMS[i]``."""

SWINGING = 0.35
"""Default energy fraction at which ``swinging`` holds."""
CHARGED = 0.9
"""Default energy fraction at which ``charged`` holds."""

MIN_POSITION = -1.2
MAX_POSITION = 0.6
MAX_SPEED = 0.07
GOAL_POSITION = 0.5
FORCE = 0.001
GRAVITY = 0.0025
_U_FLOOR = -GRAVITY / 3.0  # the potential at the valley floor, x = −π/6
_U_GOAL = GRAVITY / 3.0 * math.sin(3.0 * GOAL_POSITION)


def energy_fraction(position: float, velocity: float) -> float:
    """The car's energy as a fraction of the climb from the valley floor (0) to the goal (1)."""
    e = 0.5 * velocity * velocity + GRAVITY / 3.0 * math.sin(3.0 * position)
    return (e - _U_FLOOR) / (_U_GOAL - _U_FLOOR)


def mc_step(state: Any, action: int) -> int:
    """One step of ``state = [x, v, swinging, charged]`` in place; 1 when the episode ends."""
    # Gymnasium's order of operations: v += (a − 1) F + cos(3x) (−G), the sum first
    v = state[1] + ((action - 1) * FORCE + math.cos(3.0 * state[0]) * (-GRAVITY))
    if v > MAX_SPEED:
        v = MAX_SPEED
    elif v < -MAX_SPEED:
        v = -MAX_SPEED
    x = state[0] + v
    if x > MAX_POSITION:
        x = MAX_POSITION
    elif x < MIN_POSITION:
        x = MIN_POSITION
    if x == MIN_POSITION and v < 0.0:
        v = 0.0
    state[0] = x
    state[1] = v
    return 1 if x >= GOAL_POSITION else 0


def mc_label(state: Any) -> int:
    """The atoms that hold, as a mask over :data:`ATOMS` (thresholds ``state[2]``, ``state[3]``)."""
    mask = 0
    if state[0] >= GOAL_POSITION:
        mask |= 1
    e = energy_fraction(state[0], state[1])
    if e >= state[2]:
        mask |= 2
    if e >= state[3]:
        mask |= 4
    return mask


def mc_values(state: Any, out: Any) -> None:
    """The features: position and velocity."""
    out[0] = state[0]
    out[1] = state[1]


def energy_atoms(
    observation: Any, swinging: float = SWINGING, charged: float = CHARGED
) -> frozenset[Atom]:
    """The atoms of one observation ``(x, v)`` at the given energy levels (:func:`mc_label`)."""
    probe = np.array([observation[0], observation[1], swinging, charged], dtype=np.float64)
    mask = mc_label(probe)
    return frozenset(a for i, a in enumerate(ATOMS) if mask >> i & 1)


@dataclass(frozen=True)
class KernelWorld:
    """A world the compiled trial loop can run itself: its state and three plain functions."""

    state: np.ndarray
    step: Any
    label: Any
    values: Any
    atoms: tuple[Atom, ...]
    """Bit ``i`` of ``label``'s mask is ``atoms[i]``."""
    helpers: tuple[Any, ...] = ()
    """Plain functions the three call, compiled with them."""


class MountainCar:
    """Mountain Car as a :class:`~rltops.envs.base.ContinuousEnv`; observations are ``(x, v)``."""

    def __init__(
        self,
        *,
        swinging: float = SWINGING,
        charged: float = CHARGED,
        features: Sequence[RealFeature] = FEATURES,
    ) -> None:
        if not 0.0 < swinging < charged:
            raise ValueError(
                f"energy levels need 0 < swinging < charged, not {swinging} and {charged}"
            )
        self.state = np.array([-0.5, 0.0, swinging, charged], dtype=np.float64)
        self._features = tuple(features)
        self.swinging = swinging
        self.charged = charged

    @property
    def actions(self) -> tuple[str, ...]:
        """Push left, coast, push right."""
        return ACTIONS

    @property
    def predicates(self) -> frozenset[str]:
        """The energy atoms and the goal."""
        return frozenset(a.predicate for a in ATOMS)

    @property
    def state_space_id(self) -> str:
        """The dynamics and the features' ranges (the energy levels are the labeller's)."""
        dims = ",".join(f"{f.name}[{f.low!r},{f.high!r}]" for f in self._features)
        return f"mountain-car:v1:{dims}"

    @property
    def real_features(self) -> tuple[RealFeature, ...]:
        """Position and velocity, with Sutton & Barto's ranges."""
        return self._features

    def reset(self, seed: Seed = None, *, avoid: Sequence[Literal] | None = None) -> np.ndarray:
        """At rest at a position drawn from U[−0.6, −0.4) (never at the goal, never charged)."""
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self.state[0] = rng.uniform(-0.6, -0.4)
        self.state[1] = 0.0
        return self.state[:2].copy()

    def step(self, action: int) -> np.ndarray:
        """Apply one action; the new ``(x, v)``."""
        mc_step(self.state, action)
        return self.state[:2].copy()

    @property
    def terminated(self) -> bool:
        """Whether the last step ended the episode at the goal (Gymnasium's ``terminated``)."""
        return bool(self.state[0] >= GOAL_POSITION)

    @property
    def episode_over(self) -> bool:
        """Whether the car is at the goal: Mountain Car has no time limit."""
        return self.terminated

    def feature_values(self, observation: np.ndarray) -> np.ndarray:
        """``(x, v)`` as float64."""
        return np.asarray(observation, dtype=np.float64)[:2]

    def atoms(self, observation: np.ndarray) -> frozenset[Atom]:
        """The energy atoms of this very ``(x, v)``."""
        return energy_atoms(observation, self.swinging, self.charged)

    def kernel_world(self) -> KernelWorld:
        """The state and functions the compiled loop runs on (the same as :meth:`step`'s)."""
        return KernelWorld(self.state, mc_step, mc_label, mc_values, ATOMS, (energy_fraction,))

    def render_text(self) -> str:
        """One line: where the car is and how fast it goes."""
        x, v = self.state[0], self.state[1]
        return f"x = {x:+.4f}, v = {v:+.5f}, energy {energy_fraction(x, v):.2f}"

    def __repr__(self) -> str:
        return f"MountainCar(swinging={self.swinging}, charged={self.charged})"


def from_binding(binding: Environment, domain: Domain) -> MountainCar:
    """The world a domain's ``environment mountain_car(...)`` line describes."""
    params = dict(binding.params)
    known = {"swinging", "charged"} | TILING_KEYS
    for key in params:
        if key not in known:
            raise binding_error(
                binding,
                f"mountain_car has no parameter {key!r} (it takes swinging, charged, "
                "tilings, resolution, memory)",
            )

    def level(key: str, default: float) -> float:
        value = params.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise binding_error(binding, f"mountain_car: {key} must be a number, not {value!r}")
        return float(value)

    swinging, charged = level("swinging", SWINGING), level("charged", CHARGED)
    if not 0.0 < swinging < charged:
        raise binding_error(
            binding, f"mountain_car: need 0 < swinging < charged, not {swinging} and {charged}"
        )
    used = {p.name for p in domain.predicates if not p.static}
    unknown = sorted(used - {a.predicate for a in ATOMS})
    if unknown:
        raise binding_error(
            binding,
            f"mountain_car reports only at_goal, swinging and charged, not {', '.join(unknown)}",
        )
    return MountainCar(swinging=swinging, charged=charged)
