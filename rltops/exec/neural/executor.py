"""The neural executor: a TR-tree over K network Q-modules, learnt concurrently from one replay.

:class:`NeuralExecutor` keeps the executor contract (:class:`~rltops.exec.contract.Executor`)
for ``--learner dqn``.  Each primitive step: the world's atoms give the high-level state (the
goal, the TR-tree's active TOP, cached per set of atoms, the tree grown where it does not
cover a state met); the active TOP's network chooses ε-greedily on the encoded observation
(:mod:`rltops.exec.neural.spaces`); the transition is stored once with its atoms before and
after (:mod:`rltops.exec.neural.replay`); every ``dqn_train_every`` steps each module takes
one double-DQN step from its own minibatch, all K in one batched pass
(:mod:`rltops.exec.neural.dqn`).  A module learns from the transitions where its TOP acted,
or, with ``concurrent``, from every transition where its pre-image held, whoever acted.

Reproducible: the networks' initial weights, the minibatches, ε's coins and the starts come
from the run's numpy generator (four streams), torch runs deterministic algorithms on one
thread, so the same seed gives the same weights and steps in any process.
"""

from __future__ import annotations

import dataclasses
import functools
import operator
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, ParamSpec, TypeVar

import numpy as np
import torch

from rltops.envs import is_episodic, is_tabular, knows_distances, settable
from rltops.errors import RltopsError, UsageError
from rltops.exec import kernel as K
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
from rltops.exec.core import Engine, TrialRecord, TRPolicy, UniformStream
from rltops.exec.lifting import Lift
from rltops.exec.neural.dqn import Batch, DoubleDQN
from rltops.exec.neural.lifted import LiftedViews
from rltops.exec.neural.networks import NetShape, StackedQ
from rltops.exec.neural.replay import Conditions, Replay
from rltops.exec.neural.spaces import Encoder, observation_reader
from rltops.exec.settings import LearnerName, MonolithicReward, Reselect, Starts
from rltops.learning import ModuleSignature, QLibrary
from rltops.learning.exploration import XS_EPSILON, XS_SIZE, XS_TEMPERATURE
from rltops.learning.netmodule import NetModule
from rltops.learning.schema import StateTables
from rltops.model import Atom, Domain, Goal, Top
from rltops.planning import TRTree

__all__ = ["NeuralExecutor", "ObservationPolicy", "set_up_torch"]

ObservationPolicy = Callable[[Any], int]
"""An external behaviour for one TOP: the world's observation → an action index (an SB3 model
through :func:`rltops.exec.neural.sb3.sb3_policy`)."""

Encoded = tuple[np.ndarray, np.ndarray | None]
P = ParamSpec("P")
R = TypeVar("R")


def set_up_torch(device: str) -> torch.device:
    """Deterministic algorithms on one thread (a job's reproducibility), and the device; CUDA
    where it is asked for and missing is refused in one line."""
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)
    if device == "cuda" and not torch.cuda.is_available():
        raise UsageError("device cuda: this torch has no CUDA device (use --device cpu)")
    return torch.device(device)


_DENORMAL = torch.tensor([1e-39], dtype=torch.float32)
"""A float32 below the least normal one: it survives ``× 1`` only while denormals are kept."""


def _flushing_denormals() -> bool:
    """Whether this thread flushes denormal floats to zero now (torch offers no getter)."""
    return bool((_DENORMAL * 1.0).item() == 0.0)


_ENGINE = threading.local()
"""``depth``: how many :func:`flushed_denormals` blocks this thread is inside (an update
inside a trial asks no second time)."""


@contextmanager
def flushed_denormals() -> Iterator[None]:
    """Denormal floats flushed to zero while the neural engine computes (Adam's decaying
    moments would otherwise run about 30 × slower), and the caller's setting back afterwards:
    the process's floating-point state is not changed for the code around it (numpy, a
    property-based test's subnormal floats)."""
    depth = getattr(_ENGINE, "depth", 0)
    before = depth > 0 or _flushing_denormals()
    if not before:
        torch.set_flush_denormal(True)
    _ENGINE.depth = depth + 1
    try:
        yield
    finally:
        _ENGINE.depth = depth
        if not before:
            torch.set_flush_denormal(False)


def _flushing(method: Callable[P, R]) -> Callable[P, R]:
    """``method`` run under :func:`flushed_denormals`; inside one already, called as it is
    (an update of the per-step loop pays nothing for it)."""

    @functools.wraps(method)
    def run(*args: P.args, **kwargs: P.kwargs) -> R:
        if getattr(_ENGINE, "depth", 0):
            return method(*args, **kwargs)
        with flushed_denormals():
            return method(*args, **kwargs)

    return run


@dataclass
class _High:
    """One high-level state: its atom bits, whether the goal holds, the active TOP's code and
    each TOP's reinforcement on arriving there."""

    bits: np.ndarray
    goal: bool
    active: int
    rew: np.ndarray
    atoms: frozenset[Atom] = frozenset()
    """Its atoms (what the execution statistics record)."""


@dataclass(frozen=True)
class _Space:
    """The world as a neural module's signature sees it."""

    state_space_id: str
    actions: tuple[str, ...]
    n_states: int = 1


class NeuralExecutor(Executor):
    """Runs trials of one goal over K neural Q-modules (``--learner dqn``): docs/deep.md.

    The contract of :class:`~rltops.exec.contract.Executor`: modules the ``library`` has for
    these TOPs (networks of the same shape over the same encoder, checked when adopted) are
    re-used and learn on; missing ones start from the run's initial weights and join the
    library when their TOP first acts (``concurrent``: from the start).
    """

    def __init__(
        self,
        domain: Domain,
        goal: str | Goal,
        env: Any,
        config: ExecutorConfig | None = None,
        *,
        library: QLibrary | None = None,
        rng: np.random.Generator | int | None = None,
        tree: TRTree | None = None,
    ) -> None:
        cfg = config or ExecutorConfig(learner=LearnerName.DQN)
        _refuse(cfg, domain)
        super().__init__(domain, goal, env, cfg, rng, tree)
        self.device = set_up_torch(str(cfg.device))
        self.engine = Engine.PYTHON
        self.n_modules = len(self.tops)
        self.n_actions = len(env.actions)
        space, self._raw = observation_reader(env)
        self.encoder = Encoder(space, cnn=cfg.dqn_cnn)
        self.step_cost = cfg.monolithic_reward is MonolithicReward.STEP_COST
        self.lifted = LiftedViews(self.device)
        """Each module's group and relabelled view (``dqn_lifted``; else every module its own)."""
        self._check_lifting()
        self._set_up_high_level()
        self.lifted.extend([self._lift(t) for t in self.tops], [t.name for t in self.tops])
        self._set_up_networks()
        self._set_up_replay()
        self.modules: list[NetModule | None] = [None] * self.n_modules  # type: ignore[assignment]
        network = self.shape.describe(self.encoder.describe())
        where = _Space(str(env.state_space_id), tuple(env.actions))
        self._signatures = [
            dataclasses.replace(
                ModuleSignature.for_top(t, domain.environment, where),
                network=lifted_network(network, self.lifted.lifts[k]),
            )
            for k, t in enumerate(self.tops)
        ]
        self._policies: dict[int, ObservationPolicy] = {}
        self.exploration = cfg.exploration()
        """ε (or the temperature) per module as the run learns (rltops/learning/exploration.py)."""
        self._xs = self.exploration.state(self.n_modules, self.n_actions)
        self.steps_total = 0
        """Environment steps of learning trials so far (the replay's clock)."""
        self.adopt(self.library if library is None else library)

    # -- set-up -----------------------------------------------------------------------------

    def _check_lifting(self) -> None:
        """``dqn_lifted`` needs a world that declares its symmetry and a view through the CNN."""
        if not self.config.dqn_lifted:
            return
        if not callable(getattr(self.env, "lift", None)):
            raise UsageError(
                f"dqn_lifted ties the modules of TOPs that differ by a symmetry the world "
                f"declares (env.lift); {type(self.env).__name__} declares none (MiniGrid's "
                "worlds do: colour)"
            )
        if self.encoder.image_shape is None:
            raise UsageError(
                "dqn_lifted relabels the view's image on its way into the CNN; this world's "
                "observation has no image"
            )

    def _lift(self, top: Top) -> Lift | None:
        """``top``'s lift with ``dqn_lifted`` (the world's, asked once per TOP), else None."""
        if not self.config.dqn_lifted:
            return None
        cache: dict[str, Lift | None] = self.__dict__.setdefault("_lifts_of", {})
        if top.name not in cache:
            lift = self.env.lift(top)
            if lift is not None and not isinstance(lift, Lift):
                raise UsageError(
                    f"{type(self.env).__name__}.lift({top.name}) gave {lift!r}, not a Lift"
                )
            cache[top.name] = lift
        return cache[top.name]

    def _tie(self) -> None:
        """Every lifted group's members made copies of its first (weights, optimiser state),
        and tied from now on."""
        for k in range(self.n_modules):
            first = self.lifted.first_member(k)
            if first != k:
                self.learner.copy_module(first, k)
        self.learner.tie_modules(self.lifted.groups if self.config.dqn_lifted else None)

    def _set_up_high_level(self) -> None:
        """The schema's tables, the tree's policy, the atoms' bits and the streams."""
        cfg, domain = self.config, self.domain
        self._tables = StateTables(
            self.tops, self.goal.condition, domain.facts, 1, monolithic=cfg.monolithic
        )
        self._policy = TRPolicy(self.tree, self.tops, self._tables, 1)
        self.conditions = Conditions(
            self.tops, self.goal.condition, domain.facts, domain.static_predicates
        )
        self._high: dict[frozenset[Atom], _High] = {}
        seeds = self._generator.integers(0, 2**63 - 1, size=5, dtype=np.int64).tolist()
        self._init_rng = np.random.default_rng(seeds[0])
        self._stream = UniformStream(np.random.default_rng(seeds[1]), as_list=True)
        self._sample_rng = np.random.default_rng(seeds[2])
        self._reset_rng = np.random.default_rng(seeds[3])
        self._eval_seed = int(seeds[4])
        self._eval_stream = UniformStream(np.random.default_rng([self._eval_seed, 1]), as_list=True)

    def _set_up_networks(self) -> None:
        """The K online networks (initial weights kept for :meth:`_release`), the learner."""
        cfg = self.config
        self.shape = NetShape(
            self.encoder.width, self.encoder.image_shape, cfg.dqn_hidden, cfg.dqn_layers,
            self.n_actions, self.encoder.image_high,
        )  # fmt: skip
        self.shape.cnn_out()  # an image too small is refused now
        self.net = StackedQ(
            self.shape, self.n_modules, shared_torso=cfg.dqn_shared_torso,
            rng=self._init_rng, device=self.device,
        )  # fmt: skip
        self.learner = DoubleDQN(
            self.net, lr=cfg.dqn_lr, grad_clip=cfg.dqn_grad_clip, tau=cfg.dqn_tau
        )
        self._tie()
        self._initial = [self.net.module_arrays(k) for k in range(self.n_modules)]

    def _set_up_replay(self) -> None:
        cfg = self.config
        self.replay = Replay(
            cfg.dqn_buffer, self.encoder.width, self.encoder.image_shape, self.conditions,
            self.n_modules,
        )  # fmt: skip

    @classmethod
    def runs(cls, env: Any) -> bool:
        """Any world with an observation a module can read (chosen by ``--learner dqn``)."""
        try:
            observation_reader(env)
        except UsageError:
            return False
        return True

    @property
    def capabilities(self) -> Capabilities:
        """Networks over any observation: concurrent learning, greedy choices, external
        policies; evaluated from every state where the world is a settable table that knows
        its distances, else from held-out starts (:meth:`greedy_success` runs on any)."""
        env = self.env
        every_state = is_tabular(env) and knows_distances(env) and settable(env)
        return Capabilities(
            continuous_states=not is_tabular(env),
            abstraction=False,
            trq=False,
            concurrent=True,
            reselect_on_termination=False,
            every_state=every_state,
            held_out=not every_state,
            stepwise=True,
            policies=True,
            greedy_ties="first",
        )

    # -- the library ------------------------------------------------------------------------

    def _library_problem(self, library: QLibrary) -> str | None:
        """The modules' check, and a shared torso's: its modules must share one torso."""
        problem = super()._library_problem(library)
        if problem is None and self.net.shared:
            torsos = []
            for sig in self._signatures:
                found = library.network(sig.top)
                if found is not None:
                    torso = {k: v for k, v in found.params.items() if k not in self.shape.head()}
                    torsos.append((sig.top, torso))
            for top, torso in torsos[1:]:
                first_top, first = torsos[0]
                if any(not np.array_equal(first[k], torso[k]) for k in first):
                    return (
                        f"Q-modules {first_top!r} and {top!r} in {library.where} have different "
                        "torsos; a shared torso (dqn_shared_torso) re-uses modules learnt together"
                    )
        return problem

    def _release(self) -> None:
        """Modules of the earlier library keep their arrays; the slices back to their start."""
        for k in range(self.n_modules):
            self.modules[k] = None
            self.net.load_module(k, self._initial[k])
            self.learner.reset_module(k)
        self.learner.target.copy_from(self.net)

    def _take(self, library: QLibrary) -> None:
        """The library's (checked) networks into the slices; concurrent: every module now.
        A lifted group takes one network for all its members: the first member's own, else
        (a TOP whose colours this library never met) one learnt for another member of the
        same group (:meth:`kin`)."""
        chosen: dict[int, NetModule] = {}
        groups = self.lifted.groups
        for k, sig in enumerate(self._signatures):
            found = library.network(sig.top)
            if found is None:
                continue
            found.epsilon = self.config.epsilon
            self.modules[k] = found
            chosen.setdefault(int(groups[k]), found)
        for k, sig in enumerate(self._signatures):
            g = int(groups[k])
            if g not in chosen and self.lifted.lifts[k] is not None:
                kin = self.kin(library, sig)
                if kin is not None:
                    chosen[g] = kin
            if g in chosen:
                self.net.load_module(k, chosen[g].params)
        self.learner.target.copy_from(self.net)
        if self.config.concurrent:
            for k in range(self.n_modules):
                self._make(k)

    @staticmethod
    def kin(library: QLibrary, sig: ModuleSignature) -> NetModule | None:
        """A network in ``library`` for another TOP of the lifted group ``sig`` names (the
        same network, lifted as the same group, over the same view and actions), or None."""
        for module in library.networks():
            other = module.signature
            if (other.network, other.state_space, other.actions) == (
                sig.network, sig.state_space, sig.actions
            ):  # fmt: skip
                return module
        return None

    def _make(self, k: int) -> None:
        if self.modules[k] is None and k not in self._policies:
            module = NetModule(
                self._signatures[k], self.net.module_arrays(k), epsilon=self.config.epsilon
            )
            module.learner = self._description()
            self.modules[k] = module
            self.library.add(module)

    def _description(self) -> dict[str, str | float | bool]:
        """The learner as a manifest records it."""
        cfg = self.config
        return {
            "name": str(LearnerName.DQN),
            "gamma": cfg.gamma,
            "lr": cfg.dqn_lr,
            "n_step": cfg.dqn_n_step,
            "batch": cfg.dqn_batch,
            "target_every": cfg.dqn_target_every,
            "tau": cfg.dqn_tau,
            "hidden": cfg.dqn_hidden,
            "layers": cfg.dqn_layers,
            "cnn": cfg.dqn_cnn,
            "shared_torso": cfg.dqn_shared_torso,
        }

    def _sync(self) -> None:
        """The modules' arrays from the networks (what the library saves)."""
        for k, module in enumerate(self.modules):
            if module is not None:
                module.load_arrays(self.net.module_arrays(k))

    def use_policy(self, top: str | Top, policy: ObservationPolicy) -> None:
        """Drive ``top`` by ``policy`` (observation → action) instead of its network: it acts
        as the policy says (no exploration) and its module learns nothing and is not saved."""
        name = top if isinstance(top, str) else top.name
        names = [t.name for t in self.tops]
        if name not in names:
            raise UsageError(f"no TOP {name!r} in the plan (TOPs: {', '.join(names)})")
        if not callable(policy):
            raise UsageError(f"policy for {name} is not callable: {policy!r}")
        k = names.index(name)
        self._policies[k] = policy
        self.modules[k] = None

    # -- the high level ---------------------------------------------------------------------

    def _state(self, observation: Any) -> _High:
        """The observation's high-level state, its row made the first time it is met."""
        atoms = self.env.atoms(observation)
        found = self._high.get(atoms)
        if found is None:
            goal, _pre, rew = self._tables.row(atoms)
            found = _High(
                self.conditions.bits(atoms), bool(goal), K.GOAL, rew.astype(np.int64), atoms
            )
            self._high[atoms] = found
            if not goal:
                found.active = self._active(atoms)
        return found

    def _active(self, atoms: frozenset[Atom]) -> int:
        """The active TOP's code, the tree grown if it does not cover ``atoms``."""
        code = self._policy.code(atoms)
        if code == K.UNKNOWN:
            self._policy.cover(atoms)  # an error where the planner cannot
            code = self._policy.code(atoms)
            for seen, high in self._high.items():  # a grown tree may change earlier choices
                if not high.goal:
                    high.active = self._policy.code(seen)
        if code == K.UNCOVERED_STATE:
            raise RltopsError(
                f"no TOP of the plan applies in the state {sorted(map(str, atoms))} "
                "and the planner cannot cover it"
            )
        return code

    # -- acting -----------------------------------------------------------------------------

    def _encode(self, observation: Any) -> Encoded:
        return self.encoder.encode(self._raw(observation))

    def _values(self, k: int, encoded: Encoded) -> np.ndarray:
        """Module ``k``'s Q-values for one encoded observation."""
        vec, img = encoded
        img = self.lifted.view(k, img)
        with torch.no_grad():
            v = torch.from_numpy(vec).to(self.device).view(1, 1, -1)
            i = None if img is None else torch.from_numpy(img).to(self.device)[None, None]
            out = self.net.forward(v, i, self.net.slice_flat(k))
        return out.reshape(-1).to("cpu").numpy()

    def _greedy(
        self, k: int, observation: Any, encoded: Encoded, stream: UniformStream | None
    ) -> int:
        """Module ``k``'s greedy action (or its policy's); ties: the first, or at random by
        ``stream``."""
        policy = self._policies.get(k)
        if policy is not None:
            return _checked(policy(observation), self.n_actions, self.tops[k].name)
        row = self._values(k, encoded)
        if stream is None:
            return int(np.argmax(row))
        ties = np.flatnonzero(row == row.max())
        return int(ties[int(stream.next() * len(ties))]) if len(ties) > 1 else int(ties[0])

    def _act(self, k: int, observation: Any, encoded: Encoded) -> int:
        """The exploration schedule's choice with one uniform number: ε-greedy (``u < ε``
        explores, ``u / ε`` picks; the network is not even asked) or Boltzmann's."""
        if k in self._policies:
            return self._greedy(k, observation, encoded, None)
        u = self._stream.next()
        xs = self._xs
        hot = xs[k * XS_SIZE + XS_TEMPERATURE] > 0
        if not hot and u < xs[k * XS_SIZE + XS_EPSILON]:
            values = np.zeros(self.n_actions)
        else:
            values = self._values(k, encoded)
        return self.exploration.choose(xs, k, values, u)[0]

    # -- trials -----------------------------------------------------------------------------

    def _start(self) -> Any:
        goal = self.goal.condition if self.config.starts is Starts.OUTSIDE_GOAL else None
        return self.env.reset(self._reset_rng, avoid=goal)

    @_flushing
    def _run_trial(self, observation: Any, *, learn: bool, cap: int,
                   on_step: Callable[[int, int, Any], None] | None = None,
                   stream: UniformStream | None = None) -> tuple[TrialRecord, list[int], Any]:  # fmt: skip
        """One episode from ``observation``: learning (ε-greedy, stored, updates) or greedy;
        returns its record, the state indices met (tabular worlds) and where it ended."""
        env = self.env
        episodic = is_episodic(env)
        tabular = is_tabular(env)
        high = self._state(observation)
        enc = self._encode(observation)
        trial = self._trials_run
        steps = successes = failures = 0
        used: list[int] = []
        states = [env.state_index(observation)] if tabular else [-1]
        capped = False
        stats = learn and not self.config.monolithic
        running = -1  # the TOP whose execution is recorded, from seg_start at step seg_t
        seg_start, seg_t = high.atoms, 0
        while not high.goal:
            if steps >= cap:
                capped = True
                break
            k = high.active
            if stats and k != running:
                if running >= 0:
                    self.executions.add(
                        running, seg_start, high.atoms, K.SEG_INTERRUPTED, steps - seg_t
                    )
                running, seg_start, seg_t = k, high.atoms, steps
            if k not in used:
                used.append(k)
                if learn:
                    self._make(k)
            if on_step is not None:
                on_step(steps, k, observation)
            a = (
                self._act(k, observation, enc)
                if learn
                else self._greedy(k, observation, enc, stream)
            )
            observation = env.step(a)
            after = self._state(observation)
            nxt = self._encode(observation)
            steps += 1
            outcome = int(after.rew[k])
            successes += outcome > 0
            failures += outcome < 0
            if learn:  # a lifted group explores as one: its schedule counts the group's steps
                for m in self.lifted.members(k):
                    self.exploration.after_step(self._xs, self.n_modules, m)
                    if outcome != 0:
                        self.exploration.after_termination(self._xs, self.n_modules, m)
            if stats and outcome != 0:
                code = K.SEG_SUCCESS if outcome > 0 else K.SEG_FAILURE
                self.executions.add(k, seg_start, after.atoms, code, steps - seg_t)
                running = -1
            ended = episodic and env.episode_over
            if learn:
                terminated = bool(episodic and env.terminated)
                self._store(enc, a, nxt, (high, after), k, (trial, steps), terminated)
            if tabular:
                states.append(env.state_index(observation))
            high, enc = after, nxt
            if ended:
                capped = not high.goal
                break
        if stats and running >= 0:  # the trial ended while the TOP ran: interrupted
            self.executions.add(running, seg_start, high.atoms, K.SEG_INTERRUPTED, steps - seg_t)
        names = tuple(self.tops[k].name for k in used)
        return TrialRecord(steps, capped, names, successes, failures), states, observation

    def _store(self, enc: Encoded, action: int, nxt: Encoded, highs: tuple[_High, _High],
               actor: int, where: tuple[int, int], terminated: bool) -> None:  # fmt: skip
        """Store the transition, then learn and update the targets on their schedules."""
        cfg = self.config
        before, after = highs
        if cfg.concurrent:
            _r, _t, eligible = self.conditions.relabel(before.bits[None], after.bits[None])
            learns = eligible[0].copy()
        else:
            learns = np.zeros(self.n_modules, dtype=bool)
            learns[actor] = True
        for k in self._policies:
            learns[k] = False
        self.replay.add(enc, action, nxt, (before.bits, after.bits), actor, where, terminated,
                        learns)  # fmt: skip
        self.steps_total += 1
        t = self.steps_total
        if t < cfg.dqn_learning_starts:
            return
        if t % cfg.dqn_train_every == 0:
            self.learn_once()
        if t % cfg.dqn_target_every == 0:
            self.learner.update_target()

    @_flushing
    def learn_once(self) -> np.ndarray:
        """One update of every module that has transitions to learn from; their losses (K)."""
        cfg = self.config
        allowed = np.array([k not in self._policies for k in range(self.n_modules)])
        weight = None
        if self.net.shared:  # one minibatch, one torso pass, K heads
            rows, weight = self.replay.sample_shared(self._sample_rng, cfg.dqn_batch, allowed)
            active = np.asarray(weight.any(axis=1), dtype=bool)
            index = np.broadcast_to(rows, weight.shape)
        else:
            index, active = self.replay.sample(self._sample_rng, cfg.dqn_batch, allowed)
        if not active.any():
            return np.zeros(self.n_modules)
        batch = self._batch_tensors(index, active, weight)
        return self.learner.update(batch).to("cpu").numpy()

    def _batch_tensors(
        self, index: np.ndarray, active: np.ndarray, weight: np.ndarray | None
    ) -> Batch:
        """The relabelled minibatch of every module as tensors (K × B; with ``weight``, one
        minibatch for all: its observations 1 × B, each module's rows marked K × B)."""
        cfg, rp, dev = self.config, self.replay, self.device
        ns = rp.n_step(index, active, cfg.dqn_n_step, cfg.gamma, step_cost=self.step_cost)
        rows = index[:1] if weight is not None else index
        last = ns.last[:1] if weight is not None and (ns.last == ns.last[:1]).all() else ns.last
        img = nimg = img_rows = next_rows = None
        if self.encoder.image_shape is not None:
            img = torch.from_numpy(rp.img[rows]).to(dev)
            nimg = torch.from_numpy(rp.next_img[last]).to(dev)
            if self.lifted.any:
                img, img_rows = self._views(img)
                nimg, next_rows = self._views(nimg)
        return Batch(
            vec=torch.from_numpy(rp.vec[rows]).to(dev),
            img=img,
            action=torch.from_numpy(rp.action[rows]).to(dev),
            returns=torch.from_numpy(ns.returns.astype(np.float32)).to(dev),
            discount=torch.from_numpy(ns.discount.astype(np.float32)).to(dev),
            next_vec=torch.from_numpy(rp.next_vec[last]).to(dev),
            next_img=nimg,
            active=torch.from_numpy(active.astype(np.float32)).to(dev),
            weight=None if weight is None else torch.from_numpy(weight.astype(np.float32)).to(dev),
            img_rows=img_rows,
            next_img_rows=next_rows,
        )

    def _views(self, img: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """A minibatch's images as each lifted module reads them: each module's own (K × B),
        or one minibatch for all (1 × B) as one version per relabelling and the version each
        module reads."""
        if img.shape[0] == 1 and self.n_modules > 1:
            return self.lifted.per_table(img)
        return self.lifted.per_module(img), None

    def trial_batch(self, n: int) -> TrialBatch:
        """``n`` learning trials, each from the world's random start, as arrays."""
        records = [self.trial() for _ in range(n)]
        return _as_batch(records, tuple(t.name for t in self.tops))

    def trial(self, *, start: int | None = None) -> TrialRecord:
        """One learning trial from a random start (or from state ``start`` of a settable
        tabular world)."""
        if start is not None:
            if not (is_tabular(self.env) and settable(self.env)):
                raise UsageError("a fixed start state needs a tabular environment with set_state")
            observation = self.env.set_state(start)
        else:
            observation = self._start()
        record, _states, _end = self._run_trial(observation, learn=True, cap=self.config.step_cap)
        self.exploration.after_episode(self._xs, self.n_modules)
        self._trials_run += 1
        self._sync()
        return record

    # -- greedy evaluation ------------------------------------------------------------------

    def greedy_episode(
        self,
        observation: Any = None,
        *,
        max_steps: int | None = None,
        ties: str | None = None,
        on_step: StepHook | None = None,
    ) -> GreedyPath:
        """One greedy episode (ε = 0, nothing stored or learnt) stepping the world from
        ``observation`` (None: a reset); ties: the first greedy action unless ``random``."""
        check_ties("first" if ties is None else ties)
        stream = self._eval_stream if ties == "random" else None
        names = [t.name for t in self.tops]
        tops: list[str] = []

        def named(step: int, k: int, obs: Any) -> None:
            tops.append(names[k])
            if on_step is not None:
                on_step(step, names[k], obs)

        first = observation if observation is not None else self._start()
        cap = max_steps if max_steps is not None else self.config.step_cap
        record, states, end = self._run_trial(first, learn=False, cap=cap, on_step=named,
                                              stream=stream)  # fmt: skip
        shown = tuple(states) if is_tabular(self.env) else (-1,) * (record.steps + 1)
        return GreedyPath(shown, tuple(tops), not record.capped, end)

    @_flushing
    def greedy_choice(self, observation: Any, *, ties: str = "first") -> tuple[str, int] | None:
        """The active TOP's name and its greedy action for ``observation``; None at the goal."""
        check_ties(ties)
        high = self._state(observation)
        if high.goal:
            return None
        stream = self._eval_stream if ties == "random" else None
        k = high.active
        return self.tops[k].name, self._greedy(k, observation, self._encode(observation), stream)

    def greedy_success(
        self, episodes: int, *, cap: int | None = None, seed: int | None = None
    ) -> GreedySuccess:
        """Greedy episodes from ``episodes`` held-out starts: start ``i`` is drawn by
        ``default_rng([seed, i])`` (``seed``: by default one drawn at set-up), so every call
        tests the same starts."""
        base = self._eval_seed if seed is None else seed
        goal = self.goal.condition
        lengths, reached = [], 0
        for i in range(episodes):
            first = self.env.reset(np.random.default_rng([base, i]), avoid=goal)
            record, _s, _e = self._run_trial(
                first, learn=False, cap=cap if cap is not None else self.config.step_cap
            )
            if not record.capped:
                reached += 1
                lengths.append(record.steps)
        mean = float(np.mean(lengths)) if lengths else float("nan")
        return GreedySuccess(episodes, reached, mean)

    def goal_distances(self) -> list[int] | None:
        """Every state's BFS distance to the goal, where the world is a table that knows them."""
        env = self.env
        if not self.capabilities.every_state:
            return None
        goal = [s for s in range(env.n_states) if self._tables.row(env.state_atoms(s))[0]]
        return list(env.distances_to(goal))

    def greedy_lengths(self, starts: Sequence[int]) -> list[int]:
        """The greedy path length from each start (−1: the goal not reached within the step
        cap, or a loop), every state's greedy action worked out in one batched forward."""
        env = self.env
        if not self.capabilities.every_state:
            raise UsageError("greedy evaluation from a given state needs a tabular environment")
        n, n_act = env.n_states, self.n_actions
        actions, goal = self._every_state_choices()
        nxt = np.asarray(env.next_state, dtype=np.int64).reshape(n, n_act)
        cap = self.config.step_cap
        out = []
        for start in starts:
            s, length, seen = int(start), 0, set()
            while not goal[s] and length < cap and s not in seen:
                seen.add(s)
                s = int(nxt[s, actions[s]])
                length += 1
            out.append(length if goal[s] else -1)
        return out

    def _every_state_choices(self) -> tuple[np.ndarray, np.ndarray]:
        """Each state's greedy action under its active TOP, and where the goal holds."""
        env = self.env
        n = env.n_states
        observations = [env.set_state(s) for s in range(n)]
        highs = [self._state(o) for o in observations]
        goal = np.array([h.goal for h in highs])
        actions = np.zeros(n, dtype=np.int64)
        encoded = [self._encode(o) for o in observations]
        vec = torch.from_numpy(np.stack([e[0] for e in encoded])).to(self.device)
        img = None
        if self.encoder.image_shape is not None:
            pictures = [e[1] for e in encoded if e[1] is not None]
            img = torch.from_numpy(np.stack(pictures)).to(self.device)
        k_mod = self.n_modules
        with torch.no_grad():
            v = vec.unsqueeze(0).expand(k_mod, -1, -1)
            i = None if img is None else img.unsqueeze(0).expand(k_mod, *img.shape)
            if i is not None and self.lifted.any:
                i = self.lifted.per_module(i)
            best = self.net.forward(v, i).argmax(dim=2).to("cpu").numpy()
        for s, h in enumerate(highs):
            if h.goal:
                continue
            policy = self._policies.get(h.active)
            if policy is not None:
                actions[s] = _checked(policy(observations[s]), self.n_actions, str(h.active))
            else:
                actions[s] = best[h.active, s]
        return actions, goal


def lifted_network(network: str, lift: Lift | None) -> str:
    """A module's network as its signature records it: a lifted one names its group (it reads
    relabelled views, so it is not an unlifted module of the same shape)."""
    return network if lift is None else f"{network}, lifted as {lift.key}"


def _refuse(cfg: ExecutorConfig, domain: Domain) -> None:
    """What the neural executor does not run, each in one line."""
    if not cfg.neural:
        raise UsageError(f"the neural executor runs --learner dqn, not {cfg.learner}")
    if cfg.reselect is not Reselect.EVERY_STEP:
        raise UsageError("the neural executor re-reads the tree every step (reselect every_step)")
    if cfg.engine is Engine.COMPILED:
        raise UsageError(
            "the compiled engine runs tables and tile codings; the neural engine runs its own "
            "loop (--engine auto or python)"
        )
    seeing = [t.name for t in domain.tops if t.sees]
    if seeing and not cfg.monolithic:
        raise UsageError(
            f"TOP {seeing[0]} sees only some features; a neural module sees the whole "
            "observation (sees is for tables and tile codings)"
        )


def _checked(action: object, n_actions: int, name: str) -> int:
    """An external policy's action, checked to be an action index."""
    try:
        a = operator.index(np.asarray(action).reshape(-1)[0].item())
    except (TypeError, ValueError, IndexError):
        a = -1
    if not 0 <= a < n_actions:
        raise UsageError(
            f"policy for {name} returned {action!r}: not an action index in range(0, {n_actions})"
        )
    return a


def _as_batch(records: Sequence[TrialRecord], names: tuple[str, ...]) -> TrialBatch:
    """Trial records as the contract's arrays."""
    n, k_mod = len(records), len(names)
    used = np.full((n, k_mod + 1), -1, dtype=np.int64)
    index = {name: k for k, name in enumerate(names)}
    for i, r in enumerate(records):
        used[i, 0] = len(r.tops_used)
        used[i, 1 : 1 + len(r.tops_used)] = [index[t] for t in r.tops_used]
    return TrialBatch(
        np.asarray([r.steps for r in records], dtype=np.int64),
        np.asarray([r.capped for r in records], dtype=bool),
        np.asarray([r.successes for r in records], dtype=np.int64),
        np.asarray([r.failures for r in records], dtype=np.int64),
        used,
        names,
    )
