"""``rltops check FILE…``: validate domains and print a one-line summary per file."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from rltops.cli.args import add_ground_limit
from rltops.errors import RltopsError, error_at

if TYPE_CHECKING:
    from rltops.model import Domain


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops check`` and its options."""
    p = sub.add_parser(
        "check",
        help="validate .tops files",
        description="Parse, resolve and ground each file; print a summary or every error found.",
    )
    p.add_argument("files", nargs="+", metavar="FILE", help=".tops domain files")
    p.add_argument(
        "--env",
        action="store_true",
        help="also build each domain's environment and check it evaluates every dynamic "
        "predicate (the hexapod's starts PyBullet)",
    )
    add_ground_limit(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``rltops check``: load each file, print a summary or its errors; 1 if any failed."""
    from rltops.lang import load

    failed = False
    for path in args.files:
        try:
            domain = load(path, max_ground_tops=args.max_ground_tops)
        except RltopsError as exc:
            print(str(exc), file=sys.stderr)
            failed = True
            continue
        for warning in domain.warnings:  # accepted, but doubtful: path:line:col: warning: …
            print(warning.render(), file=sys.stderr)
        counts = ", ".join(
            _count(n, word)
            for n, word in (
                (len(domain.types), "type"),
                (len(domain.predicates), "predicate"),
                (len(domain.tops), "ground TOP"),
                (len(domain.goals), "goal"),
            )
        )
        if args.env:
            try:
                counts += "; " + _environment(domain)
            except RltopsError as exc:
                print(str(exc), file=sys.stderr)
                failed = True
                continue
        print(f"{path}: ok — domain {domain.name}: {counts}")
    return 1 if failed else 0


def _environment(domain: Domain) -> str:
    """Build the environment as ``learn`` would (errors point at the environment line)."""
    from rltops.envs import make_environment

    if domain.environment is None:
        return "no environment line"
    from rltops.envs.base import describes_features
    from rltops.exec.executor import abstraction

    env = make_environment(domain)
    try:
        from rltops.envs import is_continuous

        if is_continuous(env):
            from rltops.exec.continuous import check_table_size, tile_coding_for, tiling_defaults

            defaults = tiling_defaults(domain.environment, env.real_features)
            codings = [
                tile_coding_for(t, env.real_features, defaults, domain)[0] for t in domain.tops
            ]
            check_table_size(codings, len(env.actions), domain.environment)  # as learn will
            shown = ", ".join(map(str, env.real_features))
            tilings = sorted({c.tilings for c in codings})
            return (
                f"environment {domain.environment.name}: {len(env.actions)} actions, "
                f"continuous features {shown}, {'/'.join(map(str, tilings))} tilings"
            )
        from rltops.envs import is_array_env

        if is_array_env(env):
            shape = "×".join(map(str, env.observation_shape))
            return (
                f"environment {domain.environment.name}: {len(env.actions)} actions, "
                f"{shape} {env.observation_dtype} observations (no state index)"
            )
        n_states = getattr(env, "n_states", None)
        size = f", {n_states:,} states" if isinstance(n_states, int) else ""
        features = env.features if describes_features(env) else ()
        named = f", features {', '.join(map(str, features))}" if features else ""
        abstraction(domain.tops, env, domain)  # every `sees` names a feature of the world
        _check_reach(domain, env)
        return f"environment {domain.environment.name}: {len(env.actions)} actions{size}{named}"
    finally:
        close = getattr(env, "close", None)
        if callable(close):
            close()


def _check_reach(domain: Domain, env: object) -> None:
    """The layout against the domain's goals, where the world can tell (a gridworld, a tabular
    Gymnasium world): a goal that holds in no state, or that no start state can reach, is an
    error at the environment line; one some start states cannot reach is a warning."""
    from rltops.envs.base import goal_reach
    from rltops.model import format_condition

    assert domain.environment is not None
    span = domain.environment.span
    for goal in domain.goals:
        found = goal_reach(env, goal.condition, domain.facts)
        if found is None:
            return
        held, starts, stuck = found
        what = f"goal {goal.name} ({format_condition(goal.condition)})"
        world = f"the world of environment {domain.environment.name}"
        if not held:
            raise error_at(
                span, f"{what} holds in no state of {world}: the layout and the domain disagree"
            )
        if stuck == starts:
            raise error_at(
                span,
                f"{what} is unreachable: none of the {starts:,} start states of {world} can "
                "reach a state where it holds (is its room sealed off in the layout?); every "
                "trial would run to the step cap",
            )
        if stuck:
            print(
                f"rltops: warning: {what}: {stuck:,} of the {starts:,} start states of {world} "
                "cannot reach it; trials that start there run to the step cap",
                file=sys.stderr,
            )


def _count(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"
