"""Learnt costs change the TR-tree's branch, and the new branch saves steps (docs/models.md).

``domains/two_routes.tops``: from room 0 the goal, room 3, is reached through room 1 (go01,
go13) or room 2 (go02, go23).  The declared costs are all 1, so the two branches tie and the
tree keeps the first TOP's, go01; from most of room 0 the route through room 2 is shorter.

1. **Statistics.** One learning run with TRQ (``--trq``: its plan values try both of room 0's
   TOPs, so every TOP is executed; plain RL-TOPs never runs go02) records each TOP's executions
   (``Executor.statistics()``, what ``rltops learn --out`` writes as ``top_stats.json``).
2. **Replanning.** ``rltops.plan(..., stats=..., learnt_cost=K)`` prices each TOP by its mean
   duration (``duration``) or ``−log`` of its smoothed success rate (``failure``): A* keeps
   the cheaper branch for room 0.
3. **Measurement.** Plain RL-TOPs (no TRQ) learns under the declared tree and under the learnt
   one, ``--seeds`` seeds each (seeds other than the statistics run's): the steps of the
   on-line learning trials, and the greedy path length from every state outside the goal
   and from the room-0 states alone (where the trees differ), against the shortest.

Run:  ``.venv/bin/python benchmarks/learnt_costs.py`` (about a minute on the compiled engine;
``--out DIR`` keeps ``top_stats.json`` and the two trees' pictures).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rltops.envs import make_environment
from rltops.exec.executor import ExecutorConfig, PlanExecutor
from rltops.lang import load
from rltops.learning.costs import learnt_costs
from rltops.learning.top_stats import StatisticsTable
from rltops.model import Atom
from rltops.planning import TRTree, build_tree
from rltops.render import render_text, save
from rltops.studies.plans import plan

ROOT = Path(__file__).resolve().parent.parent
DOMAIN = ROOT / "domains" / "two_routes.tops"
GOAL = "room3"
STATS_SEED = 1000
"""The statistics run's seed: apart from the measured seeds (0, 1, …)."""


@dataclass(frozen=True)
class Arm:
    """One tree's measurements over the seeds."""

    online: list[int]
    """Steps of all learning trials, per seed."""
    last: list[float]
    """Mean steps of the last 200 learning trials, per seed."""
    greedy: list[float]
    """Summed greedy lengths / shortest distances over every start outside the goal whose
    greedy path reaches it, per seed."""
    greedy_room0: list[float]
    """The same over the room-0 starts only."""
    steps_room0: list[float]
    """Mean greedy steps from the room-0 starts, per seed."""
    unreached: list[int]
    """Starts whose greedy path did not reach the goal (left out of the means), per seed."""


def statistics_run(trials: int, seed: int = STATS_SEED) -> StatisticsTable:
    """The statistics of one TRQ learning run on the declared tree."""
    domain = load(DOMAIN)
    executor = PlanExecutor(
        domain, GOAL, make_environment(domain), ExecutorConfig(trq=True), rng=seed
    )
    executor.trials(trials)
    return executor.statistics()


def measure(tree_of: object, seeds: int, trials: int) -> Arm:
    """Plain RL-TOPs under the trees ``tree_of()`` builds, one fresh tree per seed."""
    assert callable(tree_of)
    domain = load(DOMAIN)
    room0 = Atom("room", ("0",))
    out = Arm([], [], [], [], [], [])
    for seed in range(seeds):
        env = make_environment(domain)
        tree: TRTree = tree_of()
        executor = PlanExecutor(domain, GOAL, env, ExecutorConfig(), rng=seed, tree=tree)
        records = executor.trials(trials)
        steps = [r.steps for r in records]
        out.online.append(sum(steps))
        out.last.append(float(np.mean(steps[-200:])))
        dist = np.asarray(executor.goal_distances(), dtype=np.int64)
        starts = np.flatnonzero(dist > 0)
        lengths = np.asarray(executor.greedy_lengths(starts.tolist()), dtype=np.int64)
        ok = lengths >= 0  # a greedy path that loops is cut and counted apart
        out.unreached.append(int(np.count_nonzero(~ok)))
        out.greedy.append(float(lengths[ok].sum() / dist[starts][ok].sum()))
        in0 = np.array([room0 in env.state_atoms(int(s)) for s in starts]) & ok
        out.greedy_room0.append(float(lengths[in0].sum() / dist[starts][in0].sum()))
        out.steps_room0.append(float(lengths[in0].mean()))
    return out


def _ci(values: list[float] | list[int]) -> str:
    """Mean ± 95 % half-width (normal approximation over the seeds)."""
    m = statistics.fmean(values)
    if len(values) < 2:
        return f"{m:,.3f}"
    half = 1.96 * statistics.stdev(values) / len(values) ** 0.5
    return f"{m:,.3f} ± {half:,.3f}" if m < 100 else f"{m:,.0f} ± {half:,.0f}"


def main(argv: list[str] | None = None) -> int:
    """Run the three steps and print the two trees' figures side by side."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=10, help="learning runs per tree (default 10)")
    p.add_argument("--trials", type=int, default=2000, help="learning trials per run")
    p.add_argument("--stats-trials", type=int, default=2000, help="the statistics run's trials")
    p.add_argument(
        "--stats-seed", type=int, default=STATS_SEED, help=f"its seed (default {STATS_SEED})"
    )
    p.add_argument(
        "--learnt-cost", choices=("duration", "failure"), default="duration", help="the costs"
    )
    p.add_argument("--out", type=Path, help="write top_stats.json and the trees' pictures here")
    args = p.parse_args(argv)
    began = time.perf_counter()
    domain = load(DOMAIN)
    table = statistics_run(args.stats_trials, args.stats_seed)
    costs = learnt_costs(domain.tops, table, args.learnt_cost)
    print(f"statistics: one TRQ run, {args.stats_trials:,} trials, seed {args.stats_seed}")
    for name, s in table.items():
        print(
            f"  {name}: {s.attempts} executions, success {s.success_rate:.3f}, "
            f"mean {s.mean_duration:.2f} steps -> cost {costs[name]:.3f} ({args.learnt_cost})"
        )

    def declared() -> TRTree:
        return build_tree(domain, GOAL)

    def learnt() -> TRTree:
        return plan(domain, GOAL, stats=table, learnt_cost=args.learnt_cost)

    for label, tree in (("declared costs", declared()), (f"learnt ({args.learnt_cost})", learnt())):
        print(f"\nTR-tree, {label}:")
        sys.stdout.write(render_text(tree, stats=table))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        table.save(args.out / "top_stats.json")
        save(declared(), args.out / "two_routes_declared.svg", stats=table)
        save(learnt(), args.out / f"two_routes_{args.learnt_cost}.svg", stats=table)

    arms = {
        "declared": measure(declared, args.seeds, args.trials),
        args.learnt_cost: measure(learnt, args.seeds, args.trials),
    }
    print(
        f"\nplain RL-TOPs (C-Trace, ε = 0.1), {args.seeds} seeds × {args.trials:,} trials; "
        "mean ± 95 % CI over seeds"
    )
    rows = (
        ("on-line steps, all trials", "online"),
        ("on-line steps per trial, last 200", "last"),
        ("greedy / shortest, every start", "greedy"),
        ("greedy / shortest, room-0 starts", "greedy_room0"),
        ("greedy steps from room 0", "steps_room0"),
        ("starts whose greedy path fails", "unreached"),
    )
    names = list(arms)
    print(f"| measure | {' | '.join(f'{n} tree' for n in names)} |")
    print("| --- |" + " ---: |" * len(names))
    for label, key in rows:
        cells = [_ci(getattr(arms[n], key)) for n in names]
        print(f"| {label} | {' | '.join(cells)} |")
    a, b = (arms[n] for n in names)
    saved = [x - y for x, y in zip(a.steps_room0, b.steps_room0, strict=True)]
    online = [x - y for x, y in zip(a.online, b.online, strict=True)]
    print(f"\nsteps saved per greedy episode from room 0 (paired by seed): {_ci(saved)}")
    print(f"on-line steps saved over the {args.trials:,} trials (paired): {_ci(online)}")
    print(f"wall time {time.perf_counter() - began:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
