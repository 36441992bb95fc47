"""Learning from each episode's own mission: one set of neural modules, a TR-tree per goal.

:class:`MissionExecutor` is the neural executor (:class:`~rltops.exec.neural.executor.NeuralExecutor`)
for worlds whose goal changes from episode to episode, as MiniGrid's and BabyAI's missions
do.  Its world gives, after each reset, the goals of the episode's mission in order
(``env.mission_goals()``: one goal per stage, "open the door, then get to the goal"); the
executor follows stage 1's TR-tree until its goal holds, then stage 2's, and so on, and the
trial succeeds when the last stage's goal holds.

* **Modules are shared** across missions (and, saved and loaded, across environments): one per
  ground TOP, as for a fixed goal; a goal only chooses which of them act.
* **Only the trees' TOPs have modules**: a domain such as ``domains/minigrid.tops`` grounds to
  hundreds of TOPs, of which a mission's tree names a handful, so a TOP gets its module (its
  head, on a shared torso) when a tree built or grown so far first names it; its initial
  weights come from the run's seed and the TOP alone (``default_rng([seed, i])``, ``i`` its
  index in the domain), whatever the order TOPs join in.  Until then it is neither stacked,
  relabelled nor learnt; once it joins, with ``concurrent``, it learns from every stored
  transition where its pre-image held.
* **Trees are cached per goal**: built lazily (grown where a state met is not covered) the first
  time a goal is met, with the schema's tables and the tree's choices, and kept for every later
  episode with that goal.

Nothing here knows MiniGrid: any world with ``mission_goals()`` runs (``rltops.gym.minigrid``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from rltops.errors import RltopsError, UsageError
from rltops.exec.contract import ExecutorConfig, GreedySuccess
from rltops.exec.core import TrialRecord, TRPolicy
from rltops.exec.lifting import group_key
from rltops.exec.neural.executor import NeuralExecutor, lifted_network
from rltops.exec.neural.replay import Conditions
from rltops.exec.settings import TreeMode
from rltops.learning import ModuleSignature, QLibrary
from rltops.learning.exploration import XS_SIZE
from rltops.learning.schema import StateTables
from rltops.model import Atom, Domain, Goal, Top
from rltops.planning import TRTree, build_tree

__all__ = ["MissionExecutor", "has_missions", "tree_tops"]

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


def tree_tops(tree: TRTree) -> tuple[Top, ...]:
    """The TOPs a tree's nodes name, in node order, each once: the modules it needs."""
    found: dict[str, Top] = {}
    for node in tree.nodes():
        top = tree.top(node)
        if top is not None:
            found.setdefault(top.name, top)
    return tuple(found.values())


@dataclasses.dataclass(frozen=True)
class _Where:
    """The world as a module's signature records it."""

    state_space_id: str
    actions: tuple[str, ...]
    n_states: int = 1


class _Policy(TRPolicy):
    """The tree's choices over a set of TOPs that grows: a TOP the tree names that has no
    module yet is given one (``admit``) before its code is read."""

    def __init__(
        self,
        tree: TRTree,
        tops: Sequence[Top],
        tables: StateTables,
        admit: Callable[[TRTree], None],
    ) -> None:
        super().__init__(tree, tops, tables, 1)
        self._admit = admit

    def code(self, atoms: frozenset[Atom]) -> int:
        """The active code, the active TOP admitted first if it has no module yet."""
        tree = self.tree
        if tree is not None and atoms not in self._codes:
            top = tree.active(atoms).top
            if top is not None and top.name not in self._index:
                self._admit(tree)
        return super().code(atoms)

    def cover(self, atoms: frozenset[Atom]) -> None:
        """Grow the tree to cover ``atoms``; every TOP it names now gets a module."""
        super().cover(atoms)
        assert self.tree is not None
        self._admit(self.tree)


@dataclasses.dataclass
class _PerGoal:
    """What a goal needs, kept once built: its tree, the schema's tables, the tree's choices,
    the high-level states met under it."""

    goal: Goal
    tree: TRTree
    tables: StateTables
    policy: _Policy
    high: dict[frozenset[Atom], Any]
    """The executor's own high-level states (its ``_state`` rows)."""


class MissionExecutor(NeuralExecutor):
    """The neural executor with a goal per episode from the world's mission (module docstring).

    ``config`` must choose the neural engine (``learner = "dqn"``); its trees are lazy whatever
    ``mode`` says (a universal tree over a whole domain's ground TOPs is not what a mission
    needs), and the monolithic baseline is refused (its one module's goal would change under it).
    :attr:`tops` are the TOPs the trees built so far name, in the order they joined.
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
        if not stages:
            raise UsageError("the world's mission gave no goal")
        tree = _lazy_tree(domain, stages[0], env.atoms(probe))
        self._full = domain
        """The whole domain: what the trees are planned over."""
        self._order = {t.name: i for i, t in enumerate(domain.tops)}
        self._goals: dict[tuple[Any, ...], _PerGoal] = {}
        self._stages: tuple[Goal, ...] = stages
        self._stage = 0
        self.missions_seen: dict[str, int] = {}
        """Episodes run per mission text."""
        self.replans = 0
        """How often a goal's tree was planned afresh from a state it could not be grown to."""
        first = tree_tops(tree) or domain.tops[:1]  # a goal true at once still needs a module
        super().__init__(
            dataclasses.replace(domain, tops=first), stages[0], env, config,
            library=library, rng=rng, tree=tree,
        )  # fmt: skip
        assert self.tree is not None  # not monolithic: a tree
        assert isinstance(self._policy, _Policy)
        self._goals[stages[0].condition] = _PerGoal(
            self.goal, self.tree, self._tables, self._policy, self._high
        )

    # -- the set-up, restricted to the trees' TOPs --------------------------------------------

    def _set_up_high_level(self) -> None:
        """The neural executor's, with conditions whose atom bits cover every TOP of the
        domain (stored transitions stay readable as TOPs join) and a growing tree policy."""
        super()._set_up_high_level()
        self._head_seed = int(self._init_rng.integers(0, 2**63 - 1))
        """The seed of every TOP's initial weights (with the TOP's index in the domain)."""
        self.conditions = self._conditions(self.tops)
        assert self.tree is not None
        self._policy = _Policy(self.tree, self.tops, self._tables, self._admit)

    def _conditions(self, tops: Sequence[Top]) -> Conditions:
        """The replay's conditions of ``tops`` over the bits of every TOP's atoms."""
        full, goal = self._full, self.goal.condition
        return Conditions(tops, goal, full.facts, full.static_predicates, layout=full.tops)

    def _set_up_networks(self) -> None:
        """The neural executor's networks, each TOP's own weights (its head, or its whole
        network without a shared torso) drawn from the run's seed and the TOP alone."""
        super()._set_up_networks()
        for k, top in enumerate(self.tops):
            self._load_own(k, self._fresh(top))
        self.learner.target.copy_from(self.net)
        self._tie()
        self._initial = [self.net.module_arrays(k) for k in range(self.n_modules)]

    def _seed_index(self, top: Top) -> int:
        """What ``top``'s initial weights are drawn from with the run's seed: its index in the
        domain, or, lifted, its group's first TOP's (so a group's members start equal)."""
        if not self.config.dqn_lifted:
            return self._order[top.name]
        firsts: dict[str, int] = self.__dict__.setdefault("_group_firsts", {})
        if not firsts:
            for i, t in enumerate(self._full.tops):
                firsts.setdefault(group_key(self._lift(t), t.name), i)
        return firsts[group_key(self._lift(top), top.name)]

    def _fresh(self, top: Top) -> dict[str, np.ndarray]:
        """A TOP's initial weights of its own (the stacked parameters), as torch would draw
        them (uniform in ±1/√fan-in), from ``default_rng([seed, index of the TOP])``."""
        rng = np.random.default_rng([self._head_seed, self._seed_index(top)])
        out = {}
        for name, size, fan_in in self.shape.layout():
            if self.net.stacked(name):
                bound = 1.0 / np.sqrt(fan_in)
                out[name] = rng.uniform(-bound, bound, size=size).astype(np.float32)
        return out

    def _load_own(self, k: int, arrays: dict[str, np.ndarray], *, target: bool = False) -> None:
        """Put module ``k``'s own parameters (not a shared torso) into the online network
        (and the target's)."""
        holders = [self.net, self.learner.target] if target else [self.net]
        with torch.no_grad():
            for holder in holders:
                for name, values in arrays.items():
                    if holder.stacked(name):
                        holder.flat[name][k].copy_(torch.as_tensor(values, device=self.device))

    def _signature(self, top: Top) -> ModuleSignature:
        """The signature of ``top``'s module in this world (as the neural executor makes it)."""
        where = _Where(str(self.env.state_space_id), tuple(self.env.actions))
        network = lifted_network(self.shape.describe(self.encoder.describe()), self._lift(top))
        sig = ModuleSignature.for_top(top, self._full.environment, where)
        return dataclasses.replace(sig, network=network)

    def _library_problem(self, library: QLibrary) -> str | None:
        """The neural executor's check over every TOP of the domain (a module joins later)."""
        mine = self._signatures
        self._signatures = [self._signature(t) for t in self._full.tops]
        try:
            return super()._library_problem(library)
        finally:
            self._signatures = mine

    # -- growing the set of TOPs ---------------------------------------------------------------

    def _admit(self, tree: TRTree) -> None:
        """Give every TOP ``tree`` names a module, if it has none yet."""
        have = {t.name for t in self.tops}
        new = [t for t in tree_tops(tree) if t.name not in have]
        if new:
            self._grow(new)

    def _grow(self, new: Sequence[Top]) -> None:
        """Add modules for ``new`` TOPs: their own weights, their columns of the replay, their
        exploration schedules; the goals' tables and tree policies over the longer list."""
        old = self.n_modules
        self.tops = (*self.tops, *new)
        k_all = self.n_modules = len(self.tops)
        self.domain = dataclasses.replace(self._full, tops=self.tops)
        self.executions.add_tops(new)
        self._signatures = [*self._signatures, *(self._signature(t) for t in new)]
        self.modules = [*self.modules, *([None] * len(new))]
        self._widen_networks([self._fresh(t) for t in new])
        self.lifted.extend([self._lift(t) for t in new], [t.name for t in new])
        self._initial += [self.net.module_arrays(k) for k in range(old, k_all)]
        xs = self.exploration.state(k_all, self.n_actions)
        xs[: old * XS_SIZE] = self._xs[: old * XS_SIZE]
        self._xs = xs
        self._widen_replay(old)
        facts = self._full.facts
        current = self._goals.get(self.goal.condition)
        for per in self._goals.values():
            per.tables = StateTables(self.tops, per.goal.condition, facts, 1, monolithic=False)
            per.policy.extend(self.tops, per.tables)
            per.high.clear()  # their rows are made again when met
        if current is not None:
            self._tables, self._policy, self._high = current.tables, current.policy, current.high
        else:
            self._tables = StateTables(self.tops, self.goal.condition, facts, 1, monolithic=False)
            assert isinstance(self._policy, _Policy)
            self._policy.extend(self.tops, self._tables)
            self._high.clear()
        for k in range(old, k_all):
            self._take_one(k)
        for k in range(old, k_all):  # a lifted group's new member: a copy of the group
            first = self.lifted.first_member(k)
            if first != k:
                self.learner.copy_module(first, k)
                self._xs[k * XS_SIZE : (k + 1) * XS_SIZE] = self._xs[
                    first * XS_SIZE : (first + 1) * XS_SIZE
                ]  # and of its exploration schedule
        self.learner.tie_modules(self.lifted.groups if self.config.dqn_lifted else None)

    def _widen_networks(self, fresh: Sequence[dict[str, np.ndarray]]) -> None:
        """Online and target networks, and Adam's moments and steps, grown by the new
        modules' own parameters (a shared torso stays as it is)."""
        stacked = [name for name in self.net.flat if self.net.stacked(name)]
        rows = {
            n: torch.as_tensor(np.stack([f[n] for f in fresh]), device=self.device) for n in stacked
        }
        self.learner.add_modules(rows)

    def _widen_replay(self, old: int) -> None:
        """The replay over the new conditions, a column per new module: with ``concurrent``,
        true where its pre-image held before the stored step."""
        rp = self.replay
        self.conditions = self._conditions(self.tops)
        cols = np.zeros((rp.capacity, self.n_modules - old), dtype=bool)
        if self.config.concurrent and rp.size:
            patterns, which = np.unique(rp.before[: rp.size], axis=0, return_inverse=True)
            held = self.conditions.pre.holds(self.conditions.unpack(patterns))[:, old:]
            cols[: rp.size] = held[which.reshape(-1)]
        rp.widen(self.conditions, cols)

    def _take_one(self, k: int) -> None:
        """A joining module from the library if it has one (its own parameters: a shared torso
        is the one learning), else, with ``concurrent``, a new module now.  A lifted group's
        later member keeps the group's network (its library module, if any, takes it); its
        first takes the library's network for another member if it has none of its own."""
        sig = self._signatures[k]
        found = self.library.network(sig.top)
        first = self.lifted.first_member(k) == k
        if found is None and first and self.lifted.lifts[k] is not None:
            kin = self.kin(self.library, sig)
            if kin is not None:
                self._load_own(k, dict(kin.params), target=True)
        if found is not None:
            if first:
                self._load_own(k, dict(found.params), target=True)
            found.epsilon = self.config.epsilon
            self.modules[k] = found
        elif self.config.concurrent:
            self._make(k)

    # -- goals ------------------------------------------------------------------------------

    @property
    def trees(self) -> dict[Goal, TRTree]:
        """The TR-tree of every goal met so far (built lazily, cached)."""
        return {p.goal: p.tree for p in self._goals.values()}

    def tree_for(self, goal: Goal, atoms: frozenset[Atom] | None = None) -> TRTree:
        """The TR-tree of ``goal``, built (and cached) if it was not yet (its search started
        from the state ``atoms``, if given); the TOPs it names get their modules."""
        return self._per_goal(goal, atoms).tree

    def _per_goal(self, goal: Goal, atoms: frozenset[Atom] | None = None) -> _PerGoal:
        found = self._goals.get(goal.condition)
        if found is None:
            tree = _lazy_tree(self._full, goal, atoms)
            facts = self._full.facts
            tables = StateTables(self.tops, goal.condition, facts, 1, monolithic=False)
            found = _PerGoal(goal, tree, tables, _Policy(tree, self.tops, tables, self._admit), {})
            self._goals[goal.condition] = found
            self._admit(tree)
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
        way to the next (the last one's goal is the trial's); a row made while TOPs joined
        is made again over the longer list."""
        high = super()._state(observation)
        while True:
            if len(high.rew) != self.n_modules:
                high = super()._state(observation)
            elif high.goal and self._stage + 1 < len(self._stages):
                self._stage += 1
                self._use(self._stages[self._stage], self.env.atoms(observation))
                high = super()._state(observation)
            else:
                return high

    def _active(self, atoms: frozenset[Atom]) -> int:
        """The active TOP's code; where the goal's tree cannot be grown to cover ``atoms`` (its
        search's heuristic was computed from another state), the tree is planned afresh from
        ``atoms`` (the states met under it re-read), and only then is a failure an error."""
        try:
            return super()._active(atoms)
        except RltopsError:
            per = self._goals[self.goal.condition]
            per.tree = _lazy_tree(self._full, per.goal, atoms)
            growths = per.policy.growths
            per.policy = _Policy(per.tree, self.tops, per.tables, self._admit)
            per.policy.growths = growths
            self.tree, self._policy = per.tree, per.policy
            self._high.clear()  # their choices came from the old tree: made again when met
            self.replans += 1
            self._admit(per.tree)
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
