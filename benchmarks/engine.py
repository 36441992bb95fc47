"""Nanoseconds per primitive step of rltops' Python and compiled engines, against a bare C loop.

Every learner (C-Trace, Q, Q(λ), SARSA(λ)) × mode (modular, monolithic, concurrent) on the
five-room gridworld (domains/five_rooms.tops, goal room4), for the Python engine and the
compiled (numba) engine, next to benchmarks/c/qloop.c: monolithic one-step Q-learning
(ε = 0.1, β = 0.1, γ = 0.9, +1 on reaching room 4) on the same successor table, built with
the system C compiler.  Then, in the same run: the compiled engine's start, cold (a fresh
process with an empty NUMBA_CACHE_DIR in a temporary folder: numba compiles the kernel into
it) and warm (a second fresh process with that folder: numba loads the cached kernel);
``rltops --version`` (a fresh process, best of 5); and the whole experiment's marginal cost
per primitive step (``rltops experiment paper --runs 100`` minus ``--runs 20``, --jobs 1,
compiled, over the extra primitive steps of trials.csv) beside the kernel's own per step and
the C loop, with where that extra time goes (both sizes in-process under cProfile)::

    .venv/bin/python benchmarks/engine.py [--runs 3] [--trials 400] [--py-runs 3] [--py-trials 400]
    .venv/bin/python benchmarks/engine.py --quick
    .venv/bin/python benchmarks/engine.py --no-experiment --no-compile-time

ns/step is the wall time (the fastest of 3 repeats) of one run's trials, all in one ``PlanExecutor.trial_batch(n)`` call (what ``rltops experiment`` does), divided by that run's primitive steps, the
median over runs (µs/trial: the same time over the run's trials);
every configuration first does one untimed warm-up run, so compilation is not in the figure.
A run is a fresh executor (seed = run index) learning from zero, so early, long trials and
late, short ones are both in it.  "same steps as python": the compiled rows' runs took exactly
the Python engine's steps (same seeds, same trials).  "compiled, trial() per call" rows run
the same trials with one ``trial()`` call each: what a user's own loop pays per call.
The figures and what they mean are in docs/learning.md ("Engine speed").
"""

from __future__ import annotations

import argparse
import cProfile
import csv
import dataclasses
import json
import os
import platform
import pstats
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rltops  # noqa: E402
from rltops.envs import make_environment  # noqa: E402
from rltops.errors import RltopsError  # noqa: E402
from rltops.exec import ExecutorConfig, PlanExecutor  # noqa: E402
from rltops.model import Domain  # noqa: E402

DOMAIN = ROOT / "domains" / "five_rooms.tops"
GOAL = "room4"
LEARNERS = ("c-trace", "q", "q-lambda", "sarsa-lambda")
MODES = ("modular", "monolithic", "concurrent")
C_SOURCE = Path(__file__).resolve().parent / "c" / "qloop.c"
REPEATS = 3
"""Each run (and the C program) is timed this many times; the fastest counts."""
GOAL_FACTOR = 3.0  # compiled modular C-Trace and Q within this many × the C loop per step

COMPILE_CHILD = """
import time
t0 = time.perf_counter()
import sys
from rltops.exec.core import Engine, preload
t1 = time.perf_counter()
c1 = time.process_time()
preload([Engine.COMPILED])  # numba's cached kernel loaded, or compiled into the cache first
t2 = time.perf_counter()
c2 = time.process_time()
print(f"rltops-compile {t1 - t0:.6f} {t2 - t1:.6f} {int('numba' in sys.modules)} {c2 - c1:.6f}")
"""


@dataclass(frozen=True)
class Measured:
    """One row: the median ns/step over runs and the steps those runs took, or why there is none."""

    ns_per_step: float | None
    steps: int = 0
    note: str = ""
    us_per_trial: float | None = None


# -- rltops engines ------------------------------------------------------------------------


def engine_member(name: str) -> tuple[Any, str]:
    """``Engine.<name>`` and "", or None and why the engine enum is not there."""
    try:
        from rltops.exec import Engine  # type: ignore[attr-defined,unused-ignore]
    except ImportError as exc:
        return None, f"unavailable: {str(exc).split(' (')[0]}"
    member = getattr(Engine, name, None)
    if member is None:
        return None, f"unavailable: Engine has no member {name}"
    return member, ""


def make_config(learner: str, mode: str, engine: Any) -> ExecutorConfig:
    """The executor settings of one row: its learner, mode and engine."""
    kwargs: dict[str, Any] = {
        "learner": learner,
        "monolithic": mode == "monolithic",
        "concurrent": mode == "concurrent",
    }
    if engine is not None:
        kwargs["engine"] = engine
    return ExecutorConfig(**kwargs)


def one_run(
    domain: Domain, cfg: ExecutorConfig, seed: int, trials: int, batch: bool = False
) -> tuple[int, float, Any]:
    """A fresh executor learning for ``trials`` trials: (primitive steps, seconds, its engine).

    ``batch``: all trials in one ``PlanExecutor.trial_batch(n)`` call (arrays, as
    ``rltops experiment`` reads them) instead of n ``trial()`` calls.
    """
    env = make_environment(domain)
    ex: Any = PlanExecutor(domain, GOAL, env, cfg, rng=np.random.default_rng(seed))
    steps = 0
    t0 = time.perf_counter()
    if batch:
        steps = int(ex.trial_batch(trials).steps.sum())
    else:
        for _ in range(trials):
            steps += ex.trial().steps
    return steps, time.perf_counter() - t0, getattr(ex, "engine", None)


def measure_engine(
    domain: Domain,
    learner: str,
    mode: str,
    engine: Any,
    runs: int,
    trials: int,
    batch: bool = False,
) -> Measured:
    """A row of an engine: the median ns/step over ``runs`` fresh runs (fastest of REPEATS)."""
    if batch and not hasattr(PlanExecutor, "trials"):
        return Measured(None, note="unavailable: PlanExecutor has no trials(n)")
    try:
        cfg = make_config(learner, mode, engine)
        one_run(domain, cfg, 10_000, trials, batch)  # warm-up: compiles or loads the kernel
        per_step: list[float] = []
        per_trial: list[float] = []
        total = 0
        used = None
        for seed in range(runs):
            # the same run REPEATS times: the fastest is the least disturbed by the machine
            timed = [one_run(domain, cfg, seed, trials, batch) for _ in range(REPEATS)]
            steps, secs, used = min(timed, key=lambda t: t[1])
            per_step.append(1e9 * secs / max(steps, 1))
            per_trial.append(1e6 * secs / trials)
            total += steps
    except (ImportError, TypeError, NotImplementedError, RltopsError) as exc:
        return Measured(None, note=f"unavailable: {type(exc).__name__}: {exc}")
    # an engine that resolved to another one (a fallback) says so
    note = f"ran on {used}" if engine is not None and used is not None and used != engine else ""
    return Measured(statistics.median(per_step), total, note, statistics.median(per_trial))


# -- the C loop ----------------------------------------------------------------------------


def write_world(domain: Domain, path: Path) -> tuple[int, int]:
    """The successor table, goal mask and start states as qloop.c reads them."""
    env: Any = make_environment(domain)
    n, na = env.n_states, len(env.actions)
    starts = env.start_states(domain.goal(GOAL).condition)
    start_set = set(starts)
    goal = [0 if s in start_set else 1 for s in range(n)]
    lines = [f"{n} {na}", " ".join(map(str, env.next_state)), " ".join(map(str, goal))]
    lines.append(" ".join(map(str, (len(starts), *starts))))
    path.write_text("\n".join(lines) + "\n")
    return n, sum(goal)


def measure_c(domain: Domain, runs: int, trials: int, tmp: Path) -> Measured:
    """The C loop's row: qloop.c built with the system compiler, run on the same world."""
    compiler = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if compiler is None:
        return Measured(None, note="skipped: no C compiler (cc, gcc or clang) on PATH")
    exe = tmp / "qloop"
    build = subprocess.run(
        [compiler, "-O2", "-o", str(exe), str(C_SOURCE)], capture_output=True, text=True
    )
    if build.returncode != 0:
        return Measured(None, note=f"skipped: {compiler} failed: {build.stderr.strip()[:200]}")
    world = tmp / "world.txt"
    write_world(domain, world)
    cmd = [str(exe), str(world), str(trials), str(runs), "0", "0.1", "0.1", "0.9", "20000"]
    best: dict[int, tuple[int, float]] = {}  # run -> (steps, fastest seconds of REPEATS)
    for _ in range(REPEATS):
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            fields = line.split()
            if fields and fields[0] == "run":
                run, steps, secs = int(fields[1]), int(fields[2]), float(fields[3])
                if run not in best or secs < best[run][1]:
                    best[run] = (steps, secs)
    per_step = [1e9 * secs / max(steps, 1) for steps, secs in best.values()]
    per_trial = [1e6 * secs / trials for _steps, secs in best.values()]
    total = sum(steps for steps, _secs in best.values())
    name = Path(compiler).name + " -O2"
    return Measured(statistics.median(per_step), total, name, statistics.median(per_trial))


# -- compile time ----------------------------------------------------------------------------


def compile_times(tmp: Path) -> list[str]:
    """Cold (numba compiles the kernel into an empty cache folder) and warm (loads it from
    there) start, each in a fresh process sharing one NUMBA_CACHE_DIR in ``tmp``."""
    cache = tmp / "numba-cache"
    cache.mkdir()
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    lines = []
    for label in ("cold", "warm"):
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-c", COMPILE_CHILD],
            capture_output=True,
            text=True,
            cwd=ROOT,
            env=env,
            timeout=900,
        )
        wall = time.perf_counter() - t0
        match = re.search(r"rltops-compile (\S+) (\S+) (\d) (\S+)", proc.stdout)
        if proc.returncode != 0 or match is None:
            last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            return [f"compile time: unavailable: {last}"]
        imported, compiled, cpu = float(match[1]), float(match[2]), float(match[4])
        files = sum(1 for p in cache.rglob("*") if p.is_file())
        lines.append(
            f"compiled start {label}: {compiled:7.3f} s wall, {cpu:.3f} s CPU  (import "
            f"rltops.exec.core {imported:.3f} s, whole process {wall:.2f} s, {files} files "
            "in the cache)"
        )
    return lines


def version_time() -> str:
    """``rltops --version``: the wall time of the whole process, best of 5."""
    script = Path(sys.executable).with_name("rltops")
    cmd = [str(script)] if script.is_file() else [sys.executable, "-m", "rltops"]
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        subprocess.run([*cmd, "--version"], capture_output=True, check=True, cwd=ROOT)
        best = min(best, time.perf_counter() - t0)
    return f"rltops --version: {best:.3f} s wall (best of 5; goal ≤ 0.3 s)"


# -- the whole experiment --------------------------------------------------------------------


def experiment_wall(tmp: Path, runs: int) -> tuple[float, int, float]:
    """``rltops experiment paper --runs N --jobs 1`` (compiled) in a fresh process: its wall
    time, the primitive steps of its learning trials (trials.csv), its own time (timing.json)."""
    out = tmp / f"paper-{runs}"
    cmd = [sys.executable, "-m", "rltops", "experiment", "paper", "--runs", str(runs)]
    cmd += ["--jobs", "1", "--engine", "compiled", "--out", str(out)]
    t0 = time.perf_counter()
    subprocess.run(cmd, capture_output=True, check=True, cwd=ROOT, timeout=1800)
    wall = time.perf_counter() - t0
    with (out / "trials.csv").open(encoding="utf-8") as table:
        steps = sum(int(row["steps"]) for row in csv.DictReader(table))
    own = float(json.loads((out / "timing.json").read_text(encoding="utf-8"))["seconds"])
    return wall, steps, own


def _profiled_experiment(tmp: Path, runs: int) -> tuple[dict[str, float], pstats.Stats]:
    """The paper experiment in this process (jobs 1, no plots) under cProfile, with the compiled
    kernel's own time split into learning and greedy calls (its configuration says which)."""
    from rltops.exec import core
    from rltops.exec import kernel as K
    from rltops.studies.experiment import load_experiment, run_experiment, with_overrides

    core.preload([core.Engine.COMPILED])
    entry = core._COMPILED
    spent = {"kernel, learning": 0.0, "kernel, greedy": 0.0, "total": 0.0}

    def timed(*args: Any) -> int:
        """The kernel, its time added to the learning or the greedy share."""
        t0 = time.perf_counter()
        event: int = entry(*args)
        key = "kernel, learning" if args[2][1][K.CF_LEARN] else "kernel, greedy"
        spent[key] += time.perf_counter() - t0
        return event

    spec = with_overrides(load_experiment("paper"), runs=runs)
    profile = cProfile.Profile()
    core._COMPILED = timed
    try:
        t0 = time.perf_counter()
        profile.runcall(run_experiment, spec, tmp / f"profiled-{runs}", jobs=1, plot=False)
        spent["total"] = time.perf_counter() - t0
    finally:
        core._COMPILED = entry
    return spent, pstats.Stats(profile)


PHASES = {
    "greedy evaluation": ("greedy",),
    "planning (TR-tree, tables)": ("trtree.py", "regression.py", "schema.py", "grow"),
    "records and library writes": ("records.py", "library.py", "save", "write"),
}
"""Where a profiled experiment's time is attributed, by the functions' files or names."""


def _phase_seconds(stats: pstats.Stats) -> dict[str, float]:
    """Cumulative seconds of the outermost rltops function of each phase (not counted twice)."""
    raw: Any = stats.stats  # type: ignore[attr-defined]
    found: dict[str, float] = {}
    for phase, needles in PHASES.items():
        best = 0.0
        for (filename, _line, name), (_cc, _nc, _tt, ct, _callers) in raw.items():
            if "rltops" in filename and any(n in filename or n in name for n in needles):
                best = max(best, ct)  # the outermost caller has the largest cumulative time
        found[phase] = best
    return found


def experiment_lines(tmp: Path, c_ns: float | None, kernel_ns: float | None) -> list[str]:
    """The whole experiment's marginal cost per primitive step (100 runs minus 20, one job),
    beside the kernel's own and the C loop; then where the extra time goes, profiled."""
    small, large = experiment_wall(tmp, 20), experiment_wall(tmp, 100)
    extra_steps = large[1] - small[1]
    marginal = 1e9 * (large[0] - small[0]) / max(extra_steps, 1)
    own = 1e9 * (large[2] - small[2]) / max(extra_steps, 1)
    c_txt = f", {marginal / c_ns:.1f} × C loop" if c_ns else ""
    k_txt = f", {marginal / kernel_ns:.2f} × the kernel's own" if kernel_ns else ""
    lines = [
        f"experiment paper --runs 20: {small[0]:.2f} s wall ({small[2]:.2f} s its own), "
        f"{small[1]:,} steps; --runs 100: {large[0]:.2f} s ({large[2]:.2f} s), {large[1]:,} steps",
        f"marginal cost per primitive step (100 − 20 runs, --jobs 1): {marginal:.1f} ns wall"
        f"{c_txt}{k_txt} (goal ≤ 2 ×); {own:.1f} ns of the experiment's own time; "
        f"{1e3 * (large[0] - small[0]) / 80:.1f} ms wall per extra run of every configuration",
    ]
    parts = [_profiled_experiment(tmp, runs) for runs in (20, 100)]
    spent = {key: parts[1][0][key] - parts[0][0][key] for key in parts[0][0]}
    phases = [_phase_seconds(stats) for _, stats in parts]
    lines.append(
        f"where the extra {spent['total']:.2f} s go (in-process, profiled, 100 − 20 runs):"
    )
    for key in ("kernel, learning", "kernel, greedy"):
        ns = 1e9 * spent[key] / max(extra_steps, 1)
        lines.append(f"  {key:30s} {spent[key]:7.3f} s  {ns:7.1f} ns per learning step")
    for phase in PHASES:
        secs = phases[1][phase] - phases[0][phase]
        lines.append(f"  {phase:30s} {secs:7.3f} s  (profiled: cProfile inflates Python code)")
    return lines


# -- report ----------------------------------------------------------------------------------


def row(label: str, m: Measured, c_ns: float | None) -> str:
    """One printed line of the table (or why the row has no figure)."""
    if m.ns_per_step is None:
        return f"{label:43s} {m.note}"
    ratio = f"{m.ns_per_step / c_ns:8.1f}" if c_ns else f"{'-':>8s}"
    trial = f"{m.us_per_trial:9.1f}" if m.us_per_trial is not None else f"{'-':>9s}"
    note = f"   {m.note}" if m.note else ""
    return f"{label:43s} {m.ns_per_step:9.1f} {m.steps:12d} {ratio} {trial}{note}"


def engine_rows(
    domain: Domain, args: argparse.Namespace, c_ns: float | None
) -> dict[Any, Measured]:
    """Every engine × learner × mode row, printed as it is measured."""
    py_engine, py_note = engine_member("PYTHON")
    compiled_engine, compiled_note = engine_member("COMPILED")
    results: dict[tuple[str, str, str], Measured] = {}
    for learner in LEARNERS:
        for mode in MODES:
            for name in ("python", "compiled", "compiled, trial() per call"):
                label = f"{name} / {learner} / {mode}"
                if learner == "sarsa-lambda" and mode == "concurrent":
                    m = Measured(None, note="n/a (SARSA(λ) is on-policy: no concurrent mode)")
                elif name == "python":
                    m = measure_engine(
                        domain, learner, mode, py_engine, args.py_runs, args.py_trials, True
                    )
                elif compiled_engine is None:
                    m = Measured(None, note=compiled_note)
                else:
                    batch = name == "compiled"
                    m = measure_engine(
                        domain, learner, mode, compiled_engine, args.runs, args.trials, batch
                    )
                    py = results[("python", learner, mode)]
                    same_work = (args.runs, args.trials) == (args.py_runs, args.py_trials)
                    if same_work and m.steps and m.steps == py.steps:
                        note = "; ".join(filter(None, (m.note, "same steps as python")))
                        m = dataclasses.replace(m, note=note)
                results[(name, learner, mode)] = m
                print(row(label, m, c_ns), flush=True)
    if py_note:
        print(f"(python rows: the executor's only engine; Engine enum {py_note})")
    return results


def verdicts(results: dict[Any, Measured], c_loop: Measured) -> None:
    """The goal: compiled modular C-Trace and Q within GOAL_FACTOR × the C loop per step."""
    c_ns = c_loop.ns_per_step
    judged: list[tuple[str, float | None, str]] = []
    for learner in ("c-trace", "q"):
        m = results[("compiled", learner, "modular")]
        one = results[("compiled, trial() per call", learner, "modular")]
        if one.ns_per_step is not None and c_ns is not None:
            print(
                f"compiled modular {learner}, one trial() per call: "
                f"{one.ns_per_step / c_ns:.2f} × C loop (the Python call costs per trial)"
            )
        if m.ns_per_step is None or c_ns is None:
            why = "C loop " + c_loop.note if c_ns is None else m.note
            judged.append((learner, None, why))
        else:
            judged.append((learner, m.ns_per_step / c_ns, ""))
    for learner, ratio, why in judged:
        if ratio is None:
            print(f"compiled modular {learner}: cannot be judged ({why})")
        else:
            ok = "yes" if ratio <= GOAL_FACTOR else "no"
            print(f"compiled modular {learner}: {ratio:.2f} × C loop (≤ {GOAL_FACTOR:g}: {ok})")
    ratios = [r for _, r, _ in judged]
    goal = "goal (compiled modular C-Trace and Q within 3 × the C loop per step): "
    if any(r is None for r in ratios):
        print(goal + "undecided")
    else:
        holds = all(r is not None and r <= GOAL_FACTOR for r in ratios)
        print(goal + ("holds" if holds else "does not hold"))


def main(argv: list[str] | None = None) -> int:
    """Measure and print every row, the starts, the whole experiment, and the verdicts."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs of the compiled engine and C loop")
    ap.add_argument("--trials", type=int, default=400, help="trials per compiled / C run")
    ap.add_argument("--py-runs", type=int, default=3, help="runs of the Python engine")
    ap.add_argument("--py-trials", type=int, default=400, help="trials per Python run")
    ap.add_argument("--quick", action="store_true", help="1 run of 50 trials everywhere")
    ap.add_argument("--no-compile-time", action="store_true", help="skip the compile-time probe")
    ap.add_argument("--no-experiment", action="store_true", help="skip the whole experiment")
    args = ap.parse_args(argv)
    if args.quick:
        args.runs, args.trials, args.py_runs, args.py_trials = 1, 50, 1, 50
    domain = rltops.load(str(DOMAIN))
    try:
        import numba

        numba_version = numba.__version__
    except ImportError:
        numba_version = "not installed"
    print(
        f"five_rooms.tops, goal {GOAL}; Python engine {args.py_runs} × {args.py_trials} trials, "
        f"compiled engine and C loop {args.runs} × {args.trials} trials; median ns/step over runs"
    )
    print(
        f"Python {platform.python_version()}, numpy {np.__version__}, numba {numba_version}, "
        f"{platform.machine()} {os.cpu_count()} CPUs, load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    with tempfile.TemporaryDirectory(prefix="rltops-engine-") as tmpdir:
        tmp = Path(tmpdir)
        c_loop = measure_c(domain, args.runs, args.trials, tmp)
        c_ns = c_loop.ns_per_step
        print()
        print(
            f"{'engine / learner / mode':43s} {'ns/step':>9s} {'steps':>12s} {'× C loop':>8s} "
            f"{'µs/trial':>9s}"
        )
        print(row("C loop / q / monolithic", c_loop, c_ns))
        results = engine_rows(domain, args, c_ns)
        print()
        compiled_engine, compiled_note = engine_member("COMPILED")
        if compiled_engine is None or args.no_compile_time:
            print(f"compile time: {compiled_note or 'skipped (--no-compile-time)'}")
        else:
            for line in compile_times(tmp):
                print(line)
        print(version_time())
        if compiled_engine is not None and not args.no_experiment:
            print()
            kernel = results[("compiled", "c-trace", "modular")].ns_per_step
            print(f"(the kernel's own: compiled modular C-Trace, {kernel or 0:.1f} ns/step)")
            for line in experiment_lines(tmp, c_ns, kernel):
                print(line, flush=True)
    print()
    verdicts(results, c_loop)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
