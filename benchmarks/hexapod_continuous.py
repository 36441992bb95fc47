"""The hexapod without bins against today's tables: greedy success while learning a goal.

Not run in CI (minutes of physics).  Two methods learn the goal ``at_beacon`` with
the same TOPs (orient → approach → dock, get_up), the same learner (the paper's
C-Trace defaults, ``ExecutorConfig()``: β 0.1, γ 0.9, ε 0.1), the same step cap
and, run by run, the same seed:

* ``tables``: domains/hexapod.tops, tabular Q-modules over the 73 binned states
  (12 bearing sectors × 6 distance bins, and fallen), :class:`PlanExecutor`;
* ``tiles``: domains/hexapod_continuous.tops, tile-coded linear Q-modules over
  the raw upright, distance and bearing (8 tilings), :class:`ContinuousExecutor`.

Both worlds label with the same thresholds, so the TR-tree, the TOPs' pre- and
post-images and the reinforcement are the same; only the low-level state the
Q-modules see differs.

``--pair two-beacons`` compares the same way on the two-beacon worlds, goal
``at_food`` (the TOPs orient, approach and dock for food and for nest, get_up):

* ``tables``: domains/hexapod_two_beacons.tops, the 1,601-state tables (8 bearing
  sectors × 5 distance bins for each of two beacons, and fallen: 1 + 40²);
* ``tiles``: domains/hexapod_two_beacons_continuous.tops, tile-coded linear
  Q-modules over upright and both beacons' distance and bearing (8 tilings,
  65,536 hashed weights per action), labelled with the same 8 sectors and edges.

``--pair two-beacons-sees`` is ``two-beacons`` with the tiles of
domains/hexapod_two_beacons_sees.tops: the same world and goal, every TOP written out
per beacon with a ``sees`` clause naming only its own beacon's features (``orient_food``
tiles upright and bearing_food; ``approach_food`` and ``dock_food`` upright,
distance_food and bearing_food; get_up upright), default memory (8,192 weights per
action for three features).  Its tables are those of ``two-beacons``, same seeds, so
``--methods tiles`` runs only the tiles and ``--from-log`` sets them beside the
earlier log's rows.

Every ``--eval-every`` trials each run measures greedy (ε = 0, no learning)
success on ``--held-out`` starts with a cap of ``--greedy-cap`` primitives.  The
starts are the same for every run, method and checkpoint: start ``i`` is
``env.reset(np.random.default_rng([EVAL_SEED, i]), avoid=goal)``, so its beacon
placement, and the stride noise of its episode, come from its own generator
(the two worlds draw both the same way from the same generator).  The held-out
episodes are run through ``rltops.exec.evaluate.greedy_episode`` (tables) and
``ContinuousExecutor.greedy_episode`` (tiles) from that observation; a learning
trial's reset re-seeds the world from the executor's own stream, so evaluation
does not change what the learner sees.

    .venv/bin/python benchmarks/hexapod_continuous.py --runs 3 --trials 150 --jobs 1 \\
        --out out/hexapod-continuous --img docs/img
    .venv/bin/python benchmarks/hexapod_continuous.py --pair two-beacons --runs 3 --trials 100 \\
        --eval-every 20 --jobs 1 --out out/hexapod-continuous-two --img docs/img
    .venv/bin/python benchmarks/hexapod_continuous.py --pair two-beacons-sees --methods tiles \\
        --runs 3 --trials 100 --eval-every 20 --jobs 2
    .venv/bin/python benchmarks/hexapod_continuous.py --from-log \\
        out/hexapod-continuous-two/outcomes.jsonl out/hexapod-continuous-two-sees/outcomes.jsonl \\
        --out out/hexapod-continuous-two-sees --img docs/img

writes ``trials.csv`` (one row per trial), ``greedy.csv`` (one row per
checkpoint), the plot ``hexapod_continuous.png`` (``hexapod_continuous_two.png``
with ``--pair two-beacons``, whose default ``--out`` is out/hexapod-continuous-two, and
with ``--pair two-beacons-sees``, out/hexapod-continuous-two-sees)
and prints the markdown table of docs/hexapod.md ("Without bins (continuous mode)").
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
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.intervals import interval  # noqa: E402
from rltops.envs import make_environment  # noqa: E402
from rltops.exec import ExecutorConfig, make_executor  # noqa: E402
from rltops.exec.evaluate import greedy_episode  # noqa: E402
from rltops.lang import load  # noqa: E402

EVAL_SEED = 20_260_100
TARGET = 0.9
METHODS = ("tables", "tiles")


@dataclass(frozen=True)
class Pair:
    goal: str
    domains: dict[str, tuple[str, str]]
    """Per method: the domain file under domains/ and its label."""
    plot: str
    out: str


PAIRS = {
    "one-beacon": Pair(
        "at_beacon",
        {
            "tables": ("hexapod.tops", "tables, 73 states (domains/hexapod.tops)"),
            "tiles": (
                "hexapod_continuous.tops",
                "tiles, 8 tilings (domains/hexapod_continuous.tops)",
            ),
        },
        "hexapod_continuous.png",
        "out/hexapod-continuous",
    ),
    "two-beacons": Pair(
        "at_food",
        {
            "tables": (
                "hexapod_two_beacons.tops",
                "tables, 1,601 states (domains/hexapod_two_beacons.tops)",
            ),
            "tiles": (
                "hexapod_two_beacons_continuous.tops",
                "tiles, 8 tilings (domains/hexapod_two_beacons_continuous.tops)",
            ),
        },
        "hexapod_continuous_two.png",
        "out/hexapod-continuous-two",
    ),
    "two-beacons-sees": Pair(
        "at_food",
        {
            "tables": (
                "hexapod_two_beacons.tops",
                "tables, 1,601 states (domains/hexapod_two_beacons.tops)",
            ),
            "tiles": (
                "hexapod_two_beacons_sees.tops",
                "tiles, own beacon's features only (domains/hexapod_two_beacons_sees.tops)",
            ),
        },
        "hexapod_continuous_two.png",
        "out/hexapod-continuous-two-sees",
    ),
}


@dataclass
class Job:
    method: str
    run: int
    trials: int
    seed: int
    runs: int
    step_cap: int
    eval_every: int
    held_out: int
    greedy_cap: int
    pair: str = "one-beacon"
    """A key of :data:`PAIRS` (the default reads logs written before there were two)."""


@dataclass
class Outcome:
    job: Job
    steps: list[int] = field(default_factory=list)
    capped: list[bool] = field(default_factory=list)
    checkpoints: list[tuple[int, int, float]] = field(default_factory=list)
    """Per checkpoint: trials learnt, held-out starts reached, mean length of those (NaN: none)."""
    n_states: int = 0
    learn_seconds: float = 0.0
    eval_seconds: float = 0.0
    learn_primitives: int = 0
    eval_primitives: int = 0
    physics_seconds: float = 0.0


def held_out(ex: Any, env: Any, job: Job) -> tuple[int, float, int]:
    """Greedy episodes from the fixed starts: reached, their mean length, primitives used."""
    goal = ex.goal.condition
    lengths: list[int] = []
    used = 0
    for i in range(job.held_out):
        obs = env.reset(np.random.default_rng([EVAL_SEED, i]), avoid=goal)
        path = greedy_episode(ex, obs, max_steps=job.greedy_cap)
        steps, reached = path.length, path.reached
        used += steps
        if reached:
            lengths.append(steps)
    return len(lengths), float(np.mean(lengths)) if lengths else math.nan, used


def run_job(job: Job) -> Outcome:
    child = np.random.SeedSequence(job.seed).spawn(job.runs)[job.run]
    pair = PAIRS[job.pair]
    domain = load(ROOT / "domains" / pair.domains[job.method][0])
    env = make_environment(domain)
    cfg = ExecutorConfig(step_cap=job.step_cap)
    ex = make_executor(domain, pair.goal, env, cfg, rng=np.random.default_rng(child))
    out = Outcome(job, n_states=int(getattr(env, "n_states", 0)))
    physics0 = env.sim.drive_seconds  # less the settling at construction
    done = 0
    while done < job.trials:
        n = min(job.eval_every, job.trials - done)
        t0, p0 = time.perf_counter(), env.primitives
        batch = ex.trial_batch(n)
        out.learn_seconds += time.perf_counter() - t0
        out.learn_primitives += env.primitives - p0
        out.steps += [int(s) for s in batch.steps]
        out.capped += [bool(c) for c in batch.capped]
        done += n
        t0, p0 = time.perf_counter(), env.primitives
        reached, mean_len, _ = held_out(ex, env, job)
        out.eval_seconds += time.perf_counter() - t0
        out.eval_primitives += env.primitives - p0
        out.checkpoints.append((done, reached, mean_len))
    out.physics_seconds = env.sim.drive_seconds - physics0
    env.close()
    return out


# -- statistics -------------------------------------------------------------------------------


def _fmt(values: list[float], digits: int = 1) -> str:
    if not values:
        return "–"
    m, h = interval(values)
    return f"{m:,.{digits}f}" if len(values) < 2 else f"{m:,.{digits}f} ± {h:,.{digits}f}"


def first_reaching(o: Outcome) -> int | None:
    """Trials learnt at the first checkpoint with greedy success ≥ 90 % (None: never)."""
    for t, reached, _ in o.checkpoints:
        if reached >= TARGET * o.job.held_out:
            return t
    return None


def staying(o: Outcome) -> int | None:
    """Trials learnt from which every checkpoint has greedy success ≥ 90 % (None: never)."""
    since = None
    for t, reached, _ in reversed(o.checkpoints):
        if reached < TARGET * o.job.held_out:
            break
        since = t
    return since


def _first_text(os_: list[Outcome], first: Any = None) -> str:
    firsts = [(first or first_reaching)(o) for o in os_]
    hit = [float(f) for f in firsts if f is not None]
    missed = len(firsts) - len(hit)
    trials = os_[0].job.trials
    if not hit:
        return f"not within {trials} ({missed} of {len(firsts)} runs)"
    text = _fmt(hit, 0)
    if missed:
        text += f"; not within {trials} in {missed} of {len(firsts)} runs"
    return text


# -- report -----------------------------------------------------------------------------------


def _order(o: Outcome) -> tuple[int, int, int]:
    return list(PAIRS).index(o.job.pair), METHODS.index(o.job.method), o.job.run


def report(outcomes: list[Outcome], out_dir: Path, img_dir: Path) -> None:
    """Table, CSVs and plot; one row (and line) per pair and method, so the outcomes of
    several logs (``--from-log a.jsonl b.jsonl``) can be set side by side."""
    out_dir.mkdir(parents=True, exist_ok=True)
    by: dict[tuple[str, str], list[Outcome]] = {}
    rows = ["method,run,trial,steps,capped,pair"]
    greedy_rows = ["method,run,trials,held_out,reached,mean_length,pair"]
    for o in sorted(outcomes, key=_order):
        by.setdefault((o.job.pair, o.job.method), []).append(o)
        rows += [
            f"{o.job.method},{o.job.run},{t},{s},{int(c)},{o.job.pair}"
            for t, (s, c) in enumerate(zip(o.steps, o.capped, strict=True), 1)
        ]
        greedy_rows += [
            f"{o.job.method},{o.job.run},{t},{o.job.held_out},{r},{m:.2f},{o.job.pair}"
            for t, r, m in o.checkpoints
        ]
    (out_dir / "trials.csv").write_text("\n".join(rows) + "\n")
    (out_dir / "greedy.csv").write_text("\n".join(greedy_rows) + "\n")

    any_job = next(iter(by.values()))[0].job
    pair = PAIRS[any_job.pair]
    print(
        f"\n{' + '.join(str(len(os_)) for os_ in by.values())} runs × {any_job.trials} "
        f"trials, step cap {any_job.step_cap}; greedy success on {any_job.held_out} held-out "
        f"starts (cap {any_job.greedy_cap}) every {any_job.eval_every} trials; "
        f"mean ± 95 % t-interval over runs\n"
    )
    print(
        f"| method | trials to ≥ {100 * TARGET:.0f} % greedy success | ≥ 90 % at every "
        "checkpoint from | greedy success at "
        f"{any_job.trials} (%) | greedy length at {any_job.trials} | primitives per trial, all "
        "| first 25 | last 50 | capped trials | wall s per run (learning + held-out) "
        "| physics share |"
    )
    print("| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for (p, m), os_ in by.items():
        label = PAIRS[p].domains[m][1]
        last = [100 * o.checkpoints[-1][1] / o.job.held_out for o in os_]
        lengths = [o.checkpoints[-1][2] for o in os_ if not math.isnan(o.checkpoints[-1][2])]
        steps = [np.asarray(o.steps, dtype=np.float64) for o in os_]
        capped = [float(sum(o.capped)) for o in os_]
        walls = [o.learn_seconds + o.eval_seconds for o in os_]
        learn = np.mean([o.learn_seconds for o in os_])
        evals = np.mean([o.eval_seconds for o in os_])
        share = sum(o.physics_seconds for o in os_) / max(sum(walls), 1e-9)
        print(
            f"| {label} | {_first_text(os_)} | {_first_text(os_, staying)} | {_fmt(last, 0)} "
            f"| {_fmt(lengths)} "
            f"| {_fmt([float(s.mean()) for s in steps])} "
            f"| {_fmt([float(s[:25].mean()) for s in steps])} "
            f"| {_fmt([float(s[-50:].mean()) for s in steps])} "
            f"| {_fmt(capped, 0)} of {len(os_[0].steps)} "
            f"| {_fmt(walls, 0)} ({learn:,.0f} + {evals:,.0f}) | {100 * share:.0f} % |"
        )
    print("\nper run:")
    for (p, m), os_ in by.items():
        for o in os_:
            curve = " ".join(f"{r}" for _, r, _ in o.checkpoints)
            print(
                f"  {p} {m} run {o.job.run}: first ≥ 90 % at {first_reaching(o)}, "
                f"from then on from {staying(o)}, "
                f"{sum(o.steps):,} learning primitives ({sum(o.capped)} capped), "
                f"{o.eval_primitives:,} held-out primitives, reached per checkpoint: {curve}"
            )
    _plot(by, img_dir, pair)


def _plot(by: dict[tuple[str, str], list[Outcome]], img_dir: Path, pair: Pair) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no plot")
        return
    img_dir.mkdir(parents=True, exist_ok=True)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), dpi=110)
    colours = ("black", "tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
    for ((p, m), os_), colour in zip(by.items(), colours, strict=False):
        x = np.array([t for t, _, _ in os_[0].checkpoints])
        rate = np.array([[100 * r / o.job.held_out for _, r, _ in o.checkpoints] for o in os_])
        bands = [interval(list(col)) for col in rate.T]
        mean = np.array([b[0] for b in bands])
        half = np.array([b[1] for b in bands])
        short = PAIRS[p].domains[m][1].split(" (domains/")[0]  # the table's label less its file
        label = f"{short}, {len(os_)} runs"
        ax1.plot(x, mean, "o-", ms=3, color=colour, label=label)
        if len(os_) > 1:
            ax1.fill_between(
                x, np.clip(mean - half, 0, 100), np.clip(mean + half, 0, 100),
                color=colour, alpha=0.15, lw=0,
            )  # fmt: skip
        steps = np.array([np.cumsum(o.steps) for o in os_], dtype=np.float64)
        xs = np.arange(1, steps.shape[1] + 1)
        cum = [interval(list(col)) for col in steps.T]
        cmean = np.array([c[0] for c in cum])
        chalf = np.array([c[1] for c in cum])
        ax2.plot(xs, cmean, color=colour, label=short)
        if len(os_) > 1:
            low = np.clip(cmean - chalf, 0, None)
            ax2.fill_between(xs, low, cmean + chalf, color=colour, alpha=0.15, lw=0)
    ax1.axhline(100 * TARGET, color="0.5", ls="--", lw=1)
    ax1.set_xlabel("learning trials")
    ax1.set_ylabel("greedy success on the held-out starts (%)")
    ax1.set_ylim(0, 105)
    ax1.set_title(f"hexapod {pair.goal}: tables against tiles")
    ax1.legend(frameon=False, fontsize=8, loc="lower right")
    ax1.grid(True, color="0.9")
    ax2.set_xlabel("trial")
    ax2.set_ylabel("cumulative learning primitives (gait cycles)")
    ax2.set_title("mean, band: 95 % t-interval over runs", fontsize=9)
    ax2.legend(frameon=False)
    ax2.grid(True, color="0.9")
    fig.tight_layout()
    fig.savefig(img_dir / pair.plot)
    plt.close(fig)


def read_log(path: Path) -> list[Outcome]:
    """The outcomes a run wrote to its ``outcomes.jsonl``."""
    outcomes = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            d = json.loads(line)
            d["job"] = Job(**d["job"])
            d["checkpoints"] = [(int(t), int(r), float(m)) for t, r, m in d["checkpoints"]]
            outcomes.append(Outcome(**d))
    return outcomes


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--step-cap", type=int, default=300, help="primitives per trial (default 300)")
    ap.add_argument("--eval-every", type=int, default=10)
    ap.add_argument("--held-out", type=int, default=20)
    ap.add_argument("--greedy-cap", type=int, default=100)
    ap.add_argument("--methods", default="tables,tiles", help="comma-separated: tables, tiles")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument(
        "--pair", default="one-beacon", choices=list(PAIRS),
        help="one-beacon: 73-state tables, goal at_beacon (default); "
        "two-beacons: 1,601-state tables, goal at_food; two-beacons-sees: the same "
        "tables, tiles of domains/hexapod_two_beacons_sees.tops",
    )  # fmt: skip
    ap.add_argument("--out", default=None, help="default: out/hexapod-continuous(-two)")
    ap.add_argument("--img", default=None, help="folder of the plot (default: --out)")
    ap.add_argument(
        "--from-log", nargs="+", default=None, metavar="JSONL",
        help="rebuild the report from one or more outcomes.jsonl, run nothing; several "
        "logs are set side by side, one row per pair and method (--out: where to write)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    args.out = args.out or PAIRS[args.pair].out
    img_dir = Path(args.img) if args.img else Path(args.out)
    if args.from_log:
        report([o for log in args.from_log for o in read_log(Path(log))], Path(args.out), img_dir)
        return 0
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods or min(args.runs, args.trials, args.eval_every, args.held_out) < 1:
        ap.error(f"methods are {', '.join(METHODS)}; runs, trials, eval-every, held-out ≥ 1")
    jobs = [
        Job(m, r, args.trials, args.seed, args.runs, args.step_cap, args.eval_every,
            args.held_out, args.greedy_cap, args.pair)
        for r in range(args.runs)
        for m in methods
    ]  # fmt: skip
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    log = out_dir / "outcomes.jsonl"
    log.write_text("")
    start = time.perf_counter()
    outcomes: list[Outcome] = []

    def take(o: Outcome) -> None:
        with log.open("a", encoding="utf-8") as fh:
            fh.write(json.dumps(asdict(o)) + "\n")
        print(
            f"{o.job.method} run {o.job.run}: {sum(o.steps):,} primitives, "
            f"first ≥ 90 % at {first_reaching(o)}, final {o.checkpoints[-1][1]}/{o.job.held_out}, "
            f"{o.learn_seconds + o.eval_seconds:.0f} s",
            flush=True,
        )
        outcomes.append(o)

    if args.jobs <= 1:
        for job in jobs:
            take(run_job(job))
    else:
        ctx = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=args.jobs, mp_context=ctx) as pool:
            for o in pool.map(run_job, jobs):
                take(o)
    print(f"wall time {time.perf_counter() - start:.0f} s with {args.jobs} worker(s)")
    report(outcomes, out_dir, img_dir)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
