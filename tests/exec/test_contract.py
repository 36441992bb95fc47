"""The executor contract: one factory, declared capabilities, one greedy episode, one adoption.

Both executors — tables (either engine) and linear modules over a continuous world — are
:class:`~rltops.exec.contract.Executor`; the factory chooses by the world; a saved library
that does not fit is refused when it is adopted, in one wording, before any trial; and
adopting after construction is the same as giving the library to the constructor.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rltops
from rltops.envs import make_environment
from rltops.errors import UsageError
from rltops.exec import Engine, Executor, ExecutorConfig, GreedyPath, PlanExecutor, make_executor
from rltops.exec.continuous import ContinuousExecutor
from rltops.exec.contract import Capabilities
from rltops.exec.evaluate import greedy_episode, walk_distance
from rltops.learning import ModuleMismatchError, QLibrary
from rltops.model import Domain

ROOT = Path(__file__).resolve().parents[2]
FIVE_ROOMS = ROOT / "domains" / "five_rooms.tops"
MOUNTAIN_CAR = ROOT / "domains" / "mountain_car.tops"
QUICK = ExecutorConfig(engine=Engine.PYTHON, step_cap=300)
"""Short trials on the Python engine: the contract, not the learning, is under test."""


def seeing(domain: Domain, top: str, sees: tuple[str, ...]) -> Domain:
    """The domain with TOP ``top`` seeing ``sees``: its saved modules then fit no longer."""
    tops = tuple(dataclasses.replace(t, sees=sees) if t.name == top else t for t in domain.tops)
    return dataclasses.replace(domain, tops=tops)


def made(path: Path, goal: str, config: ExecutorConfig = QUICK, **kw: Any) -> Executor:
    domain = rltops.load(path)
    return make_executor(domain, goal, make_environment(domain), config, **kw)


def saved(ex: Executor, trials: int, folder: Path) -> Path:
    ex.trials(trials)
    ex.library.save(folder)
    return folder


def test_the_factory_chooses_by_the_world_and_both_keep_the_contract() -> None:
    tabular = made(FIVE_ROOMS, "room4", rng=0)
    linear = made(MOUNTAIN_CAR, "over_the_hill", rng=0)
    assert isinstance(tabular, PlanExecutor) and isinstance(tabular, Executor)
    assert isinstance(linear, ContinuousExecutor) and isinstance(linear, Executor)
    assert PlanExecutor.runs(tabular.env) and not ContinuousExecutor.runs(tabular.env)
    assert ContinuousExecutor.runs(linear.env) and not PlanExecutor.runs(linear.env)
    assert tabular.capabilities == Capabilities(
        continuous_states=False,
        abstraction=True,
        trq=True,
        concurrent=True,
        reselect_on_termination=True,
        every_state=True,
        held_out=False,
        stepwise=True,
        policies=True,
        greedy_ties="first",
    )
    assert linear.capabilities == Capabilities(
        continuous_states=True,
        abstraction=True,
        trq=False,
        concurrent=True,
        reselect_on_termination=False,
        every_state=False,
        held_out=True,
        stepwise=False,
        policies=False,
        greedy_ties="random",
    )


def test_what_an_executor_cannot_do_is_refused_in_words() -> None:
    linear = made(MOUNTAIN_CAR, "over_the_hill", rng=0)
    with pytest.raises(UsageError, match="needs a tabular environment"):
        linear.greedy_lengths([0])
    with pytest.raises(UsageError, match="needs a tabular environment with set_state"):
        linear.trial(start=0)
    with pytest.raises(UsageError, match="one greedy choice per observation"):
        linear.greedy_choice(None)
    with pytest.raises(UsageError, match="one greedy choice per step"):
        walk_distance(linear)
    with pytest.raises(UsageError, match="unknown tie rule 'best'"):
        linear.greedy_episode(max_steps=5, ties="best")
    assert linear.goal_distances() is None and linear.trials_run == 0


@pytest.mark.parametrize(
    ("path", "goal", "top", "sees"),
    [
        (FIVE_ROOMS, "room4", "go24", ("x", "y")),
        (MOUNTAIN_CAR, "over_the_hill", "rock", ("position",)),
    ],
    ids=["tabular", "linear"],
)
def test_a_library_that_does_not_fit_is_refused_when_adopted(
    tmp_path: Path, path: Path, goal: str, top: str, sees: tuple[str, ...]
) -> None:
    folder = saved(made(path, goal, rng=0), 3, tmp_path / "lib")
    domain = seeing(rltops.load(path), top, sees)
    env = make_environment(domain)
    headline = rf"\AQ-module '{re.escape(top)}' in {re.escape(str(folder))} sees other features than the TOP:\n"
    with pytest.raises(ModuleMismatchError, match=headline):  # at construction: before any trial
        make_executor(domain, goal, env, QUICK, library=QLibrary.load(folder), rng=1)
    ex = make_executor(domain, goal, env, QUICK, rng=1)
    before = ex.library
    with pytest.raises(ModuleMismatchError, match=headline) as info:
        ex.adopt(QLibrary.load(folder))
    saved_line, domain_line = str(info.value).splitlines()[1:]  # both sides, as the library says
    assert saved_line.startswith(f"  saved:  {top} sees ") and saved_line != domain_line
    assert domain_line == f"  domain: {top} sees {', '.join(sees)}"
    assert ex.library is before and ex.trials_run == 0 and ex.modules == [None] * len(ex.tops)
    ex.trials(1)  # nothing was taken: it learns from scratch as ever
    with pytest.raises(UsageError, match="adopted before the first trial; this executor has run 1"):
        ex.adopt(QLibrary())


CONFIGS = {
    "tabular": (FIVE_ROOMS, "room4", QUICK),
    "tabular-compiled-concurrent": (
        FIVE_ROOMS,
        "room4",
        dataclasses.replace(QUICK, engine=Engine.AUTO, concurrent=True, learner="q"),
    ),
    "tabular-trq": (FIVE_ROOMS, "room4", dataclasses.replace(QUICK, trq=True)),
    "linear": (MOUNTAIN_CAR, "over_the_hill", QUICK),
    "linear-concurrent": (
        MOUNTAIN_CAR,
        "over_the_hill",
        dataclasses.replace(QUICK, concurrent=True, learner="q"),
    ),
}


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_adopting_after_construction_is_giving_the_library_to_it(tmp_path: Path, name: str) -> None:
    path, goal, config = CONFIGS[name]
    folder = saved(made(path, goal, config, rng=0), 4, tmp_path / "lib")
    given = made(path, goal, config, library=QLibrary.load(folder), rng=5)
    later = made(path, goal, config, rng=5)
    first = QLibrary.load(tmp_path / "lib")
    later.adopt(first)  # one library, then another: the first gets its values back
    kept = {n: first[n].to_array() for n in first.names()}
    later.adopt(QLibrary.load(folder))
    assert [t.steps for t in given.trials(6)] == [t.steps for t in later.trials(6)]
    assert given.library.names() == later.library.names()
    for n in given.library.names():
        assert np.array_equal(given.library[n].to_array(), later.library[n].to_array())
    for n, table in kept.items():  # learning went into the second library only
        assert np.array_equal(first[n].to_array(), table)


@pytest.mark.parametrize(("path", "goal"), [(FIVE_ROOMS, "room4"), (MOUNTAIN_CAR, "over_the_hill")])
def test_greedy_episode_has_one_signature_on_both(path: Path, goal: str) -> None:
    ex = made(path, goal, rng=3)
    ex.trials(5)
    seen: list[tuple[int, str]] = []
    obs = ex.env.reset(np.random.default_rng(0), avoid=ex.goal.condition)
    episode = ex.greedy_episode(
        obs, max_steps=40, ties="first", on_step=lambda i, t, o: seen.append((i, t))
    )
    assert isinstance(episode, GreedyPath)
    assert len(episode.states) == episode.length + 1 and len(episode.tops) == episode.length
    assert seen == list(enumerate(episode.tops))
    assert set(episode.tops_used) <= {t.name for t in ex.tops}
    again = greedy_episode(ex, ex.env.reset(np.random.default_rng(0), avoid=ex.goal.condition))
    assert isinstance(again, GreedyPath) and again.length <= 500
    assert ex.trials_run == 5  # greedy episodes are not trials


NEURAL = dataclasses.replace(
    QUICK, learner="dqn", step_cap=40, dqn_hidden=8, dqn_layers=1, dqn_learning_starts=10,
    dqn_batch=4, engine=Engine.AUTO,
)  # fmt: skip
"""The neural engine's smallest: networks of 8 units, updates from the 10th step."""


def test_the_neural_executor_keeps_the_contract(tmp_path: Path) -> None:
    """``--learner dqn`` chooses the neural executor on any world; it declares what it does,
    greedy episodes keep the one signature, and adopting after construction is giving the
    library to the constructor."""
    pytest.importorskip("torch", reason="the neural engine needs torch (rltops[deep])")
    from rltops.exec.neural.executor import NeuralExecutor

    ex = made(FIVE_ROOMS, "room4", NEURAL, rng=0)
    assert isinstance(ex, NeuralExecutor) and isinstance(ex, Executor)
    assert ex.capabilities == Capabilities(
        continuous_states=False,
        abstraction=False,
        trq=False,
        concurrent=True,
        reselect_on_termination=False,
        every_state=True,
        held_out=False,
        stepwise=True,
        policies=True,
        greedy_ties="first",
    )
    folder = saved(ex, 2, tmp_path / "lib")
    given = made(FIVE_ROOMS, "room4", NEURAL, library=QLibrary.load(folder), rng=5)
    later = made(FIVE_ROOMS, "room4", NEURAL, rng=5)
    later.adopt(QLibrary.load(folder))
    assert [t.steps for t in given.trials(2)] == [t.steps for t in later.trials(2)]
    for n in given.library.names():
        a, b = given.library.network(n), later.library.network(n)
        assert a is not None and b is not None
        assert all(np.array_equal(a.params[p], b.params[p]) for p in a.params)
    seen: list[tuple[int, str]] = []
    obs = ex.env.reset(np.random.default_rng(0), avoid=ex.goal.condition)
    episode = ex.greedy_episode(obs, max_steps=20, on_step=lambda i, t, o: seen.append((i, t)))
    assert len(episode.states) == episode.length + 1 and seen == list(enumerate(episode.tops))
    lengths = ex.greedy_lengths([int(obs)])
    assert len(lengths) == 1 and lengths[0] >= -1
    view = made(ROOT / "domains" / "five_rooms_view.tops", "room4", NEURAL, rng=0)
    assert view.capabilities.held_out and not view.capabilities.every_state
    with pytest.raises(UsageError, match="needs a tabular environment"):
        view.greedy_lengths([0])
