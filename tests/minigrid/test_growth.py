"""``--goal mission`` gives modules only to the TOPs the trees name: the first tree's TOPs at
the start, a new tree's (or a grown one's) when it is built; a joining TOP's initial weights
come from the seed and the TOP alone, the modules learnt so far stay as they were, and the
replay's columns say which TOPs learn from each stored step."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

pytest.importorskip("torch", reason="the neural engine needs torch (rltops[deep])")
pytest.importorskip("minigrid", reason="the MiniGrid world needs rltops[minigrid]")

import rltops
from rltops.envs import make_environment
from rltops.exec import ExecutorConfig
from rltops.exec.neural.missions import MissionExecutor, tree_tops
from rltops.gym.missions import parse_mission
from rltops.model import condition_holds

DOMAIN = rltops.load("domains/minigrid.tops")


def executor(seed: int = 0, *, concurrent: bool = True) -> Any:
    config = ExecutorConfig(
        learner="dqn", dqn_shared_torso=True, concurrent=concurrent, step_cap=60,
        dqn_learning_starts=10, dqn_batch=8, dqn_buffer=1000,
    )  # fmt: skip
    return MissionExecutor(
        DOMAIN, make_environment(DOMAIN), config, rng=np.random.default_rng([seed, 0])
    )


def goal(mission: str) -> Any:
    return parse_mission(mission).resolve(())[0]


def heads(ex: Any, name: str) -> dict[str, np.ndarray]:
    k = [t.name for t in ex.tops].index(name)
    arrays = ex.net.module_arrays(k)
    return {n: arrays[n] for n in ex.shape.head()}


def test_only_the_first_trees_tops_have_modules() -> None:
    ex = executor()
    names = [t.name for t in ex.tops]
    assert names == [t.name for t in tree_tops(ex.tree)]
    assert "unlock(yellow)" in names and len(names) < 10 < 500 < len(DOMAIN.tops)
    assert ex.net.flat[ex.shape.head()[0]].shape[0] == len(names) == ex.n_modules
    assert ex.replay.learns.shape[1] == len(names) == len(ex.modules)


def test_a_new_tree_adds_its_tops_and_keeps_what_was_learnt() -> None:
    ex = executor()
    for _ in range(3):
        ex.trial()
    obs = ex.env.reset(np.random.default_rng(5))
    enc = ex._encode(obs)
    k0 = ex.n_modules
    before = [ex._values(k, enc) for k in range(k0)]
    ex.tree_for(goal("get to the green goal square"), ex.env.current_atoms())
    new = [t.name for t in ex.tops[k0:]]
    assert "go_to_goal" in new
    for k in range(k0):
        np.testing.assert_array_equal(ex._values(k, enc), before[k])
    assert ex.learner.target.flat[ex.shape.head()[0]].shape[0] == ex.n_modules
    assert ex.replay.learns.shape[1] == ex.n_modules and len(ex._xs) > ex.n_modules * 4
    ex.trial()  # learning goes on over the longer list


def test_a_joining_tops_weights_come_from_the_seed_and_the_top_alone() -> None:
    early, late = executor(), executor()
    early.tree_for(goal("get to the green goal square"), early.env.current_atoms())
    for _ in range(2):
        late.trial()
    late.tree_for(goal("get to the green goal square"), late.env.current_atoms())
    assert [t.name for t in early.tops] != [t.name for t in late.tops]  # joined in another order
    for name, value in heads(early, "go_to_goal").items():  # not learnt yet in either
        np.testing.assert_array_equal(value, heads(late, "go_to_goal")[name])
    other_seed = executor(seed=1)
    other_seed.tree_for(goal("get to the green goal square"), other_seed.env.current_atoms())
    mine, theirs = heads(early, "go_to_goal"), heads(other_seed, "go_to_goal")
    assert not any(np.array_equal(mine[n], theirs[n]) for n in mine)


def test_concurrent_columns_are_the_pre_images_held_before_each_step() -> None:
    ex = executor()
    for _ in range(3):
        ex.trial()
    assert ex.n_modules > 4  # TOPs joined as the trees grew during the trials
    rp, cond = ex.replay, ex.conditions
    for i in range(rp.size):
        bits = cond.unpack(rp.before[i])
        atoms = frozenset(a for a, on in zip(cond.atoms, bits, strict=True) if on)
        held = [condition_holds(t.pre, atoms, DOMAIN.facts) for t in ex.tops]
        assert rp.learns[i].tolist() == held
    assert rp.learns[:, 4:].any()  # a TOP that joined late learns from earlier steps


def test_the_same_seed_learns_the_same() -> None:
    a, b = executor(), executor()
    runs = [[x.trial().steps for _ in range(3)] for x in (a, b)]
    assert runs[0] == runs[1] and [t.name for t in a.tops] == [t.name for t in b.tops]
    for name, t in a.net.flat.items():
        np.testing.assert_array_equal(t.detach().numpy(), b.net.flat[name].detach().numpy())
