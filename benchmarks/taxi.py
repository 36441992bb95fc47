"""RL-TOPs against monolithic learners on Gymnasium's Taxi (Dietterich's taxi domain).

    python benchmarks/taxi.py [--runs 20] [--episodes 2000] [--jobs N] [--out out/taxi]

Every configuration learns the goal ``delivered`` of ``domains/taxi.tops`` (the
"fetch/carry" ones: of a variant whose ``goto`` is split by context) on
Taxi's own dynamics (``environment gymnasium(id = "Taxi-v4", …)``) from
Taxi's own start distribution, with the reward-free success signal only: the
RL-TOPs schema for the modular learners, +1 on delivery for the monolithic
ones; Taxi's −1/−10/+20 rewards are never seen.  After learning, each run's
greedy policy (ε = 0, ties at random) is followed from each of Taxi's 300
start states and compared with the BFS optimum over its 500 states.

Writes to ``--out``: ``episodes.csv`` (config, run, episode, steps, capped),
``summary.csv`` (one row per configuration), ``summary.md`` (the table of
``docs/taxi.md``) and ``cumulative.png`` (mean cumulative primitive steps
against episode, with matplotlib).  Not run in CI: 20 × 2,000 episodes of ten
configurations take about a minute on two cores (the compiled engine; ten minutes before it).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rltops  # noqa: E402
from rltops.envs import make_environment  # noqa: E402
from rltops.exec import ExecutorConfig, PlanExecutor  # noqa: E402
from rltops.gym import TabularGymnasiumEnv  # noqa: E402
from rltops.learning import QLibrary  # noqa: E402
from rltops.model import Domain  # noqa: E402
from rltops.studies import LearningResult, learn  # noqa: E402

CUT_TIES = (("coin", False), ("cut_ties", True))
ARGMAX10 = (("coin", False), ("max_segment", 10))
"""The default before the coin rule: segments cut outside the argmax, bounded at 10."""
GOTO = "top goto(s: Site)\n    pre  true\n    post taxi_at(s)\n"
GOTO_SEES = GOTO + "    sees taxi_row, taxi_col\n"
"""The abstraction variant: goto(s) sees the taxi's cell only (25 states, as MAXQ's Navigate)."""
PICKUP = "    effects not waiting(s)\n"
DROPOFF = "    effects not in_taxi\n"
CELL = "    sees    taxi_row, taxi_col\n"
"""The variant where every TOP sees the taxi's cell only (pick-up and drop-off need no more:
their pre-images fix the passenger and the destination)."""
FETCH_CARRY = (
    "top fetch(s: Site)\n    pre  waiting(s)\n    post taxi_at(s)\n"
    "top carry(d: Site)\n    pre  in_taxi and destination(d)\n    post taxi_at(d)\n"
)
"""The variant domain: goto split by context, so that its pre-images keep the passenger's place."""
CONFIGS: dict[str, ExecutorConfig] = {
    "RL-TOPs, C-Trace": ExecutorConfig(),
    "RL-TOPs, C-Trace, goto sees the taxi's cell": ExecutorConfig(),
    "RL-TOPs, C-Trace, goto sees the taxi's cell, concurrent": ExecutorConfig(concurrent=True),
    "RL-TOPs, Q-learning, goto sees the taxi's cell": ExecutorConfig(learner="q"),
    "RL-TOPs, Q-learning, goto sees the taxi's cell, concurrent": ExecutorConfig(
        learner="q", concurrent=True
    ),
    "RL-TOPs, C-Trace, every TOP sees the taxi's cell": ExecutorConfig(),
    "RL-TOPs, Q-learning, every TOP sees the taxi's cell": ExecutorConfig(learner="q"),
    "RL-TOPs, C-Trace argmax max_segment=10 (the earlier default)": ExecutorConfig(
        learner_params=ARGMAX10
    ),
    "RL-TOPs, C-Trace, concurrent": ExecutorConfig(concurrent=True),
    "RL-TOPs, C-Trace cut_ties": ExecutorConfig(learner_params=CUT_TIES),
    "RL-TOPs, C-Trace cut_ties, concurrent": ExecutorConfig(
        concurrent=True, learner_params=CUT_TIES
    ),
    "RL-TOPs, Q-learning": ExecutorConfig(learner="q"),
    "RL-TOPs, Q-learning, concurrent": ExecutorConfig(learner="q", concurrent=True),
    "monolithic, Q-learning": ExecutorConfig(monolithic=True, learner="q"),
    "monolithic, C-Trace": ExecutorConfig(monolithic=True),
    "RL-TOPs fetch/carry, C-Trace": ExecutorConfig(),
    "RL-TOPs fetch/carry, C-Trace, concurrent": ExecutorConfig(concurrent=True),
}


def load_domain(name: str) -> Domain:
    """``domains/taxi.tops``, or its fetch/carry variant for configurations that say so."""
    text = (ROOT / "domains" / "taxi.tops").read_text(encoding="utf-8")
    if "fetch/carry" in name:
        assert GOTO in text
        text = text.replace(GOTO, FETCH_CARRY)
    elif "every TOP sees" in name:
        assert GOTO in text and PICKUP in text and DROPOFF in text
        text = text.replace(GOTO, GOTO_SEES).replace(PICKUP, PICKUP + CELL)
        text = text.replace(DROPOFF, DROPOFF + CELL)
    elif "sees" in name:
        assert GOTO in text
        text = text.replace(GOTO, GOTO_SEES)
    return rltops.loads(text, name=str(ROOT / "domains" / "taxi.tops"))


@dataclass(frozen=True)
class Greedy:
    delivered: int
    starts: int
    mean_steps: float
    """Mean greedy path length over the starts it delivered from."""
    mean_optimal: float
    """Mean BFS distance over the same starts."""


def optimum(env: TabularGymnasiumEnv, domain: Domain) -> tuple[list[int], list[int]]:
    """Taxi's start states and the BFS distance from every state to a delivered state."""
    goal = domain.goal("delivered").condition
    targets = [
        s for s in range(env.n_states) if all(lit.atom in env.state_atoms(s) for lit in goal)
    ]
    return list(env.start_states(goal)), env.distances_to(targets)


def greedy(domain: Domain, config: ExecutorConfig, library: QLibrary, seed: int) -> Greedy:
    env = make_environment(domain)
    assert isinstance(env, TabularGymnasiumEnv)
    ex = PlanExecutor(domain, "delivered", env, config, library=library, rng=seed)
    starts, dist = optimum(env, domain)
    lengths: list[int] = []
    optimal: list[int] = []
    for s in starts:
        path = ex.greedy_path(s)
        if path.reached:
            lengths.append(path.length)
            optimal.append(dist[s])
    return Greedy(
        len(lengths),
        len(starts),
        float(np.mean(lengths)) if lengths else math.nan,
        float(np.mean(optimal)) if optimal else math.nan,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--episodes", type=int, default=2000)
    ap.add_argument(
        "--jobs", type=int, default=None, help="worker processes (default: one per core)"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "out" / "taxi"))
    ap.add_argument("--only", action="append", help="run only configurations containing this text")
    ap.add_argument("--replot", action="store_true", help="only redraw the plot from episodes.csv")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.replot:
        plot(read_episodes(out / "episodes.csv"), out / "cumulative.png")
        return
    env = make_environment(load_domain(""))
    assert isinstance(env, TabularGymnasiumEnv)
    starts, dist = optimum(env, load_domain(""))
    bfs_mean = float(np.mean([dist[s] for s in starts]))
    print(f"Taxi: {len(starts)} start states, BFS optimum {bfs_mean:.3f} steps on average")

    results: dict[str, LearningResult] = {}
    rows: list[dict[str, object]] = []
    for name, cfg in CONFIGS.items():
        if args.only and not any(o in name for o in args.only):
            continue
        domain = load_domain(name)
        t0 = time.perf_counter()
        res = learn(
            domain,
            "delivered",
            cfg,
            trials=args.episodes,
            runs=args.runs,
            seed=args.seed,
            jobs=args.jobs,
            evaluate=False,
        )
        wall = time.perf_counter() - t0
        results[name] = res
        greedy_runs = [
            greedy(domain, cfg, r.library, args.seed + r.run)
            for r in res.runs
            if r.library is not None
        ]
        steps = res.steps
        first100 = steps[:, :100].sum(axis=1)
        some = next(r.library for r in res.runs if r.library is not None)
        stored = sum(int(m.to_array().size) for m in some)
        n = steps.shape[0]
        delivered = [g.delivered for g in greedy_runs]
        row: dict[str, object] = {
            "configuration": name,
            "runs": n,
            "episodes": args.episodes,
            "first_100_steps_mean": float(first100.mean()),
            "first_100_steps_se": float(first100.std(ddof=1) / math.sqrt(n)) if n > 1 else 0.0,
            "stored_values": stored,
            "total_steps_mean": float(steps.sum(axis=1).mean()),
            "last_100_mean_length": float(steps[:, -100:].mean()),
            "capped_episodes": res.capped,
            "greedy_success_rate": float(np.sum(delivered) / (len(starts) * len(greedy_runs))),
            "runs_delivering_from_every_start": sum(d == len(starts) for d in delivered),
            "greedy_mean_steps": float(np.nanmean([g.mean_steps for g in greedy_runs])),
            "bfs_mean_steps_same_starts": float(np.nanmean([g.mean_optimal for g in greedy_runs])),
            "bfs_mean_steps_all_starts": bfs_mean,
            "wall_seconds": round(wall, 1),
        }
        rows.append(row)
        print(
            f"{name}: first 100 {row['first_100_steps_mean']:,.0f} ± {row['first_100_steps_se']:,.0f}, "
            f"total {row['total_steps_mean']:,.0f}, capped {res.capped}, greedy "
            f"{100 * float(row['greedy_success_rate']):.2f} % delivered, "  # type: ignore[arg-type]
            f"{row['greedy_mean_steps']:.2f} steps vs BFS {row['bfs_mean_steps_same_starts']:.2f}, "
            f"{wall:.0f} s",
            flush=True,
        )

    with open(out / "episodes.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["configuration", "run", "episode", "steps", "capped"])
        for name, res in results.items():
            for r in res.runs:
                for i, t in enumerate(r.trials, 1):
                    w.writerow([name, r.run, i, t.steps, int(t.capped)])
    with open(out / "summary.csv", "w", newline="", encoding="utf-8") as fh:
        w2 = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w2.writeheader()
        w2.writerows(rows)
    lines = [
        "| configuration | first 100 episodes (mean ± s.e.) | all episodes | capped | "
        "greedy: delivered from | runs delivering from all 300 | greedy mean steps | "
        "BFS mean steps | stored values |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in rows:
        lines.append(
            f"| {row['configuration']} | {row['first_100_steps_mean']:,.0f} ± "
            f"{row['first_100_steps_se']:,.0f} | {row['total_steps_mean']:,.0f} | "
            f"{row['capped_episodes']} | {100 * float(row['greedy_success_rate']):.2f} % | "  # type: ignore[arg-type]
            f"{row['runs_delivering_from_every_start']}/{row['runs']} | "
            f"{row['greedy_mean_steps']:.2f} | {row['bfs_mean_steps_same_starts']:.2f} | "
            f"{row['stored_values']:,} |"
        )
    (out / "summary.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    plot({name: res.steps for name, res in results.items()}, out / "cumulative.png")


def read_episodes(path: Path) -> dict[str, np.ndarray]:
    """``episodes.csv`` back as configuration → runs × episodes steps."""
    rows: dict[str, dict[int, list[int]]] = {}
    with open(path, newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            rows.setdefault(row["configuration"], {}).setdefault(int(row["run"]), []).append(
                int(row["steps"])
            )
    return {
        name: np.array([runs[r] for r in sorted(runs)], dtype=np.int64)
        for name, runs in rows.items()
    }


def plot(steps: dict[str, np.ndarray], path: Path) -> None:
    """Mean cumulative steps per configuration: all episodes (log) and the first 200."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot", file=sys.stderr)
        return
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), dpi=120)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    at200: list[float] = []
    for i, (name, runs) in enumerate(steps.items()):
        cum = np.cumsum(runs, axis=1)
        mean = cum.mean(axis=0)
        x = np.arange(1, cum.shape[1] + 1)
        style = "--" if name.startswith("monolithic") else ":" if "fetch" in name else "-"
        colour = colours[i % len(colours)]
        for ax in axes:
            ax.plot(x, mean, style, color=colour, lw=1.4, label=name)
        if cum.shape[0] > 1:  # a 95 % band on the linear panel only
            half = 1.96 * cum.std(axis=0, ddof=1) / math.sqrt(cum.shape[0])
            axes[1].fill_between(
                x, np.maximum(mean - half, 0), mean + half, color=colour, alpha=0.12, lw=0
            )
        at200.append(float(mean[min(199, len(mean) - 1)]))
    at200.sort()
    top = at200[-1] if len(at200) < 2 or at200[-1] < 2 * at200[-2] else at200[-2]
    axes[0].set_title("all episodes (log scale)")
    axes[0].set_yscale("log")
    axes[1].set_title("first 200 episodes (95 % band)")
    axes[1].set_xlim(1, 200)
    axes[1].set_ylim(0, top * 1.15)  # a curve far above the others runs off the top
    for ax in axes:
        ax.set_xlabel("episode")
        ax.set_ylabel("cumulative primitive steps")
        ax.grid(True, color="0.9")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center right", frameon=False, fontsize=8)
    runs = next(iter(steps.values())).shape[0]
    fig.suptitle(f"Taxi-v4, goal delivered: mean over {runs} runs")
    fig.tight_layout(rect=(0, 0, 0.76, 1))
    fig.savefig(path)
    plt.close(fig)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
