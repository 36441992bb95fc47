"""The executor contract: what every executor offers, what it declares it can do, and how it
takes a saved library.

Callers hold an :class:`Executor` made by :func:`rltops.exec.factory.make_executor` and
ask its :attr:`~Executor.capabilities` what it can do, never its type: the tabular
executor (:class:`rltops.exec.executor.PlanExecutor`, on the Python or the compiled
engine) and the linear one over continuous worlds
(:class:`rltops.exec.continuous.ContinuousExecutor`) implement it.  Here too are what
every executor takes and returns: its configuration (:class:`ExecutorConfig`, checked by
the one settings table), trials as arrays (:class:`TrialBatch`) and greedy paths
(:class:`GreedyPath`).

A saved library is adopted (:meth:`Executor.adopt`) before the first trial, and
checked first, the same way for every executor: the first module learnt for another
behaviour, other features or another state space (a table where a tile coding is
wanted, another tiling, another world) is a :class:`~rltops.learning.ModuleMismatchError`
naming both sides, and nothing was taken.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rltops.errors import UsageError
from rltops.exec.core import Engine, TrialRecord, TRPolicy
from rltops.exec.settings import (
    LEARNING,
    NEURAL_LEARNERS,
    BetaSchedule,
    Device,
    EpsilonSchedule,
    LearnerName,
    MonolithicReward,
    ParamValue,
    Reselect,
    ScheduleUnit,
    Starts,
    TreeMode,
    default,
)
from rltops.exec.statistics import ExecutionLog, TopExecution
from rltops.learning import (
    ModuleMismatchError,
    ModuleSignature,
    QLibrary,
    QModule,
    learner_class,
    require_off_policy,
)
from rltops.learning.exploration import XS_EPSILON, XS_SIZE, XS_TEMPERATURE, ExplorationSchedule
from rltops.learning.learners import learner_settings
from rltops.learning.library import mismatch
from rltops.learning.netmodule import NetModule
from rltops.learning.rules import Q_LEARNING
from rltops.learning.top_stats import StatisticsTable
from rltops.model import Atom, Domain, Goal, Top
from rltops.planning import TRTree, build_tree

__all__ = [
    "TIES",
    "Capabilities",
    "Executor",
    "ExecutorConfig",
    "GreedyPath",
    "GreedySuccess",
    "StepHook",
    "TrialBatch",
    "check_ties",
    "library_mismatch",
    "monolithic_top",
    "plan_modules",
]

StepHook = Callable[[int, str, Any], None]
"""``on_step(step, top, observation)``: called before each action of a greedy episode, with
the name of the TOP that acts (``"-"`` where none does)."""

TIES = ("random", "first")
"""How ties among greedy actions break: by the executor's evaluation stream, or the first."""


def check_ties(ties: str) -> None:
    """Refuse an unknown tie rule, in the one wording every executor uses."""
    if ties not in TIES:
        raise UsageError(f"unknown tie rule {ties!r} (choices: random, first)")


def _field(name: str) -> Any:
    """A config field's default, from the one settings table (:mod:`rltops.exec.settings`)."""
    return default(name)


@dataclass(frozen=True)
class ExecutorConfig:
    """How one run learns; the defaults are the paper's (C-Trace, β = 0.1, γ = 0.9, ε = 0.1).

    Every field is a learning setting of the one table, :data:`rltops.exec.settings.LEARNING`
    (defaults, ranges and help there; a test checks that the two agree); values are checked
    by the table's one validator, then the rules between settings here.
    """

    learner: LearnerName = _field("learner")
    beta: float = _field("beta")
    beta_schedule: BetaSchedule = _field("beta_schedule")
    """Constant β, or Q-learning's max(β, 1/n) by each pair's updates (docs/exploration.md)."""
    gamma: float = _field("gamma")
    epsilon: float = _field("epsilon")
    learner_params: tuple[tuple[str, ParamValue], ...] = _field("learner_params")
    concurrent: bool = _field("concurrent")
    monolithic: bool = _field("monolithic")
    monolithic_reward: MonolithicReward = _field("monolithic_reward")
    """The monolithic baseline's reward (the paper's +1 at the goal, or −1 per step)."""
    initial_q: float = _field("initial_q")
    """Where a fresh module's Q-values start (0, the paper's; 1, the most a +1-at-success
    return can be, is optimism: every action is tried before one is preferred)."""
    reselect: Reselect = _field("reselect")
    mode: TreeMode = _field("mode")
    step_cap: int = _field("step_cap")
    starts: Starts = _field("starts")
    trq: bool = _field("trq")
    """TRQ (docs/learning.md): plan values choose among tied nodes, goal-specific values
    let each behaviour prefer exits good for what follows it."""
    epsilon_schedule: EpsilonSchedule = _field("epsilon_schedule")
    """How ε changes as a module learns (docs/exploration.md): constant, linear, exponential."""
    epsilon_per: ScheduleUnit = _field("epsilon_per")
    epsilon_span: float = _field("epsilon_span")
    epsilon_floor: float = _field("epsilon_floor")
    temperature: float = _field("temperature")
    """Above 0: Boltzmann action choice, cooled per TOP (``temperature_cooling``)."""
    temperature_cooling: float = _field("temperature_cooling")
    temperature_floor: float = _field("temperature_floor")
    count_bonus: float = _field("count_bonus")
    known_after: int = _field("known_after")
    """Above 0: the behaviour acts on exploration values, optimistic (``initial_q``) until a
    pair is tried this many times; Q (from 0) is what greedy reads (docs/exploration.md)."""
    explore_beta: float = _field("explore_beta")
    """The exploration values' β with ``known_after`` (0: ``beta``'s)."""
    certain_beta: float = _field("certain_beta")
    """With ``known_after``: X's β for a pair whose transitions have all been one (0: none)."""
    explore_fades: bool = _field("explore_fades")
    """With ``known_after``: the exploration values weigh ε / ``epsilon`` against Q."""
    engine: Engine = _field("engine")
    dqn_hidden: int = _field("dqn_hidden")
    """The neural engine's settings (docs/deep.md): network sizes, Adam, replay, targets."""
    dqn_layers: int = _field("dqn_layers")
    dqn_lr: float = _field("dqn_lr")
    dqn_buffer: int = _field("dqn_buffer")
    dqn_batch: int = _field("dqn_batch")
    dqn_train_every: int = _field("dqn_train_every")
    dqn_learning_starts: int = _field("dqn_learning_starts")
    dqn_target_every: int = _field("dqn_target_every")
    dqn_tau: float = _field("dqn_tau")
    dqn_n_step: int = _field("dqn_n_step")
    dqn_grad_clip: float = _field("dqn_grad_clip")
    dqn_cnn: bool = _field("dqn_cnn")
    dqn_shared_torso: bool = _field("dqn_shared_torso")
    dqn_lifted: bool = _field("dqn_lifted")
    """One network per TOP schema and the world's symmetry (``env.lift``), not per ground TOP."""
    device: Device = _field("device")

    def __post_init__(self) -> None:
        for s in LEARNING:
            value = getattr(self, s.name)
            if isinstance(value, enum.Enum):
                value = str(value.value)
            checked = s.check(value)
            if s.enum_type is not None:  # the member, not its text
                checked = s.enum_type(checked)
            object.__setattr__(self, s.name, checked)
        self._check_rules()

    def _check_rules(self) -> None:
        """The rules between settings (each setting's own range is the table's)."""
        if self.monolithic_reward is MonolithicReward.STEP_COST and not self.monolithic:
            raise UsageError("the step-cost reward is the monolithic baseline's: add --monolithic")
        if self.known_after == 0 and (
            self.explore_beta > 0 or self.explore_fades or self.certain_beta > 0
        ):
            raise UsageError(
                "explore_beta, certain_beta and explore_fades shape known_after's exploration "
                "values: set known_after above 0"
            )
        if self.learner in NEURAL_LEARNERS:
            self._check_neural()
            return
        cls = learner_class(self.learner)
        if self.beta_schedule is not BetaSchedule.CONSTANT and cls.kind != Q_LEARNING:
            raise UsageError(
                f"beta_schedule {self.beta_schedule} is one-step Q-learning's (--learner q), "
                f"not {cls.title}'s: a trace moves many pairs by one error, and which count should set its rate is "
                "not settled"
            )
        if self.known_after > 0:
            self._check_known_after(cls.kind, cls.title)
        if self.concurrent:
            require_off_policy(cls)
            if self.monolithic:
                raise UsageError(
                    "concurrent learning needs TOPs; a monolithic learner has one module"
                )
        if self.trq and self.monolithic:
            raise UsageError("TRQ learns over a plan of TOPs; a monolithic learner has none")
        learner_settings(self.learner, **self.learner_kwargs())  # parameters checked now
        self.exploration()  # the schedule's own rules (a floor above its start)
        if self.trq and (self.temperature > 0 or self.count_bonus > 0):
            raise UsageError(
                "TRQ acts on its goal-specific values ε-greedily; Boltzmann exploration and "
                "the count bonus run without --trq"
            )

    def _check_known_after(self, kind: int, title: str) -> None:
        """Exploration values are one-step Q-learning's tables, chosen on ε-greedily."""
        if kind != Q_LEARNING:
            raise UsageError(
                f"known_after is one-step Q-learning's (--learner q), not {title}'s: its "
                "exploration values are learnt by the one-step rule beside Q"
            )
        if self.trq:
            raise UsageError(
                "known_after runs without --trq (TRQ acts on its goal-specific values)"
            )
        if self.temperature > 0:
            raise UsageError(
                "known_after explores ε-greedily on its exploration values; Boltzmann "
                "exploration runs without it"
            )

    def exploration(self) -> ExplorationSchedule:
        """The run's exploration schedule (:mod:`rltops.learning.exploration`)."""
        return ExplorationSchedule(
            epsilon=self.epsilon,
            kind=str(self.epsilon_schedule),
            per=str(self.epsilon_per),
            span=self.epsilon_span,
            floor=self.epsilon_floor,
            temperature=self.temperature,
            cooling=self.temperature_cooling,
            temperature_floor=self.temperature_floor,
            bonus=self.count_bonus,
            fades=self.explore_fades,
        )

    def _check_neural(self) -> None:
        """A neural learner's rules: its settings are the table's ``dqn_*``, not ``--param``."""
        if self.learner_params:
            names = ", ".join(k for k, _ in self.learner_params)
            raise UsageError(
                f"learner {self.learner} takes no --param ({names}); its settings are the "
                "dqn_* settings (rltops settings)"
            )
        if self.beta_schedule is not BetaSchedule.CONSTANT:
            raise UsageError(
                f"beta_schedule {self.beta_schedule} counts a table's (state, action) updates; "
                "a network learns at dqn_lr (Adam)"
            )
        if self.trq:
            raise UsageError("TRQ runs on tables; the neural engine (--learner dqn) has no TRQ")
        if self.concurrent and self.monolithic:
            raise UsageError("concurrent learning needs TOPs; a monolithic learner has one module")
        if self.dqn_lifted and self.monolithic:
            raise UsageError("dqn_lifted ties TOPs' modules; the monolithic baseline has one")
        if self.dqn_lifted and not self.dqn_cnn:
            raise UsageError(
                "dqn_lifted relabels the view's image on its way into the CNN; with dqn_cnn "
                "false the image is flattened into the vector"
            )
        if self.known_after > 0:
            raise UsageError(
                "known_after counts a table's (state, action) updates; a network has none"
            )
        if self.count_bonus > 0:
            raise UsageError(
                "the count bonus counts a table's (state, action) pairs; a network has none "
                "(--learner dqn runs ε schedules and Boltzmann choice)"
            )
        self.exploration()  # the schedule's own rules

    @property
    def neural(self) -> bool:
        """Whether the modules are networks (``--learner dqn``): the neural engine runs."""
        return self.learner in NEURAL_LEARNERS

    def learner_kwargs(self) -> dict[str, ParamValue]:
        """β, γ and the learner's own parameters, as the learner takes them."""
        visits = {"visits": True} if self.beta_schedule is not BetaSchedule.CONSTANT else {}
        return {"beta": self.beta, "gamma": self.gamma, **visits, **dict(self.learner_params)}


@dataclass(frozen=True, eq=False)
class TrialBatch:
    """Trials as arrays, one entry per trial: what :meth:`Executor.trial_batch` returns."""

    steps: np.ndarray
    capped: np.ndarray
    successes: np.ndarray
    failures: np.ndarray
    used: np.ndarray
    """TOP indices run in each trial, in order of first use, padded after ``n_used``."""
    names: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.steps)

    def records(self) -> list[TrialRecord]:
        """The same trials as :class:`TrialRecord` objects."""
        names = self.names
        out = []
        rows = zip(
            self.steps.tolist(),
            self.capped.tolist(),
            self.used.tolist(),
            self.successes.tolist(),
            self.failures.tolist(),
            strict=True,
        )
        for steps, capped, used, successes, failures in rows:
            tops = tuple(names[k] for k in used[1 : 1 + used[0]])
            out.append(TrialRecord(steps, capped, tops, successes, failures))
        return out


@dataclass(frozen=True)
class GreedyPath:
    """A greedy (ε = 0) execution from one state: the states visited and the TOP active at each.

    What :meth:`Executor.greedy_episode` returns on every executor; a continuous world's
    states have no index (``-1`` each, one per step and the start).
    """

    states: tuple[int, ...]
    tops: tuple[str, ...]
    reached: bool
    observation: Any = field(default=None, compare=False, repr=False)
    """Where the episode ended, where the executor keeps it (a continuous world's); else None."""

    @property
    def length(self) -> int:
        """Primitive steps taken."""
        return len(self.states) - 1

    @property
    def tops_used(self) -> tuple[str, ...]:
        """The TOPs that acted, in order of first use (what a one-line summary prints)."""
        return tuple(dict.fromkeys(t for t in self.tops if t != "-"))


@dataclass(frozen=True)
class GreedySuccess:
    """Greedy episodes from held-out starts: how many reached the goal, and their mean length."""

    episodes: int
    reached: int
    mean_length: float
    """Mean primitive steps over the episodes that reached the goal (NaN if none did)."""

    @property
    def rate(self) -> float:
        """The fraction that reached the goal."""
        return self.reached / self.episodes if self.episodes else float("nan")


def monolithic_top(goal: Goal) -> Top:
    """The pseudo-TOP the monolithic baseline learns: everywhere → the goal."""
    return Top(f"monolithic[{goal.name}]", "monolithic", (), (), goal.condition)


def plan_modules(
    domain: Domain, goal: Goal, config: ExecutorConfig, tree: TRTree | None = None
) -> tuple[tuple[Top, ...], TRTree | None]:
    """The TOPs that get modules and the tree that chooses among them (built unless given):
    the domain's TOPs and the goal's TR-tree, or the monolithic baseline's one pseudo-TOP."""
    if config.monolithic:
        return (monolithic_top(goal),), None
    if tree is None:
        tree = build_tree(domain, goal, mode=config.mode.value)
    return domain.tops, tree


@dataclass(frozen=True)
class Capabilities:
    """What an executor can do, declared: callers ask this, never the executor's type."""

    continuous_states: bool
    """Its worlds' states are real vectors (linear modules over tile codings), not indices."""
    abstraction: bool
    """A TOP's ``sees`` narrows its module to those features."""
    trq: bool
    """TRQ (``ExecutorConfig(trq=True)``): plan values and goal-specific values."""
    concurrent: bool
    """Concurrent learning (``ExecutorConfig(concurrent=True)``)."""
    reselect_on_termination: bool
    """``reselect = on-termination``: a TOP runs until it succeeds or fails."""
    every_state: bool
    """Greedy evaluation from any given state (:meth:`Executor.greedy_lengths`,
    :meth:`Executor.goal_distances`, ``trial(start=…)``): the world is tabular."""
    held_out: bool
    """Greedy evaluation from held-out random starts (:meth:`Executor.greedy_success`)."""
    stepwise: bool
    """One greedy decision per observation (:meth:`Executor.greedy_choice`), for callers
    that step the world themselves."""
    policies: bool
    """A TOP may be driven by an external policy instead of its module (``use_policy``)."""
    greedy_ties: str
    """The tie rule :meth:`Executor.greedy_episode` follows when given none (one of
    :data:`TIES`)."""


def library_mismatch(
    saved: Callable[[str], QModule | NetModule | None],
    signatures: Sequence[ModuleSignature],
    where: str,
) -> str | None:
    """Why the saved module (``saved(top)``, e.g. ``library.get``) for one of ``signatures``
    cannot serve it (the first such, in the plan's order), in the library's one wording;
    None when every module kept for these TOPs fits."""
    for sig in signatures:
        found = saved(sig.top)
        if found is None or found.signature is None:
            continue
        problem = mismatch(found.signature, sig, where)
        if problem is not None:
            return problem
    return None


class Executor(ABC):
    """The contract every executor keeps: trials, greedy episodes, a library adopted up front
    and declared :attr:`capabilities`, so that callers never ask an executor's type.

    The shared set-up is here: the goal, its plan of TOPs (:func:`plan_modules`), the run's
    generator, and the library (an empty one until :meth:`adopt` gives another).
    """

    env: Any
    modules: list[QModule | None]
    """Each TOP's module once it has run (or, concurrent, from the start)."""
    engine: Engine
    """The engine that runs this executor's loop (AUTO resolved)."""
    _signatures: list[ModuleSignature]
    _policy: TRPolicy

    def __init__(
        self,
        domain: Domain,
        goal: str | Goal,
        env: Any,
        config: ExecutorConfig,
        rng: np.random.Generator | int | None,
        tree: TRTree | None,
    ) -> None:
        self.domain = domain
        self.goal = domain.goal(goal) if isinstance(goal, str) else goal
        self.env = env
        self.config = config
        self.library = QLibrary()
        self._generator = (
            rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        )
        self.tops, self.tree = plan_modules(domain, self.goal, config, tree)
        self._trials_run = 0
        self.executions = ExecutionLog(self.tops)
        """Each TOP's executions in the learning trials (none for the monolithic baseline)."""

    # -- what it can do ---------------------------------------------------------------------

    @classmethod
    @abstractmethod
    def runs(cls, env: Any) -> bool:
        """Whether this executor runs ``env`` (what the factory chooses by)."""

    @property
    @abstractmethod
    def capabilities(self) -> Capabilities:
        """What this executor can do, in this world."""

    # -- trials -----------------------------------------------------------------------------

    @abstractmethod
    def trial_batch(self, n: int) -> TrialBatch:
        """``n`` learning trials, each from the world's random start, as arrays."""

    def trials(self, n: int) -> list[TrialRecord]:
        """``n`` trials, each from the environment's random start outside the goal (see
        :meth:`trial_batch`, which gives the same trials as arrays)."""
        return self.trial_batch(n).records()

    @abstractmethod
    def trial(self, *, start: int | None = None) -> TrialRecord:
        """One learning trial from a random start (or from state ``start``, where
        :attr:`Capabilities.every_state`)."""

    def statistics(self) -> StatisticsTable:
        """What each TOP's executions in this executor's learning trials did, counted
        (:mod:`rltops.learning.top_stats`): the same for the same seed on every engine."""
        return self.executions.table(self._high_level_atoms)

    def top_executions(self) -> list[TopExecution]:
        """This executor's learning trials' TOP executions, each with the labelled atoms where
        it started and ended, counted (what ``rltops learn --traces`` writes)."""
        return self.executions.executions(self._high_level_atoms)

    def _high_level_atoms(self, h: Hashable) -> frozenset[Atom]:
        """The atoms of a high-level state as :attr:`executions` keys it (here: the atoms)."""
        assert isinstance(h, frozenset)
        return h

    @property
    def trials_run(self) -> int:
        """Learning trials run so far (a library is adopted before the first)."""
        return self._trials_run

    @property
    def growths(self) -> int:
        """How often a trial met a state the TR-tree did not cover, so the planner grew it."""
        return self._policy.growths

    def _epsilons(self) -> list[float]:
        """Each module's ε: the configuration's, or what its module says (it may be changed)."""
        eps = self.config.epsilon
        return [eps if m is None else m.epsilon for m in self.modules]

    def _exploring(self, xs: np.ndarray | None) -> dict[str, tuple[float, float]]:
        """Each TOP's exploration, (ε, temperature), in the schedule's state ``xs`` (None:
        constant ε, each module's own): what an executor's ``exploring()`` reports."""
        if xs is None:
            eps = self._epsilons()
            return {t.name: (eps[k], 0.0) for k, t in enumerate(self.tops)}
        return {
            t.name: (float(xs[k * XS_SIZE + XS_EPSILON]), float(xs[k * XS_SIZE + XS_TEMPERATURE]))
            for k, t in enumerate(self.tops)
        }

    # -- greedy evaluation ------------------------------------------------------------------

    @abstractmethod
    def greedy_episode(
        self,
        observation: Any = None,
        *,
        max_steps: int | None = None,
        ties: str | None = None,
        on_step: StepHook | None = None,
    ) -> GreedyPath:
        """One greedy (ε = 0, no learning) episode, stepping the world from ``observation``
        (where it is, just reset; None: reset it now) until the goal, ``max_steps`` (None:
        the configuration's step cap) or the world's own end; ``ties``: None for the
        executor's own rule (:attr:`Capabilities.greedy_ties`)."""

    def goal_distances(self) -> list[int] | None:
        """Every state's shortest distance to the goal (−1: unreachable), where the world can
        tell (:attr:`Capabilities.every_state` and a world that knows them); else None."""
        return None

    def greedy_lengths(self, starts: Sequence[int]) -> list[int]:
        """The greedy path length from each start state (−1 where it does not reach the goal),
        where :attr:`Capabilities.every_state`."""
        raise UsageError("greedy evaluation from a given state needs a tabular environment")

    def greedy_success(
        self, episodes: int, *, cap: int | None = None, seed: int | None = None
    ) -> GreedySuccess:
        """Greedy episodes from ``episodes`` held-out starts, where
        :attr:`Capabilities.held_out` (the linear executor's)."""
        raise UsageError(
            "greedy episodes from held-out starts are a continuous world's evaluation; "
            "a tabular world is evaluated from every state (greedy_lengths)"
        )

    def greedy_choice(self, observation: Any, *, ties: str = "first") -> tuple[str, int] | None:
        """The active TOP's name and its greedy action for ``observation`` (None at the goal),
        where :attr:`Capabilities.stepwise`."""
        raise UsageError(
            "one greedy choice per observation needs a tabular executor; "
            "a continuous world runs greedy episodes"
        )

    # -- the library ------------------------------------------------------------------------

    def adopt(self, library: QLibrary) -> None:
        """Re-use ``library``'s modules for this plan's TOPs and learn into it from now on.

        Every module the library has for one of these TOPs is checked first: one learnt
        for another behaviour, other features or another state space is a
        :class:`~rltops.learning.ModuleMismatchError` naming both sides, and nothing is
        taken.  Only before the first learning trial (the constructor's ``library=`` is
        this call); modules taken from an earlier library keep their values apart.
        """
        if self._trials_run:
            raise UsageError(
                f"a library is adopted before the first trial; this executor has run "
                f"{self._trials_run}"
            )
        problem = self._library_problem(library)
        if problem is not None:
            raise ModuleMismatchError(problem)
        self._release()
        self.library = library
        self._take(library)

    def _library_problem(self, library: QLibrary) -> str | None:
        """Why ``library`` cannot be adopted (None: it can)."""
        return library_mismatch(library.module, self._signatures, library.where)

    @abstractmethod
    def _release(self) -> None:
        """Give back what an earlier library lent: its modules keep copies of their values,
        the executor's tables start again from their initial values."""

    @abstractmethod
    def _take(self, library: QLibrary) -> None:
        """Take ``library``'s (checked) modules into the executor's tables."""
