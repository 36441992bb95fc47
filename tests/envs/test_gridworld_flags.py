"""Gridworld flags: cells that set or clear a nullary atom when the agent steps onto them.

The spec's syntax and its errors, the state space (cells × flag planes), the moves, the
atoms, the starts, the features, and every mistake at the ``environment`` line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rltops
from rltops.envs import Gridworld, make_environment
from rltops.envs.base import bfs_distances, goal_reach
from rltops.envs.flags import MAX_FLAGS, FlagMarks, parse_marks
from rltops.errors import SourceError, UsageError
from rltops.model import Atom, Literal

N, S, E, W = range(4)
LIT = Atom("lit")
FIREPLACE = (7, 1)


@pytest.fixture(scope="module")
def lantern() -> Gridworld:
    return Gridworld("lantern", flags=FlagMarks.parse("lit: (7, 1)", "lit: room 1"))


def room(r: int) -> Atom:
    return Atom("room", (str(r),))


def test_the_spec_syntax() -> None:
    assert parse_marks("lit: (7, 1)", "set") == (("lit", ((7, 1),)),)
    assert parse_marks(" lit : ( 2 ,3 ), room 4 ;wet: room 1", "set") == (
        ("lit", ((2, 3), 4)),
        ("wet", (1,)),
    )
    for text, message in [
        ("", "not an empty string"),
        ("lit (2, 3)", "no ':'"),
        ("Lit: room 1", "'Lit' is not a flag name"),
        ("2lit: room 1", "is not a flag name"),
        ("x: room 1", "the gridworld's own feature"),
        ("lit: room 1; lit: room 2", "flag lit is named twice"),
        ("lit: ", "expected a cell \\(x, y\\) or room R for flag lit, found 'nothing'"),
        ("lit: kitchen", "found 'kitchen'"),
        ("lit: (2, 3) room 1", "expected ',' or ';' after \\(2, 3\\) for flag lit"),
        ("lit: (2, 3),", "found 'nothing'"),
        ("lit: (-1, 3)", "found '\\(-1, 3\\)'"),
    ]:
        with pytest.raises(UsageError, match=message):
            parse_marks(text, "set")


def test_marks_canonical_and_limited() -> None:
    a = FlagMarks.parse("wet: room 1, (2, 3); lit: (7, 1)", "lit: room 1")
    b = FlagMarks.parse("lit: (7, 1); wet: (2, 3), room 1", "lit: room 1")
    assert a.names == ("lit", "wet") and a.text == b.text
    assert not FlagMarks() and a
    many = "; ".join(f"f{i}: room 0" for i in range(MAX_FLAGS + 1))
    with pytest.raises(UsageError, match=f"has 9 flags .*at most {MAX_FLAGS}"):
        FlagMarks.parse(many)


def test_states_are_cells_times_planes(lantern: Gridworld) -> None:
    plain = Gridworld("lantern")
    cells = plain.n_states
    assert cells == 191 and lantern.n_states == 2 * cells
    assert lantern.flags == ("lit",)
    assert lantern.predicates == frozenset({"room", "lit"})
    assert len(lantern.next_state) == 4 * lantern.n_states
    # state s is cell s % cells, flags of plane s // cells
    for s in (0, 5, cells - 1):
        assert lantern.xy(s) == lantern.xy(s + cells) == plain.xy(s)
        assert lantern.flags_of(s + cells) == {"lit"}
    assert lantern.state_space_id != plain.state_space_id
    assert plain.state_space_id == f"gridworld/{plain.layout.fingerprint}"  # unchanged
    assert "flags ['lit']" in repr(lantern) and "191 free cells" in repr(lantern)


def test_stepping_sets_and_clears(lantern: Gridworld) -> None:
    dark = lantern.state_at(7, 2, flags=())
    assert lantern.state_atoms(dark) == {room(0)}
    onto_fire = lantern.next_state[dark * 4 + N]
    assert lantern.xy(onto_fire) == FIREPLACE and lantern.state_atoms(onto_fire) == {room(0), LIT}
    # the flag stays on off the fireplace, in the hall
    back = lantern.next_state[onto_fire * 4 + S]
    assert lantern.xy(back) == (7, 2) and lantern.flags_of(back) == {"lit"}
    # every cell of the yard (room 1) clears it, its door included
    door = lantern.state_at(7, 4, flags=["lit"])
    yard = lantern.next_state[door * 4 + E]
    assert lantern.xy(yard) == (8, 4) and lantern.state_atoms(yard) == {room(1)}
    # bumping into a wall on the fireplace keeps (re-sets) the flag; a wall elsewhere keeps it off
    assert lantern.next_state[onto_fire * 4 + N] == onto_fire
    corner = lantern.state_at(1, 1, flags=())
    assert lantern.next_state[corner * 4 + N] == corner
    # reset draws the same cells, flags off but the fireplace's own
    starts = lantern.start_states()
    assert len(starts) == 191
    assert {lantern.xy(s) for s in starts} == {Gridworld("lantern").xy(s) for s in range(191)}
    assert [lantern.flags_of(s) for s in starts].count(frozenset({"lit"})) == 1
    assert lantern.state_at(*FIREPLACE) in starts and lantern.flags_of(lantern.state_at(7, 1))
    goal = (Literal(room(2)), Literal(LIT))
    assert len(lantern.start_states(goal)) == 191  # no start has the lantern lit in room 2
    with pytest.raises(UsageError, match="no flag 'wet' \\(flags: lit\\)"):
        lantern.state_at(2, 2, flags=["wet"])


def test_atoms_index_features_and_distances(lantern: Gridworld) -> None:
    which, distinct = lantern.high_level_index()
    assert len(distinct) == 5 * 2
    for s in range(lantern.n_states):
        assert distinct[which[s]] == lantern.state_atoms(s) == lantern.atoms(s)
    assert [f.name for f in lantern.features] == ["x", "y", "lit"]
    table = lantern.feature_table()
    assert table.shape == (lantern.n_states, 3)
    assert list(table[lantern.state_at(3, 9, flags=["lit"])]) == [3, 9, 1]
    assert list(table[lantern.state_at(3, 9)]) == [3, 9, 0]
    # the lantern reaches the cellar lit only the long way round (the yard blows it out)
    goal = [s for s in range(lantern.n_states) if {room(2), LIT} <= lantern.state_atoms(s)]
    dist = lantern.distances_to(goal)
    assert dist == bfs_distances(lantern.next_state, 4, goal)
    fire = lantern.state_at(*FIREPLACE)
    shortest_dark = Gridworld("lantern").distances_to_room(2)[Gridworld("lantern").state_at(7, 1)]
    assert dist[fire] > shortest_dark + 5
    assert lantern.mean_distance_to_room(2) == pytest.approx(
        np.mean([lantern.distances_to_room(2)[s] for s in lantern.start_states() if lantern.room_of[s] != 2])
    )  # fmt: skip
    # the whole yard can still reach the goal (back through the hall to the fireplace)
    goal_cond = [Literal(room(2)), Literal(LIT)]
    assert goal_reach(lantern, goal_cond) == (22, 191, 0)
    picture = lantern.render([lantern.state_at(7, 2), fire])
    assert picture.splitlines()[1][7] == "G" and picture.splitlines()[2][7] == "S"


def test_marks_checked_against_the_layout() -> None:
    for sets, clears, message in [
        ("lit: (0, 0)", None, "set: flag lit: \\(0, 0\\) is not a free cell of layout lantern"),
        ("lit: (99, 1)", None, "is not a free cell"),
        (None, "lit: room 7", "clear: flag lit: layout lantern has no room 7 \\(rooms: 0, 1"),
        ("lit: room 1", "lit: (9, 2)", "flag lit: cell \\(9, 2\\) both sets and clears it"),
    ]:
        with pytest.raises(UsageError, match=message):
            Gridworld("lantern", flags=FlagMarks.parse(sets, clears))


DOMAIN = """domain d
type Room = {0, 1, 2, 3, 4}
predicate room(r: Room) exclusive
predicate lit
top light pre room(0) post lit
goal g = room(2) and lit
environment gridworld(layout = "lantern", ARGS)
"""


def _env_error(tmp_path: Path, args: str, domain: str = DOMAIN) -> str:
    path = tmp_path / "d.tops"
    path.write_text(domain.replace("ARGS", args), encoding="utf-8")
    with pytest.raises(SourceError) as info:
        make_environment(rltops.load(path))
    text = str(info.value)
    assert text.startswith(f"{path}:7:1: error: ")
    return text.splitlines()[0].split(" error: ", 1)[1]


def test_the_environment_line(tmp_path: Path) -> None:
    path = tmp_path / "ok.tops"
    path.write_text(DOMAIN.replace("ARGS", 'set = "lit: (7, 1)", clear = "lit: room 1"'))
    env = make_environment(rltops.load(path))
    assert isinstance(env, Gridworld) and env.flags == ("lit",) and env.n_states == 382
    assert _env_error(tmp_path, "set = 3") == (
        'gridworld set must be a string such as "lit: (2, 5), room 1"'
    )
    assert _env_error(tmp_path, 'set = "lit (7, 1)"') == (
        "gridworld set: expected 'FLAG: places' in 'lit (7, 1)' (no ':')"
    )
    assert _env_error(tmp_path, 'clear = "lit: (0, 0)"') == (
        "gridworld clear: flag lit: (0, 0) is not a free cell of layout lantern"
    )
    assert _env_error(tmp_path, 'set = "lit: (7, 1)", view = 7') == (
        "gridworld view shows the rooms only, not flags (set, clear): learn a world with flags "
        "without a view"
    )
    arity = DOMAIN.replace("predicate lit", "predicate lit(r: Room)").replace(
        "post lit", "post lit(0)"
    )
    arity = arity.replace("room(2) and lit", "room(2) and lit(0)")
    assert _env_error(tmp_path, 'set = "lit: (7, 1)"', arity) == (
        "gridworld flag lit is a nullary atom, but the domain declares lit with 1 argument"
    )
    # a domain predicate the world does not sense: the registry's check names the flags too
    message = _env_error(tmp_path, 'set = "wet: (7, 1)"')
    assert "cannot evaluate predicate lit" in message and "room, wet" in message
