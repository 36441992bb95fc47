"""``rltops learn FILE --goal mission``: learn from each episode's own mission, then evaluate.

The world gives a mission per episode (``environment minigrid(…)``, docs/minigrid.md); the
neural engine learns one module per TOP, shared by every mission, over a TR-tree per goal
(:class:`~rltops.exec.neural.missions.MissionExecutor`).  After ``--trials`` episodes the greedy
policy runs on ``--eval-episodes`` new seeds; ``--out DIR`` gets ``eval.json`` (``success_rate``,
``mean_reward`` — the world's own reward, MiniGrid's ``1 − 0.9 · steps / max_steps`` on
success — and ``mean_length``) and ``trials.csv``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

MISSION_TRAIN_EVERY = 4
"""Environment steps between network updates under ``--goal mission`` unless
``--dqn-train-every`` says otherwise: SB3's DQN's own default (``train_freq = 4``); measured,
every step's update costs about 3 × the throughput (docs/minigrid.md)."""

EVAL_EPISODES = 100
"""Greedy evaluation episodes after learning, when ``--eval-episodes`` is not given."""

_EVAL_STREAM = 1
"""The evaluation seeds' branch of a run's seed: ``default_rng([seed, run, 1, i])``, never a
training episode's."""


def mission_config(args: argparse.Namespace) -> Any:
    """The learning settings for missions: the neural engine, one shared torso and an update
    every :data:`MISSION_TRAIN_EVERY` steps unless the command line chooses otherwise (a
    domain's hundreds of ground TOPs as separate networks would cost hundreds of updates a
    step)."""
    from rltops.cli.args import given_settings
    from rltops.errors import CommandLineError, UsageError
    from rltops.exec import ExecutorConfig
    from rltops.exec.settings import LEARNING

    settings = given_settings(args, LEARNING)
    settings.setdefault("learner", "dqn")
    settings.setdefault("dqn_shared_torso", True)
    settings.setdefault("dqn_train_every", MISSION_TRAIN_EVERY)
    try:
        config = ExecutorConfig(**settings)
    except UsageError as exc:
        raise CommandLineError(str(exc)) from None
    if not config.neural:
        raise CommandLineError(
            f"--goal mission learns networks over the world's view (--learner dqn), not "
            f"{config.learner}"
        )
    return config


def lifted_by_default(args: argparse.Namespace, config: Any, env: Any) -> Any:
    """Missions lift their modules over the world's symmetry (``dqn_lifted``) where the world
    declares one (MiniGrid: colour) and the view has an image for the CNN, unless the
    command line says ``--no-dqn-lifted``: measured on Unlock, modules per colour split the
    episodes six ways (docs/minigrid.md)."""
    import dataclasses

    from rltops.cli.args import given_settings
    from rltops.exec.settings import LEARNING

    if "dqn_lifted" in given_settings(args, LEARNING) or not config.dqn_cnn:
        return config
    if not callable(getattr(env, "lift", None)):
        return config
    return dataclasses.replace(config, dqn_lifted=True)


def evaluate(executor: Any, episodes: int, seed: int, run: int) -> dict[str, Any]:
    """Greedy episodes on new seeds: MiniGrid's success (its reward above 0), its reward and
    the episode's length; where the mission is met and the world's episode goes on, the world
    is told ``done`` (``finish``) once, as the environments rewarding only on ``done`` need."""
    import numpy as np

    env = executor.env
    rewards, lengths, successes, reached = [], [], 0, 0
    for i in range(episodes):
        record = executor.greedy_mission(np.random.default_rng([seed, run, _EVAL_STREAM, i]))
        if not record.capped:
            reached += 1
            finish = getattr(env, "finish", None)
            if callable(finish):
                finish()
        reward = float(env.episode_return)
        rewards.append(reward)
        lengths.append(int(env.steps))
        successes += reward > 0
    return {
        "episodes": episodes,
        "success_rate": successes / episodes if episodes else 0.0,
        "mean_reward": statistics.fmean(rewards) if rewards else 0.0,
        "mean_length": statistics.fmean(lengths) if lengths else 0.0,
        "goal_reached_rate": reached / episodes if episodes else 0.0,
    }


def run_missions(args: argparse.Namespace, domain: Any, study: dict[str, Any]) -> int:
    """Learn ``--trials`` mission episodes per run, evaluate, write ``--out``'s files."""
    import numpy as np

    from rltops.envs import make_environment
    from rltops.exec.neural.missions import MissionExecutor, has_missions
    from rltops.fileio import atomic_write_text
    from rltops.learning import QLibrary
    from rltops.studies import library_dir

    config = mission_config(args)
    env = make_environment(domain)
    if not has_missions(env):
        from rltops.errors import UsageError
        from rltops.gym.minigrid import MiniGridStateWorld

        goals = ", ".join(g.name for g in domain.goals) or "none declared"
        name = domain.environment.name if domain.environment is not None else "no environment"
        if isinstance(env, MiniGridStateWorld):
            raise UsageError(
                '--goal mission: a fully observed MiniGrid world (observe = "state") is '
                "learnt by tables on a goal the domain declares (goals: "
                f'{goals}); observe = "view" learns each episode\'s mission with networks'
            )
        raise UsageError(
            f"--goal mission: the {name} world gives no mission per episode (a MiniGrid world "
            f"does: environment minigrid(id = …)), and the domain has no goal 'mission' "
            f"(goals: {goals})"
        )
    config = lifted_by_default(args, config, env)
    episodes = EVAL_EPISODES if args.eval_episodes is None else args.eval_episodes
    seed, runs, trials = int(study["seed"]), int(study["runs"]), int(study["trials"])
    rows = ["run,trial,mission,steps,capped"]
    results = []
    started = time.perf_counter()
    for run in range(runs):
        library = None
        if args.load is not None:
            base = Path(args.load)
            folder = base if (base / "manifest.json").exists() else library_dir(base, run)
            library = QLibrary.load(folder)
        executor = MissionExecutor(
            domain, env, config, library=library, rng=np.random.default_rng([seed, run])
        )
        steps = 0
        learning = time.perf_counter()
        for trial in range(trials):
            record = executor.trial()
            steps += record.steps
            mission = str(getattr(env, "mission", "")).replace('"', "'")
            rows.append(f'{run},{trial},"{mission}",{record.steps},{int(record.capped)}')
        rate = steps / max(time.perf_counter() - learning, 1e-9)
        measured = evaluate(executor, episodes, seed, run)
        measured |= {
            "run": run,
            "train_env_steps": steps,
            "train_steps_per_second": round(rate, 1),
            "trees": len(executor.trees),
            "modules": executor.n_modules,
        }
        results.append(measured)
        print(
            f"run {run}: {trials} episodes ({steps:,} steps, {rate:.0f} steps/s) over "
            f"{len(executor.missions_seen)} mission(s), {len(executor.trees)} goal tree(s), "
            f"{executor.n_modules} of {len(domain.tops)} TOPs with modules; greedy on "
            f"{episodes} new seeds: "
            f"success {measured['success_rate']:.2f}, mean reward {measured['mean_reward']:.3f}, "
            f"mean length {measured['mean_length']:.1f}"
        )
        if args.save:
            executor.library.save(library_dir(args.save, run))
    seconds = time.perf_counter() - started
    summary = {
        "environment": str(domain.environment.get("id", domain.environment.name)),
        "goal": "mission",
        "learner": str(config.learner),
        "concurrent": bool(config.concurrent),
        "shared_torso": bool(config.dqn_shared_torso),
        "lifted": bool(config.dqn_lifted),
        "train_every": int(config.dqn_train_every),
        "observation": "egocentric view and heading (partially observed)",
        "trials": trials,
        "runs": runs,
        "seed": seed,
        "seconds": round(seconds, 1),
        "success_rate": statistics.fmean(r["success_rate"] for r in results),
        "mean_reward": statistics.fmean(r["mean_reward"] for r in results),
        "mean_length": statistics.fmean(r["mean_length"] for r in results),
        "per_run": results,
    }
    if args.out:
        out = Path(args.out)
        atomic_write_text(out / "eval.json", json.dumps(summary, indent=2) + "\n")
        atomic_write_text(out / "trials.csv", "\n".join(rows) + "\n")
        print(f"  wrote {out / 'eval.json'}, {out / 'trials.csv'}")
    if args.save:
        print(f"  Q-modules saved in {args.save}/run-NNN")
    return 0
