"""A continuous world small enough to reason about: a point on [0, 1] stepping left or right."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rltops.envs.base import Seed
from rltops.envs.features import RealFeature
from rltops.model import Atom, Literal

LINE_TOPS = """\
domain line

predicate right_half
predicate at_end
predicate never

top go_mid pre true       post right_half
top go_end pre right_half post at_end
top idle   pre never      post at_end

goal end = at_end
"""


class LineWorld:
    """x ∈ [0, 1]; actions move it by ∓0.1; right_half at x ≥ 0.5, at_end at x ≥ 0.9."""

    actions = ("left", "right")
    predicates = frozenset({"right_half", "at_end", "never"})
    state_space_id = "line:v1"
    real_features = (RealFeature("x", 0.0, 1.0, 4),)

    def __init__(self) -> None:
        self.x = 0.0

    def reset(self, seed: Seed = None, *, avoid: Sequence[Literal] | None = None) -> np.ndarray:
        """Start in [0, 0.3)."""
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self.x = float(rng.uniform(0.0, 0.3))
        return np.array([self.x])

    def step(self, action: int) -> np.ndarray:
        """Move by ±0.1, clipped to [0, 1]."""
        self.x = min(1.0, max(0.0, self.x + (0.1 if action == 1 else -0.1)))
        return np.array([self.x])

    def feature_values(self, observation: np.ndarray) -> np.ndarray:
        """x."""
        return np.asarray(observation, dtype=np.float64)

    def atoms(self, observation: np.ndarray) -> frozenset[Atom]:
        """right_half and at_end of this very x."""
        x = float(observation[0])
        out = set()
        if x >= 0.5:
            out.add(Atom("right_half"))
        if x >= 0.9:
            out.add(Atom("at_end"))
        return frozenset(out)
