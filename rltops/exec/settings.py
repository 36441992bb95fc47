"""The one settings table: every learning and study setting, declared once.

Each :class:`Setting` says its name, kind, default, allowed range, help text and whether it
enters the resume fingerprint.  Everything else is generated from :data:`SETTINGS`:
:class:`~rltops.exec.ExecutorConfig`'s defaults and checks, ``rltops learn``'s flags, the keys
an experiment file takes (at its top, in a configuration or in a phase), the axes a sweep may
vary and the definition a results folder's fingerprint hashes.  One validator
(:meth:`Setting.check`) gives every mistake one style: ``beta must be a number in (0, 1], got 1.5``,
which the readers prefix with the file and line.

Adding a setting is one entry here plus the field in ``ExecutorConfig`` (a test checks that
the two agree): docs/settings.md, "Adding a setting".
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from rltops.errors import UsageError

__all__ = [
    "DEFAULT_STEP_CAP",
    "LEARNING",
    "MAX_STEP_CAP",
    "NEURAL_LEARNERS",
    "PLANNING",
    "SETTINGS",
    "STUDY",
    "TABLE",
    "BetaSchedule",
    "Device",
    "Engine",
    "EpsilonSchedule",
    "Fingerprint",
    "LearnerName",
    "LearntCost",
    "MonolithicReward",
    "ParamValue",
    "Reselect",
    "ScheduleUnit",
    "Setting",
    "SettingError",
    "Starts",
    "TreeMode",
    "default",
    "setting",
]

ParamValue = float | bool
"""A learner parameter's value (``--param KEY=VALUE``, ``params.KEY`` in files)."""

DEFAULT_STEP_CAP = 20_000
"""Primitive steps after which a trial is cut off and reported as capped."""

MAX_STEP_CAP = 2**31 - 1
"""The largest step cap: the trial loop counts steps in 32 bits."""

PAPER_BETA = 0.1
"""The paper's learning rate β (section 5.1); :data:`rltops.learning.DEFAULT_BETA` is the same
number for the learners' own API (a test checks that they agree)."""
PAPER_GAMMA = 0.9
"""The paper's discount γ (section 5.1)."""
PAPER_EPSILON = 0.1
"""The paper's ε-greedy exploration (section 4)."""


class Engine(enum.StrEnum):
    """Which engine runs the trial loop: both run the same algorithm, bit for bit."""

    AUTO = "auto"
    """Compiled where the world offers a transition table and numba is installed; else Python."""
    PYTHON = "python"
    """The loop interpreted by CPython: any environment."""
    COMPILED = "compiled"
    """The loop compiled by numba: tabular environments only."""


class LearnerName(enum.StrEnum):
    """The learners ``--learner`` offers (:data:`rltops.learning.LEARNERS`)."""

    C_TRACE = "c-trace"
    Q = "q"
    Q_LAMBDA = "q-lambda"
    SARSA_LAMBDA = "sarsa-lambda"
    DQN = "dqn"
    """Neural Q-modules (double DQN, docs/deep.md): the neural engine, ``rltops[deep]``."""


NEURAL_LEARNERS = frozenset({LearnerName.DQN})
"""The learners whose modules are networks (:mod:`rltops.exec.neural`), not tables or tiles."""


class Device(enum.StrEnum):
    """Where a neural module's tensors live."""

    CPU = "cpu"
    """The CPU: the measured and reproducible default."""
    CUDA = "cuda"
    """A CUDA GPU, where one and a CUDA build of torch exist (not bit-reproducible)."""


class Reselect(enum.StrEnum):
    """When the plan executor re-reads the tree."""

    EVERY_STEP = "every_step"
    """Every primitive step, as the paper's TR execution does."""
    ON_TERMINATION = "on_termination"
    """Only when the running TOP succeeds or fails."""


class TreeMode(enum.StrEnum):
    """How the TR-tree grows."""

    LAZY = "lazy"
    """Only as far as the states met need (the paper's planner)."""
    UNIVERSAL = "universal"
    """Every node up front."""


class MonolithicReward(enum.StrEnum):
    """What the monolithic baseline is rewarded with."""

    GOAL = "goal"
    """+1 on reaching the goal, 0 elsewhere: the paper's baseline (section 5)."""
    STEP_COST = "step-cost"
    """−1 on every step until the goal: Sutton & Barto's Mountain Car (continuous worlds)."""


class Starts(enum.StrEnum):
    """Where trials start."""

    OUTSIDE_GOAL = "outside_goal"
    """Uniformly over the states where the goal does not hold (every trial has work to do)."""
    ANYWHERE = "anywhere"
    """Uniformly over every state, the paper's "random location in the world": a start where the
    goal already holds is a trial of 0 steps."""


class EpsilonSchedule(enum.StrEnum):
    """How ε changes as a module learns (docs/exploration.md)."""

    CONSTANT = "constant"
    """ε stays where it is set: the paper's exploration."""
    LINEAR = "linear"
    """ε falls by the same amount each unit, reaching ``epsilon_floor`` after ``epsilon_span``."""
    EXPONENTIAL = "exponential"
    """ε halves every ``epsilon_span`` units, never below ``epsilon_floor``."""


class BetaSchedule(enum.StrEnum):
    """How a table's learning rate moves (docs/exploration.md)."""

    CONSTANT = "constant"
    """Every update at β: the paper's."""
    VISITS = "visits"
    """Q-learning: an update at max(β, 1/n), ``n`` the pair's updates so far (a sample average
    until 1/n falls to β)."""
    POLYNOMIAL = "polynomial"
    """Q-learning: an update at max(β, n^−¾) (Even-Dar & Mansour's polynomial rate: early,
    bootstrapped targets weigh less than in a sample average)."""


class ScheduleUnit(enum.StrEnum):
    """What a unit of ε decay is."""

    EPISODE = "episode"
    """Each learning trial (episode) that ends: every module's ε decays together."""
    STEP = "step"
    """Each step a module acts in: its own ε decays."""


class LearntCost(enum.StrEnum):
    """What the planner prices a TOP by (:mod:`rltops.learning.costs`, docs/models.md)."""

    DECLARED = "declared"
    """The ``.tops`` file's ``cost`` (1 unless declared): no statistics read."""
    DURATION = "duration"
    """The mean length in primitive steps of the TOP's successful executions."""
    FAILURE = "failure"
    """``−log`` of its success rate, Laplace-smoothed: ``(s + 1) / (s + f + 2)``."""


class SettingError(UsageError):
    """A setting's value outside its kind or range: one line, ``NAME must be …, got …``."""


class Fingerprint(enum.StrEnum):
    """Whether a setting enters the definition a results folder's fingerprint hashes."""

    ALWAYS = "always"
    """Always written: a changed value is a different experiment."""
    CHANGED = "changed"
    """Written only where it differs from its default: settings added after results folders
    existed, so that those folders still match (and resume) when the setting is left alone."""
    NEVER = "never"
    """Never: results do not depend on it (the engine gives bit-identical numbers)."""


Kind = Literal["float", "int", "bool", "choice", "params"]
Scope = Literal["learning", "study", "planning"]


@dataclass(frozen=True)
class Setting:
    """One setting: its name (``snake_case`` in files, ``--kebab-case`` as a flag), kind,
    default, range and help; ``scope``: learning settings are ``ExecutorConfig`` fields and may be
    set per phase, study settings (runs, trials, seed) shape the whole study, planning settings
    shape how ``rltops plan`` prices the tree."""

    name: str
    kind: Kind
    default: Any
    help: str
    scope: Scope = "learning"
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    enum_type: type[enum.StrEnum] | None = None
    """A choice setting's enum: its values are the choices, and a config holds its members."""
    fingerprint: Fingerprint = Fingerprint.ALWAYS

    @property
    def choices(self) -> tuple[str, ...]:
        """A choice setting's values, in the enum's order (none for other kinds)."""
        return () if self.enum_type is None else tuple(m.value for m in self.enum_type)

    @property
    def key(self) -> str:
        """The key in experiment and sweep files (``params`` for the learner's parameters)."""
        return "params" if self.name == "learner_params" else self.name

    @property
    def flag(self) -> str:
        """The command-line flag (``--initial-q``); learner parameters are ``--param``."""
        return "--param" if self.kind == "params" else "--" + self.name.replace("_", "-")

    def describe(self) -> str:
        """What a value must be, as the error messages and the docs' table say it."""
        if self.kind == "bool":
            return "true or false (no quotes)"
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        if self.kind == "params":
            return "a table of learner parameters (numbers or true/false)"
        noun = "a whole number" if self.kind == "int" else "a number"
        if self.low is None and self.high is None:
            return f"{noun} (finite)"
        if self.high is None:
            return f"{noun} {'>' if self.low_open else '≥'} {_num(self.low)}"
        left = "(" if self.low_open else "["
        right = ")" if self.high_open else "]"
        return f"{noun} in {left}{_num(self.low)}, {_num(self.high)}{right}"

    def check(self, value: Any, where: str = "") -> Any:
        """``value`` converted to the setting's type, or :class:`SettingError` naming it."""
        label = where or self.key
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise SettingError(f"{label} must be true or false (no quotes), got {value!r}")
            return value
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise SettingError(f"{label} must be {self.describe()}, got {value!r}")
            return value
        if self.kind == "params":
            return check_params(value, label)
        return self._number(value, label)

    def _number(self, value: Any, label: str) -> float | int:
        whole = isinstance(value, int) and not isinstance(value, bool)
        number = whole or isinstance(value, float)
        if self.kind == "int" and isinstance(value, float) and value.is_integer():
            value, whole = int(value), True
        if not number or (self.kind == "int" and not whole) or not math.isfinite(value):
            raise SettingError(f"{label} must be {self.describe()}, got {value!r}")
        too_low = self.low is not None and (
            value < self.low or (self.low_open and value == self.low)
        )
        too_high = self.high is not None and (
            value > self.high or (self.high_open and value == self.high)
        )
        if too_low or too_high:
            raise SettingError(f"{label} must be {self.describe()}, got {value!r}")
        return int(value) if self.kind == "int" else float(value)


def _num(value: float | None) -> str:
    return f"{value:,}" if isinstance(value, int) or (value or 0) > 9999 else f"{value:g}"


def check_params(value: Any, where: str = "params") -> tuple[tuple[str, ParamValue], ...]:
    """Learner parameters (a mapping or pairs) as sorted-as-given pairs, each a finite number
    or a boolean; which names a learner takes is its own check (``learner_settings``)."""
    if value is None:
        return ()
    if isinstance(value, Mapping):
        items: Sequence[Any] = list(value.items())
    elif isinstance(value, list | tuple):
        items = value
    else:
        raise SettingError(f"{where} must be a table of learner parameters, got {value!r}")
    out: list[tuple[str, ParamValue]] = []
    for pair in items:
        if not isinstance(pair, Sequence) or len(pair) != 2:
            raise SettingError(f"{where} must be a table of learner parameters, got {value!r}")
        k, v = pair
        if isinstance(v, bool) or (isinstance(v, int | float) and math.isfinite(v)):
            out.append((str(k), v))
        else:
            raise SettingError(f"{where}.{k} must be a finite number or true/false, got {v!r}")
    return tuple(out)


_A = Fingerprint.ALWAYS
_C = Fingerprint.CHANGED
LEARNING: tuple[Setting, ...] = (
    # the order is the fingerprinted definition's (keep it: resumable folders depend on it)
    Setting("learner", "choice", str(LearnerName.C_TRACE),
            "the learner of every module (the paper's C-Trace)", enum_type=LearnerName),
    Setting("learner_params", "params", (),
            "the learner's own parameters, e.g. lam = 0.5 or every_visit = true"),
    Setting("monolithic", "bool", False,
            "one Q-module over the whole state space (the paper's baseline)"),
    Setting("concurrent", "bool", False,
            "update every TOP whose pre-image held, not only the running one (section 6)"),
    Setting("trq", "bool", False,
            "TRQ: learn which tied node to follow and exits good for what follows"),
    Setting("epsilon", "float", PAPER_EPSILON,
            "ε-greedy exploration: the chance of a random action", low=0.0, high=1.0),
    Setting("beta", "float", PAPER_BETA, "learning rate β", low=0.0, high=1.0, low_open=True),
    Setting("beta_schedule", "choice", str(BetaSchedule.CONSTANT),
            "constant β (the paper's), or visits: Q-learning's update at max(β, 1/n), n the "
            "pair's updates so far (a tile-coded weight's own), or polynomial: at "
            "max(β, n^-3/4)", enum_type=BetaSchedule,
            fingerprint=Fingerprint.CHANGED),
    Setting("gamma", "float", PAPER_GAMMA, "discount γ", low=0.0, high=1.0),
    Setting("step_cap", "int", DEFAULT_STEP_CAP,
            "primitive steps per trial at most; a trial cut there is reported as capped",
            low=1, high=MAX_STEP_CAP),
    Setting("starts", "choice", str(Starts.OUTSIDE_GOAL),
            "trial starts: uniform outside the goal, or anywhere (the paper's)",
            enum_type=Starts),
    Setting("reselect", "choice", str(Reselect.EVERY_STEP),
            "re-read the tree every step (the paper's) or only when the running TOP ends",
            enum_type=Reselect),
    Setting("mode", "choice", str(TreeMode.LAZY),
            "TR-tree growth: as far as the states met need, or every node up front",
            enum_type=TreeMode),
    Setting("monolithic_reward", "choice", str(MonolithicReward.GOAL),
            "the monolithic baseline's reward: +1 at the goal (the paper's) or -1 per step",
            enum_type=MonolithicReward, fingerprint=Fingerprint.CHANGED),
    Setting("initial_q", "float", 0.0,
            "where fresh modules' Q-values start (0, the paper's; 1 is optimism)",
            fingerprint=Fingerprint.CHANGED),
    Setting("epsilon_schedule", "choice", str(EpsilonSchedule.CONSTANT),
            "how ε changes: constant (the paper's), or decaying linearly or exponentially "
            "to epsilon_floor", enum_type=EpsilonSchedule, fingerprint=_C),
    Setting("epsilon_per", "choice", str(ScheduleUnit.EPISODE),
            "a unit of ε decay: each episode (every module), or each step a module acts "
            "(its own)", enum_type=ScheduleUnit, fingerprint=_C),
    Setting("epsilon_span", "float", 1000.0,
            "units of decay: linear, until ε reaches the floor; exponential, ε's half-life",
            low=0.0, low_open=True, fingerprint=_C),
    Setting("epsilon_floor", "float", 0.0,
            "the least ε a decaying schedule reaches (at most epsilon)",
            low=0.0, high=1.0, fingerprint=_C),
    Setting("temperature", "float", 0.0,
            "above 0: Boltzmann (softmax) action choice at this starting temperature "
            "instead of ε-greedy", low=0.0, fingerprint=_C),
    Setting("temperature_cooling", "float", 1.0,
            "the factor a module's temperature is multiplied by each time its TOP terminates",
            low=0.0, high=1.0, low_open=True, fingerprint=_C),
    Setting("temperature_floor", "float", 0.0,
            "the least temperature cooling reaches", low=0.0, fingerprint=_C),
    Setting("count_bonus", "float", 0.0,
            "c of a count-based bonus: a module acts on Q(s, a) + c / sqrt(1 + n(s, a)), "
            "n its visits of the pair (with known_after: on the exploration values, n the "
            "pair's updates; tile-coded: the fewest updates of its active weights)",
            low=0.0, fingerprint=_C),
    Setting("known_after", "int", 0,
            "above 0: exploration values apart from Q (Q-learning's, tables or tiles): the behaviour "
            "acts on values that start at initial_q and stay there for a pair tried fewer "
            "than this many times; Q starts at 0 and is what greedy reads",
            low=0, high=1_000_000, fingerprint=_C),
    Setting("explore_beta", "float", 0.0,
            "with known_after: the exploration values' learning rate (with beta_schedule "
            "visits, the β of their max(β, 1/n)); 0: beta's", low=0.0, high=1.0, fingerprint=_C),
    Setting("certain_beta", "float", 0.0,
            "with known_after: the exploration values' learning rate for a pair whose "
            "transitions have all been the same so far (next state, end, reward); 0: "
            "explore_beta's for every pair; tile-coded modules never see a pair twice",
            low=0.0, high=1.0, fingerprint=_C),
    Setting("explore_fades", "bool", False,
            "with known_after: the behaviour acts on Q + (ε now / epsilon)·(exploration "
            "values − Q), so the optimism is spent on ε's schedule", fingerprint=_C),
    Setting("engine", "choice", str(Engine.AUTO),
            "the trial loop's engine: compiled (numba) where it can run, or python; "
            "identical results", enum_type=Engine, fingerprint=Fingerprint.NEVER),
    # the neural engine's (--learner dqn, docs/deep.md); new, so written only when changed
    Setting("dqn_hidden", "int", 64, "units of each hidden layer of a neural module",
            low=1, high=65536, fingerprint=Fingerprint.CHANGED),
    Setting("dqn_layers", "int", 2, "hidden layers of a neural module's MLP (after the CNN)",
            low=1, high=16, fingerprint=Fingerprint.CHANGED),
    Setting("dqn_lr", "float", 0.001, "Adam's learning rate of the neural modules",
            low=0.0, high=1.0, low_open=True, fingerprint=Fingerprint.CHANGED),
    Setting("dqn_buffer", "int", 50_000, "transitions the replay keeps (oldest dropped first)",
            low=1, high=MAX_STEP_CAP, fingerprint=Fingerprint.CHANGED),
    Setting("dqn_batch", "int", 32, "minibatch size of each module's update",
            low=1, high=65536, fingerprint=Fingerprint.CHANGED),
    Setting("dqn_train_every", "int", 1, "environment steps between updates (each: every module)",
            low=1, high=MAX_STEP_CAP, fingerprint=Fingerprint.CHANGED),
    Setting("dqn_learning_starts", "int", 500,
            "environment steps stored before the first update", low=0, high=MAX_STEP_CAP,
            fingerprint=Fingerprint.CHANGED),
    Setting("dqn_target_every", "int", 500,
            "environment steps between target-network updates", low=1, high=MAX_STEP_CAP,
            fingerprint=Fingerprint.CHANGED),
    Setting("dqn_tau", "float", 1.0,
            "target update: target += tau (online - target); 1 copies (a hard update), "
            "below 1 is Polyak averaging", low=0.0, high=1.0, low_open=True,
            fingerprint=Fingerprint.CHANGED),
    Setting("dqn_n_step", "int", 1, "n of the n-step returns (cut where the TOP terminates)",
            low=1, high=100, fingerprint=Fingerprint.CHANGED),
    Setting("dqn_grad_clip", "float", 10.0,
            "each module's gradient norm is clipped to this (0: no clipping)", low=0.0,
            fingerprint=Fingerprint.CHANGED),
    Setting("dqn_cnn", "bool", True,
            "images through the CNN (false: flattened into the MLP, as SB3's MlpPolicy)",
            fingerprint=Fingerprint.CHANGED),
    Setting("dqn_shared_torso", "bool", False,
            "one torso shared by every TOP, a head each (else one whole network per TOP)",
            fingerprint=Fingerprint.CHANGED),
    Setting("dqn_lifted", "bool", False,
            "one network per TOP schema over the world's symmetry (MiniGrid: colour): a ground "
            "TOP's module is its schema's, reading the view relabelled so its own colours come "
            "first (docs/minigrid.md)", fingerprint=Fingerprint.CHANGED),
    Setting("device", "choice", str(Device.CPU),
            "where neural modules run: cpu (reproducible) or cuda", enum_type=Device,
            fingerprint=Fingerprint.CHANGED),
)  # fmt: skip
"""The learning settings: one per :class:`~rltops.exec.ExecutorConfig` field, in this order."""

STUDY: tuple[Setting, ...] = (
    Setting("runs", "int", 20, "independent runs", scope="study", low=1),
    Setting("trials", "int", 400, "trials per run (per phase, in an experiment)",
            scope="study", low=1),
    Setting("seed", "int", 0, "the seed of every random choice", scope="study", low=0),
)  # fmt: skip
"""The study settings: how many runs and trials, and the seed."""

SETTINGS: tuple[Setting, ...] = LEARNING + STUDY
"""The learning and study settings: what experiments, sweeps and ``rltops learn`` take."""

PLANNING: tuple[Setting, ...] = (
    Setting("learnt_cost", "choice", str(LearntCost.DECLARED),
            "what the planner prices each TOP by: its declared cost, or (with --stats) its "
            "mean duration or -log of its smoothed success rate", scope="planning",
            enum_type=LearntCost, fingerprint=Fingerprint.NEVER),
)  # fmt: skip
"""The planning settings (``rltops plan``, ``rltops.plan``): not a learning run's."""

TABLE: tuple[Setting, ...] = SETTINGS + PLANNING
"""The whole table (docs/settings.md is generated from it: ``rltops settings``)."""

_BY_NAME = {s.name: s for s in SETTINGS}  # the planning ones are not a run's: PLANNING
_ALIASES = {"params": "learner_params"}
"""Files and sweeps write ``params``; the config field is ``learner_params``."""


def setting(name: str) -> Setting:
    """The setting called ``name`` (``params`` is ``learner_params``), or a one-line error."""
    found = _BY_NAME.get(_ALIASES.get(name, name))
    if found is None:
        known = ", ".join(s.name for s in SETTINGS)
        raise SettingError(f"unknown setting {name!r} (settings: {known})")
    return found


def default(name: str) -> Any:
    """The default of the setting called ``name``: the one place defaults are written."""
    return setting(name).default


def table_rows() -> list[dict[str, str]]:
    """The table as rows (name, flag, kind and range, default, fingerprint, help): for the
    docs and ``rltops settings``."""
    rows = []
    for s in TABLE:
        rows.append(
            {
                "name": s.key,
                "flag": s.flag if s.kind != "params" else "--param KEY=VALUE",
                "value": s.describe(),
                "default": _shown(s.default),
                "scope": s.scope,
                "fingerprint": str(s.fingerprint),
                "help": s.help,
            }
        )
    return rows


def _shown(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if value == ():
        return "none"
    if isinstance(value, int) and value > 9999:
        return f"{value:,}"
    return str(value)


def table_markdown() -> str:
    """The table in Markdown, as ``docs/settings.md`` holds it (a test keeps the two the same)."""
    head = "| setting | flag | value | default | scope | fingerprint | what it is |"
    lines = [head, "|---|---|---|---|---|---|---|"]
    for row in table_rows():
        cells = [f"`{row['name']}`", f"`{row['flag']}`", row["value"], f"`{row['default']}`"]
        cells += [row["scope"], row["fingerprint"], row["help"].replace("|", "\\|")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
