# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Gymnasium both ways
#
# **Gymnasium → rltops**: any Gymnasium environment with a `Discrete` action space can be the
# world of a `.tops` domain — `environment gymnasium(id = …)` plus a labeller that says which
# atoms hold.  **rltops → Gymnasium**: any TOP (or a whole goal) is a `gymnasium.Env` whose
# reward is the RL-TOPs schema, so a Gymnasium learner can learn a behaviour and hand it back
# to the plan.  Details and limits: [gymnasium.md](../gymnasium.md).

# %%
import os

# pygame draws Gymnasium's frames into arrays: no sound device or display needed
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import gymnasium
import matplotlib.pyplot as plt
import numpy as np
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import TimeLimit

import rltops
import rltops.gym  # registers rltops/FiveRooms-v0 with Gymnasium
from rltops import resources
from rltops.envs import make_environment
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.gym import TopEnv
from rltops.render import Picture
from rltops.render.frames import Film, world_frames

# %% [markdown]
# ## Gymnasium → rltops: FrozenLake
#
# Two TOPs: get from the upper half of the lake to the lower half without falling in a hole,
# then to the goal.  The `labels` table gives each of the 16 states its atoms.

# %%
frozen = rltops.loads(
    """
domain frozen
predicate upper
predicate lower
predicate hole
predicate at_goal
top descend pre upper and not hole post lower
top finish  pre lower and not hole post at_goal
goal reach = at_goal
environment gymnasium(id = "FrozenLake-v1", is_slippery = false,
    labels = "0..7: upper; 8..15: lower; 5, 7, 11, 12: hole; 15: at_goal")
""",
    name="frozen.tops",
)
Picture(rltops.build_tree(frozen, "reach"), title="frozen: reach")

# %%
lake = make_environment(frozen, render_mode="rgb_array")
executor = PlanExecutor(frozen, "reach", lake, ExecutorConfig(), rng=0)
trials = executor.trials(300)
print("fell in a hole:", sum(t.capped for t in trials), "of 300 trials")
walk = executor.greedy_episode()  # exploration off, from Gymnasium's own start
print(walk.length, "steps:", " -> ".join(dict.fromkeys(walk.tops)))
assert walk.reached and walk.length == 6  # the shortest way round the holes

# %% [markdown]
# Gymnasium draws the lake itself (`render_mode="rgb_array"`); a `Film` puts each frame beside
# the TR-tree with the active node lit, as `rltops run --video` does.  The greedy walk again,
# filmed:

# %%
film = Film(
    world_frames(lake, goal=executor.goal.condition),
    executor.tree,
    lake.atoms,
    tops=[t.name for t in executor.tops],
)
episode = executor.greedy_episode(on_step=film.on_step)
film.end(episode.length, episode.states[-1], reached=episode.reached)  # observation = state
fig, axes = plt.subplots(2, 4, figsize=(12, 4.6))
for ax, frame in zip(axes.flat, film.frames, strict=False):
    ax.imshow(frame)
    ax.set_axis_off()
for ax in axes.flat[len(film.frames) :]:
    ax.set_visible(False)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Gymnasium → rltops: Taxi
#
# `domains/taxi.tops` (shipped) binds Gymnasium's Taxi-v4 with its own labeller
# (`rltops.gym.taxi:labels`): TOPs to reach the passenger, pick them up, drive to the
# destination and drop them.  RL-TOPs against one monolithic Q-module, 3 runs of 300 trials:

# %%
taxi = rltops.load(resources.shipped_domain("taxi"))
modular = rltops.learn(taxi, "delivered", trials=300, runs=3, seed=0)
flat = rltops.learn(taxi, "delivered", ExecutorConfig(monolithic=True), trials=300, runs=3, seed=0)
fig, ax = plt.subplots(figsize=(6.5, 3.5))
for result, label, style in ((flat, "monolithic", "--"), (modular, "RL-TOPs", "-")):
    cumulative = result.steps.cumsum(axis=1).mean(axis=0)
    ax.plot(np.arange(1, cumulative.size + 1), cumulative, ls=style, color="0.2", label=label)
ax.set_xlabel("trial")
ax.set_ylabel("cumulative steps (mean of 3 runs)")
ax.set_title("Taxi-v4")
ax.legend(frameon=False)
plt.show()
print("first 20 trials:", round(flat.summary()["first_20_mean"]), "monolithic,",
      round(modular.summary()["first_20_mean"]), "RL-TOPs")  # fmt: skip

# %% [markdown]
# ## rltops → Gymnasium: one TOP as an environment
#
# `TopEnv(domain, "go24")` is the behaviour *room 2 → room 4* of the five rooms as a
# `gymnasium.Env`: observations are state indices, actions the four moves, reward +1 when the
# post-condition holds and −1 when the pre-image is left.  It passes Gymnasium's own checker.

# %%
five_rooms = resources.shipped_domain("five_rooms")
check_env(TopEnv(five_rooms, "go24"), skip_render_check=True)
env = TimeLimit(TopEnv(five_rooms, "go24"), max_episode_steps=300)
print(env.observation_space, env.action_space)

# %% [markdown]
# Any learner that speaks Gymnasium can learn it; here plain tabular Q-learning.

# %%
rng = np.random.default_rng(0)
q = np.zeros((env.observation_space.n, env.action_space.n))
lengths = []
for episode in range(1000):
    s, _ = env.reset(seed=episode)
    done, steps = False, 0
    while not done:
        best = np.flatnonzero(q[s] == q[s].max())  # greedy, ties at random
        a = int(rng.integers(4)) if rng.random() < 0.2 else int(rng.choice(best))
        s2, r, terminated, truncated, _ = env.step(a)
        q[s, a] += 0.5 * ((r if terminated else r + 0.95 * q[s2].max()) - q[s, a])
        s, done, steps = s2, terminated or truncated, steps + 1
    lengths.append(steps)
fig, ax = plt.subplots(figsize=(6.5, 3))
ax.plot(np.convolve(lengths, np.ones(20) / 20, mode="valid"), color="0.2")
ax.set_xlabel("episode")
ax.set_ylabel("steps (20-episode mean)")
ax.set_title("Q-learning go24 through TopEnv")
plt.show()

# %% [markdown]
# ## …and back into the plan
#
# `use_policy` lets the learnt policy drive `go24` while the tree's other TOPs learn as
# Q-modules.

# %%
rooms = rltops.load(five_rooms)
grid = make_environment(rooms)
plan = PlanExecutor(rooms, "room4", grid, ExecutorConfig(), rng=0)
plan.use_policy("go24", lambda s: int(np.argmax(q[s])))
plan.trials(150)
path = plan.greedy_path(grid.state_at(1, 1))
assert path.reached
print(path.length, "steps from (1, 1):", " -> ".join(dict.fromkeys(path.tops)))
print(grid.render(path.states))

# %% [markdown]
# ## A whole goal as a registered environment
#
# `import rltops.gym` registers `rltops/FiveRooms-v0` (goal `room4`, or `top=` one TOP):
# `gymnasium.make` it like any other environment.

# %%
made = gymnasium.make("rltops/FiveRooms-v0")
observation, info = made.reset(seed=0)
print(made.spec.id, made.observation_space, sorted(map(str, info["atoms"])))
total = 0.0
for _ in range(50):
    observation, reward, terminated, truncated, info = made.step(made.action_space.sample())
    total += float(reward)
print("reward after 50 random steps:", total)
made.close()
