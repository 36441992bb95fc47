"""The gridworld's local view: window contents, edges, labels from the true cell, determinism,
the binding's ``view`` option, ``check --env``, and tables refusing it."""

from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest

import rltops
from rltops.cli import main
from rltops.envs import (
    ArrayEnv,
    Box,
    Env,
    LabelsOwnState,
    LocalView,
    TabularEnv,
    greedy_reach_fraction,
    is_array_env,
    labels_own_state,
    make_environment,
    policy_episode,
    reach_fraction_of_actions,
)
from rltops.errors import SourceError, UsageError
from rltops.exec import make_executor
from rltops.model import Atom, Literal

ROOT = Path(__file__).resolve().parents[2]
VIEW_DOMAIN = ROOT / "domains" / "five_rooms_view.tops"
N, S, E, W = range(4)
ROOM4 = (Literal(Atom("room", ("4",))),)


@pytest.fixture(scope="module")
def world() -> LocalView:
    return LocalView("five_rooms", view=7)


def at(world: LocalView, x: int, y: int) -> np.ndarray:
    return world.set_state(world.grid.state_at(x, y))


def test_protocols(world: LocalView) -> None:
    assert isinstance(world, ArrayEnv) and is_array_env(world)
    assert isinstance(world, LabelsOwnState) and labels_own_state(world)
    assert not isinstance(world, Env)  # no state index: nothing for a table's rows
    assert not isinstance(world, TabularEnv)
    assert world.observation_shape == (7, 7, 6)
    assert world.observation_dtype == np.uint8 and world.observation_high == 1
    assert world.observation_space == Box((7, 7, 6), np.dtype(np.uint8), 0.0, 1.0)
    assert world.channels == ("wall", "room 0", "room 1", "room 2", "room 3", "room 4")
    assert world.actions == ("N", "S", "E", "W")
    assert world.state_space_id == f"gridworld-view7/{world.grid.layout.fingerprint}"
    assert LocalView("five_rooms", view=5).state_space_id != world.state_space_id


def test_view_above_a_door(world: LocalView) -> None:
    obs = at(world, 7, 6)  # room 0, just above the door (7, 7) into room 2
    assert world.render_view(obs) == "\n".join(
        ["0000000", "0000000", "0000000", "000@000", "###2###", "2222222", "2222222"]
    )
    assert obs.shape == (7, 7, 6) and obs.dtype == np.uint8
    assert (obs.sum(axis=2) == 1).all()  # one channel per cell
    assert obs[3, 3, 1] == 1  # the agent's own cell: room 0
    assert obs[4, 3, 3] == 1 and obs[4, 2, 0] == 1  # the door is room 2, beside it wall


def test_view_at_the_edges(world: LocalView) -> None:
    # the top-left corner: beyond the grid's edge counts as wall, like the outer wall
    assert world.render_view(at(world, 1, 1)) == "\n".join(
        ["#######", "#######", "#######", "###@000", "###0000", "###0000", "###0000"]
    )
    # the bottom-right corner of room 4
    assert world.render_view(at(world, 28, 19)) == "\n".join(
        ["4444###", "4444###", "4444###", "444@###", "#######", "#######", "#######"]
    )
    # beside the wall between rooms 3 and 4: both rooms seen, no occlusion
    assert world.render_view(at(world, 15, 16)) == "\n".join(
        ["#######", "33#4444", "33#4444", "33#@444", "33#4444", "33#4444", "33#4444"]
    )


def test_views_are_read_only_and_the_same_object(world: LocalView) -> None:
    s = world.grid.state_at(10, 10)
    first = world.set_state(s)
    assert world.view_at(s) is first
    assert not first.flags.writeable
    with pytest.raises(ValueError):
        first[0, 0, 0] = 1


def test_labels_come_from_the_true_cell(world: LocalView) -> None:
    # two cells of room 0 that look alike: the view cannot tell them apart, the world can
    a, b = at(world, 4, 3), at(world, 5, 3)
    assert np.array_equal(a, b) and a is not b
    assert world.current_atoms() == frozenset({Atom("room", ("0",))})
    door = at(world, 22, 13)
    assert world.atoms(door) == world.current_atoms() == frozenset({Atom("room", ("2",))})
    assert world.atoms(a) == frozenset({Atom("room", ("0",))})  # an array it returned earlier
    assert world.atoms(door.copy()) == frozenset({Atom("room", ("2",))})  # a copy of the current
    with pytest.raises(UsageError, match=r"a local view does not say which room"):
        world.atoms(np.array(a))  # a copy of a view from elsewhere


def test_aliasing_and_a_view_policy_that_solves_it(world: LocalView) -> None:
    """Fewer distinct views than cells (no table over positions), yet one action per view
    reaches room 4 from every start: the task can be learnt from the view alone."""
    assert view_policy(world) == (376, 1.0)
    # through a 5 × 5 window the same construction fails from a quarter of the starts
    assert view_policy(LocalView(world.grid, view=5)) == (211, 292 / 384)


def view_policy(world: LocalView) -> tuple[int, float]:
    """The distinct views, and how often the policy voting, per view, for a move its cells'
    shortest paths to room 4 take reaches room 4."""
    grid = world.grid
    cells_of: dict[bytes, list[int]] = defaultdict(list)
    for s in range(grid.n_states):
        cells_of[world.view_at(s).tobytes()].append(s)
    dist = grid.distances_to_room(4)
    policy: dict[bytes, int] = {}
    for key, cells in cells_of.items():
        votes = Counter(
            a for s in cells for a in range(4) if dist[grid.next_state[s * 4 + a]] < dist[s]
        )
        policy[key] = votes.most_common(1)[0][0] if votes else N
    run = policy_episode(world, lambda obs: policy[obs.tobytes()], ROOM4, cap=200)
    fraction = greedy_reach_fraction(world, run, ROOM4)
    per_cell = [policy[world.view_at(s).tobytes()] for s in range(grid.n_states)]
    assert reach_fraction_of_actions(world, per_cell, ROOM4, cap=200) == fraction
    return len(cells_of), fraction


def test_greedy_reach_fraction_of_fixed_policies(world: LocalView) -> None:
    # always south: only the column x = 22 (room 1, its door, room 2, the door into room 4)
    south = policy_episode(world, lambda obs: S, ROOM4, cap=100)
    assert greedy_reach_fraction(world, south, ROOM4) == 13 / 384
    north = policy_episode(world, lambda obs: N, ROOM4, cap=100)
    assert greedy_reach_fraction(world, north, ROOM4) == 0.0
    cell = world.grid.state_at(22, 12)
    assert greedy_reach_fraction(world, south, ROOM4, starts=[cell]) == 1.0
    assert (
        greedy_reach_fraction(world, policy_episode(world, lambda o: S, ROOM4, 1), ROOM4, [cell])
        == 0.0
    )
    with pytest.raises(UsageError, match=r"no start cell"):
        greedy_reach_fraction(world, south, ROOM4, starts=[])


def test_reach_of_one_action_per_cell(world: LocalView) -> None:
    n = world.grid.n_states
    assert reach_fraction_of_actions(world, [S] * n, ROOM4, cap=100) == 13 / 384
    assert reach_fraction_of_actions(world, [N] * n, ROOM4, cap=100) == 0.0
    # the cap counts: from (22, 1) room 4 is 13 moves south
    top = [world.grid.state_at(22, 1)]
    assert reach_fraction_of_actions(world, [S] * n, ROOM4, cap=13, starts=top) == 1.0
    assert reach_fraction_of_actions(world, [S] * n, ROOM4, cap=12, starts=top) == 0.0
    with pytest.raises(UsageError, match=r"3 actions for the 468 cells"):
        reach_fraction_of_actions(world, [S] * 3, ROOM4, cap=10)


def test_same_seed_same_views_and_labels() -> None:
    def walk(seed: int) -> list[tuple[bytes, frozenset[Atom]]]:
        w = LocalView("five_rooms", view=5)
        rng = np.random.default_rng(seed)
        obs = w.reset(seed, avoid=ROOM4)
        out = [(obs.tobytes(), w.atoms(obs))]
        for a in rng.integers(4, size=300).tolist():
            obs = w.step(a)
            out.append((obs.tobytes(), w.atoms(obs)))
        return out

    assert walk(3) == walk(3)
    assert walk(3) != walk(4)
    w = LocalView("five_rooms", view=5)
    for seed in range(20):  # starts are drawn outside the condition to avoid
        w.reset(seed, avoid=ROOM4)
        assert w.grid.room_of[w.cell] != 4


def test_the_binding_view_option(tmp_path: Path) -> None:
    domain = rltops.load(VIEW_DOMAIN)
    env = make_environment(domain)
    assert isinstance(env, LocalView) and env.view == 7
    text = VIEW_DOMAIN.read_text(encoding="utf-8")
    for bad, message in [
        ("view = 4", r"gridworld view must be odd, from 3 to 63 .* not 4"),
        ("view = 1", r"not 1"),
        ('view = "7"', r"view must be an odd whole number of cells .* not '7'"),
        ("view = 7.5", r"not 7\.5"),
        ("size = 7", r"gridworld has no parameter 'size' \(parameters: layout, view, set, clear\)"),
    ]:
        path = tmp_path / "bad.tops"
        path.write_text(text.replace("view = 7", bad), encoding="utf-8")
        with pytest.raises(SourceError, match=message) as info:
            make_environment(rltops.load(path))
        assert (
            info.value.diagnostics[0].span.line
            == text.splitlines().index('environment gridworld(layout = "five_rooms", view = 7)') + 1
        )
    plain = tmp_path / "plain.tops"
    plain.write_text(text.replace(", view = 7", ""), encoding="utf-8")
    assert not is_array_env(make_environment(rltops.load(plain)))


def test_check_env_on_the_view_domain(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "--env", str(VIEW_DOMAIN)]) == 0
    out = capsys.readouterr().out
    assert out.strip().endswith(
        "domain five_rooms_view: 1 type, 1 predicate, 8 ground TOPs, 2 goals; environment "
        "gridworld: 4 actions, 7×7×6 uint8 observations (no state index)"
    )


def test_same_tops_as_five_rooms() -> None:
    view, plain = rltops.load(VIEW_DOMAIN), rltops.load(ROOT / "domains" / "five_rooms.tops")
    assert view.tops == plain.tops and view.goals == plain.goals
    assert view.predicates == plain.predicates


def test_tables_refuse_the_view(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    domain = rltops.load(VIEW_DOMAIN)
    with pytest.raises(
        UsageError, match=r"7×7×6 uint8 observations and no state index.*--learner dqn"
    ):
        make_executor(domain, "room4", make_environment(domain))
    code = main(
        ["learn", str(VIEW_DOMAIN), "--goal", "room4", "--runs", "1", "--trials", "2",
         "--out", str(tmp_path / "out")]
    )  # fmt: skip
    assert code == 1
    err = capsys.readouterr().err
    assert "neither a table nor a tile coding can learn it" in err and "--learner dqn" in err
    assert "Traceback" not in err
