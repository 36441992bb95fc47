"""``rltops run`` over a library of neural modules: the saved networks' greedy episode."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from rltops.errors import UsageError
from rltops.exec import ExecutorConfig, make_executor
from rltops.exec.settings import LearnerName
from rltops.learning import QLibrary
from rltops.model import Domain

__all__ = ["run_neural"]


def saved_config(library: QLibrary) -> ExecutorConfig:
    """The greedy configuration whose networks have the saved modules' shape (from the
    learner each module records: its layers, units, CNN and torso)."""
    learnt = library.networks()[0].learner
    shape: dict[str, Any] = {  # a key a module does not record: the setting's default
        f"dqn_{key}": kind(learnt[key])
        for key, kind in (("hidden", int), ("layers", int), ("cnn", bool), ("shared_torso", bool))
        if key in learnt
    }
    return ExecutorConfig(learner=LearnerName.DQN, epsilon=0.0, **shape)


def run_neural(
    args: argparse.Namespace, domain: Domain, goal: str, library: QLibrary, env: Any
) -> int:
    """Follow the tree with the saved networks' greedy actions from a seeded start (or
    ``--start``, a tabular world's state); one line per step: the cell or atoms, the TOP."""
    if getattr(args, "trq", None):
        raise UsageError("TRQ runs on tables; the neural engine has none")
    if getattr(args, "video", None):
        raise UsageError("--video films tables and tile codings; a neural run prints its path")
    executor = make_executor(
        domain, goal, env, saved_config(library), library=library, rng=args.seed
    )
    if args.start is not None:
        if not hasattr(env, "set_state"):
            raise UsageError("--start needs a world that can be put in a state")
        first = env.set_state(int(args.start))
    else:
        first = env.reset(np.random.default_rng(args.seed), avoid=executor.goal.condition)
    xy = getattr(env, "xy", None)

    def show(step: int, top: str, observation: Any) -> None:
        if callable(xy) and hasattr(env, "state_index"):
            where: object = xy(env.state_index(observation))
        else:
            where = ", ".join(sorted(map(str, env.atoms(observation))))
        print(f"{step:4d}  {where}  {top}")

    episode = executor.greedy_episode(first, max_steps=args.max_steps, on_step=show)
    status = "reached the goal" if episode.reached else "did NOT reach the goal"
    print(f"{episode.length} steps with neural modules: {status} {goal}")
    return 0 if episode.reached else 1
