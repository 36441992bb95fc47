"""The plan executor: reactive TOP choice, the schema per TOP, concurrent learning, re-use."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rltops
from rltops.envs import Gridworld, make_environment
from rltops.errors import UsageError
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.learning import QLibrary
from rltops.studies import learn

ROOT = Path(__file__).resolve().parents[2]
FIVE = ROOT / "domains" / "five_rooms.tops"


@pytest.fixture(scope="module")
def domain() -> rltops.Domain:
    return rltops.load(FIVE)


def grid(domain: rltops.Domain) -> Gridworld:
    env = make_environment(domain)
    assert isinstance(env, Gridworld)
    return env


def ones_library(domain: rltops.Domain, env: Gridworld) -> QLibrary:
    """A library whose every module is 1.0 everywhere: any update moves a value."""
    from rltops.learning import ModuleSignature, QModule

    modules = []
    for top in domain.tops:
        sig = ModuleSignature.for_top(top, domain.environment, env)
        modules.append(QModule.for_signature(sig, q=np.ones((env.n_states, 4))))
    return QLibrary(modules)


def changed(ex: PlanExecutor) -> set[str]:
    """The TOPs whose module moved away from 1.0 anywhere."""
    return {t.name for k, t in enumerate(ex.tops) if not np.all(ex.greedy_module(k).q == 1.0)}


def test_active_top_follows_the_tree(domain: rltops.Domain) -> None:
    env = grid(domain)
    ex = PlanExecutor(domain, "room4", env, rng=0)
    expected = {0: "go02", 1: "go12", 2: "go24", 3: "go32"}
    for room, top in expected.items():
        for s in env.states_in_room(room)[:5]:
            active = ex.active_top(s)
            assert active is not None and active.name == top
    assert ex.active_top(env.states_in_room(4)[0]) is None


def test_lazy_tree_grows_only_as_states_are_met(domain: rltops.Domain) -> None:
    env = grid(domain)
    ex = PlanExecutor(domain, "room4", env, rng=0)
    assert ex.tree is not None
    assert ex.tree.stats().nodes == 1  # the goal only
    ex.active_top(env.states_in_room(2)[0])
    assert ex.tree.stats().nodes == 2
    ex.active_top(env.states_in_room(0)[0])
    assert ex.tree.stats().nodes == 3


def test_concurrent_learning_updates_exactly_the_eligible_set(domain: rltops.Domain) -> None:
    env = grid(domain)
    cfg = ExecutorConfig(learner="q", concurrent=True, step_cap=1)
    ex = PlanExecutor(domain, "room4", env, cfg, library=ones_library(domain, env), rng=0)
    start = env.state_at(10, 10)  # the middle of room 2
    record = ex.trial(start=start)
    assert record.steps == 1 and record.capped
    # every TOP whose pre-image is room(2) learnt from the one transition, and no other
    assert changed(ex) == {"go20", "go21", "go23", "go24"}


def test_concurrent_c_trace_closes_every_module_at_the_trials_end(domain: rltops.Domain) -> None:
    env = grid(domain)
    cfg = ExecutorConfig(concurrent=True, step_cap=1)  # C-Trace: updates only when a segment closes
    ex = PlanExecutor(domain, "room4", env, cfg, library=ones_library(domain, env), rng=0)
    ex.trial(start=env.state_at(10, 10))
    assert changed(ex) == {"go20", "go21", "go23", "go24"}


def test_without_concurrency_only_the_active_top_learns(domain: rltops.Domain) -> None:
    env = grid(domain)
    cfg = ExecutorConfig(learner="q", step_cap=5)
    ex = PlanExecutor(domain, "room4", env, cfg, library=ones_library(domain, env), rng=0)
    ex.trial(start=env.state_at(10, 10))
    assert changed(ex) == {"go24"}
    assert [t.name for t, m in zip(ex.tops, ex.modules, strict=True) if m is not None] == ["go24"]


def test_schema_rewards_are_the_papers(domain: rltops.Domain) -> None:
    env = grid(domain)
    ex = PlanExecutor(domain, "room4", env, ExecutorConfig(concurrent=True), rng=0)
    door = env.state_at(22, 13)  # room 2, the door to room 4
    south = env.actions.index("S")
    north = env.actions.index("N")
    rewards = ex.rewards(env.next_state[door * 4 + south])
    assert rewards["go24"] == 1  # post-condition room(4) became true
    assert rewards["go21"] == -1  # left room 2 without reaching room 1
    assert rewards["go02"] == -1  # pre-image room(0) does not hold
    assert ex.rewards(env.next_state[door * 4 + north])["go24"] == 0


def test_monolithic_has_one_module_rewarded_at_the_goal_only(domain: rltops.Domain) -> None:
    env = grid(domain)
    ex = PlanExecutor(domain, "room4", env, ExecutorConfig(monolithic=True, learner="q"), rng=3)
    records = [ex.trial() for _ in range(3)]
    assert all(r.failures == 0 and r.successes == 1 for r in records)
    assert [m is not None for m in ex.modules] == [True]
    assert len(ex.library) == 1


def test_sarsa_cannot_learn_concurrently() -> None:
    with pytest.raises(UsageError, match="on-policy"):
        ExecutorConfig(learner="sarsa-lambda", concurrent=True)


def test_seeded_runs_are_identical_and_independent_of_jobs(domain: rltops.Domain) -> None:
    a = learn(domain, "room4", ExecutorConfig(learner="q"), trials=30, runs=3, seed=11, jobs=1)
    b = learn(domain, "room4", ExecutorConfig(learner="q"), trials=30, runs=3, seed=11, jobs=2)
    assert np.array_equal(a.steps, b.steps)
    c = learn(domain, "room4", ExecutorConfig(learner="q"), trials=30, runs=3, seed=12, jobs=1)
    assert not np.array_equal(a.steps, c.steps)


def test_save_load_gives_identical_tables_and_further_learning(
    domain: rltops.Domain, tmp_path: Path
) -> None:
    first = learn(domain, "room4", trials=20, runs=1, seed=5, save=tmp_path / "lib")
    library = first.runs[0].library
    assert library is not None
    loaded = QLibrary.load(tmp_path / "lib" / "run-000")
    assert set(loaded.names()) == set(library.names())
    for name in library.names():
        assert np.array_equal(loaded[name].to_array(), library[name].to_array())
    # identical further learning from the saved tables and from the in-memory ones
    ex_a = PlanExecutor(domain, "room3", grid(domain), library=loaded, rng=9)
    ex_b = PlanExecutor(domain, "room3", grid(domain), library=library, rng=9)
    steps_a = [ex_a.trial().steps for _ in range(15)]
    steps_b = [ex_b.trial().steps for _ in range(15)]
    assert steps_a == steps_b
    for name in loaded.names():
        assert np.array_equal(loaded[name].to_array(), library[name].to_array())


def test_reuse_keeps_learnt_tops_and_starts_missing_ones_at_zero(
    domain: rltops.Domain, tmp_path: Path
) -> None:
    learn(domain, "room4", trials=30, runs=1, seed=2, save=tmp_path)
    saved = QLibrary.load(tmp_path / "run-000")
    assert {"go02", "go12", "go24"} <= set(saved.names())
    assert "go23" not in saved.names()
    before = saved["go02"].to_array().copy()
    ex = PlanExecutor(domain, "room3", grid(domain), library=saved, rng=0)
    ex.trial()
    assert "go23" in saved.names()  # added, learnt from zero
    assert saved["go02"].to_array().shape == before.shape


def test_greedy_path_is_deterministic_and_stops_on_loops(domain: rltops.Domain) -> None:
    env = grid(domain)
    ex = PlanExecutor(domain, "room4", env, rng=0)
    path = ex.greedy_path(env.state_at(2, 2), ties="first")  # zero tables: N forever
    assert not path.reached
    assert path.states[-1] in path.states[:-1]


def test_learn_refuses_a_domain_without_environment() -> None:
    d = rltops.loads(
        "domain x\ntype R = {0, 1}\npredicate room(r: R) exclusive\n"
        "top go pre room(0) post room(1)\ngoal g = room(1)\n"
    )
    with pytest.raises(UsageError, match="environment"):
        learn(d, "g")


@pytest.mark.slow  # 400 trials, greedy evaluation from every cell
@pytest.mark.parametrize("engine", ["python", pytest.param("compiled", marks=pytest.mark.numba)])
def test_end_to_end_five_rooms_greedy_policy_after_400_trials(
    domain: rltops.Domain, engine: str
) -> None:
    """Issue 4's end-to-end check, seed 0, the paper's settings (ε = 0.1), pinned exactly.

    From all 384 cells outside room 4 the greedy policy reaches it, all within 3 × the BFS
    distance, mean length 28.6 steps (1.52 × the mean BFS distance).  With
    ε = 0.1 the greedy policy is limited by what exploration has tried
    (docs/learning.md; over many seeds: benchmarks/ctrace_variants.py); the
    next test meets the bar with more exploration.  Both engines, one result.
    """
    cfg = ExecutorConfig(engine=engine)  # type: ignore[arg-type]
    result = learn(domain, "room4", cfg, trials=400, runs=1, seed=0)
    greedy = result.runs[0].greedy
    assert greedy is not None
    assert (int(result.steps.sum()), result.capped) == (22586, 0)
    assert (greedy.states, greedy.reached, greedy.within_3x) == (384, 384, 384)
    assert greedy.mean_length == pytest.approx(28.559895833333332, rel=1e-15)


@pytest.mark.slow  # 400 trials, greedy evaluation from every cell
@pytest.mark.parametrize("engine", ["python", pytest.param("compiled", marks=pytest.mark.numba)])
def test_end_to_end_five_rooms_meets_the_greedy_bar_with_more_exploration(
    domain: rltops.Domain, engine: str
) -> None:
    """Issue 4's bar — every cell within 3 × its BFS distance, mean ≤ 1.2 × — with ε = 0.7.

    Same learner (C-Trace, the coin rule), β and γ as the paper; only the
    exploration rate is raised.  Seed 0, pinned: all 384 cells within 3 ×,
    mean 19.01 steps against 18.79 (1.01 ×).
    """
    cfg = ExecutorConfig(epsilon=0.7, engine=engine)  # type: ignore[arg-type]
    result = learn(domain, "room4", cfg, trials=400, runs=1, seed=0)
    greedy = result.runs[0].greedy
    assert greedy is not None
    assert (int(result.steps.sum()), result.capped) == (55333, 0)
    assert greedy.reached == greedy.within_3x == greedy.states == 384
    assert greedy.mean_length == pytest.approx(19.005208333333332, rel=1e-15)
