"""``rltops run`` on a continuous world: one greedy episode, each step's features and TOP."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from rltops.errors import UsageError
from rltops.exec import Engine, ExecutorConfig, make_executor
from rltops.learning import QLibrary
from rltops.model import Domain

__all__ = ["run_continuous"]


def run_continuous(
    args: argparse.Namespace, domain: Domain, goal: str, library: QLibrary, env: Any
) -> int:
    """Follow the tree with the saved linear modules' greedy actions from a seeded start."""
    try:
        return _run(args, domain, goal, library, env)
    finally:
        close = getattr(env, "close", None)
        if callable(close):
            close()


def _run(args: argparse.Namespace, domain: Domain, goal: str, library: QLibrary, env: Any) -> int:
    if args.start is not None:
        raise UsageError("--start names a state index or cell; a continuous world starts by --seed")
    if getattr(args, "trq", None):
        raise UsageError("TRQ runs on tabular worlds only; this world is continuous")
    config = ExecutorConfig(epsilon=0.0, engine=Engine.PYTHON)
    executor = make_executor(domain, goal, env, config, library=library, rng=args.seed)
    first = env.reset(np.random.default_rng(args.seed), avoid=executor.goal.condition)
    names = [f.name for f in env.real_features]
    lines: list[str] = []

    def show(step: int, top: str, observation: Any) -> None:
        values = env.feature_values(observation)
        where = ", ".join(f"{n}={v:+.4f}" for n, v in zip(names, values.tolist(), strict=True))
        lines.append(f"{step:4d}  {where}  {top}")  # a TOP acts each step

    film = None
    video = getattr(args, "video", None)
    if video:
        from rltops.cli.video_run import executor_film, note_text_tree

        film = executor_film(domain, env, executor)  # the target was checked when env was made

    def hook(step: int, top: str, observation: Any) -> None:
        show(step, top, observation)
        if film is not None:
            film.on_step(step, top, observation)

    episode = executor.greedy_episode(first, max_steps=args.max_steps, on_step=hook)
    if film is not None:
        film.end(episode.length, episode.observation, reached=episode.reached)
        note_text_tree(film)
    print("\n".join(lines))
    status = "reached the goal" if episode.reached else "did NOT reach the goal"
    used = ", ".join(episode.tops_used) or "none"
    print(f"{episode.length} steps: {status} {goal} (TOPs run: {used})")
    if film is not None:
        from rltops.cli.video_run import PendingVideo

        PendingVideo(film, str(video)).write()
    return 0 if episode.reached else 1
