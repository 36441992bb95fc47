"""The PyBullet hexapod: URDF, gait, labeller, physics, determinism, the registry and the CLI.

Pure tests run everywhere; physics tests skip (with the reason) only when pybullet
is absent — the dev install includes it.  All the physics here is a few seconds.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from rltops.envs.hexapod import (
    LEG_MOVES,
    BeaconTask,
    Bins,
    GaitParams,
    HexapodSpec,
    LegConfig,
    joint_names,
    pybullet_available,
    urdf_text,
)
from rltops.envs.hexapod.gait import cycle_targets, move_targets, rest_pose
from rltops.errors import UsageError
from rltops.model import Atom

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = Path(__file__).parent / "data" / "hexapod.urdf"

needs_pybullet = pytest.mark.skipif(
    not pybullet_available(),
    reason="pybullet is not installed (pip install 'rltops[hexapod]'); the dev install has it",
)

# -- pure: URDF, gait, bins and the labeller ---------------------------------------------------


def test_urdf_matches_golden_text() -> None:
    assert urdf_text() == GOLDEN.read_text(encoding="utf-8")


def test_urdf_name_is_xml_escaped() -> None:
    import xml.etree.ElementTree as ET

    name = "a\"<b>&'c"
    assert ET.fromstring(urdf_text(name=name).split("\n", 1)[1]).get("name") == name


def test_urdf_joints() -> None:
    text = urdf_text()
    assert len(re.findall(r'type="revolute"', text)) == 18
    assert len(re.findall(r'type="fixed"', text)) == 0
    two = urdf_text(HexapodSpec(dof=2))
    assert len(re.findall(r'type="revolute"', two)) == 12
    assert len(re.findall(r'type="fixed"', two)) == 6
    assert joint_names()[:3] == ("lf_coxa", "lf_femur", "lf_tibia")
    assert len(joint_names(HexapodSpec(dof=2))) == 12


def test_spec_checks() -> None:
    with pytest.raises(UsageError, match="2 or 3"):
        HexapodSpec(dof=4)
    with pytest.raises(UsageError, match="positive"):
        HexapodSpec(body_mass=0)
    assert HexapodSpec().stand_height == pytest.approx(0.11)


@pytest.mark.parametrize("primitive", ["forward", "back", "turn_left", "turn_right", "stop"])
def test_gait_cycles_start_and_end_at_rest(primitive: str) -> None:
    spec, params = HexapodSpec(), GaitParams()
    table = cycle_targets(spec, params, primitive)
    assert table.shape == (params.cycle_steps, 18)
    np.testing.assert_allclose(table[-1], rest_pose(spec), atol=1e-12)
    assert np.abs(table[:, 0::3]).max() <= params.stride + 1e-12  # coxa swing
    # three feet are always down: per control step, at most one tripod lifted
    lifted = table[:, 1::3] < -1e-9
    assert (lifted.sum(axis=1) <= 3).all()


def test_gait_unknown_primitive() -> None:
    with pytest.raises(UsageError, match="unknown gait primitive"):
        cycle_targets(HexapodSpec(), GaitParams(), "moonwalk")


def test_leg_configs_and_moves() -> None:
    assert {LegConfig.from_index(i).index for i in range(16)} == set(range(16))
    start = LegConfig()
    assert LEG_MOVES == ("A_lift", "A_swing", "B_lift", "B_swing")
    assert start.after(0) == LegConfig(a_up=True, a_fore=True)  # A_lift
    assert start.after(0).after(0) == start  # toggles: lifting a raised tripod lowers it
    assert start.after(3) == LegConfig(b_fore=True)  # B_swing: B was back
    for i in range(16):  # no move leaves the legs where they are; each is its own inverse
        c = LegConfig.from_index(i)
        after = [c.after(m).index for m in range(4)]
        assert sorted(after) == sorted({i ^ 8, i ^ 4, i ^ 2, i ^ 1})
        assert all(c.after(m).after(m) == c for m in range(4))
    with pytest.raises(UsageError, match="not in range"):
        start.after(4)
    spec, params = HexapodSpec(), GaitParams()
    table = move_targets(spec, params, start, start.after(2))
    assert table.shape == (params.move_steps, 18)


def _edge_values(edges: tuple[float, ...]) -> list[float]:
    out: list[float] = []
    for e in edges:
        out += [e, math.nextafter(e, -math.inf), math.nextafter(e, math.inf)]
    return out


@pytest.mark.parametrize("sectors", [4, 8, 12])
def test_labeller_agrees_with_discrete_state_on_bin_edges(sectors: int) -> None:
    task = BeaconTask(beacons=("food", "nest"), bins=Bins(sectors=sectors))
    bearings = [b for b in _edge_values(task.bins.sector_edges) if -math.pi <= b < math.pi]
    bearings += [-math.pi, 0.0, math.nextafter(math.pi, 0.0)]
    distances = [*_edge_values(task.bins.distance_edges), 0.0, 5.0]
    checked = 0
    for b in bearings:
        for d in distances:
            for other in ((1.0, 0.0), (d, b)):
                feats = ((d, b), other)
                index = task.index(True, feats)
                assert task.label(1.0, feats) == task.index_atoms(index), (feats, index)
                checked += 1
    assert checked > 100
    assert task.label(0.5, ((0.1, 0.0), (0.1, 0.0))) == frozenset() == task.index_atoms(0)


def test_labeller_thresholds() -> None:
    task = BeaconTask()
    w = task.bins.width
    assert Atom("facing", ("beacon",)) in task.label(1.0, ((1.0, -w / 2),))
    assert Atom("facing", ("beacon",)) not in task.label(1.0, ((1.0, w / 2),))
    assert Atom("at", ("beacon",)) in task.label(1.0, ((0.29, 0.0),))
    near = task.label(1.0, ((0.3, 0.0),))
    assert Atom("at", ("beacon",)) not in near and Atom("near", ("beacon",)) in near
    assert Atom("far", ("beacon",)) in task.label(1.0, ((2.2, 0.0),))
    assert Atom("facing_away", ("beacon",)) in task.label(1.0, ((1.0, math.pi * 0.9),))
    assert task.label(0.69, ((1.0, 0.0),)) == frozenset()


def test_legs_labeller_on_progress_edges() -> None:
    task = BeaconTask(beacons=(), mode="legs")
    assert task.n_states == 1 + 16 * 5
    for p in _edge_values(task.bins.progress_edges):
        for legs in (0, 15):
            index = task.index(True, legs=legs, progress=p)
            assert task.label(1.0, progress=p) == task.index_atoms(index)
    assert Atom("advanced") in task.label(1.0, progress=0.1)


def test_beacon_draws_are_seeded() -> None:
    task = BeaconTask(beacons=("food", "nest"))
    a = task.draw_beacons(np.random.default_rng(3))
    assert a == task.draw_beacons(np.random.default_rng(3))
    assert math.dist(*a) >= task.separation
    for x, y in a:
        assert task.start_min <= math.hypot(x, y) <= task.start_max


# -- physics ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def env():  # type: ignore[no-untyped-def]
    if not pybullet_available():
        pytest.skip("pybullet is not installed (pip install 'rltops[hexapod]')")
    from rltops.envs.hexapod import HexapodEnv

    e = HexapodEnv(stride_noise=0.0)
    yield e
    e.close()


@needs_pybullet
def test_urdf_loads_with_18_revolute_joints(env) -> None:  # type: ignore[no-untyped-def]
    import pybullet as pb

    assert len(env.sim.joints) == 18
    cid = env.sim._cid
    kinds = [
        pb.getJointInfo(env.sim.robot, j, physicsClientId=cid)[2]
        for j in range(pb.getNumJoints(env.sim.robot, physicsClientId=cid))
    ]
    assert kinds.count(pb.JOINT_REVOLUTE) == 18
    pose = env.reset_to(((1.5, 0.0),)).pose
    assert pose.z == pytest.approx(0.11, abs=0.01)
    assert pose.up > 0.999


@needs_pybullet
def test_forward_cycle_distance(env) -> None:  # type: ignore[no-untyped-def]
    start = env.reset_to(((1.5, 0.0),)).pose
    end = env.step(env.actions.index("forward")).pose
    assert 0.08 <= end.x - start.x <= 0.2
    assert abs(end.y - start.y) < 0.03


@pytest.mark.parametrize("turn,sign", [("turn_left", 1), ("turn_right", -1)])
@needs_pybullet
def test_turn_cycle_angle(env, turn: str, sign: int) -> None:  # type: ignore[no-untyped-def]
    start = env.reset_to(((1.5, 0.0),)).pose
    end = env.step(env.actions.index(turn)).pose
    turned = math.degrees(end.yaw - start.yaw) * sign
    assert 15 <= turned <= 30
    assert math.hypot(end.x - start.x, end.y - start.y) < 0.03


@needs_pybullet
def test_legs_toggles_walk_the_hand_written_tripod_gait() -> None:
    """The eight-move tripod gait in toggles walks forward; every move changes the state."""
    from rltops.envs.hexapod import HexapodEnv

    legs = HexapodEnv(BeaconTask(beacons=(), mode="legs"))
    try:
        obs = legs.reset(0)
        # B up, A back, B fore, B down, A up, B back, A fore, A down: back at the start pose
        gait = ["B_lift", "A_swing", "B_swing", "B_lift", "A_lift", "B_swing", "A_swing", "A_lift"]
        for m in gait:
            before = obs.legs
            obs = legs.step(legs.actions.index(m))
            assert obs.legs != before
        assert obs.legs == LegConfig().index
        assert 0.1 <= obs.progress <= 0.35  # about 0.2 m per cycle
        assert legs.atoms(obs) == frozenset({Atom("upright"), Atom("advanced")})
    finally:
        legs.close()


def _episode(e, seed: int, actions: list[int]) -> list[tuple[float, ...]]:  # type: ignore[no-untyped-def]
    e.reset(seed)
    out = [e.sim.state_vector()]
    for a in actions:
        obs = e.step(a)
        out.append((*e.sim.state_vector(), float(obs.index)))
    return out


@needs_pybullet
@pytest.mark.slow
def test_seeded_episode_is_bit_identical() -> None:
    from rltops.envs.hexapod import HexapodEnv

    acts = [0, 1, 0, 2, 0, 0]
    first = HexapodEnv()  # stride noise on: seeded by reset
    try:
        a = _episode(first, 7, acts)
        b = _episode(first, 7, acts)  # a restore-based reset after an episode
        first.step(1)
        c = _episode(first, 7, acts)
    finally:
        first.close()
    second = HexapodEnv()
    try:
        d = _episode(second, 7, acts)  # a fresh world
        e = _episode(second, 8, acts)
    finally:
        second.close()
    assert a == b == c == d
    assert a != e


@needs_pybullet
def test_labeller_agrees_with_env_atoms(env) -> None:  # type: ignore[no-untyped-def]
    obs = env.reset(np.random.default_rng(0))
    for a in (0, 1, 0, 2):
        assert env.label(obs) == env.atoms(obs)
        obs = env.step(a)
    assert env.label(obs) == env.atoms(obs)


@needs_pybullet
def test_registry_builds_the_shipped_domains() -> None:
    from rltops.envs import make_environment
    from rltops.lang import load

    one = make_environment(load(ROOT / "domains" / "hexapod.tops"))
    two = make_environment(load(ROOT / "domains" / "hexapod_two_beacons.tops"))
    walk = make_environment(load(ROOT / "domains" / "hexapod_walk.tops"))
    try:
        assert one.n_states == 73 and one.actions == ("forward", "turn_left", "turn_right")
        assert two.n_states == 1 + 40 * 40 and two.task.beacons == ("food", "nest")
        assert walk.n_states == 81 and walk.actions == LEG_MOVES
        obs = walk.reset(0)
        assert walk.atoms(obs) == frozenset({Atom("upright")})
    finally:
        for e in (one, two, walk):
            e.close()


@needs_pybullet
def test_binding_errors(tmp_path: Path) -> None:
    from rltops.envs import make_environment
    from rltops.errors import SourceError
    from rltops.lang import load

    src = (ROOT / "domains" / "hexapod.tops").read_text(encoding="utf-8")
    bad = tmp_path / "bad.tops"
    bad.write_text(src.replace('actions = "gait"', 'actions = "gait", legs = 6'), encoding="utf-8")
    with pytest.raises(SourceError, match="no parameter 'legs'"):
        make_environment(load(bad))
    bad.write_text(src.replace('actions = "gait"', 'actions = "wheels"'), encoding="utf-8")
    with pytest.raises(SourceError, match="unknown hexapod action set"):
        make_environment(load(bad))


@needs_pybullet
@pytest.mark.slow
def test_learning_and_greedy_episode_smoke() -> None:
    from rltops.envs import make_environment
    from rltops.exec import ExecutorConfig, PlanExecutor
    from rltops.exec.evaluate import greedy_episode, walk_distance
    from rltops.lang import load

    domain = load(ROOT / "domains" / "hexapod.tops")
    env = make_environment(domain)
    try:
        ex = PlanExecutor(domain, "at_beacon", env, ExecutorConfig(step_cap=15), rng=0)
        rec = ex.trial()  # seed 0: orient, then approach, which the 15-cycle cap cuts
        assert (rec.tops_used, rec.successes, rec.failures) == (("orient", "approach"), 2, 1)
        start = env.reset_to(((0.45, 0.0),))  # near, facing: dock walks straight in
        ep = greedy_episode(ex, start, max_steps=10)
        assert ep.reached and ep.tops == ("dock", "dock")
    finally:
        env.close()
    walk_domain = load(ROOT / "domains" / "hexapod_walk.tops")
    walk = make_environment(walk_domain)
    try:
        ex = PlanExecutor(walk_domain, "walked", walk, ExecutorConfig(step_cap=5), rng=0)
        ex.trial()
        # seed 0, five learning cycles: the walker has not learnt to walk yet (pinned)
        assert walk_distance(ex, seconds=0.6) == pytest.approx(0.0007749660313174276, rel=1e-6)
    finally:
        walk.close()


def test_cli_urdf(capsys: pytest.CaptureFixture[str]) -> None:
    from rltops.cli import main

    assert main(["hexapod", "urdf"]) == 0
    assert capsys.readouterr().out == GOLDEN.read_text(encoding="utf-8")
    assert main(["hexapod", "urdf", "--dof", "2"]) == 0
    assert capsys.readouterr().out.count('type="revolute"') == 12


@needs_pybullet
@pytest.mark.slow
def test_cli_run_films_a_greedy_episode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rltops.cli import main
    from rltops.envs import make_environment
    from rltops.exec import ExecutorConfig, PlanExecutor
    from rltops.lang import load

    domain = load(ROOT / "domains" / "hexapod.tops")
    env = make_environment(domain)
    try:
        ex = PlanExecutor(domain, "at_beacon", env, ExecutorConfig(step_cap=2), rng=0)
        ex.trial()
        ex.library.save(tmp_path / "q")
    finally:
        env.close()
    gif = tmp_path / "run.gif"
    argv = ["run", str(ROOT / "domains" / "hexapod.tops"), "--load", str(tmp_path / "q")]
    code = main([*argv, "--max-steps", "2", "--video", str(gif)])
    out = capsys.readouterr().out
    assert code == 1  # two cycles do not reach the beacon: the exit code says so
    assert "2 primitives: did NOT reach the goal at_beacon" in out and "wrote" in out
    assert gif.read_bytes()[:6] == b"GIF89a"
    assert main([*argv, "--video", str(tmp_path / "x.avi")]) == 2  # a usage error
    assert "gif" in capsys.readouterr().err
