"""Worlds observed as arrays (a local view, an image) rather than as a state index.

Beside :class:`~rltops.envs.base.Env` (state indices, for tables) and
:class:`~rltops.envs.base.ContinuousEnv` (real features, for tile codings), an
:class:`ArrayEnv` gives each observation as a numpy array of one shape: neither a table nor
a tile coding can learn it, a network can (the neural engine, ``--learner dqn``).  Such a
world's labels may need more than the agent sees: :class:`LabelsOwnState` is the hook that
reads them from the world's own state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypeGuard, TypeVar, runtime_checkable

import numpy as np

from rltops.envs.base import Seed
from rltops.model import Atom, Literal

__all__ = ["ArrayEnv", "Box", "LabelsOwnState", "is_array_env", "labels_own_state"]

ObsT = TypeVar("ObsT")


@dataclass(frozen=True)
class Box:
    """The space of an array world's observations, numpy only: what Gymnasium's
    ``spaces.Box`` says (``shape``, ``dtype``, ``low``, ``high``), for readers that take
    either (the neural engine's encoders; :class:`~rltops.gym.TopEnv` builds Gymnasium's)."""

    shape: tuple[int, ...]
    dtype: np.dtype[Any]
    low: float
    high: float

    @classmethod
    def of(cls, env: ArrayEnv[Any]) -> Box:
        """The box of ``env``'s observations: from 0 to its ``observation_high``."""
        return cls(env.observation_shape, env.observation_dtype, 0.0, float(env.observation_high))


@runtime_checkable
class ArrayEnv(Protocol[ObsT]):
    """A world whose observations are arrays of one shape, with no state index.

    Observations are numpy arrays of :attr:`observation_shape` and :attr:`observation_dtype`
    with values in ``[0, observation_high]``; a neural module's encoder reads them as they are.
    """

    @property
    def actions(self) -> tuple[str, ...]:
        """Names of the primitive actions; ``step`` takes an index into them."""
        ...

    @property
    def predicates(self) -> frozenset[str]:
        """The dynamic predicates whose atoms :meth:`atoms` reports (others are false)."""
        ...

    @property
    def state_space_id(self) -> str:
        """Changes whenever an observation would mean something else; saved modules record it."""
        ...

    @property
    def observation_shape(self) -> tuple[int, ...]:
        """The shape of every observation (``(k, k, channels)`` for a local view)."""
        ...

    @property
    def observation_dtype(self) -> np.dtype[Any]:
        """The dtype of every observation (``uint8`` for a local view or an image)."""
        ...

    @property
    def observation_high(self) -> int:
        """The largest value an observation holds (1 for one-hot channels, 255 for pixels)."""
        ...

    def reset(self, seed: Seed = None, *, avoid: Sequence[Literal] | None = None) -> ObsT:
        """Start a trial; with ``avoid``, only from states where that condition does not hold."""
        ...

    def step(self, action: int) -> ObsT:
        """Apply primitive action ``action``; returns the new observation."""
        ...

    def atoms(self, observation: ObsT) -> frozenset[Atom]:
        """The dynamic ground atoms that hold where ``observation`` was made."""
        ...


@runtime_checkable
class LabelsOwnState(Protocol):
    """A world whose labels need more than the agent sees: the high-level state is read from
    the world's own state (the agent's true cell), not from the observation.

    The hook for labellers of partially observed worlds: :meth:`current_atoms` is what
    ``atoms(observation)`` returns for the observation the world gave last.
    """

    def current_atoms(self) -> frozenset[Atom]:
        """The dynamic ground atoms that hold in the world's current state."""
        ...


_OFFERS: dict[tuple[type, type], bool] = {}


def _offers(env: object, capability: type) -> bool:
    """``isinstance(env, capability)``, decided once per class (a protocol check is slow)."""
    key = (type(env), capability)
    found = _OFFERS.get(key)
    if found is None:
        found = _OFFERS[key] = isinstance(env, capability)
    return found


def is_array_env(env: object) -> TypeGuard[ArrayEnv[Any]]:
    """Whether ``env`` is an :class:`ArrayEnv` (cached per class)."""
    return _offers(env, ArrayEnv)


def labels_own_state(env: object) -> TypeGuard[LabelsOwnState]:
    """Whether ``env`` offers :class:`LabelsOwnState` (cached per class)."""
    return _offers(env, LabelsOwnState)
