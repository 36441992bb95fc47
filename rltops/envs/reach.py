"""Greedy reach from every start: the measure of a learner on a world observed as arrays.

:func:`greedy_reach_fraction` runs an episode from each start cell of a
:class:`~rltops.envs.gridworld.LocalView` and counts those that reach the goal;
:func:`policy_episode` makes such an episode from a per-step policy (a flat agent's
greedy choice).  ``benchmarks/deep.py`` calls a learner trained once its greedy policy
reaches the goal from 90 % of the starts.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from rltops.envs.base import condition_holds
from rltops.envs.gridworld import LocalView, Observation
from rltops.errors import UsageError
from rltops.model import Literal

__all__ = ["greedy_reach_fraction", "policy_episode", "reach_fraction_of_actions"]


def policy_episode(
    world: LocalView, act: Callable[[Observation], int], goal: Sequence[Literal], cap: int
) -> Callable[[Observation], bool]:
    """An episode runner for :func:`greedy_reach_fraction` from a per-step policy ``act``
    (observation → action, e.g. a flat agent's greedy choice): whether ``goal`` holds
    within ``cap`` steps."""

    def run(observation: Observation) -> bool:
        obs = observation
        for _ in range(cap):
            if world.holds(goal):
                return True
            obs = world.step(int(act(obs)))
        return world.holds(goal)

    return run


def greedy_reach_fraction(
    world: LocalView,
    episode: Callable[[Observation], bool],
    goal: Sequence[Literal],
    starts: Sequence[int] | None = None,
) -> float:
    """The fraction of start cells (default: every cell outside ``goal``) from which
    ``episode`` (run from the view there, stepping ``world``) reaches the goal.

    The measure of benchmarks/deep.py: a learner has learnt the task once its greedy
    policy reaches the goal from 90 % of the starts.
    """
    cells = world.start_cells(goal) if starts is None else starts
    if not cells:
        raise UsageError("no start cell to evaluate from")
    reached = sum(bool(episode(world.set_state(s))) for s in cells)
    return reached / len(cells)


def reach_fraction_of_actions(
    world: LocalView,
    actions: Sequence[int],
    goal: Sequence[Literal],
    cap: int,
    starts: Sequence[int] | None = None,
) -> float:
    """:func:`greedy_reach_fraction` of a greedy policy given as one action per cell
    (``actions[cell]``): exact for any policy that is a function of the cell's view and
    atoms (a flat agent's, or a TR-tree over networks), since the world is deterministic;
    one batch of views gives every cell's action, and no episode is stepped."""
    grid = world.grid
    if len(actions) != grid.n_states:
        raise UsageError(f"{len(actions)} actions for the {grid.n_states} cells of the world")
    table, facts = grid.next_state, world.facts
    cells = world.start_cells(goal) if starts is None else starts
    if not cells:
        raise UsageError("no start cell to evaluate from")
    # the cells from which the policy reaches the goal within `cap`: fewest steps per cell
    steps_to_goal = [-1] * grid.n_states
    reached = 0
    for start in cells:
        cell = start
        path: list[int] = []
        while len(path) <= cap and steps_to_goal[cell] < 0:
            if condition_holds(goal, grid.state_atoms(cell), facts):
                steps_to_goal[cell] = 0
                break
            path.append(cell)
            cell = table[cell * 4 + int(actions[cell])]
        known = steps_to_goal[cell]
        if known >= 0:
            for back, visited in enumerate(reversed(path), start=1):
                steps_to_goal[visited] = known + back
        reached += 0 <= steps_to_goal[start] <= cap
    return reached / len(cells)
