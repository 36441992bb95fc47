"""A MiniGrid world drawn as text: the layout parses to the expected objects, MiniGrid's grid
holds them, the labeller reads the expected atoms, a mission met ends the episode with
MiniGrid's reward; bad layouts and bad ``environment`` lines are errors at their place."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import rltops
from rltops.errors import RltopsError, SourceError
from rltops.gym.minigrid_layout import LayoutCell, load_minigrid_layout, parse_minigrid_layout

PARCEL = Path("domains/layouts/parcel.txt")


def test_the_parcel_layout_parses_to_its_objects() -> None:
    layout = load_minigrid_layout(str(PARCEL))
    assert (layout.width, layout.height, layout.agent, layout.heading) == (8, 5, (1, 1), 0)
    assert layout.cells[(2, 2)] == LayoutCell("key", "red")
    assert layout.cells[(4, 2)] == LayoutCell("door", "red", is_locked=True)
    assert layout.cells[(6, 2)] == LayoutCell("ball", "purple")
    assert layout.cells[(5, 3)] == LayoutCell("box", "blue", contains=("key", "yellow"))
    assert layout.cells[(4, 1)] == LayoutCell("wall", "grey")
    assert (1, 1) not in layout.cells and (3, 2) not in layout.cells
    assert sum(c.kind == "wall" for c in layout.cells.values()) == 8 * 2 + 3 * 2 + 2


def test_every_cell_of_the_legend() -> None:
    layout = parse_minigrid_layout("##Dg..Oe##\n##GG~~Av..\n##########\n")
    # its edge is not all wall, so it is put inside a border: every cell moves by (1, 1)
    assert layout.cells[(2, 1)] == LayoutCell("door", "green")
    assert layout.cells[(4, 1)] == LayoutCell("door", "grey", is_open=True)
    assert layout.cells[(2, 2)] == LayoutCell("goal", "green")
    assert layout.cells[(3, 2)] == LayoutCell("lava", "red")
    assert (layout.agent, layout.heading) == ((4, 2), 1)


@pytest.mark.parametrize(
    ("text", "place", "words"),
    [
        ("####\n##A>Qz##\n", ":2:1:", "row 2 is 8 characters wide, row 1 is 4"),
        ("########\n##A>Qz##\n", ":2:5:", "unknown cell: a cell is two characters"),
        ("########\n##..Kr##\n", ":1:1:", "the layout has no agent"),
        ("##A>A<\n", ":1:5:", "a second agent"),
        ("##A>#\n", ":1:5:", "whole cells of two characters"),
        ("A>Xb\n\nXb contains Kr\n", ":3:1:", "a line says what a box holds"),
        ("A>Xb\n\nXb holds Qr\n", ":3:10:", "a box holds a key (K), ball (B) or box (X)"),
        ("A>XbXb\n\nXb holds Kr\n", ":3:1:", "the layout has 2 of them, not one"),
        ("\n\n", ":1:1:", "the layout is empty"),
        ("A>..\n....\n", ":1:1:", "at least 3 × 3 cells; this one is 2 × 2"),
    ],
)
def test_a_bad_layout_is_an_error_at_its_place(text: str, place: str, words: str) -> None:
    with pytest.raises(SourceError) as err:
        parse_minigrid_layout(text, path="mine.txt")
    shown = str(err.value)
    assert shown.startswith(f"mine.txt{place} error: ") and words in shown


def test_a_missing_or_wrong_file_is_one_line() -> None:
    with pytest.raises(ValueError, match="not found"):
        load_minigrid_layout("layouts/nope.txt")
    with pytest.raises(ValueError, match=r"is a \.txt file"):
        load_minigrid_layout("domains/minigrid.tops")


minigrid = pytest.importorskip("minigrid", reason="the MiniGrid world needs rltops[minigrid]")

from rltops.envs import make_environment  # noqa: E402  - needs minigrid


def world(tmp_path: Path, layout: str, line: str) -> object:
    (tmp_path / "mine.txt").write_text(layout)
    text = f'domain mine\nimport "{Path("domains/minigrid.tops").resolve()}"\n{line}\n'
    (tmp_path / "mine.tops").write_text(text)
    return make_environment(rltops.load(str(tmp_path / "mine.tops")))


def test_the_parcel_world_in_minigrid_and_its_labels() -> None:
    env = make_environment(rltops.load("domains/parcel.tops"))
    obs = env.reset(0)
    raw = env.env.unwrapped
    assert (tuple(raw.agent_pos), raw.agent_dir) == ((1, 1), 0)
    key, door, box = raw.grid.get(2, 2), raw.grid.get(4, 2), raw.grid.get(5, 3)
    assert (key.type, key.color, door.type, door.is_locked) == ("key", "red", "door", True)
    assert (box.type, box.color, box.contains.type, box.contains.color) == (
        "box", "blue", "key", "yellow",
    )  # fmt: skip
    assert raw.grid.get(4, 1).type == "wall" and raw.grid.get(3, 2) is None
    assert obs["image"].shape == (7, 7, 3) and env.mission == "pick up the purple ball"
    got = {str(a) for a in env.current_atoms()}
    assert got == {
        "beyond(ball,purple,red)", "beyond(box,blue,red)", "handempty",
        "locked(red)", "reachable(door,red)", "reachable(key,red)",
    }  # fmt: skip
    assert [str(lit) for g in env.mission_goals() for lit in g.condition] == [
        "holding(ball,purple)"
    ]


def test_the_mission_met_ends_the_episode_with_minigrids_reward(tmp_path: Path) -> None:
    env = world(tmp_path, "########\n##A>Bp##\n########\n", 'environment minigrid(layout = "mine.txt", mission = "pick up the purple ball", max_steps = 10)')  # fmt: skip
    env.reset(0)
    env.step(3)  # pickup
    assert env.episode_over and env.terminated
    assert env.episode_return == pytest.approx(1 - 0.9 * 1 / 10)


def test_a_two_stage_mission_needs_its_stages_in_order(tmp_path: Path) -> None:
    line = 'environment minigrid(layout = "mine.txt", mission = "open the red door and then get to the goal")'  # fmt: skip
    env = world(tmp_path, "##########\n##A>DrGG##\n##########\n", line)
    env.reset(0)
    env.step(5)  # toggle: the door opens
    assert not env.episode_over
    env.step(2)
    env.step(2)  # through the door onto the goal square: MiniGrid's own end
    assert env.terminated and env.episode_return > 0


@pytest.mark.parametrize(
    ("line", "words"),
    [
        ('environment minigrid(layout = "mine.txt")', "needs its mission"),
        ('environment minigrid(layout = "mine.txt", mission = "go", size = 3)', "no parameter 'size'"),
        ('environment minigrid(layout = "mine.txt", id = "MiniGrid-Empty-5x5-v0", mission = "get to the goal")', "an id or a layout, not both"),
        ('environment minigrid(layout = "mine.txt", mission = "dance the tango")', "cannot read"),
        ('environment minigrid(layout = "mine.txt", mission = "get to the goal", max_steps = 0)', "max_steps must be a positive"),
        ('environment minigrid(layout = "nope.txt", mission = "get to the goal")', "not found"),
    ],
)  # fmt: skip
def test_a_bad_environment_line_is_an_error_there(tmp_path: Path, line: str, words: str) -> None:
    with pytest.raises(RltopsError) as err:
        world(tmp_path, "########\n##A>GG##\n########\n", line)
    shown = str(err.value)
    assert f"{tmp_path / 'mine.tops'}:3:1: error: " in shown and words in shown


def test_a_bad_layout_file_is_an_error_in_that_file(tmp_path: Path) -> None:
    with pytest.raises(SourceError) as err:
        world(tmp_path, "A>..\nKr\n", 'environment minigrid(layout = "mine.txt", mission = "get to the goal")')  # fmt: skip
    assert str(err.value).startswith(f"{tmp_path / 'mine.txt'}:2:1: error: row 2 is 2")


def test_a_box_within_reach_hides_its_item_and_opening_it_brings_the_item_in_reach(
    tmp_path: Path,
) -> None:
    from rltops.planning import build_tree

    line = 'environment minigrid(layout = "mine.txt", mission = "pick up the yellow key")'
    env: Any = world(
        tmp_path, "##########\n##A>Xb..##\n##......##\n##########\n\nXb holds Ky\n", line
    )
    env.reset(0)
    start = env.current_atoms()
    assert {"hidden(key,yellow)", "facing(box,blue)"} <= {str(a) for a in start}
    assert "reachable(key,yellow)" not in {str(a) for a in start}
    tree = build_tree(env.domain, env.mission_goals()[0], mode="lazy", initial=start,
                      search="astar")  # fmt: skip
    tops = [tree.top(n).name for n in tree.nodes() if tree.top(n) is not None]
    assert {"unbox(key,yellow)", "go_to(key,yellow)", "pickup(key,yellow)"} <= set(tops)
    assert tree.active(start).top.name == "unbox(key,yellow)"
    env.step(5)  # toggle: MiniGrid puts the box's key where the box was
    after = {str(a) for a in env.current_atoms()}
    assert {"reachable(key,yellow)", "facing(key,yellow)"} <= after
    assert "hidden(key,yellow)" not in after


def test_a_layout_without_a_border_of_walls_is_put_inside_one(tmp_path: Path) -> None:
    layout = parse_minigrid_layout("A>..Ky\n......\n....GG\n")
    assert (layout.width, layout.height, layout.agent) == (5, 5, (1, 1))
    assert layout.cells[(3, 1)] == LayoutCell("key", "yellow")
    assert layout.cells[(3, 3)] == LayoutCell("goal", "green")
    edge = [(x, y) for x in range(5) for y in (0, 4)] + [(x, y) for y in range(5) for x in (0, 4)]
    assert all(layout.cells[c].kind == "wall" for c in edge)
    walled = parse_minigrid_layout("######\n##A>##\n######\n")
    assert (walled.width, walled.height, walled.agent) == (3, 3, (1, 1))  # already walled
    line = 'environment minigrid(layout = "mine.txt", mission = "get to the green goal square")'
    env: Any = world(tmp_path, "A>....\n......\n....GG\n", line)
    env.reset(0)
    for _ in range(3):  # forward into the border: MiniGrid's agent stays in its grid
        env.step(2)
    assert tuple(env.env.unwrapped.agent_pos) == (3, 1)
