"""The Plan Executor and the TOP Executor of the paper's section 4, with concurrent learning.

Every primitive step the plan executor reads the high-level state and takes the
TR-tree's active node (the shallowest whose condition holds); the TOP executor
picks an ε-greedy action from that TOP's Q-module; the reinforcement schema of
each TOP being learnt turns the new state into +1 / −1 / 0.

:class:`PlanExecutor` is the facade: it plans, keeps the Q-modules and the
library, and runs trials, greedy paths and greedy episodes through the one
trial loop of :mod:`rltops.exec.kernel` on the engine its configuration names
(:mod:`rltops.exec.core` has the arrays and the parts that fill them).
"""

from __future__ import annotations

import warnings
from collections.abc import Hashable, Sequence
from dataclasses import replace
from functools import partial
from typing import Any

import numpy as np

from rltops.envs import (
    Env,
    TabularEnv,
    is_continuous,
    is_tabular,
    knows_distances,
    samples_starts,
    settable,
)
from rltops.envs.arrays import is_array_env
from rltops.envs.base import describes_features
from rltops.envs.features import Feature, projection
from rltops.errors import AbstractionWarning, UsageError, error_at
from rltops.exec import kernel as K
from rltops.exec.contract import (
    Capabilities,
    Executor,
    ExecutorConfig,
    GreedyPath,
    StepHook,
    TrialBatch,
    check_ties,
    library_mismatch,
    monolithic_top,
    plan_modules,
)
from rltops.exec.core import (
    Engine,
    Loop,
    LoopOptions,
    TrialRecord,
    TRPolicy,
    TRQArrays,
    UniformStream,
)
from rltops.exec.settings import (
    DEFAULT_STEP_CAP,
    BetaSchedule,
    LearnerName,
    MonolithicReward,
    Reselect,
    Starts,
    TreeMode,
)
from rltops.learning import ModuleSignature, QLibrary, QModule
from rltops.learning.arrays import SEGMENT_LIMIT, Buffer, LearnerArrays, LearnerSpec
from rltops.learning.exploration import ExplorationSchedule
from rltops.learning.learners import learner_settings
from rltops.learning.policy import Policy, PolicyModule
from rltops.learning.schema import StateTables
from rltops.model import Atom, Domain, Goal, Top
from rltops.planning import TRTree

__all__ = [
    "DEFAULT_STEP_CAP",
    "Engine",
    "Executor",
    "ExecutorConfig",
    "GreedyPath",
    "LearnerName",
    "MonolithicReward",
    "PlanExecutor",
    "Reselect",
    "Starts",
    "TreeMode",
    "TrialBatch",
    "TrialRecord",
    "monolithic_top",
    "plan_modules",
]

TRQ_OPTIMISM = 1.0
"""TRQ's initial plan values: the most a +1-at-the-goal discounted return can be, so every
candidate behaviour is tried before one is preferred (optimism, no extra random draws)."""


def abstraction(
    tops: Sequence[Top], env: Env[Any], domain: Domain | None = None
) -> tuple[list[int], np.ndarray | None]:
    """Each TOP's table rows and every state as each TOP sees it (``None``: all see all).

    A TOP that ``sees`` some of the world's named features indexes its Q-module
    by their values only (:func:`rltops.envs.features.projection`).  A feature
    the world does not have is an error at the name in the ``.tops`` file.
    """
    n = env.n_states
    if not any(t.sees for t in tops):
        return [n] * len(tops), None
    features = env.features if describes_features(env) else ()
    names = {f.name for f in features}
    for top in tops:
        for i, name in enumerate(top.sees):
            if name in names:
                continue
            known = ", ".join(f.name for f in features)
            why = (
                f"the world's features are {known}"
                if features
                else 'the world names no features (a Gymnasium world names them with features = "…")'
            )
            schema = (
                next((x for x in domain.schemas if x.name == top.schema), None) if domain else None
            )
            spans = schema.sees_spans if schema is not None else ()
            raise error_at(
                spans[i] if i < len(spans) else None,
                f"TOP {top.name} sees {name!r}, which the world does not have: {why}",
            )
    assert describes_features(env)
    table = env.feature_table()
    sizes: list[int] = []
    rows = np.zeros((len(tops), n), dtype=np.int64)
    for k, top in enumerate(tops):
        if top.sees:
            rows[k], size = projection(features, table, top.sees, f"TOP {top.name}")
            sizes.append(size)
        else:
            rows[k] = np.arange(n, dtype=np.int64)
            sizes.append(n)
    return sizes, rows


_SIGNS = {1: "+1", -1: "-1", 0: "0"}


def _describe_state(features: Sequence[Feature], table: np.ndarray | None, s: int) -> str:
    if table is None:
        return f"state {s}"
    values = ", ".join(f"{f.name}={v}" for f, v in zip(features, table[s], strict=True))
    return f"state {s} ({values})"


def check_abstraction(
    tops: Sequence[Top], env: TabularEnv[Any], tables: StateTables, rows: np.ndarray
) -> None:
    """Warn (:class:`~rltops.errors.AbstractionWarning`) for each TOP whose reinforcement
    differs between two states its ``sees`` cannot tell apart, for the same action.

    The claim is the user's; this makes a wrong one visible, with an example pair.
    """
    n, n_mod, n_a = env.n_states, len(tops), len(env.actions)
    nxt = np.asarray(env.next_state, dtype=np.int64).reshape(n, n_a)
    pre = tables.pre.np[: n * n_mod].reshape(n, n_mod)
    rew = tables.rew.np[: n * n_mod].reshape(n, n_mod)
    features = env.features if describes_features(env) else ()
    for k, top in enumerate(tops):
        if not top.sees:
            continue
        states = np.flatnonzero(pre[:, k])
        if not len(states):
            continue
        key = (rows[k][states][:, None] * n_a + np.arange(n_a)[None, :]).reshape(-1)
        got = rew[nxt[states], k].reshape(-1).astype(np.int64)
        from_state = np.repeat(states, n_a)
        order = np.lexsort((got, key))
        key, got, from_state = key[order], got[order], from_state[order]
        starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        ends = np.r_[starts[1:], len(key)] - 1
        bad = np.flatnonzero(got[starts] != got[ends])
        if not len(bad):
            continue
        i, j = starts[bad[0]], ends[bad[0]]
        table = env.feature_table() if describes_features(env) else None
        describe = partial(_describe_state, features, table)
        action = env.actions[int(key[i]) % n_a]
        warnings.warn(
            f"TOP {top.name} sees {', '.join(top.sees)}, but its reinforcement tells apart "
            f"states it cannot: action {action} from {describe(int(from_state[i]))} gives "
            f"{_SIGNS[int(got[i])]}, from {describe(int(from_state[j]))} {_SIGNS[int(got[j])]} "
            f"({len(bad)} such state-action pairs); the abstraction may be wrong",
            AbstractionWarning,
            stacklevel=3,
        )


_LEARNER_SETTINGS: dict[tuple[object, ...], tuple[LearnerSpec, dict[str, Any]]] = {}
""":func:`learner_settings` by learner and parameters (their types too), in this process."""


def _learner_settings(cfg: ExecutorConfig) -> tuple[LearnerSpec, dict[str, Any]]:
    """The configuration's learner rule (frozen) and a fresh copy of its description: checked
    and built once per process, as every run of a study asks for the same ones."""
    kwargs = cfg.learner_kwargs()
    key = (cfg.learner, *((k, type(v), v) for k, v in sorted(kwargs.items())))
    found = _LEARNER_SETTINGS.get(key)
    if found is None:
        found = _LEARNER_SETTINGS[key] = learner_settings(cfg.learner, **kwargs)
    return found[0], dict(found[1])


def refuse_array_world(env: Any) -> None:
    """A world observed as arrays (a local view, an image) has no state index for a table's
    rows: refused with the learner that can (a network)."""
    if is_array_env(env):
        shape = "×".join(map(str, env.observation_shape))
        raise UsageError(
            f"{type(env).__name__} gives {shape} {env.observation_dtype} observations and no "
            "state index, so neither a table nor a tile coding can learn it: learn it with a "
            "network, --learner dqn (pip install 'rltops[deep]'; docs/deep.md)"
        )


def _refuse_linear_only(cfg: ExecutorConfig) -> None:
    """The settings only the linear executor runs, refused on a table."""
    if dict(cfg.learner_params).get("replacing", True) is False:
        raise UsageError(
            "accumulating traces (replacing = false) are for linear modules on continuous "
            "worlds; tabular traces are replacing, kept by the time of the last visit"
        )
    if cfg.monolithic_reward is not MonolithicReward.GOAL:
        raise UsageError(
            "the step-cost reward runs on continuous worlds only; a tabular world's "
            "monolithic baseline is rewarded at the goal, as the paper's"
        )


def _exploration_state(
    cfg: ExecutorConfig, n_mod: int, n_actions: int, pairs: int
) -> Buffer | None:
    """The exploration schedule's state the learning trials carry on (None: the paper's constant
    ε-greedy exploration, each module's ε read afresh for every batch, as it always was)."""
    schedule = cfg.exploration()
    if schedule == ExplorationSchedule(epsilon=cfg.epsilon):
        return None
    # with exploration values the bonus reads the learner's update counts, not the schedule's
    xs = schedule.state(n_mod, n_actions, counts=0 if cfg.known_after > 0 else pairs)
    buf = Buffer("d", len(xs))
    buf.np[:] = xs
    return buf


class PlanExecutor(Executor):
    """Runs trials of one goal in one environment, learning the TOPs' Q-modules.

    ``library`` holds the Q-modules: modules of TOPs it already has are re-used
    (all checked against this domain and environment when it is adopted, before
    any trial: :meth:`~rltops.exec.contract.Executor.adopt`), missing ones start
    at their initial values and are added when their TOP first runs, so after a
    run ``library`` is what to save.  A re-used module's table becomes a view
    into the executor's buffer (:meth:`QModule.adopt`): learning updates it in
    place.  The tabular executor of the contract (:class:`Executor`).
    """

    env: Env[Any]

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
        cfg = config or ExecutorConfig()
        refuse_array_world(env)
        _refuse_linear_only(cfg)
        super().__init__(domain, goal, env, cfg, rng, tree)
        self._top_index = {t.name: i for i, t in enumerate(self.tops)}
        spec, self._description = _learner_settings(cfg)
        if cfg.beta_schedule is BetaSchedule.POLYNOMIAL:  # by visits, at n^-3/4
            spec = replace(spec, polynomial=True)
        if cfg.known_after > 0:  # exploration values beside Q (rltops.learning.rules)
            spec = replace(
                spec,
                known=cfg.known_after,
                optimism=cfg.initial_q,
                explore_beta=cfg.explore_beta,
                certain_beta=cfg.certain_beta,
            )
        sizes, projection = abstraction(self.tops, env, domain)
        self._set_up_loop(spec, sizes, projection)
        self._set_up_streams()
        self.modules: list[QModule | None] = [None] * len(self.tops)
        """Each TOP's module once it has run (or, concurrent, from the start)."""
        self._signatures = [
            ModuleSignature.for_top(t, domain.environment, env, n_states=sizes[k])
            for k, t in enumerate(self.tops)
        ]
        self._saved: dict[int, QModule] = {}
        if self._trq is not None:
            self._policy.attach_plan(self._trq.plan_values, {})
        if is_tabular(env):
            self._loop.see_all()
            if projection is not None:
                check_abstraction(self.tops, env, self._tables, projection)
        self.adopt(self.library if library is None else library)

    def _set_up_loop(self, spec: Any, sizes: list[int], projection: np.ndarray | None) -> None:
        """The state tables, the tree's policy, the modules' arrays (TRQ's too) and the loop."""
        cfg, env = self.config, self.env
        n, n_actions = env.n_states, len(env.actions)
        self._tables = StateTables(
            self.tops, self.goal.condition, self.domain.facts, n, monolithic=cfg.monolithic
        )
        self._policy = TRPolicy(self.tree, self.tops, self._tables, n, candidates=cfg.trq)
        cap = min(cfg.step_cap, SEGMENT_LIMIT)
        self._arrays = LearnerArrays(spec, len(self.tops), n, n_actions, cap, sizes=sizes)
        self._trq: TRQArrays | None = None
        if cfg.trq:
            self._trq = TRQArrays(
                LearnerArrays(spec, len(self.tops), n, n_actions, cap, sizes=sizes),
                Buffer("d", n * len(self.tops), fill=TRQ_OPTIMISM),
            )
        self._loop = Loop(
            env,
            self._tables,
            self._policy,
            self._arrays,
            cfg.engine,
            trq=self._trq,
            projection=projection,
        )
        self.engine = self._loop.engine
        self._exploration = _exploration_state(
            cfg, len(self.tops), n_actions, sum(sizes) * n_actions
        )

    def _set_up_streams(self) -> None:
        """Three streams fixed by the run's generator: trials, greedy ties, resets of a
        stepped world; and the loop's options for learning trials."""
        cfg = self.config
        seeds = [int(x) for x in self._generator.integers(0, 2**63 - 1, size=3, dtype=np.int64)]
        as_list = self.engine is Engine.PYTHON
        self._stream = UniformStream(np.random.default_rng(seeds[0]), as_list=as_list)
        self._eval_stream = UniformStream(np.random.default_rng(seeds[1]), as_list=as_list)
        self._reset_rng = np.random.default_rng(seeds[2])
        self._learn = LoopOptions(
            learn=True,
            concurrent=cfg.concurrent,
            keep_running=cfg.reselect is Reselect.ON_TERMINATION,
            trq=cfg.trq,
            stats=not cfg.monolithic,
        )
        self._loop.on_segments = partial(self.executions.add_rows, state_ids=self._policy.state_ids)

    def _high_level_atoms(self, h: Hashable) -> frozenset[Atom]:
        """The atoms of the high-level state of id ``h`` (the tree's policy numbers them)."""
        assert isinstance(h, int)
        return self._policy.high_level_states()[h]

    @classmethod
    def runs(cls, env: Any) -> bool:
        """Every world but a continuous one or one observed as arrays (tabular, or stepped
        with state indices)."""
        return not is_continuous(env) and not is_array_env(env)

    @property
    def capabilities(self) -> Capabilities:
        """Tables: TRQ, reselection on termination, policies; every state where tabular."""
        tabular = is_tabular(self.env)
        return Capabilities(
            continuous_states=False,
            abstraction=True,
            trq=True,
            concurrent=True,
            reselect_on_termination=True,
            every_state=tabular,
            held_out=False,
            stepwise=True,
            policies=tabular,
            greedy_ties="first",
        )

    # -- the library ------------------------------------------------------------------------

    def _driven(self, k: int) -> bool:
        """Whether TOP ``k`` is driven by an external policy (its module is not learnt)."""
        return bool(self._loop.frozen.py[k])

    def _library_problem(self, library: QLibrary) -> str | None:
        """The modules' check, then TRQ's goal-specific values for this goal."""
        mine = [s for k, s in enumerate(self._signatures) if not self._driven(k)]
        problem = library_mismatch(library.module, mine, library.where)
        values = library.goals.get(self.goal.name)
        if problem is None and self._trq is not None and values is not None:
            where = f"{library.where} (goal {self.goal.name})"
            problem = library_mismatch(values.modules.get, self._signatures, where)
        return problem

    def _release(self) -> None:
        """Modules of the earlier library keep copies; tables back to their initial values."""
        for k in range(len(self.tops)):
            if self._driven(k):
                continue
            for module in (self.modules[k], self._saved.pop(k, None)):
                if module is not None:
                    module.q = module.to_array()
            self.modules[k] = None
            # with exploration values (known_after) the optimism is theirs and Q starts at 0
            fresh = 0.0 if self.config.known_after > 0 else self.config.initial_q
            self._arrays.table(k)[:] = fresh
            self._arrays.set_visits(k, learnt=False)
        if self._trq is not None:
            values = self.library.goals.get(self.goal.name)
            for k, sig in enumerate(self._signatures):
                lent = values.modules.get(sig.top) if values is not None else None
                if lent is not None:
                    lent.q = lent.to_array()
                self._trq.goal_values.table(k)[:] = 0.0
            self._trq.plan_values.np[:] = TRQ_OPTIMISM

    def _take(self, library: QLibrary) -> None:
        """The library's modules into the tables (checked); concurrent: every module now."""
        for k, sig in enumerate(self._signatures):
            found = library.get(sig.top)
            if found is None or found.signature is None or self._driven(k):
                continue
            found.adopt(self._arrays.table(k))
            self._arrays.set_visits(k, learnt=True)
            self._saved[k] = found
        if self._trq is not None:
            self._adopt_goal_values(library)
        if self.config.concurrent:
            for k in range(len(self.tops)):
                self._loop.made.py[k] = 1
            self._take_made()

    # -- modules ----------------------------------------------------------------------------

    def _adopt_goal_values(self, library: QLibrary) -> None:
        """TRQ: start from the goal-specific values ``library`` keeps for this goal (checked),
        the plan values of the high-level states already met included."""
        assert self._trq is not None
        values = library.goals.get(self.goal.name)
        saved_plan: dict[tuple[frozenset[str], int], float] = {}
        if values is not None:
            for k, sig in enumerate(self._signatures):
                found = values.modules.get(sig.top)
                if found is not None and found.signature is not None:
                    found.adopt(self._trq.goal_values.table(k))
            index = self._top_index
            saved_plan = {
                (state, index[top]): value
                for (state, top), value in values.plan.items()
                if top in index
            }
        self._policy.attach_plan(self._trq.plan_values, saved_plan)
        if saved_plan:  # states met before: as the policy fills the ones met from now on
            n_mod = len(self.tops)
            plan = self._trq.plan_values.py
            for hid, atoms in enumerate(self._policy.high_level_states()):
                text = frozenset(str(a) for a in atoms)
                for k in range(n_mod):
                    value = saved_plan.get((text, k))
                    if value is not None:
                        plan[hid * n_mod + k] = value

    def _keep_goal_values(self) -> None:
        """TRQ: put this goal's values in the library, apart from the modules."""
        assert self._trq is not None
        values = self.library.goal_values(self.goal.name)
        made = self._loop.made.py
        for k, sig in enumerate(self._signatures):
            if made[k] and sig.top not in values.modules:
                table = self._trq.goal_values.table(k)
                module = QModule.for_signature(sig, q=table, epsilon=self.config.epsilon)
                module.adopt(table)
                module.learner = dict(self._description)
                values.modules[sig.top] = module
        for (atoms, top), value in self.plan_values().items():
            values.plan[(frozenset(str(a) for a in atoms), top)] = value

    def _take_made(self) -> None:
        """Modules whose TOP has now run in a learning trial: put in the library."""
        if self._trq is not None:
            self._keep_goal_values()
        made = self._loop.made.py
        for k in range(len(self.tops)):
            if not made[k] or self.modules[k] is not None:
                continue
            module = self._saved.get(k)
            if module is None:
                table = self._arrays.table(k)
                module = QModule.for_signature(
                    self._signatures[k], q=table, epsilon=self.config.epsilon
                )
                module.adopt(table)
                self.library.add(module)
            module.epsilon = self.config.epsilon
            module.learner = dict(self._description)
            self.modules[k] = module

    # -- trials -----------------------------------------------------------------------------

    def trial(self, *, start: int | None = None) -> TrialRecord:
        """One trial from a random start outside the goal (or from ``start``) until the goal holds."""
        env = self.env
        if start is not None:
            if not is_tabular(env) or not settable(env):
                raise UsageError("a fixed start state needs a tabular environment with set_state")
            env.set_state(start)
            rows = self._loop.batch(
                self._learn, self._stream, cap=self.config.step_cap, starts=[start],
                epsilons=self._epsilons(), exploration=self._exploration,
            )  # fmt: skip
            return self._batch(rows).records()[0]
        return self.trials(1)[0]

    def trial_batch(self, n: int) -> TrialBatch:
        """``n`` trials as arrays: what an experiment of thousands of runs reads.

        On a tabular world the starts are drawn first and all ``n`` trials run
        in one call to the loop, which is what makes the compiled engine fast;
        a stepped world is reset before each trial.  Either way the starts come
        from one generator of their own, so a world stepped or read from its
        table gives the same trials.
        """
        env = self.env
        cap = self.config.step_cap
        goal = self.goal.condition if self.config.starts is Starts.OUTSIDE_GOAL else None
        if is_tabular(env):
            if samples_starts(env):
                starts = list(env.sample_starts(self._reset_rng, n, goal))
            else:
                starts = [env.state_index(env.reset(self._reset_rng, avoid=goal)) for _ in range(n)]
            rows = self._loop.batch(
                self._learn, self._stream, cap=cap, starts=starts, epsilons=self._epsilons(),
                exploration=self._exploration,
            )  # fmt: skip
            return self._batch(rows)
        parts = []
        for _ in range(n):
            obs = env.reset(self._reset_rng, avoid=goal)
            s = self._loop.observe(obs)
            parts.append(
                self._loop.batch(
                    self._learn,
                    self._stream,
                    cap=cap,
                    starts=[s],
                    epsilons=self._epsilons(),
                    exploration=self._exploration,
                )
            )
        width = K.OUT_SIZE + len(self.tops)
        return self._batch(np.concatenate(parts) if parts else np.zeros((0, width), np.int64))

    def _batch(self, rows: np.ndarray) -> TrialBatch:
        """Learning trials' rows as arrays, their new modules taken into the library."""
        self._trials_run += len(rows)
        self._take_made()
        steps = rows[:, K.OUT_STEPS].copy()
        capped = (steps >= rows[:, K.OUT_CAP]) & (self._tables.goal.np[rows[:, K.OUT_END]] == 0)
        return TrialBatch(
            steps,
            capped,
            rows[:, K.OUT_SUCCESSES].copy(),
            rows[:, K.OUT_FAILURES].copy(),
            rows[:, K.OUT_USED :].copy(),
            tuple(t.name for t in self.tops),
        )

    def exploring(self) -> dict[str, tuple[float, float]]:
        """Each TOP's exploration now, (ε, temperature): where its schedule has brought it
        (docs/exploration.md); the configuration's ε and temperature under constant ε."""
        return self._exploring(None if self._exploration is None else self._exploration.np)

    # -- external policies ------------------------------------------------------------------

    def use_policy(self, top: str | Top, policy: Policy) -> PolicyModule:
        """Drive ``top`` by ``policy`` (state index → action) instead of its Q-module.

        The TOP then acts as the policy says (no exploration) and learns nothing;
        the other TOPs are unaffected.  The library is left alone: the policy's
        module is not saved with it.
        """
        k = self._index_of(top)
        name = self.tops[k].name
        module = PolicyModule(policy, self.env.n_states, len(self.env.actions), name=name)
        self.modules[k] = module
        n = self.env.n_states
        actions = np.asarray([module.act(s) for s in range(n)], dtype=np.int64)
        self._loop.policy_actions.np[k * n : (k + 1) * n] = actions
        self._loop.frozen.py[k] = 1
        return module

    # -- greedy evaluation ------------------------------------------------------------------

    def _see_state(self, s: int) -> None:
        if not self._tables.seen[s]:
            env = self.env
            if not is_tabular(env):
                raise UsageError(f"state {s} has not been seen; a tabular environment can tell")
            self._loop.see(s, env.state_atoms(s))

    def goal_holds(self, s: int) -> bool:
        """Whether the goal holds in low-level state ``s`` of a tabular environment."""
        self._see_state(s)
        return bool(self._tables.goal.py[s])

    def rewards(self, s: int) -> dict[str, int]:
        """Each TOP's reinforcement (+1 / −1 / 0) for arriving in state ``s`` of a tabular world."""
        self._see_state(s)
        return dict(zip((t.name for t in self.tops), self._tables.rewards(s), strict=True))

    def _active(self, s: int) -> int:
        """The active code of a seen state, growing the tree where it does not cover it."""
        k: int = self._policy.active.py[s]
        if k == K.UNKNOWN:
            self._policy.resolve(s)
            k = self._policy.active.py[s]
        return k

    def goal_values(self, top: str | Top) -> np.ndarray:
        """TRQ: ``top``'s goal-specific values G(s, a) for this goal (a view the loop writes)."""
        k = self._index_of(top)
        if self._trq is None:
            raise UsageError("goal-specific values exist only with TRQ (ExecutorConfig(trq=True))")
        return self._trq.goal_values.table(k)

    def plan_values(self) -> dict[tuple[frozenset[Atom], str], float]:
        """TRQ: the plan value P(h, k) of every candidate TOP ``k`` in every high-level state
        ``h`` met so far, keyed by (the state's atoms, the TOP's name)."""
        if self._trq is None:
            raise UsageError("plan values exist only with TRQ (ExecutorConfig(trq=True))")
        n_mod = len(self.tops)
        plan = self._trq.plan_values.np
        out: dict[tuple[frozenset[Atom], str], float] = {}
        for hid, atoms in enumerate(self._policy.high_level_states()):
            for k in self._policy.candidates(atoms):
                out[(atoms, self.tops[k].name)] = float(plan[hid * n_mod + k])
        return out

    def _index_of(self, top: str | Top) -> int:
        name = top if isinstance(top, str) else top.name
        k = self._top_index.get(name)
        if k is None:
            known = ", ".join(t.name for t in self.tops)
            raise UsageError(f"no TOP {name!r} in this plan (TOPs: {known})")
        return k

    def active_top(self, s: int) -> Top | None:
        """The TOP the plan executes in state ``s`` of a tabular environment (None at the goal)."""
        self._see_state(s)
        k = self._choose(s)
        return self.tops[k] if k >= 0 else None

    def _options(self, ties: str, *, record: bool, stop_on_repeat: bool) -> LoopOptions:
        check_ties(ties)
        return LoopOptions(
            learn=False,
            ties_first=ties == "first",
            record=record,
            stop_on_repeat=stop_on_repeat,
            trq=self.config.trq,
        )

    def _choose(self, s: int) -> int:
        """The TOP the loop runs in seen state ``s``: the active one, or TRQ's plan choice."""
        k = self._active(s)
        if k >= 0 and self._trq is not None:
            n_mod = len(self.tops)
            plan = self._trq.plan_values.py
            k = K.plan_choice(plan, self._policy.choices.py, s, n_mod + 1, n_mod)
        return k

    def greedy_path(
        self,
        start: int,
        *,
        max_steps: int | None = None,
        ties: str = "random",
    ) -> GreedyPath:
        """Follow the tree and each module's greedy action (ε = 0) from state ``start``.

        Needs a tabular environment (steps are lookups, nothing is stepped).
        ``ties="random"`` (default) breaks ties among greedy actions with the
        executor's own evaluation stream (not the trials' stream, so evaluating
        never changes later learning) and stops at the goal or after
        ``max_steps`` (default: the number of states); ``ties="first"`` takes
        the first argmax, which is deterministic, and also stops as soon as a
        state repeats.
        """
        env = self.env
        if not is_tabular(env):
            raise UsageError("greedy evaluation from a given state needs a tabular environment")
        limit = env.n_states if max_steps is None else max_steps
        options = self._options(ties, record=True, stop_on_repeat=ties == "first")
        zero = [0.0] * len(self.tops)
        row = self._loop.batch(
            options, self._eval_stream, cap=limit, starts=[start], epsilons=zero
        )[0]
        return self._path(row)

    def _path(self, row: np.ndarray) -> GreedyPath:
        steps = int(row[K.OUT_STEPS])
        states = tuple(self._loop.path_states.np[: steps + 1].tolist())
        tops = tuple(self.tops[k].name for k in self._loop.path_tops.np[:steps].tolist())
        return GreedyPath(states, tops, bool(self._tables.goal.py[states[-1]]))

    def greedy_lengths(self, starts: Sequence[int]) -> list[int]:
        """The greedy path length from each start (−1 where it does not reach the goal),
        all in one call to the loop: what a run's greedy evaluation costs."""
        env = self.env
        if not is_tabular(env):
            raise UsageError("greedy evaluation from a given state needs a tabular environment")
        options = self._options("random", record=False, stop_on_repeat=False)
        zero = [0.0] * len(self.tops)
        rows = self._loop.batch(
            options, self._eval_stream, cap=env.n_states, starts=starts, epsilons=zero
        )
        reached = self._tables.goal.np[rows[:, K.OUT_END]] != 0
        lengths: list[int] = np.where(reached, rows[:, K.OUT_STEPS], -1).tolist()
        return lengths

    def greedy_episode(
        self,
        observation: Any = None,
        *,
        max_steps: int | None = None,
        ties: str | None = None,
        on_step: StepHook | None = None,
    ) -> GreedyPath:
        """Greedy (ε = 0) execution on any environment from ``observation`` (just reset; None:
        reset it now, from the trials' reset stream).

        The environment is stepped (a tabular one too, so that ``on_step`` sees
        every observation); no module learns or is added to the library.
        ``on_step(step, top, observation)`` is called before each action.  It
        stops at the goal, after ``max_steps`` (None: the step cap), or where
        the world's own episode ends.  Ties: the first greedy action unless
        ``ties="random"``.
        """
        options = self._options(
            "first" if ties is None else ties, record=True, stop_on_repeat=False
        )
        if observation is None:
            observation = self.env.reset(self._reset_rng, avoid=self.goal.condition)
        max_steps = self.config.step_cap if max_steps is None else max_steps
        start = self._loop.observe(observation)
        hook = None
        if on_step is not None:
            names = [t.name for t in self.tops]

            def hook(step: int, k: int, obs: Any) -> None:
                on_step(step, names[k], obs)

        zero = [0.0] * len(self.tops)
        row = self._loop.batch(
            options,
            self._eval_stream,
            cap=max_steps,
            starts=[start],
            epsilons=zero,
            stepped=observation,
            on_step=hook,
        )[0]
        return self._path(row)

    def goal_distances(self) -> list[int] | None:
        """Every state's shortest distance to the goal (−1: unreachable), when the environment
        can tell (a tabular one with ``distances_to``); else None."""
        env = self.env
        if not is_tabular(env) or not knows_distances(env):
            return None
        goal = np.flatnonzero(self._tables.goal.np[: self.env.n_states]).tolist()
        return list(env.distances_to(goal))

    def _acting(self, observation: Any) -> tuple[int, int, int] | None:
        """For ``observation``: the active TOP, its fixed policy action (< 0: none) and where its
        module's Q-row starts (the state as that module sees it); None at the goal or where no
        TOP applies."""
        s = self._loop.observe(observation)
        if self._tables.goal.py[s]:
            return None
        k = self._choose(s)
        if k < 0:
            return None
        n = self.env.n_states
        seen = self._loop.projection.py[k * n + s]
        base = self._arrays.offsets[k] + seen * len(self.env.actions)
        return k, self._loop.policy_actions.py[k * n + s], base

    def greedy_choice(self, observation: Any, *, ties: str = "first") -> tuple[str, int] | None:
        """The active TOP's name and its greedy action for ``observation``; None at the goal."""
        check_ties(ties)
        acting = self._acting(observation)
        if acting is None:
            return None
        k, policy_action, base = acting
        if policy_action >= 0:
            return self.tops[k].name, policy_action
        first = ties == "first"
        u = 0.0 if first else self._eval_stream.next()  # the loop's own greedy rule (ε = 0)
        n_a = len(self.env.actions)
        if self._trq is not None:
            q, g = self._arrays.floats.py, self._trq.goal_values.floats.py
            action = K.act_trq(q, g, base, n_a, u, 0.0, 0.0, 1.0, first)
        else:
            action = K.act(self._arrays.floats.py, base, n_a, u, 0.0, 0.0, 1.0, first)
        return self.tops[k].name, action

    def greedy_actions(self, observation: Any) -> tuple[str, tuple[int, ...]] | None:
        """The active TOP's name and every greedy action of its module for ``observation``
        (the ties the loop breaks at random); None at the goal or where no TOP applies.  What
        an exact evaluation of the greedy policy weighs uniformly (benchmarks/taxi_maxq.py)."""
        acting = self._acting(observation)
        if acting is None:
            return None
        k, policy_action, base = acting
        if policy_action >= 0:
            return self.tops[k].name, (policy_action,)
        n_a = len(self.env.actions)
        row = self._arrays.floats.np[base : base + n_a]
        if self._trq is not None:  # TRQ: the goal-specific row, its ties broken by the module's
            g = self._trq.goal_values.floats.np[base : base + n_a]
            tied = np.flatnonzero(g == g.max())
            row = np.where(g == g.max(), row, -np.inf)
            return self.tops[k].name, tuple(int(a) for a in tied if row[a] == row[tied].max())
        return self.tops[k].name, tuple(int(a) for a in np.flatnonzero(row == row.max()))

    def greedy_module(self, k: int) -> QModule:
        """The module greedy evaluation reads for TOP ``k``: the learnt one, else the library's
        (checked), else a zero one; one made here is not added to the library."""
        module = self.modules[k]
        if module is not None:
            return module
        saved = self._saved.get(k)
        if saved is not None:
            return saved
        table = self._arrays.table(k)
        view = QModule.for_signature(self._signatures[k], q=table, epsilon=0.0)
        view.adopt(table)
        return view
