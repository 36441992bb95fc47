"""Named features of a low-level state, and what a TOP that sees only some of them indexes.

A world that describes its state as named discrete features (the gridworld's
``x`` and ``y``; Taxi's ``taxi_row``, ``taxi_col``, ``passenger``,
``destination``) offers :class:`DescribesFeatures`.  A TOP that ``sees`` a
subset of them gets a Q-module over the product of those features only: state
``s`` is then the mixed-radix number of its values of the seen features, in
the order the TOP names them (:func:`projection`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from rltops.errors import UsageError
from rltops.model import TILE_MINIMUM

__all__ = [
    "TILING_KEYS",
    "DescribesFeatures",
    "Feature",
    "RealFeature",
    "mixed_radix_table",
    "parse_features",
    "projection",
]


@dataclass(frozen=True, slots=True)
class Feature:
    """One named feature of the low-level state, with ``size`` values ``0 .. size - 1``."""

    name: str
    size: int

    def __str__(self) -> str:
        return f"{self.name}:{self.size}"


@dataclass(frozen=True, slots=True)
class RealFeature:
    """One named real-valued feature of a continuous state, with the range tile coding covers.

    ``resolution`` is the world's default number of tiles across ``[low, high]`` per tiling
    (a domain's ``environment`` line or a TOP's ``tiles(...)`` may choose another).
    """

    name: str
    low: float
    high: float
    resolution: int = 8

    def __post_init__(self) -> None:
        if not self.high > self.low:
            raise UsageError(f"feature {self.name}: the range [{self.low}, {self.high}] is empty")
        if self.resolution < 1:
            raise UsageError(f"feature {self.name}: resolution {self.resolution} is below 1")

    def __str__(self) -> str:
        return f"{self.name}:[{self.low:g}, {self.high:g}]"


TILING_KEYS = frozenset(TILE_MINIMUM)
"""Keys of a continuous world's ``environment`` line that choose its tile coding: the
executor reads them (``rltops.exec.continuous``), the world's factory leaves them alone."""


@runtime_checkable
class DescribesFeatures(Protocol):
    """A world whose low-level state is a tuple of named discrete features."""

    @property
    def features(self) -> tuple[Feature, ...]:
        """The features, in the order :meth:`feature_table`'s columns give them."""
        ...

    def feature_table(self) -> np.ndarray:
        """``n_states × len(features)`` ints: every state's value of every feature."""
        ...


def parse_features(text: str, what: str = "features") -> tuple[Feature, ...]:
    """``"taxi_row:5, taxi_col:5"`` (or names only, ``"x, v"``: sizes 0, to be filled in)."""
    out: list[Feature] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            raise UsageError(f"{what}: an empty name in {text!r}")
        name, _, size = part.partition(":")
        name = name.strip()
        if not name.isidentifier():
            raise UsageError(f"{what}: {name!r} is not a feature name (letters, digits, _)")
        n = 0
        if size.strip():
            try:
                n = int(size)
            except ValueError:
                raise UsageError(
                    f"{what}: the size of {name} is not a whole number: {size!r}"
                ) from None
            if n < 1:
                raise UsageError(f"{what}: {name} needs at least one value, not {n}")
        if any(f.name == name for f in out):
            raise UsageError(f"{what}: {name} is named twice")
        out.append(Feature(name, n))
    return tuple(out)


def mixed_radix_table(sizes: Sequence[int], n_states: int) -> np.ndarray:
    """Each state's digits in the mixed radix ``sizes`` (most significant first): how
    Gymnasium numbers Taxi's states, and FrozenLake's ``row · ncol + col``."""
    total = int(np.prod(sizes, dtype=np.int64)) if sizes else 1
    if total != n_states:
        shown = " × ".join(str(s) for s in sizes)
        raise UsageError(f"features of {shown} = {total} values; the world has {n_states} states")
    if not sizes:
        return np.zeros((n_states, 0), dtype=np.int64)
    digits = np.unravel_index(np.arange(n_states, dtype=np.int64), tuple(sizes))
    return np.stack(digits, axis=1).astype(np.int64)


def projection(
    features: Sequence[Feature], table: np.ndarray, sees: Sequence[str], who: str = "a TOP"
) -> tuple[np.ndarray, int]:
    """Every state's index as one that sees only ``sees``, and how many such indices there are.

    An unknown name is an error listing the world's features.
    """
    index = {f.name: i for i, f in enumerate(features)}
    cols = []
    for name in sees:
        if name not in index:
            known = ", ".join(f.name for f in features) or "none"
            raise UsageError(
                f"{who} sees {name!r}, which the world does not have (features: {known})"
            )
        cols.append(index[name])
    out = np.zeros(len(table), dtype=np.int64)
    size = 1
    for c in cols:
        out = out * features[c].size + table[:, c]
        size *= features[c].size
    return out, size
