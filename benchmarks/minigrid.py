"""RL-TOPs' mission-driven modules against flat SB3 PPO and DQN on MiniGrid.

    .venv/bin/python benchmarks/minigrid.py [--envs DoorKey-5x5,Unlock] [--seeds 3]
        [--first-seed 0] [--budget 50000] [--eval-every 10000] [--eval-episodes 100]
        [--rows TEXT] [--out out/minigrid] [--csv docs/data/minigrid.csv]
        [--plot docs/img/minigrid_curves.png] [--source-budget 50000] [--table-only]

Every figure is MiniGrid's own, measured in this run: after every ``--eval-every``
environment steps of learning (and at the end of the budget) the greedy policy runs on
``--eval-episodes`` new seeds, and the checkpoint records the **success rate** (episodes
MiniGrid rewarded) and **MiniGrid's mean reward** (``1 − 0.9 · steps / max_steps`` on success,
0 otherwise: the figure rl-baselines3-zoo's ``benchmark.md`` reports).  Evaluation episode
*i* of seed *s* is reset as ``rltops learn --seed s --runs 1`` resets it
(``default_rng([s, 0, 1, i])``, MiniGrid seeded with that generator's first draw), so every
agent of a seed is evaluated on the same 100 layouts, none of them a training episode's.

Rows (:data:`AGENTS`):

* **RL-TOPs** (``domains/minigrid.tops`` with only the ``id`` changed, ``--goal mission``):
  :class:`~rltops.exec.neural.missions.MissionExecutor` through the library API, configured as
  ``rltops learn … --goal mission`` configures it (the neural engine, a shared torso, an update
  every 4 steps: :func:`rltops.cli.mission_run.mission_config`'s defaults) plus the row's
  settings, evaluated with :func:`rltops.cli.mission_run.evaluate` — the function that writes
  ``eval.json``.  The egocentric 7 × 7 image and the heading are the modules' observation.
  ``RL-TOPs, defaults`` is the CLI's configuration unchanged; :data:`MINIGRID_TUNED` was
  chosen by measurement on DoorKey-5x5 (docs/minigrid.md, "Choosing the settings"); the
  ``tune:`` rows are the candidates of that measurement.  Each RL-TOPs run's modules are
  kept (``--out/libs``, a ``QLibrary``).
* **RL-TOPs from DoorKey-5x5's modules** (the transfer row): the modules the tuned
  row learnt on DoorKey-5x5 (the same seed, ``--source-budget`` steps) loaded unchanged into
  another environment's world: its checkpoint at 0 steps is the zero-shot success, the later
  ones learning on from them (the steps saved, against the tuned row from scratch).
* **SB3 PPO, flat**: rl-baselines3-zoo's ``hyperparams/ppo.yml`` MiniGrid entry of each
  environment (:data:`ZOO_PPO`: ``MiniGrid-Empty-Random-5x5-v0``'s ``minigrid-defaults``, which
  DoorKey-5x5, Unlock and KeyCorridorS3R1 take unchanged but for ``n_timesteps``): 8
  environments, ``VecNormalize``, n_steps 128, batch 64, 10 epochs, γ 0.99, GAE 0.95, clip 0.2,
  lr 2.5e-4, no entropy bonus, ``MlpPolicy`` (64 × 64).
* **SB3 DQN, flat**: ``hyperparams/dqn.yml`` has no MiniGrid entry; its ``MountainCar-v0``
  entry (:data:`ZOO_DQN`, tuned: a discrete task whose only signal is reaching a goal), as
  benchmarks/deep.py uses it, its ε schedule a fraction of this budget.

Both flat agents observe what the modules observe, flattened (:class:`ViewAndHeading`): the
7 × 7 × 3 image (151 numbers with the heading one-hot).  The zoo's ``FlatObsWrapper`` is the
same image plus the mission text's characters and no heading; the mission text of DoorKey,
Unlock and KeyCorridor is one fixed sentence (its colour words aside, which the image shows),
so the heading is kept and the text dropped.

Runs are kept: each finished (environment, row, seed) is written atomically to
``--out/runs/*.json`` (its name carries a digest of the row's settings, the budget and the
evaluation schedule, so runs of other settings are never mixed in) and skipped when run again;
the table, ``--csv`` and ``--plot`` are made from every kept run of the rows asked for, so
seeds run in separate processes (``--first-seed``) add up.  Intervals: mean ± the half-width of
a t-based 95 % interval over seeds, then the range.  Not run in CI (minutes per run); needs the
``baselines`` and ``minigrid`` extras.  rl-baselines3-zoo read at commit 22e3ff2.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import io
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
# this file is named minigrid.py: its folder, first on the path when it runs as a script, would
# shadow the minigrid package
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path.insert(0, str(ROOT))

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

import rltops  # noqa: E402
from benchmarks.intervals import shown  # noqa: E402
from benchmarks.zoo import ZOO_DQN, ZOO_PPO_MINIGRID  # noqa: E402
from rltops.fileio import atomic_write_text  # noqa: E402

DOMAIN = ROOT / "domains" / "minigrid.tops"
DOMAIN_ID = "MiniGrid-DoorKey-5x5-v0"
"""The id written in domains/minigrid.tops (replaced by each environment's)."""

ENVS: dict[str, tuple[str, float, int]] = {
    "DoorKey-5x5": ("MiniGrid-DoorKey-5x5-v0", 0.964, 100_000),
    "Unlock": ("MiniGrid-Unlock-v0", 0.963, 100_000),
    "KeyCorridorS3R1": ("MiniGrid-KeyCorridorS3R1-v0", 0.949, 500_000),
    "RedBlueDoors-6x6": ("MiniGrid-RedBlueDoors-6x6-v0", 0.860, 1_000_000),
    "FourRooms": ("MiniGrid-FourRooms-v0", 0.573, 5_000_000),
    "LockedRoom": ("MiniGrid-LockedRoom-v0", 0.000, 10_000_000),
    "MultiRoom-N4-S5": ("MiniGrid-MultiRoom-N4-S5-v0", 0.000, 10_000_000),
    "ObstructedMaze-2Dlh": ("MiniGrid-ObstructedMaze-2Dlh-v0", 0.000, 10_000_000),
}
"""Short name → (Gymnasium id, rl-baselines3-zoo's PPO mean reward, its n_timesteps), from the
zoo's ``benchmark.md`` (one training run, deterministic policy, ~150k evaluation steps)."""

ZOO_PPO: dict[str, Any] = ZOO_PPO_MINIGRID
"""rl-baselines3-zoo, hyperparams/ppo.yml, ``minigrid-defaults`` (``MiniGrid-DoorKey-5x5-v0``,
``MiniGrid-Unlock-v0``, ``MiniGrid-KeyCorridorS3R1-v0``; n_envs 8, normalize true)."""
ZOO_PPO_ENVS = 8

_EPS_STEP = {
    "epsilon": 1.0,
    "epsilon_schedule": "linear",
    "epsilon_per": "step",
    "epsilon_span": 10_000,
    "epsilon_floor": 0.05,
}
TUNING: dict[str, dict[str, Any]] = {
    "tune: defaults": {},
    "tune: concurrent": {"concurrent": True},
    "tune: concurrent, ε 1 → 0.05 over 10k own steps": {"concurrent": True, **_EPS_STEP},
    "tune: concurrent, ε 1 → 0.05 over 10k, n-step 10, γ 0.98, target 250": {
        "concurrent": True, **_EPS_STEP, "dqn_n_step": 10, "gamma": 0.98, "dqn_target_every": 250,
    },
    "tune: ε 1 → 0.05 over 10k own steps": dict(_EPS_STEP),
    "tune: ε 1 → 0.05 over 10k, n-step 10, γ 0.98, target 250": {
        **_EPS_STEP, "dqn_n_step": 10, "gamma": 0.98, "dqn_target_every": 250,
    },
}  # fmt: skip
"""The candidates tried on DoorKey-5x5 before the benchmark (settings of the one table, over
the CLI's; the engine's defaults are not changed)."""

MINIGRID_TUNED: dict[str, Any] = dict(TUNING["tune: ε 1 → 0.05 over 10k own steps"])
"""The RL-TOPs row's settings over the CLI's, chosen by measurement on DoorKey-5x5 (one seed,
docs/minigrid.md, "Choosing the settings"): ε from 1 falling linearly over each module's own
first 10,000 steps to 0.05, the best of :data:`TUNING` at 50,000 steps (0.77 against the
CLI's 0.48)."""

MINIGRID_LIFTED: dict[str, Any] = {**MINIGRID_TUNED, "dqn_lifted": True}
"""The tuned row with modules lifted over colour (``dqn_lifted``, docs/minigrid.md): one network
per TOP schema, each ground TOP reading the view with its own colours first."""


# -- what a run leaves --------------------------------------------------------------------------


@dataclass
class Run:
    """One seed of one row on one environment: its checkpoints."""

    env: str
    row: str
    seed: int
    curve: list[dict[str, float]] = field(default_factory=list)
    """Per checkpoint: ``steps``, ``success_rate``, ``mean_reward``, ``mean_length``."""
    seconds: float = 0.0
    settings: dict[str, Any] = field(default_factory=dict)

    def at(self, steps: int) -> dict[str, float] | None:
        """The checkpoint of the mark ``steps``: the first at or after it (a checkpoint waits
        for the episode under way to end; None past the last)."""
        return next((c for c in self.curve if c["steps"] >= steps), None)


def eval_seeds(seed: int, episodes: int) -> list[int]:
    """MiniGrid's reset seeds of the evaluation episodes of ``seed``: what ``rltops learn``'s
    evaluation draws (``default_rng([seed, 0, 1, i])``, its first 63-bit integer)."""
    return [
        int(np.random.default_rng([seed, 0, 1, i]).integers(2**63 - 1)) for i in range(episodes)
    ]


class Schedule:
    """Checkpoints every ``every`` steps: ``due(steps)`` says whether one was passed."""

    def __init__(self, every: int) -> None:
        self.every, self.next = every, every

    def due(self, steps: int) -> bool:
        """True once each time ``steps`` passes the next checkpoint."""
        if steps < self.next:
            return False
        self.next = (steps // self.every + 1) * self.every
        return True


# -- RL-TOPs ------------------------------------------------------------------------------------


def domain_for(env_id: str) -> Any:
    """domains/minigrid.tops with only its ``id`` changed."""
    text = DOMAIN.read_text(encoding="utf-8")
    if DOMAIN_ID not in text:
        raise SystemExit(f"minigrid.py: {DOMAIN} no longer names {DOMAIN_ID}")
    return rltops.loads(text.replace(DOMAIN_ID, env_id), name=str(DOMAIN))


def rltops_config(settings: dict[str, Any]) -> Any:
    """``rltops learn --goal mission``'s configuration with ``settings`` over it."""
    from rltops.cli.mission_run import MISSION_TRAIN_EVERY
    from rltops.exec import ExecutorConfig

    base: dict[str, Any] = {
        "learner": "dqn",
        "dqn_shared_torso": True,
        "dqn_train_every": MISSION_TRAIN_EVERY,
    }
    return ExecutorConfig(**{**base, **settings})


def rltops_run(
    env: str, row: str, settings: dict[str, Any], seed: int, budget: int, every: int,
    episodes: int, *, library: Any = None, save: Path | None = None,
) -> Run:  # fmt: skip
    """RL-TOPs on ``env`` for ``budget`` steps (whole episodes), greedy checkpoints."""
    from rltops.cli.mission_run import evaluate
    from rltops.envs import make_environment
    from rltops.exec.neural.missions import MissionExecutor

    domain = domain_for(ENVS[env][0])
    world = make_environment(domain)
    executor = MissionExecutor(
        domain, world, rltops_config(settings), library=library,
        rng=np.random.default_rng([seed, 0]),
    )  # fmt: skip
    run = Run(env, row, seed, settings=settings)

    def check(steps: int) -> None:
        got = evaluate(executor, episodes, seed, 0)
        run.curve.append({"steps": steps, **{k: got[k] for k in _FIGURES}})
        _progress(run)

    schedule = Schedule(every)
    steps = 0
    start = time.process_time()
    if library is not None:
        check(0)
    while steps < budget:
        steps += executor.trial().steps
        if schedule.due(steps) and steps < budget:
            check(steps)
    if not run.curve or run.curve[-1]["steps"] != steps:  # --budget 0: the zero-shot check only
        check(steps)
    run.seconds = time.process_time() - start
    if save is not None:
        executor.library.save(save)
    return run


_FIGURES = ("success_rate", "mean_reward", "mean_length")


def _progress(run: Run) -> None:
    c = run.curve[-1]
    print(f"    {run.env}, {run.row}, seed {run.seed}: {int(c['steps']):,} steps: success "
          f"{c['success_rate']:.2f}, reward {c['mean_reward']:.3f}", file=sys.stderr, flush=True)  # fmt: skip


# -- SB3 ----------------------------------------------------------------------------------------


class ViewAndHeading(gymnasium.ObservationWrapper):  # type: ignore[type-arg]
    """MiniGrid's observation as the modules see it, flattened for an MLP: the 7 × 7 × 3
    image's codes (147 numbers) and the heading one-hot (4)."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        size = int(np.prod(env.observation_space["image"].shape))
        self.observation_space = gymnasium.spaces.Box(0.0, 10.0, (size + 4,), np.float32)

    def observation(self, observation: Any) -> np.ndarray:
        """The flat observation of MiniGrid's ``{"image", "direction", "mission"}``."""
        out = np.zeros(self.observation_space.shape, np.float32)
        image = np.asarray(observation["image"], np.float32).ravel()
        out[: image.size] = image
        out[image.size + int(observation["direction"])] = 1.0
        return out


def make_flat(env_id: str) -> Any:
    """``gymnasium.make(env_id)`` with :class:`ViewAndHeading`."""
    import minigrid  # noqa: F401 - registers MiniGrid's ids

    return ViewAndHeading(gymnasium.make(env_id))


def sb3_run(env: str, algo: str, seed: int, budget: int, every: int, episodes: int) -> Run:
    """SB3's PPO or DQN, flat, with the zoo's settings, greedy checkpoints."""
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    env_id = ENVS[env][0]
    run = Run(env, f"SB3 {algo}, flat", seed)
    normalizer: VecNormalize | None = None
    model: Any
    if algo == "DQN":
        model = DQN("MlpPolicy", make_flat(env_id), seed=seed, device="cpu", verbose=0, **ZOO_DQN)
    else:
        venv = make_vec_env(lambda: make_flat(env_id), n_envs=ZOO_PPO_ENVS, seed=seed)
        normalizer = VecNormalize(venv)
        model = PPO("MlpPolicy", normalizer, seed=seed, device="cpu", verbose=0, **ZOO_PPO)
    probe = make_flat(env_id)
    resets = eval_seeds(seed, episodes)

    def check(steps: int) -> None:
        rewards, lengths = [], []
        for s in resets:
            obs, _ = probe.reset(seed=s)
            total, n = 0.0, 0
            while True:
                x = obs if normalizer is None else normalizer.normalize_obs(obs)
                action, _ = model.predict(x, deterministic=True)
                obs, r, terminated, truncated, _ = probe.step(int(action))
                total, n = total + float(r), n + 1
                if terminated or truncated:
                    break
            rewards.append(total)
            lengths.append(n)
        run.curve.append({
            "steps": steps,
            "success_rate": float(np.mean([r > 0 for r in rewards])),
            "mean_reward": float(np.mean(rewards)),
            "mean_length": float(np.mean(lengths)),
        })  # fmt: skip
        _progress(run)

    schedule = Schedule(every)

    class Every(BaseCallback):
        """The greedy checkpoints on schedule (learning goes on to the budget)."""

        def _on_step(self) -> bool:
            if schedule.due(self.num_timesteps) and self.num_timesteps < budget:
                check(self.num_timesteps)
            return True

    start = time.process_time()
    model.learn(total_timesteps=budget, callback=Every())
    check(model.num_timesteps)
    run.seconds = time.process_time() - start
    return run


# -- rows, kept runs ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Job:
    """What one run is asked for."""

    env: str
    seed: int
    budget: int
    every: int
    episodes: int
    out: Path
    source_budget: int
    source_every: int = 0  # the source run's evaluation interval (0: ``every``'s)


Maker = Callable[[Job, str, dict[str, Any]], Run]


def _rltops(job: Job, row: str, settings: dict[str, Any]) -> Run:
    """An RL-TOPs row: its modules kept under ``out/libs`` (for the transfer rows)."""
    save = libs_dir(job, row, settings)
    return rltops_run(job.env, row, settings, job.seed, job.budget, job.every, job.episodes,
                      save=save)  # fmt: skip


SOURCE_ENV = "DoorKey-5x5"
"""The transfer rows' default source: the tuned row's modules learnt there."""


def _transfer(job: Job, row: str, settings: dict[str, Any]) -> Run:
    """The modules a source row learnt on ``settings["from"]`` (DoorKey-5x5 if absent; the
    same seed, ``--source-budget`` steps, evaluated every ``--source-eval-every``;
    ``settings["source"]`` names the row, the tuned one if absent; the rest are its own
    settings), loaded unchanged: greedy at 0 steps (zero-shot), then learning on.  A module's
    state space is MiniGrid's egocentric view, so one id's modules load into any id's world."""
    from rltops.learning import QLibrary

    source_env = str(settings.get("from", SOURCE_ENV))
    if job.env == source_env:
        raise NotAvailable(f"a transfer row carries {source_env}'s modules elsewhere, not there")
    source_row = str(settings.get("source", "RL-TOPs, tuned"))
    learning = {k: v for k, v in settings.items() if k not in ("from", "source")}
    every = job.source_every or job.every
    source = dataclasses.replace(job, env=source_env, budget=job.source_budget, every=every)
    folder = libs_dir(source, source_row, agents()[source_row][0])
    if not (folder / "manifest.json").exists():
        raise NotAvailable(
            f"no kept modules of {source_env}'s row {source_row!r}, seed {job.seed}, at "
            f"{job.source_budget:,} steps, evaluated every {every:,} ({folder}): run --envs "
            f"{source_env} --rows '{source_row}$' --budget {job.source_budget} --eval-every "
            f"{every} first"
        )
    return rltops_run(job.env, row, learning, job.seed, job.budget, job.every,
                      job.episodes, library=QLibrary.load(folder))  # fmt: skip


def _sb3(algo: str) -> Maker:
    return lambda job, row, settings: sb3_run(
        job.env, algo, job.seed, job.budget, job.every, job.episodes
    )


class NotAvailable(Exception):
    """A run that cannot be made here, with the reason."""


def agents() -> dict[str, tuple[dict[str, Any], Maker]]:
    """Every row: its settings (for the kept runs' digest) and how to run one seed."""
    rows: dict[str, tuple[dict[str, Any], Maker]] = {
        "RL-TOPs, tuned": (MINIGRID_TUNED, _rltops),
        "RL-TOPs, defaults": ({}, _rltops),
        "RL-TOPs, lifted": (MINIGRID_LIFTED, _rltops),
        "RL-TOPs from DoorKey-5x5's modules": (
            {**MINIGRID_TUNED, "from": SOURCE_ENV}, _transfer,
        ),
        "RL-TOPs, lifted, from DoorKey-5x5's modules": (
            {**MINIGRID_LIFTED, "from": SOURCE_ENV, "source": "RL-TOPs, lifted"}, _transfer,
        ),
        "RL-TOPs, lifted, from KeyCorridorS3R1's modules": (
            {**MINIGRID_LIFTED, "from": "KeyCorridorS3R1", "source": "RL-TOPs, lifted"},
            _transfer,
        ),
        "SB3 PPO, flat": ({"zoo": "ppo.yml minigrid-defaults", **ZOO_PPO}, _sb3("PPO")),
        "SB3 DQN, flat": ({"zoo": "dqn.yml MountainCar-v0", **ZOO_DQN}, _sb3("DQN")),
    }  # fmt: skip
    for row, settings in TUNING.items():
        rows[row] = (settings, _rltops)
    return rows


def row_matches(row: str, wanted: str) -> bool:
    """Whether ``--rows``' text ``wanted`` chooses ``row``: contained in its name, or, ending
    in ``$``, its whole name."""
    return row == wanted[:-1] if wanted.endswith("$") else wanted in row


def libs_dir(job: Job, row: str, settings: dict[str, Any]) -> Path:
    """Where an RL-TOPs run's modules are kept (beside its run file)."""
    path = run_path(job.out, job.env, row, settings, job.seed, job.budget, job.every,
                    job.episodes)  # fmt: skip
    return job.out / "libs" / path.stem


def agent_of(row: str) -> str:
    """What a row runs, apart from its settings: ``RL-TOPs`` for every RL-TOPs row (tuning
    candidates too: a candidate and a row with the same settings are the same runs), else the
    row's name."""
    return "RL-TOPs" if row.startswith(("RL-TOPs", "tune:")) else row


def run_path(out: Path, env: str, row: str, settings: dict[str, Any], seed: int,
             budget: int, every: int, episodes: int) -> Path:  # fmt: skip
    """Where one run is kept: named by environment, agent, seed and a digest of what it ran
    (the agent, its settings, the budget, the evaluation schedule: not the row's label)."""
    agent = agent_of(row)
    what = json.dumps([env, agent, settings, budget, every, episodes], sort_keys=True, default=str)
    digest = hashlib.sha256(what.encode()).hexdigest()[:10]
    slug = "".join(ch if ch.isalnum() else "-" for ch in agent).strip("-")
    return out / "runs" / f"{env}--{slug}--{digest}--seed{seed}.json"


def save_run(path: Path, run: Run, meta: dict[str, Any]) -> None:
    """Keep a finished run (atomically)."""
    atomic_write_text(path, json.dumps({**dataclasses.asdict(run), **meta}, indent=1) + "\n")


def load_run(path: Path) -> Run:
    """A kept run."""
    data = json.loads(path.read_text(encoding="utf-8"))
    return Run(data["env"], data["row"], int(data["seed"]), data["curve"],
               float(data["seconds"]), data.get("settings", {}))  # fmt: skip


# -- the table, the CSV, the curves -------------------------------------------------------------


def table(runs: dict[tuple[str, str], list[Run]], budget: int, marks: Sequence[int]) -> str:
    """One markdown table: per environment and row, success and MiniGrid's reward at each of
    ``marks`` and at the end, mean ± interval [range] over seeds, the zoo's figure beside."""
    out = io.StringIO()
    out.write(
        "| environment (zoo PPO: mean reward at its budget) | agent (seeds) | zero-shot | "
        + "".join(f"success at {m:,} | " for m in marks)
        + f"success at the end (≤ {budget:,}) | mean reward at the end | CPU s per run |\n"
    )
    out.write("| --- | --- |" + " --- |" * (len(marks) + 4) + "\n")
    for (env, row), got in runs.items():
        zoo = ENVS[env]
        cells = []
        for m in marks:
            at = [c["success_rate"] for r in got if (c := r.at(max(m, 1))) is not None]
            cells.append(shown(at, 2))
        ends = [r.curve[-1] for r in got]
        zero = [r.curve[0]["success_rate"] for r in got if r.curve[0]["steps"] == 0]
        out.write(
            f"| {env} ({zoo[1]:.3f} at {zoo[2]:,}) | {row} ({len(got)}) | "
            + f"{shown(zero, 2) if zero else '—'} | "
            + "".join(f"{c} | " for c in cells)
            + f"{shown([c['success_rate'] for c in ends], 2)} at "
            f"{np.mean([c['steps'] for c in ends]):,.0f} | "
            f"{shown([c['mean_reward'] for c in ends], 3)} | "
            f"{shown([r.seconds for r in got], 0)} |\n"
        )
    return out.getvalue()


def csv_text(runs: dict[tuple[str, str], list[Run]]) -> str:
    """Every checkpoint of every run: env, row, seed, steps, success_rate, mean_reward,
    mean_length."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["env", "row", "seed", "steps", *_FIGURES])
    for (env, row), got in runs.items():
        for r in got:
            for c in r.curve:
                writer.writerow([env, row, r.seed, int(c["steps"]),
                                 *(f"{c[k]:.6g}" for k in _FIGURES)])  # fmt: skip
    return text.getvalue()


def plot(runs: dict[tuple[str, str], list[Run]], path: Path) -> None:
    """Success rate against env steps, one panel per environment, a line per row (the mean
    over seeds at each checkpoint, at the seeds' mean steps; the seeds' range shaded)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    envs = list(dict.fromkeys(env for env, _ in runs))
    fig, axes = plt.subplots(1, len(envs), figsize=(5.5 * len(envs), 4), squeeze=False)
    for ax, env in zip(axes[0], envs, strict=True):
        for (e, row), got in runs.items():
            if e != env:
                continue
            n = min(len(r.curve) for r in got)  # the seeds' checkpoints, aligned by schedule
            grid = np.array([[r.curve[k]["steps"] for k in range(n)] for r in got]).mean(0)
            vals = np.array([[r.curve[k]["success_rate"] for k in range(n)] for r in got])
            line = ax.plot(grid, vals.mean(0), marker="o", label=f"{row} ({len(got)})")[0]
            ax.fill_between(grid, vals.min(0), vals.max(0), color=line.get_color(), alpha=0.15)
        ax.axhline(0.95, color="grey", linestyle=":", linewidth=1)
        ax.set_title(f"{ENVS[env][0]} (zoo PPO {ENVS[env][1]:.3f} at {ENVS[env][2]:,})",
                     fontsize=9)  # fmt: skip
        ax.set_xlabel("environment steps of learning")
        ax.set_ylabel("greedy success on 100 new seeds")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)


# -- running ------------------------------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the flags, run the missing runs, print the table (and write the CSV, the plot)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", default="DoorKey-5x5,Unlock", help=f"of {', '.join(ENVS)}")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--first-seed", type=int, default=0, help="seeds first .. first + seeds - 1")
    p.add_argument("--budget", type=int, default=50_000,
                   help="env steps per run (0: the transfer row's zero-shot check alone)")  # fmt: skip
    p.add_argument("--eval-every", type=int, default=10_000, help="env steps between checks")
    p.add_argument("--eval-episodes", type=int, default=100)
    p.add_argument("--rows", default="RL-TOPs, tuned;SB3",
                   help="rows whose name contains one of these ';'-separated texts (a text "
                        "ending in '$': the row of exactly that name)")  # fmt: skip
    p.add_argument("--out", type=Path, default=Path("out/minigrid"), help="kept runs")
    p.add_argument("--csv", type=Path, default=None)
    p.add_argument("--plot", type=Path, default=None)
    p.add_argument("--source-budget", type=int, default=50_000,
                   help="the transfer rows' source run: its budget")  # fmt: skip
    p.add_argument("--source-eval-every", type=int, default=0,
                   help="the transfer rows' source run: its --eval-every (0: this run's)")  # fmt: skip
    p.add_argument("--table-only", action="store_true", help="run nothing; report kept runs")
    args = p.parse_args(argv)
    envs = [e.strip() for e in args.envs.split(",") if e.strip()]
    bad = [e for e in envs if e not in ENVS]
    if (
        bad
        or args.seeds < 1
        or args.first_seed < 0
        or args.budget < 0
        or args.eval_every < 1
        or args.source_eval_every < 0
    ):
        print(f"minigrid.py: unknown --envs {bad} (known: {', '.join(ENVS)}) or a count below 1",
              file=sys.stderr)  # fmt: skip
        return 1
    wanted = [w.strip() for w in args.rows.split(";") if w.strip()]
    rows = {k: v for k, v in agents().items() if any(row_matches(k, w) for w in wanted)}
    if not rows:
        print(f"minigrid.py: no row matches --rows {args.rows!r}", file=sys.stderr)
        return 1
    if not args.table_only:
        try:
            import minigrid  # noqa: F401
            import stable_baselines3  # noqa: F401
            import torch

            torch.set_num_threads(1)
        except ImportError as exc:
            print(f"minigrid.py: needs the baselines and minigrid extras: {exc}", file=sys.stderr)
            return 1
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    kept: dict[tuple[str, str], list[Run]] = {}
    for env in envs:
        for row, (settings, make) in rows.items():
            for seed in seeds:
                path = run_path(args.out, env, row, settings, seed, args.budget,
                                args.eval_every, args.eval_episodes)  # fmt: skip
                if path.exists():
                    got = load_run(path)
                    got.row = row  # the same runs may serve two rows (agent_of)
                    kept.setdefault((env, row), []).append(got)
                    continue
                if args.table_only:
                    continue
                print(f"  {env}, {row}, seed {seed} …", file=sys.stderr, flush=True)
                job = Job(env, seed, args.budget, args.eval_every, args.eval_episodes,
                          args.out, args.source_budget, args.source_eval_every)  # fmt: skip
                try:
                    run = make(job, row, settings)
                except NotAvailable as why:
                    print(f"  not run: {why}", file=sys.stderr, flush=True)
                    continue
                save_run(path, run, {"budget": args.budget, "eval_every": args.eval_every,
                                     "eval_episodes": args.eval_episodes,
                                     "load_average": os.getloadavg()[0]})  # fmt: skip
                kept.setdefault((env, row), []).append(run)
    marks = list(range(args.eval_every, args.budget, args.eval_every))
    print(f"# benchmarks/minigrid.py: ≤ {args.budget:,} env steps per run, greedy on "
          f"{args.eval_episodes} new seeds every {args.eval_every:,}\n")  # fmt: skip
    print(table(kept, args.budget, marks))
    if args.csv is not None:
        atomic_write_text(args.csv, csv_text(kept))
    if args.plot is not None and kept:
        plot(kept, args.plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
