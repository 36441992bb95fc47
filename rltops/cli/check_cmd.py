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
    p.add_argument(
        "files",
        nargs="+",
        metavar="FILE",
        help=".tops domain files (or one PDDL domain with --problem)",
    )
    p.add_argument(
        "--env",
        action="store_true",
        help="also build each domain's environment and check it evaluates every dynamic "
        "predicate (the hexapod's starts PyBullet)",
    )
    add_ground_limit(p)
    g = p.add_argument_group("checking against experience (docs/contradictions.md)")
    g.add_argument(
        "--against",
        metavar="RUN_DIR|TRACES",
        help="report where executions contradict the domain: a run's, an `rltops learn --out` "
        "results or a --save library folder, a top_stats.json, or a traces file (.jsonl); "
        "exit 1 when there is a contradiction",
    )
    g.add_argument(
        "--problem", metavar="PDDL", help="a PDDL problem to ground a PDDL domain FILE with"
    )
    g.add_argument(
        "--share",
        type=float,
        default=None,
        help="an undeclared change is a side effect above this share of successes (default 0.5)",
    )
    g.add_argument(
        "--min-successes",
        type=int,
        default=None,
        help="successes needed before side effects, unseen effects and unneeded pre-image "
        "conjuncts are reported (default 5)",
    )
    g.add_argument(
        "--min-attempts",
        type=int,
        default=None,
        help="decided executions needed before `never reached` (default 5)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``rltops check``: load each file, print a summary or its errors; 1 if any failed."""
    from rltops.lang import load

    if args.against is not None or args.problem is not None:
        return _against(args)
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


def _load_any(path: str, problem: str | None, max_ground_tops: int) -> Domain:
    """A ``.tops`` domain, or a PDDL domain grounded with its problem."""
    if path.lower().endswith(".pddl"):
        from rltops.errors import UsageError
        from rltops.lang.pddl.task import load_pddl

        if problem is None:
            raise UsageError(f"{path}: a PDDL domain is checked with its problem: add --problem")
        return load_pddl(path, problem, max_ground_tops=max_ground_tops).domain
    from rltops.lang import load

    return load(path, max_ground_tops=max_ground_tops)


def _against(args: argparse.Namespace) -> int:
    """``check FILE --against EVIDENCE``: the contradiction report; 1 if any (or an error)."""
    from rltops.errors import UsageError
    from rltops.studies.contradictions import (
        ReportSettings,
        contradictions,
        load_evidence,
        render_report,
        unmatched,
    )

    base = ReportSettings()
    share = base.side_effect_share if args.share is None else args.share
    successes = base.min_successes if args.min_successes is None else args.min_successes
    attempts = base.min_attempts if args.min_attempts is None else args.min_attempts
    try:
        if len(args.files) != 1 or args.against is None:
            raise UsageError(
                "--against and --problem check one domain FILE against one RUN_DIR|TRACES"
            )
        if not 0.0 <= share < 1.0 or successes < 1 or attempts < 1:
            raise UsageError("--share is in [0, 1); --min-successes and --min-attempts are ≥ 1")
        path = args.files[0]
        domain = _load_any(path, args.problem, args.max_ground_tops)
        table, what = load_evidence(args.against, domain)
    except RltopsError as exc:
        print(str(exc), file=sys.stderr)
        return 1
    settings = ReportSettings(share, successes, attempts)
    found = contradictions(table, domain, settings)
    if found:
        print(render_report(found))
    others = unmatched(table, domain)
    if others:
        print(
            f"rltops: note: {len(others)} TOP(s) counted are not in {domain.name} "
            f"({', '.join(others[:5])}{', …' if len(others) > 5 else ''}): left out",
            file=sys.stderr,
        )
    verdict = f"{_count(len(found), 'contradiction')}" if found else "no contradiction"
    print(f"{path}: {verdict} with {args.against} ({what})")
    return 1 if found else 0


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
        reachable = getattr(env, "reachable", None)  # a world that searched its starts' states
        if size and isinstance(reachable, tuple):
            size += f" ({len(reachable):,} reachable from the start)"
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
