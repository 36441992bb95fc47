"""Exploration that ends: each module's ε or temperature as a schedule, over one flat array.

Constant ε-greedy exploration (the paper's ε = 0.1) never stops exploring, so on-line reward
stays below what the greedy policy collects.  An :class:`ExplorationSchedule` says how a
module's exploration changes as it learns:

* **ε decaying** linearly or exponentially, per step the module acts or per episode, down
  to a floor (``epsilon_schedule``, ``epsilon_per``, ``epsilon_span``, ``epsilon_floor``);
* **Boltzmann (softmax)** action choice, ``P(a) ∝ exp(Q(s, a) / T)``, with a temperature
  per module cooled by a factor each time that module's TOP terminates, as Dietterich's
  MAXQ-Q cooled each subtask's (``temperature``, ``temperature_cooling``,
  ``temperature_floor``);
* a **count-based bonus**: the module acts on ``Q(s, a) + c / √(1 + n(s, a))``, ``n`` its
  own count of taking ``a`` in ``s`` (``count_bonus``).

The state lives in one float64 array (:meth:`ExplorationSchedule.state`), laid out for ``K``
modules over ``A`` actions as

``xs[k·XS_SIZE + XS_*]``
    module ``k``'s ε, ``A / ε``, ``1 / (1 − ε)`` and temperature (0: ε-greedy);
``xs[K·XS_SIZE + XP_*]``
    the schedule's parameters;
``xs[K·XS_SIZE + XP_SIZE ...]``
    ``A`` floats of scratch (the values a choice is made on), then the visit counts of every
    module's table (the bonus only), at the module's own table offset.

The functions below are plain Python over that array and scalars: the tabular trial loop
(:mod:`rltops.exec.kernel`) and the tile-coded one (:mod:`rltops.exec.linear_loop`) call them
as they are on the Python engine and compiled by numba on the compiled one, so both engines
give bit-identical schedules (only ``+ − × ÷``, ``max``, ``√`` and ``exp``, each IEEE-exact or
libm's on both).  Any other engine (the neural one) calls the same object:
:meth:`ExplorationSchedule.choose`, :meth:`~ExplorationSchedule.after_step`,
:meth:`~ExplorationSchedule.after_episode` and :meth:`~ExplorationSchedule.after_termination`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rltops.errors import UsageError

__all__ = [
    "KIND_CONSTANT",
    "KIND_EXPONENTIAL",
    "KIND_LINEAR",
    "XP_BONUS",
    "XP_SIZE",
    "XS_EPSILON",
    "XS_INV",
    "XS_SCALE",
    "XS_SIZE",
    "XS_TEMPERATURE",
    "ExplorationSchedule",
    "boltzmann_index",
    "chooses_by_schedule",
    "cool",
    "count_offset",
    "decay_after_episode",
    "decay_after_step",
    "decays_per_step",
    "explore_weight",
    "set_epsilon",
]

# per module, at xs[k * XS_SIZE + ...]
XS_EPSILON = 0
XS_SCALE = 1  # A / ε (0 at ε = 0)
XS_INV = 2  # 1 / (1 − ε) (0 at ε = 1)
XS_TEMPERATURE = 3  # > 0: Boltzmann at this temperature; 0: ε-greedy
XS_SIZE = 4

# the parameters, at xs[n_modules * XS_SIZE + ...]
XP_KIND = 0  # KIND_*
XP_PER_EPISODE = 1  # 1: ε decays per episode, 0: per step the module acts
XP_RATE = 2  # linear: subtracted per unit; exponential: the factor per unit
XP_FLOOR = 3  # ε never decays below it
XP_COOLING = 4  # the temperature's factor per termination of the module's TOP
XP_TEMPERATURE_FLOOR = 5
XP_BONUS = 6  # c of the count-based bonus c / √(1 + n(s, a)) (0: none)
XP_N_ACTIONS = 7
XP_EPSILON = 8  # ε at the schedule's start
XP_FADES = 9  # 1: exploration values (known_after) weigh ε / XP_EPSILON against Q
XP_SIZE = 10

KIND_CONSTANT = 0
KIND_LINEAR = 1
KIND_EXPONENTIAL = 2

Array = Any
"""A flat buffer: ``array.array`` on the Python engine, a numpy array on the compiled one."""


def set_epsilon(xs: Array, k: int, eps: float, n_actions: int) -> None:
    """Module ``k``'s ε, with the two quotients the ε-greedy choice reads (``A / ε``,
    ``1 / (1 − ε)``), computed as the executors always have."""
    b = k * XS_SIZE
    xs[b + XS_EPSILON] = eps
    xs[b + XS_SCALE] = n_actions / eps if eps > 0 else 0.0
    xs[b + XS_INV] = 1.0 / (1.0 - eps) if eps < 1 else 0.0


def _decay(xs: Array, k: int, p: int) -> None:
    """One unit of module ``k``'s ε decay (linear: minus the rate; exponential: times it)."""
    eps = xs[k * XS_SIZE + XS_EPSILON]
    floor = xs[p + XP_FLOOR]
    if eps <= floor:
        return
    linear = xs[p + XP_KIND] == KIND_LINEAR
    eps = eps - xs[p + XP_RATE] if linear else eps * xs[p + XP_RATE]
    set_epsilon(xs, k, max(eps, floor), int(xs[p + XP_N_ACTIONS]))


def decays_per_step(xs: Array, n_modules: int) -> bool:
    """Whether ε decays per step a module acts (else :func:`decay_after_step` does nothing):
    the parameters never change, so a loop asks once, not every step."""
    p = n_modules * XS_SIZE
    return bool(xs[p + XP_KIND] != KIND_CONSTANT and xs[p + XP_PER_EPISODE] == 0)


def chooses_by_schedule(xs: Array, n_modules: int) -> bool:
    """Whether a module may choose by softmax or the bonus rather than plain ε-greedy (a
    temperature > 0, or a bonus).  A temperature only cools (:func:`cool` leaves 0 alone), so
    ``False`` holds for as long as the state is carried on: a loop asks once, not every step."""
    if xs[n_modules * XS_SIZE + XP_BONUS] > 0:
        return True
    for k in range(n_modules):  # noqa: SIM110 - numba compiles loops, not generators
        if xs[k * XS_SIZE + XS_TEMPERATURE] > 0:
            return True
    return False


def decay_after_step(xs: Array, n_modules: int, k: int) -> None:
    """Module ``k`` acted (learning): its ε decays one unit if it decays per step."""
    if decays_per_step(xs, n_modules):
        _decay(xs, k, n_modules * XS_SIZE)


def decay_after_episode(xs: Array, n_modules: int) -> None:
    """A learning episode (trial) ended: every module's ε decays one unit if it decays per
    episode."""
    p = n_modules * XS_SIZE
    if xs[p + XP_KIND] != KIND_CONSTANT and xs[p + XP_PER_EPISODE] != 0:
        for k in range(n_modules):
            _decay(xs, k, p)


def cool(xs: Array, n_modules: int, k: int) -> None:
    """Module ``k``'s TOP terminated (learning): its temperature cools by the factor, to the
    floor (MAXQ-Q's per-subtask cooling)."""
    b = k * XS_SIZE + XS_TEMPERATURE
    t = xs[b]
    if t > 0:
        p = n_modules * XS_SIZE
        xs[b] = max(t * xs[p + XP_COOLING], xs[p + XP_TEMPERATURE_FLOOR])


def explore_weight(xs: Array, n_modules: int, k: int) -> float:
    """How much module ``k``'s exploration values (``known_after``) weigh against Q in the
    values it acts on, ``Q + w·(X̃ − Q)``: 1, or with ``explore_fades`` ε now over ε at the
    start (1 where that was 0), so the optimism is spent on ε's schedule."""
    p = n_modules * XS_SIZE
    e0 = xs[p + XP_EPSILON]
    if xs[p + XP_FADES] == 0 or e0 <= 0:
        return 1.0
    return xs[k * XS_SIZE + XS_EPSILON] / e0  # type: ignore[no-any-return]


def scratch_offset(n_modules: int) -> int:
    """Where the ``A`` floats of scratch start (the values a choice is made on)."""
    return n_modules * XS_SIZE + XP_SIZE


def count_offset(n_modules: int, n_actions: int) -> int:
    """Where the visit counts start: module ``k``'s n(s, a) is at this plus its table offset
    plus ``s·A + a``."""
    return n_modules * XS_SIZE + XP_SIZE + n_actions


def boltzmann_index(v: Array, base: int, n: int, u: float, temperature: float) -> int:
    """The softmax choice on ``v[base : base + n]`` at ``temperature`` (> 0) with one uniform
    ``u``: the first ``j`` whose cumulative weight ``Σ exp((v − max) / T)`` exceeds ``u·Σ``."""
    m = v[base]
    for j in range(1, n):
        if v[base + j] > m:
            m = v[base + j]
    total = 0.0
    for j in range(n):
        total += math.exp((v[base + j] - m) / temperature)
    target = u * total
    acc = 0.0
    for j in range(n):
        acc += math.exp((v[base + j] - m) / temperature)
        if target < acc:
            return j
    return n - 1


JITTABLE = (
    set_epsilon,
    _decay,
    decays_per_step,
    chooses_by_schedule,
    decay_after_step,
    decay_after_episode,
    cool,
    explore_weight,
    scratch_offset,
    count_offset,
    boltzmann_index,
)
"""The functions the compiled engines register with numba (callees first)."""


@dataclass(frozen=True)
class ExplorationSchedule:
    """How every module of a run explores: ε (constant or decaying), Boltzmann, a bonus.

    The defaults are the paper's constant ε-greedy exploration; ``kind`` is ``"constant"``,
    ``"linear"`` (ε falls by ``(epsilon − floor) / span`` a unit, reaching the floor after
    ``span`` units) or ``"exponential"`` (ε halves every ``span`` units, to the floor); the unit
    is a step the module acts (``per="step"``) or an episode (``per="episode"``).
    ``temperature > 0`` chooses by softmax instead of ε-greedy, the temperature multiplied by
    ``cooling`` each time the module's TOP terminates, never below ``temperature_floor``.
    ``bonus > 0`` adds ``bonus / √(1 + n(s, a))`` to the values the module acts on.
    """

    epsilon: float = 0.1
    kind: str = "constant"
    per: str = "episode"
    span: float = 1000.0
    floor: float = 0.0
    temperature: float = 0.0
    cooling: float = 1.0
    temperature_floor: float = 0.0
    bonus: float = 0.0
    fades: bool = False
    """Exploration values (``known_after``) weigh ε / ``epsilon`` against Q
    (:func:`explore_weight`)."""

    def __post_init__(self) -> None:
        if self.kind not in ("constant", "linear", "exponential"):
            raise UsageError(
                f"epsilon_schedule must be constant, linear or exponential, got {self.kind!r}"
            )
        if self.per not in ("step", "episode"):
            raise UsageError(f"epsilon_per must be step or episode, got {self.per!r}")
        if self.kind != "constant" and self.floor > self.epsilon:
            raise UsageError(
                f"epsilon_floor ({self.floor:g}) is above epsilon ({self.epsilon:g}): "
                "a decaying ε starts at epsilon and falls to the floor"
            )
        if self.temperature > 0 and self.temperature_floor > self.temperature:
            raise UsageError(
                f"temperature_floor ({self.temperature_floor:g}) is above temperature "
                f"({self.temperature:g}): the temperature starts there and cools to the floor"
            )

    @property
    def decays(self) -> bool:
        """Whether anything changes as the run learns (else the state can be rebuilt at will)."""
        return (
            self.kind != "constant"
            or (self.temperature > 0 and self.cooling != 1.0)
            or self.bonus > 0
        )

    def rate(self) -> float:
        """The number a unit of decay applies: subtracted (linear) or multiplied (exponential)."""
        if self.kind == "linear":
            return (self.epsilon - self.floor) / self.span
        if self.kind == "exponential":
            return float(0.5 ** (1.0 / self.span))
        return 1.0

    def state(self, n_modules: int, n_actions: int, counts: int = 0) -> np.ndarray:
        """A fresh state array for ``n_modules`` modules (every one at the start of the
        schedule), with room for ``counts`` visit counts (the bonus's, one per table entry)."""
        xs = np.zeros(count_offset(n_modules, n_actions) + (counts if self.bonus > 0 else 0))
        for k in range(n_modules):
            set_epsilon(xs, k, self.epsilon, n_actions)
            xs[k * XS_SIZE + XS_TEMPERATURE] = self.temperature
        p = n_modules * XS_SIZE
        xs[p + XP_KIND] = ("constant", "linear", "exponential").index(self.kind)
        xs[p + XP_PER_EPISODE] = 1.0 if self.per == "episode" else 0.0
        xs[p + XP_RATE] = self.rate()
        xs[p + XP_FLOOR] = self.floor
        xs[p + XP_COOLING] = self.cooling
        xs[p + XP_TEMPERATURE_FLOOR] = self.temperature_floor
        xs[p + XP_BONUS] = self.bonus
        xs[p + XP_N_ACTIONS] = n_actions
        xs[p + XP_EPSILON] = self.epsilon
        xs[p + XP_FADES] = 1.0 if self.fades else 0.0
        return xs

    # -- for engines that run their own loop (the neural one) -------------------------------

    def choose(
        self, xs: np.ndarray, k: int, values: np.ndarray, u: float, counts: np.ndarray | None = None
    ) -> tuple[int, bool]:
        """Module ``k``'s action on its action ``values`` with one uniform ``u``, and whether it
        explored (a random ε action, or one not greedy on ``values``); ``counts``: n(s, ·) for
        the bonus.  Ties among greedy actions go to the first (an engine with its own tie rule
        breaks them itself)."""
        v = np.asarray(values, dtype=np.float64)
        n = len(v)
        greedy = int(np.argmax(v))
        if self.bonus > 0 and counts is not None:
            v = v + self.bonus / np.sqrt(1.0 + np.asarray(counts, dtype=np.float64))
        t = float(xs[k * XS_SIZE + XS_TEMPERATURE])
        if t > 0:
            a = boltzmann_index(v, 0, n, u, t)
        else:
            eps = float(xs[k * XS_SIZE + XS_EPSILON])
            if u < eps:
                a = min(int(u * xs[k * XS_SIZE + XS_SCALE]), n - 1)
                return a, True
            a = int(np.argmax(v))
        return a, bool(values[a] < values[greedy])

    def after_step(self, xs: np.ndarray, n_modules: int, k: int) -> None:
        """Module ``k`` acted in a learning step (:func:`decay_after_step`)."""
        decay_after_step(xs, n_modules, k)

    def after_episode(self, xs: np.ndarray, n_modules: int) -> None:
        """A learning episode ended (:func:`decay_after_episode`)."""
        decay_after_episode(xs, n_modules)

    def after_termination(self, xs: np.ndarray, n_modules: int, k: int) -> None:
        """Module ``k``'s TOP terminated in a learning step (:func:`cool`)."""
        cool(xs, n_modules, k)

    def epsilons(self, units: int) -> list[float]:
        """ε after 0, 1, …, ``units`` units of decay, as a module's state steps through them
        (what the tests compare against hand-computed sequences)."""
        xs = self.state(1, 2)
        out = [float(xs[XS_EPSILON])]
        for _ in range(units):
            p = XS_SIZE
            if xs[p + XP_KIND] != KIND_CONSTANT:
                _decay(xs, 0, p)
            out.append(float(xs[XS_EPSILON]))
        return out
