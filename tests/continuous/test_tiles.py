"""Tile coding: hand-computed coordinates, Sutton's tiles3 offsets, the hash, the bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rltops.errors import UsageError
from rltops.learning.tiles import TileCoding, default_memory, hash_coordinates


def fnv_words(words: list[int], memory: int) -> int:
    """FNV-1a over 32-bit words and the finaliser, written out again for the test."""
    h = 2166136261
    for word in words:
        h = ((h ^ word) * 16777619) % 2**32
    h ^= h >> 16
    h = (h * 0x045D9F3B) % 2**32
    h ^= h >> 16
    return h % memory


def tiles3_coordinates(floats: list[float], tilings: int) -> list[list[int]]:
    """Sutton's tiles3 (http://incompleteideas.net/tiles/tiles3.py): each tiling's coordinates."""
    qfloats = [math.floor(f * tilings) for f in floats]
    out = []
    for tiling in range(tilings):
        tiling_x2 = tiling * 2
        coords = [tiling]
        b = tiling
        for q in qfloats:
            coords.append((q + b) // tilings)
            b += tiling_x2
        out.append(coords)
    return out


SQUARE = TileCoding(("x", "y"), (0.0, 0.0), (1.0, 1.0), (4, 4), tilings=2, memory=4096)


def test_hand_picked_point_and_its_offsets() -> None:
    # (0.3, 0.6) is (1.2, 2.4) tiles; ×2 tilings: q = (2, 4).  Tiling 0 is not displaced:
    # (2 // 2, 4 // 2) = (1, 2); tiling 1 moves x by 1/2 and y by 3/2 of a tile: (3 // 2, 7 // 2)
    assert tiles3_coordinates([1.2, 2.4], 2) == [[0, 1, 2], [1, 1, 3]]
    want = [fnv_words([0, 1, 2], 4096), fnv_words([1, 1, 3], 4096)]
    assert SQUARE.indices([0.3, 0.6]).tolist() == want == [1845, 723]


def test_the_hash_is_pinned() -> None:
    assert hash_coordinates(0, [1, 2], 2, 4096) == fnv_words([0, 1, 2], 4096) == 1845
    assert hash_coordinates(7, [3, 0, 5], 3, 1 << 20) == fnv_words([7, 3, 0, 5], 1 << 20)


def test_every_point_matches_tiles3() -> None:
    coding = TileCoding(
        ("a", "b", "c"), (-1.0, 0.0, 2.0), (1.0, 0.5, 3.0), (8, 5, 3), tilings=8, memory=1 << 16
    )
    rng = np.random.default_rng(3)
    for _ in range(300):
        point = [rng.uniform(-1, 1), rng.uniform(0, 0.5), rng.uniform(2, 3)]
        scaled = [(v - lo) * s for v, lo, s in zip(point, coding.lows, coding.scales, strict=True)]
        want = [fnv_words(c, 1 << 16) for c in tiles3_coordinates(scaled, 8)]
        assert coding.indices(point).tolist() == want


def test_values_outside_the_range_land_on_its_edge() -> None:
    assert SQUARE.indices([-5.0, 0.6]).tolist() == SQUARE.indices([0.0, 0.6]).tolist()
    assert SQUARE.indices([0.3, 9.0]).tolist() == SQUARE.indices([0.3, 1.0]).tolist()
    # the top edge is a tile of its own in tiling 0 (coordinate 4), not the last one's
    assert SQUARE.indices([1.0, 1.0]).tolist() != SQUARE.indices([0.99, 0.99]).tolist()


def test_neighbours_share_tiles_in_proportion_to_their_distance() -> None:
    coding = TileCoding(("x",), (0.0,), (1.0,), (10,), tilings=8, memory=1 << 16)
    base = set(coding.indices([0.5]).tolist())
    shared = [len(base & set(coding.indices([0.5 + d / 80]).tolist())) for d in range(9)]
    assert shared == [8, 7, 6, 5, 4, 3, 2, 1, 0]


def test_columns_pick_the_features_out_of_a_longer_vector() -> None:
    assert SQUARE.indices([9.0, 0.6, 0.3], columns=[2, 1]).tolist() == [1845, 723]


def test_default_memory_and_description() -> None:
    assert default_memory(8, (8, 8)) == 4096  # 8 · 81 = 648 tiles, room for four times
    assert SQUARE.describe() == (
        "2 tilings of x [0.0, 1.0] / 4, y [0.0, 1.0] / 4; 4096 weights; fnv1a-32w-mix"
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lows": (1.0,), "highs": (1.0,)}, r"range \[1.0, 1.0\] is empty"),
        ({"resolutions": (0,)}, "resolution must be at least 1"),
        ({"tilings": 0}, "tilings must be at least 1"),
        ({"memory": 4, "tilings": 8}, "memory 4 is below the 8 tilings"),
    ],
)
def test_bad_codings_are_refused(kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {
        "features": ("x",),
        "lows": (0.0,),
        "highs": (1.0,),
        "resolutions": (4,),
    }
    args.update(kwargs)
    with pytest.raises(UsageError, match=message):
        TileCoding(**args)  # type: ignore[arg-type]


def test_any_tilings_and_memory_not_only_powers_of_two() -> None:
    for tilings, memory in ((3, 1000), (5, 777), (8, 4096), (6, 1 << 12)):
        coding = TileCoding(("a", "b"), (0.0, -1.0), (1.0, 1.0), (4, 7), tilings, memory)
        rng = np.random.default_rng(tilings)
        for _ in range(100):
            point = [rng.uniform(-0.1, 1.1), rng.uniform(-1.1, 1.1)]
            clipped = [min(max(point[0], 0.0), 1.0), min(max(point[1], -1.0), 1.0)]
            scaled = [
                (v - lo) * s for v, lo, s in zip(clipped, coding.lows, coding.scales, strict=True)
            ]
            want = [fnv_words(c, memory) for c in tiles3_coordinates(scaled, tilings)]  # h % memory
            assert coding.indices(point).tolist() == want
