"""The shipped world that does more than its domain says: ``domains/lantern.tops`` leaves out
that crossing the yard (go01) blows the lantern out.  Learning reports it at go01's line with
the fixing clause, ``domains/lantern_fixed.tops`` (the clause added) gives no report, and the
fixed domain learns with far fewer steps (seeded, a short step cap; benchmarks/lantern.py
measures it at the defaults)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rltops
from rltops.cli import main
from rltops.envs import make_environment
from rltops.exec.executor import ExecutorConfig, PlanExecutor
from rltops.model import Atom
from rltops.planning import build_tree
from rltops.studies.contradictions import contradictions

ROOT = Path(__file__).resolve().parents[2]
FLAWED = ROOT / "domains" / "lantern.tops"
FIXED = ROOT / "domains" / "lantern_fixed.tops"
GOAL = "lit_cellar"
FIX = "top go01 pre room(0) post room(1) effects not lit"
TRIALS = 40
CAP = 2_000


def _learn(path: Path, seed: int) -> tuple[rltops.Domain, PlanExecutor, list[int]]:
    domain = rltops.load(path)
    executor = PlanExecutor(
        domain, GOAL, make_environment(domain), ExecutorConfig(step_cap=CAP), rng=seed
    )
    steps = [r.steps for r in executor.trials(TRIALS)]
    return domain, executor, steps


def _greedy_reach(executor: PlanExecutor) -> float:
    """The share of trial starts (the lantern dark but at the fireplace) greedy reaches it from."""
    env = executor.env
    starts = list(env.start_states(executor.goal.condition))  # type: ignore[attr-defined]
    return float(np.mean(np.asarray(executor.greedy_lengths(starts)) >= 0))


def test_the_two_trees_differ_only_where_the_lantern_crosses_the_yard() -> None:
    flawed = build_tree(rltops.load(FLAWED), GOAL)
    fixed = build_tree(rltops.load(FIXED), GOAL)
    start = {Atom("room", ("0",)), Atom("lit")}
    assert flawed.active(start).top.name == "go01"  # type: ignore[union-attr]
    assert fixed.active(start).top.name == "go03"  # type: ignore[union-attr]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_report_names_go01_and_the_fixed_domain_learns_faster(seed: int) -> None:
    domain, flawed, flawed_steps = _learn(FLAWED, seed)
    found = contradictions(flawed.statistics(), domain)
    assert [(c.top, c.kind, c.fix) for c in found] == [("go01", "side-effect", FIX)]
    (c,) = found
    assert c.evidence == c.out_of >= 5
    assert c.message == (
        f"TOP go01: undeclared side effect: not lit after {c.evidence} of {c.out_of} "
        "successful executions"
    )
    assert c.span is not None and (c.span.path, c.span.line) == (str(FLAWED), 23)

    fixed_domain, fixed, fixed_steps = _learn(FIXED, seed)
    assert contradictions(fixed.statistics(), fixed_domain) == []
    # the undeclared domain loops (light, cross the yard, back) until the cap nearly always;
    # the fixed one takes the long way round.  Measured over seeds 0-9 at these sizes: 10.0 to
    # 14.9 × fewer steps, greedy reach 0.88 to 0.995 of the starts against 0 (the margins
    # below are half of the least ratio, and 0.8 and 0.1)
    assert sum(1 for s in flawed_steps if s == CAP) >= TRIALS - 3
    assert all(s < CAP for s in fixed_steps[TRIALS // 2 :])
    assert 5 * sum(fixed_steps) < sum(flawed_steps)
    assert _greedy_reach(fixed) >= 0.8 > 0.1 >= _greedy_reach(flawed)


def test_learn_prints_the_report_at_the_tops_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    args = ["--runs", "1", "--trials", "10", "--step-cap", "300", "--no-eval"]
    assert main(["learn", str(FLAWED), *args, "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "1 contradiction(s) between the executions and the domain:" in out
    assert f"{FLAWED}:23:5: warning: TOP go01: undeclared side effect: not lit after" in out
    assert f"{FLAWED}:23:5: note: fix: {FIX}" in out
    assert main(["learn", str(FIXED), *args, "--out", str(tmp_path / "b")]) == 0
    assert "contradiction" not in capsys.readouterr().out
    assert main(["check", str(FIXED), "--against", str(tmp_path / "a")]) == 0
    assert "no contradiction with" in capsys.readouterr().out
