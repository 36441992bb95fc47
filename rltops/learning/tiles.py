"""Tile coding with hashing: Sutton's ``tiles3``, the features a linear Q-module sees.

A :class:`TileCoding` covers a box of real features with ``tilings``
overlapping grids.  Each grid cuts feature *d*'s range ``[low_d, high_d]``
into ``resolution_d`` tiles; grid *t* is displaced by ``t · (2d + 1) /
tilings`` of a tile along feature *d* (Sutton's asymmetric offsets 1, 3, 5,
…, which avoid the diagonal artefacts of uniform offsets), so a point lies in
exactly one tile of each grid: ``tilings`` active binary features.  A tile's
coordinates ``(t, c_0, c_1, …)`` are hashed into ``memory`` weights, as
``tiles3`` does with an integer size: memory is fixed whatever the number of
features, at the price of rare collisions.

Values outside the range are clipped onto its edge.  The hash
(:func:`hash_coordinates`, FNV-1a over 32-bit words) is ours, not Python's
``hash``, so the same point gives the same indices on every engine, platform
and interpreter run.  Every function here is plain Python over numpy arrays,
so numba compiles the same source for the compiled engine
(:mod:`rltops.exec.compiled`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rltops.errors import UsageError
from rltops.model import TILE_MINIMUM

__all__ = [
    "DEFAULT_TILINGS",
    "HASH",
    "MAX_TILE_MEMORY",
    "MAX_TILE_RESOLUTION",
    "TileCoding",
    "default_memory",
    "hash_coordinates",
    "tile_indices",
]

DEFAULT_TILINGS = 8
"""Tilings when neither the environment line nor the TOP chooses: Sutton & Barto's Mountain Car."""

MAX_TILE_MEMORY = 1 << 24
"""Weights per action one tile coding may have (16,777,216: 128 MiB of float64 per action),
whether given as ``memory`` or chosen by :func:`default_memory`: a larger table is refused
with the reason before any array is made."""

MAX_TILE_RESOLUTION = 1 << 30
"""Tiles across one feature at most: a tile's coordinate times the tilings stays far inside
the trial loop's 64-bit integers (past it, hash a finer grid into ``memory`` weights)."""

HASH = "fnv1a-32w-mix"
"""The name of the hash in saved modules: another hash would put the same tile elsewhere."""

_MASK32 = 0xFFFF_FFFF
_FNV_BASIS = 2166136261
_FNV_PRIME = 16777619
_MIX = 0x045D_9F3B


def hash_coordinates(tiling: int, coords: Any, n: int, memory: int) -> int:
    """The weight index of tile ``(tiling, coords[0 .. n-1])`` in ``range(memory)``.

    FNV-1a over 32-bit words, then a multiply-xorshift finaliser so the low bits
    (what ``% memory`` keeps) depend on every word.  Every product stays below
    2^60: the arithmetic is exact in Python and in numba's int64, so both engines
    hash alike.  :func:`tile_indices` folds the same hash in as it goes.
    """
    h = _hash_start(tiling)
    for i in range(n):
        h = _hash_word(h, int(coords[i]))
    return _hash_end(h, memory)


def _hash_start(tiling: int) -> int:
    return ((_FNV_BASIS ^ (int(tiling) & _MASK32)) * _FNV_PRIME) & _MASK32


def _hash_word(h: int, word: int) -> int:
    return ((h ^ (word & _MASK32)) * _FNV_PRIME) & _MASK32


def _hash_end(h: int, memory: int) -> int:
    h ^= h >> 16
    h = (h * _MIX) & _MASK32
    h ^= h >> 16
    if memory & (memory - 1) == 0:  # a power of two (the default): a mask, not a division
        return h & (memory - 1)
    return h % memory


def tile_indices(
    values: Any,
    columns: Any,
    lows: Any,
    scales: Any,
    tops: Any,
    n_dims: int,
    tilings: int,
    memory: int,
    coords: Any,
    out: Any,
    out_at: int,
) -> None:
    """Write the ``tilings`` active weight indices of ``values`` to ``out[out_at:]``.

    Feature *d* of the coding is ``values[columns[d]]``; ``scales[d]`` is tiles
    per unit (``resolution / (high - low)``) and ``tops[d]`` the resolution,
    where a clipped value lands.  ``coords`` is scratch of ``n_dims`` ints: each
    feature's position in ``1 / tilings`` of a tile, worked out once for every tiling.
    """
    shift = 0  # tilings a power of two (the default 8): a shift, not a division (q + b ≥ 0)
    while (1 << shift) < tilings:
        shift += 1
    if (1 << shift) != tilings:
        shift = -1
    for d in range(n_dims):
        x = (values[columns[d]] - lows[d]) * scales[d]
        if x < 0.0:
            x = 0.0
        elif x > tops[d]:
            x = tops[d]
        coords[d] = math.floor(x * tilings)
    for t in range(tilings):
        b = t
        h = _hash_start(t)
        for d in range(n_dims):
            q = coords[d] + b
            h = _hash_word(h, q >> shift if shift >= 0 else q // tilings)
            b += 2 * t
        out[out_at + t] = _hash_end(h, memory)


def default_memory(tilings: int, resolutions: Sequence[int]) -> int:
    """Weights per action by default: a power of two with room for four times the tiles the
    grids can touch (``tilings · Π (resolution + 1)``), so collisions stay rare."""
    tiles = tilings * math.prod(r + 1 for r in resolutions)
    return max(1024, 1 << (4 * tiles - 1).bit_length())


@dataclass(frozen=True)
class TileCoding:
    """Which features a linear Q-module tiles, over what ranges, how finely, into how many weights."""

    features: tuple[str, ...]
    lows: tuple[float, ...]
    highs: tuple[float, ...]
    resolutions: tuple[int, ...]
    tilings: int = DEFAULT_TILINGS
    memory: int = 0
    """Weights per action; 0 chooses :func:`default_memory`."""

    def __post_init__(self) -> None:
        n = len(self.features)
        if not n:
            raise UsageError("a tile coding needs at least one feature")
        if not (len(self.lows) == len(self.highs) == len(self.resolutions) == n):
            raise UsageError("a tile coding needs a range and a resolution for every feature")
        for name, low, high, res in zip(
            self.features, self.lows, self.highs, self.resolutions, strict=True
        ):
            if not (math.isfinite(low) and math.isfinite(high) and high > low):
                raise UsageError(f"tile coding: {name}'s range [{low}, {high}] is empty")
            if res < TILE_MINIMUM["resolution"]:
                raise UsageError(f"tile coding: {name}'s resolution must be at least 1, not {res}")
            if res > MAX_TILE_RESOLUTION:
                raise UsageError(
                    f"tile coding: {name}'s resolution {res:,} is more than the "
                    f"{MAX_TILE_RESOLUTION:,} tiles a feature may be cut into"
                )
        if self.tilings < TILE_MINIMUM["tilings"]:
            raise UsageError(f"tile coding: tilings must be at least 1, not {self.tilings}")
        if self.memory > MAX_TILE_MEMORY:
            raise UsageError(
                f"tile coding: memory {self.memory:,} is more than the {MAX_TILE_MEMORY:,} "
                "weights per action a coding may have"
            )
        if self.memory == 0:
            tiles = self.tilings * math.prod(r + 1 for r in self.resolutions)
            if 4 * tiles > MAX_TILE_MEMORY:  # what default_memory would choose, counted first
                raise UsageError(
                    f"tile coding: {self.tilings:,} tilings of "
                    f"{' × '.join(f'{r:,}' for r in self.resolutions)} tiles reach {tiles:,} "
                    f"tiles, more than a table of {MAX_TILE_MEMORY:,} weights per action holds "
                    "(four per tile): lower the resolution or the tilings, or give memory "
                    f"(at most {MAX_TILE_MEMORY:,}) to hash them into fewer weights"
                )
            object.__setattr__(self, "memory", default_memory(self.tilings, self.resolutions))
        if self.memory < self.tilings:
            raise UsageError(
                f"tile coding: memory {self.memory} is below the {self.tilings} tilings"
            )

    @property
    def scales(self) -> tuple[float, ...]:
        """Tiles per unit of each feature."""
        return tuple(
            r / (h - lo) for r, lo, h in zip(self.resolutions, self.lows, self.highs, strict=True)
        )

    def describe(self) -> str:
        """The coding as one line, what a saved module's manifest records and compares."""
        dims = ", ".join(
            f"{f} [{lo!r}, {hi!r}] / {r}"
            for f, lo, hi, r in zip(
                self.features, self.lows, self.highs, self.resolutions, strict=True
            )
        )
        return f"{self.tilings} tilings of {dims}; {self.memory} weights; {HASH}"

    def indices(
        self, values: Sequence[float] | np.ndarray, columns: Sequence[int] = ()
    ) -> np.ndarray:
        """The active weight indices of one point (``columns``: where each feature is in
        ``values``; default, in order)."""
        n = len(self.features)
        cols = np.asarray(columns if len(columns) else range(n), dtype=np.int64)
        out = np.zeros(self.tilings, dtype=np.int64)
        tile_indices(
            np.asarray(values, dtype=np.float64),
            cols,
            np.asarray(self.lows, dtype=np.float64),
            np.asarray(self.scales, dtype=np.float64),
            np.asarray(self.resolutions, dtype=np.float64),
            n,
            self.tilings,
            self.memory,
            np.zeros(n, dtype=np.int64),
            out,
            0,
        )
        return out


JITTABLE = (_hash_start, _hash_word, _hash_end, hash_coordinates, tile_indices)
"""The functions the compiled engine compiles into its trial loop."""
