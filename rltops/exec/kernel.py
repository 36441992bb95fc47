"""The trial loop: the one loop every engine, every learner and greedy evaluation run.

:func:`run` is a plain Python function over flat arrays, handed over in six
groups named by meaning (:class:`Control`, :class:`World`, :class:`Plan`,
:class:`Modules`, :class:`Scratch`, and the block of uniform numbers; see
:mod:`rltops.learning.rules` for the layout of ``fb``/``ib``, the Q-tables and
the learners' state).  The Python
engine calls it as it is; the compiled engine calls the numba compilation of
this very function (:mod:`rltops.exec.compiled`).  It runs until the trial
ends or until it needs something only Python has, then returns an event and
leaves everything needed to resume in ``st``:

``NEED_UNIFORMS``
    the block of uniform numbers is used up: draw the next block, resume.
``NEED_ACTIVE``
    the TR-tree does not cover the state ``st[ST_S]``: grow it, refill the
    active table, resume.
``NEED_STEP``
    a world without a transition table: step it with ``st[ST_ACTION]``, put
    the new state in ``st[ST_NEXT]`` (its tables filled in), resume.
``UNCOVERED``
    no node of the tree (even grown) applies in ``st[ST_S]``.
``NEED_FLUSH``
    the segment buffer (``Scratch.segments``) is nearly full: read its executions, resume.
``DONE``
    the goal holds, the tree says the goal is achieved, or the step cap hit.

With ``cf[CF_STATS]`` set the loop also records each execution of a TOP (a segment: from
the step the tree hands it control to its +1, its −1, or its interruption) as one row of
``SEG_SIZE`` integers — the TOP, the state it started in, the state it ended in, the
outcome, the primitive steps — in ``Scratch.segments``; Python turns them into execution
statistics (:mod:`rltops.exec.statistics`).  Nothing the trial draws or learns depends on it.

Each step: the active TOP from the table (re-read every step, or kept until it
terminates), one uniform number for the TOP executor's ε-greedy choice with
random ties, the step, the schema's reinforcement for every TOP from the
``rew`` table, the concurrent fan-out over the TOPs whose pre-image held,
and the learners' updates.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from rltops.learning.exploration import (
    XP_BONUS,
    XS_EPSILON,
    XS_INV,
    XS_SCALE,
    XS_SIZE,
    XS_TEMPERATURE,
    boltzmann_index,
    chooses_by_schedule,
    cool,
    count_offset,
    decay_after_episode,
    decay_after_step,
    decays_per_step,
    explore_weight,
    scratch_offset,
)
from rltops.learning.rules import (
    COIN_FIRED,
    COIN_HELD,
    FP_BETA,
    FP_GAMMA,
    IO_EXPLORE,
    IO_FP,
    IO_QOFF,
    NOT_ACTING,
    Array,
    end_episode,
    explore_row,
    observe,
    row_max,
)

__all__ = [
    "CF_CONCURRENT",
    "CF_KEEP_RUNNING",
    "CF_LEARN",
    "CF_RECORD",
    "CF_STATS",
    "CF_STOP_ON_REPEAT",
    "CF_TABULAR",
    "CF_TIES_FIRST",
    "CF_TRQ",
    "DONE",
    "FS_EPSILON",
    "FS_INV",
    "FS_SCALE",
    "GOAL",
    "NEED_ACTIVE",
    "NEED_FLUSH",
    "NEED_NEXT_ACTIVE",
    "NEED_STEP",
    "NEED_UNIFORMS",
    "SEG_END",
    "SEG_FAILURE",
    "SEG_INTERRUPTED",
    "SEG_LENGTH",
    "SEG_OUTCOME",
    "SEG_SIZE",
    "SEG_START",
    "SEG_SUCCESS",
    "SEG_TOP",
    "UNCOVERED",
    "UNKNOWN",
    "Batch",
    "Control",
    "Modules",
    "Plan",
    "Scratch",
    "World",
    "act",
    "act_trq",
    "exit_value",
    "record_segment",
    "run",
    "run_batch",
]

# events
DONE = 0
NEED_UNIFORMS = 1
NEED_ACTIVE = 2
NEED_STEP = 3
UNCOVERED = 4
NEED_NEXT_ACTIVE = 5  # TRQ: the state a step led to needs its active node before learning
NEED_FLUSH = 6  # the segment buffer is nearly full: Python reads it, resumes

# active-table codes (>= 0: a TOP's index)
GOAL = -1
UNCOVERED_STATE = -2
UNKNOWN = -3

# loop state st[...]
ST_S = 0  # the current state
ST_CUR = 1  # the running TOP (-1: none)
ST_STEPS = 2
ST_CAP = 3
ST_PHASE = 4
ST_ACTION = 5
ST_NEXT = 6
ST_UPOS = 7  # position in the block of uniforms
ST_SUCCESSES = 8
ST_FAILURES = 9
ST_USED = 10  # TOPs run this trial, in order, in used[]
ST_STAMP = 11  # this trial's stamp in used_mark[] / visited[]
ST_TOP = 12  # the TOP acting in the step under way
ST_INDEX = 13  # run_batch: the trial (or path) under way
ST_FRESH = 14  # run_batch: the next trial has not started yet
ST_COIN = 15  # what the acting module's ε coin did in the step under way
ST_OPT_H = 16  # TRQ: the high-level state the running behaviour (option) started in
ST_OPT_K = 17  # TRQ: its TOP (-1: none)
ST_OPT_T = 18  # TRQ: its primitive steps so far
ST_SEGS = 19  # segments recorded in Scratch.segments since Python last read them
ST_SEG_S0 = 20  # the state the running TOP's execution started in
ST_SEG_T0 = 21  # the trial's step it started at
ST_SIZE = 22

PHASE_CHOOSE = 0
PHASE_AWAIT = 1

# configuration cf[...]
CF_N_MODULES = 0
CF_N_STATES = 1
CF_N_ACTIONS = 2
CF_LEARN = 3
CF_CONCURRENT = 4
CF_KEEP_RUNNING = 5
CF_TABULAR = 6
CF_TIES_FIRST = 7
CF_RECORD = 8
CF_STOP_ON_REPEAT = 9
CF_CAP = 10  # primitive steps per trial (or greedy path) at most
CF_TRQ = 11  # TRQ: choose among tied nodes by plan values, act on goal-specific values
CF_STATS = 12  # record each TOP's executions (segments) in Scratch.segments
CF_SIZE = 13

# one recorded execution (segment) of a TOP: SEG_SIZE ints in Scratch.segments
SEG_TOP = 0
SEG_START = 1  # the low-level state it started in
SEG_END = 2  # the low-level state it ended in
SEG_OUTCOME = 3  # SEG_SUCCESS, SEG_FAILURE or SEG_INTERRUPTED
SEG_LENGTH = 4  # primitive steps
SEG_SIZE = 5
SEG_SUCCESS = 0
SEG_FAILURE = 1
SEG_INTERRUPTED = 2
SEG_PER_STEP = 3  # at most this many segments end between two choices (and the trial's end)

# run_batch's output, one row of OUT_SIZE + n_modules per trial
OUT_STEPS = 0
OUT_END = 1  # the state the trial ended in
OUT_SUCCESSES = 2
OUT_FAILURES = 3
OUT_CAP = 4  # the cap in force at the end (an episode that ended itself lowers it)
OUT_USED = 5  # how many TOPs ran; their indices follow, in order
OUT_SIZE = 6

# floats fs[k * FS_SIZE + ...]: module k's exploration, then the schedule's parameters, scratch
# and visit counts: rltops.learning.exploration's layout, whose XS_* these are
FS_EPSILON = XS_EPSILON
FS_SCALE = XS_SCALE  # n_actions / ε
FS_INV = XS_INV  # 1 / (1 − ε)
FS_SIZE = XS_SIZE


# -- the kernel's arguments, grouped by meaning -------------------------------------------------
# The compiled engine is handed the same groups as plain tuples (numba's dispatcher types a
# plain tuple of arrays as fast as flat arrays, a named tuple four times slower) and rebuilds
# them (rltops.exec.compiled); the field order is the contract.


class Control(NamedTuple):
    """How a trial runs and where it stands: what is needed to resume it after an event."""

    st: Array  # the loop's state, ST_*
    cf: Array  # the configuration, CF_*
    fs: Array  # each module's exploration, FS_*, then its schedule (rltops.learning.exploration)


class World(NamedTuple):
    """The world's tables, read-only in a trial: its successors and the schema per state."""

    table: Array  # table[s·A + a]: the successor (tabular worlds; a stepped world: unused)
    goal: Array  # goal[s] != 0: the goal holds in s
    pre: Array  # pre[s·K + k] != 0: TOP k's pre-image holds in s
    rew: Array  # rew[s·K + k]: TOP k's reinforcement on arriving in s (+1, −1, 0)


class Plan(NamedTuple):
    """The plan's tables: the TR-tree's active TOP per state, TRQ's candidates and values."""

    active: Array  # active[s]: a TOP's index, or GOAL / UNCOVERED_STATE / UNKNOWN
    choices: Array  # row s (K + 1 wide): s's high-level id, the candidate TOPs, −1 after
    pv: Array  # pv[h·K + k]: TRQ's plan value P(h, k)


class Modules(NamedTuple):
    """The modules' state: what learning changes, and how each module sees and acts."""

    fb: Array  # the learners' floats (rltops.learning.rules)
    ib: Array  # the learners' ints
    gf: Array  # TRQ: the goal-specific modules' floats, as fb
    gi: Array  # TRQ: their ints, as ib
    proj: Array  # proj[k·S + s]: state s as module k sees it
    policy: Array  # policy[k·S + s]: an external policy's action (−1: the module acts)
    frozen: Array  # frozen[k] != 0: module k learns nothing
    made: Array  # made[k] != 0: module k has run (it joins the library)


class Scratch(NamedTuple):
    """A trial's bookkeeping: the TOPs it ran, the states it visited, the path it recorded."""

    used: Array  # the TOPs run this trial, in the order they first ran
    used_mark: Array  # used_mark[k] == this trial's stamp: k is in used
    visited: Array  # visited[s] == this trial's stamp: s was visited (stop_on_repeat)
    path_states: Array  # the recorded path's states (record)
    path_tops: Array  # the TOP acting at each recorded step
    segments: Array  # CF_STATS: the executions recorded (SEG_* rows), ST_SEGS of them


class Batch(NamedTuple):
    """A batch of trials: where each starts, and one output row (OUT_*) per finished trial."""

    starts: Array
    out: Array


def explore_action(u: float, scale: float, n_actions: int) -> int:
    """The exploratory action of a coin that fired on ``u`` (< ε): ``u / ε`` picks it."""
    a = int(u * scale)
    return a if a < n_actions else n_actions - 1


def tie_rank(u: float, eps: float, inv: float, c: int) -> int:
    """Which of ``c`` tied greedy actions a coin that held on ``u`` picks: ``(u − ε) / (1 − ε)``."""
    i = int((u - eps) * inv * c)
    return i if i < c else c - 1


def nth_best(q: Array, g: Array, base: int, n_actions: int, mg: float, mq: float, i: int) -> int:
    """The ``i``-th action (from 0) whose ``g`` is ``mg`` and ``q`` is ``mq``: a tie's pick."""
    for j in range(n_actions):
        if g[base + j] == mg and q[base + j] == mq:
            if i == 0:
                return j
            i -= 1
    return -1


def act(
    q: Array,
    base: int,
    n_actions: int,
    u: float,
    eps: float,
    scale: float,
    inv: float,
    ties_first: bool,
) -> int:
    """The TOP executor: ε-greedy on one row, one uniform ``u`` deciding everything.

    ``u < ε`` explores, and ``u / ε`` is then uniform and picks the action;
    otherwise ``(u − ε) / (1 − ε)`` is uniform and picks among the greedy
    actions (or the first of them with ``ties_first``).
    """
    if u < eps:
        return explore_action(u, scale, n_actions)
    m = row_max(q, base, n_actions)
    c = 0
    first = -1
    for j in range(n_actions):
        if q[base + j] == m:
            if first < 0:
                first = j
            c += 1
    if c == 1 or ties_first:
        return first
    return nth_best(q, q, base, n_actions, m, m, tie_rank(u, eps, inv, c))


def act_trq(
    q: Array,
    g: Array,
    base: int,
    n_actions: int,
    u: float,
    eps: float,
    scale: float,
    inv: float,
    ties_first: bool,
) -> int:
    """TRQ's TOP executor: ε-greedy on the goal-specific row ``g``, its ties broken by the
    behaviour's own row ``q``, then at random; one uniform ``u`` as in :func:`act`."""
    if u < eps:
        return explore_action(u, scale, n_actions)
    mg = row_max(g, base, n_actions)
    mq = 0.0
    first = -1
    for j in range(n_actions):
        if g[base + j] == mg and (first < 0 or q[base + j] > mq):
            mq = q[base + j]
            first = j
    c = 0
    for j in range(n_actions):
        if g[base + j] == mg and q[base + j] == mq:
            c += 1
    if c == 1 or ties_first:
        return first
    return nth_best(q, g, base, n_actions, mg, mq, tie_rank(u, eps, inv, c))


def plan_choice(pv: Array, choices: Array, s: int, width: int, n_mod: int) -> int:
    """TRQ's plan executor: the candidate TOP of state ``s`` with the highest plan value
    P(h, k) (ties: the tree's order); -1 without candidates."""
    row = s * width
    h = choices[row]
    best = -1
    bv = 0.0
    for i in range(1, width):
        c = choices[row + i]
        if c < 0:
            break
        v = pv[h * n_mod + c]
        if best < 0 or v > bv:
            best = c
            bv = v
    return best


def plan_value(
    pv: Array, choices: Array, goal: Array, active: Array, s: int, width: int, n_mod: int
) -> float:
    """V(s) at the plan level: 1 where the goal holds, else max_k P(h(s), k) over the
    candidates (0 where no TOP applies)."""
    if goal[s] != 0 or active[s] == GOAL:
        return 1.0
    if active[s] < 0:
        return 0.0
    k = plan_choice(pv, choices, s, width, n_mod)
    return pv[choices[s * width] * n_mod + k]  # type: ignore[no-any-return]


def exit_value(
    gf: Array,
    gi: Array,
    proj: Array,
    pv: Array,
    choices: Array,
    goal: Array,
    active: Array,
    s: int,
    dims: tuple[int, int, int],
) -> float:
    """TRQ's pseudo-reward at a behaviour's exit state ``s``: 1 where the goal holds, else
    the goal-specific value max_a G(k', s, a) of the TOP k' the plan runs next there
    (``dims``: modules, states, actions)."""
    n_mod, n_s, n_a = dims
    if goal[s] != 0 or active[s] == GOAL:
        return 1.0
    if active[s] < 0:
        return 0.0
    k2 = plan_choice(pv, choices, s, n_mod + 1, n_mod)
    return row_max(gf, gi[gi[IO_QOFF] + k2] + proj[k2 * n_s + s] * n_a, n_a)


def close_option(pv: Array, st: Array, value: float, n_mod: int, beta: float, gamma: float) -> None:
    """The running behaviour (option) ended with plan value ``value`` ahead: SMDP Q-learning,
    P(h, k) += β (γ^τ V − P(h, k)), γ^τ by repeated products (identical on every engine)."""
    k = st[ST_OPT_K]
    if k < 0:
        return
    d = 1.0
    for _ in range(st[ST_OPT_T]):
        d *= gamma
    j = st[ST_OPT_H] * n_mod + k
    pv[j] += beta * (d * value - pv[j])
    st[ST_OPT_K] = -1
    st[ST_OPT_T] = 0


# -- the steps of a trial ------------------------------------------------------------------------
# The helpers run every step take arrays, not groups: numba passes a group to a function it
# does not inline as every field of every array (seven words an array), which cost more
# than the step itself (measured: 300 against 70 ns per step); a group is unpacked once per
# trial, in run.


def _next_top(cf: Array, active: Array, pv: Array, choices: Array, s: int, cur: int) -> int:
    """The TOP to act in ``s`` (the running one kept where the loop keeps running TOPs, TRQ's
    choice among the candidates), or the active table's code (< 0) where no TOP applies."""
    if cf[CF_KEEP_RUNNING] != 0 and cur >= 0:
        return cur
    k: int = active[s]
    if k >= 0 and cf[CF_TRQ] != 0:
        n_mod = cf[CF_N_MODULES]
        k = plan_choice(pv, choices, s, n_mod + 1, n_mod)
    return k


def _end_module(mods: Modules, k: int, trq: bool, n_s: int, n_a: int) -> None:
    """Module ``k`` (and its goal-specific module with TRQ) stops being fed: bootstrap."""
    if mods.frozen[k] == 0:
        end_episode(mods.fb, mods.ib, k, n_s, n_a)
    if trq:
        end_episode(mods.gf, mods.gi, k, n_s, n_a)


def _switch(ctl: Control, mods: Modules, scratch: Scratch, k: int, cur: int, n_used: int) -> int:
    """TOP ``k`` takes over from ``cur``: ``cur`` stops learning (unless concurrent), ``k``
    joins the library and this trial's TOPs used; returns how many TOPs the trial used."""
    cf = ctl.cf
    learn = cf[CF_LEARN] != 0
    if cur >= 0 and learn and cf[CF_CONCURRENT] == 0:
        _end_module(mods, cur, cf[CF_TRQ] != 0, cf[CF_N_STATES], cf[CF_N_ACTIONS])
    if learn:
        mods.made[k] = 1  # the module has run: it joins the library
    stamp = ctl.st[ST_STAMP]
    if scratch.used_mark[k] != stamp:
        scratch.used_mark[k] = stamp
        scratch.used[n_used] = k
        n_used += 1
    return n_used


def _track_option(
    st: Array,
    cf: Array,
    goal: Array,
    active: Array,
    choices: Array,
    pv: Array,
    fb: Array,
    ib: Array,
    s: int,
    k: int,
) -> None:
    """TRQ learning: a behaviour (option) is TOP ``k`` from one high-level state; another one
    starting closes the running one with the plan value of ``s`` (β, γ: the learner's)."""
    n_mod = cf[CF_N_MODULES]
    width = n_mod + 1
    h = choices[s * width]
    if st[ST_OPT_K] != k or st[ST_OPT_H] != h:
        if st[ST_OPT_K] >= 0:
            v = plan_value(pv, choices, goal, active, s, width, n_mod)
            fo = ib[IO_FP]
            close_option(pv, st, v, n_mod, fb[fo + FP_BETA], fb[fo + FP_GAMMA])
        st[ST_OPT_K] = k
        st[ST_OPT_H] = h
        st[ST_OPT_T] = 0


def _choose_action(
    cf: Array,
    fs: Array,
    fb: Array,
    ib: Array,
    gf: Array,
    proj: Array,
    uniforms: Array,
    s: int,
    k: int,
    upos: int,
    scheduled: bool,
) -> tuple[int, int, int]:
    """The TOP executor's action for TOP ``k`` in ``s`` (the greedy one at ε = 0 with first
    ties, else ε-greedy on the next uniform, or the schedule's choice where ``scheduled``:
    :func:`~rltops.learning.exploration.chooses_by_schedule`): (action, coin, next upos)."""
    n_a = cf[CF_N_ACTIONS]
    trq = cf[CF_TRQ] != 0
    ties_first = cf[CF_TIES_FIRST] != 0
    base = ib[ib[IO_QOFF] + k] + proj[k * cf[CF_N_STATES] + s] * n_a
    eps = fs[k * FS_SIZE + FS_EPSILON]
    explores = ib[IO_EXPLORE] > 0 and cf[CF_LEARN] != 0  # acts on X̃ (known_after)
    if ties_first and eps == 0.0 and not explores:
        if trq:
            return act_trq(fb, gf, base, n_a, 0.0, 0.0, 0.0, 1.0, True), COIN_HELD, upos
        return act(fb, base, n_a, 0.0, 0.0, 0.0, 1.0, True), COIN_HELD, upos
    scale = fs[k * FS_SIZE + FS_SCALE]
    inv = fs[k * FS_SIZE + FS_INV]
    u = uniforms[upos]
    if scheduled and not explores:  # with exploration values the bonus is on X̃, below
        n_mod = cf[CF_N_MODULES]
        if fs[k * FS_SIZE + XS_TEMPERATURE] > 0 or fs[n_mod * FS_SIZE + XP_BONUS] > 0:
            a, coin = _scheduled_choice(fs, fb, base, n_a, u, (k, n_mod))
            return a, coin, upos + 1
    coin = COIN_FIRED if u < eps else COIN_HELD
    if trq:
        a = act_trq(fb, gf, base, n_a, u, eps, scale, inv, ties_first)
    elif explores:
        # exploration values (known_after): learning acts on X̃, written to the scratch
        n_mod = cf[CF_N_MODULES]
        w = scratch_offset(n_mod)
        bonus = fs[n_mod * FS_SIZE + XP_BONUS]
        explore_row(fb, ib, base, n_a, fs, w, explore_weight(fs, n_mod, k), bonus)
        a = act(fs, w, n_a, u, eps, scale, inv, ties_first)
    else:
        a = act(fb, base, n_a, u, eps, scale, inv, ties_first)
    return a, coin, upos + 1


def _scheduled_choice(
    fs: Array, fb: Array, base: int, n_a: int, u: float, who: tuple[int, int]
) -> tuple[int, int]:
    """Module ``k``'s Boltzmann or bonus-driven choice on its row at ``base`` (``who``: ``k``
    and the number of modules): the values ``Q + c / √(1 + n)`` go to the scratch, the choice
    is made on them with the one uniform ``u`` (softmax, or ε-greedy with random ties), the
    pair's count goes up; the coin fires where ε fired or the action is not greedy on ``Q``."""
    k, n_mod = who
    w = scratch_offset(n_mod)
    bonus = fs[n_mod * FS_SIZE + XP_BONUS]
    counts = count_offset(n_mod, n_a) + base
    for j in range(n_a):
        fs[w + j] = fb[base + j]
        if bonus > 0:
            fs[w + j] += bonus / math.sqrt(1.0 + fs[counts + j])
    temperature = fs[k * FS_SIZE + XS_TEMPERATURE]
    if temperature > 0:
        a = boltzmann_index(fs, w, n_a, u, temperature)
    else:
        eps = fs[k * FS_SIZE + FS_EPSILON]
        scale = fs[k * FS_SIZE + FS_SCALE]
        inv = fs[k * FS_SIZE + FS_INV]
        a = act(fs, w, n_a, u, eps, scale, inv, False)
    if bonus > 0:
        fs[counts + a] += 1.0
    fired = (temperature <= 0 and u < fs[k * FS_SIZE + FS_EPSILON]) or fb[base + a] < row_max(
        fb, base, n_a
    )
    return a, COIN_FIRED if fired else COIN_HELD


def _feed(
    cf: Array,
    fb: Array,
    ib: Array,
    proj: Array,
    k: int,
    tr: tuple[int, int, int],
    value: float,
    terminal: bool,
    coin: int,
) -> None:
    """Module ``k`` of ``fb``/``ib`` learns from the transition ``tr = (s, a, s2)``, seen through
    its projection, with reward ``value``."""
    n_s = cf[CF_N_STATES]
    s, a, s2 = tr
    ps, ps2 = proj[k * n_s + s], proj[k * n_s + s2]
    observe(fb, ib, k, n_s, cf[CF_N_ACTIONS], ps, a, value, ps2, terminal, coin)


def _fan_out(
    cf: Array,
    pre: Array,
    rew: Array,
    proj: Array,
    frozen: Array,
    fb: Array,
    ib: Array,
    tr: tuple[int, int, int],
    k: int,
) -> None:
    """Concurrent learning: every other TOP whose pre-image held in ``s`` learns from the step
    ``tr = (s, a, s2)``, with its own reinforcement."""
    n_mod = cf[CF_N_MODULES]
    s, s2 = tr[0], tr[2]
    for j in range(n_mod):
        if j != k and pre[s * n_mod + j] != 0 and frozen[j] == 0:
            rj = rew[s2 * n_mod + j]
            _feed(cf, fb, ib, proj, j, tr, float(rj), rj != 0, NOT_ACTING)


def _fan_out_goal(
    cf: Array,
    pre: Array,
    rew: Array,
    proj: Array,
    gf: Array,
    gi: Array,
    tr: tuple[int, int, int],
    k: int,
    w2: float,
) -> None:
    """TRQ's concurrent learning: every other TOP's goal-specific module whose pre-image held in
    ``s`` learns from the step, seeing ``w2`` where its TOP exits."""
    n_mod = cf[CF_N_MODULES]
    s, s2 = tr[0], tr[2]
    for j in range(n_mod):
        if j != k and pre[s * n_mod + j] != 0:
            rj = rew[s2 * n_mod + j]
            _feed(cf, gf, gi, proj, j, tr, w2 if rj != 0 else 0.0, rj != 0, NOT_ACTING)


def _learn_goal(
    ctl: Control,
    world: World,
    plan: Plan,
    mods: Modules,
    tr: tuple[int, int, int],
    k: int,
    coin: int,
) -> None:
    """TRQ: the goal-specific modules learn from the step ``tr = (s, a, s2)`` after the Q-modules
    (their updates read and write only their own buffers, so the order between the two is free),
    and the running option's clock ticks."""
    cf = ctl.cf
    n_mod = cf[CF_N_MODULES]
    concurrent = cf[CF_CONCURRENT] != 0
    r = world.rew[tr[2] * n_mod + k]
    # a TOP's goal-specific module sees the value of what follows its exit
    # (needed only where a module exits: r != 0 here, or another's rj when concurrent)
    w2 = 0.0
    if r != 0 or concurrent:
        dims = (n_mod, cf[CF_N_STATES], cf[CF_N_ACTIONS])
        w2 = exit_value(
            mods.gf, mods.gi, mods.proj, plan.pv, plan.choices, world.goal, plan.active, tr[2], dims
        )
    if concurrent:
        _fan_out_goal(cf, world.pre, world.rew, mods.proj, mods.gf, mods.gi, tr, k, w2)
    _feed(cf, mods.gf, mods.gi, mods.proj, k, tr, w2 if r != 0 else 0.0, r != 0, coin)
    ctl.st[ST_OPT_T] += 1


def _finish(ctl: Control, world: World, plan: Plan, mods: Modules, s: int, cur: int) -> None:
    """The trial ended in ``s``: close TRQ's running option, and stop feeding the modules
    still learning (every module made, when concurrent; else the running TOP ``cur``)."""
    st, cf = ctl.st, ctl.cf
    if cf[CF_LEARN] == 0:
        return
    n_mod = cf[CF_N_MODULES]
    n_s = cf[CF_N_STATES]
    n_a = cf[CF_N_ACTIONS]
    trq = cf[CF_TRQ] != 0
    if trq and st[ST_OPT_K] >= 0:
        v = plan_value(plan.pv, plan.choices, world.goal, plan.active, s, n_mod + 1, n_mod)
        fo = mods.ib[IO_FP]
        close_option(plan.pv, st, v, n_mod, mods.fb[fo + FP_BETA], mods.fb[fo + FP_GAMMA])
    if cf[CF_CONCURRENT] != 0:
        for j in range(n_mod):
            if mods.made[j] != 0:
                _end_module(mods, j, trq, n_s, n_a)
    elif cur >= 0:
        _end_module(mods, cur, trq, n_s, n_a)


def _no_top_event(k: int, learn: bool) -> int:
    """The event where the active table's code ``k`` (< 0) says no TOP acts: the tree must grow
    (UNKNOWN), no node applies while learning (UNCOVERED), else the trial is done (the goal)."""
    if k == UNKNOWN:
        return NEED_ACTIVE
    if k == UNCOVERED_STATE and learn:
        return UNCOVERED
    return DONE


def _learn(
    cf: Array,
    pre: Array,
    rew: Array,
    proj: Array,
    frozen: Array,
    fb: Array,
    ib: Array,
    tr: tuple[int, int, int],
    k: int,
    coin: int,
) -> None:
    """The Q-modules the step ``tr = (s, a, s2)`` feeds learn from it: the others concurrently,
    then the acting TOP ``k`` (its ε ``coin``)."""
    if cf[CF_CONCURRENT] != 0:
        _fan_out(cf, pre, rew, proj, frozen, fb, ib, tr, k)
    if frozen[k] == 0:
        r = rew[tr[2] * cf[CF_N_MODULES] + k]
        _feed(cf, fb, ib, proj, k, tr, float(r), r != 0, coin)


def record_segment(seg: Array, n: int, row: tuple[int, int, int, int, int]) -> int:
    """Record one execution ``row`` = (TOP, start, end, outcome, steps) as segment ``n``;
    returns how many are recorded."""
    base = n * SEG_SIZE
    seg[base + SEG_TOP] = row[0]
    seg[base + SEG_START] = row[1]
    seg[base + SEG_END] = row[2]
    seg[base + SEG_OUTCOME] = row[3]
    seg[base + SEG_LENGTH] = row[4]
    return n + 1


def run(
    ctl: Control, world: World, plan: Plan, mods: Modules, scratch: Scratch, uniforms: Array
) -> int:
    """Run (or resume) one trial until it ends or needs Python; returns the event (the trial's
    scalars live in locals while it runs, in ``ctl.st`` between calls)."""
    st, cf, fs = ctl
    table, goal, pre, rew = world
    active, choices, pv = plan
    fb, ib, gf, _gi, proj, policy, frozen, _made = mods
    n_mod, n_s, n_a = cf[CF_N_MODULES], cf[CF_N_STATES], cf[CF_N_ACTIONS]
    learn, tabular, ties_first = cf[CF_LEARN] != 0, cf[CF_TABULAR] != 0, cf[CF_TIES_FIRST] != 0
    record, stop_on_repeat = cf[CF_RECORD] != 0, cf[CF_STOP_ON_REPEAT] != 0
    trq = cf[CF_TRQ] != 0
    trq_learn = trq and learn
    n_u = len(uniforms)
    s, cur, steps, cap, phase = st[ST_S], st[ST_CUR], st[ST_STEPS], st[ST_CAP], st[ST_PHASE]
    upos, n_used, k, a, coin = st[ST_UPOS], st[ST_USED], st[ST_TOP], st[ST_ACTION], st[ST_COIN]
    successes, failures = st[ST_SUCCESSES], st[ST_FAILURES]
    stats = cf[CF_STATS] != 0
    seg = scratch.segments
    seg_room = len(seg) // SEG_SIZE - SEG_PER_STEP
    nseg, s0, t0 = st[ST_SEGS], st[ST_SEG_S0], st[ST_SEG_T0]
    scheduled = chooses_by_schedule(fs, n_mod)  # asked once: nothing in the loop sets them
    decay_steps = learn and decays_per_step(fs, n_mod)
    explores = learn and ib[IO_EXPLORE] > 0  # the choice acts on X̃ and always draws
    event = DONE
    while True:
        if phase == PHASE_CHOOSE:
            # nothing below changes any state until the last possible return to Python
            if stats and nseg > seg_room:
                event = NEED_FLUSH
                break
            if goal[s] != 0 or steps >= cap:
                break
            k = _next_top(cf, active, pv, choices, s, cur)
            if k < 0:
                event = _no_top_event(k, learn)
                break
            pol = policy[k * n_s + s]
            drawless = ties_first and fs[k * FS_SIZE + FS_EPSILON] == 0.0 and not explores
            if pol < 0 and upos >= n_u and not drawless:
                event = NEED_UNIFORMS
                break
            if k != cur:
                if stats:
                    if cur >= 0:
                        nseg = record_segment(seg, nseg, (cur, s0, s, SEG_INTERRUPTED, steps - t0))
                    s0, t0 = s, steps
                n_used = _switch(ctl, mods, scratch, k, cur, n_used)
                cur = k
            if trq_learn:
                _track_option(st, cf, goal, active, choices, pv, fb, ib, s, k)
            if pol >= 0:
                a, coin = pol, COIN_HELD
            else:
                a, coin, upos = _choose_action(
                    cf, fs, fb, ib, gf, proj, uniforms, s, k, upos, scheduled
                )
                if decay_steps:
                    decay_after_step(fs, n_mod, k)
            if record:
                scratch.path_tops[steps] = k
            if not tabular:
                phase = PHASE_AWAIT
                event = NEED_STEP
                break
            s2 = table[s * n_a + a]
        else:  # PHASE_AWAIT: Python stepped the world (or grew the tree) for the new state
            s2 = st[ST_NEXT]
            cap = st[ST_CAP]
            phase = PHASE_CHOOSE
        if trq_learn and active[s2] == UNKNOWN and goal[s2] == 0:
            st[ST_NEXT] = s2  # TRQ's pseudo-reward reads the node active there
            phase = PHASE_AWAIT
            event = NEED_NEXT_ACTIVE
            break
        steps += 1
        r = rew[s2 * n_mod + k]
        if learn:
            _learn(cf, pre, rew, proj, frozen, fb, ib, (s, a, s2), k, coin)
            if trq:
                _learn_goal(ctl, world, plan, mods, (s, a, s2), k, coin)
        successes += 1 if r > 0 else 0
        failures += 1 if r < 0 else 0
        if r != 0:
            cur = -1  # the TOP terminated
            if learn:
                cool(fs, n_mod, k)
            if stats:
                outcome = SEG_SUCCESS if r > 0 else SEG_FAILURE
                nseg = record_segment(seg, nseg, (k, s0, s2, outcome, steps - t0))
        s = s2
        if record:
            scratch.path_states[steps] = s
        if stop_on_repeat:
            if scratch.visited[s] == st[ST_STAMP]:
                break
            scratch.visited[s] = st[ST_STAMP]
    if event == DONE:
        if stats and cur >= 0:  # the trial ended while the TOP ran: interrupted
            nseg = record_segment(seg, nseg, (cur, s0, s, SEG_INTERRUPTED, steps - t0))
        _finish(ctl, world, plan, mods, s, cur)
    st[ST_SEGS], st[ST_SEG_S0], st[ST_SEG_T0] = nseg, s0, t0
    st[ST_S], st[ST_CUR], st[ST_STEPS], st[ST_CAP], st[ST_PHASE] = s, cur, steps, cap, phase
    st[ST_UPOS], st[ST_USED], st[ST_TOP], st[ST_ACTION], st[ST_COIN] = upos, n_used, k, a, coin
    st[ST_SUCCESSES], st[ST_FAILURES] = successes, failures
    return event


def _start_trial(ctl: Control, scratch: Scratch, s0: int) -> None:
    """A fresh trial from ``s0``: its counters reset, a new stamp, its first recorded state."""
    st, cf = ctl.st, ctl.cf
    st[ST_S] = s0
    st[ST_CUR] = -1
    st[ST_STEPS] = 0
    st[ST_CAP] = cf[CF_CAP]
    st[ST_PHASE] = PHASE_CHOOSE
    st[ST_SUCCESSES] = 0
    st[ST_FAILURES] = 0
    st[ST_USED] = 0
    st[ST_OPT_K] = -1
    st[ST_OPT_T] = 0
    st[ST_STAMP] += 1
    st[ST_FRESH] = 0
    if cf[CF_STOP_ON_REPEAT] != 0:
        scratch.visited[s0] = st[ST_STAMP]
    if cf[CF_RECORD] != 0:
        scratch.path_states[0] = s0


def _write_row(ctl: Control, scratch: Scratch, out: Array, i: int) -> None:
    """Trial ``i`` ended: its row of ``out`` (OUT_*, then the TOPs used in the order they ran)."""
    st = ctl.st
    row = i * (OUT_SIZE + ctl.cf[CF_N_MODULES])
    out[row + OUT_STEPS] = st[ST_STEPS]
    out[row + OUT_END] = st[ST_S]
    out[row + OUT_SUCCESSES] = st[ST_SUCCESSES]
    out[row + OUT_FAILURES] = st[ST_FAILURES]
    out[row + OUT_CAP] = st[ST_CAP]
    n_used = st[ST_USED]
    out[row + OUT_USED] = n_used
    for j in range(n_used):
        out[row + OUT_SIZE + j] = scratch.used[j]


def run_batch(
    n: int,
    batch: Batch,
    ctl: Control,
    world: World,
    plan: Plan,
    mods: Modules,
    scratch: Scratch,
    uniforms: Array,
) -> int:
    """Run (or resume) trials ``st[ST_INDEX] .. n − 1``, trial ``i`` from ``batch.starts[i]``.

    A trial's row of ``batch.out`` is written when it ends.  Any event but DONE
    returns with the trial under way kept in ``ctl.st``, to be resumed by calling
    again.
    """
    st = ctl.st
    i = st[ST_INDEX]
    while i < n:
        if st[ST_FRESH] != 0:
            _start_trial(ctl, scratch, batch.starts[i])
        event = run(ctl, world, plan, mods, scratch, uniforms)
        if event != DONE:
            st[ST_INDEX] = i
            return event
        _write_row(ctl, scratch, batch.out, i)
        if ctl.cf[CF_LEARN] != 0:
            decay_after_episode(ctl.fs, ctl.cf[CF_N_MODULES])
        i += 1
        st[ST_FRESH] = 1
    st[ST_INDEX] = i
    return DONE


JITTABLE = (
    explore_action,
    tie_rank,
    nth_best,
    act,
    act_trq,
    plan_choice,
    plan_value,
    exit_value,
    close_option,
    _next_top,
    _end_module,
    _switch,
    _track_option,
    _scheduled_choice,
    _choose_action,
    _feed,
    _fan_out,
    _fan_out_goal,
    _learn,
    _learn_goal,
    _no_top_event,
    _finish,
    record_segment,
    run,
    _start_trial,
    _write_row,
    run_batch,
)
"""The kernel's functions the compiled engine registers with numba before compiling
:func:`run_batch`, callees first."""
INLINE = (_next_top, _choose_action, _feed, _learn, _no_top_event)
"""The small helpers run every step that numba inlines where they are called
(:mod:`rltops.exec.compiled`); the rest are left to LLVM."""
