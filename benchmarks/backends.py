"""Wall time of one sweep on the local backend (1 and 2 processes) and on Ray (2 CPUs).

The sweep is ``experiments/sweep_max_segment.toml`` (12 points × 2 configurations
× 20 runs = 480 runs of 400 trials; ``--runs`` scales it).  Ray's start-up
(``ray.init`` of a local instance) is timed apart, before its sweep, and its
per-task overhead is measured on empty tasks, against the process pool's::

    .venv/bin/python benchmarks/backends.py [--runs 20] [--trials 400] [--engine auto]
        [--repeat 3] [--tasks 400]

Every sweep's ``results.csv`` is compared byte for byte with the first one's.
"""

from __future__ import annotations

import argparse
import logging
import shutil
import sys
import tempfile
import time
from pathlib import Path

from rltops.exec.core import Engine
from rltops.studies.jobs import Dispatch, Tick, run_jobs
from rltops.studies.sweep import load_sweep, run_sweep, with_sweep_overrides

ROOT = Path(__file__).resolve().parent.parent
SWEEP = ROOT / "experiments" / "sweep_max_segment.toml"


def _nothing(job: int, tick: Tick) -> int:
    """An empty job: what a task costs beyond its work."""
    return job


def _sweep_seconds(
    size: tuple[int, int, str], out: Path, repeat: int, **how: object
) -> tuple[float, bytes]:
    """The fastest of ``repeat`` whole sweeps (fresh folder each time) and its results.csv."""
    runs, trials, engine = size
    sweep = with_sweep_overrides(load_sweep(SWEEP), runs=runs, trials=trials, engine=Engine(engine))
    best = float("inf")
    data = b""
    for _ in range(repeat):
        shutil.rmtree(out, ignore_errors=True)
        start = time.perf_counter()
        run_sweep(sweep, out, plot=False, progress=False, **how)  # type: ignore[arg-type]
        best = min(best, time.perf_counter() - start)
        data = (out / "results.csv").read_bytes()
    return best, data


def _per_task(tasks: int, dispatch: Dispatch) -> float:
    """Seconds per empty job through the runner (after one warm-up batch)."""
    run_jobs(_nothing, list(range(8)), dispatch=dispatch)
    start = time.perf_counter()
    run_jobs(_nothing, list(range(tasks)), dispatch=dispatch)
    return (time.perf_counter() - start) / tasks


def main() -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20, help="runs per point and configuration")
    parser.add_argument("--trials", type=int, default=400, help="trials per run")
    parser.add_argument(
        "--engine", choices=[e.value for e in Engine], default="auto", help="the trial loop"
    )
    parser.add_argument("--repeat", type=int, default=3, help="sweeps per backend; the fastest")
    parser.add_argument("--tasks", type=int, default=400, help="empty tasks for the overhead")
    args = parser.parse_args()
    try:
        import ray
    except ImportError:
        print("benchmarks/backends.py needs Ray: pip install 'rltops[ray]'", file=sys.stderr)
        return 1
    n_runs = len(load_sweep(SWEEP).points) * 2 * args.runs
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        size = (args.runs, args.trials, args.engine)
        _sweep_seconds(
            (1, 5, args.engine), base / "warm", 1, jobs=1
        )  # the compiled kernel loaded/built once
        rows: list[tuple[str, float]] = []
        local1, ref = _sweep_seconds(size, base / "l1", args.repeat, jobs=1)
        rows.append(("local --jobs 1", local1))
        local2, data = _sweep_seconds(size, base / "l2", args.repeat, jobs=2)
        assert data == ref, "local --jobs 2 differs from --jobs 1"
        rows.append(("local --jobs 2", local2))
        pool_task = _per_task(args.tasks, Dispatch("local", 2))
        start = time.perf_counter()
        ray.init(num_cpus=2, include_dashboard=False, logging_level=logging.WARNING)
        startup = time.perf_counter() - start
        try:
            ray_sweep, data = _sweep_seconds(size, base / "ray", args.repeat, backend="ray", jobs=2)
            assert data == ref, "Ray differs from local"
            ray_task = _per_task(args.tasks, Dispatch("ray", 2))
        finally:
            ray.shutdown()
        rows.append(("ray, 2 CPUs (instance already up)", ray_sweep))
    print(
        f"sweep {SWEEP.name}: {n_runs} runs × {args.trials} trials, engine {args.engine}; "
        f"fastest of {args.repeat}"
    )
    print("| backend | wall s | runs/s | vs local --jobs 1 |")
    print("| --- | ---: | ---: | ---: |")
    for name, secs in rows:
        print(f"| {name} | {secs:.2f} | {n_runs / secs:.1f} | {local1 / secs:.2f}x |")
    print(f"Ray start-up (ray.init, local instance, 2 CPUs): {startup:.2f} s")
    print(
        f"per-task overhead, empty tasks: Ray {ray_task * 1e3:.2f} ms, process pool "
        f"{pool_task * 1e3:.2f} ms"
    )
    print(f"Ray's extra per run in this sweep: {(ray_sweep - local2) / n_runs * 1e3:+.2f} ms")
    print("results.csv identical on every backend: yes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
