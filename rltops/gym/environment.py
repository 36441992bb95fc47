"""Any Gymnasium environment as an rltops environment: ``environment gymnasium(id = "Taxi-v4", …)``.

:class:`GymnasiumEnv` adapts a ``gymnasium.Env`` with a ``Discrete`` action
space to the :class:`rltops.envs.Env` protocol:

* **state** — a ``Discrete(n, start)`` observation ``o`` *is* the tabular state
  ``o - start``; a 1-D ``Box`` observation is mapped to the cell of a
  :class:`~rltops.gym.discretise.UniformDiscretiser`;
* **high-level state** — a labeller (see :mod:`rltops.gym.labelling`) is
  called once per state, with the discrete observation or the cell's centre,
  and its atoms are kept per state index: the high-level state is a function
  of the state index by construction, as the executor's per-state caches need;
* **episodes** — ``reset`` re-seeds the Gymnasium environment from the run's
  generator (``reset(seed=…)``) and, given ``avoid`` (the goal), resets again
  until the start is outside it.  After a step that Gymnasium reports as
  ``terminated`` or ``truncated``, :attr:`GymnasiumEnv.episode_over` is true
  and the plan executor ends the trial there; unless the goal holds, the trial
  is reported as capped (a truncation is a step cap, never a success).

:class:`TabularGymnasiumEnv` (``tabular = true``) is also a
:class:`~rltops.envs.TabularEnv`, for deterministic environments that publish
their transition table as ``P[s][a] = [(1.0, s', reward, terminated)]``
(Gymnasium's toy-text family: Taxi, FrozenLake, CliffWalking): executors then
run on the table (Gymnasium's own dynamics, without its time limit) and
greedy evaluation against BFS distances works.

:class:`ObservedGymnasiumEnv` (``neural = true``) hands the raw observations of any space
(images, ``Dict``, ``Tuple``, ``MultiDiscrete``, Box of any shape) to the neural engine
(``--learner dqn``, docs/deep.md); its labeller sees every raw observation, or, marked
``sees_environment = True``, the observation and Gymnasium's unwrapped environment (for
labels that need more than the agent sees).  Tables and tile codings refuse such a world.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from rltops.envs.base import (
    Episodic,
    KnowsDistances,
    Seed,
    SettableState,
    bfs_distances,
    condition_holds,
)
from rltops.envs.binding import binding_error
from rltops.envs.features import (
    TILING_KEYS,
    Feature,
    RealFeature,
    mixed_radix_table,
    parse_features,
)
from rltops.errors import RltopsError, UsageError
from rltops.gym.discretise import UniformDiscretiser
from rltops.gym.labelling import (
    AtomReader,
    Labeller,
    import_labeller,
    labeller_items,
    parse_label_table,
    require_allowed,
)
from rltops.model import Atom, Domain, Environment, EnvValue, Literal

__all__ = [
    "EAGER_LABELS",
    "KNOWN_ACTIONS",
    "KNOWN_REAL_FEATURES",
    "MAX_RESETS",
    "RESERVED_KEYS",
    "ContinuousGymnasiumEnv",
    "GymnasiumEnv",
    "ObservedGymnasiumEnv",
    "TabularGymnasiumEnv",
    "bfs_distances",
    "from_binding",
    "make_failed",
]

EAGER_LABELS = 100_000
"""Discrete spaces up to this size are labelled in full when built from a ``.tops`` file."""

MAX_RESETS = 10_000
"""Resets tried to find a start outside ``avoid`` before giving up."""

KNOWN_ACTIONS: dict[str, tuple[str, ...]] = {
    "Taxi": ("south", "north", "east", "west", "pickup", "dropoff"),
    "FrozenLake": ("left", "down", "right", "up"),
    "FrozenLake8x8": ("left", "down", "right", "up"),
    "CliffWalking": ("up", "right", "down", "left"),
    "CliffWalkingSlippery": ("up", "right", "down", "left"),
    "CartPole": ("left", "right"),
    "MountainCar": ("left", "none", "right"),
}
"""Action names by Gymnasium environment name (the id without namespace and version)."""

KNOWN_FEATURES: dict[str, str] = {"Taxi": "taxi_row:5, taxi_col:5, passenger:5, destination:4"}
"""Named features by Gymnasium environment name, when the environment line gives none (grid
worlds with ``nrow``/``ncol`` get ``row`` and ``col`` from their own map)."""

RESERVED_KEYS = (
    "id",
    "labeller",
    "labels",
    "actions",
    "bins",
    "low",
    "high",
    "tabular",
    "max_episode_steps",
    "features",
    "continuous",
    "neural",
    *sorted(TILING_KEYS),
)
"""``environment gymnasium(…)`` keys rltops reads; every other key goes to ``gymnasium.make``."""


class _Where:
    """Where a labeller was called, as text only when a message is written (an observation's
    repr costs more than most labellers)."""

    def __init__(self, name: object, observation: Any, at: str | None) -> None:
        self.name, self.observation, self.at = name, observation, at

    def __str__(self) -> str:
        at = self.at if self.at is not None else f"at {self.observation!r}"
        return f"labeller {self.name!r} {at}"


def _spec_name(env: gymnasium.Env[Any, Any]) -> str:
    spec = env.spec
    return spec.name if spec is not None else type(env.unwrapped).__name__


class GymnasiumEnv(Episodic):
    """A Gymnasium environment seen through a labeller: an :class:`rltops.envs.Env`.

    ``labeller`` gets the discrete observation (``Discrete`` spaces) or the
    centre of its cell (``Box`` spaces, with ``discretiser``) and returns the
    atoms that hold; with a ``domain`` atom text is accepted and every atom is
    checked against its predicates.  ``predicates``: what the labeller
    evaluates (default: its ``predicates`` attribute, else the domain's dynamic
    predicates).  ``actions`` names the actions (default: :data:`KNOWN_ACTIONS`
    or ``a0, a1, …``).
    """

    def __init__(
        self,
        env: gymnasium.Env[Any, Any],
        labeller: Labeller,
        *,
        domain: Domain | None = None,
        predicates: Iterable[str] | None = None,
        actions: Sequence[str] | None = None,
        discretiser: UniformDiscretiser | None = None,
        space_id: str | None = None,
        raw: bool = False,
    ) -> None:
        """``raw``: a ``Box`` space is not discretised; the labeller sees every observation
        (:class:`ContinuousGymnasiumEnv`)."""
        self.env = env
        self.labeller = labeller
        self.domain = domain
        self._reader = AtomReader(domain) if domain is not None else None
        self._facts = domain.facts if domain is not None else frozenset()
        act = env.action_space
        if not isinstance(act, spaces.Discrete):
            raise UsageError(
                f"{_spec_name(env)}: action space {act} is not Discrete; rltops needs "
                "finitely many primitive actions"
            )
        self._a0 = int(act.start)
        n_actions = int(act.n)
        if actions is None:
            known = KNOWN_ACTIONS.get(_spec_name(env))
            actions = known if known is not None and len(known) == n_actions else None
        if actions is None:
            actions = tuple(f"a{i}" for i in range(n_actions))
        if len(actions) != n_actions or len(set(actions)) != n_actions:
            raise UsageError(
                f"{_spec_name(env)} has {n_actions} actions; "
                f"{len(actions)} names given ({', '.join(actions)}), which must differ"
            )
        self._actions = tuple(actions)
        obs = env.observation_space
        self._box = isinstance(obs, spaces.Box)
        """Real-valued observations: each one is checked for NaN and ±inf as it arrives."""
        self.discretiser: UniformDiscretiser | None = None
        if raw and not isinstance(obs, spaces.Box):  # the neural engine's: any space
            self._first = 0
            self._n = 0
        elif isinstance(obs, spaces.Discrete):
            if discretiser is not None:
                raise UsageError("a Discrete observation space needs no discretiser")
            self._first = int(obs.start)
            self._n = int(obs.n)
        elif isinstance(obs, spaces.Box):
            if len(obs.shape) != 1:
                raise UsageError(
                    f"{_spec_name(env)}: Box observations of shape {obs.shape} are not "
                    "supported (1-D only)"
                )
            if raw:
                self._first = 0
                self._n = 0
            elif discretiser is None:
                raise UsageError(f"{_spec_name(env)}: a Box observation space needs a discretiser")
            elif discretiser.dims != obs.shape[0]:
                raise UsageError(
                    f"discretiser has {discretiser.dims} dimensions, "
                    f"the observations {obs.shape[0]}"
                )
            else:
                self.discretiser = discretiser
                self._first = 0
                self._n = discretiser.n_cells
        else:
            raise UsageError(
                f"{_spec_name(env)}: observation space {obs} is not supported "
                "(Discrete, or a 1-D Box with a discretiser)"
            )
        if predicates is None:
            predicates = getattr(labeller, "predicates", None)
        if predicates is None:
            if domain is None:
                raise UsageError("give the predicates the labeller evaluates (or a domain)")
            predicates = [p.name for p in domain.predicates if not p.static]
        self._predicates = frozenset(predicates)
        if space_id is None:
            desc = f"{obs}|{self.discretiser.fingerprint if self.discretiser else ''}"
            space_id = (
                f"gymnasium/{_spec_name(env)}/{hashlib.sha256(desc.encode()).hexdigest()[:12]}"
            )
        self._space_id = space_id
        self._labels: list[frozenset[Atom] | None] = [None] * self._n
        self._features: tuple[Feature, ...] = ()
        self._rng = np.random.default_rng()
        self._started = False
        self.terminated = False
        self.truncated = False
        self.steps = 0
        self.last_reward: float = 0.0
        self.episode_return: float = 0.0
        """The sum of Gymnasium's own rewards since the last reset (rltops never learns from it:
        it measures against learners that do, such as MAXQ on Taxi)."""

    # -- named features (what a TOP may see) --------------------------------------------------

    def name_features(self, features: Sequence[Feature]) -> None:
        """Name the state's features: a ``Discrete`` state as mixed-radix digits of the given
        sizes (most significant first, as Taxi numbers its states), a ``Box`` cell by its bin
        in each dimension (sizes from the bins)."""
        feats = tuple(features)
        if self.discretiser is not None:
            bins = self.discretiser.bins
            if len(feats) != len(bins):
                raise UsageError(
                    f"features: {len(feats)} names for {len(bins)} observation dimensions"
                )
            for f, b in zip(feats, bins, strict=True):
                if f.size not in (0, b):
                    raise UsageError(f"features: {f.name} has {b} bins, not {f.size}")
            feats = tuple(Feature(f.name, b) for f, b in zip(feats, bins, strict=True))
        else:
            missing = [f.name for f in feats if f.size == 0]
            if missing:
                raise UsageError(
                    f"features: give the number of values of {', '.join(missing)} "
                    '(e.g. "taxi_row:5, taxi_col:5")'
                )
            mixed_radix_table([f.size for f in feats], self._n)  # the sizes must fit
        self._features = feats

    @property
    def features(self) -> tuple[Feature, ...]:
        """The named features (none unless given: ``features = "…"`` on the environment line)."""
        return self._features

    def feature_table(self) -> np.ndarray:
        """Every state's value of every feature."""
        return mixed_radix_table([f.size for f in self._features], self._n)

    # -- the Env protocol ---------------------------------------------------------------------

    @property
    def actions(self) -> tuple[str, ...]:
        """Names of the wrapped environment's discrete actions."""
        return self._actions

    @property
    def n_states(self) -> int:
        """Discrete observations, or discretiser cells for a continuous space."""
        return self._n

    @property
    def predicates(self) -> frozenset[str]:
        """The dynamic predicates the labeller reports atoms of."""
        return self._predicates

    @property
    def state_space_id(self) -> str:
        """The environment's name and a hash of its space and discretiser (unless given)."""
        return self._space_id

    @property
    def episode_over(self) -> bool:
        """Whether the last step ended Gymnasium's episode (terminated or truncated)."""
        return self.terminated or self.truncated

    def reset(self, seed: Seed = None, *, avoid: Sequence[Literal] | None = None) -> Any:
        """Reset Gymnasium's environment (seeded from our generator) until ``avoid`` does not hold."""
        if seed is not None:
            self._rng = (
                seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
            )
        for _ in range(MAX_RESETS):
            obs, _info = self.env.reset(seed=int(self._rng.integers(2**63 - 1)))
            self._started = True
            self.terminated = self.truncated = False
            self.steps = 0
            self.episode_return = 0.0
            if self._box:
                self._check_finite(obs)
            if avoid is None or not condition_holds(avoid, self.atoms(obs), self._facts):
                return obs
        text = " and ".join(map(str, avoid or ())) or "true"
        raise UsageError(
            f"{_spec_name(self.env)}: {text} held at every one of {MAX_RESETS:,} resets; "
            "no start outside it"
        )

    def step(self, action: int) -> Any:
        """Step Gymnasium's environment; refused before reset and after the episode ended."""
        if not self._started:
            raise UsageError(f"{_spec_name(self.env)}: call reset before step")
        if self.terminated or self.truncated:
            how = "terminated" if self.terminated else "truncated"
            raise UsageError(
                f"{_spec_name(self.env)}: the episode {how} after {self.steps} steps; reset first"
            )
        obs, reward, terminated, truncated, _info = self.env.step(self._a0 + action)
        self.steps += 1
        self.last_reward = float(reward)
        self.episode_return += self.last_reward
        self.terminated = bool(terminated)
        self.truncated = bool(truncated) and not self.terminated
        if self._box:
            self._check_finite(obs)
        return obs

    def _check_finite(self, observation: Any) -> None:
        """Refuse a NaN or infinite observation value at the step that produced it, naming the
        feature: a tile coding cannot place it and a grid would put it in an arbitrary cell.
        One sum per observation (NaN and ±inf carry through it) keeps the check cheap."""
        row = observation if isinstance(observation, np.ndarray) else np.asarray(observation)
        if math.isfinite(sum(row.tolist())):  # a Python sum of a short list: ~6× numpy's
            return
        x = np.asarray(observation, dtype=np.float64).reshape(-1)
        bad = np.flatnonzero(~np.isfinite(x))
        if not len(bad):  # finite values whose sum overflowed
            return
        i = int(bad[0])
        when = f"step {self.steps}" if self.steps else "reset"
        raise RltopsError(
            f"{_spec_name(self.env)}: the observation at {when} of the episode has "
            f"{self.dimension_name(i)} = {x[i]}: every feature must be a finite number "
            "(the world produced it: check its dynamics or its wrapper)"
        )

    def dimension_name(self, i: int) -> str:
        """What observation dimension ``i`` is called in messages: its feature's name, a
        known world's name for it, else ``dimension i``."""
        if i < len(self._features):
            return self._features[i].name
        known = KNOWN_REAL_FEATURES.get(_spec_name(self.env).split("-")[0], ())
        return known[i] if i < len(known) else f"dimension {i}"

    def state_index(self, observation: Any) -> int:
        """The state index of an observation (its cell, or its offset in the space)."""
        if self.discretiser is not None:
            return self.discretiser.cell(observation)
        s = int(observation) - self._first
        if not 0 <= s < self._n:
            raise UsageError(f"observation {observation!r} is outside the observation space")
        return s

    def atoms(self, observation: Any) -> frozenset[Atom]:
        """The labeller's atoms for the observation's state."""
        return self.state_atoms(self.state_index(observation))

    def state_atoms(self, state: int) -> frozenset[Atom]:
        """The labeller's atoms for a state index, computed once per state."""
        got = self._labels[state]
        if got is None:
            got = self._label(state)
            self._labels[state] = got
        return got

    def representative(self, state: int) -> Any:
        """What the labeller sees for a state: the observation value, or the cell's centre."""
        if self.discretiser is not None:
            return self.discretiser.centre(state)
        return state + self._first

    def _label(self, state: int) -> frozenset[Atom]:
        return self._labelled(self.representative(state), f"in state {state}")

    def _labelled(self, observation: Any, at: str | None = None) -> frozenset[Atom]:
        """The labeller's atoms for what it is shown, each checked; ``at`` says where, for the
        messages (default: the observation, written out only if a message needs it)."""
        name = getattr(self.labeller, "__name__", self.labeller)
        where = _Where(name, observation, at)
        try:
            out = self.labeller(observation)
        except RltopsError:
            raise
        except Exception as exc:
            raise UsageError(f"{where} failed: {type(exc).__name__}: {exc}") from exc
        if self._reader is not None:
            atoms = self._reader.atoms(out, where)
        else:
            items = tuple(labeller_items(out, where))
            if not all(isinstance(a, Atom) for a in items):
                raise UsageError(f"{where}: without a domain a labeller must return Atoms")
            atoms = frozenset(a for a in items if isinstance(a, Atom))
        stray = sorted(str(a) for a in atoms if a.predicate not in self._predicates)
        if stray:
            raise UsageError(
                f"{where} reported {', '.join(stray)}, outside the predicates it evaluates "
                f"({', '.join(sorted(self._predicates))})"
            )
        return atoms

    def rgb_frame(self, observation: Any = None) -> Any:
        """Gymnasium's own picture of the world's current state (``render()``), what
        ``--video`` films: the environment must have been made with ``render_mode="rgb_array"``."""
        mode = getattr(self.env, "render_mode", None)
        if mode != "rgb_array":
            raise UsageError(
                f"{_spec_name(self.env)} was made with render_mode={mode!r}, not 'rgb_array': "
                "it draws no frames"
            )
        return self.env.render()

    def close(self) -> None:
        """Close the wrapped Gymnasium environment."""
        self.env.close()

    def __repr__(self) -> str:
        kind = f"{self._n} states" if self.discretiser is None else repr(self.discretiser)
        return f"{type(self).__name__}({_spec_name(self.env)}: {kind}, actions {self._actions})"


KNOWN_REAL_FEATURES: dict[str, tuple[str, ...]] = {
    "MountainCar": ("position", "velocity"),
    "CartPole": ("cart_position", "cart_velocity", "pole_angle", "pole_velocity"),
    "Acrobot": ("cos1", "sin1", "cos2", "sin2", "velocity1", "velocity2"),
}
"""Names of a continuous Gymnasium world's observation dimensions, when the line gives none."""


class ContinuousGymnasiumEnv(GymnasiumEnv):
    """A Gymnasium world with a 1-D ``Box`` observation, not discretised: a
    :class:`~rltops.envs.base.ContinuousEnv`.

    The labeller is called on every actual observation (nothing is cached per
    cell); the features are the observation's dimensions, named and given the
    ranges tile coding covers (``low``/``high``, default the space's bounds,
    which must then be finite).
    """

    def __init__(
        self,
        env: gymnasium.Env[Any, Any],
        labeller: Labeller,
        *,
        features: Sequence[RealFeature],
        domain: Domain | None = None,
        predicates: Iterable[str] | None = None,
        actions: Sequence[str] | None = None,
        space_id: str | None = None,
    ) -> None:
        super().__init__(
            env,
            labeller,
            domain=domain,
            predicates=predicates,
            actions=actions,
            space_id=space_id,
            raw=True,
        )
        obs = env.observation_space
        if not isinstance(obs, spaces.Box):
            raise UsageError(f"{_spec_name(env)}: a continuous world needs a Box observation space")
        if len(features) != obs.shape[0]:
            raise UsageError(f"features: {len(features)} for {obs.shape[0]} observation dimensions")
        self._real = tuple(features)

    @property
    def real_features(self) -> tuple[RealFeature, ...]:
        """The observation's dimensions, named, with the ranges tile coding covers."""
        return self._real

    def dimension_name(self, i: int) -> str:
        """The name of observation dimension ``i``: its feature's."""
        return self._real[i].name if i < len(self._real) else super().dimension_name(i)

    def feature_values(self, observation: Any) -> np.ndarray:
        """The observation as float64."""
        return np.asarray(observation, dtype=np.float64).reshape(-1)

    def atoms(self, observation: Any) -> frozenset[Atom]:
        """The labeller's atoms for this very observation (checked every call)."""
        return self._labelled(observation)

    def state_index(self, observation: Any) -> int:
        """A continuous world has no state indices."""
        raise UsageError(f"{_spec_name(self.env)} is continuous: it has no state indices")

    def __repr__(self) -> str:
        names = ", ".join(f.name for f in self._real)
        return f"ContinuousGymnasiumEnv({_spec_name(self.env)}: {names}; actions {self._actions})"


class ObservedGymnasiumEnv(GymnasiumEnv):
    """A Gymnasium world whose raw observations, of any space, go to neural modules
    (``neural = true``; docs/deep.md): the labeller is called on every observation.

    A labeller with the attribute ``sees_environment = True`` is called as
    ``labeller(observation, env)`` with Gymnasium's unwrapped environment, for worlds whose
    labels need more than the agent sees (a local view's position in the whole map).
    """

    needs_network = True
    """Only a neural module reads these observations (the factory refuses other learners)."""

    def __init__(
        self,
        env: gymnasium.Env[Any, Any],
        labeller: Labeller,
        *,
        domain: Domain | None = None,
        predicates: Iterable[str] | None = None,
        actions: Sequence[str] | None = None,
        space_id: str | None = None,
    ) -> None:
        if getattr(labeller, "sees_environment", False):
            inner, unwrapped = labeller, env.unwrapped

            def with_env(observation: Any) -> Any:
                return inner(observation, unwrapped)  # type: ignore[call-arg]

            with_env.__name__ = getattr(inner, "__name__", "labeller")
            with_env.predicates = getattr(inner, "predicates", None)  # type: ignore[attr-defined]
            labeller = with_env
        super().__init__(
            env, labeller, domain=domain, predicates=predicates, actions=actions,
            space_id=space_id, raw=True,
        )  # fmt: skip

    @property
    def observation_space(self) -> Any:
        """Gymnasium's observation space (what the neural engine's encoders read)."""
        return self.env.observation_space

    def atoms(self, observation: Any) -> frozenset[Atom]:
        """The labeller's atoms for this very observation (checked every call)."""
        return self._labelled(observation)

    def state_index(self, observation: Any) -> int:
        """Raw observations have no state indices."""
        raise UsageError(f"{_spec_name(self.env)} gives raw observations: it has no state indices")

    def __repr__(self) -> str:
        return f"ObservedGymnasiumEnv({_spec_name(self.env)}: {self.env.observation_space})"


class TabularGymnasiumEnv(GymnasiumEnv, SettableState, KnowsDistances):
    """A deterministic toy-text environment read from its table ``P``: also a ``TabularEnv``.

    ``next_state`` comes from ``env.unwrapped.P``; ``start_states`` is the
    support of ``initial_state_distrib`` (every state if it has none) minus
    ``avoid``.  Executors on the table bypass Gymnasium's ``step`` (and its time
    limit): an environment whose episodes can end elsewhere than at the goal
    (FrozenLake's holes) should be used without ``tabular``.
    """

    def __init__(self, env: gymnasium.Env[Any, Any], labeller: Labeller, **kwargs: Any) -> None:
        super().__init__(env, labeller, **kwargs)
        if self.discretiser is not None:
            raise UsageError("tabular = true needs a Discrete observation space")
        raw = env.unwrapped
        table = getattr(raw, "P", None)
        name = _spec_name(env)
        if not isinstance(table, Mapping):
            raise UsageError(
                f"{name} publishes no transition table P, so it cannot be tabular; "
                "leave tabular out to step it"
            )
        if getattr(raw, "fickle_passenger", False):
            raise UsageError(f"{name} with fickle_passenger changes state outside P: not tabular")
        n, m, first = self.n_states, len(self.actions), self._first
        nxt: list[int] = []
        self.terminal: list[bool] = [False] * n
        """Whether Gymnasium ends the episode on arriving in each state (from ``P``)."""
        for s in range(n):
            for a in range(m):
                try:
                    outcomes = table[s + first][a + self._a0]
                except (KeyError, IndexError, TypeError):
                    raise UsageError(f"{name}: P has no entry for state {s}, action {a}") from None
                targets = {int(o[1]) for o in outcomes if float(o[0]) > 0.0}
                if len(targets) != 1:
                    raise UsageError(
                        f"{name} is not deterministic (state {s + first}, action "
                        f"{self.actions[a]} leads to {sorted(targets)}): leave tabular out"
                    )
                t = targets.pop() - first
                nxt.append(t)
                if any(bool(o[3]) for o in outcomes):
                    self.terminal[t] = True
        self._next = tuple(nxt)
        dist = getattr(raw, "initial_state_distrib", None)
        if dist is None:
            self._support: tuple[int, ...] = tuple(range(n))
        else:
            probs = np.asarray(dist, dtype=np.float64).reshape(-1)
            self._support = tuple(int(s) - first for s in np.flatnonzero(probs > 0))
        self._starts: dict[tuple[Literal, ...] | None, tuple[int, ...]] = {}

    @property
    def next_state(self) -> tuple[int, ...]:
        """The successor table read from ``P``, for tabular executors."""
        return self._next

    def start_states(self, avoid: Sequence[Literal] | None = None) -> tuple[int, ...]:
        """States the initial distribution can draw where ``avoid`` does not hold."""
        key = None if avoid is None else tuple(avoid)
        got = self._starts.get(key)
        if got is None:
            got = tuple(
                s
                for s in self._support
                if key is None or not condition_holds(key, self.state_atoms(s), self._facts)
            )
            if not got:
                text = " and ".join(map(str, key or ())) or "true"
                raise UsageError(f"no start state of {_spec_name(self.env)} outside {text}")
            self._starts[key] = got
        return got

    def set_state(self, state: int) -> int:
        """Put Gymnasium's environment in ``state`` (toy-text environments keep it in ``s``)."""
        if not 0 <= state < self.n_states:
            raise UsageError(f"state {state} is not in range(0, {self.n_states})")
        if not self._started:
            self.reset()
        raw = self.env.unwrapped
        if not hasattr(raw, "s"):
            raise UsageError(f"{_spec_name(self.env)} keeps no state attribute s to set")
        raw.s = state + self._first
        self.terminated = self.truncated = False
        self.steps = 0
        return state + self._first

    def distances_to(self, targets: Iterable[int]) -> list[int]:
        """BFS over the transition table, never through a terminal state: the optimum."""
        return bfs_distances(self._next, len(self.actions), targets, terminal=self.terminal)


# -- the `environment gymnasium(...)` factory ------------------------------------------------------


def _floats(key: str, value: EnvValue) -> float | list[float]:
    if isinstance(value, bool):
        raise UsageError(f"{key} must be a number or a list of numbers in quotes, not {value}")
    if isinstance(value, int | float):
        return float(value)
    try:
        return [float(x) for x in value.split(",")]
    except ValueError:
        raise UsageError(
            f'{key} must be a number or numbers separated by commas ("-1, 0.5"), not {value!r}'
        ) from None


def _ints(key: str, value: EnvValue) -> int | list[int]:
    if isinstance(value, bool | float):
        raise UsageError(f"{key} must be a whole number or a list of them in quotes, not {value}")
    if isinstance(value, int):
        return value
    try:
        return [int(x) for x in value.split(",")]
    except ValueError:
        raise UsageError(
            f'{key} must be whole numbers separated by commas ("6, 6, 12"), not {value!r}'
        ) from None


def make_failed(env_id: str, params: dict[str, Any], exc: Exception) -> UsageError:
    """``gymnasium.make``'s own failure as one line naming the call, for the CLI to print."""
    args = ", ".join(f"{k}={v!r}" for k, v in params.items())
    return UsageError(
        f"gymnasium.make({env_id!r}{', ' if args else ''}{args}) failed: "
        f"{type(exc).__name__}: {exc}"
    )


def _make(env_id: str, max_steps: EnvValue | None, kwargs: dict[str, Any]) -> Any:
    if max_steps is None:
        return gymnasium.make(env_id, **kwargs)
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 0:
        raise UsageError(
            f"max_episode_steps must be a whole number (0: no time limit), not {max_steps!r}"
        )
    if max_steps > 0:
        return gymnasium.make(env_id, max_episode_steps=max_steps, **kwargs)
    spec = dataclasses.replace(gymnasium.spec(env_id), max_episode_steps=None)
    return gymnasium.make(spec, **kwargs)


def _known_features(env: gymnasium.Env[Any, Any]) -> str | None:
    """The features of a Gymnasium world rltops knows: Taxi's four; a grid world's row, col."""
    if not isinstance(env.observation_space, spaces.Discrete):
        return None
    known = KNOWN_FEATURES.get(_spec_name(env))
    if known is not None:
        return known
    raw = env.unwrapped
    nrow, ncol = getattr(raw, "nrow", None), getattr(raw, "ncol", None)
    shape = getattr(raw, "shape", None)
    if nrow is None and isinstance(shape, tuple) and len(shape) == 2:
        nrow, ncol = shape  # CliffWalking
    if isinstance(nrow, int) and isinstance(ncol, int) and nrow * ncol == env.observation_space.n:
        return f"row:{nrow}, col:{ncol}"
    return None


def _continuous(
    env: gymnasium.Env[Any, Any],
    env_id: str,
    params: dict[str, Any],
    domain: Domain,
    actions: tuple[str, ...] | None,
    labeller_spec: EnvValue | None,
    low_v: EnvValue | None,
    high_v: EnvValue | None,
    features_v: EnvValue | None,
) -> ContinuousGymnasiumEnv:
    """``continuous = true``: a Box world whose labeller sees every raw observation."""
    obs = env.observation_space
    if not isinstance(obs, spaces.Box) or len(obs.shape) != 1:
        raise UsageError(f"continuous = true needs a 1-D Box observation space, not {obs}")
    if not isinstance(labeller_spec, str):
        raise UsageError('labeller must be "module:function" in quotes')
    n = obs.shape[0]

    def per_dim(key: str, value: EnvValue | None, bound: np.ndarray) -> list[float]:
        got = _floats(key, value) if value is not None else bound.reshape(-1).astype(float).tolist()
        out = [got] * n if isinstance(got, float) else list(got)
        if len(out) != n:
            raise UsageError(f"{key}: {len(out)} values for {n} observation dimensions")
        return [float(v) for v in out]

    low = per_dim("low", low_v, np.asarray(obs.low))
    high = per_dim("high", high_v, np.asarray(obs.high))
    if features_v is not None:
        if not isinstance(features_v, str):
            raise UsageError('features must be names in quotes, "position, velocity"')
        names = [f.name for f in parse_features(features_v)]
    else:
        names = list(KNOWN_REAL_FEATURES.get(_spec_name(env), [f"x{i}" for i in range(n)]))
    if len(names) != n:
        raise UsageError(f"features: {len(names)} names for {n} observation dimensions")
    for name, lo, hi in zip(names, low, high, strict=True):
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise UsageError(
                f"{name}'s range [{lo}, {hi}] is not finite: give low and high for tile coding"
            )
    features = [RealFeature(name, lo, hi) for name, lo, hi in zip(names, low, high, strict=True)]
    labeller = import_labeller(labeller_spec)
    dims = ",".join(f"{f.name}[{f.low!r},{f.high!r}]" for f in features)
    desc = json.dumps(
        [env_id, sorted((k, v) for k, v in params.items()), str(obs), dims], default=str
    )
    space_id = f"gymnasium/{env_id}/continuous/{hashlib.sha256(desc.encode()).hexdigest()[:12]}"
    return ContinuousGymnasiumEnv(
        env, labeller, features=features, domain=domain, actions=actions, space_id=space_id
    )


def _observed(
    env: gymnasium.Env[Any, Any],
    env_id: str,
    params: dict[str, Any],
    domain: Domain,
    actions: tuple[str, ...] | None,
    labeller_spec: EnvValue | None,
) -> ObservedGymnasiumEnv:
    """``neural = true``: raw observations of any space, labelled on every one."""
    if not isinstance(labeller_spec, str):
        raise UsageError('labeller must be "module:function" in quotes')
    labeller = import_labeller(labeller_spec)
    obs = env.observation_space
    desc = json.dumps([env_id, sorted((k, v) for k, v in params.items()), str(obs)], default=str)
    space_id = f"gymnasium/{env_id}/raw/{hashlib.sha256(desc.encode()).hexdigest()[:12]}"
    return ObservedGymnasiumEnv(env, labeller, domain=domain, actions=actions, space_id=space_id)


def from_binding(
    binding: Environment, domain: Domain, *, render_mode: str | None = None
) -> GymnasiumEnv:
    """Build ``environment gymnasium(id = …, labeller = … | labels = …, …)`` for a domain.

    Keys in :data:`RESERVED_KEYS` are rltops's; every other key is passed to
    ``gymnasium.make`` as a keyword argument.  Every problem is reported at the
    ``environment`` line.  ``render_mode`` (a run-time option: ``"rgb_array"``
    when ``rltops run --video`` films) is passed to ``gymnasium.make`` over the
    line's own; it leaves the state space's identity alone.
    """
    params = dict(binding.params)
    env_id = params.pop("id", None)
    if not isinstance(env_id, str) or not env_id:
        raise binding_error(
            binding, 'gymnasium needs id = "NAME-vN", the Gymnasium id of the environment'
        )
    labeller_spec = params.pop("labeller", None)
    table_text = params.pop("labels", None)
    actions_text = params.pop("actions", None)
    bins_v = params.pop("bins", None)
    low_v = params.pop("low", None)
    high_v = params.pop("high", None)
    tabular_v = params.pop("tabular", False)
    max_steps = params.pop("max_episode_steps", None)
    features_v = params.pop("features", None)
    continuous_v = params.pop("continuous", False)
    neural_v = params.pop("neural", False)
    for key in TILING_KEYS:  # the executor's (rltops.exec.continuous)
        params.pop(key, None)
    try:
        if not isinstance(continuous_v, bool):
            raise UsageError(f"continuous must be true or false, not {continuous_v!r}")
        if (labeller_spec is None) == (table_text is None):
            raise UsageError(
                'give exactly one of labeller = "module:function" and labels = "STATES: ATOMS; …"'
            )
        if not isinstance(tabular_v, bool):
            raise UsageError(f"tabular must be true or false, not {tabular_v!r}")
        if not isinstance(neural_v, bool):
            raise UsageError(f"neural must be true or false, not {neural_v!r}")
        if neural_v and (
            continuous_v
            or tabular_v
            or bins_v is not None
            or table_text is not None
            or any(binding.get(k) is not None for k in TILING_KEYS)
        ):
            raise UsageError(
                "neural = true hands raw observations to networks: it takes no continuous, "
                "tabular, bins, labels or tile coding"
            )  # fmt: skip
        actions: tuple[str, ...] | None = None
        if actions_text is not None:
            if not isinstance(actions_text, str):
                raise UsageError('actions must be names in quotes, "left, right"')
            actions = tuple(a.strip() for a in actions_text.split(","))
        # the keys' own checks first: no world is made for a line that cannot work
        if continuous_v and (bins_v is not None or tabular_v or table_text is not None):
            raise UsageError(
                "continuous = true takes no bins, tabular or labels: it is not cut into cells"
            )
        if not continuous_v and any(binding.get(k) is not None for k in TILING_KEYS):
            raise UsageError(
                "tilings, resolution and memory choose a tile coding: add continuous = true"
            )
        if ":" in env_id:  # gymnasium.make imports the module before the colon
            require_allowed(env_id.partition(":")[0].strip(), f"id {env_id!r}")
        try:
            made = params if render_mode is None else {**params, "render_mode": render_mode}
            env = _make(env_id, max_steps, made)
        except RltopsError:
            raise
        except Exception as exc:
            raise make_failed(env_id, params, exc) from None
        obs = env.observation_space
        if neural_v:
            return _observed(env, env_id, params, domain, actions, labeller_spec)
        if continuous_v:
            return _continuous(
                env, env_id, params, domain, actions, labeller_spec, low_v, high_v, features_v
            )
        discretiser = None
        if isinstance(obs, spaces.Box):
            if table_text is not None:
                raise UsageError("a labels table needs a Discrete observation space")
            low = _floats("low", low_v) if low_v is not None else np.asarray(obs.low).reshape(-1)
            high = (
                _floats("high", high_v) if high_v is not None else np.asarray(obs.high).reshape(-1)
            )
            bins = _ints("bins", bins_v) if bins_v is not None else 10
            discretiser = UniformDiscretiser(low, high, bins)
        elif bins_v is not None or low_v is not None or high_v is not None:
            raise UsageError(f"bins, low and high are for Box observation spaces, not {obs}")
        if table_text is not None:
            if not isinstance(table_text, str):
                raise UsageError('labels must be a table in quotes, "STATES: ATOMS; …"')
            if not isinstance(obs, spaces.Discrete):
                raise UsageError(f"a labels table needs a Discrete observation space, not {obs}")
            labeller: Labeller = parse_label_table(
                table_text, domain, int(obs.n), first=int(obs.start)
            )
        else:
            if not isinstance(labeller_spec, str):
                raise UsageError('labeller must be "module:function" in quotes')
            labeller = import_labeller(labeller_spec)
        desc = json.dumps(
            [env_id, sorted((k, v) for k, v in params.items()), str(obs)], default=str
        )
        if discretiser is not None:
            desc += discretiser.fingerprint
        space_id = f"gymnasium/{env_id}/{hashlib.sha256(desc.encode()).hexdigest()[:12]}"
        cls = TabularGymnasiumEnv if tabular_v else GymnasiumEnv
        wrapped = cls(
            env,
            labeller,
            domain=domain,
            actions=actions,
            discretiser=discretiser,
            space_id=space_id,
        )
        if features_v is None:
            features_v = _known_features(env)
        if features_v is not None:
            if not isinstance(features_v, str):
                raise UsageError('features must be names in quotes, "row:4, col:4"')
            wrapped.name_features(parse_features(features_v))
        if discretiser is None and wrapped.n_states <= EAGER_LABELS:
            for state in range(wrapped.n_states):  # a labeller's mistakes show up here, not mid-run
                wrapped.state_atoms(state)
        return wrapped
    except UsageError as exc:
        raise binding_error(binding, str(exc)) from None
