"""How fast tile-coded learning is: ns per update and steps per second, Python against compiled.

Two markdown tables, every figure measured in this run (best of ``--repeat``, the cyclic
collector paused inside every timed region, set-up and numba's compilation outside it):

1. **One tile-coded update**, the learning alone: hash the next point of a 2-feature
   Mountain Car trajectory into 8 tilings of 8 × 8 tiles (:func:`rltops.learning.tiles.
   tile_indices`), Q of its 3 actions (:func:`~rltops.learning.linear.best_actions`, which
   picks the next action, ε = 0.1), then one rule update
   (:func:`~rltops.learning.linear.linear_observe`), for Q, Watkins' Q(λ), SARSA(λ)
   (replacing traces, λ = 0.9) and C-Trace, with β = 0.5, γ = 0.99 and the executor's own
   learner parameters (``ContinuousExecutor.lp``/``li``).  The driver loop :func:`_drive` is
   written once: "python" calls it from CPython on numpy arrays, "compiled" is the same
   source under ``numba.njit`` (rltops's helpers registered by
   ``rltops.exec.compiled.jit_linear_trial()``).  "= python" checks that the compiled
   driver, run over the Python driver's updates, left the very same weights.  The
   trajectory is precomputed (an energy-pumping driver with 20 % random pushes, reset at
   the goal, where the transition is terminal with reward +1), so no world is in the figure.
   Two rows split the update's cost: the tile coding alone, and tiles + Q without the rule.
   For reference, the tabular engine's whole primitive step of Q-learning on the five-room
   gridworld (``PlanExecutor.trial_batch``, domains/five_rooms.tops, goal room4, as
   benchmarks/engine.py measures it): what a table lookup costs where tile coding hashes.
2. **Steps per second on each world**, a whole learning run
   (``ContinuousExecutor.trial_batch``) from zero, and the world's own share of it:

   * native Mountain Car (domains/mountain_car.tops), with experiments/mountain_car.toml's
     ``tops-ctrace`` and ``tops-sarsa`` settings, on both engines.  The compiled engine is
     timed on the Python engine's trials ("same steps": they took exactly the Python
     engine's steps, the engines being bit for bit alike) and on ``--trials-compiled``
     trials.  World alone: ``mc_step`` + ``mc_label`` + ``mc_values`` over the same number
     of steps, in a CPython loop (python rows) or the jitted world functions in a jitted
     loop (compiled rows).
   * Gymnasium's MountainCar-v0 (domains/mountain_car_gym.tops, where rltops has a
     continuous Gymnasium world), the same settings, Python engine (the only one: the step
     is Gymnasium's); world alone: the time inside gymnasium's ``env.step`` (the
     environment rltops wraps, timed call by call).
   * the continuous hexapod (domains/hexapod_continuous.tops, PyBullet), a few short
     trials, Python engine; world alone: the time inside ``env.step``.

   For the last two, the time inside rltops's ``env.atoms`` (the labeller on every
   observation) is printed below the table.

Compile seconds (numba, in this process) are printed after the tables.

    .venv/bin/python benchmarks/continuous.py [--repeat 3] [--quick] [--no-hexapod] [--no-gym]
"""

from __future__ import annotations

import argparse
import gc
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rltops  # noqa: E402
from rltops.envs import is_continuous, make_environment  # noqa: E402
from rltops.envs import mountain_car as mc  # noqa: E402
from rltops.exec import ExecutorConfig, PlanExecutor  # noqa: E402
from rltops.exec.continuous import TRACE_CAP, ContinuousExecutor  # noqa: E402
from rltops.exec.core import Engine, compiled_unavailable  # noqa: E402
from rltops.learning.linear import (  # noqa: E402
    COIN_FIRED,
    COIN_HELD,
    best_actions,
    linear_end,
    linear_observe,
)
from rltops.learning.tiles import TileCoding, tile_indices  # noqa: E402
from rltops.strips.gcpause import paused_gc  # noqa: E402

DOMAINS = ROOT / "domains"
MC_GOAL = "over_the_hill"
EPSILON = 0.1
"""Section 1: how often the driver's next action explores (its ε coin fires)."""
UPDATE_LEARNERS = {
    "Q": {"learner": "q"},
    "Q(λ), Watkins": {"learner": "q-lambda", "learner_params": (("lam", 0.9),)},
    "SARSA(λ), replacing": {
        "learner": "sarsa-lambda",
        "learner_params": (("lam", 0.9), ("replacing", True)),
    },
    "C-Trace": {"learner": "c-trace"},
}
"""Section 1's learners, with β = 0.5, γ = 0.99 (experiments/mountain_car.toml's)."""
WORLD_LEARNERS = {
    "C-Trace": {"learner": "c-trace", "gamma": 0.99, "epsilon": 0.1},
    "SARSA(λ)": {
        "learner": "sarsa-lambda",
        "learner_params": (("lam", 0.9),),
        "gamma": 0.99,
        "epsilon": 0.0,
    },
}
"""Section 2's: experiments/mountain_car.toml's tops-ctrace and tops-sarsa (β = 0.5, Q₀ = 1)."""


# -- timing ------------------------------------------------------------------------------------


def best_of(repeat: int, run: Callable[[], tuple[float, Any]]) -> tuple[float, Any]:
    """The fastest of ``repeat`` calls of ``run`` (which times its own region and returns
    (seconds, result)), the cyclic collector paused during each."""
    best: tuple[float, Any] | None = None
    for _ in range(max(repeat, 1)):
        gc.collect()
        with paused_gc():
            secs, result = run()
        if best is None or secs < best[0]:
            best = (secs, result)
    assert best is not None
    return best


def numba_or_none() -> Any:
    if compiled_unavailable() is not None:
        return None
    import numba

    return numba


# -- section 1: one tile-coded update -----------------------------------------------------------


def _code(
    x: Any,
    cols: Any,
    lows: Any,
    scales: Any,
    tops: Any,
    n_dims: int,
    n_tilings: int,
    memory: int,
    n_actions: int,
    coords: Any,
    tiles: Any,
    p: int,
) -> None:
    """The point ``x``'s active weight rows into ``tiles[p, 0]`` (as the trial loop's ``_code``)."""
    row = tiles[p, 0]
    tile_indices(x, cols, lows, scales, tops, n_dims, n_tilings, memory, coords, row, 0)
    for t in range(n_tilings):
        row[t] = row[t] * n_actions


def _pick(
    w: Any,
    tiles: Any,
    p: int,
    n_tilings: int,
    n_actions: int,
    explore: int,
    random_action: int,
    acts: Any,
) -> tuple[int, int]:
    """Q of every action of the state ``tiles[p]``; the greedy one, or an exploring one."""
    best_actions(w, tiles, p, 0, n_tilings, n_actions, acts)
    if explore != 0:
        return random_action, COIN_FIRED
    return acts[0], COIN_HELD


def _drive(
    n: int,
    learn: bool,
    before: Any,
    after: Any,
    terminal: Any,
    explore: Any,
    random_action: Any,
    cols: Any,
    lows: Any,
    scales: Any,
    tops: Any,
    n_dims: int,
    n_tilings: int,
    memory: int,
    n_actions: int,
    coords: Any,
    w: Any,
    lp: Any,
    li: Any,
    tiles: Any,
    tkey: Any,
    tval: Any,
    tlen: Any,
    pos: Any,
    seg: Any,
    ret: Any,
    acts: Any,
) -> int:
    """``n`` updates of one module along the trajectory: per update, hash the next point,
    Q of its actions (the next action), and (``learn``) the rule's update."""
    p = 0
    a = 0
    coin = COIN_HELD
    fresh = True
    for i in range(n):
        if fresh:  # an episode's first state: its tiles and action (twice per episode only)
            _code(before[i], cols, lows, scales, tops, n_dims, n_tilings, memory, n_actions,
                  coords, tiles, p)  # fmt: skip
            a, coin = _pick(w, tiles, p, n_tilings, n_actions, explore[i], random_action[i], acts)
        q = 1 - p
        _code(after[i], cols, lows, scales, tops, n_dims, n_tilings, memory, n_actions, coords,
              tiles, q)  # fmt: skip
        term = terminal[i] != 0
        a2, coin2 = _pick(
            w, tiles, q, n_tilings, n_actions, explore[i + 1], random_action[i + 1], acts
        )
        if learn:
            linear_observe(w, lp, li, tiles, p, 0, n_tilings, a, 1.0 if term else 0.0,
                           -1 if term else a2, term, coin, tkey, tval, tlen, pos, seg,
                           ret)  # fmt: skip
        p = q
        a = a2
        coin = coin2
        fresh = term
    if learn:
        linear_end(w, lp, li, 0, n_tilings, tkey, tval, tlen, pos, seg, ret)
    return p


def _walk(step: Any, n: int, u: Any, before: Any, after: Any, terminal: Any) -> None:
    """A Mountain Car trajectory: push the way the car moves (20 % at random), reset at the goal."""
    state = np.zeros(4)
    state[0] = -0.6 + 0.2 * u[0, 0]
    for i in range(n):
        before[i, 0] = state[0]
        before[i, 1] = state[1]
        a = 2 if state[1] >= 0.0 else 0
        if u[i, 1] < 0.2:
            a = int(u[i, 2] * 3.0)
        done = step(state, a)
        after[i, 0] = state[0]
        after[i, 1] = state[1]
        terminal[i] = done
        if done != 0:
            state[0] = -0.6 + 0.2 * u[i, 0]
            state[1] = 0.0


@dataclass
class Trajectory:
    before: np.ndarray
    after: np.ndarray
    terminal: np.ndarray
    explore: np.ndarray
    random_action: np.ndarray


def trajectory(n: int, numba: Any) -> Trajectory:
    rng = np.random.default_rng(20_260_101)
    u = rng.random((n, 3))
    before = np.zeros((n, 2))
    after = np.zeros((n, 2))
    terminal = np.zeros(n, dtype=np.int64)
    if numba is None:
        _walk(mc.mc_step, n, u, before, after, terminal)
    else:
        from rltops.exec.compiled import jit_world

        (step,) = jit_world(mc.mc_step)
        numba.njit(_walk)(step, n, u, before, after, terminal)
    explore = (rng.random(n + 1) < EPSILON).astype(np.int64)
    random_action = rng.integers(0, len(mc.ACTIONS), size=n + 1, dtype=np.int64)
    return Trajectory(before, after, terminal, explore, random_action)


def update_arrays(coding: TileCoding, lp: np.ndarray, li: np.ndarray, n_actions: int) -> list[Any]:
    """``_drive``'s arguments after ``n, learn`` and the trajectory, fresh (zero weights)."""
    size = coding.memory * n_actions
    t = coding.tilings
    d = len(coding.features)
    return [
        np.arange(d, dtype=np.int64),
        np.asarray(coding.lows, dtype=np.float64),
        np.asarray(coding.scales, dtype=np.float64),
        np.asarray(coding.resolutions, dtype=np.float64),
        d,
        t,
        coding.memory,
        n_actions,
        np.zeros(d, dtype=np.int64),
        np.zeros(size, dtype=np.float64),
        lp.copy(),
        li.copy(),
        np.zeros((2, 1, t), dtype=np.int64),
        np.zeros((1, TRACE_CAP + 1), dtype=np.int64),
        np.zeros((1, TRACE_CAP + 1), dtype=np.float64),
        np.zeros(1, dtype=np.int64),
        np.full(size, -1, dtype=np.int64),
        np.zeros((1, TRACE_CAP + 2, 1, t), dtype=np.int64),
        np.zeros(TRACE_CAP + 1, dtype=np.float64),
        np.zeros(n_actions, dtype=np.int64),
    ]


W_AT = 9
"""Where the weights are in :func:`update_arrays`' list."""


def run_updates(
    drive: Any, n: int, learn: bool, traj: Trajectory, setup: tuple[Any, ...]
) -> tuple[float, np.ndarray]:
    args = update_arrays(*setup)
    t0 = time.perf_counter()
    drive(n, learn, traj.before, traj.after, traj.terminal, traj.explore, traj.random_action,
          *args)  # fmt: skip
    secs = time.perf_counter() - t0
    return secs, args[W_AT]


def learner_setup(domain: Any, kwargs: dict[str, Any]) -> tuple[Any, ...]:
    """The first TOP's tile coding and the learner's parameter arrays, as the executor sets them."""
    env = make_environment(domain)
    cfg = ExecutorConfig(beta=0.5, gamma=0.99, epsilon=EPSILON, engine=Engine.PYTHON, **kwargs)
    ex = ContinuousExecutor(domain, MC_GOAL, env, cfg, rng=0)
    return ex.codings[0], ex.lp, ex.li, ex.n_actions


def tabular_step(engine: Engine, monolithic: bool, trials: int, repeat: int) -> float:
    """The tabular engine's ns per primitive Q-learning step on the five-room gridworld."""
    domain = rltops.load(str(DOMAINS / "five_rooms.tops"))
    cfg = ExecutorConfig(learner="q", monolithic=monolithic, engine=engine)

    def run() -> tuple[float, int]:
        ex = PlanExecutor(domain, "room4", make_environment(domain), cfg, rng=0)
        t0 = time.perf_counter()
        steps = int(ex.trial_batch(trials).steps.sum())
        return time.perf_counter() - t0, steps

    run()  # warm-up: loads (or builds) the compiled kernel
    secs, steps = best_of(repeat, run)
    return 1e9 * secs / steps


def _tiles_only(
    n: int,
    learn: bool,
    before: Any,
    after: Any,
    terminal: Any,
    explore: Any,
    random_action: Any,
    cols: Any,
    lows: Any,
    scales: Any,
    tops: Any,
    n_dims: int,
    n_tilings: int,
    memory: int,
    n_actions: int,
    coords: Any,
    w: Any,
    lp: Any,
    li: Any,
    tiles: Any,
    *rest: Any,
) -> int:
    """``n`` tile codings of the trajectory's points, nothing else (``_drive``'s arguments)."""
    for i in range(n):
        _code(after[i], cols, lows, scales, tops, n_dims, n_tilings, memory, n_actions, coords,
              tiles, i & 1)  # fmt: skip
    return 0


def section_updates(args: argparse.Namespace, numba: Any, compile_notes: list[str]) -> None:
    domain = rltops.load(str(DOMAINS / "mountain_car.tops"))
    n_py, n_c = args.py_updates, args.updates if numba is not None else 0
    traj = trajectory(max(n_py, n_c), numba)
    episodes = int(traj.terminal[:n_c].sum())
    compiled: dict[Any, Any] = {}
    if numba is not None:
        from numba.extending import register_jitable

        from rltops.exec.compiled import jit_linear_trial

        jit_linear_trial()  # registers tile_indices, best_actions, linear_observe… with numba
        for fn in (_code, _pick):
            register_jitable(inline="never")(fn)
        compiled = {fn: numba.njit(nogil=True)(fn) for fn in (_drive, _tiles_only)}
    setups = {name: learner_setup(domain, kw) for name, kw in UPDATE_LEARNERS.items()}
    if compiled:
        t0 = time.perf_counter()
        for fn in compiled.values():
            run_updates(fn, 10, True, traj, setups["C-Trace"])
        compile_notes.append(f"section 1's drivers (njit): {time.perf_counter() - t0:.2f} s")
    q = setups["Q"]
    cases: list[tuple[str, Any, bool, tuple[Any, ...]]] = [
        ("tile_indices alone (8 tilings)", _tiles_only, False, q),
        ("tiles + Q of 3 actions, no update", _drive, False, q),
    ]
    cases += [(name, _drive, True, setup) for name, setup in setups.items()]

    def timed(drive: Any, n: int, learn: bool, setup: tuple[Any, ...]) -> tuple[float, Any]:
        secs, w = best_of(args.repeat, lambda: run_updates(drive, n, learn, traj, setup))
        return 1e9 * secs / n, w

    rows: list[tuple[str, ...]] = []
    for name, fn, learn, setup in cases:
        py_ns, w_py = timed(fn, n_py, learn, setup)
        if not compiled:
            rows.append((name, f"{py_ns:,.0f}", "n/a", "n/a", "numba missing"))
            continue
        c_ns, _ = timed(compiled[fn], n_c, learn, setup)
        same = ""
        if learn:
            _, w_c = run_updates(compiled[fn], n_py, learn, traj, setup)
            same = "yes" if np.array_equal(w_py, w_c) else "**no**"
        rows.append((name, f"{py_ns:,.0f}", f"{c_ns:,.1f}", f"{py_ns / c_ns:,.0f} ×", same))
    for mono in (True, False):
        label = "tabular engine, whole Q step, five rooms, " + ("monolithic" if mono else "modular")
        py_ns = tabular_step(Engine.PYTHON, mono, args.tab_trials, args.repeat)
        if numba is None:
            rows.append((label, f"{py_ns:,.0f}", "n/a", "n/a", ""))
            continue
        c_ns = tabular_step(Engine.COMPILED, mono, args.tab_trials, args.repeat)
        rows.append((label, f"{py_ns:,.0f}", f"{c_ns:,.1f}", f"{py_ns / c_ns:,.0f} ×", ""))
    print(
        "### 1. One tile-coded update (ns): 8 tilings of 8 × 8 tiles of (position, velocity), "
        f"{q[0].memory} weights × 3 actions"
    )
    print()
    print(
        f"Python {n_py:,} updates, compiled {n_c:,} ({episodes:,} terminal); β = 0.5, "
        f"γ = 0.99, ε = {EPSILON}; best of {args.repeat}.  Reference rows: the tabular engine's "
        f"whole primitive step ({args.tab_trials} trials of Q-learning on five_rooms.tops)."
    )
    print()
    print("| per update | python ns | compiled ns | speed-up | compiled = python |")
    print("| --- | ---: | ---: | ---: | :---: |")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print()


# -- section 2: steps per second on each world ----------------------------------------------------


@dataclass
class WorldRow:
    world: str
    learner: str
    engine: str
    trials: int
    steps: int
    secs: float
    world_secs: float | None
    note: str = ""

    def cells(self) -> tuple[str, ...]:
        ns = 1e9 * self.secs / self.steps
        if self.world_secs is None:
            alone = share = "n/a"
        else:
            alone = f"{1e9 * self.world_secs / self.steps:,.0f}"
            share = f"{100 * self.world_secs / self.secs:.1f} %"
        return (
            self.world,
            self.learner,
            self.engine,
            f"{self.trials}",
            f"{self.steps:,}",
            f"{self.steps / self.secs:,.0f}",
            f"{ns:,.0f}",
            alone,
            share,
            self.note,
        )


def _world_loop(
    n: int, state: Any, actions: Any, u: Any, x: Any, step: Any, label: Any, values: Any
) -> int:
    """A world's step, label and features ``n`` times (reset at the goal), nothing else."""
    total = 0
    for i in range(n):
        if step(state, actions[i]) != 0:
            state[0] = -0.6 + 0.2 * u[i]
            state[1] = 0.0
        total += label(state)
        values(state, x)
    return total


def mc_world_alone(n: int, loop: Any, functions: tuple[Any, ...], repeat: int) -> float:
    rng = np.random.default_rng(7)
    actions = rng.integers(0, 3, size=n, dtype=np.int64)
    u = rng.random(n)

    def run() -> tuple[float, None]:
        state = np.array([-0.5, 0.0, 0.35, 0.9])
        x = np.zeros(2)
        t0 = time.perf_counter()
        loop(n, state, actions, u, x, *functions)
        return time.perf_counter() - t0, None

    return best_of(repeat, run)[0]


def mc_run(
    domain: Any, engine: Engine, kwargs: dict[str, Any], trials: int, repeat: int
) -> tuple[float, int]:
    cfg = ExecutorConfig(beta=0.5, initial_q=1.0, engine=engine, **kwargs)

    def run() -> tuple[float, int]:
        ex = ContinuousExecutor(domain, MC_GOAL, make_environment(domain), cfg, rng=0)
        t0 = time.perf_counter()
        steps = int(ex.trial_batch(trials).steps.sum())
        return time.perf_counter() - t0, steps

    return best_of(repeat, run)


def section_mountain_car(
    args: argparse.Namespace, numba: Any, compile_notes: list[str]
) -> list[WorldRow]:
    domain = rltops.load(str(DOMAINS / "mountain_car.tops"))
    rows: list[WorldRow] = []
    world = "Mountain Car (rltops)"
    functions = (mc.mc_step, mc.mc_label, mc.mc_values)
    jitted: tuple[Any, ...] = ()
    jit_loop = None
    if numba is not None:
        from rltops.exec.compiled import jit_world

        for name, kw in WORLD_LEARNERS.items():  # warm-up: compile outside the figures
            cfg = ExecutorConfig(beta=0.5, initial_q=1.0, engine=Engine.COMPILED, **kw)
            ex = ContinuousExecutor(domain, MC_GOAL, make_environment(domain), cfg, rng=0)
            t0 = time.perf_counter()
            ex.trial_batch(1)
            compile_notes.append(
                f"Mountain Car, compiled {name}: first trial_batch(1) {time.perf_counter() - t0:.2f} s"
            )
        jitted = jit_world(*functions, helpers=(mc.energy_fraction,))
        jit_loop = numba.njit(nogil=True)(_world_loop)
        t0 = time.perf_counter()
        mc_world_alone(10, jit_loop, jitted, 1)
        compile_notes.append(f"the world-alone loop (njit): {time.perf_counter() - t0:.2f} s")
    for name, kw in WORLD_LEARNERS.items():
        secs, steps = mc_run(domain, Engine.PYTHON, kw, args.trials, args.repeat)
        alone = mc_world_alone(steps, _world_loop, functions, args.repeat)
        rows.append(WorldRow(world, name, "python", args.trials, steps, secs, alone))
        if numba is None:
            continue
        c_secs, c_steps = mc_run(domain, Engine.COMPILED, kw, args.trials, args.repeat)
        alone = mc_world_alone(c_steps, jit_loop, jitted, args.repeat)
        note = "same steps" if c_steps == steps else f"**{c_steps} steps, python {steps}**"
        note += f"; {secs / c_secs:,.0f} × python"
        rows.append(WorldRow(world, name, "compiled", args.trials, c_steps, c_secs, alone, note))
        c_secs, c_steps = mc_run(domain, Engine.COMPILED, kw, args.trials_compiled, args.repeat)
        alone = mc_world_alone(c_steps, jit_loop, jitted, args.repeat)
        rows.append(WorldRow(world, name, "compiled", args.trials_compiled, c_steps, c_secs, alone))
    return rows


class StepTimer:
    """Wraps an object's ``step`` (an instance attribute shadowing the method): seconds inside;
    :meth:`restore` takes the wrapper off."""

    def __init__(self, target: Any, name: str = "step") -> None:
        self.seconds = 0.0
        self.calls = 0
        self._target, self._name = target, name
        self._own = vars(target).get(name)
        inner = getattr(target, name)

        def timed(*a: Any, **k: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return inner(*a, **k)
            finally:
                self.seconds += time.perf_counter() - t0
                self.calls += 1

        setattr(target, name, timed)

    def restore(self) -> None:
        if self._own is None:
            delattr(self._target, self._name)
        else:
            setattr(self._target, self._name, self._own)


def timed_runs(
    domain: Any,
    goal: str,
    make_env: Callable[[], Any],
    inner: Callable[[Any], Any],
    cfg: ExecutorConfig,
    trials: int,
    repeat: int,
) -> tuple[float, tuple[int, float, float]]:
    """Learning runs from zero with the world's step and rltops's ``env.atoms`` (the labeller
    on the observation) timed; best of ``repeat``: (seconds, (steps, seconds inside the
    world's step, seconds inside ``env.atoms``))."""

    def run() -> tuple[float, tuple[int, float, float]]:
        env = make_env()
        timer, atoms = StepTimer(inner(env)), StepTimer(env, "atoms")
        ex = ContinuousExecutor(domain, goal, env, cfg, rng=0)
        t0 = time.perf_counter()
        steps = int(ex.trial_batch(trials).steps.sum())
        secs = time.perf_counter() - t0
        atoms.restore()
        timer.restore()
        return secs, (steps, timer.seconds, atoms.seconds)

    return best_of(repeat, run)


def section_gym(args: argparse.Namespace) -> tuple[list[WorldRow], str]:
    path = DOMAINS / "mountain_car_gym.tops"
    if not path.exists():
        return [], f"Gymnasium MountainCar-v0: skipped ({path.name} is not there)"
    try:
        domain = rltops.load(str(path))
        env = make_environment(domain)
    except Exception as exc:  # the gym extra missing, or no continuous Gymnasium world yet
        return [], f"Gymnasium MountainCar-v0: skipped ({type(exc).__name__}: {exc})"
    if not is_continuous(env):
        return [], f"Gymnasium MountainCar-v0: skipped ({type(env).__name__} is not continuous)"
    rows = []
    labels = []
    for name, kw in WORLD_LEARNERS.items():
        cfg = ExecutorConfig(beta=0.5, initial_q=1.0, engine=Engine.PYTHON, **kw)
        secs, (steps, inside, labelling) = timed_runs(
            domain, MC_GOAL, lambda: make_environment(domain), lambda e: e.env, cfg,
            args.trials, args.repeat,
        )  # fmt: skip
        rows.append(WorldRow("MountainCar-v0 (Gymnasium)", name, "python", args.trials, steps,
                             secs, inside, "world: gymnasium's env.step"))  # fmt: skip
        labels.append(f"{name} {1e9 * labelling / steps:,.0f} ns/step")
    note = (
        "MountainCar-v0: rltops's env.atoms (the labeller on each observation, outside the "
        "world's share) takes " + ", ".join(labels)
    )
    return rows, note


def section_hexapod(args: argparse.Namespace) -> tuple[list[WorldRow], str]:
    try:
        domain = rltops.load(str(DOMAINS / "hexapod_continuous.tops"))
        t0 = time.perf_counter()
        env = make_environment(domain)
        made = time.perf_counter() - t0
    except Exception as exc:  # pybullet missing
        return [], f"hexapod: skipped ({type(exc).__name__}: {exc})"
    cfg = ExecutorConfig(step_cap=args.hexapod_cap, engine=Engine.PYTHON)
    secs, (steps, inside, labelling) = timed_runs(
        domain, "at_beacon", lambda: env, lambda e: e, cfg, args.hexapod_trials, args.repeat
    )
    row = WorldRow("hexapod (PyBullet)", "C-Trace", "python", args.hexapod_trials, steps, secs,
                   inside, f"cap {args.hexapod_cap}; world: env.step")  # fmt: skip
    note = (
        f"hexapod: PyBullet's physics is {100 * inside / secs:.1f} % of the time "
        f"({1e3 * inside / steps:.1f} ms per primitive); all else (loop, labelling, learning) "
        f"is {1e6 * (secs - inside) / steps:,.0f} µs per primitive, env.atoms "
        f"{1e6 * labelling / steps:,.0f} µs of it (world built in {made:.2f} s, not timed); "
        "the compiled engine cannot run it (no kernel_world())"
    )
    return [row], note


# -- main ------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="best of N timings (default 3)")
    ap.add_argument("--quick", action="store_true", help="smaller counts everywhere")
    ap.add_argument("--no-hexapod", action="store_true", help="skip the PyBullet hexapod")
    ap.add_argument("--no-gym", action="store_true", help="skip Gymnasium's MountainCar-v0")
    ap.add_argument("--py-updates", type=int, default=10_000, help="section 1, Python updates")
    ap.add_argument("--updates", type=int, default=500_000, help="section 1, compiled updates")
    ap.add_argument("--tab-trials", type=int, default=400, help="five-room reference trials")
    ap.add_argument("--trials", type=int, default=30, help="Mountain Car trials per run")
    ap.add_argument("--trials-compiled", type=int, default=300, help="… on the compiled engine")
    ap.add_argument("--hexapod-trials", type=int, default=3)
    ap.add_argument("--hexapod-cap", type=int, default=50, help="hexapod primitives per trial")
    args = ap.parse_args(argv)
    if args.quick:
        args.py_updates, args.updates, args.tab_trials = 4_000, 200_000, 100
        args.trials, args.trials_compiled = 10, 100
        args.hexapod_trials, args.hexapod_cap = 1, 20
    numba = numba_or_none()
    print(
        f"Python {platform.python_version()}, numpy {np.__version__}, "
        f"numba {numba.__version__ if numba is not None else 'not installed'}, "
        f"{platform.machine()} {os.cpu_count()} CPUs, load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    print()
    compile_notes: list[str] = []
    section_updates(args, numba, compile_notes)
    rows = section_mountain_car(args, numba, compile_notes)
    notes = []
    if args.no_gym:
        notes.append("Gymnasium MountainCar-v0: skipped (--no-gym)")
    else:
        gym_rows, note = section_gym(args)
        rows += gym_rows
        if note:
            notes.append(note)
    if args.no_hexapod:
        notes.append("hexapod: skipped (--no-hexapod)")
    else:
        hex_rows, note = section_hexapod(args)
        rows += hex_rows
        notes.append(note)
    print("### 2. Steps per second on each world, learning from zero")
    print()
    print(
        f"Mountain Car: β = 0.5, γ = 0.99, Q₀ = 1, ε = 0.1 (C-Trace) or 0 (SARSA(λ), λ = 0.9), "
        f"as experiments/mountain_car.toml; hexapod: the paper's C-Trace (β = 0.1, γ = 0.9, "
        f"ε = 0.1); one run (seed 0) per timing, best of {args.repeat}; ns/step and the "
        "world's share of it."
    )
    print()
    print(
        "| world | learner | engine | trials | steps | steps/s | ns/step | world alone ns/step "
        "| world's share | |"
    )
    print("| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    for r in rows:
        print("| " + " | ".join(r.cells()) + " |")
    print()
    for note in notes:
        print(f"- {note}")
    if compile_notes:
        print(
            "- numba compile seconds in this process (not in any figure): "
            + "; ".join(compile_notes)
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
