"""The Q-module of one RL-TOP: a Q table, its identity, and ε-greedy action choice.

The table is a float64 numpy array.  While a plan executor runs, the table is
a view into the executor's flat Q buffer (:meth:`QModule.adopt`), so what the
trial loop learns is the module's table without a copy.  The module's own
ε-greedy choice (:meth:`QModule.act`) is for code outside the executor: the
trial loop draws its numbers from the run's one stream.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rltops.errors import UsageError
from rltops.model import Environment, Top, format_condition

__all__ = [
    "DEFAULT_BETA",
    "DEFAULT_EPSILON",
    "DEFAULT_GAMMA",
    "ModuleSignature",
    "QModule",
    "StateSpace",
    "environment_text",
]

DEFAULT_BETA = 0.1
"""The paper's learning rate β."""
DEFAULT_GAMMA = 0.9
"""The paper's discount factor γ."""
DEFAULT_EPSILON = 0.1
"""The paper's ε for ε-greedy exploration (Thrun, 1992)."""

_BLOCK = 2048


class StateSpace(Protocol):
    """What a signature needs to know of an environment (any :class:`rltops.envs.Env` fits)."""

    @property
    def n_states(self) -> int:
        """Rows a module's table needs."""
        ...

    @property
    def actions(self) -> tuple[str, ...]:
        """Names of the actions, the table's columns."""
        ...

    @property
    def state_space_id(self) -> str:
        """What a saved module must match to be re-used in this space."""
        ...


def environment_text(binding: Environment | None) -> str:
    """``gridworld(layout = "five_rooms")``: how the binding reads in a ``.tops`` file."""
    if binding is None:
        return "none"
    args = ", ".join(
        f"{k} = {json.dumps(v) if isinstance(v, str) else v}" for k, v in binding.params
    )
    return f"{binding.name}({args})"


@dataclass(frozen=True)
class ModuleSignature:
    """What a saved Q-module was learnt for; a module is re-usable only where this matches.

    ``top``/``pre``/``post`` identify the behaviour, ``state_space``/``n_states``/
    ``actions`` the meaning of the table's rows and columns.  ``environment`` is
    informational: the same layout named two ways is the same state space.
    """

    top: str
    pre: str
    post: str
    environment: str
    state_space: str
    n_states: int
    actions: tuple[str, ...]
    features: tuple[str, ...] = ()
    """The features the module's rows are indexed by (``sees``); () = the whole state."""
    tiling: str = ""
    """A linear module's tile coding (:meth:`rltops.learning.tiles.TileCoding.describe`): its
    rows are then weights, ``n_states`` of them per action; "" for a table."""
    network: str = ""
    """A neural module's network and observation encoder (:mod:`rltops.exec.neural`): its
    values are then a :class:`~rltops.learning.netmodule.NetModule`'s parameters; "" else."""

    @classmethod
    def for_top(
        cls,
        top: Top,
        binding: Environment | None,
        space: StateSpace,
        *,
        n_states: int | None = None,
    ) -> ModuleSignature:
        """The signature of a ground TOP's module in a given environment (``n_states``: the
        rows of a module that sees only ``top.sees``)."""
        return cls(
            top=top.name,
            pre=format_condition(top.pre),
            post=format_condition(top.post),
            environment=environment_text(binding),
            state_space=space.state_space_id,
            n_states=space.n_states if n_states is None else n_states,
            actions=tuple(space.actions),
            features=tuple(top.sees),
        )

    @property
    def n_actions(self) -> int:
        """Columns of the module's table."""
        return len(self.actions)

    def behaviour(self) -> str:
        """The behaviour learnt, as text: what a library mismatch message compares."""
        return f"pre-image {self.pre}, post-condition {self.post}"

    def space(self) -> str:
        """The state and action space, as text: what a library mismatch message compares."""
        acts = ", ".join(self.actions)
        seen = f" seeing {', '.join(self.features)}" if self.features else ""
        if self.network:
            return (
                f"{self.environment} [{self.state_space}] through {self.network}, "
                f"x {self.n_actions} actions ({acts})"
            )
        if self.tiling:
            return (
                f"{self.environment} [{self.state_space}]{seen}, tiled by {self.tiling}, "
                f"x {self.n_actions} actions ({acts})"
            )
        return (
            f"{self.environment} [{self.state_space}] with {self.n_states} states{seen} "
            f"x {self.n_actions} actions ({acts})"
        )

    def sees(self) -> str:
        """The features the module sees, as text."""
        return ", ".join(self.features) if self.features else "the whole state"


def _generator(rng: np.random.Generator | int | None) -> np.random.Generator:
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


class QModule:
    """A Q table ``n_states × n_actions`` (zero unless given) with ε-greedy control.

    ``q[s, a]`` is Q(s, a); learners and the trial loop update it in place
    (see :meth:`adopt` for how an executor shares it).
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        *,
        signature: ModuleSignature | None = None,
        q: np.ndarray | Sequence[Sequence[float]] | None = None,
        epsilon: float = DEFAULT_EPSILON,
        rng: np.random.Generator | int | None = None,
        name: str | None = None,
    ) -> None:
        if n_states < 1 or n_actions < 1:
            raise UsageError(
                f"a Q-module needs at least one state and one action, not {n_states}x{n_actions}"
            )
        if signature is not None and (
            signature.n_states != n_states or signature.n_actions != n_actions
        ):
            raise UsageError(
                f"Q-module {signature.top}: signature is {signature.n_states}x"
                f"{signature.n_actions}, table is {n_states}x{n_actions}"
            )
        self.n_states = n_states
        self.n_actions = n_actions
        self.signature = signature
        self.name = name if name is not None else (signature.top if signature else "")
        self.q: np.ndarray = np.zeros((n_states, n_actions), dtype=np.float64)
        if q is not None:
            self.load_array(np.asarray(q, dtype=np.float64))
        self.learner: dict[str, str | float | bool] = {}
        self._epsilon = 0.0
        self._scale = 0.0
        self._inv = 1.0
        self.epsilon = epsilon
        # the generator is made (and its first block drawn) when the module first draws:
        # modules a plan executor runs never do
        self._seed = rng
        self._rng: np.random.Generator | None = None
        self._next_u: Callable[[], float] = iter(()).__next__

    @classmethod
    def for_signature(
        cls,
        signature: ModuleSignature,
        *,
        q: np.ndarray | None = None,
        epsilon: float = DEFAULT_EPSILON,
        rng: np.random.Generator | int | None = None,
    ) -> QModule:
        """A module shaped by ``signature`` (its states and actions)."""
        return cls(
            signature.n_states,
            signature.n_actions,
            signature=signature,
            q=q,
            epsilon=epsilon,
            rng=rng,
        )

    # -- exploration --------------------------------------------------------------

    @property
    def epsilon(self) -> float:
        """The exploration rate ε of :meth:`act`."""
        return self._epsilon

    @epsilon.setter
    def epsilon(self, value: float) -> None:
        """Set ε, in [0, 1]; the sampling constants :meth:`act` uses follow."""
        if not 0.0 <= value <= 1.0:
            raise UsageError(f"epsilon must be in [0, 1], not {value}")
        self._epsilon = float(value)
        self._scale = self.n_actions / value if value > 0 else 0.0
        self._inv = 1.0 / (1.0 - value) if value < 1 else 0.0

    def reseed(self, rng: np.random.Generator | int | None) -> None:
        """Use a new generator from now on (drops the numbers already drawn)."""
        self._seed = rng
        self._rng = None
        self._next_u = iter(()).__next__

    def _refill(self) -> None:
        if self._rng is None:
            self._rng = _generator(self._seed)
        self._next_u = iter(self._rng.random(_BLOCK).tolist()).__next__

    def uniform(self) -> float:
        """The next number in [0, 1) of this module's stream."""
        try:
            return self._next_u()
        except StopIteration:
            self._refill()
            return self._next_u()

    def act(self, s: int) -> int:
        """ε-greedy: a uniformly random action with probability ε, else a greedy one.

        One number per step decides everything: ``u < ε`` explores and ``u / ε``
        is then uniform, so it picks the action; otherwise ``(u − ε) / (1 − ε)``
        is uniform and breaks ties among the greedy actions.
        """
        try:
            u = self._next_u()
        except StopIteration:
            self._refill()
            u = self._next_u()
        eps = self._epsilon
        if u < eps:
            a = int(u * self._scale)
            return a if a < self.n_actions else self.n_actions - 1
        row: list[float] = self.q[s].tolist()
        m = max(row)
        c = row.count(m)
        if c == 1:
            return row.index(m)
        i = int((u - eps) * self._inv * c)
        if i >= c:
            i = c - 1
        if c == self.n_actions:
            return i
        return [j for j, v in enumerate(row) if v == m][i]

    def greedy(self, s: int) -> int:
        """A greedy action, ties broken at random by the module's generator."""
        row: list[float] = self.q[s].tolist()
        m = max(row)
        if row.count(m) == 1:
            return row.index(m)
        ties = [i for i, v in enumerate(row) if v == m]
        return ties[int(self.uniform() * len(ties))]

    def greedy_actions(self, s: int) -> list[int]:
        """Every action of the argmax at ``s``."""
        row: list[float] = self.q[s].tolist()
        m = max(row)
        return [i for i, v in enumerate(row) if v == m]

    def is_greedy(self, s: int, a: int) -> bool:
        """Whether ``a`` is in the argmax set at ``s`` (ties count as greedy)."""
        row: list[float] = self.q[s].tolist()
        return row[a] >= max(row)

    def value(self, s: int) -> float:
        """max_a Q(s, a)."""
        return float(max(self.q[s].tolist()))

    # -- tables -------------------------------------------------------------------

    def to_array(self) -> np.ndarray:
        """A float64 copy of the table, ``shape == (n_states, n_actions)``."""
        return np.array(self.q, dtype=np.float64, copy=True)

    def load_array(self, array: np.ndarray) -> None:
        """Overwrite the table in place (the array keeps its identity, so learners stay attached)."""
        if array.shape != (self.n_states, self.n_actions):
            raise UsageError(
                f"Q-module {self.name or '(unnamed)'}: table of shape {array.shape} does not fit "
                f"{self.n_states} states x {self.n_actions} actions"
            )
        if not np.all(np.isfinite(array)):
            raise UsageError(f"Q-module {self.name or '(unnamed)'}: table has NaN or infinity")
        self.q[...] = array

    def adopt(self, view: np.ndarray) -> None:
        """Keep the table in ``view`` from now on (its values copied there): how an executor's
        flat buffer and a learner share the module's table without copies."""
        if view.shape != (self.n_states, self.n_actions):
            raise UsageError(
                f"Q-module {self.name or '(unnamed)'}: a view of shape {view.shape} cannot hold "
                f"{self.n_states} states x {self.n_actions} actions"
            )
        if view is not self.q:
            view[...] = self.q
            self.q = view

    def copy(self, *, rng: np.random.Generator | int | None = None) -> QModule:
        """An independent module with the same table and signature (its own generator)."""
        other = QModule(
            self.n_states,
            self.n_actions,
            signature=self.signature,
            q=self.to_array(),
            epsilon=self._epsilon,
            rng=rng,
            name=self.name,
        )
        other.learner = dict(self.learner)
        return other

    def __repr__(self) -> str:
        return f"QModule({self.name or '(unnamed)'}: {self.n_states}x{self.n_actions})"
