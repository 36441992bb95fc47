"""The hexapod without bins: real features, atoms on raw observations, the binding, the protocol.

Pure tests (the task's features) run everywhere; the rest build a
:class:`~rltops.envs.hexapod.env.ContinuousHexapodEnv` (about 0.2 s each, PyBullet) and
skip with the reason when pybullet is absent.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from rltops.envs.base import Env, is_continuous, is_tabular
from rltops.envs.features import RealFeature
from rltops.envs.hexapod import BeaconTask, Bins, pybullet_available
from rltops.errors import SourceError, UsageError
from rltops.model import Atom

ROOT = Path(__file__).resolve().parents[2]
SOURCE = ROOT / "domains" / "hexapod_continuous.tops"
LINE = 'environment hexapod(actions = "gait", continuous = true, tilings = 8)'
LINE_NO = 1 + SOURCE.read_text(encoding="utf-8").splitlines().index(LINE)

needs_pybullet = pytest.mark.skipif(
    not pybullet_available(),
    reason="pybullet is not installed (pip install 'rltops[hexapod]'); the dev install has it",
)

TWO_BEACONS = ("food", "nest")


# -- pure: the task's real features ------------------------------------------------------------


def test_real_features_of_one_beacon() -> None:
    task = BeaconTask()
    assert task.arena == pytest.approx(4.4)
    assert task.real_features() == (
        RealFeature("upright", 0.0, 1.0, 1),
        RealFeature("distance", 0.0, 2 * 2.2, 11),
        RealFeature("bearing", -math.pi, math.pi, 12),
    )


def test_real_features_of_two_beacons_follow_their_names_and_thresholds() -> None:
    task = BeaconTask(
        beacons=TWO_BEACONS, bins=Bins(sectors=8, distance_edges=(0.3, 0.7, 1.2, 2.0))
    )
    feats = task.real_features()
    names = [f.name for f in feats]
    assert names == ["upright", "distance_food", "bearing_food", "distance_nest", "bearing_nest"]
    assert feats[2] == RealFeature("bearing_food", -math.pi, math.pi, 8)  # one tile per sector
    far = BeaconTask(start_max=3.0, bins=Bins(distance_edges=(0.3, 0.7, 4.0)))
    assert far.arena == 8.0 and far.real_features()[1] == RealFeature("distance", 0.0, 8.0, 20)
    with pytest.raises(UsageError, match="gait action set"):
        BeaconTask(beacons=(), mode="legs").real_features()


def test_feature_vector_clips_distance_only_and_keeps_a_fallen_robots_features() -> None:
    task = BeaconTask(beacons=TWO_BEACONS)
    vec = task.feature_vector(1.0, ((0.5, -0.25), (12.0, math.nextafter(math.pi, 0.0))))
    assert vec.dtype == np.float64 and vec.shape == (5,)
    assert vec.tolist() == [1.0, 0.5, -0.25, task.arena, math.nextafter(math.pi, 0.0)]
    fallen = task.feature_vector(0.69, ((0.5, -0.25), (1.0, 0.0)))
    assert fallen.tolist() == [0.0, 0.5, -0.25, 1.0, 0.0]
    assert task.feature_vector(0.7, ((0.5, 0.0), (1.0, 0.0)))[0] == 1.0  # upright_min is in
    with pytest.raises(UsageError, match="expected 2"):
        task.feature_vector(1.0, ((0.5, 0.0),))


# -- the environment ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def env() -> Iterator[object]:
    """One beacon, default thresholds, no stride noise."""
    if not pybullet_available():
        pytest.skip("pybullet is not installed (pip install 'rltops[hexapod]')")
    from rltops.envs.hexapod import ContinuousHexapodEnv

    e = ContinuousHexapodEnv(stride_noise=0.0)
    yield e
    e.close()


def _obs(task: BeaconTask, x: float, y: float, yaw: float, beacons, up: float = 1.0):  # type: ignore[no-untyped-def]
    """An observation of the robot hand-placed at ``(x, y)`` heading ``yaw``."""
    from rltops.envs.hexapod.env import HexapodObs
    from rltops.envs.hexapod.sim import Pose

    features = task.features(x, y, yaw, beacons)
    index = task.index(up >= task.upright_min, features)
    return HexapodObs(index, Pose(x, y, 0.11, yaw, up), features)


def _b(*names: str) -> set[Atom]:
    out = {Atom("upright")}
    for name in names:
        out.add(Atom(name, ("beacon",)))
    return out


@needs_pybullet
def test_protocol_is_continuous_not_tabular(env) -> None:  # type: ignore[no-untyped-def]
    from rltops.envs.hexapod import ContinuousHexapodEnv, HexapodEnv, HexapodWorld

    assert is_continuous(env) and not is_tabular(env)
    assert not isinstance(env, Env) and not isinstance(env, HexapodEnv)
    assert isinstance(env, HexapodWorld) and isinstance(env, ContinuousHexapodEnv)
    assert not hasattr(env, "n_states") and not hasattr(env, "state_index")
    assert not hasattr(env, "features") and not hasattr(env, "feature_table")
    assert env.state_space_id.startswith("hexapod/continuous/gait/")
    assert env.actions == ("forward", "turn_left", "turn_right")
    assert env.predicates == {"upright", "facing", "facing_away", "near", "at", "far"}
    assert [f.name for f in env.real_features] == ["upright", "distance", "bearing"]
    values = env.feature_values(env.reset(0))
    assert values.dtype == np.float64 and values.shape == (3,)
    with pytest.raises(UsageError, match="gait action set"):
        ContinuousHexapodEnv(BeaconTask(beacons=(), mode="legs"))


@needs_pybullet
def test_state_space_id_changes_with_the_features() -> None:
    from rltops.envs.hexapod import ContinuousHexapodEnv, HexapodEnv

    ids = []
    for task in (
        BeaconTask(),
        BeaconTask(bins=Bins(sectors=8)),  # bearing resolution and facing threshold
        BeaconTask(bins=Bins(distance_edges=(0.3, 0.7, 3.0))),  # arena and far threshold
        BeaconTask(start_max=3.0),  # arena
    ):
        e = ContinuousHexapodEnv(task)
        try:
            ids.append(e.state_space_id)
        finally:
            e.close()
    tabular = HexapodEnv()
    try:
        ids.append(tabular.state_space_id)
    finally:
        tabular.close()
    assert len(set(ids)) == len(ids)
    assert ids[0].startswith("hexapod/continuous/") and not ids[-1].startswith("hexapod/cont")


@needs_pybullet
def test_features_and_atoms_at_hand_placed_poses(env) -> None:  # type: ignore[no-untyped-def]
    task = env.task
    half = math.pi / 2
    cases = [
        # robot (x, y, yaw), beacon, up → feature values, atoms
        ((0.0, 0.0, 0.0), (0.2, 0.0), 1.0, [1.0, 0.2, 0.0], _b("facing", "at", "near")),
        ((1.0, 1.0, half), (1.0, 3.0), 1.0, [1.0, 2.0, 0.0], _b("facing")),
        ((0.0, 0.0, 0.0), (0.0, 0.5), 1.0, [1.0, 0.5, half], _b("near")),
        ((0.0, 0.0, 0.0), (0.0, -2.5), 1.0, [1.0, 2.5, -half], _b("far")),
        ((0.0, 0.0, 0.0), (-3.0, 0.0), 1.0, [1.0, 3.0, -math.pi], _b("facing_away", "far")),
        ((0.0, 0.0, math.pi), (-0.6, 0.0), 1.0, [1.0, 0.6, 0.0], _b("facing", "near")),
        ((0.0, 0.0, 0.0), (10.0, 0.0), 1.0, [1.0, task.arena, 0.0], _b("facing", "far")),
        ((0.0, 0.0, 0.0), (0.2, 0.0), 0.5, [0.0, 0.2, 0.0], set()),  # fallen: no atom
    ]
    for (x, y, yaw), beacon, up, values, atoms in cases:
        obs = _obs(task, x, y, yaw, (beacon,), up)
        assert env.feature_values(obs).tolist() == pytest.approx(values, abs=1e-15), beacon
        assert env.atoms(obs) == atoms, (beacon, up)


def _raw(distance: float, bearing: float, up: float = 1.0, index: int = 1):  # type: ignore[no-untyped-def]
    """An observation with these raw features (one beacon) and a level pose."""
    from rltops.envs.hexapod.env import HexapodObs
    from rltops.envs.hexapod.sim import Pose

    return HexapodObs(index, Pose(0.0, 0.0, 0.11, 0.0, up), ((distance, bearing),))


@needs_pybullet
def test_thresholds_are_the_bin_edges(env) -> None:  # type: ignore[no-untyped-def]
    def at(distance: float, bearing: float = 0.0) -> set[str]:
        return {a.predicate for a in env.atoms(_raw(distance, bearing))}

    below = math.nextafter
    assert at(below(0.3, 0)) >= {"at", "near"} and "at" not in at(0.3)
    assert "near" in at(below(0.7, 0)) and "near" not in at(0.7)
    assert "far" not in at(below(2.2, 0)) and "far" in at(2.2)
    edges = env.task.bins.sector_edges  # sector 0 is [edges[5], edges[6]): ±15°
    lo, hi, away_lo, away_hi = edges[5], edges[6], edges[2], edges[9]
    assert (lo, hi) == pytest.approx((math.radians(-15), math.radians(15)))
    assert (away_lo, away_hi) == pytest.approx((math.radians(-105), math.radians(105)))
    assert "facing" in at(1.0, lo) and "facing" not in at(1.0, hi)  # half-open
    assert "facing" in at(1.0, below(hi, 0)) and "facing" not in at(1.0, below(lo, -4))
    assert "facing_away" in at(1.0, away_hi) and "facing_away" not in at(1.0, below(away_hi, 0))
    assert "facing_away" in at(1.0, below(away_lo, -4)) and "facing_away" not in at(1.0, away_lo)
    assert "upright" in at(1.0) and env.atoms(_raw(1.0, 0.0, up=0.69)) == frozenset()


def _centres(edges: tuple[float, ...], top: float) -> list[float]:
    bounds = (0.0, *edges, top)
    return [(a + b) / 2 for a, b in itertools.pairwise(bounds)]


@pytest.mark.parametrize(
    ("sectors", "edges"),
    [(12, (0.3, 0.7, 1.1, 1.6, 2.2)), (8, (0.3, 0.7, 1.2, 2.0)), (4, (0.5, 1.0))],
)
@needs_pybullet
def test_atoms_agree_with_the_binned_labeller_at_bin_centres(
    sectors: int, edges: tuple[float, ...]
) -> None:
    from rltops.envs.hexapod import ContinuousHexapodEnv

    task = BeaconTask(beacons=TWO_BEACONS, bins=Bins(sectors=sectors, distance_edges=edges))
    e = ContinuousHexapodEnv(task)
    try:
        w = task.bins.width
        bearings = [(k * w + math.pi) % (2 * math.pi) - math.pi for k in range(sectors)]
        distances = _centres(edges, edges[-1] + 1.0)
        assert [task.bins.sector(b) for b in bearings] == list(range(sectors))
        assert [task.bins.distance_bin(d) for d in distances] == list(range(len(edges) + 1))
        from rltops.envs.hexapod.env import HexapodObs
        from rltops.envs.hexapod.sim import Pose

        checked = 0
        for b in bearings:
            for d in distances:
                for other in ((distances[-1], bearings[-1]), (d, b)):
                    feats = ((d, b), other)
                    index = task.index(True, feats)
                    obs = HexapodObs(index, Pose(0.0, 0.0, 0.11, 0.0, 1.0), feats)
                    assert e.atoms(obs) == task.index_atoms(index), feats
                    checked += 1
        assert checked == 2 * sectors * len(distances)
        fallen = HexapodObs(0, Pose(0.0, 0.0, 0.11, 0.0, 0.2), ((0.1, 0.0), (0.1, 0.0)))
        assert e.atoms(fallen) == frozenset() == task.index_atoms(0)
    finally:
        e.close()


@needs_pybullet
def test_features_follow_the_simulated_pose(env) -> None:  # type: ignore[no-untyped-def]
    obs = env.reset_to(((0.5, 0.5),))  # the robot stands at the origin heading +x
    values = env.feature_values(obs)
    assert values[0] == 1.0
    assert values[1] == pytest.approx(math.hypot(0.5, 0.5), abs=1e-3)
    assert values[2] == pytest.approx(math.pi / 4, abs=1e-3)
    assert env.atoms(obs) == _b()  # 0.71 m away at 45°: neither near nor facing
    obs = env.step(env.actions.index("turn_left"))
    turned = env.feature_values(obs)
    assert math.radians(15) <= values[2] - turned[2] <= math.radians(30)


@needs_pybullet
@pytest.mark.slow
def test_seeded_reset_gives_identical_features_twice() -> None:
    from rltops.envs.hexapod import ContinuousHexapodEnv, HexapodEnv

    def episode(e, seed: int) -> list[list[float]]:  # type: ignore[no-untyped-def]
        obs = e.reset(seed)
        out = [e.feature_values(obs).tolist()]
        for a in (0, 1, 0, 2):
            out.append(e.feature_values(e.step(a)).tolist())
        return out

    cont = ContinuousHexapodEnv()  # stride noise on: seeded by reset
    tab = HexapodEnv()
    try:
        first = episode(cont, 7)
        assert episode(cont, 7) == first  # a restore-based reset after an episode
        assert episode(cont, 8) != first
        beacons = cont.beacons
        # the same starts (and draws) as the tabular world's, from the same seed
        cont.reset(7)
        assert tab.reset(7).features == cont.observation.features
        assert cont.beacons == tab.beacons != beacons
        avoid = cont.reset(np.random.default_rng(0), avoid=[])
        assert avoid.features == tab.reset(np.random.default_rng(0), avoid=[]).features
    finally:
        cont.close()
        tab.close()


# -- the environment line ----------------------------------------------------------------------


def _domain(tmp_path: Path, line: str):  # type: ignore[no-untyped-def]
    from rltops.lang import load

    bad = tmp_path / "hex.tops"
    bad.write_text(SOURCE.read_text(encoding="utf-8").replace(LINE, line), encoding="utf-8")
    return load(bad)


@needs_pybullet
def test_the_shipped_domain_builds_a_continuous_world() -> None:
    from rltops import resources
    from rltops.envs import make_environment
    from rltops.envs.hexapod import ContinuousHexapodEnv
    from rltops.lang import load

    assert resources.shipped_domain("hexapod_continuous").read_bytes() == SOURCE.read_bytes()
    assert LINE in SOURCE.read_text(encoding="utf-8")
    domain = load(SOURCE)
    tabular = load(ROOT / "domains" / "hexapod.tops")
    assert domain.tops == tabular.tops and domain.goals == tabular.goals
    env = make_environment(domain)
    try:
        assert isinstance(env, ContinuousHexapodEnv) and is_continuous(env)
        assert env.task.beacons == ("beacon",)
    finally:
        env.close()


@pytest.mark.parametrize(
    ("params", "message"),
    [
        (", legs = 6", "hexapod has no parameter 'legs'"),
        (", continuous = 1", "hexapod continuous must be true or false, not 1"),
        (", continuous = false, tilings = 8", "hexapod tilings chooses a tile coding"),
        (", resolution = 4", "hexapod resolution chooses a tile coding"),
    ],
)
@needs_pybullet
def test_binding_errors_point_at_the_line(tmp_path: Path, params: str, message: str) -> None:
    from rltops.envs import make_environment

    line = f'environment hexapod(actions = "gait"{params})'
    with pytest.raises(SourceError) as info:
        make_environment(_domain(tmp_path, line))
    text = str(info.value)
    assert message in text
    assert info.value.first.span.line == LINE_NO
    assert f"{line}\n^" in text


@needs_pybullet
def test_tiling_keys_only_with_continuous_gait(tmp_path: Path) -> None:
    from rltops.envs import make_environment
    from rltops.envs.hexapod import ContinuousHexapodEnv, HexapodEnv

    line = 'environment hexapod(actions = "legs", continuous = true, memory = 4096)'
    with pytest.raises(SourceError, match="memory chooses a tile coding"):
        make_environment(_domain(tmp_path, line))
    keys = "tilings = 8, resolution = 6, memory = 65536"
    line = f'environment hexapod(actions = "gait", continuous = true, {keys}, sectors = 8)'
    env = make_environment(_domain(tmp_path, line))
    try:  # the tiling keys are left to the executor; sectors are the facing threshold
        assert isinstance(env, ContinuousHexapodEnv)
        assert env.real_features[2].resolution == 8
        assert Atom("facing", ("beacon",)) in env.atoms(_raw(1.0, math.radians(20)))  # ±22.5°
    finally:
        env.close()
    env = make_environment(_domain(tmp_path, 'environment hexapod(actions = "gait")'))
    try:
        assert isinstance(env, HexapodEnv) and env.n_states == 73  # the default stays tabular
    finally:
        env.close()
