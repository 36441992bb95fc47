"""MiniGrid fully observed, for tables (``environment minigrid(…, observe = "state")``): the state
index round-trips against MiniGrid itself, its labels are the labeller's, its features are
named for ``sees``, the tabular learners learn the shipped example (both engines, the CLI and
the library), and what cannot be indexed is refused in one line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("minigrid", reason="the MiniGrid world needs rltops[minigrid]")

import rltops
from rltops.cli import main
from rltops.envs import make_environment
from rltops.errors import RltopsError
from rltops.exec import Engine, ExecutorConfig, PlanExecutor
from rltops.exec.core import compiled_unavailable
from rltops.exec.executor import abstraction
from rltops.gym.minigrid import (
    ACTIONS,
    MiniGridStateWorld,
    grid_state,
    snapshot,
    state_atoms,
    state_snapshot,
    state_world,
)
from rltops.gym.minigrid_layout import parse_minigrid_layout
from rltops.gym.minigrid_state import CLOSED, LOCKED, MAX_STATES, OPEN, GridState, StateIndex

ROOT = Path(__file__).resolve().parents[2]
DOORKEY = ROOT / "domains" / "doorkey_tabular.tops"
GENERIC = ROOT / "domains" / "minigrid.tops"

BOX = """
##########
##A>..Xb##
##......##
##########

Xb holds Kr
"""
"""A box holding the red key: opening it puts the key where the box was."""


def _doorkey() -> MiniGridStateWorld:
    env = make_environment(rltops.load(DOORKEY))
    assert isinstance(env, MiniGridStateWorld)
    return env


SOLUTION = (1, 2, 3, 0, 5, 2, 2, 1, 2)
"""The doorkey layout's shortest way: right (south), forward, pick up the key, left (east),
toggle (the door unlocks and opens), forward twice, right (south), forward onto the goal."""


def _walk(world: MiniGridStateWorld, seed: int, steps: int, script: tuple[int, ...] = ()) -> int:
    """``script``'s actions, then a seeded random walk, stepped through MiniGrid, checking at
    every step that the table says where MiniGrid went and that the index decodes to MiniGrid's
    own full state; returns how many episodes it saw end on their own (not by max_steps)."""
    rng = np.random.default_rng(seed)
    obs, ended = world.reset(seed), 0
    index = world.index
    for i in range(steps):
        a = script[i] if i < len(script) else int(rng.integers(len(ACTIONS)))
        after = world.step(a)
        assert after == world.next_state[obs * len(ACTIONS) + a]  # the table is MiniGrid's
        snap = snapshot(world.env)
        decoded = index.decode(after)
        assert state_snapshot(index, decoded) == snap  # index → decode → the same state
        assert index.encode(grid_state(index, world.env)) == after
        assert world.state_atoms(after) == state_atoms(snap)
        obs = after
        assert bool(world.terminal[after]) == world.terminated
        if world.episode_over:  # the goal square, or MiniGrid's max_steps
            ended += world.terminated
            obs = world.reset()
    return ended


def test_the_index_round_trips_on_a_seeded_walk() -> None:
    world = _doorkey()
    assert world.n_states == 5 * 5 * 4 * 3 * 6 and len(world.reachable) == 270
    assert _walk(world, seed=3, steps=1500, script=SOLUTION) >= 1  # onto the goal square


def test_a_box_two_stage_mission_round_trips() -> None:
    """A box opened, the key it held, the mission's ``stage`` digit: decoded as MiniGrid has
    them, and the mission met in order ends the episode."""
    layout = parse_minigrid_layout(BOX, path="box.txt")
    world = state_world(layout, "pick up the blue box, then pick up the red key")
    names = [f.name for f in world.features]
    assert names == ["x", "y", "dir", "carrying", "box_blue", "key_red", "stage"]
    assert [f.size for f in world.features[4:]] == [6 + 2, 6 + 2, 2]  # + carried, opened / in box
    path = (2, 3, 4, 5, 3)  # forward, pick up the box, drop it back, open it, pick up the key
    assert _walk(world, seed=0, steps=1200, script=path) >= 1  # MiniGrid ends it as the table
    s = world.state_index(world.reset(0))
    seen = []
    for a in path:
        s = int(world.next_state[s * len(ACTIONS) + a])
        seen.append(world.index.decode(s))
    assert [st.stage for st in seen] == [0, 1, 1, 1, 1] and world.terminal[s]  # box, then key
    where = world.index.places.index((3, 1))
    assert seen[3].places == (6 + 1, where)  # the box opened, the key where the box was
    assert "holding(key,red)" in {str(a) for a in world.state_atoms(s)}
    for state in world.reachable[:400:7]:  # set_state writes what the index says into MiniGrid
        assert world.set_state(state) == state
        assert world.index.encode(grid_state(world.index, world.env)) == state


def test_labels_of_hand_checked_states() -> None:
    world = _doorkey()
    index = world.index
    start = index.start
    assert start == GridState((1, 1), 0, (LOCKED,), (index.places.index((1, 3)),))

    def atoms(state: GridState) -> set[str]:
        return {str(a) for a in world.state_atoms(index.encode(state))}

    assert atoms(start) == {
        "handempty", "locked(yellow)", "reachable(door,yellow)", "reachable(key,yellow)",
        "goal_beyond(yellow)",
    }  # fmt: skip
    carried = GridState((1, 2), 0, (LOCKED,), (index.carried,))
    assert atoms(carried) == {
        "holding(key,yellow)", "facing(door,yellow)", "locked(yellow)",
        "reachable(door,yellow)", "goal_beyond(yellow)",
    }  # fmt: skip
    opened = GridState((1, 2), 0, (OPEN,), (index.carried,))
    assert atoms(opened) == {
        "holding(key,yellow)", "facing(door,yellow)", "open(yellow)", "reachable(door,yellow)",
        "goal_reachable",
    }  # fmt: skip
    closed = GridState((3, 2), 1, (CLOSED,), (index.places.index((1, 3)),))  # key put back
    assert index.encode(closed) in world.reachable
    assert atoms(closed) == {
        "handempty", "goal_reachable", "reachable(door,yellow)", "reachable(key,yellow)",
    }  # fmt: skip
    on_goal = world.next_state[
        index.encode(GridState((3, 2), 1, (OPEN,), (index.carried,))) * 7 + 2
    ]
    assert world.terminal[on_goal] and "at_goal" in {str(a) for a in world.state_atoms(on_goal)}
    table = world.feature_table()
    assert table[index.encode(carried)].tolist() == [1, 2, 0, 1, LOCKED, index.carried]
    in_wall = index.encode(GridState((2, 1), 0, (LOCKED,), (0,)))  # no episode goes there
    assert world.state_atoms(in_wall) == frozenset()
    assert set(world.next_state[in_wall * 7 : in_wall * 7 + 7].tolist()) == {in_wall}


def test_features_are_named_and_sees_narrows_a_module(tmp_path: Path) -> None:
    world = _doorkey()
    assert [str(f) for f in world.features] == [
        "x:5", "y:5", "dir:4", "carrying:2", "door_yellow:3", "key_yellow:6",
    ]  # fmt: skip
    line = 'environment minigrid(layout = "doorkey.txt", mission = "get to the green goal square", observe = "state")'  # fmt: skip
    text = (
        GENERIC.read_text(encoding="utf-8")
        .replace(
            "top go_to_goal pre goal_reachable post at_goal",
            "top go_to_goal pre goal_reachable post at_goal sees x, y, dir",
        )
        .replace('environment minigrid(id = "MiniGrid-DoorKey-5x5-v0")', line)
    )
    assert "sees x, y, dir" in text and "observe" in text
    layout = (ROOT / "domains" / "layouts" / "doorkey.txt").read_text(encoding="utf-8")
    (tmp_path / "doorkey.txt").write_text(layout, encoding="utf-8")
    (tmp_path / "seeing.tops").write_text(text, encoding="utf-8")
    domain = rltops.load(tmp_path / "seeing.tops")
    env = make_environment(domain)
    assert isinstance(env, MiniGridStateWorld)
    sizes, rows = abstraction(domain.tops, env, domain)
    k = next(i for i, t in enumerate(domain.tops) if t.name == "go_to_goal")
    assert sizes[k] == 5 * 5 * 4 and rows is not None
    s = env.index.encode(GridState((3, 2), 1, (OPEN,), (env.index.carried,)))
    assert rows[k][s] == (3 * 5 + 2) * 4 + 1  # x, y, dir of the state, nothing else
    (tmp_path / "blind.tops").write_text(
        text.replace("sees x, y, dir", "sees x, colour"), encoding="utf-8"
    )
    blind = rltops.load(tmp_path / "blind.tops")
    with pytest.raises(RltopsError, match=r"sees 'colour', which the world does not have: the "
                       r"world's features are x, y, dir, carrying, door_yellow, key_yellow"):  # fmt: skip
        PlanExecutor(blind, "goal_square", make_environment(blind), rng=0)


def _run(domain: rltops.Domain, engine: Engine, **kw: Any) -> tuple[Any, ...]:
    env = make_environment(domain)
    assert isinstance(env, MiniGridStateWorld)
    ex = PlanExecutor(domain, "square", env, ExecutorConfig(engine=engine, **kw), rng=5)
    assert ex.engine is engine
    records = ex.trials(40)
    used = {t for r in records for t in r.tops_used}
    tables = b"".join(
        ex.greedy_module(k).q.tobytes() for k, t in enumerate(ex.tops) if t.name in used
    )
    lengths = ex.greedy_lengths(list(env.reachable[1:60]))
    return records, tables, lengths, ex.greedy_path(env.reachable[0], ties="first")


@pytest.mark.numba
@pytest.mark.skipif(compiled_unavailable() is not None, reason="numba is missing")
@pytest.mark.parametrize(
    "kw", [{}, {"concurrent": True, "learner": "q"}], ids=["c-trace", "q-concurrent"]
)
def test_the_engines_agree_on_the_fully_observed_world(kw: dict[str, Any]) -> None:
    domain = rltops.load(DOORKEY)
    python = _run(domain, Engine.PYTHON, **kw)
    assert python == _run(domain, Engine.COMPILED, **kw)
    assert any(r.successes for r in python[0])


def test_rltops_learn_learns_the_mission_and_run_reaches_the_goal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lib, out = tmp_path / "lib", tmp_path / "out"
    args = ["--trials", "150", "--runs", "1", "--seed", "0"]
    assert main(["learn", str(DOORKEY), *args, "--save", str(lib), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "doorkey_tabular goal square: 1 run(s) × 150 trials with c-trace" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert (
        summary["greedy_states"] > 200
        and summary["greedy_reached_mean"] > 0.9 * summary["greedy_states"]
    )
    assert main(["run", str(DOORKEY), "--load", str(lib)]) == 0  # greedy from the start
    shown = capsys.readouterr().out
    assert "reached the goal square (shortest path: 9 steps)" in shown


def test_the_library_learns_it_too() -> None:
    domain = rltops.load(DOORKEY)
    result = rltops.learn(domain, "square", trials=150, runs=1, seed=0)
    summary = result.summary()
    assert summary["last_20_mean_length"] < 40 and summary["greedy_reached_mean"] > 200


def test_an_id_with_one_layout_is_indexed_and_random_starts_are_its_starts(tmp_path: Path) -> None:
    def env_of(env_id: str) -> Any:
        path = tmp_path / "empty.tops"
        path.write_text(
            f'domain empty\nimport "{GENERIC}"\ngoal g = at_goal\n'
            f'environment minigrid(id = "{env_id}", observe = "state")\n',
            encoding="utf-8",
        )
        return make_environment(rltops.load(path))

    fixed = env_of("MiniGrid-Empty-5x5-v0")
    assert fixed.start_states() == (fixed.state_index(fixed.reset(0)),)
    anywhere = env_of("MiniGrid-Empty-Random-5x5-v0")  # the agent starts anywhere free
    assert len(anywhere.start_states()) == 8 * 4
    assert {anywhere.state_index(anywhere.reset(s)) for s in range(6)} <= set(
        anywhere.start_states()
    )
    assert _walk(fixed, seed=1, steps=300) >= 1


_ROW = "##" + ".." * 4 + "##\n"
_BIG_ROW = "##" + ".." * 8 + "##\n"
LAYOUTS = {
    "goal": "#" * 12 + "\n##A>....GG##\n" + _ROW * 3 + "#" * 12 + "\n",
    "twins": "#" * 12 + "\n##A>KrKrGG##\n" + _ROW * 3 + "#" * 12 + "\n",
    "big": "#" * 20 + "\n##A>KrBr........GG##\n" + _BIG_ROW * 7 + "#" * 20 + "\n",
    "wide": "#" * 12 + "\n##A>KrBrGG##\n" + _ROW * 3 + "#" * 12 + "\n",
}
"""Layouts drawn for the refusals: a goal room, two red keys, too many states for any table,
too many for the generic domain's 961 ground TOPs' tables."""


@pytest.mark.parametrize(
    ("layout", "line", "words"),
    [
        ("goal", 'id = "MiniGrid-DoorKey-5x5-v0", observe = "state"',
         'MiniGrid-DoorKey-5x5-v0 draws a new layout at every reset: a table needs one layout; '
         'learn it with --learner dqn (observe = "view")'),
        ("goal", 'id = "MiniGrid-Empty-5x5-v0", observe = "full"',
         'minigrid observe must be "view" (the egocentric view and heading, for networks) or '
         '"state" (the whole state as one index, for tables), not \'full\''),
        ("goal", 'id = "MiniGrid-Empty-5x5-v0", observe = 1', "minigrid observe must be"),
        ("goal", 'layout = "mine.txt", mission = "get to the goal", observe = true', "not True"),
        ("goal", 'layout = "mine.txt", mission = "get to the goal", observe = "state", agent_view_size = 5',
         'minigrid agent_view_size sets the egocentric view: observe = "state" reads the whole grid'),
        ("twins", 'layout = "mine.txt", mission = "get to the goal", observe = "state"',
         "has 2 red keys: a state index tells things apart by kind and colour"),
        ("big", 'layout = "mine.txt", mission = "get to the goal", observe = "state"',
         "would have 1,638,400 states (x 10 × y 10 × dir 4 × key_red 64 × ball_red 64), more "
         f"than the {MAX_STATES:,} a table may index"),
        ("wide", 'layout = "mine.txt", mission = "get to the goal", observe = "state"',
         "36,864 states × the 961 ground TOPs of mine = 35,426,304 table rows"),
    ],
)  # fmt: skip
def test_what_cannot_be_indexed_is_refused_at_the_line(
    tmp_path: Path, layout: str, line: str, words: str
) -> None:
    (tmp_path / "mine.txt").write_text(LAYOUTS[layout], encoding="utf-8")
    path = tmp_path / "mine.tops"
    path.write_text(
        f'domain mine\nimport "{GENERIC}"\nenvironment minigrid({line})\n', encoding="utf-8"
    )
    with pytest.raises(RltopsError) as err:
        make_environment(rltops.load(path))
    shown = str(err.value)
    assert f"{path}:3:1: error: " in shown and words in shown, shown


def test_a_mission_met_at_the_start_and_a_step_from_nowhere_are_refused() -> None:
    with pytest.raises(
        RltopsError, match=r"the mission \(facing\(key,red\)\) already holds at the start"
    ):
        state_world(parse_minigrid_layout("########\n##A>Kr##\n########\n"), "go to the red key")
    world = _doorkey()
    in_wall = world.index.encode(GridState((2, 1), 0, (LOCKED,), (0,)))
    assert world.set_state(in_wall) == in_wall  # written for its picture, never stepped from
    with pytest.raises(RltopsError, match=f"state {in_wall} is not one an episode of .* reaches"):
        world.step(0)
    world.set_state(world.reachable[5])
    world.step(0)


def test_check_describes_the_world(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "--env", str(DOORKEY)]) == 0
    assert (
        "environment minigrid: 7 actions, 1,800 states (270 reachable from the start), "
        "features x:5, y:5, dir:4, carrying:2, door_yellow:3, key_yellow:6"
    ) in capsys.readouterr().out


def test_the_index_alone_counts_what_changes() -> None:
    index = StateIndex(parse_minigrid_layout(BOX), stages=1)
    assert index.n_states == 5 * 4 * 4 * 8 * 8 and index.things[1].holder == 0
    for s in (0, 1, 777, index.n_states - 1):
        assert index.encode(index.decode(s)) == s
