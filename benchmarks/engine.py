"""Nanoseconds per primitive step of rltops' Python and compiled engines, against a bare C loop.

Every learner (C-Trace, Q, Q(λ), SARSA(λ)) × mode (modular, monolithic, concurrent) on the
five-room gridworld (domains/five_rooms.tops, goal room4), for the Python engine and the
compiled (numba) engine, next to benchmarks/c/qloop.c: monolithic one-step Q-learning
(ε = 0.1, β = 0.1, γ = 0.9, +1 on reaching room 4) on the same successor table, built with
the system C compiler.  Then the compiled engine's compile time, cold (a fresh process with
an empty NUMBA_CACHE_DIR: numba builds the kernel module) and warm (a second fresh process
with that same folder: the built module loads, numba is not imported)::

    .venv/bin/python benchmarks/engine.py [--runs 3] [--trials 400] [--py-runs 3] [--py-trials 400]
    .venv/bin/python benchmarks/engine.py --quick

ns/step is the wall time (the fastest of 3 repeats) of one run's trials, all in one ``PlanExecutor.trial_batch(n)`` call
(what ``rltops experiment`` does), divided by that run's primitive steps, the
median over runs (µs/trial: the same time over the run's trials);
every configuration first does one untimed warm-up run, so compilation is not in the figure.
A run is a fresh executor (seed = run index) learning from zero, so early, long trials and
late, short ones are both in it.  "same steps as python": the compiled rows' runs took exactly
the Python engine's steps (same seeds, same trials).  "compiled, trial() per call" rows run
the same trials with one ``trial()`` call each: what a user's own loop pays per call.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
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
preload([Engine.COMPILED])  # loads the built kernel module, or builds it first
t2 = time.perf_counter()
print(f"rltops-compile {t1 - t0:.6f} {t2 - t1:.6f} {int('numba' in sys.modules)}")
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
    """Cold (build the kernel module) and warm (load it) wall time, each in a fresh process
    sharing one cache folder."""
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
        match = re.search(r"rltops-compile (\S+) (\S+) (\d)", proc.stdout)
        if proc.returncode != 0 or match is None:
            last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            return [f"compile time: unavailable: {last}"]
        imported, compiled = float(match[1]), float(match[2])
        numba_loaded = "numba imported" if match[3] == "1" else "numba not imported"
        files = sum(1 for p in cache.rglob("*") if p.is_file())
        lines.append(
            f"compiled kernel {label}: {compiled:7.3f} s   (import rltops.exec.core "
            f"{imported:.3f} s, {numba_loaded}, whole process {wall:.2f} s, "
            f"{files} files in the cache)"
        )
    return lines


# -- report ----------------------------------------------------------------------------------


def row(label: str, m: Measured, c_ns: float | None) -> str:
    if m.ns_per_step is None:
        return f"{label:43s} {m.note}"
    ratio = f"{m.ns_per_step / c_ns:8.1f}" if c_ns else f"{'-':>8s}"
    trial = f"{m.us_per_trial:9.1f}" if m.us_per_trial is not None else f"{'-':>9s}"
    note = f"   {m.note}" if m.note else ""
    return f"{label:43s} {m.ns_per_step:9.1f} {m.steps:12d} {ratio} {trial}{note}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs of the compiled engine and C loop")
    ap.add_argument("--trials", type=int, default=400, help="trials per compiled / C run")
    ap.add_argument("--py-runs", type=int, default=3, help="runs of the Python engine")
    ap.add_argument("--py-trials", type=int, default=400, help="trials per Python run")
    ap.add_argument("--quick", action="store_true", help="1 run of 50 trials everywhere")
    ap.add_argument("--no-compile-time", action="store_true", help="skip the compile-time probe")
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
        py_engine, py_note = engine_member("PYTHON")
        compiled_engine, compiled_note = engine_member("COMPILED")
        print()
        print(
            f"{'engine / learner / mode':43s} {'ns/step':>9s} {'steps':>12s} {'× C loop':>8s} "
            f"{'µs/trial':>9s}"
        )
        print(row("C loop / q / monolithic", c_loop, c_ns))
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
        print()
        if compiled_engine is None or args.no_compile_time:
            print(f"compile time: {compiled_note or 'skipped (--no-compile-time)'}")
        else:
            for line in compile_times(tmp):
                print(line)
    print()
    verdicts: list[tuple[str, float | None, str]] = []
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
            verdicts.append((learner, None, why))
        else:
            verdicts.append((learner, m.ns_per_step / c_ns, ""))
    for learner, ratio, why in verdicts:
        if ratio is None:
            print(f"compiled modular {learner}: cannot be judged ({why})")
        else:
            ok = "yes" if ratio <= GOAL_FACTOR else "no"
            print(f"compiled modular {learner}: {ratio:.2f} × C loop (≤ {GOAL_FACTOR:g}: {ok})")
    ratios = [r for _, r, _ in verdicts]
    if any(r is None for r in ratios):
        print("goal (compiled modular C-Trace and Q within 3 × the C loop per step): undecided")
    else:
        holds = all(r is not None and r <= GOAL_FACTOR for r in ratios)
        print(
            "goal (compiled modular C-Trace and Q within 3 × the C loop per step): "
            + ("holds" if holds else "does not hold")
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
