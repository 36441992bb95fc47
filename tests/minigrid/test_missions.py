"""Mission strings of MiniGrid and BabyAI as goals of domains/minigrid.tops: every form the
families use parses to the expected stages; words the grammar does not know are named."""

from __future__ import annotations

import pytest

import rltops
from rltops.gym.missions import MissionError, WorldObject, parse_mission
from rltops.model import Atom

DOMAIN = rltops.load("domains/minigrid.tops")


def goals(
    text: str, objects: tuple[WorldObject, ...] = (), agent: tuple[int, int] = (1, 1)
) -> list[list[str]]:
    """Each stage's goal as sorted atom texts."""
    return [
        sorted(str(lit) for lit in g.condition) for g in parse_mission(text).resolve(objects, agent)
    ]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("get to the green goal square", [["at_goal"]]),
        ("reach the goal", [["at_goal"]]),
        ("traverse the rooms to get to the goal", [["at_goal"]]),
        ("avoid the lava and get to the green goal square", [["at_goal"]]),
        ("find the opening and get to the green goal square", [["at_goal"]]),
        ("open the red door", [["open(red)"]]),
        ("pick up the blue box", [["holding(box,blue)"]]),
        ("go to the grey key", [["facing(key,grey)"]]),
        ("go to the purple door", [["facing(door,purple)"]]),
        ("put the yellow ball next to the purple box", [["beside(ball,yellow,box,purple)"]]),
        ("put the red key near the green ball", [["beside(key,red,ball,green)"]]),
        ("fetch a green key", [["holding(key,green)"]]),
        ("you must fetch a blue ball", [["holding(ball,blue)"]]),
        ("go get a red box", [["holding(box,red)"]]),
        ("open the red door then the blue door", [["open(red)"], ["open(blue)"]]),
        ("open the red door and pick up the blue key", [["holding(key,blue)", "open(red)"]]),
        ("open the red door, then go to the blue key", [["open(red)"], ["facing(key,blue)"]]),
        ("go to the red ball after you open the blue door", [["open(blue)"], ["facing(ball,red)"]]),
        (
            "get the red key from the blue room, unlock the red door and go to the goal",
            [["holding(key,red)"], ["at_goal", "open(red)"]],
        ),
    ],
)
def test_every_mission_form_parses_to_the_expected_goal(
    text: str, expected: list[list[str]]
) -> None:
    got = goals(text)
    assert got == expected
    for stage in parse_mission(text).resolve((), (1, 1)):  # every atom is one of the domain's
        for lit in stage.condition:
            pred = next(p for p in DOMAIN.predicates if p.name == lit.atom.predicate)
            assert len(pred.params) == len(lit.atom.args)


def test_a_reference_without_colour_takes_the_worlds_object() -> None:
    doors = (WorldObject("door", "yellow", (2, 1)), WorldObject("key", "yellow", (1, 2)))
    assert goals("use the key to open the door and then get to the goal", doors) == [
        ["open(yellow)"],
        ["at_goal"],
    ]
    two = (WorldObject("ball", "red", (8, 8)), WorldObject("ball", "blue", (2, 1)))
    assert goals("pick up a ball", two, agent=(1, 1)) == [["holding(ball,blue)"]]  # the nearest
    assert goals("pick up a ball", two, agent=(8, 7)) == [["holding(ball,red)"]]


def test_a_reference_the_world_cannot_resolve_is_an_error() -> None:
    with pytest.raises(MissionError, match="no door"):
        parse_mission("open the door").resolve((WorldObject("key", "red", (1, 1)),))


@pytest.mark.parametrize(
    ("text", "unread"),
    [
        (
            "go to the matching object at the end of the hallway",
            "'matching object at the end of the hallway'",
        ),
        ("pick up the red elephant", "'elephant'"),
        ("open the red door and dance", "'dance'"),
        ("open the red door quickly", "'quickly'"),
        ("put the red ball on the table", "'on the table'"),
    ],
)
def test_a_bad_mission_errors_at_the_unparsed_words(text: str, unread: str) -> None:
    with pytest.raises(MissionError) as info:
        parse_mission(text)
    assert f"cannot read {unread}" in str(info.value)
    assert text in str(info.value)


def test_an_empty_mission_is_an_error() -> None:
    with pytest.raises(MissionError, match="empty"):
        parse_mission("  ")


def test_goal_atoms_are_the_domains() -> None:
    (goal,) = parse_mission("pick up the blue box").resolve(())
    assert goal.condition[0].atom == Atom("holding", ("box", "blue"))


@pytest.mark.parametrize(
    ("text", "heading", "expect"),
    [
        ("pick up a key in front of you", 0, "holding(key,yellow)"),  # facing east
        ("pick up a key behind you", 0, "holding(key,blue)"),
        ("go to the key on your right", 0, "facing(key,red)"),  # south of the agent
        ("go to the key on your left", 0, "facing(key,purple)"),  # north
        ("pick up a key in front of you", 1, "holding(key,red)"),  # facing south
        ("go to the key on your left", 1, "facing(key,yellow)"),  # facing south: east is left
        ("pick up the grey key behind you", 0, "holding(key,grey)"),  # a colour names it
    ],
)
def test_a_location_chooses_among_objects_of_a_kind(text: str, heading: int, expect: str) -> None:
    keys = (
        WorldObject("key", "yellow", (5, 3)), WorldObject("key", "blue", (1, 3)),
        WorldObject("key", "red", (3, 6)), WorldObject("key", "purple", (3, 1)),
    )  # fmt: skip
    (goal,) = parse_mission(text).resolve(keys, (3, 3), heading)
    assert [str(lit) for lit in goal.condition] == [expect]


def test_a_location_nothing_is_at_is_an_error() -> None:
    keys = (WorldObject("key", "yellow", (5, 3)),)
    with pytest.raises(MissionError, match="no key for the key behind you"):
        parse_mission("pick up the key behind you").resolve(keys, (3, 3), 0)
