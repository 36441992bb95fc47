"""``rltops plan FILE``: build the TR-tree for a goal and print, draw or follow it.

``rltops plan DOMAIN.pddl PROBLEM.pddl`` (or ``rltops plan FILE.tops --init``)
plans a *task* instead: the tree is grown lazily from the goal until it covers
the initial state, and the plan it prescribes is printed as PDDL
``(action arg …)`` lines followed by statistics.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rltops.cli.args import (
    add_ground_limit,
    add_setting_flags,
    given_settings,
    goal_name,
    natural,
    positive,
    seconds,
)
from rltops.errors import CommandLineError
from rltops.model import Domain, format_condition
from rltops.planning import (
    LimitReachedError,
    Mode,
    Status,
    TRTree,
    UnreachableGoalError,
    build_tree,
    prescribed_plan,
    state_from_literals,
)
from rltops.planning.regression import State
from rltops.planning.trtree import DEFAULT_HEURISTIC, HEURISTICS, SEARCHES
from rltops.render.dot import MAX_DRAWN_NODES

if TYPE_CHECKING:
    from rltops.lang.pddl import PddlTask
    from rltops.learning.top_stats import TopStatistics

DEFAULT_MAX_NODES = 100_000
DEFAULT_TASK_MAX_NODES = 2_000_000


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops plan`` and its options."""
    p = sub.add_parser(
        "plan",
        help="build the teleo-reactive tree for a goal (or plan a PDDL task)",
        description=(
            "Regress the goal through the domain's TOPs into a TR-tree (goal at the top) and "
            "print it; with --from, print the TOPs the tree executes from that state. "
            "Given a PDDL domain and problem (or a .tops file and --init), grow the tree "
            "lazily until it covers the initial state and print the plan as PDDL "
            "(action arg ...) lines with statistics."
        ),
    )
    p.add_argument("file", metavar="FILE", help=".tops domain file, or a PDDL domain file")
    p.add_argument(
        "problem", metavar="PROBLEM", nargs="?", help="PDDL problem file (with a PDDL domain)"
    )
    p.add_argument("--goal", metavar="NAME", help="goal to plan for (default: the only goal)")
    p.add_argument(
        "--from",
        dest="start",
        metavar="STATE",
        help='a state as a condition, e.g. "room(0)"; prints the TOP sequence from it',
    )
    p.add_argument(
        "--init",
        nargs="?",
        const="",
        metavar="NAME",
        help="plan the task from the file's `init NAME` (NAME may be left out when there is one)",
    )
    p.add_argument(
        "--mode",
        choices=("universal", "lazy"),
        default=None,
        help="universal: the whole tree; lazy: only what covers --from "
        "(default: universal, lazy for a task)",
    )
    p.add_argument(
        "--search",
        choices=SEARCHES,
        default=None,
        help="astar: A* on the TOPs' costs, cheapest plans; bfs: breadth-first, shortest "
        "plans; gbfs (or its old name heuristic): greedy best-first, fast, not optimal "
        "(default: astar for a task or a lazy tree with --from, bfs otherwise)",
    )
    p.add_argument(
        "--heuristic",
        choices=HEURISTICS,
        default=None,
        help="the estimate from the start: lmcut (LM-cut), max (h_max), h2 (h²) never "
        "overestimate; add (h_add), ff (FF's relaxed plans) guide greedy search best "
        "(default: lmcut for astar, ff for gbfs, add for heuristic)",
    )
    p.add_argument(
        "--compare",
        action="store_true",
        help="for a task planned by gbfs or bfs, also plan it with astar and print both "
        "plans' lengths and costs",
    )
    p.add_argument(
        "--mutexes",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="drop conditions no state reachable from the start holds (h² mutexes; "
        "default: on for a task, off otherwise)",
    )
    p.add_argument(
        "--timeout",
        type=seconds,
        default=None,
        metavar="S",
        help="stop grounding, planning, and --render's Graphviz, each after S seconds",
    )
    p.add_argument(
        "--max-nodes",
        type=positive,
        default=None,
        metavar="N",
        help=f"stop after N nodes (default: {DEFAULT_MAX_NODES:,}; "
        f"{DEFAULT_TASK_MAX_NODES:,} for a task)",
    )
    p.add_argument(
        "--max-depth", type=natural, default=None, metavar="N", help="do not grow below depth N"
    )
    p.add_argument(
        "--format",
        choices=("text", "dot", "json"),
        default="text",
        help="what to print on stdout (default: text)",
    )
    p.add_argument(
        "--render",
        metavar="OUT",
        help="also draw the tree to OUT (.svg, .png, .pdf need Graphviz; .dot is text)",
    )
    p.add_argument(
        "--render-max-nodes",
        type=positive,
        default=None,
        metavar="N",
        help="draw (.svg, .png, .pdf) a tree of at most N nodes (default: "
        f"{MAX_DRAWN_NODES:,}; Graphviz's layout time grows faster than the nodes)",
    )
    p.add_argument(
        "--plan-out",
        metavar="FILE",
        help="also write a task's plan to FILE, one (action arg ...) per line",
    )
    p.add_argument(
        "--stats",
        metavar="RUN_DIR",
        help="execution statistics (a run, results or library folder, or a top_stats.json): "
        "show each node's TOP's success rate and mean duration in the text and the picture",
    )
    add_setting_flags(p, "planning", "PLANNING")
    add_ground_limit(p)
    p.set_defaults(func=run)


def _drawing(args: argparse.Namespace) -> dict[str, Any]:
    """How ``--render`` may draw: ``dot`` stopped after ``--timeout`` (it gets its own S
    seconds, as grounding and planning do), within ``--render-max-nodes`` nodes."""
    return {
        "timeout": args.timeout,
        "max_nodes": args.render_max_nodes or MAX_DRAWN_NODES,
    }


def _state(domain: Domain, text: str) -> State:
    from rltops.lang import parse_condition

    return state_from_literals(parse_condition(text, domain, "--from"), domain)


def _is_task(args: argparse.Namespace) -> bool:
    if args.problem is not None or str(args.file).lower().endswith(".pddl"):
        return True
    return args.init is not None


def _json(
    tree: TRTree,
    start: State | None,
    plan: list[str] | None,
    stats: Mapping[str, TopStatistics] | None = None,
) -> str:
    nodes: list[dict[str, Any]] = []
    for n in tree.nodes():
        top = tree.top(n)
        node: dict[str, Any] = {
            "id": n,
            "depth": tree.depth(n),
            "cost": tree.cost(n),
            "condition": [str(lit) for lit in sorted(tree.condition(n))],
            "parent": tree.parent(n),
            "top": top.name if top is not None else None,
        }
        if stats is not None and top is not None:
            seen = stats.get(top.name)
            node["success_rate"] = None if seen is None else seen.success_rate
            node["mean_duration"] = None if seen is None else seen.mean_duration
            node["attempts"] = 0 if seen is None else seen.attempts
        nodes.append(node)
    doc: dict[str, Any] = {
        "domain": tree.domain.name,
        "goal": tree.goal_name,
        "goal_condition": [str(lit) for lit in sorted(tree.goal)],
        "mode": tree.mode,
        "status": tree.result.status.value,
        "message": tree.result.message,
        "complete": not tree.limit_reached,
        "stats": tree.result.stats.as_dict(),
        "nodes": nodes,
    }
    if tree.costs is not None:
        doc["costs"] = dict(sorted(tree.costs.items()))
    if start is not None:
        act = tree.active(start)
        doc["from"] = sorted(str(a) for a in start)
        doc["active"] = act.node
        doc["plan"] = plan
    return json.dumps(doc, indent=2, ensure_ascii=False) + "\n"


def run(args: argparse.Namespace) -> int:
    """``rltops plan``: build and print the TR-tree of a goal, or plan a PDDL task."""
    from rltops.lang import load
    from rltops.render import FORMATS

    if args.render and Path(args.render).suffix.lower().lstrip(".") not in FORMATS:
        raise CommandLineError(
            f"cannot render to {args.render}: use a .dot, .svg, .png or .pdf file name"
        )
    from rltops.fileio import writable_file

    for option, target in (("--render", args.render), ("--plan-out", args.plan_out)):
        if target:
            writable_file(target, option)  # before any work: an unwritable place is one line
    from rltops.exec.settings import PLANNING, LearntCost

    planning = {s.name: s.default for s in PLANNING} | given_settings(args, PLANNING)
    learnt_cost: str = planning["learnt_cost"]
    if learnt_cost != LearntCost.DECLARED and args.stats is None:
        raise CommandLineError(
            f"--learnt-cost {learnt_cost} prices the TOPs from execution statistics: "
            "give --stats RUN_DIR"
        )
    if _is_task(args):
        if args.stats is not None:
            raise CommandLineError(
                "--stats and --learnt-cost apply to a .tops domain's tree, not to a task"
            )
        return _run_task(args)
    if args.plan_out:
        raise CommandLineError("--plan-out writes a task's plan: give a PDDL problem or --init")
    domain = load(args.file, max_ground_tops=args.max_ground_tops, timeout=args.timeout)
    for warning in domain.warnings:  # path:line:col: warning: …, as `check` shows them
        print(warning.render(), file=sys.stderr)
    goal = goal_name(domain, args.goal)
    start = _state(domain, args.start) if args.start is not None else None
    mode: Mode = args.mode or "universal"
    if start is None and (
        args.search in ("heuristic", "gbfs")
        or args.mutexes
        or args.heuristic not in (None, "blind")
    ):
        raise CommandLineError(
            f"--search {args.search or 'astar'}, --heuristic and --mutexes need a start state: "
            "give --from"
        )
    if args.search in ("heuristic", "gbfs") and mode != "lazy":
        raise CommandLineError(f"--search {args.search} grows lazy trees only: add --mode lazy")
    if args.compare:
        raise CommandLineError("--compare applies to tasks: give a PDDL problem or --init")
    stats = None
    costs = None
    if args.stats is not None:
        from rltops.learning.costs import learnt_costs
        from rltops.learning.top_stats import load_statistics

        stats = load_statistics(args.stats)
        if learnt_cost != LearntCost.DECLARED:
            if args.search == "bfs":
                raise CommandLineError(
                    "--search bfs ignores the TOPs' costs: learnt costs need --search astar "
                    "(the default with --learnt-cost)"
                )
            costs = learnt_costs(domain.tops, stats, learnt_cost)
    tree = build_tree(
        domain,
        goal,
        costs=costs,
        mode=mode,
        initial=start,
        max_nodes=args.max_nodes or DEFAULT_MAX_NODES,
        max_depth=args.max_depth,
        search=args.search,
        heuristic=args.heuristic,
        timeout=args.timeout,
        mutexes=bool(args.mutexes),
    )
    for note in tree.notes:
        print(f"rltops: note: {note}", file=sys.stderr)
    result = tree.result
    if result.status is Status.UNREACHABLE:
        raise UnreachableGoalError(result.message, result.unachieved)
    if result.status is Status.TIMEOUT:
        raise LimitReachedError(result.message + "; raise --timeout")
    if result.status is Status.LIMIT_REACHED and start is not None:
        raise LimitReachedError(result.message + "; raise --max-nodes / --max-depth")
    if tree.limit_reached:
        print(
            f"rltops: warning: the tree is incomplete: {result.message}"
            if result.status is Status.LIMIT_REACHED
            else "rltops: warning: the tree is incomplete (a node or depth limit stopped it)",
            file=sys.stderr,
        )

    plan: list[str] | None = None
    highlight: int | None = None
    if start is not None:
        plan = [t.name for t in prescribed_plan(tree, start, domain)]
        highlight = tree.active(start).node
        if not plan:
            where = format_condition(tree.goal)
            print(f"rltops: the goal {goal} ({where}) already holds", file=sys.stderr)

    if args.format == "json":
        out = _json(tree, start, plan, stats)
    elif args.format == "dot":
        from rltops.render import to_dot

        out = to_dot(tree, highlight=highlight, stats=stats)
    elif plan is not None:
        out = "".join(f"{name}\n" for name in plan)
    else:
        from rltops.render import render_text

        out = render_text(tree, stats=stats)
        if stats is not None and costs is not None:
            out += _cost_lines(domain, stats, costs, learnt_cost)

    if args.render:
        from rltops.render import save

        save(tree, args.render, highlight=highlight, stats=stats, **_drawing(args))
    sys.stdout.write(out)
    return 0


_COST_READING = {
    "duration": "mean steps of its successful executions",
    "failure": "-log of its success rate, (s + 1) / (s + f + 2)",
}


def _cost_lines(
    domain: Domain, stats: Mapping[str, TopStatistics], costs: Mapping[str, float], kind: str
) -> str:
    """The learnt cost of each ground TOP, one per line, its fallback marked (docs/models.md)."""
    lines = [f"learnt costs ({kind}: {_COST_READING[kind]}):"]
    width = max((len(t.name) for t in domain.tops), default=0)
    for top in domain.tops:
        seen = stats.get(top.name)
        evidence = seen is not None and (seen.successes if kind == "duration" else seen.decided)
        note = "" if evidence else "  (no evidence: fallback)"
        lines.append(f"  {top.name:<{width}}  {costs[top.name]:.3f}{note}")
    return "".join(f"{line}\n" for line in lines)


def _is_pddl_task(args: argparse.Namespace) -> bool:
    """Whether the task comes from PDDL files (else from a ``.tops`` file and ``--init``)."""
    return args.problem is not None or str(args.file).lower().endswith(".pddl")


def _load_task(args: argparse.Namespace) -> PddlTask:
    from rltops.lang import load
    from rltops.lang.pddl import load_pddl, task_from_domain

    if args.start is not None:
        raise CommandLineError("a task starts from its initial state: --from does not apply")
    if _is_pddl_task(args):
        if args.problem is None:
            raise CommandLineError(
                f"{args.file} is a PDDL domain: give its problem too "
                "(rltops plan DOMAIN.pddl PROBLEM.pddl)"
            )
        if args.init is not None or args.goal is not None:
            raise CommandLineError(
                "--init and --goal apply to .tops files; a PDDL problem has one of each"
            )
        return load_pddl(
            args.file, args.problem, max_ground_tops=args.max_ground_tops, timeout=args.timeout
        )
    began = time.perf_counter()
    domain = load(args.file, max_ground_tops=args.max_ground_tops, timeout=args.timeout)
    loaded = time.perf_counter() - began
    task = task_from_domain(domain, args.goal, args.init or None)
    from dataclasses import replace

    return replace(task, parse_seconds=loaded)


_HEURISTIC_NAMES = {
    "lmcut": "LM-cut",
    "max": "h_max",
    "h2": "h²",
    "add": "h_add",
    "ff": "h_FF",
    "blind": "blind",
}


def _run_task(args: argparse.Namespace) -> int:
    """Plan a task: lazily from its goal until its initial state is covered."""
    from rltops.lang.pddl import has_costs, plan_lines

    task = _load_task(args)
    mode: Mode = args.mode or "lazy"
    search = args.search or ("astar" if mode == "lazy" else "bfs")
    if search in ("heuristic", "gbfs") and mode != "lazy":
        raise CommandLineError(f"--search {search} grows lazy trees only: drop --mode universal")
    heuristic = args.heuristic or DEFAULT_HEURISTIC[search]
    if mode == "universal" and search == "astar":
        heuristic = args.heuristic or "blind"

    def plan_with(search: str, heuristic: str) -> tuple[TRTree, float]:
        began = time.perf_counter()
        tree = build_tree(
            task.domain,
            task.goal,
            mode=mode,
            initial=task.initial,
            max_nodes=args.max_nodes or DEFAULT_TASK_MAX_NODES,
            max_depth=args.max_depth,
            search=search,  # type: ignore[arg-type]
            heuristic=heuristic,  # type: ignore[arg-type]
            timeout=args.timeout,
            mutexes=args.mutexes is not False,
        )
        return tree, time.perf_counter() - began

    tree, planning = plan_with(search, heuristic)
    for note in tree.notes:
        print(f"rltops: note: {note}", file=sys.stderr)
    result = tree.result
    if result.status is Status.UNREACHABLE:
        raise UnreachableGoalError(result.message, result.unachieved)
    if result.status in (Status.LIMIT_REACHED, Status.TIMEOUT):
        hint = "raise --timeout" if result.status is Status.TIMEOUT else "raise --max-nodes"
        raise LimitReachedError(
            f"{result.message} (status {result.status.value}); {hint}, or try --search gbfs"
        )
    plan = prescribed_plan(tree, task.initial, task.domain)
    lines = plan_lines(plan)  # --plan-out's lines: PDDL, for a plan validator
    shown = lines if _is_pddl_task(args) else [top.name for top in plan]  # the file's own names
    stats = result.stats
    costs = has_costs(task.domain)
    total = sum(t.cost for t in plan)
    out = [*shown]
    cost_text = f", cost {total}" if costs else ""
    out.append(
        f"; plan length {len(plan)}{cost_text}, status {result.status.value}: {result.message}"
    )
    out.append(
        f"; search {search}"
        + (f" ({_HEURISTIC_NAMES[heuristic]})" if heuristic != "blind" else "")
        + f", mode {mode}: {stats.nodes} nodes in the tree, {stats.explored} explored, "
        f"{stats.expansions} expansions, {tree.pruned} pruned"
    )
    out.append(
        f"; grounding {task.parse_seconds + task.ground_seconds:.3f} s "
        f"({len(task.domain.tops)} ground TOPs), planning {planning:.3f} s"
    )
    if args.compare and search != "astar":
        optimal = DEFAULT_HEURISTIC["astar"]
        best, seconds = plan_with("astar", optimal)
        name = _HEURISTIC_NAMES[optimal]
        if best.result.ok:
            other = prescribed_plan(best, task.initial, task.domain)
            out.append(
                f"; astar ({name}): plan length {len(other)}"
                + (f", cost {sum(t.cost for t in other)}" if costs else "")
                + f" (this plan: {len(plan)}{cost_text}), planning {seconds:.3f} s"
            )
        else:
            out.append(f"; astar ({name}): {best.result.status.value}: {best.result.message}")
    if args.format == "json":
        sys.stdout.write(_json(tree, task.initial, [t.name for t in plan]))
    elif args.format == "dot":
        from rltops.render import to_dot

        sys.stdout.write(to_dot(tree, highlight=tree.active(task.initial).node))
    else:
        sys.stdout.write("".join(f"{line}\n" for line in out))
    if args.plan_out:
        from rltops.fileio import atomic_write_text

        kind = "general cost" if costs else "unit cost"
        body = "".join(f"{line}\n" for line in lines) + f"; cost = {total} ({kind})\n"
        atomic_write_text(args.plan_out, body)
    if args.render:
        from rltops.render import save

        save(tree, args.render, highlight=tree.active(task.initial).node, **_drawing(args))
    return 0
