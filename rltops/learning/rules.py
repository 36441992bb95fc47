"""The learners' update rules, written once over flat arrays for every engine.

Every rule here is a plain Python function over flat arrays and scalars, and
nothing else: no objects, no dicts, no exceptions.  The Python engine runs
them as they are (on ``array.array`` buffers, whose item access is as quick as
a list's); the compiled engine (:mod:`rltops.exec.compiled`) hands the same
functions to numba, which compiles them into the trial kernel.  One source is
what makes the two engines give bit-identical tables.

Layout, for ``K`` modules over ``S`` states and ``A`` actions, in two flat
buffers (two, not a dozen: numba counts references to every array a call
passes, and at a few calls per step that would cost more than the learning):

``fb`` (float64)
    every Q-table first: module ``k``'s Q(s, a) is ``fb[o_k + s·A + a]``,
    with ``o_k = ib[ib[IO_QOFF] + k]`` (``S_k`` rows each: the states module
    ``k`` sees, all ``S`` of them without an abstraction; ``s`` is the state
    as module ``k`` sees it); then β, γ, λ at ``ib[IO_FP]``, SARSA's pending
    rewards, C-Trace's segment rewards and returns, and the trace weights
    (γλ)^d by age ``d`` (ages past its end take its last weight: with γλ = 1
    it is ``[1.0]``; otherwise it reaches the horizon, where a pair leaves).
``ib`` (int64)
    the learner's parameters (``IP_*``) and the offsets of every region
    (``IO_*``); then per-module state (``MI`` ints each: segment or trace
    length, the next state expected, the trace's clock, SARSA's pending
    pair), the per-module buffers of ``cap`` entries (C-Trace's open segment
    of pair keys ``s·A + a``, or a trace's pair keys and visit times), and
    first-visit stamps (``S·A``) with the current stamp; with β by visits (Q-learning's
    ``beta_schedule = visits``, ``ib[IP_BETA_VISITS]`` 1) or exploration values
    (``known_after``), one update count per Q entry (``ib[ib[IO_VISITS] + j]`` for
    ``fb[j]``; ``ib[IO_VISITS]`` is 0 when neither is asked).

With exploration values (Q-learning's ``known_after = m > 0``, ``ib[IP_KNOWN]`` = m), ``fb``
also holds a second copy of every table, X (``fb[ib[IO_EXPLORE] + j]`` beside ``fb[j]``): X is
learnt from the same transitions as Q, at its own β (``FP_EXPLORE_BETA``; by visits or
polynomial when Q's is), and its bootstrap reads X̃ — X where the pair has been updated at
least m times, the optimism ``fb[ib[IO_FP] + FP_OPTIMISM]`` where not (R-max's "known after
m visits") — and the behaviour acts on X̃ while learning (:func:`explore_row`), so optimism
propagates to the pairs that lead to untried ones and ends pair by pair after m tries,
while Q (read by greedy evaluation) never held any.  With ``certain_beta`` (``FP_CERTAIN_BETA``
above 0) each entry also keeps its first transition (next state and end at
``ib[ib[IO_OUTCOME] + j]``, reward at ``fb[ib[IO_OUTCOME_R] + j]``; −1 once one differed), and
X of an entry whose transitions have all agreed moves at that β instead.

The rules are the ones ``docs/learning.md`` derives; :mod:`rltops.learning.learners`
wraps them as objects for one module at a time.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = [
    "COIN_FIRED",
    "COIN_HELD",
    "C_TRACE",
    "FP_BETA",
    "FP_GAMMA",
    "FP_LAM",
    "IO_EXPLORE",
    "IO_FP",
    "IO_OUTCOME",
    "IO_OUTCOME_R",
    "IO_QOFF",
    "IO_VISITS",
    "IP_BETA_VISITS",
    "IP_CAP",
    "IP_COIN",
    "IP_CORRECT_TAKEN",
    "IP_CUT_TIES",
    "IP_EVERY_VISIT",
    "IP_HORIZON",
    "IP_KIND",
    "IP_KNOWN",
    "IP_MAX_SEGMENT",
    "MI",
    "MI_LEN",
    "NOT_ACTING",
    "OUTCOME_MIXED",
    "OUTCOME_UNSEEN",
    "Q_LAMBDA",
    "Q_LEARNING",
    "SARSA_LAMBDA",
    "end_episode",
    "explore_row",
    "observe",
    "row_max",
]

# learner kinds (ib[IP_KIND])
C_TRACE = 0
Q_LEARNING = 1
Q_LAMBDA = 2
SARSA_LAMBDA = 3

# the int header: parameters, then offsets of every region
IP_KIND = 0
IP_EVERY_VISIT = 1
IP_CUT_TIES = 2
IP_CORRECT_TAKEN = 3
IP_MAX_SEGMENT = 4
IP_HORIZON = 5
IP_CAP = 6  # entries per module in the segment / trace buffers
IO_MI = 7
IO_KEYS = 8
IO_TIMES = 9
IO_MARK = 10
IO_STAMP = 11
IO_FP = 12  # offsets into fb
IO_MF = 13
IO_VALUES = 14
IO_RET = 15
IO_PW = 16
IP_NPW = 17  # trace weights kept
IP_COIN = 18  # C-Trace: the acting module cuts where its ε coin fired (else: at non-greedy actions)
IO_QOFF = 19  # offsets into fb of every module's table (K ints, at ib[ib[IO_QOFF] + k])
IO_VISITS = 20  # entry j's update count at ib[ib[IO_VISITS] + j] (0: no counts kept)
IP_BETA_VISITS = 21  # β by visits (Q-learning): 1, each update at max(β, 1/n); 2, max(β, n^-3/4)
IP_KNOWN = 22  # m of exploration values: a pair is known after m updates (0: none)
IO_EXPLORE = 23  # offset into fb of the exploration values X (entry j's at fb[ib[IO_EXPLORE] + j])
IO_OUTCOME = 24  # certain_beta: entry j's outcome so far at ib[ib[IO_OUTCOME] + j] (0: none kept)
IO_OUTCOME_R = 25  # certain_beta: entry j's first reward at fb[ib[IO_OUTCOME_R] + j]
I_HEADER = 26

OUTCOME_UNSEEN = 0  # no transition from the pair yet
OUTCOME_MIXED = -1  # two transitions from the pair differed (next state, terminal or reward)

# what the module's own ε coin did on the step a rule learns from (``coin`` of :func:`observe`)
COIN_HELD = 0  # the module acted and chose greedily
COIN_FIRED = 1  # the module acted and its coin chose a random action
NOT_ACTING = -1  # another module acted (concurrent learning), or the caller does not know

# float parameters, at fb[ib[IO_FP] + ...]
FP_BETA = 0
FP_GAMMA = 1
FP_LAM = 2
FP_OPTIMISM = 3  # an unknown pair's exploration value (known_after)
FP_EXPLORE_BETA = 4  # the exploration values' β (with β by visits: their max(β, 1/n)'s β)
FP_CERTAIN_BETA = 5  # X's β for a pair whose transitions have all been one (0: explore β's)
FP_SIZE = 6

# per-module ints, at ib[ib[IO_MI] + k·MI + ...]
MI_LEN = 0  # entries in the open segment or trace
MI_NEXT = 1  # the state the last transition led to
MI_CLOCK = 2  # the trace's clock t
MI_PENDING = 3  # SARSA: a transition waits for the next action
MI_PS = 4
MI_PA = 5
MI = 6
MF = 1  # per-module floats, at fb[ib[IO_MF] + k·MF]: SARSA's pending reward

Array = Any
"""A flat buffer: ``array.array`` on the Python engine, a numpy array on the compiled one."""


def row_max(q: Array, base: int, n: int) -> float:
    """max over ``q[base : base + n]``, the first maximum as Python's ``max`` returns it."""
    m = q[base]
    for i in range(1, n):
        v = q[base + i]
        if v > m:
            m = v
    return m  # type: ignore[no-any-return]


def _count(q: Array, base: int, n: int, m: float) -> int:
    c = 0
    for i in range(n):
        if q[base + i] == m:
            c += 1
    return c


def _visit_rate(kind: int, n: int) -> float:
    """β by visits' rate after ``n`` updates: 1/n (``kind`` 1) or n^−¾ (2, the polynomial
    rate, as 1/(√n·√√n): square roots are correctly rounded on every engine)."""
    if kind == 1:
        return 1.0 / n
    root = math.sqrt(n)
    return 1.0 / (root * math.sqrt(root))


# -- exploration values (known_after) ---------------------------------------------------------


def _explored(fb: Array, ib: Array, j: int) -> float:
    """X̃ of entry ``j``: its exploration value once known (``m`` updates), else the optimism."""
    if ib[ib[IO_VISITS] + j] < ib[IP_KNOWN]:
        return fb[ib[IO_FP] + FP_OPTIMISM]  # type: ignore[no-any-return]
    return fb[ib[IO_EXPLORE] + j]  # type: ignore[no-any-return]


def _certain(fb: Array, ib: Array, j: int, code: int, r: float) -> bool:
    """Entry ``j``'s transitions so far, this one (``code``: next state and terminal; ``r``)
    included, have all been the same: its first is kept, a different one marks it mixed."""
    o = ib[IO_OUTCOME] + j
    seen = ib[o]
    if seen == OUTCOME_UNSEEN:
        ib[o] = code
        fb[ib[IO_OUTCOME_R] + j] = r
        return True
    if seen == code and fb[ib[IO_OUTCOME_R] + j] == r:
        return True
    ib[o] = OUTCOME_MIXED
    return False


def explore_row(
    fb: Array, ib: Array, base: int, n: int, out: Array, w: int, weight: float, bonus: float = 0.0
) -> None:
    """The row ``Q + weight·(X̃ − Q) + bonus / √(1 + n(s, a))`` at Q's ``base`` (``n`` entries)
    into ``out[w : w + n]``, ``n(s, a)`` the pair's updates so far: what the behaviour acts on
    while learning with exploration values (``weight`` 1, ``bonus`` 0: X̃)."""
    for i in range(n):
        x = _explored(fb, ib, base + i)
        v = x if weight == 1.0 else fb[base + i] + weight * (x - fb[base + i])
        if bonus > 0.0:
            v += bonus / math.sqrt(1.0 + ib[ib[IO_VISITS] + base + i])
        out[w + i] = v


def _explored_max(fb: Array, ib: Array, base: int, n: int) -> float:
    """max of X̃ over the row at Q's ``base``: the exploration values' bootstrap."""
    m = _explored(fb, ib, base)
    for i in range(1, n):
        v = _explored(fb, ib, base + i)
        if v > m:
            m = v
    return m


# -- C-Trace ----------------------------------------------------------------------------------


def _ctrace_close(fb: Array, ib: Array, k: int, n_states: int, n_actions: int, seed: float) -> None:
    """Apply the open segment's corrected returns, seeded with ``seed``, and empty it."""
    mk = ib[IO_MI] + k * MI
    n = ib[mk + MI_LEN]
    off = ib[IO_KEYS] + k * ib[IP_CAP]
    voff = ib[IO_VALUES] + k * ib[IP_CAP]
    ro = ib[IO_RET]
    fo = ib[IO_FP]
    qoff = ib[ib[IO_QOFF] + k]
    beta = fb[fo + FP_BETA]
    gamma = fb[fo + FP_GAMMA]
    lam = fb[fo + FP_LAM]
    g = seed
    if lam < 1.0:
        # one-step bootstraps max Q(s_{i+1}) read from the table as it is before this close
        for i in range(n - 1, -1, -1):
            if i < n - 1:
                nxt = ib[off + i + 1] // n_actions
                g = (1.0 - lam) * row_max(fb, qoff + nxt * n_actions, n_actions) + lam * g
            g = fb[voff + i] + gamma * g
            fb[ro + i] = g
    else:
        for i in range(n - 1, -1, -1):
            g = fb[voff + i] + gamma * g
            fb[ro + i] = g
    if ib[IP_EVERY_VISIT] != 0:
        for i in range(n - 1, -1, -1):  # latest visit first
            j = qoff + ib[off + i]
            fb[j] += beta * (fb[ro + i] - fb[j])
    else:
        so = ib[IO_STAMP]
        ib[so] += 1
        st = ib[so]
        mo = ib[IO_MARK]
        for i in range(n):  # earliest visit first: each pair moves once, toward that return
            key = ib[off + i]
            if ib[mo + key] != st:
                ib[mo + key] = st
                j = qoff + key
                fb[j] += beta * (fb[ro + i] - fb[j])
    ib[mk + MI_LEN] = 0


def _ctrace_observe(
    fb: Array,
    ib: Array,
    k: int,
    n_states: int,
    n_actions: int,
    s: int,
    a: int,
    r: float,
    s_next: int,
    terminal: bool,
    coin: int,
) -> None:
    """Close the segment where its exploration began (or at a gap), then append the transition.

    Where exploration begins: with the coin rule (``ib[IP_COIN]``), where the
    acting module's ε coin fired, and for a module that is not acting, at any
    action that is not its unique argmax; with the argmax rule, at an action
    outside the argmax (a tie counts as greedy unless ``cut_ties``).
    """
    qoff = ib[ib[IO_QOFF] + k]
    mk = ib[IO_MI] + k * MI
    if ib[mk + MI_LEN] > 0:
        nxt = ib[mk + MI_NEXT]
        if s != nxt:
            _ctrace_close(
                fb, ib, k, n_states, n_actions, row_max(fb, qoff + nxt * n_actions, n_actions)
            )
        else:
            base = qoff + s * n_actions
            m = row_max(fb, base, n_actions)
            qa = fb[base + a]
            if ib[IP_COIN] != 0 and coin != NOT_ACTING:
                cut = coin == COIN_FIRED
            elif ib[IP_COIN] != 0 or ib[IP_CUT_TIES] != 0:
                cut = qa < m or _count(fb, base, n_actions, m) > 1
            else:
                cut = qa < m
            if cut:
                _ctrace_close(
                    fb, ib, k, n_states, n_actions, qa if ib[IP_CORRECT_TAKEN] != 0 else m
                )
    n = ib[mk + MI_LEN]
    ib[ib[IO_KEYS] + k * ib[IP_CAP] + n] = s * n_actions + a
    fb[ib[IO_VALUES] + k * ib[IP_CAP] + n] = r
    n += 1
    ib[mk + MI_LEN] = n
    if terminal:
        _ctrace_close(fb, ib, k, n_states, n_actions, 0.0)
    else:
        ib[mk + MI_NEXT] = s_next
        if n == ib[IP_MAX_SEGMENT] or n == ib[IP_CAP]:
            _ctrace_close(
                fb, ib, k, n_states, n_actions, row_max(fb, qoff + s_next * n_actions, n_actions)
            )


# -- eligibility traces (Watkins' Q(λ), SARSA(λ)) ----------------------------------------------


def _backup(
    fb: Array,
    ib: Array,
    k: int,
    n_states: int,
    n_actions: int,
    s: int,
    a: int,
    target: float,
    last: bool,
) -> None:
    """Visit (s, a) (replacing trace), move every traced pair by β δ (γλ)^age, then age the trace.

    With replacing traces a pair's trace is (γλ)^(t − last visit), so pair keys
    and visit times are the whole trace; the oldest pair leaves once its age
    reaches the horizon where its weight fell below the cut-off.
    """
    mk = ib[IO_MI] + k * MI
    off = ib[IO_KEYS] + k * ib[IP_CAP]
    toff = ib[IO_TIMES] + k * ib[IP_CAP]
    qoff = ib[ib[IO_QOFF] + k]
    n = ib[mk + MI_LEN]
    t = ib[mk + MI_CLOCK]
    key = s * n_actions + a
    found = -1
    for i in range(n):
        if ib[off + i] == key:
            found = i
            break
    if found >= 0:
        ib[toff + found] = t
    else:
        ib[off + n] = key
        ib[toff + n] = t
        n += 1
    j = qoff + key
    bd = fb[ib[IO_FP] + FP_BETA] * (target - fb[j])
    if n == 1:
        fb[j] += bd
    else:
        po = ib[IO_PW]
        last_w = ib[IP_NPW] - 1
        for i in range(n):
            age = t - ib[toff + i]
            fb[qoff + ib[off + i]] += bd * fb[po + (age if age < last_w else last_w)]
    if last:
        ib[mk + MI_LEN] = 0
        ib[mk + MI_CLOCK] = 0
        return
    t += 1
    oldest = 0
    for i in range(1, n):
        if ib[toff + i] < ib[toff + oldest]:
            oldest = i
    if t - ib[toff + oldest] >= ib[IP_HORIZON]:
        n -= 1
        ib[off + oldest] = ib[off + n]
        ib[toff + oldest] = ib[toff + n]
    ib[mk + MI_LEN] = n
    ib[mk + MI_CLOCK] = t


def _clear_trace(ib: Array, k: int) -> None:
    mk = ib[IO_MI] + k * MI
    ib[mk + MI_LEN] = 0
    ib[mk + MI_CLOCK] = 0


def _qlambda_observe(
    fb: Array,
    ib: Array,
    k: int,
    n_states: int,
    n_actions: int,
    s: int,
    a: int,
    r: float,
    s_next: int,
    terminal: bool,
) -> None:
    """Watkins' Q(λ): cut the trace at a non-greedy action or a gap, then back up δ of Q."""
    mk = ib[IO_MI] + k * MI
    qoff = ib[ib[IO_QOFF] + k]
    if ib[mk + MI_LEN] > 0:
        base = qoff + s * n_actions
        if s != ib[mk + MI_NEXT] or fb[base + a] < row_max(fb, base, n_actions):
            _clear_trace(ib, k)
    if terminal:
        _backup(fb, ib, k, n_states, n_actions, s, a, r, True)
    else:
        boot = row_max(fb, qoff + s_next * n_actions, n_actions)
        target = r + fb[ib[IO_FP] + FP_GAMMA] * boot
        _backup(fb, ib, k, n_states, n_actions, s, a, target, False)
        ib[mk + MI_NEXT] = s_next


def _sarsa_flush(fb: Array, ib: Array, k: int, n_states: int, n_actions: int) -> None:
    """Back up the pending transition as a truncation: r + γ max Q(s')."""
    mk = ib[IO_MI] + k * MI
    nxt = ib[mk + MI_NEXT]
    boot = row_max(fb, ib[ib[IO_QOFF] + k] + nxt * n_actions, n_actions)
    target = fb[ib[IO_MF] + k * MF] + fb[ib[IO_FP] + FP_GAMMA] * boot
    _backup(fb, ib, k, n_states, n_actions, ib[mk + MI_PS], ib[mk + MI_PA], target, True)
    ib[mk + MI_PENDING] = 0


def _sarsa_observe(
    fb: Array,
    ib: Array,
    k: int,
    n_states: int,
    n_actions: int,
    s: int,
    a: int,
    r: float,
    s_next: int,
    terminal: bool,
) -> None:
    """SARSA(λ): the pending transition's target is r + γ Q(s', a') with a' taken now."""
    mk = ib[IO_MI] + k * MI
    if ib[mk + MI_PENDING] != 0:
        if s == ib[mk + MI_NEXT]:
            q_next = fb[ib[ib[IO_QOFF] + k] + s * n_actions + a]
            target = fb[ib[IO_MF] + k * MF] + fb[ib[IO_FP] + FP_GAMMA] * q_next
            _backup(fb, ib, k, n_states, n_actions, ib[mk + MI_PS], ib[mk + MI_PA], target, False)
        else:
            _sarsa_flush(fb, ib, k, n_states, n_actions)
    if terminal:
        _backup(fb, ib, k, n_states, n_actions, s, a, r, True)
        ib[mk + MI_PENDING] = 0
    else:
        ib[mk + MI_PENDING] = 1
        ib[mk + MI_PS] = s
        ib[mk + MI_PA] = a
        fb[ib[IO_MF] + k * MF] = r
        ib[mk + MI_NEXT] = s_next


# -- the two entry points ---------------------------------------------------------------------


def observe(
    fb: Array,
    ib: Array,
    k: int,
    n_states: int,
    n_actions: int,
    s: int,
    a: int,
    r: float,
    s_next: int,
    terminal: bool,
    coin: int,
) -> None:
    """Module ``k`` learns from one transition (``terminal``: its schema's reinforcement ≠ 0).

    ``coin`` says what module ``k``'s own ε coin did on this step
    (:data:`COIN_HELD`, :data:`COIN_FIRED`, or :data:`NOT_ACTING`); only
    C-Trace's coin rule reads it.
    """
    kind = ib[IP_KIND]
    if kind == C_TRACE:
        _ctrace_observe(fb, ib, k, n_states, n_actions, s, a, r, s_next, terminal, coin)
    elif kind == Q_LEARNING:
        j = ib[ib[IO_QOFF] + k] + s * n_actions + a
        fo = ib[IO_FP]
        beta = fb[fo + FP_BETA]
        if ib[IO_VISITS] > 0:  # counted: β by visits is max(β, 1/n), n this entry's updates
            v = ib[IO_VISITS] + j
            ib[v] += 1
            if ib[IP_BETA_VISITS] != 0:
                rate = _visit_rate(ib[IP_BETA_VISITS], ib[v])
                if rate > beta:
                    beta = rate
        nxt = ib[ib[IO_QOFF] + k] + s_next * n_actions
        if terminal:
            fb[j] += beta * (r - fb[j])
        else:
            fb[j] += beta * (r + fb[fo + FP_GAMMA] * row_max(fb, nxt, n_actions) - fb[j])
        if ib[IP_KNOWN] > 0:  # the exploration values, at their own rate, bootstrapping X̃
            x = ib[IO_EXPLORE] + j
            beta = fb[fo + FP_EXPLORE_BETA]
            if ib[IO_OUTCOME] > 0 and _certain(fb, ib, j, s_next * 2 + int(terminal) + 1, r):
                beta = fb[fo + FP_CERTAIN_BETA]
            if ib[IP_BETA_VISITS] != 0:
                rate = _visit_rate(ib[IP_BETA_VISITS], ib[ib[IO_VISITS] + j])
                if rate > beta:
                    beta = rate
            if terminal:
                fb[x] += beta * (r - fb[x])
            else:
                boot = _explored_max(fb, ib, nxt, n_actions)
                fb[x] += beta * (r + fb[fo + FP_GAMMA] * boot - fb[x])
    elif kind == Q_LAMBDA:
        _qlambda_observe(fb, ib, k, n_states, n_actions, s, a, r, s_next, terminal)
    else:
        _sarsa_observe(fb, ib, k, n_states, n_actions, s, a, r, s_next, terminal)


def end_episode(fb: Array, ib: Array, k: int, n_states: int, n_actions: int) -> None:
    """Module ``k`` stops being fed without a terminal: bootstrap what is open from max Q(s')."""
    kind = ib[IP_KIND]
    mk = ib[IO_MI] + k * MI
    if kind == C_TRACE:
        if ib[mk + MI_LEN] > 0:
            seed = row_max(fb, ib[ib[IO_QOFF] + k] + ib[mk + MI_NEXT] * n_actions, n_actions)
            _ctrace_close(fb, ib, k, n_states, n_actions, seed)
    elif kind == Q_LAMBDA:
        _clear_trace(ib, k)
    elif kind == SARSA_LAMBDA:
        if ib[mk + MI_PENDING] != 0:
            _sarsa_flush(fb, ib, k, n_states, n_actions)
        _clear_trace(ib, k)


JITTABLE = (
    row_max,
    _count,
    _visit_rate,
    _explored,
    _certain,
    explore_row,
    _explored_max,
    _ctrace_close,
    _ctrace_observe,
    _backup,
    _clear_trace,
    _qlambda_observe,
    _sarsa_flush,
    _sarsa_observe,
    observe,
    end_episode,
)
"""Every function the compiled engine registers with numba, callees first."""
