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
# # PDDL in, TR-tree out
#
# rltops reads the STRIPS fragment of PDDL, turns every action into a teleo-operator and
# plans the task by growing a teleo-reactive tree from the goal until it covers the initial
# state (A* on the actions' costs, with h² mutex pruning).  This notebook plans the Sussman
# anomaly and three more tasks from rltops's own test fixtures (`tests/pddl/fixtures/` of a
# checkout), draws the tree, follows the plan it prescribes, shows that a *universal* tree
# keeps prescribing when the world is disturbed, and writes the task back as PDDL.
# The command-line form is `rltops plan DOMAIN.pddl PROBLEM.pddl --render tree.svg`
# ([pddl.md](../pddl.md)).

# %%
from pathlib import Path

import rltops
from rltops.lang.format import format_domain
from rltops.lang.pddl import domain_to_pddl, load_pddl, loads_pddl, plan_lines, problem_to_pddl
from rltops.model import Atom
from rltops.planning import build_tree, prescribed_plan
from rltops.render import Picture, render_text

FIXTURES = Path(rltops.__file__).resolve().parents[1] / "tests" / "pddl" / "fixtures"
print((FIXTURES / "blocks-domain.pddl").read_text(encoding="utf-8"))
print((FIXTURES / "blocks-3.pddl").read_text(encoding="utf-8"))

# %% [markdown]
# ## The task as a `.tops` domain
#
# Each action becomes a TOP schema: precondition → pre-image, add effects → post-condition,
# delete effects → side effects; the problem's goal and initial state become a `goal` and an
# `init` declaration (this is what `rltops convert` prints).

# %%
task = load_pddl(FIXTURES / "blocks-domain.pddl", FIXTURES / "blocks-3.pddl")
print(task.domain.summary())
print(format_domain(task.domain))

# %% [markdown]
# ## The TR-tree, grown lazily from the goal
#
# The root is the goal; each child is the condition under which one more TOP achieves its
# parent.  Growth stops as soon as a node covers the initial state, which is lit in the
# picture: the plan is the path from there to the root.

# %%
tree = build_tree(task.domain, task.goal, mode="lazy", initial=task.initial, mutexes=True)
print(tree.result.message)
print(render_text(tree))

# %%
start = tree.active(task.initial)
Picture(tree, highlight=start.node, title="blocks: sussman, from the initial state")

# %%
plan = prescribed_plan(tree, task.initial)
print("\n".join(plan_lines(plan)))
assert plan_lines(plan) == [
    "(unstack c a)", "(put-down c)", "(pick-up b)", "(stack b c)", "(pick-up a)", "(stack a b)"
]  # fmt: skip

# %% [markdown]
# ## Teleo-reactive: the universal tree
#
# A plan is one path; a TR-tree is a policy.  The *universal* tree covers every state from
# which the goal can be reached (285 conditions for three blocks), so when something knocks
# the world about mid-plan the tree simply prescribes from wherever it is now.  Suppose that
# after `(pick-up b)` the arm drops b back on the table and someone puts c onto b:

# %%
universal = build_tree(task.domain, task.goal, mode="universal")
print(universal.result.message)
disturbed = {
    Atom("ontable", ("a",)), Atom("ontable", ("b",)), Atom("on", ("c", "b")),
    Atom("clear", ("a",)), Atom("clear", ("c",)), Atom("handempty"),
}  # fmt: skip
print("\n".join(plan_lines(prescribed_plan(universal, disturbed))))

# %% [markdown]
# ## Back to PDDL
#
# `domain_to_pddl` and `problem_to_pddl` write any domain as PDDL that pyperplan and Fast
# Downward read (`rltops export task.tops --pddl out/`).  Read back, the task plans the same.

# %%
domain_text = domain_to_pddl(task.domain)
problem_text = problem_to_pddl(task.domain, task.domain.goal(task.goal), sorted(task.initial))
print(problem_text)
again = loads_pddl(domain_text, problem_text, "domain.pddl", "problem.pddl")
tree_again = build_tree(again.domain, again.goal, mode="lazy", initial=again.initial, mutexes=True)
assert plan_lines(prescribed_plan(tree_again, again.initial)) == plan_lines(plan)

# %% [markdown]
# ## More tasks
#
# The same call on other fixtures: gripper (two rooms, a robot with two grippers), logistics
# (trucks and an airplane) and four blocks.

# %%
for problem in ("gripper-3", "logistics-1", "blocks-4"):
    name = problem.split("-")[0]
    other = load_pddl(FIXTURES / f"{name}-domain.pddl", FIXTURES / f"{problem}.pddl")
    grown = build_tree(other.domain, other.goal, mode="lazy", initial=other.initial, mutexes=True)
    steps = plan_lines(prescribed_plan(grown, other.initial))
    print(f"{problem}: {len(other.domain.tops)} ground TOPs, {grown.result.message}")
    print("   ", " ".join(steps))

# %%
gripper = load_pddl(FIXTURES / "gripper-domain.pddl", FIXTURES / "gripper-3.pddl")
gripper_tree = build_tree(
    gripper.domain, gripper.goal, mode="lazy", initial=gripper.initial, mutexes=True
)
Picture(gripper_tree, highlight=gripper_tree.active(gripper.initial).node, title="gripper-3")
