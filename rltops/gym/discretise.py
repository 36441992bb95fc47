"""A uniform grid over a ``Box`` observation space: the tabular state of a continuous environment.

Dimension ``i`` of ``[low_i, high_i]`` is cut into ``bins_i`` equal intervals;
a value below ``low_i`` or above ``high_i`` falls into the first or last one.
The cell of an observation is numbered row-major (the last dimension varies
fastest, as ``numpy.ravel_multi_index``).  A labeller sees a cell's *centre*,
never the raw observation, so the high-level state is a function of the cell.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence

import numpy as np

from rltops.errors import UsageError

__all__ = ["MAX_CELLS", "Limits", "UniformDiscretiser"]

MAX_CELLS = 1_000_000
"""The most cells a grid may have: Q-modules hold one row of floats per cell."""


Limits = float | Sequence[float] | np.ndarray
"""One value for every dimension, or one per dimension."""


def _per_dim(name: str, value: Limits, dims: int) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size == 1:
        arr = np.full(dims, float(arr[0]))
    if arr.size != dims:
        raise UsageError(f"{name} gives {arr.size} values for a {dims}-dimensional observation")
    return arr


class UniformDiscretiser:
    """``bins`` equal cells per dimension between ``low`` and ``high`` (each per dimension or one for all)."""

    def __init__(
        self,
        low: Limits,
        high: Limits,
        bins: int | Sequence[int] | np.ndarray,
    ) -> None:
        b = np.asarray(bins).reshape(-1)
        lo = np.asarray(low, dtype=np.float64).reshape(-1)
        hi = np.asarray(high, dtype=np.float64).reshape(-1)
        dims = max(b.size, lo.size, hi.size)
        self.low = _per_dim("low", lo, dims)
        self.high = _per_dim("high", hi, dims)
        raw = _per_dim("bins", b.astype(np.float64), dims)
        if not all(float(x).is_integer() and x >= 1 for x in raw):
            raise UsageError(f"bins must be whole numbers >= 1, not {b.tolist()}")
        self.bins: tuple[int, ...] = tuple(int(x) for x in raw)
        bad = [
            i
            for i in range(dims)
            if not (math.isfinite(self.low[i]) and math.isfinite(self.high[i]))
            or self.high[i] <= self.low[i]
        ]
        if bad:
            i = bad[0]
            raise UsageError(
                f"dimension {i} needs finite limits with low < high, not "
                f"[{self.low[i]}, {self.high[i]}]: give low and high for it"
            )
        cells = math.prod(self.bins)
        if cells > MAX_CELLS:
            raise UsageError(
                f"{' x '.join(map(str, self.bins))} = {cells:,} cells is more than "
                f"{MAX_CELLS:,}: use fewer bins"
            )
        self.n_cells = cells
        self._width = (self.high - self.low) / np.asarray(self.bins, dtype=np.float64)
        self._scale = np.asarray(self.bins, dtype=np.float64) / (self.high - self.low)
        self._top = np.asarray(self.bins, dtype=np.int64) - 1
        strides = [1] * dims
        for i in range(dims - 2, -1, -1):
            strides[i] = strides[i + 1] * self.bins[i + 1]
        self._strides = np.asarray(strides, dtype=np.int64)

    @property
    def dims(self) -> int:
        """How many observation values a cell is computed from."""
        return len(self.bins)

    def cell(self, observation: object) -> int:
        """The cell index of an observation (outside values clip to the edge cells)."""
        x = np.asarray(observation, dtype=np.float64).reshape(-1)
        if x.size != self.dims:
            raise UsageError(f"observation has {x.size} values, the grid {self.dims} dimensions")
        if not math.isfinite(sum(x.tolist())):  # NaN would land in cell 0, ±inf on an edge, unsaid
            bad = next((j for j, v in enumerate(x.tolist()) if not math.isfinite(v)), None)
            if bad is not None:
                raise UsageError(
                    f"observation dimension {bad} is {x[bad]}: a cell needs finite values"
                )
        idx = np.floor((x - self.low) * self._scale).astype(np.int64)
        np.clip(idx, 0, self._top, out=idx)
        return int(idx @ self._strides)

    def coordinates(self, cell: int) -> tuple[int, ...]:
        """The bin index in every dimension of cell ``cell``."""
        if not 0 <= cell < self.n_cells:
            raise UsageError(f"cell {cell} is not in range(0, {self.n_cells})")
        return tuple(int(c) for c in np.unravel_index(cell, self.bins))

    def centre(self, cell: int) -> np.ndarray:
        """The centre point of a cell: what a labeller sees."""
        coords = np.asarray(self.coordinates(cell), dtype=np.float64)
        return np.asarray(self.low + (coords + 0.5) * self._width, dtype=np.float64)

    @property
    def fingerprint(self) -> str:
        """A short hash of the grid: part of the state space id."""
        text = repr((self.bins, self.low.tolist(), self.high.tolist()))
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def __repr__(self) -> str:
        limits = ", ".join(
            f"[{lo:g}, {hi:g}]/{n}"
            for lo, hi, n in zip(self.low, self.high, self.bins, strict=True)
        )
        return f"UniformDiscretiser({limits}: {self.n_cells} cells)"
