"""Any rltops TOP (or goal) as a Gymnasium environment, for learners outside rltops.

:class:`TopEnv` is one behaviour as an episodic task with the RL-TOPs
reinforcement schema as its reward: an episode starts in a state where the
TOP's pre-image holds (and its post-condition does not); after each action the
reward is +1 if the post-condition holds, −1 if the pre-image no longer does,
0 otherwise, and the episode is ``terminated`` on ±1.  :class:`GoalEnv` is a
whole goal the same way (the monolithic task): starts outside the goal,
+1 and ``terminated`` on reaching it, never −1.

Observations are the low-level state index (``Discrete(n_states)``), actions
the environment's primitive actions (``Discrete(len(actions))``), so a policy
learnt here is a :class:`rltops.learning.policy.Policy` and plugs back into a
plan with ``PlanExecutor.use_policy``.  On a world observed as arrays
(:class:`~rltops.envs.arrays.ArrayEnv`, e.g. the gridworld's local view) the
observations are those arrays (a ``Box`` of their shape and dtype), the labels
still the world's own, so a flat deep agent (Stable-Baselines3's DQN, PPO) learns
the same task from the same view as rltops's neural modules.  A time limit is Gymnasium's business:
``gymnasium.wrappers.TimeLimit``, or ``max_episode_steps`` of a registration.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Any, cast

import gymnasium
from gymnasium import spaces

from rltops.envs import Env, Episodic, TabularEnv, is_array_env, is_continuous, make_environment
from rltops.errors import UsageError
from rltops.learning.schema import StateTables, condition_holds
from rltops.model import Domain, Literal, Top, format_condition

__all__ = ["GoalEnv", "TopEnv"]

_MAX_RESETS = 10_000


def _domain(domain: Domain | str) -> Domain:
    if isinstance(domain, Domain):
        return domain
    from rltops.lang import load

    return load(domain)


class _SchemaEnv(gymnasium.Env[Any, int]):
    """The shared machinery: a condition to start in, a post-condition to reach."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - Gymnasium's own annotation

    def __init__(
        self,
        domain: Domain,
        env: Env[Any] | None,
        *,
        name: str,
        pre: Sequence[Literal],
        post: Sequence[Literal],
        fail_outside_pre: bool,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise UsageError(f"{type(self).__name__} renders nothing (render_mode={render_mode!r})")
        self.render_mode = None
        self.domain = domain
        made = env if env is not None else make_environment(domain)
        if is_continuous(made):
            raise UsageError(
                f"{name}: a TopEnv's observations are state indices; {type(made).__name__} is a "
                "continuous world (learn it with rltops learn, tile-coded)"
            )
        self.rltops_env: Env[Any] = made
        self._arrays = is_array_env(made)
        self.name = name
        self.pre = tuple(pre)
        self.post = tuple(post)
        if not self.post:
            raise UsageError(f"{name}: the post-condition is empty, every state would succeed")
        self._facts = domain.facts
        # the one reinforcement schema of the trial loop, for this one behaviour (or the
        # monolithic goal task: eligible everywhere, +1 at the goal, never -1)
        behaviour = Top(name, name, (), self.pre, self.post)
        self._schema = StateTables(
            (behaviour,), self.post, domain.facts, 1, monolithic=not fail_outside_pre
        )
        self._tabular = isinstance(self.rltops_env, TabularEnv)
        self._table: Sequence[int] = ()
        self._terminal: Sequence[bool] = ()
        if isinstance(self.rltops_env, TabularEnv):
            self._table = self.rltops_env.next_state
            self._terminal = getattr(self.rltops_env, "terminal", None) or [False] * (
                self.rltops_env.n_states
            )
        n = 0 if self._arrays else self.rltops_env.n_states
        # per state index, once known: (atoms, reward, terminated by the schema)
        self._outcome: list[tuple[frozenset[Any], float, bool] | None] = [None] * n
        self._n_actions = len(self.rltops_env.actions)
        self.observation_space = self._observation_space(n)
        self.action_space = cast(spaces.Space[int], spaces.Discrete(len(self.rltops_env.actions)))
        self._starts: tuple[int, ...] | None = None
        self._s = -1
        self._ended = True

    def _observation_space(self, n: int) -> spaces.Space[Any]:
        """``Discrete(n_states)``, or a world's arrays as a ``Box`` of their shape and dtype."""
        env: Any = self.rltops_env
        if self._arrays:
            return spaces.Box(
                0, env.observation_high, env.observation_shape, dtype=env.observation_dtype
            )
        # Discrete samples are numpy ints; the environment itself returns plain ints
        return cast(spaces.Space[Any], spaces.Discrete(n))

    # -- the schema ---------------------------------------------------------------------------

    def pre_holds(self, atoms: frozenset[Any]) -> bool:
        return condition_holds(self.pre, atoms, self._facts)

    def post_holds(self, atoms: frozenset[Any]) -> bool:
        return condition_holds(self.post, atoms, self._facts)

    def _state_atoms(self, s: int) -> frozenset[Any]:
        return self.rltops_env.state_atoms(s)  # type: ignore[attr-defined, no-any-return]

    def _arrive(
        self, s: int, atoms: frozenset[Any] | None = None
    ) -> tuple[frozenset[Any], float, bool]:
        """The schema's verdict on arriving in state ``s`` (a function of the state: cached;
        ``s = -1``: a world without state indices, judged by ``atoms`` afresh)."""
        if s < 0:
            assert atoms is not None
            r = self._schema.reward(atoms, 0)
            return atoms, float(r), r != 0
        got = self._outcome[s]
        if got is None:
            if atoms is None:
                atoms = self._state_atoms(s)
            r = self._schema.reward(atoms, 0)
            got = (atoms, float(r), r != 0)
            self._outcome[s] = got
        return got

    def start_states(self) -> tuple[int, ...]:
        """Tabular environments: the states an episode starts in, drawn uniformly."""
        if not self._tabular:
            raise UsageError("start states are listed for tabular environments only")
        if self._starts is None:
            self._starts = self._candidate_starts()
            if not self._starts:
                raise UsageError(
                    f"{self.name}: no reachable state where {format_condition(self.pre)} "
                    f"holds and {format_condition(self.post)} does not"
                )
        return self._starts

    def _candidate_starts(self) -> tuple[int, ...]:
        env = self.rltops_env
        assert isinstance(env, TabularEnv)
        terminal = self._terminal
        seen = set(env.start_states(None))
        queue = deque(seen)
        table, m = env.next_state, len(env.actions)
        while queue:
            s = queue.popleft()
            if terminal[s]:
                continue  # the environment's episode ends there
            for a in range(m):
                t = table[s * m + a]
                if t not in seen:
                    seen.add(t)
                    queue.append(t)
        return tuple(
            s
            for s in sorted(seen)
            if not terminal[s]
            and self.pre_holds(self._state_atoms(s))
            and not self.post_holds(self._state_atoms(s))
        )

    # -- Gymnasium ------------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start in a state of :meth:`start_states` (``options={"state": s}`` picks one; on
        a world observed as arrays, a cell it can be put on, where the pre-image holds)."""
        super().reset(seed=seed)
        rng = self.np_random
        env = self.rltops_env
        self._ended = False
        if self._tabular:
            starts = self.start_states()
            if options and "state" in options:
                s = int(options["state"])
                if s not in starts:
                    raise UsageError(f"{self.name}: state {s} is not a start state")
            else:
                s = starts[int(rng.integers(len(starts)))]
            self._s = s
            return s, {"atoms": self._state_atoms(s)}
        if options and "state" in options:
            return self._chosen_start(int(options["state"]))
        for _ in range(_MAX_RESETS):
            obs = env.reset(rng, avoid=self.post)
            atoms = env.atoms(obs)
            if self.pre_holds(atoms):
                return self._arrived(obs), {"atoms": atoms}
        raise UsageError(
            f"{self.name}: the pre-image {format_condition(self.pre)} held at none of "
            f"{_MAX_RESETS:,} starts of the environment"
        )

    def _arrived(self, obs: Any) -> Any:
        """What the agent observes: the state index (kept as ``_s``), or a copy of the
        world's array (Gymnasium's users keep what they are given)."""
        if self._arrays:
            self._s = -1
            return obs.copy()
        self._s = self.rltops_env.state_index(obs)
        return self._s

    def _chosen_start(self, state: int) -> tuple[Any, dict[str, Any]]:
        """``reset(options={"state": s})`` on a world observed as arrays that can be put there."""
        env: Any = self.rltops_env
        if not (self._arrays and callable(getattr(env, "set_state", None))):
            raise UsageError(f"{self.name}: a chosen start state needs a tabular environment")
        obs = env.set_state(state)
        atoms = env.atoms(obs)
        if not self.pre_holds(atoms) or self.post_holds(atoms):
            raise UsageError(f"{self.name}: state {state} is not a start state")
        return self._arrived(obs), {"atoms": atoms}

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self._ended:
            raise UsageError(f"{self.name}: the episode is over (or never began); reset first")
        a = int(action)
        env = self.rltops_env
        if not 0 <= a < len(env.actions):
            raise UsageError(
                f"{self.name}: action {action!r} is not in range(0, {len(env.actions)})"
            )
        inner_terminal = inner_truncated = False
        if self._tabular:
            s2 = self._table[self._s * self._n_actions + a]
            atoms, r, schema_end = self._arrive(s2)
            inner_terminal = self._terminal[s2]
        else:
            obs = env.step(a)
            s2 = -1 if self._arrays else env.state_index(obs)
            atoms, r, schema_end = self._arrive(s2, env.atoms(obs))
            if isinstance(env, Episodic) and env.episode_over:
                inner_terminal = bool(env.terminated)
                inner_truncated = not inner_terminal
        terminated = schema_end or inner_terminal
        truncated = inner_truncated and not terminated
        self._s = s2
        self._ended = terminated or truncated
        seen = obs.copy() if self._arrays else s2
        return seen, r, terminated, truncated, {"atoms": atoms}

    def render(self) -> None:
        return None


class TopEnv(_SchemaEnv):
    """One TOP as a Gymnasium task: the RL-TOPs reinforcement schema as the reward.

    ``domain``: a :class:`~rltops.model.Domain` or a ``.tops`` path; ``top``:
    a ground TOP or its name; ``env``: the rltops environment (default: the
    domain's own, from its ``environment`` line).  On a tabular environment
    episodes start uniformly among the states reachable from its starts (not
    through states where the environment's episode ends, nor in them) where
    the pre-image holds and the post-condition does not; otherwise the
    environment is reset until its start satisfies the pre-image.
    """

    def __init__(
        self,
        domain: Domain | str,
        top: str | Top,
        env: Env[Any] | None = None,
        *,
        render_mode: str | None = None,
    ) -> None:
        dom = _domain(domain)
        self.top = dom.top(top) if isinstance(top, str) else top
        super().__init__(
            dom,
            env,
            name=f"TOP {self.top.name}",
            pre=self.top.pre,
            post=self.top.post,
            fail_outside_pre=True,
            render_mode=render_mode,
        )

    def __repr__(self) -> str:
        return f"TopEnv({self.top.name}: {format_condition(self.top.pre)} → {format_condition(self.top.post)})"


class GoalEnv(_SchemaEnv):
    """A whole goal as a Gymnasium task: start outside it, +1 and ``terminated`` on reaching it.

    Starts are the environment's own (``start_states(avoid=goal)`` or
    ``reset(avoid=goal)``), as in an rltops trial.
    """

    def __init__(
        self,
        domain: Domain | str,
        goal: str | None = None,
        env: Env[Any] | None = None,
        *,
        render_mode: str | None = None,
    ) -> None:
        dom = _domain(domain)
        if goal is None:
            if len(dom.goals) != 1:
                raise UsageError(
                    f"domain {dom.name} has {len(dom.goals)} goals: name the one to learn"
                )
            goal = dom.goals[0].name
        self.goal = dom.goal(goal)
        super().__init__(
            dom,
            env,
            name=f"goal {self.goal.name}",
            pre=(),
            post=self.goal.condition,
            fail_outside_pre=False,
            render_mode=render_mode,
        )

    def _candidate_starts(self) -> tuple[int, ...]:
        env = self.rltops_env
        assert isinstance(env, TabularEnv)
        return tuple(env.start_states(self.post))

    def __repr__(self) -> str:
        return f"GoalEnv({self.goal.name}: {format_condition(self.goal.condition)})"
