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

:func:`run_trial` takes the world's three functions and its arrays in five
groups named by meaning (:class:`HighLevel`, :class:`Control`, :class:`Coding`,
:class:`Linear`, :class:`Work`) and the output row; a trial records the TOPs
it ran in the order they first ran (``out[OUT_SIZE + k]``: TOP ``k``'s rank,
0 if it never ran), as the tabular kernel does.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from rltops.exec.kernel import (
    SEG_FAILURE,
    SEG_INTERRUPTED,
    SEG_SUCCESS,
    act,
    explore_action,
    record_segment,
    tie_rank,
)
from rltops.learning.exploration import (
    XP_BONUS,
    XS_EPSILON,
    XS_INV,
    XS_SCALE,
    XS_SIZE,
    XS_TEMPERATURE,
    boltzmann_index,
    cool,
    decay_after_episode,
    decay_after_step,
    decays_per_step,
    explore_weight,
    scratch_offset,
)
from rltops.learning.linear import (
    COIN_FIRED,
    COIN_HELD,
    I_XOFF,
    NOT_ACTING,
    behaviour_values,
    best_actions,
    linear_end,
    linear_observe,
    q_value,
)
from rltops.learning.tiles import tile_indices

__all__ = [
    "CF_CAP",
    "CF_CONCURRENT",
    "CF_LEARN",
    "CF_N_ACTIONS",
    "CF_N_MODULES",
    "CF_SIZE",
    "CF_STATS",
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
CF_STATS = 7  # record each TOP's executions in Work.segments (rltops.exec.statistics)
CF_SIZE = 8

OUT_STEPS = 0
OUT_CAPPED = 1
OUT_SUCCESSES = 2
OUT_FAILURES = 3
OUT_STATUS = 4
OUT_HIGH = 5  # the high-level state the trial ended in
OUT_SIZE = 6  # then each module's rank in the order the TOPs first ran this trial (0: never)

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


class HighLevel(NamedTuple):
    """The world's tables per high-level state ``h``: the goal, the active TOP, and each TOP's
    pre-image and reinforcement (``h·K + k``)."""

    goal: Array
    active: Array
    pre: Array
    rew: Array


class Control(NamedTuple):
    """How the trial runs: the configuration (CF_*), each module's exploration (the schedule's
    state, :mod:`rltops.learning.exploration`), the generator's state."""

    cf: Array
    eps: Array
    rng: Array


class Coding(NamedTuple):
    """Every module's tile coding (:func:`rltops.learning.tiles.tile_indices`' arguments, one
    row per module) and where its weights start (``woff``)."""

    cols: Array
    lows: Array
    scales: Array
    tops: Array
    dims: Array
    tilings: Array
    memory: Array
    woff: Array


class Work(NamedTuple):
    """Scratch buffers: the features, the tile coder's coordinates, tied actions, and the
    active tiles ``tiles[p, m]`` of the step's two states (``p`` and ``1 − p``)."""

    x: Array
    coords: Array
    acts: Array
    tiles: Array
    segments: Array  # CF_STATS: the trial's executions, rows of the kernel's SEG_SIZE ints
    n_segments: Array  # [0]: how many the trial recorded (at most one per step)


class Linear(NamedTuple):
    """The linear modules' state: weights, the rules' parameters, and the traces or C-Trace
    segments (:func:`rltops.learning.linear.linear_observe`'s buffers)."""

    w: Array
    lp: Array
    li: Array
    tkey: Array
    tval: Array
    tlen: Array
    pos: Array
    seg: Array
    ret: Array


def _code(coding: Coding, work: Work, m: int, n_actions: int, p: int) -> None:
    """Module ``m``'s active weight rows for the features ``work.x``, into ``tiles[p, m]``."""
    row = work.tiles[p, m]
    n = coding.tilings[m]
    tile_indices(
        work.x, coding.cols[m], coding.lows[m], coding.scales[m], coding.tops[m],
        coding.dims[m], n, coding.memory[m], work.coords, row, 0,
    )  # fmt: skip
    base = coding.woff[m]
    for t in range(n):
        row[t] = base + row[t] * n_actions


def _choose(ctl: Control, learners: Linear, work: Work, p: int, k: int, n: int) -> tuple[int, int]:
    """The TOP executor: ε-greedy (or Boltzmann, where the module has a temperature) over
    module ``k``'s linear values — while learning with exploration values or a bonus, over
    :func:`~rltops.learning.linear.behaviour_values` — one uniform for it all."""
    n_actions = ctl.cf[CF_N_ACTIONS]
    eps = ctl.eps[k * XS_SIZE + XS_EPSILON]
    u = uniform(ctl.rng)
    temperature = ctl.eps[k * XS_SIZE + XS_TEMPERATURE]
    if temperature > 0:
        return _softmax(ctl, learners, work, p, k, n, u, temperature)
    n_mod = ctl.cf[CF_N_MODULES]
    bonus = ctl.eps[n_mod * XS_SIZE + XP_BONUS]
    if ctl.cf[CF_LEARN] != 0 and (learners.li[I_XOFF] > 0 or bonus > 0):
        o = scratch_offset(n_mod)
        weight = explore_weight(ctl.eps, n_mod, k)
        behaviour_values(learners.w, learners.lp, learners.li, work.tiles, (p, k, n), weight,
                         bonus, ctl.eps, o)  # fmt: skip
        scale = ctl.eps[k * XS_SIZE + XS_SCALE]
        inv = ctl.eps[k * XS_SIZE + XS_INV]
        a = act(ctl.eps, o, n_actions, u, eps, scale, inv, ctl.cf[CF_TIES_FIRST] != 0)
        return a, COIN_FIRED if u < eps else COIN_HELD
    if u < eps:
        return explore_action(u, n_actions / eps, n_actions), COIN_FIRED
    acts = work.acts
    c = best_actions(learners.w, work.tiles, p, k, n, n_actions, acts)
    if c == 1 or ctl.cf[CF_TIES_FIRST] != 0:
        return acts[0], COIN_HELD
    inv = 1.0 / (1.0 - eps)
    return acts[tie_rank(u, eps, inv, c)], COIN_HELD


def _softmax(
    ctl: Control, lr: Linear, work: Work, p: int, k: int, n: int, u: float, temperature: float
) -> tuple[int, int]:
    """Module ``k``'s Boltzmann choice on its linear values (into the schedule's scratch) with
    the uniform ``u``; the coin fires where the action is not greedy."""
    n_actions = ctl.cf[CF_N_ACTIONS]
    w = scratch_offset(ctl.cf[CF_N_MODULES])
    xs = ctl.eps
    bonus = xs[ctl.cf[CF_N_MODULES] * XS_SIZE + XP_BONUS]
    if bonus > 0 and ctl.cf[CF_LEARN] != 0:  # Q + the bonus (no exploration values here)
        behaviour_values(lr.w, lr.lp, lr.li, work.tiles, (p, k, n), 1.0, bonus, xs, w)
    else:
        for a in range(n_actions):
            xs[w + a] = q_value(lr.w, work.tiles, p, k, n, a)
    best = 0
    for a in range(1, n_actions):
        if xs[w + a] > xs[w + best]:
            best = a
    a = boltzmann_index(xs, w, n_actions, u, temperature)
    return a, COIN_FIRED if xs[w + a] < xs[w + best] else COIN_HELD


def _fed(cf: Array, high: HighLevel, h: int, m: int, k: int) -> bool:
    """Whether module ``m`` is fed in ``h`` where TOP ``k`` acts (concurrent: every module whose
    pre-image holds there)."""
    return m == k or (cf[CF_CONCURRENT] != 0 and high.pre[h * cf[CF_N_MODULES] + m] != 0)


def _code_next(
    ctl: Control,
    high: HighLevel,
    coding: Coding,
    work: Work,
    now: Any,
    nxt: Any,
    q: int,
    over: bool,
) -> None:
    """s′'s tiles (into ``tiles[q]``): for every module learning from this step, and every module
    that will act or learn from the next one (a module entering its pre-image needs them then)."""
    cf = ctl.cf
    learn = cf[CF_LEARN] != 0
    for m in range(cf[CF_N_MODULES]):
        if (learn and _fed(cf, high, now[0], m, now[1])) or (
            not over and _fed(cf, high, nxt[0], m, nxt[1])
        ):
            _code(coding, work, m, cf[CF_N_ACTIONS], q)


def _learn(
    ctl: Control,
    high: HighLevel,
    coding: Coding,
    lr: Linear,
    work: Work,
    p: int,
    now: Any,
    nxt: Any,
    over: bool,
) -> None:
    """Every module fed in ``h`` learns from the step ``now = (h, k, a, coin)`` to
    ``nxt = (h2, k2, a2)``; a module whose run ends there without a terminal bootstraps."""
    cf = ctl.cf
    n_mod = cf[CF_N_MODULES]
    h, k, a, coin = now
    h2, k2, a2 = nxt
    for m in range(n_mod):
        if not _fed(cf, high, h, m, k):
            continue
        terminal = high.rew[h2 * n_mod + m] != 0  # the monolithic module's: at the goal
        r = -1 if cf[CF_STEP_COST] != 0 else high.rew[h2 * n_mod + m]
        cont = (not over) and (not terminal) and _fed(cf, high, h2, m, k2)
        a_next = a2 if (cont and m == k and m == k2) else -1
        mc = coin if m == k else NOT_ACTING
        n = coding.tilings[m]
        linear_observe(lr.w, lr.lp, lr.li, work.tiles, p, m, n, a, float(r), a_next, terminal,
                       mc, lr.tkey, lr.tval, lr.tlen, lr.pos, lr.seg, lr.ret)  # fmt: skip
        if not terminal and not cont:
            linear_end(lr.w, lr.lp, lr.li, m, n, lr.tkey, lr.tval, lr.tlen, lr.pos, lr.seg, lr.ret)


def _ran(out: Array, n_mod: int, k: int) -> None:
    """TOP ``k`` takes a step: the first time this trial, it is given the next rank (1, 2, …) in
    ``out[OUT_SIZE + k]``, the order the TOPs first ran in, as the tabular loop records it."""
    if out[OUT_SIZE + k] == 0:
        rank = 1
        for m in range(n_mod):
            if out[OUT_SIZE + m] >= rank:
                rank = out[OUT_SIZE + m] + 1
        out[OUT_SIZE + k] = rank


def run_trial(
    state: Array,
    step_fn: Any,
    label_fn: Any,
    values_fn: Any,
    high: HighLevel,
    ctl: Control,
    coding: Coding,
    learners: Linear,
    work: Work,
    out: Array,
) -> int:
    """Run one trial from the world's current state; its figures into ``out``; the status."""
    cf = ctl.cf
    n_mod = cf[CF_N_MODULES]
    learn = cf[CF_LEARN] != 0
    for i in range(OUT_SIZE + n_mod):
        out[i] = 0
    h = label_fn(state)
    if high.goal[h] != 0:
        return 0
    k = high.active[h]
    out[OUT_HIGH] = h
    if k < 0:
        out[OUT_CAPPED] = 1  # not reached: learning stops with an error, a greedy episode fails
        out[OUT_STATUS] = STATUS_UNCOVERED
        return STATUS_UNCOVERED
    values_fn(state, work.x)
    p = 0
    for m in range(n_mod):
        if m == k or (learn and _fed(cf, high, h, m, k)):
            _code(coding, work, m, cf[CF_N_ACTIONS], p)
    a, coin = _choose(ctl, learners, work, p, k, coding.tilings[k])
    decay_steps = learn and decays_per_step(ctl.eps, n_mod)  # asked once a trial
    if decay_steps:
        decay_after_step(ctl.eps, n_mod, k)
    steps = 0
    status = 0
    stats = cf[CF_STATS] != 0
    work.n_segments[0] = 0
    seg_h, seg_t = h, 0  # where and when the running TOP's execution started
    while True:
        over_flag = step_fn(state, a)
        steps += 1
        _ran(out, n_mod, k)
        h2 = label_fn(state)
        values_fn(state, work.x)
        goal2 = high.goal[h2] != 0
        k2 = -1 if goal2 else high.active[h2]
        over = goal2 or steps >= cf[CF_CAP] or over_flag != 0
        if not over and k2 < 0:
            over = True
            status = STATUS_UNCOVERED
        q = 1 - p
        _code_next(ctl, high, coding, work, (h, k), (h2, k2), q, over)
        a2 = -1
        coin2 = COIN_HELD
        if not over:
            a2, coin2 = _choose(ctl, learners, work, q, k2, coding.tilings[k2])
            if decay_steps:
                decay_after_step(ctl.eps, n_mod, k2)
        r_k = high.rew[h2 * n_mod + k]
        if r_k > 0:
            out[OUT_SUCCESSES] += 1
        elif r_k < 0:
            out[OUT_FAILURES] += 1
        if r_k != 0 and learn:
            cool(ctl.eps, n_mod, k)  # TOP k terminated
        if stats and (r_k != 0 or over or k2 != k):  # its execution ends here
            outcome = SEG_SUCCESS if r_k > 0 else SEG_FAILURE if r_k < 0 else SEG_INTERRUPTED
            record_segment(
                work.segments, work.n_segments[0], (k, seg_h, h2, outcome, steps - seg_t)
            )
            work.n_segments[0] += 1
            seg_h, seg_t = h2, steps
        if learn:
            _learn(ctl, high, coding, learners, work, p, (h, k, a, coin), (h2, k2, a2), over)
        if over:
            out[OUT_CAPPED] = 0 if goal2 else 1
            break
        p, h, k, a, coin = q, h2, k2, a2, coin2
    out[OUT_STEPS] = steps
    out[OUT_STATUS] = status
    out[OUT_HIGH] = h2
    if learn:
        decay_after_episode(ctl.eps, n_mod)
    return status


JITTABLE = (uniform, _code, _softmax, _choose, _fed, _code_next, _learn, _ran)
"""The loop's helpers the compiled engine registers with numba before compiling :func:`run_trial`."""
