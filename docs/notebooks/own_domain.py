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
# # Your own domain and world
#
# A domain says *what* the behaviours are (TOPs: pre-image, post-condition); a world says how
# the primitive actions change the state and which atoms hold.  This notebook writes both
# from scratch: first a new map for the built-in gridworld (a layout file and a seven-line
# domain), then a world of its own — a corridor with a key and a locked door, about twenty-five
# lines of Python — registered under the name that a ten-line domain's `environment` line uses.

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import rltops
from rltops.envs import make_environment, register_environment
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.model import Atom, condition_holds
from rltops.render import Picture, render_text

# %% [markdown]
# ## A new map for the gridworld
#
# A layout is a text file: `#` walls, a digit per free cell naming its room.  Three rooms in a
# row, joined by one-cell doors (a door belongs to the room whose digit it carries):

# %%
folder = Path(tempfile.mkdtemp(prefix="rltops-own-"))
(folder / "three_rooms.txt").write_text(
    """
#################
#00000#11111#2222#
#00000#11111#2222#
#000000111111222#
#00000#11111#2222#
#################
""".replace("2222#", "222#"),
    encoding="utf-8",
)
(folder / "three_rooms.tops").write_text(
    """
domain three_rooms
type Room = {0, 1, 2}
predicate room(r: Room) exclusive
top go01 pre room(0) post room(1)
top go12 pre room(1) post room(2)
goal east = room(2)
environment gridworld(layout = "three_rooms.txt")
""",
    encoding="utf-8",
)
three = rltops.load(folder / "three_rooms.tops")
grid = make_environment(three)
print(grid)
print(grid.render(rooms=True))

# %%
result = rltops.learn(three, "east", trials=100, runs=3, seed=0)
print("first 20 trials, mean steps:", round(result.summary()["first_20_mean"]))
print("greedy path length / BFS distance:", round(result.summary()["greedy_ratio"], 2))

# %% [markdown]
# ## A world of your own
#
# The executor needs only the members of `rltops.envs.Env`: the action names, the number of
# low-level states, the predicates the world senses, an id for its state space, `reset`,
# `step`, `state_index` and `atoms`.  The corridor has `length` cells; the key lies in cell 0,
# the door is the last cell, and `exit` there with the key leads outside.  A state is
# `2 × cell + key`, and one extra state is *outside*.


# %%
class Corridor:
    """A corridor with a key at one end and a locked door at the other."""

    actions = ("left", "right", "pick", "exit")
    predicates = frozenset({"has_key", "at_door", "outside"})

    def __init__(self, length: int) -> None:
        self.length, self.n_states = length, 2 * length + 1  # (cell, key) pairs, then outside
        self.state_space_id, self.rng, self.s = f"corridor-{length}", np.random.default_rng(), 0

    def reset(self, seed=None, *, avoid=None):
        """A start drawn uniformly among the states where ``avoid`` (the goal) does not hold."""
        self.rng = np.random.default_rng(seed) if isinstance(seed, int) else seed or self.rng
        starts = [
            s for s in range(self.n_states) if not condition_holds(avoid or (), self.atoms(s))
        ]
        self.s = int(self.rng.choice(starts))
        return self.s

    def step(self, action: int) -> int:
        """Move, pick the key up in cell 0, or go out through the door holding it."""
        cell, key = divmod(self.s, 2)
        if self.s == self.n_states - 1 or (action == 3 and key and cell == self.length - 1):
            self.s = self.n_states - 1  # outside stays outside
        else:
            cell = min(max(cell + (action == 1) - (action == 0), 0), self.length - 1)
            self.s = 2 * cell + (key or (action == 2 and cell == 0))
        return self.s

    def state_index(self, s: int) -> int:
        """The observation is the state index itself."""
        return s

    def atoms(self, s: int) -> frozenset[Atom]:
        """The high-level state: which of the three predicates hold."""
        if s == self.n_states - 1:
            return frozenset({Atom("has_key"), Atom("outside")})
        cell, key = divmod(s, 2)
        names = ["has_key"] * key + ["at_door"] * (cell == self.length - 1)
        return frozenset(Atom(name) for name in names)


register_environment(
    "corridor", lambda binding, domain: Corridor(int(binding.get("length", 10))), replace=True
)

# %% [markdown]
# The domain: three TOPs and a goal; its `environment` line names the world just registered.

# %%
key_door = rltops.loads(
    """
domain key_door
predicate has_key
predicate at_door
predicate outside
top fetch pre not has_key post has_key
top walk  pre has_key and not at_door post at_door
top leave pre has_key and at_door post outside
goal escape = outside
environment corridor(length = 12)
""",
    name="key_door.tops",
)
print(key_door.summary())
tree = rltops.build_tree(key_door, "escape")
print(render_text(tree))

# %% [markdown]
# `fetch` appears twice: regression finds that a key-less agent already at the door must fetch
# the key too.  Each TOP still has one Q-module, shared by its nodes.

# %%
Picture(tree, title="key_door: escape")

# %% [markdown]
# ## Learning in the new world
#
# `make_environment` builds the world from the `environment` line; a `PlanExecutor` runs
# trials on the TR-tree, each TOP learning from the RL-TOPs reinforcement schema.

# %%
corridor = make_environment(key_door)
executor = PlanExecutor(key_door, "escape", corridor, ExecutorConfig(), rng=0)
trials = executor.trials(300)
steps = np.array([t.steps for t in trials])
print("mean steps, first 20 trials:", steps[:20].mean(), " last 20:", steps[-20:].mean())

fig, ax = plt.subplots(figsize=(6.5, 3.2))
ax.plot(np.arange(1, steps.size + 1), steps, lw=0.8, color="0.3")
ax.set_yscale("log")
ax.set_xlabel("trial")
ax.set_ylabel("steps to get out")
ax.set_title("key_door: learning the three TOPs")
plt.show()

# %% [markdown]
# With exploration off the learnt behaviours take the shortest way: walk to cell 0, pick the
# key up, walk to the door, exit.

# %%
for module in executor.modules:
    module.epsilon = 0.0
greedy = executor.trials(20)
print([t.steps for t in greedy])
print(greedy[0].tops_used)
assert all(not t.capped for t in greedy)
longest = 2 * (corridor.length - 1) + 2  # from the door without the key: there, back, pick, exit
assert max(t.steps for t in greedy) <= longest
