"""The learners: C-Trace (the paper's), one-step Q-learning, Watkins' Q(λ) and SARSA(λ).

Every learner is driven the same way, one call per primitive step on plain
ints, for the module it is attached to::

    learner.observe(s, a, r, s_next, terminal, explored)   # r from the TOP's schema
    ...
    learner.end_episode()                        # the trial ended or the TOP stopped running

``terminal`` is true when the schema's reinforcement is non-zero (success or
failure of this TOP); the learner then closes its episode itself.  Otherwise
the executor calls :meth:`Learner.end_episode` when it stops feeding the module
without a terminal (goal reached by another TOP, step cap, another TOP chosen):
the learner then bootstraps from max_a Q(s_next).  A transition that does not
start where the previous one ended also closes the previous episode that way.

The update rules themselves are :mod:`rltops.learning.rules`, written once
over flat arrays: these classes hold one module's share of those arrays, and
the trial loop (:mod:`rltops.exec.kernel`) calls the same rules for every
module of a run.  The rules and the C-Trace derivation are in
``docs/learning.md``.
"""

from __future__ import annotations

import inspect
from typing import ClassVar

from rltops.errors import UsageError
from rltops.learning import rules as R
from rltops.learning.arrays import LearnerArrays, LearnerSpec
from rltops.learning.qmodule import DEFAULT_BETA, DEFAULT_GAMMA, QModule

__all__ = [
    "DEFAULT_MAX_SEGMENT",
    "LEARNERS",
    "CTrace",
    "Learner",
    "QLearning",
    "SarsaLambda",
    "WatkinsQLambda",
    "learner_class",
    "learner_settings",
    "make_learner",
    "require_off_policy",
]

ParamValue = float | bool

DEFAULT_MAX_SEGMENT = 0
"""C-Trace's default bound on a segment's length: none (segments end where exploration begins)."""


def _unit(name: str, value: float, *, open_low: bool = False) -> float:
    low_ok = value > 0.0 if open_low else value >= 0.0
    if not (low_ok and value <= 1.0):
        interval = "(0, 1]" if open_low else "[0, 1]"
        raise UsageError(f"{name} must be in {interval}, not {value}")
    return float(value)


class Learner:
    """One learning rule attached to one Q-module; subclasses name the rule and its parameters.

    ``on_policy`` learners assume the actions they see are their own module's
    ε-greedy choices, so they cannot learn concurrently (paper, section 6).
    """

    name: ClassVar[str]
    title: ClassVar[str]
    kind: ClassVar[int]
    on_policy: ClassVar[bool] = False

    def __init__(
        self, module: QModule, *, beta: float = DEFAULT_BETA, gamma: float = DEFAULT_GAMMA
    ) -> None:
        self.module = module
        self.beta = _unit("beta", beta, open_low=True)
        self.gamma = _unit("gamma", gamma)
        module.learner = self.describe()
        self._arrays = LearnerArrays(self.spec(), 1, module.n_states, module.n_actions)
        module.adopt(self._arrays.table(0))

    def spec(self) -> LearnerSpec:
        """The rule and its parameters as the trial loop reads them."""
        return LearnerSpec(self.kind, self.beta, self.gamma)

    def observe(
        self, s: int, a: int, r: float, s_next: int, terminal: bool, explored: bool | None = None
    ) -> None:
        """Learn from one transition of this module's TOP (action ``a`` taken in ``s``).

        ``explored``: whether this module chose ``a`` by its ε coin (``True``) or
        greedily (``False``); ``None`` when another module chose it (concurrent
        learning) or it is not known.  Only C-Trace's coin rule reads it.
        """
        arrays = self._arrays
        m = self.module
        coin = R.NOT_ACTING if explored is None else R.COIN_FIRED if explored else R.COIN_HELD
        R.observe(
            arrays.floats.py, arrays.ints.py, 0, m.n_states, m.n_actions, s, a, float(r),
            s_next, bool(terminal), coin,
        )  # fmt: skip

    def end_episode(self) -> None:
        """Close the open episode without a terminal: bootstrap from max_a Q(s_next)."""
        m, arrays = self.module, self._arrays
        R.end_episode(arrays.floats.py, arrays.ints.py, 0, m.n_states, m.n_actions)

    def params(self) -> dict[str, ParamValue]:
        """The parameters, as saved in a Q-library manifest."""
        return {"beta": self.beta, "gamma": self.gamma}

    def describe(self) -> dict[str, str | ParamValue]:
        """Name and parameters, as saved in a Q-library manifest."""
        return {"name": self.name, **self.params()}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v}" for k, v in self.params().items())
        return f"{type(self).__name__}({self.module.name or '(unnamed)'}, {args})"


class QLearning(Learner):
    """One-step Q-learning (Watkins, 1989).

    Q(s,a) += β (r + γ max_a' Q(s',a') − Q(s,a)), with the bootstrap term 0 at a terminal.
    """

    name = "q"
    title = "Q-learning"
    kind = R.Q_LEARNING

    def __init__(
        self,
        module: QModule,
        *,
        beta: float = DEFAULT_BETA,
        gamma: float = DEFAULT_GAMMA,
        visits: bool = False,
    ) -> None:
        """``visits``: each update at max(β, 1/n), ``n`` the pair's updates so far (sample
        averages first, then β; docs/exploration.md)."""
        if not isinstance(visits, bool):
            raise UsageError(f"visits must be true or false, got {visits!r}")
        self.visits = visits
        super().__init__(module, beta=beta, gamma=gamma)

    def spec(self) -> LearnerSpec:
        """One-step Q-learning, with β by visits when asked."""
        return LearnerSpec(self.kind, self.beta, self.gamma, visits=self.visits)

    def params(self) -> dict[str, ParamValue]:
        """β and γ, and ``visits`` only when set (a constant-β manifest is as before)."""
        return {**super().params(), **({"visits": True} if self.visits else {})}


class CTrace(Learner):
    """C-Trace (Pendrith & Ryan, 1996) as corrected truncated returns.

    Transitions gather in a segment that closes where exploration begins, at
    a terminal, or when the episode ends otherwise.  On closing, the return is
    computed backward from a seed — max_a Q at the state where exploration
    began, 0 at a terminal, max_a Q(s_next) when truncated — and each pair
    moves with step β toward the return that followed it: at its first visit
    in the segment (default) or at every visit, latest first.

    Where exploration begins (``coin``, on by default): for the module whose
    TOP is acting, where its ε coin fired — the paper's "random exploratory
    action chosen with probability 1 in 10", so segments average 1/ε
    transitions; for a module learning concurrently from another TOP's
    actions (it has no coin), at any action that is not its *unique* argmax.
    ``coin=False`` is the argmax rule: a segment closes at an action outside
    the argmax, ties counting as greedy (``docs/learning.md`` measures both).

    Variants (all off by default):

    ``cut_ties``
        with the argmax rule, a tied greedy action also closes the segment:
        only the *unique* argmax continues a trace.  The correction at a tie
        is max Q(s) = Q(s, a), so nothing is lost in value, but a zero (or
        otherwise tied) row bootstraps instead of passing on an actual return.
    ``lam``
        λ < 1 mixes one-step targets into the segment's returns:
        G_i = r_i + γ ((1 − λ) max Q(s_{i+1}) + λ G_{i+1}), the offline
        forward view of Watkins' Q(λ); λ = 1 is C-Trace, λ = 0 offline Q-learning.
    ``correct_taken``
        at a cut the seed is Q(s, a) of the exploratory action taken there
        instead of max_a Q(s) (a SARSA-like correction; not off-policy sound).
    ``max_segment``
        n > 0 also closes a segment once it holds n transitions, as a
        truncation seeded with max_a Q(s_next): every return is a corrected
        return of at most n steps (0: unbounded).
    """

    name = "c-trace"
    title = "C-Trace"
    kind = R.C_TRACE

    def __init__(
        self,
        module: QModule,
        *,
        beta: float = DEFAULT_BETA,
        gamma: float = DEFAULT_GAMMA,
        every_visit: bool = False,
        cut_ties: bool = False,
        lam: float = 1.0,
        correct_taken: bool = False,
        max_segment: int = DEFAULT_MAX_SEGMENT,
        coin: bool = True,
    ) -> None:
        if max_segment < 0 or int(max_segment) != max_segment:
            raise UsageError(f"max_segment must be a whole number >= 0, not {max_segment}")
        self.max_segment = int(max_segment)
        self.coin = bool(coin)
        if self.coin and cut_ties:
            raise UsageError("cut_ties belongs to the argmax rule: use it with coin=false")
        self.every_visit = bool(every_visit)
        self.cut_ties = bool(cut_ties)
        self.lam = _unit("lam", lam)
        self.correct_taken = bool(correct_taken)
        super().__init__(module, beta=beta, gamma=gamma)

    def spec(self) -> LearnerSpec:
        """C-Trace's kind and variants as the trial loop reads them."""
        return LearnerSpec(
            self.kind,
            self.beta,
            self.gamma,
            lam=self.lam,
            every_visit=self.every_visit,
            cut_ties=self.cut_ties,
            correct_taken=self.correct_taken,
            max_segment=self.max_segment,
            coin=self.coin,
        )

    def params(self) -> dict[str, ParamValue]:
        """The parameters, the variants only when they are on, as saved in a manifest."""
        out: dict[str, ParamValue] = {
            **super().params(),
            "coin": self.coin,
            "every_visit": self.every_visit,
        }
        if self.cut_ties:
            out["cut_ties"] = True
        if self.lam != 1.0:
            out["lam"] = self.lam
        if self.correct_taken:
            out["correct_taken"] = True
        out["max_segment"] = self.max_segment
        return out

    @property
    def segment_length(self) -> int:
        """Transitions waiting in the open segment."""
        return self._arrays.module_len(0)


class _TraceLearner(Learner):
    """Replacing eligibility traces (Singh & Sutton, 1996), stored by last visit time.

    With replacing traces the trace of a pair is (γλ)^(t − last visit), so the
    pairs and their visit times are the whole trace; a pair leaves once its
    weight fell below ``trace_cutoff``.
    """

    def __init__(
        self,
        module: QModule,
        *,
        beta: float = DEFAULT_BETA,
        gamma: float = DEFAULT_GAMMA,
        lam: float = 0.9,
        trace_cutoff: float = 1e-3,
        replacing: bool = True,
    ) -> None:
        """``replacing``: a visit sets the pair's trace to 1 (else adds 1, accumulating traces:
        linear modules over tile codings only, docs/continuous.md)."""
        self.lam = _unit("lam", lam)
        self.replacing = bool(replacing)
        if not 0.0 < trace_cutoff < 1.0:
            raise UsageError(f"trace_cutoff must be in (0, 1), not {trace_cutoff}")
        self.trace_cutoff = float(trace_cutoff)
        super().__init__(module, beta=beta, gamma=gamma)

    def spec(self) -> LearnerSpec:
        """The trace rule's kind, λ and cut-off as the trial loop reads them."""
        return LearnerSpec(
            self.kind, self.beta, self.gamma, lam=self.lam, trace_cutoff=self.trace_cutoff
        )

    def params(self) -> dict[str, ParamValue]:
        """The parameters, as saved in a Q-library manifest."""
        out: dict[str, ParamValue] = {
            **super().params(),
            "lam": self.lam,
            "trace_cutoff": self.trace_cutoff,
        }
        if not self.replacing:
            out["replacing"] = False
        return out


class WatkinsQLambda(_TraceLearner):
    """Watkins' Q(λ): Q-learning's δ = r + γ max Q(s') − Q(s,a) spread along traces.

    Traces are cut (all zeroed) when the action taken is not greedy for this
    module, so every update is a return of greedy actions: off-policy.
    """

    name = "q-lambda"
    title = "Watkins' Q(λ)"
    kind = R.Q_LAMBDA


class SarsaLambda(_TraceLearner):
    """SARSA(λ): δ = r + γ Q(s', a') − Q(s,a) with a' the action actually taken next.

    The update of a transition waits for the next one (which brings a'); at a
    terminal the target is r, at a truncation r + γ max Q(s').  On-policy.
    """

    name = "sarsa-lambda"
    title = "SARSA(λ)"
    kind = R.SARSA_LAMBDA
    on_policy = True


LEARNERS: dict[str, type[Learner]] = {
    cls.name: cls for cls in (CTrace, QLearning, WatkinsQLambda, SarsaLambda)
}
"""Learners by the name ``--learner`` takes."""


def learner_class(name: str) -> type[Learner]:
    """The learner registered as ``name``; the error lists the known learners."""
    try:
        return LEARNERS[name]
    except KeyError:
        known = ", ".join(LEARNERS)
        raise UsageError(f"unknown learner {name!r} (learners: {known})") from None


def learner_settings(
    name: str, **params: ParamValue
) -> tuple[LearnerSpec, dict[str, str | ParamValue]]:
    """A learner's rule as the trial loop reads it, and its manifest description (checked)."""
    learner = make_learner(name, QModule(1, 1, epsilon=0.0, rng=0), **params)
    return learner.spec(), learner.describe()


def make_learner(name: str, module: QModule, **params: ParamValue) -> Learner:
    """``make_learner("c-trace", module, every_visit=True)``; unknown parameters are errors."""
    cls = learner_class(name)
    known = [
        p.name
        for p in inspect.signature(cls.__init__).parameters.values()
        if p.kind is inspect.Parameter.KEYWORD_ONLY
    ]
    unknown = sorted(set(params) - set(known))
    if unknown:
        raise UsageError(
            f"learner {name} has no parameter {', '.join(unknown)} "
            f"(its parameters: {', '.join(known)})"
        )
    try:
        return cls(module, **params)
    except TypeError as exc:
        raise UsageError(f"learner {name}: {exc}") from None


def require_off_policy(learner: str | type[Learner]) -> None:
    """Refuse concurrent learning with an on-policy learner, as the paper does (section 6)."""
    cls = learner_class(learner) if isinstance(learner, str) else learner
    if cls.on_policy:
        others = ", ".join(n for n, c in LEARNERS.items() if not c.on_policy)
        raise UsageError(
            f"{cls.title} ({cls.name}) is on-policy: it can only learn the behaviour being "
            f"executed, so it cannot learn concurrently; use an off-policy learner ({others})"
        )
