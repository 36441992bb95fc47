"""Observation spaces as the neural engine reads them, and one encoder per space kind (numpy).

A world's observation reaches a neural module through an :class:`Encoder` built from its
space, one rule per kind:

=================  =========================================================================
``Discrete(n)``    one-hot over the ``n`` values (``start`` subtracted)
``MultiDiscrete``  one one-hot per component, concatenated
``MultiBinary``    the bits as 0.0 / 1.0
``Box`` (vector)   float32, flattened; scaled to [−1, 1] where both bounds are finite
``Box`` (image)    ``uint8`` of shape H×W×C or H×W (channel-last), at least 7×7: kept as uint8
                   C×H×W in the replay and divided by its ``high`` (255 for pixels, 1 for
                   one-hot channels) on the way into the CNN; a smaller one is a vector
``Dict``           its entries in key order, each by its own rule
``Tuple``          its entries in order, each by its own rule
=================  =========================================================================

Every non-image leaf joins one float32 vector (the MLP's input); at most one image leaf goes
to the CNN, whose features are concatenated with that vector.  A ``Text`` space (MiniGrid's
mission) has no encoding: leave it out with a wrapper.

Where a space comes from (:func:`observation_reader`): the world's ``observation_space`` (a
Gymnasium space, or one of the classes here), else a continuous world's real features (a
vector Box with their ranges), else a tabular world's state index (``Discrete(n_states)``).
numpy only: torch is the networks' (:mod:`rltops.exec.neural.networks`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rltops.envs import is_continuous
from rltops.errors import UsageError

__all__ = [
    "Box",
    "DictSpace",
    "Discrete",
    "Encoder",
    "MultiBinary",
    "MultiDiscrete",
    "Space",
    "TupleSpace",
    "observation_reader",
    "space_from",
]


@dataclass(frozen=True)
class Discrete:
    """``n`` values from ``start``: one-hot."""

    n: int
    start: int = 0

    def describe(self) -> str:
        """The encoder, as text."""
        return f"onehot({self.n})"


@dataclass(frozen=True)
class MultiDiscrete:
    """Several discrete components (``nvec`` values each): one one-hot per component."""

    nvec: tuple[int, ...]

    def describe(self) -> str:
        """The encoder, as text."""
        return f"onehot({'+'.join(map(str, self.nvec))})"


@dataclass(frozen=True)
class MultiBinary:
    """``n`` bits: 0.0 or 1.0 each."""

    n: int

    def describe(self) -> str:
        """The encoder, as text."""
        return f"bits({self.n})"


@dataclass(frozen=True)
class Box:
    """Real (or integer) arrays of ``shape`` within ``low``/``high`` (±inf: unbounded)."""

    shape: tuple[int, ...]
    low: tuple[float, ...] = ()
    """Flattened lower bounds, one per element (empty: unbounded)."""
    high: tuple[float, ...] = ()
    dtype: str = "float32"

    @property
    def image(self) -> bool:
        """A picture the CNN takes: uint8, H×W×C or H×W (channel-last), at least 7×7."""
        return self.dtype == "uint8" and len(self.shape) in (2, 3) and min(self.shape[:2]) >= 7

    @property
    def image_high(self) -> float:
        """What an image's values are divided by: its upper bound (255 if none is given)."""
        top = max(self.high) if self.high else 255.0
        return float(top) if np.isfinite(top) and top > 0 else 255.0

    @property
    def size(self) -> int:
        """Elements in one observation."""
        return int(np.prod(self.shape)) if self.shape else 1

    def chw(self) -> tuple[int, int, int]:
        """An image's shape as the CNN takes it: channels, height, width."""
        if len(self.shape) == 2:
            return (1, self.shape[0], self.shape[1])
        h, w, c = self.shape
        return (c, h, w)

    def scaled(self) -> bool:
        """Whether a vector is scaled to [−1, 1] (both bounds finite and apart everywhere)."""
        if not self.low or not self.high:
            return False
        lo, hi = np.asarray(self.low), np.asarray(self.high)
        return bool(np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo))

    def describe(self) -> str:
        """The encoder, as text."""
        dims = "x".join(map(str, self.shape)) or "1"
        if self.image:
            c, h, w = self.chw()
            return f"image({c}x{h}x{w} uint8/{self.image_high:g})"
        return f"box({dims}{', scaled' if self.scaled() else ''})"


@dataclass(frozen=True)
class DictSpace:
    """Named entries, encoded in key order."""

    items: tuple[tuple[str, Space], ...]

    def describe(self) -> str:
        """The encoder, as text."""
        return "dict(" + ", ".join(f"{k}: {v.describe()}" for k, v in self.items) + ")"


@dataclass(frozen=True)
class TupleSpace:
    """Entries in order."""

    items: tuple[Space, ...]

    def describe(self) -> str:
        """The encoder, as text."""
        return "tuple(" + ", ".join(v.describe() for v in self.items) + ")"


Space = Discrete | MultiDiscrete | MultiBinary | Box | DictSpace | TupleSpace
"""Every space kind the encoders read."""


def _bounds(values: Any, size: int) -> tuple[float, ...]:
    array = np.asarray(values, dtype=np.float64).reshape(-1)
    if array.size != size:  # one bound for every element
        array = np.broadcast_to(array, (size,))
    return tuple(float(v) for v in array)


def space_from(space: Any) -> Space:
    """One of this module's spaces for ``space``: itself, or a Gymnasium space read by its
    kind (Box, Discrete, MultiDiscrete, MultiBinary, Dict, Tuple); anything else is refused
    in one line."""
    if isinstance(space, Discrete | MultiDiscrete | MultiBinary | Box | DictSpace | TupleSpace):
        return space
    kind = type(space).__name__
    if kind == "Discrete":
        return Discrete(int(space.n), int(getattr(space, "start", 0)))
    if kind == "MultiDiscrete":
        nvec = np.asarray(space.nvec).reshape(-1)
        return MultiDiscrete(tuple(int(v) for v in nvec))
    if kind == "MultiBinary":
        return MultiBinary(int(np.prod(np.asarray(space.n))))
    if kind == "Box":
        shape = tuple(int(d) for d in space.shape)
        size = int(np.prod(shape)) if shape else 1
        dtype = np.dtype(space.dtype).name
        return Box(shape, _bounds(space.low, size), _bounds(space.high, size), dtype)
    if kind == "Dict":
        return DictSpace(tuple((str(k), space_from(v)) for k, v in sorted(space.spaces.items())))
    if kind == "Tuple":
        return TupleSpace(tuple(space_from(v) for v in space.spaces))
    raise UsageError(
        f"observation space {space} has no encoder (Box, Discrete, MultiDiscrete, MultiBinary, "
        "Dict, Tuple): leave it out of the observation with a wrapper"
    )


@dataclass(frozen=True)
class _Leaf:
    """One leaf of a space: how to find it in an observation and where it goes."""

    path: tuple[str | int, ...]
    space: Discrete | MultiDiscrete | MultiBinary | Box
    offset: int
    """Where its values start in the vector (an image: −1)."""
    width: int


def _leaves(
    space: Space, path: tuple[str | int, ...] = ()
) -> list[tuple[tuple[str | int, ...], Any]]:
    if isinstance(space, DictSpace):
        return [leaf for k, v in space.items for leaf in _leaves(v, (*path, k))]
    if isinstance(space, TupleSpace):
        return [leaf for i, v in enumerate(space.items) for leaf in _leaves(v, (*path, i))]
    return [(path, space)]


def _width(space: Discrete | MultiDiscrete | MultiBinary | Box) -> int:
    if isinstance(space, Discrete):
        return space.n
    if isinstance(space, MultiDiscrete):
        return int(sum(space.nvec))
    if isinstance(space, MultiBinary):
        return space.n
    return space.size


class Encoder:
    """A space's encoder: an observation to the float32 vector and the uint8 C×H×W image
    (or None) a network takes; ``describe()`` is what a saved module records."""

    def __init__(self, space: Space, *, cnn: bool = True) -> None:
        """``cnn``: an image leaf goes to the CNN (else it is flattened into the vector)."""
        self.space = space
        self._flattened = False
        leaves: list[_Leaf] = []
        offset = 0
        self.image_shape: tuple[int, int, int] | None = None
        self.image_high = 255.0
        """What the image's values are divided by on the way into the CNN."""
        self._image: _Leaf | None = None
        for path, leaf in _leaves(space):
            if isinstance(leaf, Box) and leaf.image and not cnn:
                self._flattened = True
            elif isinstance(leaf, Box) and leaf.image:
                if self._image is not None:
                    raise UsageError(
                        f"observation space {space.describe()} has two images; the neural "
                        "engine's CNN takes one"
                    )
                self._image = _Leaf(path, leaf, -1, 0)
                self.image_shape = leaf.chw()
                self.image_high = leaf.image_high
                continue
            width = _width(leaf)
            leaves.append(_Leaf(path, leaf, offset, width))
            offset += width
        self._leaves = tuple(leaves)
        self.width = offset
        """Length of the vector part."""
        self._scale = {
            leaf.offset: _scaling(leaf.space)
            for leaf in leaves
            if isinstance(leaf.space, Box) and leaf.space.scaled()
        }

    def describe(self) -> str:
        """The encoder as text (``onehot(104)``, ``dict(direction: onehot(4), image: …)``)."""
        return self.space.describe() + (", images flattened" if self._flattened else "")

    def encode(self, observation: Any) -> tuple[np.ndarray, np.ndarray | None]:
        """``(vector, image)``: float32 of :attr:`width`, and uint8 C×H×W or None."""
        vec = np.zeros(self.width, dtype=np.float32)
        for leaf in self._leaves:
            self._fill(vec, leaf, _at(observation, leaf.path))
        image = None
        if self._image is not None:
            raw = np.asarray(_at(observation, self._image.path), dtype=np.uint8)
            image = raw[None] if raw.ndim == 2 else np.ascontiguousarray(raw.transpose(2, 0, 1))
        return vec, image

    def _fill(self, vec: np.ndarray, leaf: _Leaf, value: Any) -> None:
        space, at = leaf.space, leaf.offset
        if isinstance(space, Discrete):
            i = int(value) - space.start
            if not 0 <= i < space.n:
                raise UsageError(f"observation {value!r} is outside Discrete({space.n})")
            vec[at + i] = 1.0
        elif isinstance(space, MultiDiscrete):
            values = np.asarray(value).reshape(-1)
            for n, v in zip(space.nvec, values.tolist(), strict=True):
                if not 0 <= int(v) < n:
                    raise UsageError(f"observation component {v!r} is outside 0..{n - 1}")
                vec[at + int(v)] = 1.0
                at += n
        else:
            flat = np.asarray(value, dtype=np.float32).reshape(-1)
            if flat.size != leaf.width:
                raise UsageError(
                    f"observation of {flat.size} values where the space has {leaf.width}"
                )
            scale = self._scale.get(at)
            if scale is not None:
                flat = (flat - scale[0]) * scale[1] - 1.0
            vec[at : at + leaf.width] = flat


def _scaling(space: Box) -> tuple[np.ndarray, np.ndarray]:
    lo = np.asarray(space.low, dtype=np.float32)
    hi = np.asarray(space.high, dtype=np.float32)
    return lo, (2.0 / (hi - lo)).astype(np.float32)


def _at(observation: Any, path: Sequence[str | int]) -> Any:
    for key in path:
        if isinstance(key, str) and (
            not isinstance(observation, Mapping) or key not in observation
        ):
            raise UsageError(f"observation has no entry {key!r}")
        observation = observation[key]
    return observation


def observation_reader(env: Any) -> tuple[Space, Callable[[Any], Any]]:
    """The space of the world's observations and what turns one into that space's value: its
    ``observation_space`` (observations as they are), a continuous world's feature vector, or
    a tabular world's state index."""
    space = getattr(env, "observation_space", None)
    if space is not None:
        return space_from(space), lambda obs: obs
    if is_continuous(env):
        feats = env.real_features
        lows = tuple(float(f.low) for f in feats)
        highs = tuple(float(f.high) for f in feats)
        return Box((len(feats),), lows, highs, "float64"), env.feature_values
    n = int(getattr(env, "n_states", 0))
    if n < 1 or not hasattr(env, "state_index"):
        raise UsageError(
            f"{type(env).__name__} offers no observation space, real features or state index "
            "for a neural module to read"
        )
    return Discrete(n), env.state_index
