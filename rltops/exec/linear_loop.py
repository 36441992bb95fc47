"""The trial loop over a continuous world: plan executor, TOP executor and linear learning.

One trial, written once as plain Python over numpy arrays and three world
functions, so the same source runs on both engines:

* the Python engine calls it with closures over any
  :class:`~rltops.envs.base.ContinuousEnv` (Gymnasium, the hexapod), whose
  ``label`` grows the high-level tables as new high-level states appear;
* the compiled engine (:mod:`rltops.exec.compiled`) hands it to numba with a
  world's own jitted ``step``/``label``/``values`` (a numpy-simulated world
  such as :mod:`rltops.envs.mountain_car`), the high-level tables filled for
  every combination of its atoms beforehand.

Per primitive step: the world steps; its atoms give the high-level state
``h`` (goal, active TOP, each TOP's pre-image and reinforcement, all cached by
``h``); its features give every fed module's tiles; the next action is chosen
(before learning, as Sutton & Barto's SARSA(λ) does); then every fed module
learns from the same transition (:func:`rltops.learning.linear.linear_observe`).
Random numbers come from a generator of the loop's own (:func:`uniform`, MRG32k3a)
seeded from the run's generator, so no call needs to come back for more.
"""

from __future__ import annotations

from typing import Any

from rltops.exec.kernel import explore_action, tie_rank
from rltops.learning.linear import (
    COIN_FIRED,
    COIN_HELD,
    NOT_ACTING,
    best_actions,
    linear_end,
    linear_observe,
)
from rltops.learning.tiles import tile_indices

__all__ = [
    "CF_CAP",
    "CF_CONCURRENT",
    "CF_LEARN",
    "CF_N_ACTIONS",
    "CF_N_MODULES",
    "CF_SIZE",
    "CF_STEP_COST",
    "CF_TIES_FIRST",
    "OUT_CAPPED",
    "OUT_FAILURES",
    "OUT_HIGH",
    "OUT_SIZE",
    "OUT_STATUS",
    "OUT_STEPS",
    "OUT_SUCCESSES",
    "RNG_SIZE",
    "STATUS_UNCOVERED",
    "run_trial",
    "seed_state",
    "uniform",
]

CF_N_MODULES = 0
CF_N_ACTIONS = 1
CF_LEARN = 2
CF_CONCURRENT = 3
CF_CAP = 4
CF_TIES_FIRST = 5
CF_STEP_COST = 6  # every module's reward is −1 per step, terminal at the goal (flat baseline)
CF_SIZE = 7

OUT_STEPS = 0
OUT_CAPPED = 1
OUT_SUCCESSES = 2
OUT_FAILURES = 3
OUT_STATUS = 4
OUT_HIGH = 5  # the high-level state the trial ended in
OUT_SIZE = 6  # then each module's primitive steps this trial

STATUS_UNCOVERED = 1
"""The trial stopped in a high-level state where no TOP of the plan applies."""

_M1 = 4294967087
_M2 = 4294944443
_NORM = 1.0 / (_M1 + 1.0)
RNG_SIZE = 6
"""The generator's state: six ints (:func:`uniform`)."""

Array = Any


def uniform(rng: Array) -> float:
    """The next number in (0, 1) of L'Ecuyer's MRG32k3a with state ``rng[0:6]``.

    Every product stays below 2^53, so the arithmetic is exact in Python and in
    numba's int64 alike: both engines draw the same numbers.
    """
    p1 = (1403580 * rng[1] - 810728 * rng[0]) % _M1
    rng[0] = rng[1]
    rng[1] = rng[2]
    rng[2] = p1
    p2 = (527612 * rng[5] - 1370589 * rng[3]) % _M2
    rng[3] = rng[4]
    rng[4] = rng[5]
    rng[5] = p2
    diff: int = p1 - p2 if p1 > p2 else p1 - p2 + _M1
    return diff * _NORM


def seed_state(seed: int) -> Array:
    """A generator state from one seed (through numpy's, so every seed gives a valid state)."""
    import numpy as np

    g = np.random.default_rng(seed)
    state = np.zeros(RNG_SIZE, dtype=np.int64)
    state[:3] = g.integers(1, _M1, size=3)
    state[3:] = g.integers(1, _M2, size=3)
    return state


def _code(
    x: Array,
    m: int,
    cols: Array,
    lows: Array,
    scales: Array,
    tops: Array,
    dims: Array,
    tilings: Array,
    memory: Array,
    woff: Array,
    n_actions: int,
    coords: Array,
    tiles: Array,
    p: int,
) -> None:
    """Module ``m``'s active weight rows for the features ``x``, into ``tiles[p, m]``."""
    row = tiles[p, m]
    n = tilings[m]
    tile_indices(x, cols[m], lows[m], scales[m], tops[m], dims[m], n, memory[m], coords, row, 0)
    base = woff[m]
    for t in range(n):
        row[t] = base + row[t] * n_actions


def _choose(
    w: Array,
    tiles: Array,
    p: int,
    k: int,
    n: int,
    n_actions: int,
    eps: float,
    ties_first: bool,
    acts: Array,
    rng: Array,
) -> tuple[int, int]:
    """The TOP executor: ε-greedy over module ``k``'s linear values, one uniform for it all."""
    u = uniform(rng)
    if u < eps:
        return explore_action(u, n_actions / eps, n_actions), COIN_FIRED
    c = best_actions(w, tiles, p, k, n, n_actions, acts)
    if c == 1 or ties_first:
        return acts[0], COIN_HELD
    inv = 1.0 / (1.0 - eps)
    return acts[tie_rank(u, eps, inv, c)], COIN_HELD


def run_trial(
    state: Array,
    step_fn: Any,
    label_fn: Any,
    values_fn: Any,
    hl_goal: Array,
    hl_active: Array,
    hl_pre: Array,
    hl_rew: Array,
    cf: Array,
    eps: Array,
    cols: Array,
    lows: Array,
    scales: Array,
    tops: Array,
    dims: Array,
    tilings: Array,
    memory: Array,
    woff: Array,
    x: Array,
    coords: Array,
    acts: Array,
    w: Array,
    lp: Array,
    li: Array,
    tiles: Array,
    tkey: Array,
    tval: Array,
    tlen: Array,
    pos: Array,
    seg: Array,
    ret: Array,
    rng: Array,
    out: Array,
) -> int:
    """Run one trial from the world's current state; its figures into ``out``; the status."""
    n_mod = cf[CF_N_MODULES]
    n_actions = cf[CF_N_ACTIONS]
    learn = cf[CF_LEARN] != 0
    conc = cf[CF_CONCURRENT] != 0
    cap = cf[CF_CAP]
    ties_first = cf[CF_TIES_FIRST] != 0
    step_cost = cf[CF_STEP_COST] != 0
    for i in range(OUT_SIZE + n_mod):
        out[i] = 0
    h = label_fn(state)
    if hl_goal[h] != 0:
        return 0
    k = hl_active[h]
    out[OUT_HIGH] = h
    if k < 0:
        out[OUT_CAPPED] = 1  # not reached: learning stops with an error, a greedy episode fails
        out[OUT_STATUS] = STATUS_UNCOVERED
        return STATUS_UNCOVERED
    values_fn(state, x)
    p = 0
    for m in range(n_mod):
        if m == k or (learn and conc and hl_pre[h * n_mod + m] != 0):
            _code(x, m, cols, lows, scales, tops, dims, tilings, memory, woff, n_actions, coords,
                  tiles, p)  # fmt: skip
    a, coin = _choose(w, tiles, p, k, tilings[k], n_actions, eps[k], ties_first, acts, rng)
    steps = 0
    status = 0
    while True:
        over_flag = step_fn(state, a)
        steps += 1
        out[OUT_SIZE + k] += 1
        h2 = label_fn(state)
        values_fn(state, x)
        goal2 = hl_goal[h2] != 0
        k2 = -1 if goal2 else hl_active[h2]
        over = goal2 or steps >= cap or over_flag != 0
        if not over and k2 < 0:
            over = True
            status = STATUS_UNCOVERED
        q = 1 - p
        for m in range(n_mod):
            # s′'s tiles: for every module learning from this step, and every module that will
            # act or learn from the next one (a module entering its pre-image needs them then)
            fed = m == k or (conc and hl_pre[h * n_mod + m] != 0)
            fed_next = m == k2 or (conc and hl_pre[h2 * n_mod + m] != 0)
            if (learn and fed) or (not over and fed_next):
                _code(x, m, cols, lows, scales, tops, dims, tilings, memory, woff, n_actions,
                      coords, tiles, q)  # fmt: skip
        a2 = -1
        coin2 = COIN_HELD
        if not over:
            a2, coin2 = _choose(
                w, tiles, q, k2, tilings[k2], n_actions, eps[k2], ties_first, acts, rng
            )
        r_k = hl_rew[h2 * n_mod + k]
        if r_k > 0:
            out[OUT_SUCCESSES] += 1
        elif r_k < 0:
            out[OUT_FAILURES] += 1
        if learn:
            for m in range(n_mod):
                if not (m == k or (conc and hl_pre[h * n_mod + m] != 0)):
                    continue
                terminal = hl_rew[h2 * n_mod + m] != 0  # the monolithic module's: at the goal
                r = -1 if step_cost else hl_rew[h2 * n_mod + m]
                cont = (
                    (not over)
                    and (not terminal)
                    and (m == k2 or (conc and hl_pre[h2 * n_mod + m] != 0))
                )
                a_next = a2 if (cont and m == k and m == k2) else -1
                mc = coin if m == k else NOT_ACTING
                linear_observe(w, lp, li, tiles, p, m, tilings[m], a, float(r), a_next, terminal,
                               mc, tkey, tval, tlen, pos, seg, ret)  # fmt: skip
                if not terminal and not cont:
                    linear_end(w, lp, li, m, tilings[m], tkey, tval, tlen, pos, seg, ret)
        if over:
            out[OUT_CAPPED] = 0 if goal2 else 1
            break
        p = q
        h = h2
        k = k2
        a = a2
        coin = coin2
    out[OUT_STEPS] = steps
    out[OUT_STATUS] = status
    out[OUT_HIGH] = h2
    return status


JITTABLE = (uniform, _code, _choose)
"""The loop's helpers the compiled engine registers with numba before compiling :func:`run_trial`."""
