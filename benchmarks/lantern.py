"""A world that does more than its domain says: the lantern, with its side effect undeclared and
declared (docs/contradictions.md).

``domains/lantern.tops`` leaves out that go01 (hall → yard) blows the lantern out;
``domains/lantern_fixed.tops`` says it (``effects not lit``), the clause the contradiction
report asks for.  Both learn the same world with plain RL-TOPs (C-Trace, ε = 0.1, the
default settings), ``--seeds`` seeds each, the same seeds for both domains.  Every ``--every``
trials the greedy policy is run from every trial start (each cell, the lantern dark but at
the fireplace).  The figures:

* the on-line steps over all trials, and the trials that hit the step cap;
* the trials until the greedy policy first reaches the goal from every trial start (a run
  that never does is counted apart);
* the share of trial starts the greedy policy reaches the goal from at the end, and the
  greedy path over the shortest path there;
* the contradictions the run's statistics give against its own domain.

Run:  ``.venv/bin/python benchmarks/lantern.py`` (20 seeds × 400 trials, about two minutes on
the compiled engine, most of it the undeclared domain's capped trials).
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rltops.envs import make_environment
from rltops.exec.executor import ExecutorConfig, PlanExecutor
from rltops.lang import load
from rltops.studies.contradictions import contradictions

ROOT = Path(__file__).resolve().parent.parent
DOMAINS = {
    "lantern (undeclared)": ROOT / "domains" / "lantern.tops",
    "lantern_fixed (declared)": ROOT / "domains" / "lantern_fixed.tops",
}
GOAL = "lit_cellar"
MOST = 0.95
"""The share of trial starts the second "trials until" figure asks for (chosen, not measured)."""


@dataclass
class Arm:
    """One domain's measurements, one entry per seed."""

    online: list[int] = field(default_factory=list)
    capped: list[int] = field(default_factory=list)
    to_all: list[int | None] = field(default_factory=list)
    """Trials until the greedy policy reached the goal from every trial start (None: never)."""
    to_most: list[int | None] = field(default_factory=list)
    """Trials until it reached the goal from at least :data:`MOST` of them (None: never)."""
    reach: list[float] = field(default_factory=list)
    """Share of trial starts the final greedy policy reaches the goal from."""
    ratio: list[float] = field(default_factory=list)
    """Final greedy path / shortest path, summed over the starts it reaches from."""
    reports: list[list[tuple[str, str, str]]] = field(default_factory=list)
    """Per seed, each contradiction's (TOP, kind, fix)."""


def measure(path: Path, seeds: int, trials: int, every: int, step_cap: int) -> Arm:
    """Learn ``path``'s domain ``seeds`` times; greedy checkpoints every ``every`` trials."""
    domain = load(path)
    out = Arm()
    for seed in range(seeds):
        env = make_environment(domain)
        config = ExecutorConfig(step_cap=step_cap)
        executor = PlanExecutor(domain, GOAL, env, config, rng=seed)
        goal = executor.goal.condition
        starts = list(env.start_states(goal))
        dist = np.asarray(executor.goal_distances(), dtype=np.int64)[starts]
        steps: list[int] = []
        capped = 0
        first: int | None = None
        most: int | None = None
        lengths = np.zeros(len(starts), dtype=np.int64)
        while len(steps) < trials:
            records = executor.trials(min(every, trials - len(steps)))
            steps += [r.steps for r in records]
            capped += sum(1 for r in records if r.capped)
            lengths = np.asarray(executor.greedy_lengths(starts), dtype=np.int64)
            if first is None and bool(np.all(lengths >= 0)):
                first = len(steps)
            if most is None and float(np.mean(lengths >= 0)) >= MOST:
                most = len(steps)
        ok = lengths >= 0
        out.online.append(sum(steps))
        out.capped.append(capped)
        out.to_all.append(first)
        out.to_most.append(most)
        out.reach.append(float(ok.mean()))
        out.ratio.append(float(lengths[ok].sum() / dist[ok].sum()) if ok.any() else float("nan"))
        found = contradictions(executor.statistics(), domain)
        out.reports.append([(c.top, c.kind, c.fix) for c in found])
    return out


def _ci(values: list[float] | list[int], places: int = 3) -> str:
    """Mean ± 95 % half-width (normal approximation over the seeds); ``places`` below 100."""
    clean = [v for v in values if v == v]  # drop NaN (no start reached)
    if not clean:
        return "—"
    m = statistics.fmean(clean)
    if m >= 100:
        places = 0
    if len(clean) < 2:
        return f"{m:,.{places}f}"
    half = 1.96 * statistics.stdev(clean) / len(clean) ** 0.5
    return f"{m:,.{places}f} ± {half:,.{places}f}"


def main(argv: list[str] | None = None) -> int:
    """Learn both domains and print their figures side by side."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20, help="learning runs per domain (default 20)")
    p.add_argument("--trials", type=int, default=400, help="trials per run (default 400)")
    p.add_argument("--every", type=int, default=10, help="trials between greedy checkpoints")
    p.add_argument("--step-cap", type=int, default=20_000, help="steps per trial at most")
    args = p.parse_args(argv)
    began = time.perf_counter()
    arms = {
        name: measure(path, args.seeds, args.trials, args.every, args.step_cap)
        for name, path in DOMAINS.items()
    }
    print(
        f"plain RL-TOPs (C-Trace, ε = 0.1), {args.seeds} seeds × {args.trials:,} trials, step "
        f"cap {args.step_cap:,}, greedy checkpoints every {args.every} trials; "
        "mean ± 95 % CI over seeds"
    )
    names = list(arms)
    print(f"| measure | {' | '.join(names)} |")
    print("| --- |" + " ---: |" * len(names))

    def row(label: str, cells: list[str]) -> None:
        print(f"| {label} | {' | '.join(cells)} |")

    row("on-line steps, all trials", [_ci(arms[n].online) for n in names])
    row(
        "trials that hit the step cap",
        [f"{statistics.fmean(arms[n].capped):,.2f} of {args.trials:,}" for n in names],
    )

    def first(values: list[int | None]) -> str:
        got = [t for t in values if t is not None]
        return f"{len(got)} of {len(values)} runs" + (
            f", after {_ci(got, 0)} trials" if got else ""
        )

    row(
        f"greedy reaches the goal from ≥ {MOST:.0%} of the trial starts",
        [first(arms[n].to_most) for n in names],
    )
    row("greedy reaches the goal from every trial start", [first(arms[n].to_all) for n in names])
    row(
        "trial starts greedy reaches the goal from, at the end", [_ci(arms[n].reach) for n in names]
    )
    row("greedy / shortest path there, at the end", [_ci(arms[n].ratio) for n in names])
    for n in names:
        runs = sum(1 for r in arms[n].reports if r)
        print(f"\n{n}: a contradiction in {runs} of {len(arms[n].reports)} runs")
        for top, kind, fix in sorted({c for r in arms[n].reports for c in r}):
            times = sum(1 for r in arms[n].reports if (top, kind, fix) in r)
            print(f"  {top}: {kind} in {times} run(s); fix: {fix}")
    print(f"\nwall time {time.perf_counter() - began:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
