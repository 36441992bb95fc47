"""``rltops plan DOMAIN PROBLEM``: optimal breadth-first plans, valid heuristic plans, the CLI.

Every plan is checked by simulating it with STRIPS semantics (and, when
pyperplan is installed, with pyperplan's own reading of the PDDL files);
breadth-first plans are checked to be as short as a forward breadth-first
search finds.  Slow tasks are left to ``benchmarks/pddl.py``.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rltops.cli import main
from rltops.lang.pddl import PddlTask, load_pddl, plan_lines
from rltops.planning import Status, build_tree, prescribed_plan

from . import pyperplan_check
from .helpers import (
    FIXTURE_TASKS,
    fixture_paths,
    forward_bfs,
    need_shared,
    shared_paths,
    validate,
)

# shared tasks small enough for a test: (domain, task number)
SMALL_SHARED = [
    ("blocks", 1),
    ("blocks", 2),
    ("blocks", 3),
    ("blocks", 5),
    ("blocks", 8),
    ("gripper", 1),
    ("logistics", 6),
    *[("movie", n) for n in range(1, 9)],
]


def plan_of(task: PddlTask, **kw: object) -> list[str]:
    tree = build_tree(task.domain, task.goal, mode="lazy", initial=task.initial, **kw)  # type: ignore[arg-type]
    assert tree.result.status is Status.SOLVED, tree.result.message
    plan = prescribed_plan(tree, task.initial)
    validate(task, plan)
    return plan_lines(plan)


# pyperplan reads STRIPS with types only: no negative preconditions, equality or costs
PYPERPLAN_READS = {"blocks", "gripper", "logistics", "movie"}


def check_task(domain: Path, problem: Path, optimal: int | None = None) -> None:
    task = load_pddl(domain, problem)
    best = forward_bfs(task) if optimal is None else optimal
    bfs = plan_of(task, search="bfs", mutexes=True)
    assert len(bfs) == best
    assert len(plan_of(task, mutexes=True)) == best  # A*, the default
    # mutex pruning changes the tree, not the plan (checked where the unpruned tree is small)
    unpruned = build_tree(
        task.domain, task.goal, mode="lazy", initial=task.initial, max_nodes=5_000, search="bfs"
    )
    if unpruned.result.ok:
        assert plan_lines(prescribed_plan(unpruned, task.initial)) == bfs
    greedy = plan_of(task, search="heuristic", mutexes=True)
    assert len(greedy) >= best
    hmax = plan_of(task, search="heuristic", heuristic="max", mutexes=True)
    assert len(hmax) >= best
    if (
        domain.name.split("-")[0] not in PYPERPLAN_READS
        and domain.parent.name not in PYPERPLAN_READS
    ):
        return
    ground = pyperplan_check.ground(domain, problem)
    for plan in (bfs, greedy, hmax):
        assert pyperplan_check.simulate(ground, plan)
    assert pyperplan_check.optimal_length(ground) == best


@pytest.mark.parametrize(("domain", "problem"), FIXTURE_TASKS)
def test_fixture_tasks(domain: str, problem: str) -> None:
    check_task(*fixture_paths(domain, problem))


@pytest.mark.slow  # the IPC tasks: the fixtures cover the same ground in the quick loop
@pytest.mark.parametrize(("domain", "number"), SMALL_SHARED)
def test_small_shared_tasks(domain: str, number: int) -> None:
    need_shared()
    check_task(*shared_paths(domain, number))


def test_the_sussman_anomaly(capsys: pytest.CaptureFixture[str]) -> None:
    d, p = fixture_paths("blocks", "blocks-3")
    assert main(["plan", str(d), str(p)]) == 0
    out = capsys.readouterr().out.split("\n")
    assert out[:6] == [
        "(unstack c a)",
        "(put-down c)",
        "(pick-up b)",
        "(stack b c)",
        "(pick-up a)",
        "(stack a b)",
    ]
    assert out[6] == "; plan length 6, status solved: covered at depth 6 (+6 nodes)"
    assert re.fullmatch(
        r"; search astar \(LM-cut\), mode lazy: 7 nodes in the tree, \d+ explored, \d+ expansions, "
        r"\d+ pruned",
        out[7],
    )
    assert re.fullmatch(
        r"; grounding \d+\.\d{3} s \(\d+ ground TOPs\), planning \d+\.\d{3} s", out[8]
    )


def test_plan_out_and_render(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d, p = fixture_paths("gripper", "gripper-2")
    plan, dot = tmp_path / "plan.txt", tmp_path / "tree.dot"
    args = ["plan", str(d), str(p), "--search", "heuristic", "--plan-out", str(plan)]
    assert main([*args, "--render", str(dot)]) == 0
    lines = [x for x in capsys.readouterr().out.split("\n") if x.startswith("(")]
    assert (
        plan.read_text()
        == "".join(f"{x}\n" for x in lines) + f"; cost = {len(lines)} (unit cost)\n"
    )
    assert dot.read_text().startswith("digraph")


@pytest.mark.slow
def test_convert_output_plans_the_same(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    for domain, problem in FIXTURE_TASKS:
        d, p = fixture_paths(domain, problem)
        tops = tmp_path / f"{problem}.tops"
        assert main(["convert", str(d), str(p), "-o", str(tops)]) == 0
        assert main(["check", str(tops)]) == 0
        for extra in ([], ["--search", "heuristic"]):
            capsys.readouterr()
            plans = [tmp_path / "via_pddl.txt", tmp_path / "via_tops.txt"]
            assert main(["plan", str(d), str(p), *extra, "--plan-out", str(plans[0])]) == 0
            via_pddl = capsys.readouterr().out.split("\n")
            assert main(["plan", str(tops), "--init", *extra, "--plan-out", str(plans[1])]) == 0
            via_tops = capsys.readouterr().out.split("\n")
            # the same plan (printed in each file's own names) and the same search; only the
            # timings may differ
            assert plans[0].read_text() == plans[1].read_text()
            assert len(via_tops) == len(via_pddl)
            assert [x for x in via_tops[:-2] if x.startswith(";")] == [
                x for x in via_pddl[:-2] if x.startswith(";")
            ]


def test_convert_to_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    d, p = fixture_paths("movie", "movie-1")
    assert main(["convert", str(d), str(p)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# converted by rltops from movie-domain.pddl and movie-1.pddl\n")
    assert "top reset-counter pre true post counter-at-zero" in out
    assert "init movie-1 = true" in out  # counter-at-other-than-two-hours never changes
    assert "fact " in out and "counter-at-other-than-two-hours" in out


def test_limits_name_themselves(capsys: pytest.CaptureFixture[str]) -> None:
    d, p = fixture_paths("gripper", "gripper-3")
    assert main(["plan", str(d), str(p), "--max-nodes", "20"]) == 1
    err = capsys.readouterr().err
    assert "stopped at max_nodes=20" in err and "(status limit_reached)" in err
    assert main(["plan", str(d), str(p), "--timeout", "0.000001", "--no-mutexes"]) == 1
    err = capsys.readouterr().err  # the timeout holds from grounding on, as for a .tops file
    assert "grounding stopped at action 'move': the --timeout of 1e-06 s ran out" in err
    task = load_pddl(d, p)  # the search's own timeout, on a task already grounded
    tree = build_tree(task.domain, task.goal, mode="lazy", initial=task.initial, timeout=1e-6)
    assert tree.result.status is Status.TIMEOUT
    assert "stopped at timeout=1e-06s" in tree.result.message


def test_unsolvable_task(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d, _ = fixture_paths("blocks", "blocks-3")
    p = tmp_path / "p.pddl"
    p.write_text(
        "(define (problem stuck) (:domain blocks) (:objects a b - block)"
        " (:init (ontable a) (clear a) (ontable b) (clear b))"  # no hand: nothing moves
        " (:goal (on a b)))"
    )
    assert main(["plan", str(d), str(p)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("goal stuck (on(a,b)) is unreachable from ")


def test_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    d, p = fixture_paths("blocks", "blocks-3")  # a malformed command line: exit code 2
    assert main(["plan", str(d)]) == 2
    assert "give its problem too" in capsys.readouterr().err
    assert main(["plan", str(d), str(p), "--search", "heuristic", "--mode", "universal"]) == 2
    assert "lazy trees only" in capsys.readouterr().err
    assert main(["plan", str(d), str(p), "--from", "handempty"]) == 2
    assert "--from does not apply" in capsys.readouterr().err


def test_universal_mode_plans_too(capsys: pytest.CaptureFixture[str]) -> None:
    d, p = fixture_paths("blocks", "blocks-3")
    assert main(["plan", str(d), str(p), "--mode", "universal"]) == 0
    assert capsys.readouterr().out.startswith("(unstack c a)\n")
