"""The beacon task: seeded beacon placement, features, bins and the labeller.

Features are continuous: per beacon its distance from the body's centre and its
bearing relative to the heading (radians in [−π, π), positive to the left).
They are binned into bearing *sectors* (sector 0 is straight ahead, centred on
bearing 0) and *distance bins* given by edges; in the ``legs`` mode the
progress along the start heading is binned the same way.

The labeller turns features into atoms with thresholds that **are** the bin
edges, with the same half-open convention as the bins (a value on an edge
belongs to the bin above it), so the high-level state is a function of the
discrete low-level state: :meth:`BeaconTask.label` on raw features and
:meth:`BeaconTask.index_atoms` on the state index always agree.

Predicates (``b`` a beacon):

* ``upright`` — the body's up axis has z ≥ ``upright_min`` (about 45° of tilt);
* ``facing(b)`` — the bearing is in sector 0;
* ``facing_away(b)`` — the bearing is in a sector whose centre is more than 90° off;
* ``at(b)`` — the distance is in bin 0 (below the first edge);
* ``near(b)`` — the distance is below the second edge (so ``at`` implies ``near``);
* ``far(b)`` — the distance is in the last bin (at or beyond the last edge);
* ``advanced`` (``legs`` mode) — progress is at or beyond the last progress edge.

A state in which the robot is not upright is one index of its own (``0``)
where no atom holds.

Without bins (the continuous mode, :class:`~rltops.envs.hexapod.env.ContinuousHexapodEnv`)
the same labeller runs on every raw observation, and :meth:`BeaconTask.real_features` /
:meth:`BeaconTask.feature_vector` give the state as real features for tile coding.
"""

from __future__ import annotations

import itertools
import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rltops.envs.features import Feature, RealFeature
from rltops.errors import UsageError
from rltops.model import Atom

__all__ = ["DISTANCE_TILE", "BeaconTask", "Bins", "wrap_angle"]

TAU = 2 * math.pi

DISTANCE_TILE = 0.4
"""Metres one distance tile spans by default in the continuous mode: about one default
distance bin (they are 0.3–0.6 m wide) and four forward cycles (0.1 m each)."""


def wrap_angle(angle: float) -> float:
    """``angle`` in [−π, π)."""
    return (angle + math.pi) % TAU - math.pi


@dataclass(frozen=True)
class Bins:
    """Bearing sectors, distance-bin edges and progress-bin edges (metres)."""

    sectors: int = 12
    distance_edges: tuple[float, ...] = (0.3, 0.7, 1.1, 1.6, 2.2)
    progress_edges: tuple[float, ...] = (0.0, 0.035, 0.07, 0.1)

    def __post_init__(self) -> None:
        if self.sectors < 4 or self.sectors % 2:
            raise UsageError(f"bearing sectors must be an even number ≥ 4, not {self.sectors}")
        for name in ("distance_edges", "progress_edges"):
            edges = getattr(self, name)
            if len(edges) < 2 or any(b <= a for a, b in itertools.pairwise(edges)):
                raise UsageError(f"{name} must be at least two increasing numbers, not {edges}")
        if self.distance_edges[0] <= 0:
            raise UsageError("the first distance edge must be positive")

    @property
    def width(self) -> float:
        """The angle each bearing sector spans, in radians."""
        return TAU / self.sectors

    @property
    def sector_edges(self) -> tuple[float, ...]:
        """The ``sectors`` edges in (−π, π); sector 0 is ``[edges[n/2 − 1], edges[n/2])``."""
        n, w = self.sectors, self.width
        return tuple(-w / 2 + j * w for j in range(-(n // 2) + 1, n // 2 + 1))

    @property
    def distance_bins(self) -> int:
        """How many distance bins the edges make (one more than edges)."""
        return len(self.distance_edges) + 1

    @property
    def progress_bins(self) -> int:
        """How many progress bins the edges make (``legs`` mode)."""
        return len(self.progress_edges) + 1

    def sector(self, bearing: float) -> int:
        """0 straight ahead, counting counter-clockwise (to the left)."""
        n = self.sectors
        return (bisect_right(self.sector_edges, bearing) - n // 2) % n

    def distance_bin(self, distance: float) -> int:
        """The bin of a distance to a beacon (0 nearest)."""
        return bisect_right(self.distance_edges, distance)

    def progress_bin(self, progress: float) -> int:
        """The bin of the metres gained along the start heading."""
        return bisect_right(self.progress_edges, progress)

    def away_sectors(self) -> frozenset[int]:
        """Sectors whose centre is more than 90° off the heading."""
        n = self.sectors
        return frozenset(k for k in range(n) if min(k, n - k) * 360 / n > 90)


@dataclass(frozen=True)
class BeaconTask:
    """Named beacons (maybe none), their bins, and how starts are drawn.

    ``mode`` is ``"gait"`` (state: per beacon a sector and a distance bin) or
    ``"legs"`` (state: the 16 leg configurations × progress bins).
    """

    beacons: tuple[str, ...] = ("beacon",)
    bins: Bins = Bins()
    mode: str = "gait"
    start_min: float = 1.0
    start_max: float = 2.2
    separation: float = 0.8
    upright_min: float = 0.7

    def __post_init__(self) -> None:
        if self.mode not in ("gait", "legs"):
            raise UsageError(f"unknown hexapod action set {self.mode!r} (choices: gait, legs)")
        if self.mode == "gait" and not self.beacons:
            raise UsageError("the gait action set needs at least one beacon")
        if not 0 < self.start_min <= self.start_max:
            raise UsageError(
                f"need 0 < start_min <= start_max, not {self.start_min}, {self.start_max}"
            )

    # -- state indices ------------------------------------------------------------------

    @property
    def per_beacon(self) -> int:
        """Discrete values one beacon contributes: sectors × distance bins."""
        return self.bins.sectors * self.bins.distance_bins

    @property
    def n_states(self) -> int:
        """Index 0 is "fallen"; the rest are the bins' mixed-radix code plus one."""
        if self.mode == "legs":
            return 1 + 16 * self.bins.progress_bins
        return int(1 + self.per_beacon ** len(self.beacons))

    def beacon_code(self, distance: float, bearing: float) -> int:
        """One beacon's digit of the state index: sector and distance bin combined."""
        return self.bins.sector(bearing) * self.bins.distance_bins + self.bins.distance_bin(
            distance
        )

    def index(
        self,
        upright: bool,
        features: Sequence[tuple[float, float]] = (),
        *,
        legs: int = 0,
        progress: float = 0.0,
    ) -> int:
        """The discrete state of raw features (``features``: per beacon ``(distance, bearing)``)."""
        if not upright:
            return 0
        if self.mode == "legs":
            return 1 + legs * self.bins.progress_bins + self.bins.progress_bin(progress)
        code = 0
        for distance, bearing in features:
            code = code * self.per_beacon + self.beacon_code(distance, bearing)
        return 1 + code

    def decode(self, index: int) -> tuple[tuple[int, int], ...] | tuple[int, int] | None:
        """``None`` for fallen; per beacon ``(sector, distance bin)``; or ``(legs, progress bin)``."""
        if not 0 <= index < self.n_states:
            raise UsageError(f"state {index} is not in range(0, {self.n_states})")
        if index == 0:
            return None
        code = index - 1
        if self.mode == "legs":
            return divmod(code, self.bins.progress_bins)
        out: list[tuple[int, int]] = []
        for _ in self.beacons:
            code, part = divmod(code, self.per_beacon)
            out.append(divmod(part, self.bins.distance_bins))
        return tuple(reversed(out))

    @property
    def named_features(self) -> tuple[Feature, ...]:
        """The bins by name: ``upright`` (0 fallen, 1 up), then per beacon ``sector_B`` and
        ``distance_B`` (gait) or ``legs`` and ``progress`` (legs); all 0 when fallen."""
        out = [Feature("upright", 2)]
        if self.mode == "legs":
            out += [Feature("legs", 16), Feature("progress", self.bins.progress_bins)]
        else:
            for name in self.beacons:
                out.append(Feature(f"sector_{name}", self.bins.sectors))
                out.append(Feature(f"distance_{name}", self.bins.distance_bins))
        return tuple(out)

    def feature_table(self) -> np.ndarray:
        """Every state's bins, in :attr:`named_features`' order."""
        table = np.zeros((self.n_states, len(self.named_features)), dtype=np.int64)
        for index in range(1, self.n_states):
            decoded = self.decode(index)
            assert decoded is not None
            flat = np.asarray(decoded, dtype=np.int64).reshape(-1)  # (legs, progress) or per beacon
            table[index, 0] = 1
            table[index, 1:] = flat
        return table

    def index_atoms(self, index: int) -> frozenset[Atom]:
        """The high-level state of a discrete state (from its bins alone)."""
        decoded = self.decode(index)
        if decoded is None:
            return frozenset()
        atoms = {Atom("upright")}
        if self.mode == "legs":
            assert isinstance(decoded[1], int)
            if decoded[1] == self.bins.progress_bins - 1:
                atoms.add(Atom("advanced"))
            return frozenset(atoms)
        away = self.bins.away_sectors()
        last = self.bins.distance_bins - 1
        for name, part in zip(self.beacons, decoded, strict=True):
            assert isinstance(part, tuple)
            sector, dist = part
            if sector == 0:
                atoms.add(Atom("facing", (name,)))
            if sector in away:
                atoms.add(Atom("facing_away", (name,)))
            if dist == 0:
                atoms.add(Atom("at", (name,)))
            if dist <= 1:
                atoms.add(Atom("near", (name,)))
            if dist == last:
                atoms.add(Atom("far", (name,)))
        return frozenset(atoms)

    # -- the labeller -------------------------------------------------------------------

    def label(
        self,
        up: float,
        features: Sequence[tuple[float, float]] = (),
        *,
        progress: float = 0.0,
    ) -> frozenset[Atom]:
        """Atoms from raw features by thresholds on the bin edges (no binning involved)."""
        if not up >= self.upright_min:
            return frozenset()
        atoms = {Atom("upright")}
        bins = self.bins
        if self.mode == "legs":
            if progress >= bins.progress_edges[-1]:
                atoms.add(Atom("advanced"))
            return frozenset(atoms)
        edges = bins.sector_edges
        half = bins.sectors // 2
        lo, hi = edges[half - 1], edges[half]
        first_away = min(bins.away_sectors())
        away_hi = edges[half - 1 + first_away]  # bearing ≥ this: a left away sector
        away_lo = edges[half - first_away]  # bearing < this: a right away sector
        d_edges = bins.distance_edges
        for name, (distance, bearing) in zip(self.beacons, features, strict=True):
            if lo <= bearing < hi:
                atoms.add(Atom("facing", (name,)))
            if bearing >= away_hi or bearing < away_lo:
                atoms.add(Atom("facing_away", (name,)))
            if distance < d_edges[0]:
                atoms.add(Atom("at", (name,)))
            if distance < d_edges[1]:
                atoms.add(Atom("near", (name,)))
            if distance >= d_edges[-1]:
                atoms.add(Atom("far", (name,)))
        return frozenset(atoms)

    # -- the continuous mode: real features -----------------------------------------------

    @property
    def arena(self) -> float:
        """The top of the distance features' range (m): twice the farther of the start
        radius and the last distance edge (4.4 m by default); the plane has no walls."""
        return 2 * max(self.start_max, self.bins.distance_edges[-1])

    def real_features(self) -> tuple[RealFeature, ...]:
        """``upright``, then per beacon ``distance_B`` and ``bearing_B`` (``distance`` and
        ``bearing`` when there is one beacon): the continuous mode's state.

        Default resolutions (tiles across the range, per tiling):

        * ``upright`` [0, 1], 1 tile: its values 0 and 1 are one tile width apart, so
          every tiling puts them in different tiles (fallen and up never share a weight);
        * ``distance`` [0, :attr:`arena`], ``round(arena / DISTANCE_TILE)`` tiles (11):
          0.4 m tiles, about one default distance bin; 8 tilings resolve 0.05 m, half a
          forward cycle;
        * ``bearing`` [−π, π], ``sectors`` tiles (12): one tile is one bearing sector of
          the binned mode (30°), so one tiling is as coarse as the bins; 8 tilings resolve
          3.75°, under a fifth of a turn cycle (about 21°).
        """
        if self.mode != "gait":
            raise UsageError("real features are for the gait action set (beacons), not legs")
        arena = self.arena
        out = [RealFeature("upright", 0.0, 1.0, 1)]
        single = len(self.beacons) == 1
        for name in self.beacons:
            suffix = "" if single else f"_{name}"
            out.append(
                RealFeature(f"distance{suffix}", 0.0, arena, max(1, round(arena / DISTANCE_TILE)))
            )
            out.append(RealFeature(f"bearing{suffix}", -math.pi, math.pi, self.bins.sectors))
        return tuple(out)

    def feature_vector(self, up: float, features: Sequence[tuple[float, float]]) -> np.ndarray:
        """:meth:`real_features`' values (float64) from the up axis' z and per beacon
        ``(distance, bearing)``: ``upright`` is 1.0 or 0.0 by :attr:`upright_min`, a
        distance beyond :attr:`arena` is given as ``arena`` (atoms read the raw one), a
        bearing is as it is (in [−π, π)).  A fallen robot keeps its distances and bearings."""
        if len(features) != len(self.beacons):
            raise UsageError(f"expected {len(self.beacons)} (distance, bearing) pairs")
        out = np.empty(1 + 2 * len(features), dtype=np.float64)
        out[0] = 1.0 if up >= self.upright_min else 0.0
        arena = self.arena
        for k, (distance, bearing) in enumerate(features):
            out[1 + 2 * k] = min(max(distance, 0.0), arena)
            out[2 + 2 * k] = bearing
        return out

    # -- features and starts ------------------------------------------------------------

    @staticmethod
    def features(
        x: float, y: float, yaw: float, beacons: Sequence[tuple[float, float]]
    ) -> tuple[tuple[float, float], ...]:
        """Per beacon ``(distance, bearing)`` from a body at ``(x, y)`` heading ``yaw``."""
        out = []
        for bx, by in beacons:
            dx, dy = bx - x, by - y
            out.append((math.hypot(dx, dy), wrap_angle(math.atan2(dy, dx) - yaw)))
        return tuple(out)

    def draw_beacons(self, rng: np.random.Generator) -> tuple[tuple[float, float], ...]:
        """Beacon positions around a robot at the origin heading +x, at least ``separation`` apart."""
        for _ in range(10_000):
            placed: list[tuple[float, float]] = []
            for _name in self.beacons:
                r = float(rng.uniform(self.start_min, self.start_max))
                theta = float(rng.uniform(-math.pi, math.pi))
                placed.append((r * math.cos(theta), r * math.sin(theta)))
            if all(
                math.dist(a, b) >= self.separation
                for i, a in enumerate(placed)
                for b in placed[i + 1 :]
            ):
                return tuple(placed)
        raise UsageError(
            f"cannot place {len(self.beacons)} beacons {self.separation} m apart "
            f"between {self.start_min} and {self.start_max} m"
        )
