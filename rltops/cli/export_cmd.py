"""``rltops export FILE.tops --pddl OUTDIR``: write the domain (and a problem) as PDDL."""

from __future__ import annotations

import argparse
import sys

from rltops.errors import CommandLineError


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops export`` and its options."""
    p = sub.add_parser(
        "export",
        help="write a .tops domain as PDDL",
        description=(
            "Write OUTDIR/domain.pddl, and OUTDIR/problem.pddl when a goal and an initial "
            "state are known: --goal (or the file's only goal) and --init / --from (or the "
            "file's only `init`)."
        ),
    )
    p.add_argument("file", metavar="FILE", help=".tops domain file")
    p.add_argument("--pddl", metavar="OUTDIR", required=True, help="folder for the PDDL files")
    p.add_argument("--goal", metavar="NAME", help="goal of the problem (default: the only one)")
    p.add_argument("--init", metavar="NAME", help="initial state: an `init` of the file")
    p.add_argument(
        "--from",
        dest="start",
        metavar="STATE",
        help='initial state as a condition, e.g. "room(0)"',
    )
    p.add_argument(
        "--positive",
        action="store_true",
        help="write negative preconditions and goals of dynamic predicates as positive "
        "complement predicates (not-p), so the files are plain STRIPS for pyperplan",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``rltops export``: write the domain (and the problem, when known) as PDDL files."""
    from rltops.fileio import atomic_write_text
    from rltops.lang import load, parse_condition
    from rltops.lang.pddl import domain_to_pddl, problem_to_pddl
    from rltops.planning import state_from_literals

    if args.init is not None and args.start is not None:
        raise CommandLineError("give the initial state once: --init or --from")
    from rltops.fileio import writable_folder

    out = writable_folder(args.pddl, "--pddl")  # before any work
    domain = load(args.file)
    written = [out / "domain.pddl"]
    atomic_write_text(written[0], domain_to_pddl(domain, compile_negative=args.positive))
    goal = domain.goal(args.goal) if args.goal else None
    if goal is None and len(domain.goals) == 1:
        goal = domain.goals[0]
    initial = None
    name = None
    if args.start is not None:
        initial = state_from_literals(parse_condition(args.start, domain, "--from"), domain)
    elif args.init is not None:
        initial = frozenset(domain.init(args.init).atoms)
        name = args.init
    elif len(domain.inits) == 1:
        initial = frozenset(domain.inits[0].atoms)
        name = domain.inits[0].name
    if goal is not None and initial is not None:
        init_atoms = domain.init(name).atoms if name is not None else sorted(initial)
        written.append(out / "problem.pddl")
        text = problem_to_pddl(domain, goal, init_atoms, goal.name, compile_negative=args.positive)
        atomic_write_text(written[1], text)
    for path in written:
        print(f"wrote {path}")
    if len(written) == 1:
        why = (
            "choose a goal with --goal"
            if goal is None
            else "give an initial state with --init or --from"
        )
        print(f"rltops: no problem.pddl: {why}", file=sys.stderr)
    return 0
