"""The plan executor over a continuous world: tile-coded linear Q-modules, atoms on every step.

:class:`ContinuousExecutor` is :class:`~rltops.exec.executor.PlanExecutor`'s
counterpart for a :class:`~rltops.envs.base.ContinuousEnv`.  Nothing is kept
per low-level state: the world's atoms are evaluated on every actual
observation, and the goal, the active TOP, each TOP's pre-image and
reinforcement are cached per *high-level* state (the set of atoms).  Each
TOP's Q-module is linear over a tile coding (:mod:`rltops.learning.tiles`) of
the features it ``sees`` (all of the world's by default); the learners are the
linear forms of :mod:`rltops.learning.linear`, with the same reinforcement
schema and concurrent learning as the tables.  The trial loop is
:func:`rltops.exec.linear_loop.run_trial`, on the Python engine for any
world, or compiled by numba where the world offers its own step to compile
(:meth:`~rltops.envs.mountain_car.MountainCar.kernel_world`).

A saved module is a :class:`~rltops.learning.QModule` whose "table" is the
weight matrix (``memory × actions``), its signature naming the tile coding, so
the library's checks (shape, checksum, signature, features) hold unchanged.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rltops.envs import ContinuousEnv, is_continuous, is_episodic
from rltops.envs.features import RealFeature
from rltops.errors import RltopsError, Span, UsageError, error_at
from rltops.exec import kernel as K
from rltops.exec import linear_loop as L
from rltops.exec.contract import (
    Capabilities,
    Executor,
    ExecutorConfig,
    GreedyPath,
    GreedySuccess,
    StepHook,
    TrialBatch,
    check_ties,
)
from rltops.exec.core import Engine, TrialRecord, TRPolicy, compiled_unavailable
from rltops.exec.settings import BetaSchedule, LearnerName, MonolithicReward, Reselect
from rltops.learning import ModuleSignature, QLibrary, QModule
from rltops.learning import linear as LR
from rltops.learning.exploration import (
    ExplorationSchedule,
    count_offset,
    set_epsilon,
)
from rltops.learning.learners import learner_settings
from rltops.learning.schema import StateTables
from rltops.learning.tiles import DEFAULT_TILINGS, TileCoding
from rltops.model import TILE_MINIMUM, Atom, Domain, Environment, Goal, Top, TopSchema
from rltops.planning import TRTree

__all__ = [
    "ContinuousExecutor",
    "GreedySuccess",
    "TilingDefaults",
    "coding_arrays",
    "learner_arrays",
    "preload_world",
    "resolve_continuous_engine",
    "tile_coding_for",
    "tiling_defaults",
]

TRACE_CAP = 1000
"""Pairs a module's trace or C-Trace segment holds at most (Sutton's MAX_NONZERO_TRACES)."""

_KINDS = {
    LearnerName.C_TRACE: LR.LC_TRACE,
    LearnerName.Q: LR.LQ,
    LearnerName.Q_LAMBDA: LR.LQ_LAMBDA,
    LearnerName.SARSA_LAMBDA: LR.LSARSA_LAMBDA,
}


@dataclass(frozen=True)
class TilingDefaults:
    """The tile coding an ``environment`` line chooses for every TOP (a TOP may choose its own)."""

    tilings: int = DEFAULT_TILINGS
    resolution: tuple[tuple[str, int], ...] = ()
    """Tiles across each named feature's range; features not named keep the world's default."""
    memory: int = 0
    """Weights per action; 0: :func:`rltops.learning.tiles.default_memory`."""


def _whole(
    binding: Environment | None, key: str, value: object, span: Span | None = None, what: str = ""
) -> int:
    """A whole number ≥ the key's least (:data:`rltops.model.TILE_MINIMUM`), else an error at
    the TOP's clause (``span``, the message led by ``what``) or the line."""
    low = TILE_MINIMUM[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        message = f"{what}{key} must be a whole number ≥ {low}, not {value!r}"
        raise _binding_error(binding, message, span)
    return value


def _schema_of(domain: Domain | None, top: Top) -> TopSchema | None:
    """The schema a ground TOP came from, where its clauses' places are."""
    if domain is None:
        return None
    return next((x for x in domain.schemas if x.name == top.schema), None)


def _binding_error(
    binding: Environment | None, message: str, span: Span | None = None
) -> RltopsError:
    if span is not None:  # a TOP's own tiles(…) clause
        return error_at(span, message)
    if binding is None or binding.span is None:
        return UsageError(message)
    return error_at(binding.span, message)


def parse_resolution(
    text: object,
    features: Sequence[RealFeature],
    binding: Environment | None,
    what: str,
    span: Span | None = None,
) -> tuple[tuple[str, int], ...]:
    """``8``, ``"8, 8"`` (one per feature, in order) or ``"position: 8, velocity: 6"``;
    an error is placed at ``span`` when given, else at the ``binding``."""
    names = [f.name for f in features]
    if isinstance(text, int) and not isinstance(text, bool):
        if text < TILE_MINIMUM["resolution"]:
            raise _binding_error(
                binding, f"{what}: resolution must be at least 1, not {text}", span
            )
        return tuple((n, text) for n in names)
    if not isinstance(text, str):
        raise _binding_error(
            binding,
            f'{what}: resolution is a whole number or text such as "8, 8", not {text!r}',
            span,
        )
    parts = [p.strip() for p in text.split(",")]
    out: list[tuple[str, int]] = []
    for i, part in enumerate(parts):
        name, colon, size = part.rpartition(":")
        if not colon:
            if i >= len(names):
                raise _binding_error(
                    binding,
                    f"{what}: resolution {text!r} gives {len(parts)} sizes; "
                    f"{'it sees' if span is not None else 'the world has'} {len(names)} "
                    f"{'feature' if len(names) == 1 else 'features'} ({', '.join(names)})",
                    span,
                )
            name, size = names[i], part
        name = name.strip()
        if name not in names:
            raise _binding_error(
                binding,
                f"{what}: resolution names {name!r}, which "
                f"{'it does not see' if span is not None else 'the world does not have'} "
                f"(features: {', '.join(names)})",
                span,
            )
        try:
            n = int(size)
        except ValueError:
            raise _binding_error(
                binding,
                f"{what}: resolution of {name} is not a whole number: {size.strip()!r}",
                span,
            ) from None
        if n < TILE_MINIMUM["resolution"]:
            raise _binding_error(binding, f"{what}: resolution of {name} must be at least 1", span)
        out.append((name, n))
    return tuple(out)


def tiling_defaults(binding: Environment | None, features: Sequence[RealFeature]) -> TilingDefaults:
    """The ``tilings``, ``resolution`` and ``memory`` of an ``environment`` line, checked."""
    if binding is None:
        return TilingDefaults()
    tilings = _whole(binding, "tilings", binding.get("tilings", DEFAULT_TILINGS))
    memory = _whole(binding, "memory", binding.get("memory", 0))
    raw = binding.get("resolution")
    resolution = () if raw is None else parse_resolution(raw, features, binding, "environment")
    return TilingDefaults(tilings, resolution, memory)


def tile_coding_for(
    top: Top,
    features: Sequence[RealFeature],
    defaults: TilingDefaults,
    domain: Domain | None = None,
) -> tuple[TileCoding, tuple[int, ...]]:
    """The tile coding of ``top``'s module and where its features are in the world's vector;
    a feature the world does not have is an error at its name in the ``sees`` clause."""
    index = {f.name: i for i, f in enumerate(features)}
    seen = top.sees or tuple(f.name for f in features)
    for i, name in enumerate(seen):
        if name not in index:
            known = ", ".join(f.name for f in features)
            schema = _schema_of(domain, top)
            spans = schema.sees_spans if schema is not None else ()
            raise error_at(
                spans[i] if i < len(spans) else None,
                f"TOP {top.name} sees {name!r}, which the world does not have (features: {known})",
            )
    chosen = dict(defaults.resolution)
    cols = tuple(index[n] for n in seen)
    tilings, memory = defaults.tilings, defaults.memory
    if top.tiles:  # the TOP's own tiles(…) over the environment line's
        own = dict(top.tiles)
        schema = _schema_of(domain, top)
        span = schema.tiles_span if schema is not None else None
        what = f"TOP {top.name}"
        tilings = _whole(None, "tilings", own.get("tilings", tilings), span, f"{what}: ")
        memory = _whole(None, "memory", own.get("memory", memory), span, f"{what}: ")
        if "resolution" in own:  # "8, 8": one size per feature it sees, in order
            mine = [features[c] for c in cols]
            chosen.update(parse_resolution(own["resolution"], mine, None, what, span))
    try:
        coding = TileCoding(
            features=tuple(seen),
            lows=tuple(features[c].low for c in cols),
            highs=tuple(features[c].high for c in cols),
            resolutions=tuple(chosen.get(features[c].name, features[c].resolution) for c in cols),
            tilings=tilings,
            memory=memory,
        )
    except UsageError as exc:  # too large a table: said where its size was chosen
        schema = _schema_of(domain, top)
        chosen_at = schema.tiles_span if top.tiles and schema is not None else None
        line = domain.environment if domain is not None else None
        raise _binding_error(line, f"TOP {top.name}: {exc}", chosen_at) from None
    return coding, cols


MAX_TABLE_WEIGHTS = 1 << 27
"""Weights a continuous executor allocates at most over all its modules and actions
(134,217,728: 2 GiB with the trace positions beside them); past it, refused before any array
is made, at ``check --env`` and at the start of learning."""


def check_table_size(
    codings: Sequence[TileCoding], n_actions: int, binding: Environment | None = None
) -> int:
    """The weights the modules' codings need together (``memory × actions`` each), or an error
    at the environment line when they pass :data:`MAX_TABLE_WEIGHTS`."""
    total = sum(c.memory for c in codings) * n_actions
    if total > MAX_TABLE_WEIGHTS:
        raise _binding_error(
            binding,
            f"the tile codings of {len(codings)} modules × {n_actions} actions need "
            f"{total:,} weights ({total * 16 / 2**30:,.1f} GiB with their trace positions), "
            f"more than the {MAX_TABLE_WEIGHTS:,} a continuous executor allocates: "
            "lower memory, the resolution or the tilings",
        )
    return total


def not_finite(features: Sequence[RealFeature], values: np.ndarray, step: int) -> RltopsError:
    """The error for a NaN or infinite feature value met at ``step`` of an episode, naming the
    feature: tile coding cannot place it."""
    i = next(j for j, v in enumerate(values.tolist()) if not math.isfinite(v))
    name = features[i].name if i < len(features) else f"dimension {i}"
    return RltopsError(
        f"the world's observation at step {step} of the episode has {name} = {values[i]}: "
        "every feature must be a finite number (check the world's dynamics)"
    )


def resolve_continuous_engine(engine: Engine, env: ContinuousEnv[Any]) -> Engine:
    """The engine that runs a continuous world: compiled only where the world offers its step."""
    if engine is Engine.PYTHON:
        return engine
    reason = compiled_unavailable()
    if not hasattr(env, "kernel_world"):
        reason = f"{type(env).__name__} offers no step to compile (no kernel_world())"
    if engine is Engine.COMPILED and reason is not None:
        raise UsageError(f"the compiled engine cannot run here: {reason}; use --engine python")
    return Engine.COMPILED if reason is None else Engine.PYTHON


def learner_arrays(
    config: ExecutorConfig, description: Mapping[str, str | float | bool], n_actions: int
) -> tuple[np.ndarray, np.ndarray]:
    """The learner's checked settings (``description``, as saved in manifests) as the linear
    rules read them: the float and the int parameters."""
    lp = np.zeros(LR.P_SIZE, dtype=np.float64)
    lp[LR.P_BETA] = config.beta
    lp[LR.P_GAMMA] = config.gamma
    lam = description.get("lam", 1.0 if config.learner is LearnerName.C_TRACE else 0.0)
    lp[LR.P_LAM] = float(lam)
    lp[LR.P_FLOOR] = float(description.get("trace_cutoff", 1e-3))
    li = np.zeros(LR.I_SIZE, dtype=np.int64)
    li[LR.I_KIND] = _KINDS[config.learner]
    li[LR.I_REPLACING] = int(bool(description.get("replacing", True)))
    li[LR.I_COIN] = int(bool(description.get("coin", True)))
    li[LR.I_MAX_SEGMENT] = int(description.get("max_segment", 0))
    li[LR.I_CAP] = TRACE_CAP
    li[LR.I_N_ACTIONS] = n_actions
    # counted weights (docs/exploration.md, "Tile-coded modules"): the offsets are set with
    # the weights (ContinuousExecutor._set_up_weights)
    lp[LR.P_EXPLORE_BETA] = config.explore_beta or config.beta
    lp[LR.P_OPTIMISM] = config.initial_q
    li[LR.I_RATE] = _RATES[config.beta_schedule]
    li[LR.I_KNOWN] = config.known_after
    return lp, li


_RATES = {BetaSchedule.CONSTANT: 0, BetaSchedule.VISITS: 1, BetaSchedule.POLYNOMIAL: 2}


def coding_arrays(
    pairs: Sequence[tuple[TileCoding, tuple[int, ...]]], n_actions: int
) -> tuple[np.ndarray, ...]:
    """Every module's tile coding as the loop reads it, one row each: feature columns, lows,
    tiles per unit, resolutions; dimensions, tilings, memory and the offset of its weights."""
    n_mod = len(pairs)
    dmax = max(len(cols) for _, cols in pairs)
    cols_a = np.zeros((n_mod, dmax), dtype=np.int64)
    lows = np.zeros((n_mod, dmax), dtype=np.float64)
    scales = np.zeros((n_mod, dmax), dtype=np.float64)
    tops = np.zeros((n_mod, dmax), dtype=np.float64)
    dims = np.zeros(n_mod, dtype=np.int64)
    tilings = np.zeros(n_mod, dtype=np.int64)
    memory = np.zeros(n_mod, dtype=np.int64)
    woff = np.zeros(n_mod, dtype=np.int64)
    total = 0
    for k, (coding, cols) in enumerate(pairs):
        d = len(cols)
        cols_a[k, :d] = cols
        lows[k, :d] = coding.lows
        scales[k, :d] = coding.scales
        tops[k, :d] = coding.resolutions
        dims[k] = d
        tilings[k] = coding.tilings
        memory[k] = coding.memory
        woff[k] = total
        total += coding.memory * n_actions
    return cols_a, lows, scales, tops, dims, tilings, memory, woff


@dataclass(frozen=True)
class _Episode:
    """One greedy (ε = 0, no learning) episode: its length and whether it reached the goal."""

    steps: int
    reached: bool
    observation: Any = None
    """Where the episode ended."""


def _same_ids(ids: np.ndarray) -> np.ndarray:
    """The continuous loop records high-level ids already."""
    return ids


class _HighLevel:
    """Goal, active TOP, pre-images and reinforcement per high-level state, grown as met."""

    def __init__(self, tables: StateTables, policy: TRPolicy, n_mod: int) -> None:
        self.tables = tables
        self.policy = policy
        self.n_mod = n_mod
        self.ids: dict[frozenset[Atom], int] = {}
        self.distinct: list[frozenset[Atom]] = []
        self.goal: list[int] = []
        self.active: list[int] = []
        self.pre: list[int] = []
        self.rew: list[int] = []

    def _code(self, atoms: frozenset[Atom]) -> int:
        code = self.policy.code(atoms)
        if code == K.UNKNOWN:  # not covered yet: grow the tree (every entry may change)
            try:
                self.policy.cover(atoms)
            except RltopsError:  # the planner cannot cover it: an error if a trial meets it
                return K.UNCOVERED_STATE
            code = self.policy.code(atoms)
            for i, seen in enumerate(self.distinct):
                self.active[i] = self.policy.code(seen)
        return code

    def id_of(self, atoms: frozenset[Atom]) -> int:
        """The id of a high-level state, its rows filled the first time it is met."""
        found = self.ids.get(atoms)
        if found is None:
            goal, pre, rew = self.tables.row(atoms)
            found = self.ids[atoms] = len(self.distinct)
            self.distinct.append(atoms)
            self.goal.append(int(goal))
            self.active.append(K.GOAL)
            self.pre.extend(int(v) for v in pre)
            self.rew.extend(int(v) for v in rew)
            self.active[found] = K.GOAL if goal else self._code(atoms)
        return found

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The tables as int64 arrays (the compiled loop's, after every state was met)."""
        return (
            np.asarray(self.goal, dtype=np.int64),
            np.asarray(self.active, dtype=np.int64),
            np.asarray(self.pre, dtype=np.int64),
            np.asarray(self.rew, dtype=np.int64),
        )


class ContinuousExecutor(Executor):
    """Runs trials of one goal in a continuous world, learning each TOP's linear Q-module.

    The same contract as :class:`~rltops.exec.executor.PlanExecutor`
    (:class:`~rltops.exec.contract.Executor`): modules the ``library`` has for
    these TOPs (with the same tile coding, checked when it is adopted) are
    re-used and learn on; missing ones start at their initial values and join
    the library when their TOP first runs.  TRQ, ``use_policy`` and reselection on termination are the
    tabular executor's only (refused here).
    """

    env: ContinuousEnv[Any]

    def __init__(
        self,
        domain: Domain,
        goal: str | Goal,
        env: ContinuousEnv[Any],
        config: ExecutorConfig | None = None,
        *,
        library: QLibrary | None = None,
        rng: np.random.Generator | int | None = None,
        tree: TRTree | None = None,
    ) -> None:
        cfg = config or ExecutorConfig()
        if cfg.trq:
            raise UsageError("TRQ runs on tabular worlds only; this world is continuous")
        if cfg.reselect is not Reselect.EVERY_STEP:
            raise UsageError("on a continuous world the plan executor re-reads the tree every step")
        super().__init__(domain, goal, env, cfg, rng, tree)
        self.n_modules = len(self.tops)
        self.n_actions = len(env.actions)
        self.features = env.real_features
        defaults = tiling_defaults(domain.environment, self.features)
        pairs = [tile_coding_for(t, self.features, defaults, domain) for t in self.tops]
        self.codings = tuple(c for c, _ in pairs)
        self.engine = resolve_continuous_engine(cfg.engine, env)
        self._set_up_learner()
        self._set_up_weights(pairs)
        self._set_up_streams()
        self._set_up_high_level()
        schedule = cfg.exploration()
        self._exploration: np.ndarray | None = None
        if schedule != ExplorationSchedule(epsilon=cfg.epsilon):
            self._exploration = schedule.state(self.n_modules, self.n_actions)
        self.modules: list[QModule | None] = [None] * self.n_modules
        self._signatures = [self._signature(t, self.codings[k]) for k, t in enumerate(self.tops)]
        self._ties_first = False
        self.adopt(self.library if library is None else library)

    # -- set-up -----------------------------------------------------------------------------

    def _set_up_learner(self) -> None:
        """The learner's settings as the linear rules read them (the tables' own refused)."""
        cfg = self.config
        _spec, self._description = learner_settings(cfg.learner, **cfg.learner_kwargs())
        for key in ("cut_ties", "correct_taken"):
            if self._description.get(key):
                raise UsageError(
                    f"C-Trace's {key} is for tables; the linear C-Trace of a continuous world "
                    "does not offer it"
                )
        if self._description.get("every_visit") is False:  # a continuous state never repeats:
            self._description["every_visit"] = True  # every visit is the rule it runs
        self.lp, self.li = learner_arrays(cfg, self._description, self.n_actions)

    def _set_up_weights(self, pairs: Sequence[tuple[TileCoding, tuple[int, ...]]]) -> None:
        """Every module's weights in one vector (at their initial values) and the loop's
        scratch arrays: feature values, tiles, traces, C-Trace's segments."""
        n_mod, n_actions = self.n_modules, self.n_actions
        arrays = coding_arrays(pairs, n_actions)
        self._cols, self._lows, self._scales, self._tops = arrays[:4]
        self._dims, self._tilings, self._memory, self._woff = arrays[4:]
        dmax = self._cols.shape[1]
        tmax = int(self._tilings.max())
        check_table_size([c for c, _ in pairs], n_actions, self.domain.environment)
        total = int(self._woff[-1] + self._memory[-1] * n_actions)
        cfg = self.config
        counted = self.li[LR.I_RATE] != 0 or cfg.known_after > 0 or cfg.count_bonus > 0
        if counted:  # Q | update counts | exploration weights X (rltops.learning.linear)
            self.li[LR.I_COFF] = total
            self.li[LR.I_XOFF] = 2 * total if cfg.known_after > 0 else 0
        self.w = np.zeros(total * (1 + int(counted) + int(cfg.known_after > 0)), dtype=np.float64)
        for k in range(n_mod):
            self._initial_weights(k)
        self._x = np.zeros(len(self.features), dtype=np.float64)
        self._coords = np.zeros(dmax, dtype=np.int64)
        self._acts = np.zeros(n_actions, dtype=np.int64)
        self._tiles = np.zeros((2, n_mod, tmax), dtype=np.int64)
        self._tkey = np.zeros((n_mod, TRACE_CAP + 1), dtype=np.int64)
        self._tval = np.zeros((n_mod, TRACE_CAP + 1), dtype=np.float64)
        self._tlen = np.zeros(n_mod, dtype=np.int64)
        self._pos = np.full(total, -1, dtype=np.int64)
        self._seg = np.zeros((n_mod, TRACE_CAP + 2, 1, tmax), dtype=np.int64)
        self._ret = np.zeros(TRACE_CAP + 1, dtype=np.float64)

    def _initial_weights(self, k: int) -> None:
        """Module ``k``'s weights at their start: Q = the sum of a state's tiles = initial_q
        (with exploration values Q = 0 and X = initial_q); no update counted."""
        initial_q = self.config.initial_q
        start = initial_q / self._tilings[k]
        if self.config.known_after > 0:
            self._region(k, LR.I_XOFF)[:] = start
            start = 0.0
        self._view(k)[:] = start
        if self.li[LR.I_COFF] > 0:
            self._region(k, LR.I_COFF)[:] = 0.0

    def _region(self, k: int, which: int) -> np.ndarray:
        """Module ``k``'s slice of the counts (``LR.I_COFF``) or exploration weights
        (``LR.I_XOFF``), entry for entry beside its Q weights."""
        start = int(self.li[which] + self._woff[k])
        return self.w[start : start + int(self._memory[k]) * self.n_actions]

    def _learnt_counts(self, k: int) -> None:
        """A module taken with learnt weights: every weight counted as updated 1/β times (a
        β schedule: its weights move at β from the first update) and at least known_after
        times (every pair known, X a copy of Q), as the tables' ``set_visits`` does."""
        if self.li[LR.I_COFF] == 0:
            return
        cfg = self.config
        n = max(math.ceil(1.0 / cfg.beta) if self.li[LR.I_RATE] else 0, cfg.known_after)
        self._region(k, LR.I_COFF)[:] = float(n)
        if self.li[LR.I_XOFF] > 0:
            self._region(k, LR.I_XOFF)[:] = self._view(k).reshape(-1)

    def _set_up_streams(self) -> None:
        """Randomness, four seeds from the run's generator: trials' choices, resets,
        held-out starts, greedy episodes' choices."""
        seeds = [int(x) for x in self._generator.integers(0, 2**63 - 1, size=4, dtype=np.int64)]
        self._rng = L.seed_state(seeds[0])
        self._reset_rng = np.random.default_rng(seeds[1])
        self._eval_seed = seeds[2]
        self._eval_rng = L.seed_state(seeds[3])

    def _set_up_high_level(self) -> None:
        """The high-level tables, the tree's policy, and a kernel world's states up front."""
        cfg = self.config
        self._tables = StateTables(
            self.tops, self.goal.condition, self.domain.facts, 1, monolithic=cfg.monolithic
        )
        self._policy = TRPolicy(self.tree, self.tops, self._tables, 1)
        self._high = _HighLevel(self._tables, self._policy, self.n_modules)
        self._kernel: tuple[Any, ...] | None = None
        if hasattr(self.env, "kernel_world"):
            self._kernel = self._enumerate(self.env.kernel_world())

    @classmethod
    def runs(cls, env: Any) -> bool:
        """A continuous world (:class:`~rltops.envs.base.ContinuousEnv`)."""
        return is_continuous(env)

    @property
    def capabilities(self) -> Capabilities:
        """Linear modules over real vectors: concurrent learning and held-out evaluation."""
        return Capabilities(
            continuous_states=True,
            abstraction=True,
            trq=False,
            concurrent=True,
            reselect_on_termination=False,
            every_state=False,
            held_out=True,
            stepwise=False,
            policies=False,
            greedy_ties="random",
        )

    def _release(self) -> None:
        """Modules of the earlier library keep copies; the weights back to their start."""
        for k, module in enumerate(self.modules):
            if module is not None:
                module.q = module.to_array()
            self.modules[k] = None
            self._initial_weights(k)

    def _take(self, library: QLibrary) -> None:
        """The library's modules into the weights (checked); concurrent: every module now."""
        for k, sig in enumerate(self._signatures):
            found = library.get(sig.top)
            if found is None or found.signature is None:
                continue
            found.adopt(self._view(k))
            self._learnt_counts(k)
            found.epsilon = self.config.epsilon  # as the tabular executor: this run's exploration
            self.modules[k] = found
        if self.config.concurrent:
            for k in range(self.n_modules):
                self._make(k)

    def _signature(self, top: Top, coding: TileCoding) -> ModuleSignature:
        sig = ModuleSignature.for_top(
            top, self.domain.environment, _Space(self.env), n_states=coding.memory
        )
        return dataclasses.replace(sig, features=coding.features, tiling=coding.describe())

    def _view(self, k: int) -> np.ndarray:
        start = int(self._woff[k])
        size = int(self._memory[k]) * self.n_actions
        return self.w[start : start + size].reshape(int(self._memory[k]), self.n_actions)

    def _make(self, k: int) -> None:
        if self.modules[k] is None:
            view = self._view(k)
            module = QModule.for_signature(
                self._signatures[k], q=view, epsilon=self.config.epsilon, rng=0
            )
            module.learner = dict(self._description)
            module.adopt(view)
            self.modules[k] = module
            self.library.add(module)

    def _enumerate(self, world: Any) -> tuple[Any, ...]:
        """A kernel world: every combination of its atoms gets its rows now (mask = id)."""
        ids = [self._high.id_of(state) for state in combinations(world.atoms)]
        assert ids == list(range(len(ids)))  # the first states met: a mask is its own id
        return (world,)

    # -- trials -----------------------------------------------------------------------------

    def _config(self, *, learn: bool, cap: int) -> np.ndarray:
        cf = np.zeros(L.CF_SIZE, dtype=np.int64)
        cf[L.CF_N_MODULES] = self.n_modules
        cf[L.CF_N_ACTIONS] = self.n_actions
        cf[L.CF_LEARN] = int(learn)
        cf[L.CF_CONCURRENT] = int(self.config.concurrent)
        cf[L.CF_CAP] = cap
        cf[L.CF_TIES_FIRST] = int(self._ties_first)
        cf[L.CF_STEP_COST] = int(self.config.monolithic_reward is MonolithicReward.STEP_COST)
        cf[L.CF_STATS] = int(learn and not self.config.monolithic)
        return cf

    def _world(
        self, on_step: Callable[[int, Any], None] | None
    ) -> tuple[Any, Any, Any, Any, tuple[Any, Any, Any, Any]]:
        """The state and three functions the loop runs on, and the high-level tables."""
        if self._kernel is not None and on_step is None:
            world = self._kernel[0]
            tables = self._high.arrays()
            return world.state, world.step, world.label, world.values, tables
        env = self.env
        high = self._high
        holder: list[Any] = [None]
        episodic = is_episodic(env)
        features = self.features
        steps = [0]  # of this episode: where a non-finite value came from

        def step(_state: Any, action: int) -> int:
            if on_step is not None:
                on_step(action, holder[0])
            holder[0] = env.step(action)
            steps[0] += 1
            return 1 if episodic and env.episode_over else 0  # type: ignore[attr-defined]

        def label(_state: Any) -> int:
            return high.id_of(env.atoms(holder[0]))

        def values(_state: Any, out: Any) -> None:
            out[:] = env.feature_values(holder[0])
            row = out.tolist()
            if not math.isfinite(sum(row)) and not all(map(math.isfinite, row)):  # NaN, ±inf
                raise not_finite(features, out, steps[0])  # (one sum an observation: cheap)

        self._steps = steps

        self._holder = holder
        return None, step, label, values, (high.goal, high.active, high.pre, high.rew)

    def _run(self, n: int, *, learn: bool, eps: Sequence[float], cap: int, rng: np.ndarray,
             reset: Callable[[], Any], on_step: Callable[[int, Any], None] | None = None) -> np.ndarray:  # fmt: skip
        state, step, label, values, tables = self._world(on_step)
        compiled = self.engine is Engine.COMPILED and on_step is None
        if compiled:
            from rltops.exec.compiled import jit_linear_trial

            run = jit_linear_trial()
        else:
            run = L.run_trial
        if compiled:
            from rltops.exec.compiled import jit_world

            assert self._kernel is not None
            step, label, values = jit_world(step, label, values, helpers=self._kernel[0].helpers)
        cf = self._config(learn=learn, cap=cap)
        epsilons = self._exploration if learn and self._exploration is not None else None
        if epsilons is None:  # constant ε: each module's, read afresh (as it always was)
            epsilons = np.zeros(count_offset(self.n_modules, self.n_actions))
            for k, e in enumerate(eps):
                set_epsilon(epsilons, k, e, self.n_actions)
        width = L.OUT_SIZE + self.n_modules
        rows = np.zeros((n, width), dtype=np.int64)
        stats = cf[L.CF_STATS] != 0
        segments = np.zeros((cap + 1) * K.SEG_SIZE if stats else K.SEG_SIZE, dtype=np.int64)
        n_segments = np.zeros(1, dtype=np.int64)
        for i in range(n):
            obs = reset()
            if state is None:
                self._holder[0] = obs
                self._steps[0] = 0
            status = run(
                state if state is not None else self._x, step, label, values,
                L.HighLevel(*tables), L.Control(cf, epsilons, rng),
                L.Coding(self._cols, self._lows, self._scales, self._tops, self._dims,
                         self._tilings, self._memory, self._woff),
                L.Linear(self.w, self.lp, self.li, self._tkey, self._tval, self._tlen,
                         self._pos, self._seg, self._ret),
                L.Work(self._x, self._coords, self._acts, self._tiles, segments, n_segments),
                rows[i],
            )  # fmt: skip
            if stats:
                m = int(n_segments[0])
                self.executions.add_rows(
                    segments[: m * K.SEG_SIZE].reshape(m, K.SEG_SIZE), state_ids=_same_ids
                )
            if status == L.STATUS_UNCOVERED and learn:  # greedy: the episode failed (capped)
                raise RltopsError(
                    "no TOP of the plan applies in the high-level state met "
                    f"({sorted(map(str, self._high.distinct[int(rows[i, L.OUT_HIGH])]))}) and the "
                    "planner cannot cover it"
                )
            if learn:
                counts = rows[i, L.OUT_SIZE : L.OUT_SIZE + self.n_modules]
                for k in np.flatnonzero(counts).tolist():
                    self._make(int(k))
        return rows

    def _reset(self) -> Any:
        goal = self.goal.condition
        return self.env.reset(self._reset_rng, avoid=goal)

    def _high_level_atoms(self, h: Hashable) -> frozenset[Atom]:
        """The atoms of the high-level state of id ``h`` (the loop's ids)."""
        assert isinstance(h, int)
        return self._high.distinct[h]

    def exploring(self) -> dict[str, tuple[float, float]]:
        """Each TOP's exploration now, (ε, temperature): where its schedule has brought it
        (docs/exploration.md); the configuration's ε and temperature under constant ε."""
        return self._exploring(self._exploration)

    def trial_batch(self, n: int) -> TrialBatch:
        """Run ``n`` learning trials; their figures as arrays."""
        rows = self._run(
            n, learn=True, eps=self._epsilons(), cap=self.config.step_cap, rng=self._rng,
            reset=self._reset,
        )  # fmt: skip
        self._trials_run += n
        return self._batch(rows)

    def _batch(self, rows: np.ndarray) -> TrialBatch:
        n_mod = self.n_modules
        counts = rows[:, L.OUT_SIZE : L.OUT_SIZE + n_mod]
        used = np.full((len(rows), n_mod + 1), -1, dtype=np.int64)
        for i, row in enumerate(counts):
            ks = np.flatnonzero(row)
            ks = ks[np.argsort(row[ks])]  # the order they first ran in (linear_loop._ran)
            used[i, 0] = len(ks)
            used[i, 1 : 1 + len(ks)] = ks
        return TrialBatch(
            rows[:, L.OUT_STEPS].copy(),
            rows[:, L.OUT_CAPPED].astype(bool),
            rows[:, L.OUT_SUCCESSES].copy(),
            rows[:, L.OUT_FAILURES].copy(),
            used,
            tuple(t.name for t in self.tops),
        )

    def trial(self, *, start: int | None = None) -> TrialRecord:
        """Run one learning trial (a continuous world has no state index to start from)."""
        if start is not None:
            raise UsageError("a fixed start state needs a tabular environment with set_state")
        return self.trials(1)[0]

    # -- greedy evaluation ------------------------------------------------------------------

    def greedy_success(
        self, episodes: int, *, cap: int | None = None, seed: int | None = None
    ) -> GreedySuccess:
        """Greedy episodes (ε = 0, no learning) from ``episodes`` held-out starts.

        Start ``i`` is drawn by a generator of its own, ``default_rng([seed, i])``
        (``seed``: by default one drawn at set-up from the run's generator), and
        the world steps on with it: the test set, the world's own noise included,
        is the same at every call whatever the earlier episodes did, so calls
        during learning measure the same thing, and two executors given one
        ``seed`` are tested alike.
        """
        base = self._eval_seed if seed is None else seed
        goal = self.goal.condition
        count = [0]

        def reset() -> Any:
            start = np.random.default_rng([base, count[0]])
            count[0] += 1
            return self.env.reset(start, avoid=goal)

        rows = self._run(
            episodes, learn=False, eps=[0.0] * self.n_modules,
            cap=cap if cap is not None else self.config.step_cap, rng=L.seed_state(base),
            reset=reset,
        )  # fmt: skip
        reached = rows[:, L.OUT_CAPPED] == 0
        lengths = rows[reached, L.OUT_STEPS]
        mean = float(lengths.mean()) if len(lengths) else float("nan")
        return GreedySuccess(episodes, int(reached.sum()), mean)

    def greedy_episode(
        self,
        observation: Any = None,
        *,
        max_steps: int | None = None,
        ties: str | None = None,
        on_step: StepHook | None = None,
    ) -> GreedyPath:
        """One greedy episode from the world's state (``observation``: where it is; default a
        reset), as the contract says (:meth:`rltops.exec.contract.Executor.greedy_episode`):
        ties broken at random unless ``ties="first"``; its path's states are ``-1`` each."""
        names = [t.name for t in self.tops]
        tops: list[str] = []
        hook: StepHook | None = on_step

        def named(step: int, k: int, obs: Any) -> None:
            name = names[k] if k >= 0 else "-"
            tops.append(name)
            if hook is not None:
                hook(step, name, obs)

        check_ties("random" if ties is None else ties)
        self._ties_first = ties == "first"
        try:
            ep = self._greedy(observation, max_steps, named)
        finally:
            self._ties_first = False
        return GreedyPath((-1,) * (ep.steps + 1), tuple(tops), ep.reached, ep.observation)

    def _greedy(
        self,
        observation: Any,
        cap: int | None,
        on_step: Callable[[int, int, Any], None] | None,
    ) -> _Episode:
        """One greedy episode; ``on_step(step, top index, observation)`` before each action."""
        goal = self.goal.condition
        first = (
            observation if observation is not None else self.env.reset(self._reset_rng, avoid=goal)
        )
        count = [0]
        high = self._high

        def hook(_action: int, obs: Any) -> None:
            if on_step is not None:
                h = high.id_of(self.env.atoms(obs))
                on_step(count[0], int(high.active[h]), obs)
            count[0] += 1

        rows = self._run(
            1, learn=False, eps=[0.0] * self.n_modules,
            cap=cap if cap is not None else self.config.step_cap, rng=self._eval_rng,
            reset=lambda: first, on_step=hook,
        )  # fmt: skip
        batch = self._batch(rows)
        record = batch.records()[0]
        return _Episode(record.steps, not record.capped, self._holder[0])


@dataclass(frozen=True)
class _Space:
    """A continuous world as a module signature's state space (rows: the weights)."""

    env: ContinuousEnv[Any]

    @property
    def n_states(self) -> int:
        return 1

    @property
    def actions(self) -> tuple[str, ...]:
        return tuple(self.env.actions)

    @property
    def state_space_id(self) -> str:
        return self.env.state_space_id


def combinations(atoms: Sequence[Atom]) -> list[frozenset[Atom]]:
    """Every subset of ``atoms``, by mask order (bit ``i`` for ``atoms[i]``)."""
    return [
        frozenset(a for i, a in enumerate(atoms) if mask >> i & 1)
        for mask in range(1 << len(atoms))
    ]


def preload_world(domain: Domain, engines: Sequence[Engine]) -> None:
    """Compile the continuous trial loop for ``domain``'s world now, if it will run compiled:
    worker processes forked afterwards inherit it (each would pay numba's ~4 s otherwise)."""
    from rltops.envs import make_environment

    if compiled_unavailable() is not None or all(e is Engine.PYTHON for e in engines):
        return
    if domain.environment is None:
        return
    env = make_environment(domain)
    try:
        if not (is_continuous(env) and hasattr(env, "kernel_world")) or not domain.goals:
            return
        config = ExecutorConfig(engine=Engine.COMPILED, step_cap=1)
        ContinuousExecutor(domain, domain.goals[0], env, config, rng=0).trial_batch(1)
    finally:
        close = getattr(env, "close", None)
        if callable(close):
            close()
