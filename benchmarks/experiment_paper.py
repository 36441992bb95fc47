"""Wall time of the full-size `rltops experiment paper` (all four configurations), per engine.

    python benchmarks/experiment_paper.py [--jobs N] [--repeat 3] [--runs R] [--engines compiled,python]

Runs the command as a fresh, warm process (start-up, planning, learning 4 × R × 400 trials,
greedy evaluation of every run, the reports and both plots included) for each engine, side
by side in one run, and prints wall seconds, primitive steps, steps per second, and whether
the two engines wrote the same trials.csv and table.md.  Targets (issue: one core loop):
the default 20 runs in ≤ 1.5 s wall on the compiled engine; ``--runs 1000`` in < 30 s.
A first, untimed run warms the compiled kernel's cache (a cold build takes 10-20 s once).
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_once(engine: str, runs: int | None, jobs: int | None, out: Path) -> float:
    """One whole ``rltops experiment paper`` process; its wall seconds."""
    cmd = [sys.executable, "-m", "rltops", "experiment", "paper", "--out", str(out)]
    cmd += ["--engine", engine]
    if runs:
        cmd += ["--runs", str(runs)]
    if jobs:
        cmd += ["--jobs", str(jobs)]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--runs", type=int, default=None, help="override the definition's 20 runs")
    ap.add_argument("--engines", default="compiled,python")
    args = ap.parse_args()
    engines = [e.strip() for e in args.engines.split(",") if e.strip()]
    target = 30.0 if args.runs and args.runs >= 1000 else 1.5
    print(
        f"rltops experiment paper, {args.runs or 20} runs; {os.cpu_count()} CPUs, load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    outputs: dict[str, dict[str, bytes]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        if "compiled" in engines:
            run_once("compiled", 1, args.jobs, Path(tmp) / "warm-up")
        for engine in engines:
            walls = []
            for i in range(args.repeat):
                out = Path(tmp) / f"{engine}-{i}"
                walls.append(run_once(engine, args.runs, args.jobs, out))
            with open(out / "trials.csv", encoding="utf-8") as handle:
                steps = sum(int(row["steps"]) for row in csv.DictReader(handle))
            outputs[engine] = {n: (out / n).read_bytes() for n in ("trials.csv", "table.md")}
            best = min(walls)
            print(
                f"{engine:9s} best of {args.repeat}: {best:6.2f} s wall (all: "
                + ", ".join(f"{w:.2f}" for w in walls)
                + f"); {steps:,} primitive steps, {steps / best:,.0f} steps/s of wall time"
            )
            if engine == "compiled":
                verdict = "met" if best <= target else "NOT met"
                print(f"          target ≤ {target:g} s wall: {verdict}")
    if len(outputs) > 1:
        first, *rest = outputs.values()
        same = all(other == first for other in rest)
        print("trials.csv and table.md identical across engines: " + ("yes" if same else "NO"))


if __name__ == "__main__":
    main()
