"""rltops TOPs and goals as Gymnasium environments, and external policies plugged back in."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium")

import gymnasium
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import TimeLimit

import rltops
import rltops.gym
from rltops.envs import Gridworld
from rltops.errors import UsageError
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.gym import ENV_IDS, GoalEnv, Policy, PolicyModule, TopEnv
from rltops.gym.registration import FIVE_ROOMS_TOPS

ROOT = Path(__file__).resolve().parents[2]
FIVE_ROOMS = str(ROOT / "domains" / "five_rooms.tops")
TAXI = str(ROOT / "domains" / "taxi.tops")


def checked(env: gymnasium.Env) -> None:  # type: ignore[type-arg]
    """``check_env`` with its warnings as errors (the one about a missing spec aside)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    bad = [w for w in caught if "not having a spec" not in str(w.message)]
    assert not bad, [str(w.message) for w in bad]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_registered_environment_passes_check_env(env_id: str) -> None:
    if "Hexapod" in env_id:
        pytest.importorskip("pybullet")
    env = gymnasium.make(env_id)
    checked(env.unwrapped)
    obs, _info = env.reset(seed=5)
    assert obs in env.observation_space
    env.close()


def test_hexapod_registration_goal_and_top() -> None:
    pytest.importorskip("pybullet", reason="the hexapod needs pybullet (the hexapod extra)")
    env = gymnasium.make("rltops/Hexapod-v0", top="orient")
    assert isinstance(env.unwrapped, TopEnv) and env.unwrapped.top.name == "orient"
    checked(env.unwrapped)
    env.close()


def test_five_rooms_registration_goal_and_top() -> None:
    env = gymnasium.make("rltops/FiveRooms-v0")
    assert isinstance(env.unwrapped, GoalEnv) and env.spec is not None
    assert env.spec.max_episode_steps == 1000
    assert env.observation_space == gymnasium.spaces.Discrete(468)
    assert env.action_space == gymnasium.spaces.Discrete(4)
    room3 = gymnasium.make("rltops/FiveRooms-v0", goal="room3").unwrapped
    assert isinstance(room3, GoalEnv) and room3.goal.name == "room3"
    go24 = gymnasium.make("rltops/FiveRooms-v0", top="go24").unwrapped
    assert isinstance(go24, TopEnv) and go24.top.name == "go24"
    checked(go24)
    # the packaged copy of the domain is domains/five_rooms.tops
    shipped = rltops.load(FIVE_ROOMS)
    packaged = rltops.loads(FIVE_ROOMS_TOPS)
    assert (packaged.tops, packaged.goals, packaged.environment) == (
        shipped.tops,
        shipped.goals,
        shipped.environment,
    )


@pytest.mark.parametrize(
    ("path", "top"),
    [(FIVE_ROOMS, "go24"), (FIVE_ROOMS, "go02"), (TAXI, "pickup(R)"), (TAXI, "goto(G)")],
)
def test_top_env_passes_check_env(path: str, top: str) -> None:
    checked(TopEnv(path, top))


def test_top_env_on_a_stepped_gymnasium_environment() -> None:
    text = Path(TAXI).read_text(encoding="utf-8").replace("tabular = true", "max_episode_steps = 0")
    env = TopEnv(rltops.loads(text, "taxi.tops"), "pickup(R)")
    checked(env)
    _s, info = env.reset(seed=0)
    atoms = {str(a) for a in info["atoms"]}
    assert {"waiting(R)", "taxi_at(R)"} <= atoms
    _s2, r, terminated, truncated, _ = env.step(4)  # pickup
    assert (r, terminated, truncated) == (1.0, True, False)
    with pytest.raises(UsageError, match="the episode is over"):
        env.step(0)


def test_top_env_schema_rewards_and_starts() -> None:
    env = TopEnv(FIVE_ROOMS, "go24")
    grid = env.rltops_env
    assert isinstance(grid, Gridworld)
    starts = env.start_states()
    assert set(starts) == set(grid.states_in_room(2))
    _s, _ = env.reset(seed=0, options={"state": grid.state_at(22, 13)})  # the door to room 4
    _s2, r, terminated, truncated, _info = env.step(1)  # south, into room 4
    assert (r, terminated, truncated) == (1.0, True, False)
    env.reset(options={"state": grid.state_at(7, 7)})  # the door to room 0
    assert env.step(0)[1:3] == (-1.0, True)  # north, out of the pre-image: failure
    env.reset(options={"state": grid.state_at(10, 10)})
    assert env.step(2)[1:4] == (0.0, False, False)
    with pytest.raises(UsageError, match="not a start state"):
        env.reset(options={"state": grid.state_at(1, 1)})
    goal = GoalEnv(FIVE_ROOMS, "room4")
    assert room4_free(goal.start_states(), grid)


def room4_free(states: tuple[int, ...], grid: Gridworld) -> bool:
    return len(states) == 468 - 84 and all(grid.room_of[s] != 4 for s in states)


# -- an external learner, written against Gymnasium's API only -------------------------------------


def q_learning(env: gymnasium.Env, episodes: int, seed: int) -> np.ndarray:  # type: ignore[type-arg]
    """Plain tabular Q-learning with ε-greedy exploration, the way any Gymnasium user would."""
    rng = np.random.default_rng(seed)
    n_s = int(env.observation_space.n)  # type: ignore[attr-defined]
    n_a = int(env.action_space.n)  # type: ignore[attr-defined]
    q = np.zeros((n_s, n_a))
    alpha, gamma, eps = 0.5, 0.95, 0.2
    for episode in range(episodes):
        s, _ = env.reset(seed=seed + episode)
        done = False
        while not done:
            if rng.random() < eps:
                a = int(rng.integers(n_a))
            else:
                best = np.flatnonzero(q[s] == q[s].max())
                a = int(rng.choice(best))
            s2, r, terminated, truncated, _ = env.step(a)
            target = r if terminated else r + gamma * q[s2].max()
            q[s, a] += alpha * (target - q[s, a])
            s, done = s2, terminated or truncated
    return q


@pytest.mark.slow
def test_a_policy_learnt_through_top_env_plugs_back_into_the_plan() -> None:
    top_env = TimeLimit(TopEnv(FIVE_ROOMS, "go24"), max_episode_steps=300)
    q = q_learning(top_env, episodes=1000, seed=1)

    def policy(state: int) -> int:
        return int(np.argmax(q[state]))

    assert isinstance(policy, Policy)
    domain = rltops.load(FIVE_ROOMS)
    grid = Gridworld("five_rooms")
    ex = PlanExecutor(domain, "room4", grid, ExecutorConfig(), rng=0)
    module = ex.use_policy("go24", policy)
    assert isinstance(module, PolicyModule)
    before = module.to_array()
    records = [ex.trial() for _ in range(150)]  # go02, go12, go32 learn; go24 is the policy
    assert np.array_equal(module.to_array(), before)  # the external policy was not changed
    assert "go24" not in ex.library.names()  # and is not saved as a Q-module
    assert {"go02", "go12", "go32"} <= set(ex.library.names())
    assert any("go24" in r.tops_used for r in records)
    for s in grid.states_in_room(2):  # go24 runs the external policy, greedily, from room 2
        path = ex.greedy_path(s, ties="first")
        assert path.reached and set(path.tops) == {"go24"}
        assert path.length <= 3 * grid.distances_to_room(4)[s]
    reached = [ex.greedy_path(s).reached for s in range(grid.n_states) if grid.room_of[s] != 4]
    assert (sum(reached), len(reached)) == (370, 384)  # seeded, pinned: 96 % of the cells


def test_use_policy_checks_its_arguments() -> None:
    domain = rltops.load(FIVE_ROOMS)
    ex = PlanExecutor(domain, "room4", Gridworld("five_rooms"), ExecutorConfig(), rng=0)
    with pytest.raises(UsageError, match="no TOP 'go99'"):
        ex.use_policy("go99", lambda s: 0)
    with pytest.raises(UsageError, match="returned 4 in state 0: not an action index"):
        ex.use_policy("go24", lambda s: 4)
    with pytest.raises(UsageError, match=r"returned 1\.5"):
        ex.use_policy("go24", lambda s: 1.5)  # type: ignore[arg-type,return-value]
    module = ex.use_policy(domain.top("go24"), lambda s: np.int64(2))  # type: ignore[arg-type,return-value]
    assert module.act(0) == module.greedy(0) == 2


def test_goal_env_needs_a_named_goal_when_there_are_several() -> None:
    with pytest.raises(UsageError, match="has 2 goals"):
        GoalEnv(FIVE_ROOMS)
    assert GoalEnv(TAXI).goal.name == "delivered"
    with pytest.raises(UsageError, match="renders nothing"):
        GoalEnv(TAXI, render_mode="human")
