"""The paper's Experiment 1 on the PyBullet hexapod, and the legs mode learning to walk.

Not run in CI (minutes of physics).  Experiment 1: RL-TOPs (orient → approach →
dock, domains/hexapod.tops) against a monolithic learner, N runs × T trials
each, with a step cap per trial; it records primitives per trial, success (the
goal reached within the cap) per 25-trial block, and after learning the greedy
(ε = 0) success and length from 50 fixed held-out starts, the same for every
run and method.  The walk experiment learns domains/hexapod_walk.tops (ε = 0.2,
``--walk-epsilon``) and measures the greedy distance over 10 simulated seconds
every 25 trials; ``--runs 0`` runs the walk experiment alone.

    .venv/bin/python benchmarks/hexapod.py --runs 3 --trials 200 --jobs 2 \\
        --walk-runs 3 --walk-trials 200 --out out/hexapod --img docs/img

writes ``experiment1.csv`` (one row per trial), ``greedy.csv`` (one row per
run), ``walk.csv`` and the plots ``hexapod_experiment1.png`` and
``hexapod_walk.png``, and prints the tables in docs/hexapod.md together with the
wall time per primitive and the physics steps per second.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rltops.envs import make_environment  # noqa: E402
from rltops.envs.base import condition_holds  # noqa: E402
from rltops.exec import ExecutorConfig, PlanExecutor  # noqa: E402
from rltops.exec.evaluate import greedy_episode, walk_distance  # noqa: E402
from rltops.lang import load  # noqa: E402

BLOCK = 25
HELD_OUT_SEED = 20_260_000


@dataclass
class Job:
    kind: str  # "rl-tops", "monolithic" or "walk"
    run: int
    trials: int
    seed: int
    runs: int
    step_cap: int
    learner: str
    held_out: int = 50
    greedy_cap: int = 150
    epsilon: float = 0.1


@dataclass
class Outcome:
    job: Job
    steps: list[int] = field(default_factory=list)
    capped: list[bool] = field(default_factory=list)
    greedy_reached: int = 0
    greedy_lengths: list[int] = field(default_factory=list)
    walk: list[tuple[int, int, float, float]] = field(default_factory=list)
    """Per checkpoint: trials, learning primitives, greedy 10 s distance (m), wall seconds."""
    seconds: float = 0.0
    primitives: int = 0
    physics_steps: int = 0
    drive_seconds: float = 0.0


def held_out_starts(env, goal, n: int) -> list[tuple[tuple[float, float], ...]]:  # type: ignore[no-untyped-def]
    """``n`` beacon placements from a fixed seed, outside the goal: the same for every run."""
    rng = np.random.default_rng(HELD_OUT_SEED)
    starts = []
    while len(starts) < n:
        placement = env.draw_start(rng)
        if not condition_holds(goal, env.atoms(env.reset_to(placement))):
            starts.append(placement)
    return starts


def run_job(job: Job) -> Outcome:
    t0 = time.perf_counter()
    child = np.random.SeedSequence(job.seed).spawn(job.runs)[job.run]
    out = Outcome(job)
    if job.kind == "walk":
        domain = load(ROOT / "domains" / "hexapod_walk.tops")
        goal = "walked"
    else:
        domain = load(ROOT / "domains" / "hexapod.tops")
        goal = "at_beacon"
    env = make_environment(domain)
    cfg = ExecutorConfig(
        learner=job.learner,
        step_cap=job.step_cap,
        monolithic=job.kind == "monolithic",
        epsilon=job.epsilon,
    )
    ex = PlanExecutor(domain, goal, env, cfg, rng=np.random.default_rng(child))
    p0, ph0 = env.primitives, env.physics_steps
    learn_prims = 0
    for i in range(job.trials):
        rec = ex.trial()
        out.steps.append(rec.steps)
        out.capped.append(rec.capped)
        learn_prims += rec.steps
        if job.kind == "walk" and (i + 1) % BLOCK == 0:
            distance = walk_distance(ex, seconds=10.0)
            out.walk.append((i + 1, learn_prims, distance, time.perf_counter() - t0))
    if job.kind != "walk":
        for placement in held_out_starts(env, ex.goal.condition, job.held_out):
            ep = greedy_episode(ex, env.reset_to(placement), max_steps=job.greedy_cap)
            if ep.reached:
                out.greedy_reached += 1
                out.greedy_lengths.append(ep.length)
    out.primitives = env.primitives - p0
    out.physics_steps = env.physics_steps - ph0
    out.drive_seconds = env.sim.drive_seconds
    out.seconds = time.perf_counter() - t0
    env.close()
    return out


def _mean_se(values: list[float]) -> str:
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0 or np.all(np.isnan(a)):
        return "–"
    se = a.std(ddof=1) / math.sqrt(a.size) if a.size > 1 else 0.0
    return f"{a.mean():.1f} ± {se:.1f}"


def report(outcomes: list[Outcome], out_dir: Path, img_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = ["method,run,trial,steps,capped"]
    greedy_rows = ["method,run,held_out,reached,mean_length"]
    walk_rows = ["run,trials,primitives,greedy_distance_10s_m,wall_s"]
    by: dict[str, list[Outcome]] = {}
    for o in outcomes:
        by.setdefault(o.job.kind, []).append(o)
        for t, (s, c) in enumerate(zip(o.steps, o.capped, strict=True), 1):
            rows.append(f"{o.job.kind},{o.job.run},{t},{s},{int(c)}")
        if o.job.kind == "walk":
            walk_rows += [f"{o.job.run},{t},{p},{d:.4f},{w:.1f}" for t, p, d, w in o.walk]
        else:
            mean_len = float(np.mean(o.greedy_lengths)) if o.greedy_lengths else math.nan
            greedy_rows.append(
                f"{o.job.kind},{o.job.run},{o.job.held_out},{o.greedy_reached},{mean_len:.2f}"
            )
    (out_dir / "experiment1.csv").write_text("\n".join(rows) + "\n")
    (out_dir / "greedy.csv").write_text("\n".join(greedy_rows) + "\n")
    (out_dir / "walk.csv").write_text("\n".join(walk_rows) + "\n")

    total_prims = sum(o.primitives for o in outcomes)
    total_secs = sum(o.seconds for o in outcomes)
    total_phys = sum(o.physics_steps for o in outcomes)
    print(
        f"\n{len(outcomes)} jobs, {total_prims} primitives, {total_phys:,} physics steps in "
        f"{total_secs:.0f} s of worker time: {1e3 * total_secs / max(total_prims, 1):.1f} ms "
        f"wall per primitive, {total_phys / max(total_secs, 1e-9):,.0f} physics steps/s "
        f"(including resets, planning and learning); inside the physics calls alone "
        f"{total_phys / max(sum(o.drive_seconds for o in outcomes), 1e-9):,.0f} steps/s"
    )
    methods = [m for m in ("rl-tops", "monolithic") if m in by]
    if methods:
        n_trials = len(by[methods[0]][0].steps)
        blocks = [(b, min(b + BLOCK, n_trials)) for b in range(0, n_trials, BLOCK)]
        print(
            "\n| method | runs | primitives, all trials | success per 25-trial block (%) |"
            " greedy success (50 held-out) | greedy length |"
        )
        print("| --- | --- | --- | --- | --- | --- |")
        for m in methods:
            os_ = by[m]
            totals = [float(sum(o.steps)) for o in os_]
            block_txt = " / ".join(
                f"{100 * np.mean([np.mean([not c for c in o.capped[a:b]]) for o in os_]):.0f}"
                for a, b in blocks
            )
            greedy = [100 * o.greedy_reached / o.job.held_out for o in os_]
            lengths = [float(np.mean(o.greedy_lengths)) for o in os_ if o.greedy_lengths]
            print(
                f"| {m} | {len(os_)} | {_mean_se(totals)} | {block_txt} | {_mean_se(greedy)} % |"
                f" {_mean_se(lengths)} |"
            )
    if "walk" in by:
        print(
            "\n| walk: trials | primitives (mean) | greedy 10 s distance, m (mean, min–max) | runs > 0.3 m |"
        )
        print("| --- | --- | --- | --- |")
        ws = by["walk"]
        for k in range(len(ws[0].walk)):
            t = ws[0].walk[k][0]
            prims = np.mean([o.walk[k][1] for o in ws])
            dists = [o.walk[k][2] for o in ws]
            print(
                f"| {t} | {prims:.0f} | {np.mean(dists):.2f} ({min(dists):.2f}–{max(dists):.2f}) |"
                f" {sum(d > 0.3 for d in dists)}/{len(ws)} |"
            )
        print(
            "\n| walk run | "
            + " | ".join(f"{t} trials" for t, *_ in ws[0].walk)
            + " | first > 0.3 m |"
        )
        print("| --- |" + " --- |" * (len(ws[0].walk) + 1))
        for o in ws:
            first = next(((t, p, w) for t, p, d, w in o.walk if d > 0.3), None)
            where = (
                f"{first[0]} trials, {first[1]:,} primitives, {first[2]:.0f} s"
                if first
                else "never"
            )
            cells = " | ".join(f"{d:.2f} m" for _, _, d, _ in o.walk)
            print(f"| {o.job.run} | {cells} | {where} |")
    _plot(by, img_dir)


def _plot(by: dict[str, list[Outcome]], img_dir: Path) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no plots")
        return
    img_dir.mkdir(parents=True, exist_ok=True)
    methods = [m for m in ("rl-tops", "monolithic") if m in by]
    if methods:
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), dpi=110)
        for m, colour in zip(methods, ("black", "tab:red"), strict=False):
            steps = np.array([o.steps for o in by[m]], dtype=np.float64)
            cum = np.cumsum(steps, axis=1)
            x = np.arange(1, cum.shape[1] + 1)
            mean = cum.mean(axis=0)
            ax1.plot(x, mean, color=colour, label=f"{m} ({len(by[m])} runs)")
            if cum.shape[0] > 1:
                half = 1.96 * cum.std(axis=0, ddof=1) / math.sqrt(cum.shape[0])
                ax1.fill_between(x, mean - half, mean + half, color=colour, alpha=0.15, lw=0)
            ok = 1 - np.array([o.capped for o in by[m]], dtype=np.float64)
            nb = ok.shape[1] // BLOCK
            blocks = ok[:, : nb * BLOCK].reshape(ok.shape[0], nb, BLOCK).mean(axis=2).mean(axis=0)
            ax2.plot((np.arange(nb) + 1) * BLOCK, 100 * blocks, "o-", color=colour, label=m)
        ax1.set_xlabel("trial")
        ax1.set_ylabel("cumulative primitives (gait cycles)")
        ax1.set_title("hexapod: at_beacon")
        ax1.legend(frameon=False)
        ax1.grid(True, color="0.9")
        ax2.set_xlabel("trial (end of 25-trial block)")
        ax2.set_ylabel("success within the step cap (%)")
        ax2.set_ylim(0, 105)
        ax2.legend(frameon=False)
        ax2.grid(True, color="0.9")
        fig.tight_layout()
        fig.savefig(img_dir / "hexapod_experiment1.png")
        plt.close(fig)
    if "walk" in by:
        fig, ax = plt.subplots(figsize=(5.5, 4), dpi=110)
        for o in by["walk"]:
            ax.plot(
                [p for _, p, _, _ in o.walk],
                [d for _, _, d, _ in o.walk],
                "o-",
                alpha=0.7,
                label=f"run {o.job.run}",
            )
        ax.axhline(0.3, color="0.5", ls="--", lw=1)
        ax.set_xlabel("primitives (tripod moves) of learning")
        ax.set_ylabel("greedy distance in 10 simulated s (m)")
        ax.set_title("hexapod legs mode: learning to walk")
        ax.legend(frameon=False)
        ax.grid(True, color="0.9")
        fig.tight_layout()
        fig.savefig(img_dir / "hexapod_walk.png")
        plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--step-cap", type=int, default=300, help="primitives per trial (default 300)")
    ap.add_argument("--walk-runs", type=int, default=0)
    ap.add_argument("--walk-trials", type=int, default=200)
    ap.add_argument("--walk-step-cap", type=int, default=400)
    ap.add_argument(
        "--walk-epsilon",
        type=float,
        default=0.2,
        help="ε of the walk runs (default 0.2; Experiment 1 keeps the paper's 0.1)",
    )
    ap.add_argument("--learner", default="c-trace")
    ap.add_argument("--held-out", type=int, default=50)
    ap.add_argument("--greedy-cap", type=int, default=150)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="out/hexapod")
    ap.add_argument("--img", default="out/hexapod")
    args = ap.parse_args(argv)
    jobs = []
    for kind in ("rl-tops", "monolithic"):
        jobs += [
            Job(
                kind,
                r,
                args.trials,
                args.seed,
                args.runs,
                args.step_cap,
                args.learner,
                args.held_out,
                args.greedy_cap,
            )
            for r in range(args.runs)
        ]
    jobs += [
        Job(
            "walk",
            r,
            args.walk_trials,
            args.seed + 1,
            args.walk_runs,
            args.walk_step_cap,
            args.learner,
            epsilon=args.walk_epsilon,
        )
        for r in range(args.walk_runs)
    ]
    jobs = [j for j in jobs if j.trials > 0 and (j.kind == "walk" or args.runs > 0)]
    start = time.perf_counter()
    ctx = multiprocessing.get_context("fork")
    outcomes: list[Outcome] = []
    with ProcessPoolExecutor(max_workers=args.jobs, mp_context=ctx) as pool:
        for o in pool.map(run_job, jobs):
            report_partial = Path(args.out) / "outcomes.jsonl"
            report_partial.parent.mkdir(parents=True, exist_ok=True)
            with report_partial.open("a", encoding="utf-8") as fh:
                fh.write(json.dumps(asdict(o)) + "\n")
            print(
                f"{o.job.kind} run {o.job.run}: {sum(o.steps)} primitives in {o.seconds:.0f} s"
                + (
                    f", greedy {o.greedy_reached}/{o.job.held_out}"
                    if o.job.kind != "walk"
                    else f", 10 s distance {o.walk[-1][2]:.2f} m"
                    if o.walk
                    else ""
                ),
                flush=True,
            )
            outcomes.append(o)
    print(f"wall time {time.perf_counter() - start:.0f} s with {args.jobs} workers")
    report(outcomes, Path(args.out), Path(args.img))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
