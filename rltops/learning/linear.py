"""The learners' linear forms over tile-coded features, written once for every engine.

A linear Q-module keeps ``memory × A`` weights: Q(s, a) is the sum of the
weights ``w[i · A + a]`` of the ``n`` tiles ``i`` that are active in ``s``
(:mod:`rltops.learning.tiles`).  Every rule moves each active weight by
``(β / n) · δ``: the step size per tiling, so β is the step of Q itself, as
Sutton & Barto write α = 0.5/8 for eight tilings.

The rules, for module ``k`` fed the transition (s, a, r, s′):

* **Q** — δ = r + γ max_b Q(s′, b) − Q(s, a) (no bootstrap when terminal).
* **Watkins' Q(λ)** — the same δ, applied along an eligibility trace over
  (weight, action) pairs; the trace is cut where module ``k`` did not act
  greedily (its coin fired, or, for a module that did not act, ``a`` is not
  its unique argmax), before the pair is added.
* **SARSA(λ)** — δ = r + γ Q(s′, a′) − Q(s, a), ``a′`` the module's next
  action (or max_b where it does not act next: its run ends).  On-policy, so
  never concurrent.
* **C-Trace** — the paper's corrected truncated returns: transitions are kept
  in a segment until exploration begins (the coin rule), a terminal, or the
  module stops; then every pair of the segment moves toward its λ-return
  computed backwards from the seed max_b Q(s_end, b), bootstrapping
  ``(1 − λ) max_b Q(s_{i+1}, b)`` at every step, latest pair first.

Traces are Sutton's (1996) sparse list: pairs whose trace falls below
``floor`` (the learner's ``trace_cutoff``, 1e-3 by default as for tables) leave
it, and at most ``cap`` pairs are kept (the smallest leaves).  ``replacing`` sets a pair's trace to 1 each visit, else it adds 1.

Every function is plain Python over numpy arrays and scalars; numba compiles
the same source for the compiled engine, which is why both give the same weights.
Arrays, for ``K`` modules with at most ``T`` tilings and trace/segment capacity ``C``:

``w`` float64 — every module's weights, module ``k``'s at ``woff[k]``; with counts
    (``li[I_COFF]`` > 0: a β schedule, exploration values or a bonus), one update count
    per weight at ``w[li[I_COFF] + j]`` (exact in a float below 2^53), and with exploration
    values (``li[I_XOFF]`` > 0) a second set of weights X at ``w[li[I_XOFF] + j]``.
``tiles`` int64 ``[2, K, T]`` — the active weight rows (``woff + i·A``) of the
    two states the loop holds, ``tiles[p]`` for the current one.
``tkey`` int64 ``[K, C]``, ``tval`` float64 ``[K, C]``, ``tlen`` int64 ``[K]`` —
    traces (keys are weight indices), or C-Trace's segment (``tkey[k, i]`` its
    action, ``tval[k, i]`` its reward, ``seg[k, i, :]`` its tiles).
``pos`` int64 ``[len(w)]`` — where a weight is in its module's trace (−1: not).
"""

from __future__ import annotations

import math
from typing import Any

__all__ = [
    "LC_TRACE",
    "LQ",
    "LQ_LAMBDA",
    "LSARSA_LAMBDA",
    "behaviour_values",
    "best_actions",
    "explored_value",
    "least_count",
    "linear_end",
    "linear_observe",
    "q_value",
]

LC_TRACE = 0
LQ = 1
LQ_LAMBDA = 2
LSARSA_LAMBDA = 3

# learner parameters: lp (float64) and li (int64)
P_BETA = 0
P_GAMMA = 1
P_LAM = 2
P_FLOOR = 3
P_EXPLORE_BETA = 4  # the exploration weights' β (known_after)
P_OPTIMISM = 5  # X̃ of a pair not yet known (known_after)
P_SIZE = 6
I_KIND = 0
I_REPLACING = 1
I_COIN = 2  # C-Trace: cut where the acting module's ε coin fired (else: at non-greedy actions)
I_MAX_SEGMENT = 3  # 0: no bound
I_CAP = 4
I_N_ACTIONS = 5
I_RATE = 6  # Q's rate: 0 constant β; 1 max(β, 1/n); 2 max(β, n^−¾), n a weight's updates
I_KNOWN = 7  # m > 0: exploration values, a pair known once each of its weights had m updates
I_XOFF = 8  # where the exploration weights X start in ``w`` (0: none)
I_COFF = 9  # where the weights' update counts start in ``w`` (0: none kept)
I_SIZE = 10

COIN_HELD = 0
COIN_FIRED = 1
NOT_ACTING = -1

Array = Any


def q_value(w: Array, tiles: Array, p: int, k: int, n: int, a: int) -> float:
    """Q(s, a) of module ``k`` for the state whose tiles are ``tiles[p, k, :n]``."""
    total = 0.0
    for i in range(n):
        total += w[tiles[p, k, i] + a]
    return total


def _q_max(w: Array, tiles: Array, p: int, k: int, n: int, n_actions: int) -> float:
    m = q_value(w, tiles, p, k, n, 0)
    for a in range(1, n_actions):
        v = q_value(w, tiles, p, k, n, a)
        if v > m:
            m = v
    return m


def best_actions(w: Array, tiles: Array, p: int, k: int, n: int, n_actions: int, out: Array) -> int:
    """Write the greedy actions of module ``k`` (the ties, in order) to ``out``; how many."""
    m = q_value(w, tiles, p, k, n, 0)
    count = 1
    out[0] = 0
    for a in range(1, n_actions):
        v = q_value(w, tiles, p, k, n, a)
        if v > m:
            m = v
            count = 1
            out[0] = a
        elif v == m:
            out[count] = a
            count += 1
    return count


def _rate(kind: int, count: float, beta: float) -> float:
    """A weight's step after ``count`` updates: β (``kind`` 0), max(β, 1/n) (1) or
    max(β, n^−¾) (2, as 1/(√n·√√n), as the tables' :func:`rltops.learning.rules` rate)."""
    if kind == 0:
        return beta
    if kind == 1:
        rate = 1.0 / count
    else:
        root = math.sqrt(count)
        rate = 1.0 / (root * math.sqrt(root))
    return rate if rate > beta else beta


def least_count(w: Array, li: Array, tiles: Array, p: int, k: int, n: int, a: int) -> float:
    """The fewest updates among the active weights of (s, a), ``s`` the state ``tiles[p]``:
    how often the pair has been learnt from, as ``known_after`` and the bonus count it (a
    state never seen has a tile never updated)."""
    c = li[I_COFF]
    m = w[c + tiles[p, k, 0] + a]
    for i in range(1, n):
        v = w[c + tiles[p, k, i] + a]
        if v < m:
            m = v
    return m  # type: ignore[no-any-return]


def explored_value(
    w: Array, lp: Array, li: Array, tiles: Array, p: int, k: int, n: int, a: int
) -> float:
    """X̃(s, a): the exploration weights' sum once every active weight of the pair had
    ``known_after`` updates, else the optimism."""
    if least_count(w, li, tiles, p, k, n, a) < li[I_KNOWN]:
        return lp[P_OPTIMISM]  # type: ignore[no-any-return]
    xo = li[I_XOFF]
    total = 0.0
    for i in range(n):
        total += w[xo + tiles[p, k, i] + a]
    return total


def _explored_max(
    w: Array, lp: Array, li: Array, tiles: Array, p: int, k: int, n: int, n_actions: int
) -> float:
    m = explored_value(w, lp, li, tiles, p, k, n, 0)
    for a in range(1, n_actions):
        v = explored_value(w, lp, li, tiles, p, k, n, a)
        if v > m:
            m = v
    return m


def behaviour_values(
    w: Array, lp: Array, li: Array, tiles: Array, pk: tuple[int, int, int], weight: float,
    bonus: float, out: Array, o: int,
) -> None:  # fmt: skip
    """What module ``k`` acts on while learning, ``pk = (p, k, n)``, into ``out[o : o + A]``:
    ``Q + weight·(X̃ − Q)`` with exploration values (else Q), plus ``bonus / √(1 + n(s, a))``,
    ``n(s, a)`` the pair's :func:`least_count` — the tables' rule over tiles."""
    p, k, n = pk
    for a in range(li[I_N_ACTIONS]):
        v = q_value(w, tiles, p, k, n, a)
        if li[I_XOFF] > 0:
            x = explored_value(w, lp, li, tiles, p, k, n, a)
            v = x if weight == 1.0 else v + weight * (x - v)
        if bonus > 0.0:
            v += bonus / math.sqrt(1.0 + least_count(w, li, tiles, p, k, n, a))
        out[o + a] = v


def _counted_q_step(
    w: Array, lp: Array, li: Array, tiles: Array, pk: tuple[int, int, int], a: int,
    r: float, terminal: bool, delta: float,
) -> None:  # fmt: skip
    """One-step Q with counts (``pk = (p, k, n)``): each active weight of (s, a) counts the
    update and moves by its own rate over the tilings; with exploration values X learns from
    the same transition at its β, bootstrapping max X̃(s′) (the tables' ``known_after``)."""
    p, k, n = pk
    c = li[I_COFF]
    kind = li[I_RATE]
    for i in range(n):
        w[c + tiles[p, k, i] + a] += 1.0
    xo = li[I_XOFF]
    dx = 0.0
    if xo > 0:  # X's target, read with the counts just made (as the tables' rule reads them)
        xa = 0.0
        for i in range(n):
            xa += w[xo + tiles[p, k, i] + a]
        target = r
        if not terminal:
            target += lp[P_GAMMA] * _explored_max(w, lp, li, tiles, 1 - p, k, n, li[I_N_ACTIONS])
        dx = target - xa
    for i in range(n):
        j = tiles[p, k, i] + a
        count = w[c + j]
        w[j] += _rate(kind, count, lp[P_BETA]) / n * delta
        if xo > 0:
            w[xo + j] += _rate(kind, count, lp[P_EXPLORE_BETA]) / n * dx


def _greedy(w: Array, tiles: Array, p: int, k: int, n: int, n_actions: int, a: int) -> bool:
    """Whether ``a`` is module ``k``'s unique argmax (a tie is not greedy enough to trust)."""
    qa = q_value(w, tiles, p, k, n, a)
    for b in range(n_actions):  # noqa: SIM110 - numba compiles loops, not generators
        if b != a and q_value(w, tiles, p, k, n, b) >= qa:
            return False
    return True


def _clear(pos: Array, tkey: Array, tlen: Array, k: int) -> None:
    for i in range(tlen[k]):
        pos[tkey[k, i]] = -1
    tlen[k] = 0


def _add_trace(
    pos: Array, tkey: Array, tval: Array, tlen: Array, k: int, key: int, replacing: int, cap: int
) -> None:
    j = pos[key]
    if j >= 0:
        if replacing != 0:
            tval[k, j] = 1.0
        else:
            tval[k, j] += 1.0
        return
    n = tlen[k]
    if n == cap:  # full: the smallest trace leaves (the earliest of equals)
        small = 0
        for i in range(1, n):
            if tval[k, i] < tval[k, small]:
                small = i
        pos[tkey[k, small]] = -1
        n -= 1
        tkey[k, small] = tkey[k, n]
        tval[k, small] = tval[k, n]
        if small < n:
            pos[tkey[k, small]] = small
    tkey[k, n] = key
    tval[k, n] = 1.0
    pos[key] = n
    tlen[k] = n + 1


def _trace_step(
    w: Array,
    lp: Array,
    li: Array,
    tiles: Array,
    p: int,
    k: int,
    n: int,
    a: int,
    delta: float,
    terminal: bool,
    tkey: Array,
    tval: Array,
    tlen: Array,
    pos: Array,
) -> None:
    """Add (s, a)'s tiles to module ``k``'s trace, move every traced weight, decay, prune."""
    for i in range(n):
        _add_trace(pos, tkey, tval, tlen, k, tiles[p, k, i] + a, li[I_REPLACING], li[I_CAP])
    step = lp[P_BETA] / n * delta
    m = tlen[k]
    for i in range(m):
        w[tkey[k, i]] += step * tval[k, i]
    if terminal:
        _clear(pos, tkey, tlen, k)
        return
    decay = lp[P_GAMMA] * lp[P_LAM]
    floor = lp[P_FLOOR]
    i = 0
    while i < m:
        v = tval[k, i] * decay
        if v < floor:
            pos[tkey[k, i]] = -1
            m -= 1
            if i < m:
                tkey[k, i] = tkey[k, m]
                tval[k, i] = tval[k, m]
                pos[tkey[k, i]] = i
        else:
            tval[k, i] = v
            i += 1
    tlen[k] = m


def _ctrace_close(
    w: Array,
    lp: Array,
    li: Array,
    k: int,
    n: int,
    seed: float,
    tkey: Array,
    tval: Array,
    tlen: Array,
    seg: Array,
    ret: Array,
) -> None:
    """Move every pair of module ``k``'s segment toward its corrected return; empty it."""
    length = tlen[k]
    n_actions = li[I_N_ACTIONS]
    gamma = lp[P_GAMMA]
    lam = lp[P_LAM]
    g = seed
    for i in range(length - 1, -1, -1):
        if i < length - 1 and lam < 1.0:
            m = q_value(w, seg[k], i + 1, 0, n, 0)
            for b in range(1, n_actions):
                v = q_value(w, seg[k], i + 1, 0, n, b)
                if v > m:
                    m = v
            g = (1.0 - lam) * m + lam * g
        g = tval[k, i] + gamma * g
        ret[i] = g
    step = lp[P_BETA] / n
    for i in range(length - 1, -1, -1):  # latest pair first
        a = tkey[k, i]
        delta = ret[i] - q_value(w, seg[k], i, 0, n, a)
        for j in range(n):
            w[seg[k, i, 0, j] + a] += step * delta
    tlen[k] = 0


def linear_observe(
    w: Array,
    lp: Array,
    li: Array,
    tiles: Array,
    p: int,
    k: int,
    n: int,
    a: int,
    r: float,
    a_next: int,
    terminal: bool,
    coin: int,
    tkey: Array,
    tval: Array,
    tlen: Array,
    pos: Array,
    seg: Array,
    ret: Array,
) -> None:
    """Learn module ``k``'s transition from the state ``tiles[p]`` by ``a`` to ``tiles[1 - p]``.

    ``a_next``: the module's own next action (SARSA), −1 where it does not act
    next; ``coin``: what the module's ε coin did for ``a`` (:data:`NOT_ACTING`
    if another module acted).
    """
    kind = li[I_KIND]
    n_actions = li[I_N_ACTIONS]
    q = 1 - p
    if kind == LC_TRACE:
        length = tlen[k]
        if length > 0:
            if li[I_COIN] != 0 and coin != NOT_ACTING:
                cut = coin == COIN_FIRED
            elif li[I_COIN] != 0:  # a module that did not act: only its unique argmax goes on
                cut = not _greedy(w, tiles, p, k, n, n_actions, a)
            else:  # the argmax rule: an action outside the argmax (a tie counts as greedy)
                cut = q_value(w, tiles, p, k, n, a) < _q_max(w, tiles, p, k, n, n_actions)
            if cut:
                _ctrace_close(
                    w, lp, li, k, n, _q_max(w, tiles, p, k, n, n_actions), tkey, tval, tlen, seg,
                    ret,
                )  # fmt: skip
        length = tlen[k]
        for j in range(n):
            seg[k, length, 0, j] = tiles[p, k, j]
            seg[k, length + 1, 0, j] = tiles[q, k, j]  # the state after, the seed's if it ends
        tkey[k, length] = a
        tval[k, length] = r
        length += 1
        tlen[k] = length
        if terminal:
            _ctrace_close(w, lp, li, k, n, 0.0, tkey, tval, tlen, seg, ret)
        elif length == li[I_MAX_SEGMENT] or length == li[I_CAP]:
            _ctrace_close(
                w, lp, li, k, n, _q_max(w, tiles, q, k, n, n_actions), tkey, tval, tlen, seg, ret
            )
        return
    qa = q_value(w, tiles, p, k, n, a)
    if terminal:
        target = r
    elif kind == LSARSA_LAMBDA and a_next >= 0:
        target = r + lp[P_GAMMA] * q_value(w, tiles, q, k, n, a_next)
    else:
        target = r + lp[P_GAMMA] * _q_max(w, tiles, q, k, n, n_actions)
    delta = target - qa
    if kind == LQ and li[I_COFF] > 0:
        _counted_q_step(w, lp, li, tiles, (p, k, n), a, r, terminal, delta)
        return
    if kind == LQ:
        step = lp[P_BETA] / n * delta
        for i in range(n):
            w[tiles[p, k, i] + a] += step
        return
    if kind == LQ_LAMBDA:
        explored = (
            coin == COIN_FIRED
            if coin != NOT_ACTING
            else not _greedy(w, tiles, p, k, n, n_actions, a)
        )
        if explored:
            _clear(pos, tkey, tlen, k)
    _trace_step(w, lp, li, tiles, p, k, n, a, delta, terminal, tkey, tval, tlen, pos)


def linear_end(
    w: Array,
    lp: Array,
    li: Array,
    k: int,
    n: int,
    tkey: Array,
    tval: Array,
    tlen: Array,
    pos: Array,
    seg: Array,
    ret: Array,
) -> None:
    """Module ``k`` is no longer fed (another TOP runs, the goal holds, the trial ends): its
    C-Trace segment closes on max_b Q(s_next, b), its trace is dropped."""
    if li[I_KIND] == LC_TRACE:
        length = tlen[k]
        if length > 0:
            n_actions = li[I_N_ACTIONS]
            m = q_value(w, seg[k], length, 0, n, 0)
            for b in range(1, n_actions):
                v = q_value(w, seg[k], length, 0, n, b)
                if v > m:
                    m = v
            _ctrace_close(w, lp, li, k, n, m, tkey, tval, tlen, seg, ret)
    else:
        _clear(pos, tkey, tlen, k)


JITTABLE = (
    q_value,
    _q_max,
    best_actions,
    _rate,
    least_count,
    explored_value,
    _explored_max,
    behaviour_values,
    _counted_q_step,
    _greedy,
    _clear,
    _add_trace,
    _trace_step,
    _ctrace_close,
    linear_observe,
    linear_end,
)
"""The functions the compiled engine compiles into its trial loop."""
