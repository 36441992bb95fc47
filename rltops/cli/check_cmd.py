"""``rltops check FILE…``: validate domains and print a one-line summary per file."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from rltops.cli.args import add_ground_limit
from rltops.errors import RltopsError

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
            from rltops.exec.continuous import tile_coding_for, tiling_defaults

            defaults = tiling_defaults(domain.environment, env.real_features)
            codings = [
                tile_coding_for(t, env.real_features, defaults, domain)[0] for t in domain.tops
            ]
            shown = ", ".join(map(str, env.real_features))
            tilings = sorted({c.tilings for c in codings})
            return (
                f"environment {domain.environment.name}: {len(env.actions)} actions, "
                f"continuous features {shown}, {'/'.join(map(str, tilings))} tilings"
            )
        n_states = getattr(env, "n_states", None)
        size = f", {n_states:,} states" if isinstance(n_states, int) else ""
        features = env.features if describes_features(env) else ()
        named = f", features {', '.join(map(str, features))}" if features else ""
        abstraction(domain.tops, env, domain)  # every `sees` names a feature of the world
        return f"environment {domain.environment.name}: {len(env.actions)} actions{size}{named}"
    finally:
        close = getattr(env, "close", None)
        if callable(close):
            close()


def _count(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"
