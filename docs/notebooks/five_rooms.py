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
# # The five rooms: from a domain file to learnt behaviours and Graph 1
#
# The gridworld of Ryan & Pendrith (1998): five rooms, eight teleo-operators (TOPs) that each
# move the agent from one room to a neighbour, and the goal *be in room 4*.  This notebook
# reads the shipped domain file, plans its teleo-reactive tree (the paper's Figure 3), learns
# the TOPs' behaviours with C-Trace, runs the learnt behaviour greedily, and reproduces the
# paper's Graph 1 with a smaller budget than `rltops experiment paper` (seeded: the numbers
# below are the same on every machine).

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, Markdown, display

import rltops
from rltops import resources
from rltops.envs import make_environment
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.render import Picture, render_text
from rltops.render.frames import Film, world_frames
from rltops.studies.experiment import load_experiment, run_experiment, with_overrides

# %% [markdown]
# ## The domain file
#
# `rltops.resources.shipped_domain` finds the shipped `five_rooms.tops` wherever rltops is
# installed (in a checkout it is also `domains/five_rooms.tops`).

# %%
path = resources.shipped_domain("five_rooms")
print(path.read_text(encoding="utf-8"))

# %%
rooms = rltops.load(path)
print(rooms.summary())
print([top.name for top in rooms.tops])

# %% [markdown]
# ## The TR-tree
#
# Goal regression through the TOPs gives the teleo-reactive tree: the goal at the root, and
# under each node the TOPs whose post-condition achieves that node's condition.  The text form
# and the Graphviz picture (`Picture` is what Jupyter shows as SVG):

# %%
tree = rltops.build_tree(rooms, "room4")
print(render_text(tree))

# %%
Picture(tree, title="five_rooms: room4 (Figure 3)")

# %% [markdown]
# ## Learning the behaviours
#
# `rltops.learn` gives every TOP of the tree its own Q-module and trains them with the
# paper's reinforcement schema: +1 when a TOP's post-condition becomes true, −1 when its
# pre-image is left first.  Four independent runs of 200 trials (seed 0):

# %%
result = rltops.learn(rooms, "room4", trials=200, runs=4, seed=0)
summary = result.summary()
print("steps of the first 20 trials, mean over runs:", round(summary["first_20_mean"]))
print("steps of the last 20 trials, mean length:", round(summary["last_20_mean_length"], 1))
print("start cells from which the greedy policy reaches room 4:", summary["greedy_reached_mean"])

# %%
steps = result.steps  # runs × trials
fig, ax = plt.subplots(figsize=(6.5, 3.5))
for run, row in enumerate(steps):
    ax.plot(np.arange(1, row.size + 1), row, lw=0.8, alpha=0.7, label=f"run {run}")
ax.set_yscale("log")
ax.set_xlabel("trial")
ax.set_ylabel("steps to reach room 4")
ax.set_title("RL-TOPs learning room 4: steps per trial")
ax.legend(frameon=False, fontsize=8)
plt.show()

# %% [markdown]
# ## The learnt behaviour, run greedily
#
# A new executor takes the first run's Q-library, with exploration off, and follows the
# TR-tree from the cell (3, 2) in room 0.  Each step shows the active TOP.

# %%
library = result.runs[0].library
assert library is not None
grid = make_environment(rooms)
greedy = PlanExecutor(rooms, "room4", grid, ExecutorConfig(epsilon=0.0), library=library, rng=0)
walk = greedy.greedy_path(grid.state_at(3, 2))
print(walk.length, "steps, reached:", walk.reached)
print(" -> ".join(dict.fromkeys(walk.tops)))
print(grid.render(walk.states))

# %% [markdown]
# The same run as `rltops run --video` films it: the world beside its TR-tree, the active
# node lit.  Here the frame where the agent passes into room 2 and the last frame:

# %%
film = Film(
    world_frames(grid, goal=greedy.goal.condition),
    greedy.tree,
    grid.atoms,
    tops=[t.name for t in greedy.tops],
    title="five_rooms: room4",
)
for i, state in enumerate(walk.states):
    observation = grid.set_state(state)
    if i < len(walk.tops):
        film.on_step(i, walk.tops[i], observation)
    else:
        film.end(i, observation, reached=walk.reached)
switch = next(i for i, top in enumerate(walk.tops) if top == "go24")
fig, axes = plt.subplots(2, 1, figsize=(8, 7))
for ax, index in zip(axes, (switch, len(film.frames) - 1), strict=True):
    ax.imshow(film.frames[index])
    ax.set_axis_off()
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Graph 1
#
# The paper's experiment `paper` compares four configurations: (1a) one monolithic Q-module,
# (1b) RL-TOPs, (2) RL-TOPs for room 3 re-using the behaviours (1b) learnt, (3) concurrent
# learning.  The shipped definition runs 20 runs × 400 trials; here 8 runs × 300 trials keep
# the notebook quick.  `run_experiment` writes `trials.csv`, `summary.json`, `table.md` and
# the plot, as `rltops experiment paper` does.

# %%
spec = with_overrides(load_experiment("paper"), runs=8, trials=300)
out = Path(tempfile.mkdtemp(prefix="rltops-paper-"))
experiment = run_experiment(spec, out, progress=False)
print([f.name for f in experiment.files])

# %%
display(Image(filename=str(out / "graph1.png")))

# %%
display(Markdown((out / "table.md").read_text(encoding="utf-8")))

# %% [markdown]
# The monolithic learner (1a) needs about three times the steps of RL-TOPs (1b) in the first
# 20 trials (the paper: 2.25 times); why the shapes of the curves differ from the paper's, and
# the closest honest match, are in [graph1.md](../graph1.md) and [results.md](../results.md).

# %%
first_20 = {c: experiment.recorded_steps(c)[:, :20].sum(axis=1).mean() for c in ("1a", "1b")}
print(
    {c: round(v) for c, v in first_20.items()}, "ratio", round(first_20["1a"] / first_20["1b"], 2)
)
assert first_20["1a"] > first_20["1b"]
