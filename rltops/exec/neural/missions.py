"""Learning from each episode's own mission: one set of neural modules, a TR-tree per goal.

:class:`MissionExecutor` is the neural executor (:class:`~rltops.exec.neural.executor.NeuralExecutor`)
for worlds whose goal changes from episode to episode, as MiniGrid's and BabyAI's missions
do.  Its world gives, after each reset, the goals of the episode's mission in order
(``env.mission_goals()``: one goal per stage, "open the door, then get to the goal"); the
executor follows stage 1's TR-tree until its goal holds, then stage 2's, and so on, and the
trial succeeds when the last stage's goal holds.

* **Modules are shared** across missions (and, saved and loaded, across environments): one per
  ground TOP of the domain, as for a fixed goal; a goal only chooses which of them act.
* **Trees are cached per goal**: built lazily (grown where a state met is not covered) the first
  time a goal is met, with the schema's tables and the tree's choices, and kept for every later
  episode with that goal.

Nothing here knows MiniGrid: any world with ``mission_goals()`` runs (``rltops.gym.minigrid``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from rltops.errors import RltopsError, UsageError
from rltops.exec.contract import ExecutorConfig, GreedySuccess
from rltops.exec.core import TrialRecord, TRPolicy
from rltops.exec.neural.executor import NeuralExecutor
from rltops.exec.settings import TreeMode
from rltops.learning import QLibrary
from rltops.learning.schema import StateTables
from rltops.model import Atom, Domain, Goal
from rltops.planning import TRTree, build_tree

__all__ = ["MissionExecutor", "has_missions"]

_PROBE_SEED = 0
"""The reset that finds a first mission to set the executor up with (episodes draw their
own starts from the run's generator)."""


def _lazy_tree(domain: Domain, goal: Goal, atoms: frozenset[Atom] | None) -> TRTree:
    """A lazy TR-tree for ``goal``, its search (A*, the landmark heuristic) started from the
    state ``atoms``: over a whole domain's ground TOPs a breadth-first search is too wide."""
    return build_tree(domain, goal, mode="lazy", initial=atoms, search="astar" if atoms else None)


def has_missions(env: Any) -> bool:
    """Whether a world gives a goal per episode (``mission_goals``)."""
    return callable(getattr(env, "mission_goals", None))


@dataclasses.dataclass
class _PerGoal:
    """What a goal needs, kept once built: its tree, the schema's tables, the tree's choices,
    the high-level states met under it."""

    goal: Goal
    tree: TRTree
    tables: StateTables
    policy: TRPolicy
    high: dict[frozenset[Atom], Any]
    """The executor's own high-level states (its ``_state`` rows)."""


class MissionExecutor(NeuralExecutor):
    """The neural executor with a goal per episode from the world's mission (module docstring).

    ``config`` must choose the neural engine (``learner = "dqn"``); its trees are lazy whatever
    ``mode`` says (a universal tree over a whole domain's ground TOPs is not what a mission
    needs), and the monolithic baseline is refused (its one module's goal would change under it).
    """

    def __init__(
        self,
        domain: Domain,
        env: Any,
        config: ExecutorConfig,
        *,
        library: QLibrary | None = None,
        rng: np.random.Generator | int | None = None,
    ) -> None:
        if not has_missions(env):
            raise UsageError(
                f"{env!r} gives no mission per episode (mission_goals): --goal mission needs a "
                "world such as environment minigrid(…)"
            )
        if config.monolithic:
            raise UsageError(
                "--goal mission learns TOPs per mission; the monolithic baseline has one module "
                "for one goal"
            )
        config = dataclasses.replace(config, mode=TreeMode.LAZY)
        probe = env.reset(np.random.default_rng(_PROBE_SEED))
        stages = tuple(env.mission_goals())
        tree = _lazy_tree(domain, stages[0], env.atoms(probe))
        self._goals: dict[tuple[Any, ...], _PerGoal] = {}
        self._stages: tuple[Goal, ...] = stages
        self._stage = 0
        self.missions_seen: dict[str, int] = {}
        """Episodes run per mission text."""
        self.replans = 0
        """How often a goal's tree was planned afresh from a state it could not be grown to."""
        super().__init__(domain, stages[0], env, config, library=library, rng=rng, tree=tree)
        assert self.tree is not None  # not monolithic: a tree
        self._goals[stages[0].condition] = _PerGoal(
            self.goal, self.tree, self._tables, self._policy, self._high
        )

    # -- goals ------------------------------------------------------------------------------

    @property
    def trees(self) -> dict[Goal, TRTree]:
        """The TR-tree of every goal met so far (built lazily, cached)."""
        return {p.goal: p.tree for p in self._goals.values()}

    def tree_for(self, goal: Goal) -> TRTree:
        """The TR-tree of ``goal``, built (and cached) if it was not yet."""
        return self._per_goal(goal).tree

    def _per_goal(self, goal: Goal, atoms: frozenset[Atom] | None = None) -> _PerGoal:
        found = self._goals.get(goal.condition)
        if found is None:
            domain = self.domain
            tree = _lazy_tree(domain, goal, atoms)
            tables = StateTables(self.tops, goal.condition, domain.facts, 1, monolithic=False)
            found = _PerGoal(goal, tree, tables, TRPolicy(tree, self.tops, tables, 1), {})
            self._goals[goal.condition] = found
        return found

    def _use(self, goal: Goal, atoms: frozenset[Atom] | None = None) -> None:
        """Make ``goal`` the one the tree follows now (``atoms``: the state it starts from,
        where a new tree's search starts)."""
        per = self._per_goal(goal, atoms)
        self.goal, self.tree = per.goal, per.tree
        self._tables, self._policy, self._high = per.tables, per.policy, per.high

    def _begin(self, stages: Sequence[Goal], atoms: frozenset[Atom]) -> None:
        """A new episode's stages, the first one followed."""
        if not stages:
            raise UsageError("the world's mission gave no goal")
        self._stages = tuple(stages)
        self._stage = 0
        self._use(self._stages[0], atoms)

    @property
    def stages(self) -> tuple[Goal, ...]:
        """The goals of the current episode's mission, in order."""
        return self._stages

    @property
    def stage(self) -> int:
        """Which of :attr:`stages` is followed now."""
        return self._stage

    def _state(self, observation: Any) -> Any:
        """The high-level state under the current stage's goal; a stage whose goal holds gives
        way to the next (the last one's goal is the trial's)."""
        high = super()._state(observation)
        while high.goal and self._stage + 1 < len(self._stages):
            self._stage += 1
            self._use(self._stages[self._stage], self.env.atoms(observation))
            high = super()._state(observation)
        return high

    def _active(self, atoms: frozenset[Atom]) -> int:
        """The active TOP's code; where the goal's tree cannot be grown to cover ``atoms`` (its
        search's heuristic was computed from another state), the tree is planned afresh from
        ``atoms`` (the states met under it re-read), and only then is a failure an error."""
        try:
            return super()._active(atoms)
        except RltopsError:
            per = self._goals[self.goal.condition]
            per.tree = _lazy_tree(self.domain, per.goal, atoms)
            per.policy = TRPolicy(per.tree, self.tops, per.tables, 1)
            self.tree, self._policy = per.tree, per.policy
            self._high.clear()  # their choices came from the old tree: made again when met
            self.replans += 1
            return super()._active(atoms)

    # -- episodes ---------------------------------------------------------------------------

    def start_mission(self, rng: np.random.Generator | None = None) -> Any:
        """Reset the world (from ``rng``, else the run's reset stream) and take its mission."""
        observation = self.env.reset(self._reset_rng if rng is None else rng)
        mission = str(getattr(self.env, "mission", ""))
        self.missions_seen[mission] = self.missions_seen.get(mission, 0) + 1
        self._begin(self.env.mission_goals(), self.env.atoms(observation))
        return observation

    def _start(self) -> Any:
        return self.start_mission()

    def greedy_mission(self, rng: np.random.Generator, *, cap: int | None = None) -> TrialRecord:
        """One greedy episode (nothing stored or learnt) from a reset drawn by ``rng``."""
        first = self.start_mission(rng)
        record, _states, _end = self._run_trial(
            first, learn=False, cap=cap if cap is not None else self.config.step_cap
        )
        return record

    def greedy_success(
        self, episodes: int, *, cap: int | None = None, seed: int | None = None
    ) -> GreedySuccess:
        """Greedy episodes from ``episodes`` held-out resets (reset ``i`` drawn by
        ``default_rng([seed, i])``), each with its own mission."""
        base = self._eval_seed if seed is None else seed
        lengths = []
        for i in range(episodes):
            record = self.greedy_mission(np.random.default_rng([base, i]), cap=cap)
            if not record.capped:
                lengths.append(record.steps)
        mean = float(np.mean(lengths)) if lengths else float("nan")
        return GreedySuccess(episodes, len(lengths), mean)
