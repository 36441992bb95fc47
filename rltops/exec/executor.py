"""The Plan Executor and the TOP Executor of the paper's section 4, with concurrent learning.

Every primitive step the plan executor reads the high-level state and takes the
TR-tree's active node (the shallowest whose condition holds); the TOP executor
picks an ε-greedy action from that TOP's Q-module; the reinforcement schema of
each TOP being learnt turns the new state into +1 / −1 / 0.

Speed: the high-level state is a function of the low-level state index, so
everything the loop needs per state — goal truth, the active TOP, the eligible
TOPs, each TOP's reinforcement on arrival — is computed once, the first time a
state is seen, and kept in flat lists.  On a :class:`~rltops.envs.TabularEnv`
steps are lookups in its successor table; any other environment is stepped
through its own ``step``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any
from typing import Literal as TypingLiteral

import numpy as np

from rltops.envs import Env, TabularEnv
from rltops.errors import RltopsError, UsageError
from rltops.learning import (
    Learner,
    ModuleSignature,
    QLibrary,
    QModule,
    learner_class,
    make_learner,
    require_off_policy,
)
from rltops.learning.learners import ParamValue
from rltops.learning.policy import FrozenLearner, Policy, PolicyModule
from rltops.learning.schema import condition_holds, reinforcement
from rltops.model import Atom, Domain, Goal, Top
from rltops.planning import ActiveKind, Status, TRTree, build_tree

__all__ = [
    "DEFAULT_STEP_CAP",
    "ExecutorConfig",
    "GreedyPath",
    "PlanExecutor",
    "Reselect",
    "TrialRecord",
    "monolithic_top",
]

Reselect = TypingLiteral["every_step", "on_termination"]
DEFAULT_STEP_CAP = 20_000
"""Primitive steps after which a trial is cut off and reported as capped."""

_UNSEEN = -3
_GOAL = -1
_UNCOVERED = -2


@dataclass(frozen=True)
class ExecutorConfig:
    """How one run learns; the defaults are the paper's (C-Trace, β = 0.1, γ = 0.9, ε = 0.1)."""

    learner: str = "c-trace"
    beta: float = 0.1
    gamma: float = 0.9
    epsilon: float = 0.1
    learner_params: tuple[tuple[str, ParamValue], ...] = ()
    concurrent: bool = False
    monolithic: bool = False
    reselect: Reselect = "every_step"
    mode: TypingLiteral["lazy", "universal"] = "lazy"
    step_cap: int = DEFAULT_STEP_CAP

    def __post_init__(self) -> None:
        cls = learner_class(self.learner)
        if self.concurrent:
            require_off_policy(cls)
            if self.monolithic:
                raise UsageError(
                    "concurrent learning needs TOPs; a monolithic learner has one module"
                )
        if self.reselect not in ("every_step", "on_termination"):
            raise UsageError(
                f"unknown reselect {self.reselect!r} (choices: every_step, on_termination)"
            )
        if self.step_cap < 1:
            raise UsageError(f"step cap must be at least 1, not {self.step_cap}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise UsageError(f"epsilon must be in [0, 1], not {self.epsilon}")

    def learner_kwargs(self) -> dict[str, ParamValue]:
        return {"beta": self.beta, "gamma": self.gamma, **dict(self.learner_params)}


@dataclass(frozen=True)
class TrialRecord:
    """What one trial did: primitive steps, whether the cap cut it, TOPs run, reward events."""

    steps: int
    capped: bool
    tops_used: tuple[str, ...]
    successes: int
    failures: int


@dataclass(frozen=True)
class GreedyPath:
    """A greedy (ε = 0) execution from one state: the states visited and the TOP active at each."""

    states: tuple[int, ...]
    tops: tuple[str, ...]
    reached: bool

    @property
    def length(self) -> int:
        return len(self.states) - 1


def monolithic_top(goal: Goal) -> Top:
    """The pseudo-TOP the monolithic baseline learns: everywhere → the goal."""
    return Top(f"monolithic[{goal.name}]", "monolithic", (), (), goal.condition)


@dataclass
class _StateInfo:
    """Per-state tables, grown as states are first seen."""

    goal: list[bool] = field(default_factory=list)
    active: list[int] = field(default_factory=list)
    eligible: list[tuple[int, ...]] = field(default_factory=list)
    rewards: list[tuple[int, ...]] = field(default_factory=list)
    seen: list[bool] = field(default_factory=list)


class PlanExecutor:
    """Runs trials of one goal in one environment, learning the TOPs' Q-modules.

    ``library`` holds the Q-modules: modules of TOPs it already has are re-used
    (checked against this domain and environment), missing ones start at zero
    and are added, so after a run ``library`` is what to save.
    """

    def __init__(
        self,
        domain: Domain,
        goal: str | Goal,
        env: Env[Any],
        config: ExecutorConfig | None = None,
        *,
        library: QLibrary | None = None,
        rng: np.random.Generator | int | None = None,
        tree: TRTree | None = None,
    ) -> None:
        self.domain = domain
        self.goal = domain.goal(goal) if isinstance(goal, str) else goal
        self.env = env
        self.config = config or ExecutorConfig()
        self.library = library if library is not None else QLibrary()
        seq = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self._rng = seq
        self._goal_lits = self.goal.condition
        self._facts = domain.facts
        cfg = self.config
        if cfg.monolithic:
            self.tops: tuple[Top, ...] = (monolithic_top(self.goal),)
            self.tree: TRTree | None = None
        else:
            self.tops = domain.tops
            self.tree = tree if tree is not None else build_tree(domain, self.goal, mode=cfg.mode)
        self._top_index = {t.name: i for i, t in enumerate(self.tops)}
        # one generator per module, fixed by the TOP's position, drawn from the run's generator
        seeds = self._rng.integers(0, 2**63 - 1, size=len(self.tops) + 1, dtype=np.int64)
        self._module_seeds = [int(x) for x in seeds[:-1]]
        self._eval_rng = np.random.default_rng(int(seeds[-1]))  # greedy evaluation's ties
        self.modules: list[QModule | None] = [None] * len(self.tops)
        self.learners: list[Learner | None] = [None] * len(self.tops)
        self._greedy_modules: dict[int, QModule] = {}  # read by greedy evaluation of unrun TOPs
        self._tabular = isinstance(env, TabularEnv)
        n = env.n_states
        self._info = _StateInfo(
            goal=[False] * n,
            active=[_UNSEEN] * n,
            eligible=[()] * n,
            rewards=[()] * n,
            seen=[False] * n,
        )
        self._atoms: list[frozenset[Atom] | None] = [None] * n
        if cfg.concurrent:
            for k in range(len(self.tops)):
                self._learner(k)

    # -- modules ----------------------------------------------------------------------------

    def _learner(self, k: int) -> Learner:
        lr = self.learners[k]
        if lr is not None:
            return lr
        sig = ModuleSignature.for_top(self.tops[k], self.domain.environment, self.env)
        module = self.library.module_for(
            sig, epsilon=self.config.epsilon, rng=np.random.default_rng(self._module_seeds[k])
        )
        self.modules[k] = module
        lr = make_learner(self.config.learner, module, **self.config.learner_kwargs())
        self.learners[k] = lr
        return lr

    # -- per-state tables ---------------------------------------------------------------------

    def _see(self, s: int, atoms: frozenset[Atom]) -> None:
        info = self._info
        self._atoms[s] = atoms
        facts = self._facts
        info.goal[s] = condition_holds(self._goal_lits, atoms, facts)
        if self.config.monolithic:
            info.eligible[s] = (0,)
            info.rewards[s] = (1 if info.goal[s] else 0,)
        else:
            pre = [condition_holds(t.pre, atoms, facts) for t in self.tops]
            post = [condition_holds(t.post, atoms, facts) for t in self.tops]
            info.eligible[s] = tuple(k for k, p in enumerate(pre) if p)
            info.rewards[s] = tuple(reinforcement(p, q) for p, q in zip(pre, post, strict=True))
        info.seen[s] = True

    def _active(self, s: int) -> int:
        """The TOP index the tree prescribes in ``s`` (growing a lazy tree if needed)."""
        info = self._info
        k = info.active[s]
        if k != _UNSEEN:
            return k
        if self.config.monolithic:
            k = _GOAL if info.goal[s] else 0
            info.active[s] = k
            return k
        tree = self.tree
        assert tree is not None
        atoms = self._atoms[s]
        assert atoms is not None
        act = tree.active(atoms)
        if not act.covered:
            before = tree.stats().nodes
            result = tree.grow(atoms)
            if result.status not in (Status.SOLVED, Status.GOAL_ALREADY_TRUE):
                raise RltopsError(
                    f"the plan does not cover the state {sorted(map(str, atoms))} "
                    f"and the planner cannot extend it: {result.message}"
                )
            if tree.stats().nodes != before:
                # a grown tree may offer shallower nodes to states seen before
                info.active = [_UNSEEN] * len(info.active)
            act = tree.active(atoms)
        if act.kind is ActiveKind.GOAL_ACHIEVED:
            k = _GOAL
        elif act.top is None:
            k = _UNCOVERED
        else:
            k = self._top_index[act.top.name]
        info.active[s] = k
        return k

    def _observe_state(self, obs: Any) -> int:
        s = self.env.state_index(obs)
        if not self._info.seen[s]:
            self._see(s, self.env.atoms(obs))
        return s

    def _see_index(self, s: int) -> None:
        env = self.env
        assert isinstance(env, TabularEnv)
        self._see(s, env.state_atoms(s))

    # -- trials -----------------------------------------------------------------------------

    def trial(self, *, start: int | None = None) -> TrialRecord:
        """One trial from a random start outside the goal (or from ``start``) until the goal holds."""
        env = self.env
        if start is not None:
            if not self._tabular or not hasattr(env, "set_state"):
                raise UsageError("a fixed start state needs a tabular environment with set_state")
            obs = env.set_state(start)
        else:
            obs = env.reset(self._rng, avoid=self._goal_lits)
        s = self._observe_state(obs)
        return self._run(s, obs)

    def _run(self, s: int, obs: Any) -> TrialRecord:
        info = self._info
        goal, rewards, eligible, seen = info.goal, info.rewards, info.eligible, info.seen
        cfg = self.config
        cap = cfg.step_cap
        concurrent = cfg.concurrent
        keep_running = cfg.reselect == "on_termination"
        tabular = self._tabular
        env = self.env
        # an environment whose episodes end on their own (Gymnasium) says so in episode_over
        episodic = not tabular and hasattr(env, "episode_over")
        n_actions = len(env.actions)
        table: Sequence[int] = env.next_state if tabular else ()  # type: ignore[attr-defined]
        learners = self.learners
        modules = self.modules
        all_learners: list[Learner] = []
        if concurrent:
            all_learners = [lr for lr in learners if lr is not None]
        used: dict[str, None] = {}
        successes = failures = 0
        steps = 0
        cur = -1
        active = info.active
        while not goal[s]:
            if steps >= cap:
                break
            if keep_running and cur >= 0:
                k = cur
            else:
                k = active[s]
                if k < 0:
                    k = self._active(s)
                    active = info.active
                    if k == _GOAL:
                        break
                    if k == _UNCOVERED:
                        raise RltopsError(f"no TOP of the plan applies in low-level state {s}")
                if k != cur:
                    if cur >= 0 and not concurrent:
                        lr_prev = learners[cur]
                        assert lr_prev is not None
                        lr_prev.end_episode()
                    cur = k
                    name = self.tops[k].name
                    if name not in used:
                        used[name] = None
            lr = learners[k]
            if lr is None:
                lr = self._learner(k)
            module = modules[k]
            assert module is not None
            a = module.act(s)
            if tabular:
                s2 = table[s * n_actions + a]
                if not seen[s2]:
                    self._see_index(s2)
            else:
                obs = env.step(a)
                s2 = self._observe_state(obs)
                if episodic and getattr(env, "episode_over", False):
                    cap = steps + 1  # the episode ended here: learn this step, then stop (capped)
            steps += 1
            r = rewards[s2][k]
            if concurrent:
                for j in eligible[s]:
                    rj = rewards[s2][j]
                    if j == k:
                        continue
                    lrj = learners[j]
                    assert lrj is not None
                    lrj.observe(s, a, rj, s2, rj != 0)
            lr.observe(s, a, r, s2, r != 0)
            if r:
                if r > 0:
                    successes += 1
                else:
                    failures += 1
                cur = -1
            s = s2
        if concurrent:
            for lr in all_learners:
                lr.end_episode()
        elif cur >= 0:
            lr_last = learners[cur]
            assert lr_last is not None
            lr_last.end_episode()
        return TrialRecord(steps, steps >= cap and not goal[s], tuple(used), successes, failures)

    # -- external policies ------------------------------------------------------------------

    def use_policy(self, top: str | Top, policy: Policy) -> PolicyModule:
        """Drive ``top`` by ``policy`` (state index → action) instead of its Q-module.

        The TOP then acts as the policy says (no exploration) and learns nothing;
        the other TOPs are unaffected.  The library is left alone: the policy's
        module is not saved with it.
        """
        name = top if isinstance(top, str) else top.name
        k = self._top_index.get(name)
        if k is None:
            known = ", ".join(t.name for t in self.tops)
            raise UsageError(f"no TOP {name!r} in this plan (TOPs: {known})")
        module = PolicyModule(policy, self.env.n_states, len(self.env.actions), name=name)
        self.modules[k] = module
        self.learners[k] = FrozenLearner(module)
        return module

    # -- greedy evaluation ------------------------------------------------------------------

    def goal_holds(self, s: int) -> bool:
        """Whether the goal holds in low-level state ``s`` of a tabular environment."""
        if not self._info.seen[s]:
            self._see_index(s)
        return self._info.goal[s]

    def active_top(self, s: int) -> Top | None:
        """The TOP the plan executes in state ``s`` of a tabular environment (None at the goal)."""
        if not self._info.seen[s]:
            self._see_index(s)
        k = self._active(s)
        return self.tops[k] if k >= 0 else None

    def greedy_path(
        self,
        start: int,
        *,
        max_steps: int | None = None,
        ties: TypingLiteral["random", "first"] = "random",
    ) -> GreedyPath:
        """Follow the tree and each module's greedy action (ε = 0) from state ``start``.

        Needs a tabular environment (steps are lookups, nothing is stepped).
        ``ties="random"`` (default) breaks ties among greedy actions with the
        executor's own evaluation generator (not the modules' exploration
        streams, so evaluating never changes later learning) and stops at the
        goal or after ``max_steps`` (default: the number of states);
        ``ties="first"`` takes the first argmax, which is deterministic, and also
        stops as soon as a state repeats.
        """
        env = self.env
        if not isinstance(env, TabularEnv):
            raise UsageError("greedy evaluation from a given state needs a tabular environment")
        table = env.next_state
        n_actions = len(env.actions)
        info = self._info

        def step(s: int, a: int) -> int:
            s2 = table[s * n_actions + a]
            if not info.seen[s2]:
                self._see_index(s2)
            return s2

        if not info.seen[start]:
            self._see_index(start)
        limit = env.n_states if max_steps is None else max_steps
        return self._greedy(start, step, limit, ties, stop_on_repeat=ties == "first")

    def greedy_episode(
        self,
        observation: Any,
        *,
        max_steps: int = 500,
        ties: TypingLiteral["random", "first"] = "first",
        on_step: Callable[[int, str, Any], None] | None = None,
    ) -> GreedyPath:
        """Greedy (ε = 0) execution on any environment from ``observation`` (just reset).

        The environment is stepped; no module learns or is added to the
        library.  ``on_step(step, top, observation)`` is called before each action.
        """
        env = self.env
        current = [observation]

        def step(s: int, a: int) -> int:
            obs = env.step(a)
            current[0] = obs
            return self._observe_state(obs)

        def before(i: int, top: str) -> None:
            if on_step is not None:
                on_step(i, top, current[0])

        s = self._observe_state(observation)
        return self._greedy(s, step, max_steps, ties, stop_on_repeat=False, before=before)

    def greedy_lengths(self, starts: Sequence[int]) -> list[int]:
        """The greedy path length from each start (−1 where it does not reach the goal)."""
        out = []
        for s in starts:
            path = self.greedy_path(s)
            out.append(path.length if path.reached else -1)
        return out

    def goal_distances(self) -> list[int] | None:
        """Every state's shortest distance to the goal (−1: unreachable), when the environment
        can tell (a tabular one with ``distances_to``); else None."""
        env = self.env
        distances_to = getattr(env, "distances_to", None)
        if not isinstance(env, TabularEnv) or not callable(distances_to):
            return None
        return list(distances_to([s for s in range(env.n_states) if self.goal_holds(s)]))

    def greedy_choice(
        self, observation: Any, *, ties: TypingLiteral["random", "first"] = "first"
    ) -> tuple[str, int] | None:
        """The active TOP's name and its greedy action for ``observation``; None at the goal."""
        s = self._observe_state(observation)
        if self._info.goal[s]:
            return None
        k = self._active(s)
        if k < 0:
            return None
        return self.tops[k].name, self._greedy_action(k, s, ties)

    def _greedy_action(self, k: int, s: int, ties: str) -> int:
        row = self.greedy_module(k).q[s]
        m = max(row)
        if ties == "first" or row.count(m) == 1:
            return row.index(m)
        best = [j for j, v in enumerate(row) if v == m]
        return best[int(self._eval_rng.integers(len(best)))]

    def greedy_module(self, k: int) -> QModule:
        """The module greedy evaluation reads for TOP ``k``: the learnt one, else a zero one.

        A zero module made here is not added to the library.
        """
        module = self.modules[k]
        if module is not None:
            return module
        module = self._greedy_modules.get(k)
        if module is None:  # looked up (or made) once, not at every greedy step
            sig = ModuleSignature.for_top(self.tops[k], self.domain.environment, self.env)
            self.library.check(sig)
            found = self.library.get(sig.top)
            module = found if found is not None else QModule.for_signature(sig, epsilon=0.0)
            self._greedy_modules[k] = module
        return module

    def _greedy(
        self,
        s: int,
        step: Callable[[int, int], int],
        limit: int,
        ties: str,
        *,
        stop_on_repeat: bool,
        before: Callable[[int, str], None] | None = None,
    ) -> GreedyPath:
        if ties not in ("random", "first"):
            raise UsageError(f"unknown tie rule {ties!r} (choices: random, first)")
        info = self._info
        states = [s]
        tops: list[str] = []
        visited = {s}
        for i in range(limit):
            if info.goal[s]:
                break
            k = self._active(s)
            if k < 0:
                break
            a = self._greedy_action(k, s, ties)
            name = self.tops[k].name
            if before is not None:
                before(i, name)
            tops.append(name)
            s = step(s, a)
            states.append(s)
            if stop_on_repeat:
                if s in visited:
                    break
                visited.add(s)
        return GreedyPath(tuple(states), tuple(tops), bool(info.goal[s]))
