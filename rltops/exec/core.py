"""The core of execution: the arrays one trial loop runs on, and the parts that fill them.

mushroom-rl's ``Core`` is the model: an agent, an environment and one loop.
Here the loop is :func:`rltops.exec.kernel.run` and the agent is three small
parts, each with one job:

* :class:`StateTables` — the reinforcement schema of every TOP (and the goal)
  evaluated once per low-level state: ``goal[s]``, ``pre[s, k]`` (the
  eligible set) and ``rew[s, k]`` (+1 / −1 / 0 on arriving in ``s``).
* :class:`TRPolicy` — the TR-tree's active TOP per low-level state, cached by
  high-level state, with lazy growth when a state is not covered.
* the TOP executor and concurrent learning, which live in the kernel.

:class:`Loop` owns the flat arrays and drives the kernel on the chosen
:class:`Engine`: it answers the kernel's requests (a new block of uniform
numbers, a tree to grow, a world to step) and returns one row per finished
trial.  Every random number of a run's trials comes from one
stream of uniforms drawn in blocks from the run's generator, whichever engine
runs, which is why the engines agree bit for bit.
"""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rltops.envs import Env, condition_holds, indexes_high_level, is_episodic, is_tabular
from rltops.errors import RltopsError, UsageError
from rltops.exec import kernel as K
from rltops.exec.settings import Engine
from rltops.learning.arrays import Buffer, LearnerArrays
from rltops.learning.exploration import count_offset, set_epsilon
from rltops.learning.schema import StateTables
from rltops.model import Atom, Top
from rltops.planning import ActiveKind, Status, TRTree, progress

__all__ = [
    "COMPILE_SECONDS",
    "DRAWS",
    "UNIFORM_BLOCK",
    "Engine",
    "Loop",
    "TRPolicy",
    "TrialRecord",
    "UniformStream",
    "compiled_unavailable",
    "kernel_cached",
    "preload",
    "resolve_engine",
]

DRAWS = 2
"""The version of the order random numbers are drawn in (2: the one trial loop's three streams).

Results of another version are never mixed: an experiment folder records it."""

UNIFORM_BLOCK = 4096
"""Uniform numbers drawn from a run's generator at a time (any size gives the same stream)."""

SEGMENT_BLOCK = 4096
"""Executions the loop records before it hands them to Python (any size gives the same
statistics)."""


def compiled_unavailable() -> str | None:
    """Why the compiled engine cannot run on this machine (numba missing), or None."""
    if importlib.util.find_spec("numba") is None:
        return "numba is not installed (pip install 'rltops[fast]')"
    return None


def resolve_engine(engine: Engine, env: Env[Any]) -> Engine:
    """The engine that will run: AUTO decided, COMPILED refused with the reason where it cannot."""
    if engine is Engine.PYTHON:
        return engine
    reason = compiled_unavailable()
    if not is_tabular(env):
        reason = f"{type(env).__name__} offers no transition table (it is not a TabularEnv)"
    if engine is Engine.COMPILED and reason is not None:
        raise UsageError(f"the compiled engine cannot run here: {reason}; use --engine python")
    return Engine.COMPILED if reason is None else Engine.PYTHON


_COMPILED: Any = None


COMPILE_SECONDS = 15
"""About how long numba takes to compile the kernel once per machine, in seconds: 13–17 s of
CPU measured on the 2-core development machine (docs/execution.md); wall time grows with the
load (77 s with six jobs on its two cores)."""


def kernel_cached() -> bool:
    """Whether numba's on-disk cache holds the compiled kernel (its index file in
    :func:`rltops.exec.native.cache_dir`): a cheap look, compiling nothing.  ``False`` means
    the next load compiles it (:data:`COMPILE_SECONDS`)."""
    from rltops.exec.native import cache_dir

    try:
        return any(cache_dir().rglob("*._entry-*.nbi"))
    except OSError:
        return False


def preload(engines: Iterable[Engine], notice: Callable[[str], None] | None = None) -> float:
    """Load the compiled kernel now if any of ``engines`` may use it: a process that forks
    workers afterwards hands it to every one of them (each would load it again otherwise).

    ``notice(message)`` is called first when numba's cache is cold (the kernel is about to be
    compiled, once per machine); the seconds spent are returned, so that a caller keeps them out
    of its progress estimates and throughput."""
    if compiled_unavailable() is not None or not any(e is not Engine.PYTHON for e in engines):
        return 0.0
    if _COMPILED is not None:
        return 0.0
    if notice is not None and not kernel_cached():
        notice(
            f"compiling the learning kernel (once, ~{COMPILE_SECONDS} s; more on a busy machine)"
        )
    began = time.perf_counter()
    _compiled_entry()
    return time.perf_counter() - began


def _compiled_entry() -> Any:
    """The compiled kernel: numba's compilation of it, loaded from numba's cache in the user's
    cache folder where an earlier process compiled it (:mod:`rltops.exec.compiled`)."""
    global _COMPILED
    if _COMPILED is None:
        from rltops.exec import compiled

        _COMPILED = compiled.jit_entry()
    return _COMPILED


@dataclass(frozen=True)
class TrialRecord:
    """What one trial did: primitive steps, whether the cap cut it, TOPs run, reward events."""

    steps: int
    capped: bool
    tops_used: tuple[str, ...]
    successes: int
    failures: int


class UniformStream:
    """A run's uniform numbers in [0, 1), drawn in blocks from its generator."""

    def __init__(self, rng: np.random.Generator, *, as_list: bool) -> None:
        self._rng = rng
        self._as_list = as_list
        self.block: Any = []
        self.pos = 0
        self.refill()

    def refill(self) -> None:
        """Draw the next block (the stream does not depend on the block size)."""
        block = self._rng.random(UNIFORM_BLOCK)
        self.block = block.tolist() if self._as_list else block
        self.pos = 0

    def next(self) -> float:
        """The next number of the stream, drawn from Python (a greedy choice's tie)."""
        if self.pos >= len(self.block):
            self.refill()
        u = float(self.block[self.pos])
        self.pos += 1
        return u


class TRPolicy:
    """The active TOP per low-level state: the TR-tree's shallowest true node, cached.

    Codes follow the kernel: a TOP's index, :data:`~rltops.exec.kernel.GOAL`
    (the root holds), or :data:`~rltops.exec.kernel.UNKNOWN` (not covered yet:
    the kernel asks, and :meth:`resolve` grows the tree).  Without a tree
    (monolithic) the one module runs everywhere outside the goal.  Codes are
    worked out once per high-level state and copied to its low-level states.
    """

    def __init__(
        self,
        tree: TRTree | None,
        tops: Sequence[Top],
        tables: StateTables,
        n_states: int,
        *,
        candidates: bool = False,
    ) -> None:
        """``candidates``: also keep, per state, its high-level state's id and every TOP tied
        at the active depth (what TRQ chooses among), in :attr:`choices`."""
        self.tree = tree
        self.tables = tables
        self._index = {t.name: i for i, t in enumerate(tops)}
        self._tops = tuple(tops)
        self.active = Buffer("q", n_states, fill=K.UNKNOWN)
        self.width = len(tops) + 1
        self.choices = Buffer("q", n_states * self.width if candidates else 1, fill=-1)
        """Row ``s``: the id of ``s``'s high-level state, then the candidate TOPs, −1 after."""
        self._candidates = candidates
        self._cands: dict[frozenset[Atom], tuple[int, ...]] = {}
        self._plan: Buffer | None = None
        self._saved_plan: Mapping[tuple[frozenset[str], int], float] = {}
        self._codes: dict[frozenset[Atom], int] = {}
        self._ids: dict[frozenset[Atom], int] = {}
        self._distinct: list[frozenset[Atom]] = []
        self._state_id = np.full(n_states, -1, dtype=np.int64)
        self.growths = 0
        """How often a trial met a state the tree did not cover and the tree grew."""

    def code(self, atoms: frozenset[Atom]) -> int:
        """The active code of a high-level state (UNKNOWN when the tree does not cover it)."""
        got = self._codes.get(atoms)
        if got is None:
            tree = self.tree
            if tree is None:
                got = K.GOAL if self.tables.row(atoms)[0] else 0
            else:
                act = tree.active(atoms)
                if act.kind is ActiveKind.GOAL_ACHIEVED:
                    got = K.GOAL
                elif not act.covered:
                    got = K.UNKNOWN
                elif act.top is None:
                    got = K.UNCOVERED_STATE
                else:
                    got = self._index[act.top.name]
            self._codes[atoms] = got
        return got

    def candidates(self, atoms: frozenset[Atom]) -> tuple[int, ...]:
        """What TRQ chooses among in a high-level state, the active TOP first: the TOPs of
        every node tied at the active depth, and every TOP applicable here whose success
        leads one level closer to the goal (the planner keeps one node per condition, so
        several TOPs achieving one node appear only this way)."""
        got = self._cands.get(atoms)
        if got is None:
            code = self.code(atoms)
            tree = self.tree
            if code < 0 or tree is None:
                got = (code,) if code >= 0 else ()
            else:
                act = tree.active(atoms, ties=True)
                names = dict.fromkeys(t.name for t in act.candidate_tops)
                depth = act.depth if act.depth is not None else 0
                facts = tree.domain.facts
                for top in self._tops:
                    if top.name in names or not condition_holds(top.pre, atoms, facts):
                        continue
                    after = tree.active(progress(atoms, top, tree.domain))
                    if after.goal_achieved or (
                        after.covered and after.depth is not None and after.depth < depth
                    ):
                        names[top.name] = None
                got = tuple(self._index[n] for n in names)
                if not got or got[0] != code:  # pragma: no cover - the tree's own order
                    got = (code, *(c for c in got if c != code))
            self._cands[atoms] = got
        return got

    def state_ids(self, states: np.ndarray) -> np.ndarray:
        """The high-level ids (as :meth:`high_level_states` orders them) of seen ``states``."""
        ids: np.ndarray = self._state_id[states]
        return ids

    def high_level_states(self) -> tuple[frozenset[Atom], ...]:
        """The high-level states met so far, in the order of their ids."""
        return tuple(self._distinct)

    def _fill_choices(self, states: np.ndarray) -> None:
        """Rows of ``choices`` for ``states`` (already given their high-level ids)."""
        w = self.width
        rows = self.choices.np.reshape(-1, w)
        ids = self._state_id[states]
        for hid in np.unique(ids).tolist():
            cands = self.candidates(self._distinct[hid])
            row = np.full(w, -1, dtype=np.int64)
            row[0] = hid
            row[1 : 1 + len(cands)] = cands
            rows[states[ids == hid]] = row

    def attach_plan(self, plan: Buffer, saved: Mapping[tuple[frozenset[str], int], float]) -> None:
        """TRQ: high-level states met from now on start their plan values P(h, k) from
        ``saved`` (keyed by the state's atoms as text and the TOP's index) where it has them."""
        self._plan = plan
        self._saved_plan = saved

    def _id(self, atoms: frozenset[Atom]) -> int:
        found = self._ids.get(atoms)
        if found is None:
            found = self._ids[atoms] = len(self._distinct)
            self._distinct.append(atoms)
            if self._plan is not None and self._saved_plan:
                text = frozenset(str(a) for a in atoms)
                n_mod = self.width - 1
                for k in range(n_mod):
                    value = self._saved_plan.get((text, k))
                    if value is not None:
                        self._plan.py[found * n_mod + k] = value
        return found

    def see(self, s: int, atoms: frozenset[Atom]) -> None:
        """Fill state ``s``'s entry."""
        self._state_id[s] = self._id(atoms)
        self.active.py[s] = self.code(atoms)
        if self._candidates:
            self._fill_choices(np.asarray([s], dtype=np.int64))

    def see_many(self, which: np.ndarray, distinct: Sequence[frozenset[Atom]]) -> None:
        """Fill every entry at once: state ``s`` has the atoms ``distinct[which[s]]``."""
        ids = np.asarray([self._id(a) for a in distinct], dtype=np.int64)
        self._state_id[: len(which)] = ids[which]
        self._refresh()

    def _refresh(self) -> None:
        seen = self._state_id >= 0
        codes = np.asarray([self.code(a) for a in self._distinct], dtype=np.int64)
        self.active.np[seen] = codes[self._state_id[seen]]
        if self._candidates:
            self._fill_choices(np.flatnonzero(seen))

    def extend(self, tops: Sequence[Top], tables: StateTables) -> None:
        """Take more TOPs after the tree grew (the old ones first, in their order) and the
        schema's tables over all of them: a mission's new modules join without renumbering."""
        old = self._tops
        if tuple(t.name for t in tops[: len(old)]) != tuple(t.name for t in old):
            raise ValueError("extend keeps the TOPs it had, first and in their order")
        if self._candidates:
            raise ValueError("extend does not resize the candidates' rows (TRQ)")
        self._tops = tuple(tops)
        self._index = {t.name: i for i, t in enumerate(tops)}
        self.width = len(tops) + 1
        self.tables = tables

    def resolve(self, s: int) -> None:
        """State ``s`` is not covered: grow the tree to cover it and refresh every entry."""
        atoms = self.tables.atoms[s]
        assert atoms is not None
        self.cover(atoms)

    def cover(self, atoms: frozenset[Atom]) -> None:
        """Grow the tree to cover a high-level state it does not cover; refresh every entry.

        A planner that cannot extend the tree is an :class:`~rltops.errors.RltopsError`.
        """
        tree = self.tree
        assert tree is not None
        before = tree.stats().nodes
        result = tree.grow(atoms)
        if result.status not in (Status.SOLVED, Status.GOAL_ALREADY_TRUE):
            raise RltopsError(
                f"the plan does not cover the state {sorted(map(str, atoms))} "
                f"and the planner cannot extend it: {result.message}"
            )
        self.growths += 1
        if tree.stats().nodes != before:
            self._codes.clear()  # a grown tree may offer shallower nodes to states seen before
            self._cands.clear()
        code = self.code(atoms)
        self._codes[atoms] = K.UNCOVERED_STATE if code == K.UNKNOWN else code
        self._refresh()


@dataclass(frozen=True, eq=False)
class TRQArrays:
    """TRQ's goal-specific state: a module G per TOP (the learner's own layout, learnt from the
    same transitions as the TOP's Q-module) and the plan values P(h, k), per high-level state."""

    goal_values: LearnerArrays
    plan_values: Buffer


@dataclass(frozen=True)
class LoopOptions:
    """How the loop runs: learning or greedy, concurrency, TOP reselection, ties, paths."""

    learn: bool = True
    concurrent: bool = False
    keep_running: bool = False
    ties_first: bool = False
    record: bool = False
    stop_on_repeat: bool = False
    trq: bool = False
    stats: bool = False
    """Record each TOP's executions for :attr:`Loop.on_segments` (learning trials)."""


class Loop:
    """One trial loop over an environment on one engine: the kernel and everything it reads."""

    def __init__(
        self,
        env: Env[Any],
        tables: StateTables,
        policy: TRPolicy,
        learners: LearnerArrays,
        engine: Engine,
        trq: TRQArrays | None = None,
        projection: np.ndarray | None = None,
    ) -> None:
        """``trq``: TRQ's goal-specific modules and plan values; ``projection[k, s]``: state
        ``s`` as module ``k`` sees it (default: every module sees every state as it is)."""
        self.env = env
        self.tables = tables
        self.policy = policy
        self.learners = learners
        self.engine = resolve_engine(engine, env)
        self.tabular = is_tabular(env)
        n_mod = tables.n_modules
        n_states = env.n_states
        self.n_modules = n_mod
        self.n_states = n_states
        self.n_actions = len(env.actions)
        table = Buffer("q", len(env.next_state) if is_tabular(env) else 1)
        if is_tabular(env):
            table.np[:] = np.asarray(env.next_state, dtype=np.int64)
        self.table = table
        self.policy_actions = Buffer("q", n_mod * n_states, fill=-1)
        self.projection = Buffer("q", n_mod * n_states)
        if projection is None:
            self.projection.np[:] = np.tile(np.arange(n_states, dtype=np.int64), n_mod)
        else:
            self.projection.np[:] = np.asarray(projection, dtype=np.int64).reshape(-1)
        self.frozen = Buffer("b", n_mod)
        self.made = Buffer("b", n_mod)
        self.used = Buffer("q", n_mod)
        self.used_mark = Buffer("q", n_mod)
        self.visited = Buffer("q", n_states)
        self.path_states = Buffer("q", 1)
        self.path_tops = Buffer("q", 1)
        self.segments = Buffer("q", SEGMENT_BLOCK * K.SEG_SIZE)
        self.on_segments: Callable[[np.ndarray], None] | None = None
        """Given each block of recorded executions (rows of ``SEG_SIZE`` ints: a view of the
        loop's buffer, valid during the call only) by a batch run with
        ``LoopOptions(stats=True)``: the executor's statistics, which copy what they keep."""
        if trq is not None:
            self._trq = (trq.goal_values.floats, trq.goal_values.ints, trq.plan_values)
        else:
            self._trq = (Buffer("d", 1), Buffer("q", 1), Buffer("d", 1))
        self._stamp = 0
        self._fixed: tuple[tuple[bool, int], tuple[Any, ...]] | None = None
        if self.engine is Engine.COMPILED:
            self._run = _compiled_entry()
        else:
            self._run = K.run_batch

    def see(self, s: int, atoms: frozenset[Atom]) -> None:
        """Fill every table's row of state ``s``."""
        self.tables.see(s, atoms)
        self.policy.see(s, atoms)

    def see_all(self) -> None:
        """A tabular world: fill every state's rows now, one evaluation per high-level state."""
        env = self.env
        if indexes_high_level(env):
            index, distinct_atoms = env.high_level_index()
            which = np.asarray(index, dtype=np.int64)
            distinct = list(distinct_atoms)
            atoms = [distinct[i] for i in index]
        else:
            assert is_tabular(env)
            atoms = [env.state_atoms(s) for s in range(self.n_states)]
            ids: dict[frozenset[Atom], int] = {}
            which = np.fromiter((ids.setdefault(a, len(ids)) for a in atoms), np.int64, len(atoms))
            distinct = list(ids)
        self.tables.see_many(atoms, which, distinct)
        self.policy.see_many(which, distinct)

    def observe(self, observation: Any) -> int:
        """The state index of an observation, its rows filled."""
        s = self.env.state_index(observation)
        if not self.tables.seen[s]:
            self.see(s, self.env.atoms(observation))
        return s

    def _control(
        self,
        options: LoopOptions,
        *,
        cap: int,
        tabular: bool,
        epsilons: Sequence[float],
        exploration: Buffer | None = None,
    ) -> K.Control:
        """A batch's :class:`~rltops.exec.kernel.Control`: a fresh loop state, the configuration,
        and each module's exploration (``exploration``: a schedule's state the batch carries on,
        :mod:`rltops.learning.exploration`; else constant ``epsilons``)."""
        st = Buffer("q", K.ST_SIZE)
        st.py[K.ST_FRESH] = 1
        st.py[K.ST_STAMP] = self._stamp
        cf = Buffer("q", K.CF_SIZE)
        c = cf.py
        c[K.CF_N_MODULES] = self.n_modules
        c[K.CF_N_STATES] = self.n_states
        c[K.CF_N_ACTIONS] = self.n_actions
        c[K.CF_LEARN] = int(options.learn)
        c[K.CF_CONCURRENT] = int(options.concurrent)
        c[K.CF_KEEP_RUNNING] = int(options.keep_running)
        c[K.CF_TABULAR] = int(tabular)
        c[K.CF_TIES_FIRST] = int(options.ties_first)
        c[K.CF_RECORD] = int(options.record)
        c[K.CF_STOP_ON_REPEAT] = int(options.stop_on_repeat)
        c[K.CF_CAP] = cap
        c[K.CF_TRQ] = int(options.trq)
        c[K.CF_STATS] = int(options.stats and self.on_segments is not None)
        if exploration is None:
            exploration = Buffer("d", count_offset(self.n_modules, self.n_actions))
            for k, eps in enumerate(epsilons):
                set_epsilon(exploration.py, k, eps, self.n_actions)
        return K.Control(st, cf, exploration)

    def _groups(self, batch: K.Batch, ctl: K.Control, *, compiled: bool) -> tuple[Any, ...]:
        """The kernel's argument groups over every buffer (:class:`~rltops.exec.kernel.Batch`
        to :class:`~rltops.exec.kernel.Scratch`): named tuples of ``array.array`` for the Python
        engine, plain tuples of numpy arrays for the compiled one (its entry names them)."""
        if compiled:
            return (tuple(b.np for b in batch), tuple(b.np for b in ctl), *self._fixed_groups(True))
        return (
            K.Batch(*(b.py for b in batch)),
            K.Control(*(b.py for b in ctl)),
            *self._fixed_groups(False),
        )

    def _fixed_groups(self, compiled: bool) -> tuple[Any, ...]:
        """World, Plan, Modules and Scratch, built once (per view) over buffers that stay put
        (a trial per call pays for every tuple built; only the recorded path is reallocated)."""
        key = (compiled, len(self.path_states.py))
        if self._fixed is None or self._fixed[0] != key:
            gf, gi, pv = self._trq
            tables, policy = self.tables, self.policy
            groups = (
                K.World(self.table, tables.goal, tables.pre, tables.rew),
                K.Plan(policy.active, policy.choices, pv),
                K.Modules(
                    self.learners.floats,
                    self.learners.ints,
                    gf,
                    gi,
                    self.projection,
                    self.policy_actions,
                    self.frozen,
                    self.made,
                ),
                K.Scratch(
                    self.used,
                    self.used_mark,
                    self.visited,
                    self.path_states,
                    self.path_tops,
                    self.segments,
                ),
            )
            if compiled:
                views = tuple(tuple(b.np for b in group) for group in groups)
            else:
                views = tuple(type(group)(*(b.py for b in group)) for group in groups)
            self._fixed = (key, views)
        return self._fixed[1]

    def batch(
        self,
        options: LoopOptions,
        stream: UniformStream,
        *,
        cap: int,
        starts: Sequence[int],
        epsilons: Sequence[float],
        exploration: Buffer | None = None,
        stepped: Any = None,
        on_step: Callable[[int, int, Any], None] | None = None,
    ) -> np.ndarray:
        """Run one trial from each of ``starts``, each module exploring with its ε of
        ``epsilons`` (or as the schedule's state ``exploration`` says, updated in place); one
        row per trial as :func:`rltops.exec.kernel.run_batch` writes it.

        ``stepped``: the observation the world is in (one start): step it even if it has
        a table; ``on_step(step, top, observation)`` is then called before each action.
        """
        count = len(starts)
        tabular = self.tabular and stepped is None
        width = K.OUT_SIZE + self.n_modules
        out = Buffer("q", count * width)
        start_buf = Buffer("q", len(starts))
        start_buf.np[:] = np.asarray(starts, dtype=np.int64)
        ctl = self._control(
            options, cap=cap, tabular=tabular, epsilons=epsilons, exploration=exploration
        )
        if options.record and len(self.path_states.py) < cap + 1:
            self.path_states = Buffer("q", cap + 1)
            self.path_tops = Buffer("q", cap + 1)
        groups = self._groups(K.Batch(start_buf, out), ctl, compiled=self.engine is Engine.COMPILED)
        run = self._run
        env = self.env
        episodic = not tabular and is_episodic(env)
        obs = stepped
        stp = ctl.st.py
        while True:
            stp[K.ST_UPOS] = stream.pos
            event = run(count, *groups, stream.block)
            stream.pos = stp[K.ST_UPOS]
            if event == K.DONE:
                break
            if event == K.NEED_UNIFORMS:
                stream.refill()
            elif event == K.NEED_ACTIVE:
                self.policy.resolve(stp[K.ST_S])
            elif event == K.NEED_NEXT_ACTIVE:
                self.policy.resolve(stp[K.ST_NEXT])
            elif event == K.NEED_FLUSH:
                self._flush(stp)
            elif event == K.NEED_STEP:
                if on_step is not None:
                    on_step(stp[K.ST_STEPS], stp[K.ST_TOP], obs)
                obs = env.step(stp[K.ST_ACTION])
                stp[K.ST_NEXT] = self.observe(obs)
                if episodic and env.episode_over:  # type: ignore[attr-defined]
                    # the episode ended here: learn this step, then stop (capped)
                    stp[K.ST_CAP] = stp[K.ST_STEPS] + 1
            else:
                raise RltopsError(f"no TOP of the plan applies in low-level state {stp[K.ST_S]}")
        self._stamp = stp[K.ST_STAMP]
        self._flush(stp)
        return out.np.reshape(count, width)

    def _flush(self, stp: Any) -> None:
        """Hand the executions recorded so far to :attr:`on_segments`; the buffer starts over."""
        n = int(stp[K.ST_SEGS])
        if n and self.on_segments is not None:
            self.on_segments(self.segments.np[: n * K.SEG_SIZE].reshape(n, K.SEG_SIZE))
        stp[K.ST_SEGS] = 0
