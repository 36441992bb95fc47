"""The MiniGrid labeller against hand-checked states: doors locked and open, a carried key, a
blocked doorway, what lies beyond a locked door; on hand-drawn snapshots (no MiniGrid needed)
and on tiny seeded MiniGrid layouts; and the TR-tree of "open the red door" passes through
holding the red key."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import rltops
from rltops.gym.minigrid import Cell, Snapshot, state_atoms
from rltops.gym.missions import parse_mission
from rltops.model import Atom
from rltops.planning import build_tree

DOMAIN = rltops.load("domains/minigrid.tops")


def drawn(rows: list[str], *, direction: int = 0, carrying: tuple[str, str] | None = None,
          doors: dict[str, str] | None = None) -> Snapshot:  # fmt: skip
    """A snapshot from text: ``#`` wall, ``.`` empty, ``A`` the agent, ``G`` goal, lower-case
    ``k``/``b``/``x`` a red key / ball / box, ``D`` a red door (``doors``: its state,
    ``locked`` by default, or ``open``/``closed``)."""
    cells: dict[tuple[int, int], Cell] = {}
    agent = (0, 0)
    state = (doors or {}).get("red", "locked")
    for y, row in enumerate(rows):
        for x, ch in enumerate(row):
            if ch == "#":
                cells[(x, y)] = Cell("wall", "grey")
            elif ch == "G":
                cells[(x, y)] = Cell("goal", "green")
            elif ch in "kbx":
                cells[(x, y)] = Cell({"k": "key", "b": "ball", "x": "box"}[ch], "red")
            elif ch == "D":
                cells[(x, y)] = Cell("door", "red", state == "open", state == "locked")
            elif ch == "A":
                agent = (x, y)
    return Snapshot(len(rows[0]), len(rows), cells, agent, direction, carrying)


ROOM = ["#####", "#A#G#", "#kD.#", "#..##", "#####"]


def names(atoms: frozenset[Atom]) -> set[str]:
    return {str(a) for a in atoms}


def test_a_locked_door_with_the_goal_beyond() -> None:
    got = names(state_atoms(drawn(ROOM)))
    assert got == {
        "handempty", "locked(red)", "reachable(door,red)", "reachable(key,red)",
        "goal_beyond(red)", "blocked(red)",
    }  # fmt: skip


def test_an_open_door_makes_the_goal_reachable() -> None:
    got = names(state_atoms(drawn(ROOM, doors={"red": "open"})))
    assert {"open(red)", "goal_reachable", "reachable(door,red)"} <= got
    assert not any(a.startswith(("locked", "goal_beyond")) for a in got)


def test_a_closed_unlocked_door_is_passed_by_going_to_things() -> None:
    got = names(state_atoms(drawn(ROOM, doors={"red": "closed"})))
    assert "goal_reachable" in got and "open(red)" not in got and "locked(red)" not in got


def test_a_carried_key_facing_the_door() -> None:
    rows = ["#####", "#.#G#", "#AD.#", "#..##", "#####"]
    got = names(state_atoms(drawn(rows, direction=0, carrying=("key", "red"))))
    assert {"holding(key,red)", "facing(door,red)", "locked(red)", "goal_beyond(red)"} <= got
    assert "handempty" not in got and "blocked(red)" not in got


def test_a_ball_in_the_doorway_blocks_it_and_a_box_hides_its_key() -> None:
    rows = ["######", "#A.bD.#"[:6], "#....#", "######"]
    snap = drawn(rows, doors={"red": "closed"})
    cells = dict(snap.cells)
    cells[(1, 2)] = Cell("box", "blue", contains=("key", "red"))
    hidden = Snapshot(snap.width, snap.height, cells, snap.agent, 0)
    got = names(state_atoms(hidden))
    assert {"blocked(red)", "hidden(key,red)", "reachable(ball,red)", "reachable(box,blue)"} <= got


def test_a_carried_box_still_hides_its_key() -> None:
    # MiniGrid lets the agent pick a box up with its contents (ObstructedMaze's agents do):
    # the key stays hidden, so the tree can still plan to open the box (after dropping it)
    snap = drawn(["#####", "#A..#", "#####"])
    carried = Snapshot(snap.width, snap.height, snap.cells, snap.agent, 0, ("box", "grey"),
                       carried_contents=("key", "red"))  # fmt: skip
    got = names(state_atoms(carried))
    assert {"holding(box,grey)", "hidden(key,red)"} <= got and "handempty" not in got


def test_items_next_to_each_other_are_beside() -> None:
    rows = ["#####", "#Akb#", "#####"]
    got = names(state_atoms(drawn(rows)))
    assert {"beside(key,red,ball,red)", "beside(ball,red,key,red)", "facing(key,red)"} <= got


def test_of_two_doors_of_one_colour_the_locked_one_is_the_door() -> None:
    # KeyCorridor: the ball's room behind a locked red door, and another red door open. The open
    # one must not make open(red) hold (the tree would go "through" it to the ball).
    rows = ["#######", "#A..#b#", "#k..D.#", "#.O.#.#", "#.#.###", "#######"]
    snap = drawn(rows)
    cells = dict(snap.cells)
    cells[(2, 3)] = Cell("door", "red", True, False)  # the open red door
    base = Snapshot(snap.width, snap.height, cells, snap.agent, 0)
    got = names(state_atoms(base))
    assert {"locked(red)", "reachable(door,red)", "beyond(ball,red,red)"} <= got
    assert "open(red)" not in got
    # facing the open red door is not facing "the red door"; facing the locked one is
    facing_open = Snapshot(snap.width, snap.height, cells, (2, 2), 1, ("key", "red"))
    assert not any(a.startswith("facing") for a in names(state_atoms(facing_open)))
    facing_locked = Snapshot(snap.width, snap.height, cells, (3, 2), 0, ("key", "red"))
    assert "facing(door,red)" in names(state_atoms(facing_locked))
    # once the locked door is open, both are the red door again: open(red), the ball reachable
    cells[(4, 2)] = Cell("door", "red", True, False)
    opened = names(state_atoms(Snapshot(snap.width, snap.height, cells, snap.agent, 0)))
    assert {"open(red)", "reachable(ball,red)"} <= opened and "locked(red)" not in opened


def test_the_tree_for_open_the_red_door_passes_through_holding_the_red_key() -> None:
    (goal,) = parse_mission("open the red door").resolve(())
    start = state_atoms(drawn(["#####", "#A#G#", "#.D.#", "#k.##", "#####"]))
    tree = build_tree(DOMAIN, goal, mode="lazy", initial=start, search="astar")
    assert tree.result.status.name == "SOLVED"
    conditions = [{str(lit) for lit in tree.condition(n)} for n in tree.nodes()]
    tops = [tree.top(n).name for n in tree.nodes() if tree.top(n) is not None]
    assert any("holding(key,red)" in c for c in conditions)
    assert {
        "go_to(key,red)",
        "pickup(key,red)",
        "carry_to(door,red,key,red)",
        "unlock(red)",
    } <= set(tops)


minigrid = pytest.importorskip("minigrid", reason="the MiniGrid world needs rltops[minigrid]")


def doorkey(seed: int) -> Any:
    from rltops.envs import make_environment

    env = make_environment(DOMAIN)
    env.reset(seed)
    return env


def test_doorkey_at_a_seed_hand_checked() -> None:
    env = doorkey(0)
    raw = env.env.unwrapped
    snap = env.snapshot()
    door = next(p for p, c in snap.cells.items() if c.kind == "door")
    key = next(p for p, c in snap.cells.items() if c.kind == "key")
    assert snap.cells[door].is_locked and snap.cells[door].colour == "yellow"
    assert tuple(raw.agent_pos) == snap.agent
    got = names(env.current_atoms())
    assert {"locked(yellow)", "handempty", "goal_beyond(yellow)", "reachable(key,yellow)"} <= got
    # the key carried, the door unlocked and opened by hand: what the labeller then reports
    raw.grid.set(*key, None)
    raw.carrying = minigrid.core.world_object.Key("yellow")
    raw.grid.get(*door).is_locked = False
    raw.grid.get(*door).is_open = True
    got = names(env.current_atoms())
    assert {"holding(key,yellow)", "open(yellow)", "goal_reachable"} <= got
    assert "locked(yellow)" not in got and "handempty" not in got


def test_a_box_picked_up_in_minigrid_still_hides_its_key() -> None:
    env = doorkey(0)
    raw = env.env.unwrapped
    box = minigrid.core.world_object.Box("grey")
    box.contains = minigrid.core.world_object.Key("red")
    raw.carrying = box
    got = names(env.current_atoms())
    assert {"holding(box,grey)", "hidden(key,red)"} <= got


def test_the_world_observes_the_view_and_heading_only() -> None:
    env = doorkey(3)
    obs = env.reset(3)
    assert set(obs) == {"direction", "image"} and obs["image"].shape == (7, 7, 3)
    assert env.mission == "use the key to open the door and then get to the goal"
    stages = env.mission_goals()
    assert [str(g.condition[0]) for g in stages] == ["open(yellow)", "at_goal"]


def test_another_id_needs_no_change_but_the_id() -> None:
    from rltops.envs import make_environment

    text = (
        Path("domains/minigrid.tops")
        .read_text()
        .replace("MiniGrid-DoorKey-5x5-v0", "MiniGrid-Unlock-v0")
    )
    env = make_environment(rltops.loads(text, name="unlock.tops"))
    env.reset(1)
    assert env.mission == "open the door"
    ((lit,),) = [g.condition for g in env.mission_goals()]
    assert lit.atom.predicate == "open" and lit.atom.args[0] in {
        "red",
        "green",
        "blue",
        "purple",
        "yellow",
        "grey",
    }


def test_a_bad_id_is_an_error_at_the_environment_line() -> None:
    from rltops.envs import make_environment
    from rltops.errors import RltopsError

    text = (
        Path("domains/minigrid.tops")
        .read_text()
        .replace("MiniGrid-DoorKey-5x5-v0", "MiniGrid-Nope-v0")
    )
    with pytest.raises(RltopsError, match=r"bad.tops:\d+:\d+: error: .*MiniGrid-Nope-v0"):
        make_environment(rltops.loads(text, name="bad.tops"))
