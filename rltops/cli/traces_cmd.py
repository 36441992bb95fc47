"""``rltops traces DOMAIN PROBLEM… --n N --seed S --out TRACES.jsonl``: random walks and plans
in a known domain, as a trace file (docs/induce.md) for ``rltops induce``."""

from __future__ import annotations

import argparse
import os
import sys

from rltops.cli.args import natural, positive


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops traces`` and its options."""
    p = sub.add_parser(
        "traces",
        help="write random walks and plans in a domain as a JSONL trace file",
        description=(
            "Generate N traces — random walks (applicable ground actions chosen by a seeded "
            "generator) and plans (greedy best-first to the goal) — in a PDDL domain and its "
            "problems, or in a .tops domain from each of its `init` declarations, and write "
            "them as a JSON Lines trace file (docs/induce.md). Trace i is observed in problem "
            "i mod P; the same seed gives the same file."
        ),
    )
    p.add_argument("domain", metavar="DOMAIN", help="a PDDL domain file or a .tops file")
    p.add_argument("problems", metavar="PROBLEM", nargs="*", help="PDDL problem files")
    p.add_argument("--n", type=positive, default=10, metavar="N", help="traces (default 10)")
    p.add_argument("--seed", type=natural, default=0, metavar="S", help="seed (default 0)")
    p.add_argument(
        "--length", type=positive, default=20, metavar="L", help="steps of a walk (default 20)"
    )
    p.add_argument(
        "--kind",
        choices=("walk", "plan", "both"),
        default="both",
        help="walks, plans (a walk where no plan is found), or both alternating (default)",
    )
    p.add_argument("--goal", metavar="NAME", help="a .tops domain's goal for the plans")
    p.add_argument("--out", required=True, metavar="TRACES.jsonl", help="the trace file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``rltops traces``: write the traces and say how many of each kind."""
    from rltops.errors import CommandLineError
    from rltops.learning.traces import write_traces
    from rltops.model import Literal
    from rltops.studies.traces import TraceTask, generate_traces

    is_pddl = bool(args.problems) or str(args.domain).lower().endswith(".pddl")
    tasks: list[TraceTask] = []
    if is_pddl:
        from rltops.lang.pddl import load_pddl

        if not args.problems:
            raise CommandLineError("a PDDL domain needs at least one PROBLEM file")
        if args.goal is not None:
            raise CommandLineError("--goal is for a .tops domain: a PDDL problem has its goal")
        for problem in args.problems:
            task = load_pddl(args.domain, problem)
            name = os.path.splitext(os.path.basename(problem))[0]
            goal = task.domain.goal(task.goal).condition
            tasks.append(TraceTask(name, task.domain, task.initial, goal))
    else:
        from rltops.lang import load
        from rltops.strips.grounding import reachable_domain

        domain = load(args.domain)
        if not domain.inits:
            raise CommandLineError(
                f"{args.domain}: no `init` declaration: traces start from one (add `init NAME = …`)"
            )
        goals = domain.goals
        goal_lits: tuple[Literal, ...] | None
        if args.goal is not None:
            goal_lits = domain.goal(args.goal).condition
        elif len(goals) == 1:
            goal_lits = goals[0].condition
        elif goals and args.kind != "walk":
            known = ", ".join(g.name for g in goals)
            raise CommandLineError(
                f"{args.domain} has several goals; choose one with --goal: {known}"
            )
        else:
            goal_lits = None
        for init in domain.inits:
            initial = frozenset(init.atoms)
            tasks.append(
                TraceTask(
                    init.name,
                    reachable_domain(domain, initial),
                    initial,
                    goal_lits,
                )
            )
    traces = generate_traces(tasks, args.n, args.seed, length=args.length, kind=args.kind)
    write_traces(args.out, tasks[0].domain.name, traces)
    steps = sum(len(t.actions) for t in traces)
    plans = sum(1 for t in traces if t.kind == "plan")
    print(
        f"{args.out}: {len(traces)} traces ({len(traces) - plans} walks, {plans} plans), "
        f"{steps} steps over {len(tasks)} problem{'s' if len(tasks) != 1 else ''}",
        file=sys.stderr,
    )
    return 0
