"""``rltops export FILE.tops --pddl OUTDIR``: write the domain (and a problem) as PDDL;
``--py-trees OUT``: a goal's TR-tree as a py_trees behaviour tree (docs/behaviour-trees.md)."""

from __future__ import annotations

import argparse
import sys

from rltops.errors import CommandLineError


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops export`` and its options."""
    p = sub.add_parser(
        "export",
        help="write a .tops domain as PDDL, or a TR-tree as a py_trees behaviour tree",
        description=(
            "--pddl: write OUTDIR/domain.pddl, and OUTDIR/problem.pddl when a goal and an "
            "initial state are known: --goal (or the file's only goal) and --init / --from "
            "(or the file's only `init`).  --py-trees: the goal's TR-tree as a py_trees "
            "behaviour tree (a Selector of condition-action Sequences), in py_trees' own "
            "renderings: ASCII on stdout (-) or in FILE.txt, DOT in FILE.dot, drawn by "
            "Graphviz in FILE.svg or FILE.png."
        ),
    )
    p.add_argument("file", metavar="FILE", help=".tops domain file")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--pddl", metavar="OUTDIR", help="folder for the PDDL files")
    what.add_argument(
        "--py-trees",
        metavar="OUT",
        help="the goal's TR-tree as a py_trees behaviour tree: - (ASCII on stdout), "
        "FILE.txt (ASCII), FILE.dot, FILE.svg or FILE.png (pip install 'rltops[bt]')",
    )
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

    if args.py_trees is not None:
        return _py_trees(args)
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


_BT_FORMATS = (".txt", ".dot", ".svg", ".png")


def _py_trees(args: argparse.Namespace) -> int:
    """``--py-trees OUT``: the goal's (universal) TR-tree as a py_trees tree, rendered by
    py_trees: ASCII on stdout or in a .txt file, DOT, or that DOT drawn by Graphviz."""
    from pathlib import Path

    from rltops.bt import behaviour_tree, require_py_trees
    from rltops.cli.args import goal_name
    from rltops.fileio import atomic_write_bytes, atomic_write_text, writable_file
    from rltops.lang import load
    from rltops.planning import build_tree

    for flag, value in (("--init", args.init), ("--from", args.start)):
        if value is not None:
            raise CommandLineError(f"{flag} is for --pddl: a behaviour tree covers every state")
    if args.positive:
        raise CommandLineError("--positive is for --pddl")
    out = args.py_trees
    suffix = Path(out).suffix.lower()
    if out != "-" and suffix not in _BT_FORMATS:
        raise CommandLineError(
            f"--py-trees {out}: use - (stdout) or a {', '.join(_BT_FORMATS)} file name"
        )
    require_py_trees()  # before any work
    if out != "-":
        writable_file(out, "--py-trees")
    domain = load(args.file)
    tree = build_tree(domain, goal_name(domain, args.goal))
    tree.result.check()
    bt = behaviour_tree(tree)
    if out == "-":
        print(bt.ascii(), end="")
        return 0
    if suffix == ".txt":
        atomic_write_text(out, bt.ascii())
    elif suffix == ".dot":
        atomic_write_text(out, bt.dot())
    else:
        from rltops.render import render_bytes

        atomic_write_bytes(out, render_bytes(bt.dot(), suffix[1:]))
    print(f"wrote {out}")
    return 0
