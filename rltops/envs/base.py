"""The environment protocol every executor drives, and a tabular extension for fast loops.

An environment is the low level of RL-TOPs: primitive actions, a low-level state
a tabular Q-module can index, and the high-level state (the dynamic ground atoms
that hold) the planner and the reinforcement schema read.  Executors use only
:class:`Env`; when an environment is also a :class:`TabularEnv` they may replace
every per-step call by table lookups precomputed per state.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from typing import Any, Protocol, TypeGuard, TypeVar, runtime_checkable

import numpy as np

from rltops.envs.features import DescribesFeatures, RealFeature
from rltops.model import Atom, Literal, condition_holds

__all__ = [
    "ContinuousEnv",
    "Env",
    "Episodic",
    "IndexesHighLevel",
    "KnowsDistances",
    "ObsT",
    "SamplesStarts",
    "Seed",
    "SettableState",
    "TabularEnv",
    "TextPicture",
    "bfs_distances",
    "condition_holds",
    "describes_features",
    "goal_reach",
    "indexes_high_level",
    "is_continuous",
    "is_episodic",
    "is_tabular",
    "knows_distances",
    "samples_starts",
    "settable",
]

ObsT = TypeVar("ObsT")

Seed = int | np.random.Generator | None
"""What ``reset`` accepts: a seed for a fresh generator, a generator to use, or ``None`` (go on)."""


@runtime_checkable
class Env(Protocol[ObsT]):
    """What a plan executor needs from the world.

    ``actions`` names the primitive actions; ``step`` takes an index into it.
    ``predicates`` names the dynamic predicates whose atoms ``atoms`` can report;
    anything not reported is false (closed world).
    """

    @property
    def actions(self) -> tuple[str, ...]:
        """Names of the primitive actions; ``step`` takes an index into them."""
        ...

    @property
    def n_states(self) -> int:
        """How many low-level states a tabular Q-module needs rows for."""
        ...

    @property
    def predicates(self) -> frozenset[str]:
        """The dynamic predicates whose atoms :meth:`atoms` reports (others are false)."""
        ...

    @property
    def state_space_id(self) -> str:
        """Changes whenever a state index would mean another state; saved Q-modules record it."""
        ...

    def reset(self, seed: Seed = None, *, avoid: Sequence[Literal] | None = None) -> ObsT:
        """Start a trial; with ``avoid``, only from states where that condition does not hold."""
        ...

    def step(self, action: int) -> ObsT:
        """Apply primitive action ``action``; returns the new observation."""
        ...

    def state_index(self, observation: ObsT) -> int:
        """The low-level state in ``range(n_states)`` a tabular Q-module sees."""
        ...

    def atoms(self, observation: ObsT) -> frozenset[Atom]:
        """The dynamic ground atoms that hold: the high-level state."""
        ...


@runtime_checkable
class TabularEnv(Env[ObsT], Protocol[ObsT]):
    """A deterministic environment given as tables over state indices.

    Executors can run on plain ints: ``next_state[s * len(actions) + a]`` is the
    successor of state ``s`` under action ``a``, and ``state_atoms(s)`` its
    high-level state, so the schema, the active TR node and the eligible set can
    all be precomputed per state.
    """

    @property
    def next_state(self) -> Sequence[int]:
        """Successors ``next_state[s * len(actions) + a]``: steps as table lookups."""
        ...

    def state_atoms(self, state: int) -> frozenset[Atom]:
        """The high-level state of state index ``state``."""
        ...

    def start_states(self, avoid: Sequence[Literal] | None = None) -> Sequence[int]:
        """The states ``reset`` draws from, uniformly."""
        ...


@runtime_checkable
class ContinuousEnv(Protocol[ObsT]):
    """A world whose low-level state is a vector of real features, not a state index.

    Its Q-modules are linear over tile codings of :attr:`real_features`
    (:mod:`rltops.learning.tiles`), and its atoms are evaluated on every actual
    observation (no per-cell cache): the executor caches by high-level state.
    """

    @property
    def actions(self) -> tuple[str, ...]:
        """Names of the primitive actions; ``step`` takes an index into them."""
        ...

    @property
    def predicates(self) -> frozenset[str]:
        """The dynamic predicates whose atoms :meth:`atoms` reports (others are false)."""
        ...

    @property
    def state_space_id(self) -> str:
        """Changes whenever a feature would mean something else; saved modules record it."""
        ...

    @property
    def real_features(self) -> tuple[RealFeature, ...]:
        """The state's features, in the order :meth:`feature_values` gives them."""
        ...

    def reset(self, seed: Seed = None, *, avoid: Sequence[Literal] | None = None) -> ObsT:
        """Start a trial; with ``avoid``, only from states where that condition does not hold."""
        ...

    def step(self, action: int) -> ObsT:
        """Apply primitive action ``action``; returns the new observation."""
        ...

    def feature_values(self, observation: ObsT) -> np.ndarray:
        """The observation's feature values (float64, one per :attr:`real_features`)."""
        ...

    def atoms(self, observation: ObsT) -> frozenset[Atom]:
        """The dynamic ground atoms that hold in this very observation: the high-level state."""
        ...


# -- what an environment offers beyond Env, declared in its type ------------------------------


@runtime_checkable
class Episodic(Protocol):
    """A world whose episodes end on their own (Gymnasium's terminated / truncated).

    The trial loop stops a trial where the world's episode ended (reported as capped).
    """

    terminated: bool
    """Whether the last step ended the episode in a terminal state (not by a time limit)."""

    @property
    def episode_over(self) -> bool:
        """Whether the last step ended the episode, terminated or truncated."""
        ...


@runtime_checkable
class SettableState(Protocol):
    """A tabular world that can be put in a given state (fixed starts, greedy runs, tests)."""

    def set_state(self, state: int) -> object:
        """Put the world in ``state``; returns the observation there."""
        ...


@runtime_checkable
class SamplesStarts(Protocol):
    """A world that draws many trial starts at once, exactly as that many ``reset`` calls would."""

    def sample_starts(
        self, rng: np.random.Generator, n: int, avoid: Sequence[Literal] | None = None
    ) -> Sequence[int]:
        """The state indices of ``n`` consecutive ``reset(rng, avoid=avoid)`` calls."""
        ...


@runtime_checkable
class IndexesHighLevel(Protocol):
    """A tabular world that groups its states by high-level state (built once, shared)."""

    def high_level_index(self) -> tuple[Sequence[int], Sequence[frozenset[Atom]]]:
        """``(which, distinct)``: state ``s`` has the atoms ``distinct[which[s]]``."""
        ...


@runtime_checkable
class KnowsDistances(Protocol):
    """A tabular world that knows its shortest distances: the optimum greedy paths are measured by."""

    def distances_to(self, targets: Iterable[int]) -> list[int]:
        """Fewest actions from every state to any target (0 on one, −1 if unreachable)."""
        ...


@runtime_checkable
class TextPicture(Protocol):
    """A world that draws itself, and a path through it, as text (``rltops run``)."""

    def render(self, path: Sequence[int] = ()) -> str:
        """The picture, with ``path`` (a sequence of states) drawn on it."""
        ...


_OFFERS: dict[tuple[type, type], bool] = {}


def _offers(env: object, capability: type) -> bool:
    """``isinstance(env, capability)`` for the protocols above, decided once per class.

    A protocol check inspects every member (about 0.1 ms); executors ask at
    every start, so the answer is kept per (class, protocol).  An environment
    class offers a capability for all its instances or for none.
    """
    key = (type(env), capability)
    found = _OFFERS.get(key)
    if found is None:
        found = _OFFERS[key] = isinstance(env, capability)
    return found


def is_tabular(env: object) -> TypeGuard[TabularEnv[Any]]:
    """Whether ``env`` is a :class:`TabularEnv` (cached per class)."""
    return _offers(env, TabularEnv)


def is_continuous(env: object) -> TypeGuard[ContinuousEnv[Any]]:
    """Whether ``env`` is a :class:`ContinuousEnv` (cached per class)."""
    return _offers(env, ContinuousEnv)


def is_episodic(env: object) -> TypeGuard[Episodic]:
    """Whether ``env`` is :class:`Episodic` (cached per class)."""
    return _offers(env, Episodic)


def samples_starts(env: object) -> TypeGuard[SamplesStarts]:
    """Whether ``env`` offers :class:`SamplesStarts` (cached per class)."""
    return _offers(env, SamplesStarts)


def indexes_high_level(env: object) -> TypeGuard[IndexesHighLevel]:
    """Whether ``env`` offers :class:`IndexesHighLevel` (cached per class)."""
    return _offers(env, IndexesHighLevel)


def knows_distances(env: object) -> TypeGuard[KnowsDistances]:
    """Whether ``env`` offers :class:`KnowsDistances` (cached per class)."""
    return _offers(env, KnowsDistances)


def describes_features(env: object) -> TypeGuard[DescribesFeatures]:
    """Whether ``env`` offers :class:`~rltops.envs.features.DescribesFeatures` (cached per class)."""
    return _offers(env, DescribesFeatures)


def settable(env: object) -> TypeGuard[SettableState]:
    """Whether ``env`` offers :class:`SettableState` (cached per class)."""
    return _offers(env, SettableState)


def bfs_distances(
    next_state: Sequence[int],
    n_actions: int,
    targets: Iterable[int],
    *,
    terminal: Sequence[bool] | None = None,
) -> list[int]:
    """Fewest actions from every state to any target (0 on a target, -1 if unreachable).

    Paths do not go on from a ``terminal`` state (the episode ends there).
    """
    n = len(next_state) // n_actions
    preds: list[list[int]] = [[] for _ in range(n)]
    for s in range(n):
        if terminal is not None and terminal[s]:
            continue
        for a in range(n_actions):
            t = next_state[s * n_actions + a]
            if t != s:
                preds[t].append(s)
    dist = [-1] * n
    queue: deque[int] = deque()
    for t in targets:
        if dist[t] != 0:
            dist[t] = 0
            queue.append(t)
    while queue:
        t = queue.popleft()
        for s in preds[t]:
            if dist[s] < 0:
                dist[s] = dist[t] + 1
                queue.append(s)
    return dist


MAX_REACH_STATES = 2_000_000
""":func:`goal_reach` answers only for worlds of at most this many states (a BFS over each)."""


def goal_reach(
    env: object, condition: Sequence[Literal], facts: frozenset[Atom] = frozenset()
) -> tuple[int, int, int] | None:
    """How a tabular world that knows its distances serves a goal: ``(states where it holds,
    start states, start states that cannot reach one of them)``; None where the world cannot
    say (not tabular, no distances, or more than :data:`MAX_REACH_STATES` states).

    ``check --env`` reads it against the domain: a layout whose goal room is sealed off (no
    start reaches it) would cap every trial at the step cap."""
    if not knows_distances(env):
        return None
    distances_to = env.distances_to
    if not is_tabular(env) or env.n_states > MAX_REACH_STATES:
        return None
    goal = [s for s in range(env.n_states) if condition_holds(condition, env.state_atoms(s), facts)]
    if not goal:
        return 0, 0, 0
    starts = env.start_states(avoid=condition)
    distances = distances_to(goal)
    return len(goal), len(starts), sum(1 for s in starts if distances[s] < 0)
