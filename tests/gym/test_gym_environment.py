"""Gymnasium environments as rltops environments: ``environment gymnasium(…)``."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium")

import gymnasium

import rltops
from rltops.envs import TabularEnv, make_environment
from rltops.errors import SourceError, UsageError
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.gym import (
    GymnasiumEnv,
    TabularGymnasiumEnv,
    UniformDiscretiser,
    import_labeller,
    parse_label_table,
)
from rltops.gym.labelling import ALLOW_ENV, allow_modules, allowed_modules
from rltops.model import Atom

ROOT = Path(__file__).resolve().parents[2]

# FrozenLake 4x4 (deterministic):   S F F F / F H F H / F F F H / H F F G
FROZEN = """\
domain frozen
predicate upper
predicate lower
predicate hole
predicate at_goal
top descend pre upper and not hole post lower
top finish pre lower and not hole post at_goal
goal reach = at_goal
environment gymnasium(id = "FrozenLake-v1", is_slippery = false, {extra}labels = "{labels}")
"""
FROZEN_LABELS = "0..7: upper; 8..15: lower; 5, 7, 11, 12: hole; 15: at_goal"


def frozen(
    extra: str = "", labels: str = FROZEN_LABELS, name: str = "frozen.tops"
) -> rltops.Domain:
    return rltops.loads(FROZEN.format(extra=extra, labels=labels), name=name)


def taxi_text() -> str:
    return (ROOT / "domains" / "taxi.tops").read_text(encoding="utf-8")


# -- FrozenLake through a labels table --------------------------------------------------------------


def test_frozen_lake_labels_table_and_learning() -> None:
    domain = frozen()
    env = make_environment(domain)
    assert isinstance(env, GymnasiumEnv) and not isinstance(env, TabularEnv)
    assert env.actions == ("left", "down", "right", "up")
    assert env.n_states == 16
    assert env.state_atoms(5) == {Atom("upper"), Atom("hole")}
    assert env.state_atoms(15) == {Atom("lower"), Atom("at_goal")}
    assert env.predicates == {"upper", "lower", "hole", "at_goal"}
    ex = PlanExecutor(domain, "reach", env, ExecutorConfig(), rng=0)
    records = [ex.trial() for _ in range(300)]
    # a hole ends Gymnasium's episode: the trial stops there, reported capped, never a success
    holes = [r for r in records if r.capped]
    assert holes and all(r.steps < 100 for r in holes)
    assert all(r.failures >= 1 for r in holes)
    assert sum(r.capped for r in records[-50:]) < sum(r.capped for r in records[:50])
    for module in ex.modules:  # now greedily: the shortest path, 6 steps, from S
        assert module is not None
        module.epsilon = 0.0
    greedy = [ex.trial() for _ in range(5)]
    assert [(r.steps, r.capped, r.tops_used) for r in greedy] == [
        (6, False, ("descend", "finish"))
    ] * 5


def test_time_limit_is_a_step_cap_not_a_success() -> None:
    domain = frozen(extra="max_episode_steps = 3, ")
    env = make_environment(domain)
    ex = PlanExecutor(domain, "reach", env, ExecutorConfig(epsilon=1.0), rng=1)
    records = [ex.trial() for _ in range(30)]
    assert all(r.steps <= 3 and r.capped for r in records)  # 6 steps are needed
    assert env.truncated or env.terminated


def test_step_after_the_episode_ended_is_an_error() -> None:
    env = make_environment(frozen())
    assert isinstance(env, GymnasiumEnv)
    env.reset(0)
    env.step(0)  # left from the start: stays on S
    assert not env.episode_over
    obs = env.step(1)  # down onto 4
    obs = env.step(1)  # down onto 8
    obs = env.step(1)  # down into the hole at 12
    assert obs == 12 and env.terminated and env.episode_over
    with pytest.raises(UsageError, match="terminated after 4 steps; reset first"):
        env.step(0)


def test_reset_avoids_the_goal_and_is_reproducible() -> None:
    domain = rltops.loads(taxi_text().replace("tabular = true", "max_episode_steps = 0"), "t.tops")
    env = make_environment(domain)
    goal = domain.goal("delivered").condition
    a = [env.reset(np.random.default_rng(7), avoid=goal)]
    a += [env.reset(avoid=goal) for _ in range(20)]
    b = [env.reset(np.random.default_rng(7), avoid=goal)]
    b += [env.reset(avoid=goal) for _ in range(20)]
    assert a == b and len(set(a)) > 10
    assert not any(Atom("delivered") in env.atoms(o) for o in a)


def test_tabular_taxi_matches_stepping_gymnasium() -> None:
    """The table read from P gives the very trials that stepping Gymnasium gives."""
    text = taxi_text()
    tab = rltops.loads(text, "taxi.tops")
    stepped = rltops.loads(text.replace("tabular = true", "max_episode_steps = 0"), "taxi.tops")
    runs = []
    for domain in (tab, stepped):
        env = make_environment(domain)
        ex = PlanExecutor(domain, "delivered", env, ExecutorConfig(), rng=3)
        runs.append(([ex.trial() for _ in range(15)], type(env)))
    assert runs[0][1] is TabularGymnasiumEnv and runs[1][1] is GymnasiumEnv
    assert runs[0][0] == runs[1][0]


def test_tabular_taxi_table_terminal_and_set_state() -> None:
    env = make_environment(rltops.load(str(ROOT / "domains" / "taxi.tops")))
    assert isinstance(env, TabularGymnasiumEnv) and isinstance(env, TabularEnv)
    raw = env.env.unwrapped
    # state 0: taxi at R, passenger at R, destination R; going south
    assert env.next_state[0 * 6 + 0] == raw.encode(1, 0, 0, 0)
    assert len(env.start_states()) == 300
    assert sum(env.terminal) == 4  # the states a delivery ends in, with the taxi on the destination
    assert env.set_state(17) == 17 and raw.s == 17
    goal = [s for s in range(500) if Atom("delivered") in env.state_atoms(s)]
    dist = env.distances_to(goal)
    assert max(dist[s] for s in env.start_states()) > 0


def test_frozen_lake_cannot_be_tabular_when_told_to_be_slippery() -> None:
    with pytest.raises(SourceError, match="is not deterministic"):
        make_environment(
            rltops.loads(
                FROZEN.format(extra="tabular = true, ", labels=FROZEN_LABELS).replace(
                    "is_slippery = false", "is_slippery = true"
                ),
                "f.tops",
            )
        )


# -- errors at the environment line ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("extra", "labels", "message"),
    [
        ("", "0..7: upper; 8..15: lower; 5: hole; 99: at_goal", "99' is outside the states 0..15"),
        (
            "",
            "0..7: upper; 8..15: lower; 5: hole; 15: at_gaol",
            "unknown predicate 'at_gaol' \\(did you mean 'at_goal'",
        ),
        ("", "0..7: upper; 8..15: lower; 5: hole", "cannot evaluate predicate at_goal"),
        ("", "0..7 upper", "is not 'STATES: ATOMS'"),
        ("", "7..3: upper", "range '7..3' is empty"),
        ('labeller = "x:y", ', FROZEN_LABELS, "exactly one of labeller"),
        ("bins = 4, ", FROZEN_LABELS, "bins, low and high are for Box"),
        ("max_episode_steps = -1, ", FROZEN_LABELS, "max_episode_steps must be"),
        ('map_name = "9x9", ', FROZEN_LABELS, "gymnasium.make\\('FrozenLake-v1'.*failed: KeyError"),
    ],
)
def test_problems_are_reported_at_the_environment_line(
    tmp_path: Path, extra: str, labels: str, message: str
) -> None:
    path = tmp_path / "bad.tops"
    path.write_text(FROZEN.format(extra=extra, labels=labels), encoding="utf-8")
    with pytest.raises(SourceError, match=message) as info:
        make_environment(rltops.load(str(path)))
    assert info.value.first.span.line == 9
    assert str(info.value).startswith(f"{path}:9:1: error: ")


def test_unknown_id_and_missing_id() -> None:
    text = FROZEN.format(extra="", labels=FROZEN_LABELS)
    with pytest.raises(SourceError, match="NoSuchEnv-v0"):
        make_environment(rltops.loads(text.replace("FrozenLake-v1", "NoSuchEnv-v0"), "x.tops"))
    with pytest.raises(SourceError, match='gymnasium needs id = "NAME-vN"'):
        make_environment(rltops.loads(text.replace('id = "FrozenLake-v1", ', ""), "x.tops"))


def test_labeller_by_import_string_never_eval(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ALLOW_ENV, "os.path,no_such_module_xyz")
    assert import_labeller("rltops.gym.taxi:labels")(0) == {
        Atom("destination", ("R",)),
        Atom("taxi_at", ("R",)),
        Atom("waiting", ("R",)),
        Atom("delivered"),
    }
    assert import_labeller("os.path:join") is __import__("os").path.join
    for bad, message in [
        ("rltops.gym.taxi", "not of the form"),
        ("no_such_module_xyz:f", "cannot import 'no_such_module_xyz'"),
        ("rltops.gym.taxi:nothing", "has no 'nothing'"),
        ("rltops.gym.taxi:LANDMARKS", "is not callable"),
        ("os.path:system('x')", "is not a plain public name"),
    ]:
        with pytest.raises(UsageError, match=re.escape(message)):
            import_labeller(bad)


def test_labellers_come_only_from_allowed_modules(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A domain file is data: `labeller = "os:_exit"` is refused before anything is imported."""
    (tmp_path / "tests_never_imported.py").write_text("raise SystemExit(9)\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv(ALLOW_ENV, raising=False)
    for spec, module in [
        ("os:_exit", "os"),
        ("tests_never_imported:f", "tests_never_imported"),
        ("rltops.cli:main", "rltops.cli"),
    ]:
        with pytest.raises(UsageError) as err:
            import_labeller(spec)
        assert f"module {module!r} is not allowed" in str(err.value)
        assert f"--allow-module {module}" in str(err.value)
    text = FROZEN.format(extra="", labels="").replace('labels = ""', 'labeller = "os:_exit"')
    with pytest.raises(SourceError, match="module 'os' is not allowed"):
        make_environment(rltops.loads(text, "data.tops"))
    ided = FROZEN.format(extra="", labels="").replace(
        'id = "FrozenLake-v1"', 'id = "tests_never_imported:Nothing-v0"'
    )
    with pytest.raises(SourceError, match="module 'tests_never_imported' is not allowed"):
        make_environment(rltops.loads(ided, "ided.tops"))  # gymnasium.make would import it
    allow_modules(["tests_never_imported"])
    assert "tests_never_imported" in allowed_modules()
    with pytest.raises(UsageError, match="is not a module name"):
        allow_modules(["../x"])


def test_labeller_output_is_checked(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ALLOW_ENV, "my_labels")
    (tmp_path / "my_labels.py").write_text(
        "def good(obs):\n"
        "    return ['at_goal'] if obs == 15 else ['upper' if obs < 8 else 'lower']\n"
        "def typo(obs):\n"
        "    return ['at_gaol']\n"
        "def boom(obs):\n"
        "    raise RuntimeError('no')\n",
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    text = FROZEN.format(extra="", labels="").replace('labels = ""', 'labeller = "my_labels:{f}"')
    env = make_environment(rltops.loads(text.format(f="good"), "ok.tops"))
    assert env.atoms(15) == {Atom("at_goal")}
    assert env.predicates == {"upper", "lower", "hole", "at_goal"}  # the domain's, by default
    with pytest.raises(SourceError, match="in state 0: 'at_gaol': unknown predicate"):
        make_environment(rltops.loads(text.format(f="typo"), "typo.tops"))
    with pytest.raises(SourceError, match="failed: RuntimeError: no"):
        make_environment(rltops.loads(text.format(f="boom"), "boom.tops"))


def test_parse_label_table_ranges_star_and_offset() -> None:
    domain = frozen()
    table = parse_label_table("*: upper; 3..4, 6: hole", domain, 5, first=2)
    assert table(2) == {Atom("upper")}
    assert table(3) == table(4) == table(6) == {Atom("upper"), Atom("hole")}
    assert table.predicates == {"upper", "hole"}
    with pytest.raises(UsageError, match="is not one atom"):
        parse_label_table("2: not hole", domain, 5, first=2)


# -- Box observations -----------------------------------------------------------------------------


def test_uniform_discretiser_cells_clip_and_centres() -> None:
    d = UniformDiscretiser([-1.0, 0.0], [1.0, 10.0], [4, 5])
    assert d.n_cells == 20
    assert d.cell([-1.0, 0.0]) == 0
    assert d.cell([0.99, 9.99]) == 19
    assert d.cell([-5.0, 50.0]) == d.cell([-1.0, 10.0]) == 4  # clipped to the edge cells
    assert d.coordinates(7) == (1, 2)
    assert np.allclose(d.centre(7), [-0.25, 5.0])
    for cell in range(d.n_cells):
        assert d.cell(d.centre(cell)) == cell
    with pytest.raises(UsageError, match="needs finite limits"):
        UniformDiscretiser([-np.inf], [1.0], 3)
    with pytest.raises(UsageError, match="more than 1,000,000"):
        UniformDiscretiser(0.0, 1.0, [1000, 1001])
    with pytest.raises(UsageError, match="low gives 2 values for a 3-dimensional"):
        UniformDiscretiser([0.0, 0.0], [1.0, 1.0, 1.0], 2)


MOUNTAIN = """\
domain mountain
predicate left_half
predicate right_half
predicate on_top
top climb pre true post on_top
goal summit = on_top
environment gymnasium(id = "MountainCar-v0", bins = "6, 4", {limits}labeller = "tests_mountain_labels:labels")
"""


def test_box_observations_are_discretised_and_labelled_per_cell(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "tests_mountain_labels.py").write_text(
        "SEEN = []\n"
        "def labels(centre):\n"
        "    SEEN.append(tuple(centre))\n"
        "    out = ['left_half' if centre[0] < -0.3 else 'right_half']\n"
        "    return out + (['on_top'] if centre[0] >= 0.45 else [])\n",
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(ALLOW_ENV, "tests_mountain_labels")
    domain = rltops.loads(MOUNTAIN.format(limits=""), "mountain.tops")
    env = make_environment(domain)
    assert isinstance(env, GymnasiumEnv) and env.discretiser is not None
    assert env.n_states == 24 and env.actions == ("left", "none", "right")
    assert np.allclose(env.discretiser.low, [-1.2, -0.07])
    obs = env.reset(0)
    s = env.state_index(obs)
    assert s == env.discretiser.cell(obs)
    assert env.atoms(obs) == env.state_atoms(s)
    import tests_mountain_labels as labels_module

    # the labeller saw the centre of the cell, not the raw observation
    assert [tuple(env.discretiser.centre(s))] == labels_module.SEEN
    ex = PlanExecutor(domain, "summit", env, ExecutorConfig(step_cap=300), rng=0)
    record = ex.trial()
    assert record.capped and record.steps == 200  # MountainCar's own time limit
    wide = rltops.loads(MOUNTAIN.format(limits='low = "-1.2, -0.1", high = 0.6, '), "m.tops")
    env2 = make_environment(wide)
    assert isinstance(env2, GymnasiumEnv) and env2.discretiser is not None
    assert np.allclose(env2.discretiser.low, [-1.2, -0.1])
    assert np.allclose(env2.discretiser.high, [0.6, 0.6])
    assert env2.state_space_id != env.state_space_id


def test_box_needs_limits_where_the_space_is_unbounded() -> None:
    domain = rltops.loads(
        MOUNTAIN.replace("MountainCar-v0", "CartPole-v1")
        .replace('"6, 4"', '"6, 4, 6, 4"')
        .format(limits=""),
        "cart.tops",
    )
    with pytest.raises(SourceError, match="dimension 1 needs finite limits"):
        make_environment(domain)


def test_python_construction_without_a_domain() -> None:
    env = GymnasiumEnv(
        gymnasium.make("FrozenLake-v1", is_slippery=False),
        lambda s: [Atom("at_goal")] if s == 15 else [],
        predicates={"at_goal"},
    )
    assert env.state_atoms(15) == {Atom("at_goal")}
    bad = GymnasiumEnv(
        gymnasium.make("FrozenLake-v1", is_slippery=False),
        lambda s: ["at_goal"],
        predicates=["at_goal"],
    )
    with pytest.raises(UsageError, match="without a domain a labeller must return Atoms"):
        bad.state_atoms(0)
