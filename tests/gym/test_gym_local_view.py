"""The local-view gridworld as a Gymnasium task (``rltops/FiveRoomsView-v0``, GoalEnv, TopEnv):
Box observations, the monolithic +1 at the goal, the schema's ±1 for one TOP, Gymnasium's checker."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="needs the gym extra")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import rltops.gym  # noqa: E402
from rltops.envs import LocalView  # noqa: E402
from rltops.errors import UsageError  # noqa: E402
from rltops.gym import GoalEnv, TopEnv  # noqa: E402
from rltops.gym.registration import five_rooms_domain  # noqa: E402

N, S, E, W = range(4)


def test_registered_and_checked() -> None:
    assert "rltops/FiveRoomsView-v0" in rltops.gym.ENV_IDS
    env = gymnasium.make("rltops/FiveRoomsView-v0")
    assert env.spec is not None and env.spec.max_episode_steps == 1000
    assert env.observation_space == gymnasium.spaces.Box(0, 1, (7, 7, 6), np.uint8)
    assert env.action_space == gymnasium.spaces.Discrete(4)
    check_env(env.unwrapped, skip_render_check=True)
    five = gymnasium.make("rltops/FiveRoomsView-v0", view=5, top="go24")
    assert five.observation_space.shape == (5, 5, 6)


def test_goal_env_rewards_the_goal_only() -> None:
    world = LocalView("five_rooms", view=7)
    env = GoalEnv(five_rooms_domain(), "room4", world)
    start = world.grid.state_at(22, 12)  # two moves above room 4's first cell
    obs, info = env.reset(options={"state": start})
    assert np.array_equal(obs, world.view_at(start)) and obs.flags.writeable
    assert obs is not world.view_at(start)  # a copy: Gymnasium's users keep observations
    assert info["atoms"] == world.grid.state_atoms(start)
    obs, r, terminated, truncated, _ = env.step(S)  # onto the door, still room 2
    assert (r, terminated, truncated) == (0.0, False, False)
    obs, r, terminated, truncated, info = env.step(S)
    assert (r, terminated, truncated) == (1.0, True, False)
    assert np.array_equal(obs, world.view_at(world.grid.state_at(22, 14)))
    with pytest.raises(UsageError, match=r"not a start state"):
        env.reset(options={"state": world.grid.state_at(28, 19)})  # in room 4 already


def test_top_env_fails_on_leaving_the_pre_image() -> None:
    world = LocalView("five_rooms", view=5)
    env = TopEnv(five_rooms_domain(), "go24", world)
    env.reset(options={"state": world.grid.state_at(7, 8)})  # room 2, below the door to room 0
    _, r, terminated, _, info = env.step(N)  # onto the door: still room 2
    assert (r, terminated) == (0.0, False)
    _, r, terminated, _, info = env.step(N)  # into room 0: the pre-image is left
    assert (r, terminated) == (-1.0, True)
    assert info["atoms"] == world.grid.state_atoms(world.grid.state_at(7, 6))


def test_same_seed_same_episode() -> None:
    def episode(seed: int) -> list[bytes]:
        env = gymnasium.make("rltops/FiveRoomsView-v0")
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        seen = [obs.tobytes()]
        for _ in range(50):
            obs, *_ = env.step(env.action_space.sample())
            seen.append(obs.tobytes())
        return seen

    assert episode(1) == episode(1)
    assert episode(1) != episode(2)
