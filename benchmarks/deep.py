"""Neural modules against flat deep agents: local-view five rooms, Mountain Car, throughput.

    .venv/bin/python benchmarks/deep.py [--seeds 5] [--budget 100000] [--eval-every 5000]
        [--mc-budget 120000] [--parts views,mountain_car,throughput] [--csv out/deep.csv]
        [--first-seed 0] [--clock wall|cpu] [--plot PNG] [--plot-from CSV]

Three markdown tables, every figure measured in this run, 5 seeds each by default
(mean ± the half-width of a t-based 95 % interval over seeds, and the range):

1. **views**: the five-room world seen through the 7 × 7 window around the agent
   (``domains/five_rooms_view.tops``, ``rltops/FiveRoomsView-v0``; docs/environments.md,
   "The local view"), goal ``room4``, starts uniform outside room 4, episodes capped at
   :data:`STEP_CAP` steps for every agent.  Figure: **environment steps until the greedy
   policy reaches room 4 from at least 90 % of the 384 start cells**, checked every
   ``--eval-every`` steps (:func:`reach_of`, exact for any policy that is a function of the
   view and the cell's atoms: one batch of the 468 views gives every cell's action and the
   deterministic world does the rest, :func:`rltops.envs.reach_fraction_of_actions`); a run
   that never gets there within ``--budget`` steps counts as "not reached".  Rows:

   * SB3 DQN, the flat agent, rl-baselines3-zoo's ``MountainCar-v0`` entry of
     ``hyperparams/dqn.yml`` (:data:`ZOO_DQN`): dqn.yml has no MiniGrid entry, and
     MountainCar-v0 is its tuned discrete task whose only signal is reaching a goal;
   * SB3 PPO, the flat agent, the zoo's ``MiniGrid-FourRooms-v0`` entry of
     ``hyperparams/ppo.yml`` (:data:`ZOO_PPO`: its MiniGrid defaults, ``n_steps`` 512);
   * RL-TOPs neural modules, concurrent, and monolithic neural Q: the neural engine
     (``--learner dqn``) through the library API (``make_executor`` with
     ``ExecutorConfig(learner="dqn", ...)``), with :data:`SHORT_SUBTASKS` (settings chosen by
     measurement, docs/deep.md) over the engine's defaults; "not available",
     with the reason, where it cannot run (not installed, or not landed).

   Both flat agents get the monolithic reward of the paper's schema (+1 on reaching the goal,
   0 otherwise: ``GoalEnv``, as ``monolithic = true`` gives rltops's monolithic learner).

2. **mountain_car**: greedy return (−1 per step, episodes of at most 200 steps as Gymnasium's
   MountainCar-v0; a failed episode is −200) from 20 held-out starts, against environment
   steps of learning, at ``--mc-budget`` / 6 steps apart.  Rows: SB3 DQN on Gymnasium's
   MountainCar-v0 with the zoo's own ``MountainCar-v0`` settings (:data:`ZOO_DQN`); RL-TOPs'
   three energy TOPs (``domains/mountain_car.tops``) with today's tile-coded modules
   (experiments/mountain_car.toml's ``tops-sarsa``: SARSA(λ), λ = 0.9, β = 0.5, γ = 0.99,
   ε = 0, Q₀ = 1, 8 tilings of 8 × 8); the same TOPs with neural modules, concurrent, with
   the engine's defaults (:func:`mc_neural`: they learn without tuning, docs/deep.md).
   rltops's native Mountain Car has Gymnasium's dynamics and start distribution
   (rltops/envs/mountain_car.py); its learning episodes are capped at 200 steps here too.

3. **throughput**: environment steps per second with learning on the local-view world, one
   process, torch on one thread: SB3 DQN with the zoo settings of row 1 and with SB3's own
   defaults, measured after ``learning_starts``; the neural engine's K = 1 and K = 8
   concurrent modules in SB3's default shape (:func:`neural_throughput_rows`: the view
   flattened into a 64 × 64 MLP as SB3's, or through the CNN; 8 networks or a shared torso).

Deviations from the zoo, all for this machine's budget (2 shared cores, no GPU): the step
budget replaces ``n_timesteps`` (1.2e5 for DQN's MountainCar-v0 entry — the default
``--mc-budget`` keeps it — and 5e6 for PPO's FourRooms entry, cut to ``--budget``), and DQN's
ε schedule (``exploration_fraction``) is a fraction of that budget as in the zoo; PPO's
``FlatObsWrapper`` is not needed (SB3's MlpPolicy flattens the 7 × 7 × 6 view); the zoo's
``normalize: true`` is SB3's ``VecNormalize`` (its statistics frozen for the greedy check);
PPO's 8 copies run in one ``DummyVecEnv`` and count 8 steps per vector step. rl-baselines3-zoo
read at commit 22e3ff2 (``hyperparams/dqn.yml``, ``hyperparams/ppo.yml``, ``benchmark.md``).

Not run in CI (minutes per seed); docs/deep.md records the figures.  Needs the ``baselines``
extra (in ``dev``): ``pip install -e '.[baselines]'``.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rltops  # noqa: E402
from benchmarks.intervals import interval, shown  # noqa: E402
from benchmarks.zoo import ZOO_DQN, ZOO_PPO_MINIGRID  # noqa: E402
from rltops.envs import LocalView, make_environment, reach_fraction_of_actions  # noqa: E402
from rltops.errors import RltopsError  # noqa: E402
from rltops.exec import ExecutorConfig, make_executor  # noqa: E402
from rltops.fileio import atomic_write_text  # noqa: E402
from rltops.model import Atom, Literal  # noqa: E402

STEP_CAP = 1000
"""Steps per episode at most, for every agent of part 1 (``rltops/FiveRoomsView-v0``'s limit)."""
TARGET = 0.9
"""The fraction of start cells the greedy policy must reach the goal from."""
MC_CAP = 200
"""Mountain Car's episodes: Gymnasium's MountainCar-v0 time limit, for learning and greedy runs."""
MC_EPISODES = 20
"""Held-out greedy episodes per Mountain Car checkpoint."""
VIEW_DOMAIN = ROOT / "domains" / "five_rooms_view.tops"
MC_DOMAIN = ROOT / "domains" / "mountain_car.tops"
ROOM4 = (Literal(Atom("room", ("4",))),)

ZOO_PPO: dict[str, Any] = {**ZOO_PPO_MINIGRID, "n_steps": 512}
"""rl-baselines3-zoo, hyperparams/ppo.yml, ``MiniGrid-FourRooms-v0`` (its MiniGrid defaults,
n_steps 512; n_envs 8, normalize true, n_timesteps 5e6)."""
ZOO_PPO_ENVS = 8
TILES_SARSA = ExecutorConfig(
    learner="sarsa-lambda",
    learner_params=(("lam", 0.9),),
    beta=0.5,
    gamma=0.99,
    epsilon=0.0,
    initial_q=1.0,
    step_cap=MC_CAP,
)
"""experiments/mountain_car.toml's ``tops-sarsa``, with Gymnasium's 200-step episodes."""


# -- what a run leaves --------------------------------------------------------------------------


@dataclass
class Run:
    """One seed of one row: its checkpoints and what they show."""

    row: str
    seed: int
    curve: list[tuple[int, float]] = field(default_factory=list)
    """(environment steps, figure): reach fraction (part 1) or greedy return (part 2)."""
    steps_to_target: int | None = None
    seconds: float = 0.0


class NotAvailable(Exception):
    """A row that cannot run here, with the reason printed in its place."""


# -- part 1: the local-view five rooms ----------------------------------------------------------


def view_world() -> LocalView:
    """The world of domains/five_rooms_view.tops (7 × 7 window)."""
    world = make_environment(rltops.load(VIEW_DOMAIN))
    assert isinstance(world, LocalView)
    return world


def every_view(world: LocalView) -> np.ndarray:
    """The 468 cells' views, stacked: one batch gives a flat agent's action in every cell."""
    return np.stack([world.view_at(c) for c in range(world.grid.n_states)])


def reach_of(world: LocalView, actions: Sequence[int]) -> float:
    """The evaluation of part 1: the fraction of start cells outside room 4 from which the
    greedy policy, given as one action per cell, reaches room 4 within :data:`STEP_CAP`."""
    return reach_fraction_of_actions(world, actions, ROOM4, STEP_CAP)


class Checkpoints:
    """Every ``every`` environment steps: evaluate, record, and say whether the target is met."""

    def __init__(self, run: Run, every: int, evaluate: Callable[[], float]) -> None:
        self.run, self.every, self.evaluate = run, every, evaluate
        self.next = every

    def due(self, steps: int) -> bool:
        """Evaluate if ``steps`` passed the next checkpoint; True once the target is met."""
        if steps < self.next:
            return False
        self.next = (steps // self.every + 1) * self.every
        figure = self.evaluate()
        self.run.curve.append((steps, figure))
        if figure >= TARGET and self.run.steps_to_target is None:
            self.run.steps_to_target = steps
            return True
        return False


def sb3_view_run(algo: str, seed: int, budget: int, every: int) -> Run:
    """SB3's DQN or PPO, flat, on ``rltops/FiveRoomsView-v0`` with the zoo's settings."""
    import gymnasium
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    import rltops.gym  # noqa: F401 - registers rltops/FiveRoomsView-v0

    world = view_world()
    views = every_view(world)
    run = Run(f"SB3 {algo}", seed)
    kwargs = {"max_episode_steps": STEP_CAP}
    model: Any
    normalizer: VecNormalize | None = None
    if algo == "DQN":
        env = gymnasium.make("rltops/FiveRoomsView-v0", **kwargs)
        model = DQN("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **ZOO_DQN)
    else:
        venv = make_vec_env("rltops/FiveRoomsView-v0", n_envs=ZOO_PPO_ENVS, seed=seed,
                            env_kwargs={"render_mode": None, **kwargs})  # fmt: skip
        normalizer = VecNormalize(venv)
        model = PPO("MlpPolicy", normalizer, seed=seed, device="cpu", verbose=0, **ZOO_PPO)

    def evaluate() -> float:
        obs = views if normalizer is None else normalizer.normalize_obs(views.astype(np.float32))
        actions, _ = model.predict(obs, deterministic=True)
        return reach_of(world, [int(a) for a in actions])

    checks = Checkpoints(run, every, evaluate)

    class Stop(BaseCallback):
        """Checks the greedy policy on schedule and stops learning at the target."""

        def _on_step(self) -> bool:
            return not checks.due(self.num_timesteps)

    start = time.perf_counter()
    model.learn(total_timesteps=budget, callback=Stop())
    run.seconds = time.perf_counter() - start
    if run.steps_to_target is None and (not run.curve or run.curve[-1][0] < model.num_timesteps):
        run.curve.append((model.num_timesteps, evaluate()))
    return run


def neural_config(**settings: Any) -> ExecutorConfig:
    """The neural engine's configuration, or :class:`NotAvailable` saying why not."""
    try:
        import torch  # noqa: F401
    except ImportError:
        raise NotAvailable("torch is not installed: pip install 'rltops[deep]'") from None
    try:
        return ExecutorConfig(learner="dqn", **settings)
    except (RltopsError, TypeError, ValueError) as exc:
        raise NotAvailable(f"the neural engine (--learner dqn) has not landed: {exc}") from None


def rltops_view_run(label: str, seed: int, budget: int, every: int, **settings: Any) -> Run:
    """RL-TOPs' neural modules (or monolithic neural Q) on the local view, by the library API."""
    cfg = neural_config(step_cap=STEP_CAP, **settings)
    domain = rltops.load(VIEW_DOMAIN)
    world = view_world()
    try:
        executor = make_executor(domain, "room4", world, cfg, rng=seed)
    except RltopsError as exc:
        raise NotAvailable(f"the neural engine refused the local view: {exc}") from None
    run = Run(label, seed)

    def evaluate() -> float:
        if not executor.capabilities.stepwise:
            raise NotAvailable("the neural executor offers no greedy_choice (stepwise)")
        actions = []
        for cell in range(world.grid.n_states):
            choice = executor.greedy_choice(world.set_state(cell))
            actions.append(0 if choice is None else choice[1])
        return reach_of(world, actions)

    checks = Checkpoints(run, every, evaluate)
    steps = 0
    start = time.perf_counter()
    while steps < budget:
        steps += executor.trial().steps
        if checks.due(steps):
            break
    run.seconds = time.perf_counter() - start
    if run.steps_to_target is None:
        run.curve.append((steps, evaluate()))
    return run


SHORT_SUBTASKS: dict[str, Any] = {
    "dqn_cnn": False,
    "gamma": 0.98,
    "epsilon": 1.0,
    "epsilon_schedule": "linear",
    "epsilon_per": "step",
    "epsilon_span": 10_000,
    "epsilon_floor": 0.05,
    "dqn_n_step": 10,
    "dqn_target_every": 250,
    "dqn_lr": 5e-4,
}
"""The neural rows' settings on the local view, chosen by measurement (docs/deep.md, "Choosing
the settings"): every one a setting of the one table, the rest the engine's defaults.  The
7 × 7 view flattened into the MLP (as SB3's MlpPolicy), γ 0.98, ε from 1 falling linearly
over each module's own first 10,000 steps to 0.05, 10-step returns, the target copied every
250 steps, Adam's rate 5e-4 (half the engine's 1e-3: 4 of 5 seeds reached the target
instead of 1 of 5).  The same for the modules and for the monolithic network."""

VIEW_ROWS: dict[str, Callable[[int, int, int], Run]] = {
    "SB3 DQN (flat; zoo MountainCar-v0 entry)": lambda s, b, e: sb3_view_run("DQN", s, b, e),
    "SB3 PPO (flat; zoo MiniGrid-FourRooms-v0 entry)": lambda s, b, e: sb3_view_run("PPO", s, b, e),
    "RL-TOPs neural modules, concurrent": lambda s, b, e: rltops_view_run(
        "RL-TOPs neural modules, concurrent", s, b, e, concurrent=True, **SHORT_SUBTASKS
    ),
    "monolithic neural Q": lambda s, b, e: rltops_view_run(
        "monolithic neural Q", s, b, e, monolithic=True, **SHORT_SUBTASKS
    ),
}


def view_table(runs: dict[str, list[Run] | str], budget: int) -> str:
    """Part 1's table: steps to the target, how many seeds got there, the final reach."""
    out = io.StringIO()
    out.write(
        f"| agent | steps until greedy reaches room 4 from ≥ {TARGET:.0%} of starts "
        "(seeds that got there) | reached | reach at the end | seconds per run |\n"
        "| --- | --- | --- | --- | --- |\n"
    )
    for row, got in runs.items():
        if isinstance(got, str):
            out.write(f"| {row} | not available: {got} | | | |\n")
            continue
        hit = [float(r.steps_to_target) for r in got if r.steps_to_target is not None]
        last = [100 * r.curve[-1][1] for r in got if r.curve]
        out.write(
            f"| {row} | {shown(hit)} | {len(hit)}/{len(got)} within {budget:,} | "
            f"{shown(last, 1)} % | {shown([r.seconds for r in got], 1)} |\n"
        )
    return out.getvalue()


# -- part 2: Mountain Car -----------------------------------------------------------------------


def sb3_mc_run(seed: int, budget: int, every: int) -> Run:
    """SB3 DQN on Gymnasium's MountainCar-v0, the zoo's own settings for it."""
    import gymnasium
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    run = Run("SB3 DQN", seed)
    model = DQN("MlpPolicy", gymnasium.make("MountainCar-v0"), seed=seed, device="cpu",
                verbose=0, **ZOO_DQN)  # fmt: skip
    probe = gymnasium.make("MountainCar-v0")

    def evaluate() -> float:
        total = 0.0
        for k in range(MC_EPISODES):
            obs, _ = probe.reset(seed=10_000 + k)
            for _ in range(MC_CAP):
                action, _ = model.predict(obs, deterministic=True)
                obs, r, terminated, truncated, _ = probe.step(int(action))
                total += float(r)
                if terminated or truncated:
                    break
        return total / MC_EPISODES

    checks = Checkpoints(run, every, evaluate)

    class Every(BaseCallback):
        """The greedy return on schedule (learning goes on to the budget)."""

        def _on_step(self) -> bool:
            checks.due(self.num_timesteps)
            return True

    start = time.perf_counter()
    model.learn(total_timesteps=budget, callback=Every())
    run.seconds = time.perf_counter() - start
    return run


def rltops_mc_run(label: str, cfg: ExecutorConfig, seed: int, budget: int, every: int) -> Run:
    """RL-TOPs' three energy TOPs on the native Mountain Car, greedy from held-out starts."""
    domain = rltops.load(MC_DOMAIN)
    env = make_environment(domain)
    try:
        executor = make_executor(domain, "over_the_hill", env, cfg, rng=seed)
    except RltopsError as exc:
        raise NotAvailable(str(exc)) from None
    run = Run(label, seed)

    def evaluate() -> float:
        got = executor.greedy_success(MC_EPISODES, cap=MC_CAP, seed=10_000 + seed)
        lengths = got.reached * (got.mean_length if got.reached else 0.0)
        return -(lengths + (got.episodes - got.reached) * MC_CAP) / got.episodes

    checks = Checkpoints(run, every, evaluate)
    steps = 0
    start = time.perf_counter()
    while steps < budget:
        steps += int(executor.trial_batch(1).steps.sum())
        checks.due(steps)
    run.seconds = time.perf_counter() - start
    return run


def mc_neural(seed: int, budget: int, every: int) -> Run:
    """The same TOPs with neural modules, concurrent, with the engine's defaults: a 64 × 64
    MLP per TOP over the two features scaled to [−1, 1], γ 0.9, constant ε 0.1, 1-step
    returns, a batch of 32 every step from step 500, the target copied every 500 (measured
    with these, docs/deep.md: no setting needed choosing)."""
    cfg = neural_config(step_cap=MC_CAP, concurrent=True)
    return rltops_mc_run("RL-TOPs neural modules, concurrent", cfg, seed, budget, every)


MC_ROWS: dict[str, Callable[[int, int, int], Run]] = {
    "SB3 DQN (zoo MountainCar-v0 entry)": sb3_mc_run,
    "RL-TOPs tile-coded modules (tops-sarsa)": lambda s, b, e: rltops_mc_run(
        "RL-TOPs tile-coded", TILES_SARSA, s, b, e
    ),
    "RL-TOPs neural modules, concurrent": mc_neural,
}


def curve_table(runs: dict[str, list[Run] | str], every: int, budget: int) -> str:
    """Part 2's table: greedy return at each checkpoint, mean ± interval over seeds."""
    marks = list(range(every, budget + 1, every))
    out = io.StringIO()
    out.write("| agent | " + " | ".join(f"{m:,} steps" for m in marks) + " |\n")
    out.write("| --- |" + " --- |" * len(marks) + "\n")
    for row, got in runs.items():
        if isinstance(got, str):
            out.write(f"| {row} | not available: {got} |" + " |" * (len(marks) - 1) + "\n")
            continue
        cells = []
        for m in marks:
            at = [next((f for s, f in r.curve if s >= m), math.nan) for r in got]
            at = [a for a in at if not math.isnan(a)]
            mean, half = interval(at) if at else (math.nan, 0.0)
            cells.append(f"{mean:.1f} ± {half:.1f}" if at else "—")
        out.write(f"| {row} | " + " | ".join(cells) + " |\n")
    return out.getvalue()


# -- part 3: throughput -------------------------------------------------------------------------


CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}
"""Part 3's clocks (``--clock``): wall time, or this process's CPU time, which moves far less
with the load of a shared machine (the neural rows and SB3 run on one thread either way)."""
clock = CLOCKS["wall"]


def sb3_throughput(settings: dict[str, Any], steps: int, seed: int) -> float:
    """SB3 DQN's environment steps per second with learning on the local view, measured
    after ``learning_starts`` (the buffer filled, every update running)."""
    import gymnasium
    from stable_baselines3 import DQN

    import rltops.gym  # noqa: F401

    env = gymnasium.make("rltops/FiveRoomsView-v0", max_episode_steps=STEP_CAP)
    model = DQN("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **settings)
    warm = int(settings.get("learning_starts", 100)) + 1000
    model.learn(total_timesteps=warm)
    start = clock()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    return steps / (clock() - start)


SB3_DEFAULTS: dict[str, Any] = {}
"""SB3's own DQN defaults (batch 32, train_freq 4, one gradient step, 64 × 64 MLP)."""


NEURAL_AS_SB3: dict[str, Any] = {
    "dqn_hidden": 64,
    "dqn_layers": 2,
    "dqn_batch": 32,
    "dqn_train_every": 4,
    "dqn_learning_starts": 100,
}
"""The neural engine in SB3's default DQN shape (a 64 × 64 MLP, a batch of 32 every 4 steps,
learning from step 100), for part 3's rows beside SB3's defaults."""

NEURAL_THROUGHPUT_ROWS: dict[str, dict[str, Any]] = {
    "RL-TOPs neural, K = 1 (monolithic), MLP": {"monolithic": True, "dqn_cnn": False},
    "RL-TOPs neural, K = 8 concurrent, MLP, 8 networks": {"concurrent": True, "dqn_cnn": False},
    "RL-TOPs neural, K = 8 concurrent, MLP, shared torso": {
        "concurrent": True, "dqn_cnn": False, "dqn_shared_torso": True,
    },
    "RL-TOPs neural, K = 1 (monolithic), CNN": {"monolithic": True},
    "RL-TOPs neural, K = 8 concurrent, CNN, 8 networks": {"concurrent": True},
    "RL-TOPs neural, K = 8 concurrent, CNN, shared torso": {
        "concurrent": True, "dqn_shared_torso": True,
    },
}  # fmt: skip
"""Part 3's neural rows: one module (the monolithic learner) and K = 8 concurrent modules
(the five rooms' eight TOPs), each in SB3's default shape (:data:`NEURAL_AS_SB3`), with the
view flattened into the MLP as SB3's MlpPolicy does, or through the CNN."""


def neural_throughput(settings: dict[str, Any], steps: int, seed: int) -> float:
    """The neural engine's environment steps per second with learning on the local view,
    measured as SB3's are: after ``learning_starts`` + 1,000 steps, over ``steps`` more."""
    cfg = neural_config(step_cap=STEP_CAP, **{**NEURAL_AS_SB3, **settings})
    domain = rltops.load(VIEW_DOMAIN)
    executor = make_executor(domain, "room4", view_world(), cfg, rng=seed)
    while executor.steps_total < cfg.dqn_learning_starts + 1000:  # type: ignore[attr-defined]
        executor.trial()
    first = executor.steps_total  # type: ignore[attr-defined]
    start = clock()
    while executor.steps_total - first < steps:  # type: ignore[attr-defined]
        executor.trial()
    return (executor.steps_total - first) / (clock() - start)  # type: ignore[attr-defined]


def neural_throughput_rows(steps: int, seeds: Sequence[int]) -> dict[str, list[float] | str]:
    """The neural engine's rows of part 3: environment steps per second with learning for
    K = 1 and K = 8 concurrent modules on the local view (:data:`NEURAL_THROUGHPUT_ROWS`)."""
    try:
        neural_config()
    except NotAvailable as why:
        return {row: str(why) for row in NEURAL_THROUGHPUT_ROWS}
    return {
        row: [neural_throughput(settings, steps, s) for s in seeds]
        for row, settings in NEURAL_THROUGHPUT_ROWS.items()
    }


def throughput_table(rows: dict[str, list[float] | str]) -> str:
    """Part 3's table: steps per second, mean ± interval over seeds."""
    out = io.StringIO()
    unit = "CPU-second" if clock is CLOCKS["cpu"] else "second"
    out.write(f"| learner, on the 7 × 7 local view | env steps per {unit} with learning |\n")
    out.write("| --- | --- |\n")
    for row, got in rows.items():
        out.write(f"| {row} | {got if isinstance(got, str) else shown(got)} |\n")
    return out.getvalue()


# -- running ------------------------------------------------------------------------------------


def run_rows(
    rows: dict[str, Callable[[int, int, int], Run]], seeds: Sequence[int], budget: int, every: int
) -> dict[str, list[Run] | str]:
    """Every row for every seed; a row that cannot run keeps its reason."""
    out: dict[str, list[Run] | str] = {}
    for row, make in rows.items():
        got: list[Run] = []
        for seed in seeds:
            try:
                got.append(make(seed, budget, every))
            except NotAvailable as why:
                out[row] = str(why)
                break
            print(f"  {row}, seed {seed}: {got[-1].steps_to_target} {got[-1].curve[-1:]}",
                  f"{got[-1].seconds:.0f} s", file=sys.stderr, flush=True)  # fmt: skip
        else:
            out[row] = got
    return out


def csv_rows(part: str, runs: dict[str, list[Run] | str]) -> list[list[Any]]:
    """One CSV line per checkpoint of every run (part, row, seed, steps, figure)."""
    lines: list[list[Any]] = []
    for row, got in runs.items():
        if isinstance(got, str):
            lines.append([part, row, "", "", "", got])
            continue
        for r in got:
            lines.extend([part, row, r.seed, s, f"{f:.6g}", ""] for s, f in r.curve)
    return lines


def plot_curves(table: Path, picture: Path) -> None:
    """Part 1's (and 2's) curves from a ``--csv`` file, one line per run, coloured by row:
    seeds that stop at the target end there, so a mean over them would mislead."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with table.open(newline="") as f:
        rows = [
            r for r in csv.DictReader(f) if r["part"] in ("views", "mountain_car") and r["steps"]
        ]
    parts = [p for p in ("views", "mountain_car") if any(r["part"] == p for r in rows)]
    if not parts:
        raise RltopsError(f"{table}: no curve rows (part views or mountain_car)")
    fig, axes = plt.subplots(1, len(parts), figsize=(6.5 * len(parts), 4.2), squeeze=False)
    for ax, part in zip(axes[0], parts, strict=True):
        mine = [r for r in rows if r["part"] == part]
        for i, name in enumerate(dict.fromkeys(r["row"] for r in mine)):
            colour = f"C{i}"
            runs: dict[str, list[tuple[int, float]]] = {}
            for r in mine:
                if r["row"] == name:
                    runs.setdefault(r["seed"], []).append((int(r["steps"]), float(r["figure"])))
            for j, points in enumerate(runs.values()):
                xs, ys = zip(*sorted(points), strict=True)
                scale = 100.0 if part == "views" else 1.0
                ax.plot(xs, [y * scale for y in ys], color=colour, alpha=0.45, lw=1,
                        label=f"{name} ({len(runs)} seeds)" if j == 0 else None)  # fmt: skip
        if part == "views":
            ax.axhline(100 * TARGET, color="grey", ls="--", lw=1)
            ax.set_ylabel("greedy reach of room 4 (% of 384 starts)")
            ax.set_title("local-view five rooms: each seed until it reaches 90 %")
        else:
            ax.set_ylabel(f"greedy return ({MC_EPISODES} held-out starts)")
            ax.set_title("Mountain Car")
        ax.set_xlabel("environment steps")
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    picture.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(picture, dpi=110)
    plt.close(fig)


def main() -> int:
    """Parse the flags, run the parts asked for, print their tables (and write the CSV)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--first-seed", type=int, default=0, help="seeds first .. first + seeds - 1")
    p.add_argument("--budget", type=int, default=100_000, help="env steps per run, part 1")
    p.add_argument("--eval-every", type=int, default=5_000, help="env steps between checks")
    p.add_argument("--mc-budget", type=int, default=120_000, help="env steps per run, part 2")
    p.add_argument("--throughput-steps", type=int, default=5_000)
    p.add_argument("--parts", default="views,mountain_car,throughput")
    p.add_argument("--clock", choices=sorted(CLOCKS), default="wall", help="part 3's clock")
    p.add_argument("--rows", default="", help="only rows whose name contains this text")
    p.add_argument("--csv", type=Path, default=None)
    p.add_argument("--plot", type=Path, default=None, help="draw the CSV's curves into this PNG")
    p.add_argument("--plot-from", type=Path, default=None,
                   help="draw --plot from this earlier --csv file instead of running")  # fmt: skip
    args = p.parse_args()
    if args.plot_from is not None:
        if args.plot is None or not args.plot_from.is_file():
            print("deep.py: --plot-from needs an existing CSV and --plot PNG", file=sys.stderr)
            return 1
        plot_curves(args.plot_from, args.plot)
        return 0
    if args.plot is not None and args.csv is None:
        print("deep.py: --plot draws the run's --csv file: give --csv too", file=sys.stderr)
        return 1
    parts = {x.strip() for x in args.parts.split(",") if x.strip()}
    unknown = parts - {"views", "mountain_car", "throughput"}
    if unknown or args.seeds < 1 or args.first_seed < 0 or args.budget < 1 or args.eval_every < 1:
        print(f"deep.py: bad --parts {sorted(unknown)} or a count below 1", file=sys.stderr)
        return 1
    try:
        import torch

        torch.set_num_threads(1)
        import stable_baselines3
    except ImportError as exc:
        print(f"deep.py: needs the baselines extra (pip install -e '.[baselines]'): {exc}",
              file=sys.stderr)  # fmt: skip
        return 1
    global clock
    clock = CLOCKS[args.clock]
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    pick = lambda rows: {k: v for k, v in rows.items() if args.rows in k}  # noqa: E731
    print(f"# benchmarks/deep.py: {args.seeds} seeds; torch {torch.__version__}, "
          f"stable-baselines3 {stable_baselines3.__version__}, {os.cpu_count()} cores\n")  # fmt: skip
    lines: list[list[Any]] = []
    if "views" in parts:
        runs = run_rows(pick(VIEW_ROWS), seeds, args.budget, args.eval_every)
        print(f"## 1. Local-view five rooms (7 × 7), goal room4, ≤ {args.budget:,} steps per run, "
              f"checked every {args.eval_every:,}\n")  # fmt: skip
        print(view_table(runs, args.budget))
        lines += csv_rows("views", runs)
    if "mountain_car" in parts:
        every = max(1, args.mc_budget // 6)
        runs = run_rows(pick(MC_ROWS), seeds, args.mc_budget, every)
        print(f"## 2. Mountain Car: greedy return from {MC_EPISODES} held-out starts "
              f"(episodes of ≤ {MC_CAP} steps), against env steps of learning\n")  # fmt: skip
        print(curve_table(runs, every, args.mc_budget))
        lines += csv_rows("mountain_car", runs)
    if "throughput" in parts:
        rows: dict[str, list[float] | str] = {
            "SB3 DQN, zoo settings (train_freq 16, 8 gradient steps of 128)": [
                sb3_throughput(ZOO_DQN, args.throughput_steps, s) for s in seeds
            ],
            "SB3 DQN, SB3's defaults (train_freq 4, 1 gradient step of 32)": [
                sb3_throughput(SB3_DEFAULTS, args.throughput_steps, s) for s in seeds
            ],
        }
        rows.update(neural_throughput_rows(args.throughput_steps, seeds))
        print("## 3. Throughput: environment steps per second with learning (one process, "
              "torch on one thread)\n")  # fmt: skip
        print(throughput_table(rows))
        lines += [["throughput", k, "", "", "", v if isinstance(v, str) else ";".join(
            f"{x:.1f}" for x in v)] for k, v in rows.items()]  # fmt: skip
    if args.csv is not None:
        text = io.StringIO()
        writer = csv.writer(text)
        writer.writerow(["part", "row", "seed", "steps", "figure", "note"])
        writer.writerows(lines)
        atomic_write_text(args.csv, text.getvalue())
        if args.plot is not None:
            plot_curves(args.csv, args.plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
