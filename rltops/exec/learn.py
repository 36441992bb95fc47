"""Many independent learning runs of one goal: seeds, processes, results and files.

Run ``r`` draws all its randomness from child ``r`` of
``numpy.random.SeedSequence(seed)``, so a run's trials are the same whether it
runs alone, first or last, in this process or in a worker: results never depend
on ``jobs``.  Each finished run's Q-library is saved (atomically) as soon as it
is done, so an interrupted job keeps every finished run.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rltops.envs import make_environment
from rltops.errors import UsageError
from rltops.exec.executor import ExecutorConfig, PlanExecutor, TrialRecord
from rltops.fileio import atomic_write_text
from rltops.learning import QLibrary
from rltops.model import Domain, Goal

__all__ = [
    "GreedySummary",
    "LearningResult",
    "RunResult",
    "learn",
    "library_dir",
    "write_outputs",
]


@dataclass(frozen=True)
class GreedySummary:
    """Greedy (ε = 0) paths from every state outside the goal, against BFS distances."""

    states: int
    reached: int
    within_3x: int
    mean_length: float
    """Mean greedy path length over the states from which the goal was reached."""
    mean_optimal: float
    """Mean BFS distance over those same states."""
    mean_optimal_all: float
    """Mean BFS distance over every state outside the goal."""

    @property
    def ratio(self) -> float:
        """Greedy over optimal length, over the states that reached the goal."""
        return self.mean_length / self.mean_optimal if self.mean_optimal else math.nan

    @property
    def all_reached(self) -> bool:
        return self.reached == self.states


@dataclass
class RunResult:
    """One run: its trials and (when kept) its Q-library."""

    run: int
    trials: list[TrialRecord]
    seconds: float
    greedy: GreedySummary | None = None
    library: QLibrary | None = None


@dataclass
class LearningResult:
    """The outcome of :func:`learn`: every run's trials, in run order."""

    domain: str
    goal: str
    config: ExecutorConfig
    seed: int
    trials: int
    runs: list[RunResult] = field(default_factory=list)
    seconds: float = 0.0
    interrupted: bool = False

    @property
    def steps(self) -> np.ndarray:
        """``runs × trials`` primitive steps."""
        return np.array([[t.steps for t in r.trials] for r in self.runs], dtype=np.int64)

    @property
    def capped(self) -> int:
        return sum(t.capped for r in self.runs for t in r.trials)

    def summary(self) -> dict[str, Any]:
        """The figures written to ``summary.json``."""
        steps = self.steps
        n = len(self.runs)
        out: dict[str, Any] = {
            "domain": self.domain,
            "goal": self.goal,
            "config": asdict(self.config),
            "seed": self.seed,
            "runs": n,
            "trials": self.trials,
            "seconds": round(self.seconds, 3),
            "interrupted": self.interrupted,
            "capped_trials": self.capped,
        }
        if n:
            total = steps.sum(axis=1)
            first20 = steps[:, : min(20, steps.shape[1])].sum(axis=1)
            out["total_steps_mean"] = float(total.mean())
            out["first_20_trials_steps_mean"] = float(first20.mean())
            out["first_20_trials_steps_se"] = (
                float(first20.std(ddof=1) / math.sqrt(n)) if n > 1 else 0.0
            )
            out["last_20_trials_mean_length"] = float(steps[:, -20:].mean())
            out["steps_per_second"] = float(
                steps.sum() / max(sum(r.seconds for r in self.runs), 1e-9)
            )
            greedy = [r.greedy for r in self.runs if r.greedy is not None]
            if greedy:
                out["greedy"] = {
                    "states": greedy[0].states,
                    "reached_mean": float(np.mean([g.reached for g in greedy])),
                    "within_3x_bfs_mean": float(np.mean([g.within_3x for g in greedy])),
                    "all_reached_runs": sum(g.all_reached for g in greedy),
                    "mean_length_reached": float(np.mean([g.mean_length for g in greedy])),
                    "mean_bfs_distance_reached": float(np.mean([g.mean_optimal for g in greedy])),
                    "mean_bfs_distance_all": greedy[0].mean_optimal_all,
                    "ratio_mean": float(np.mean([g.ratio for g in greedy])),
                }
        return out


def library_dir(root: str | os.PathLike[str], run: int) -> Path:
    """Where run ``run``'s Q-library lives under a ``--save``/``--load`` folder."""
    return Path(root) / f"run-{run:03d}"


def _load_library(root: str | None, run: int) -> QLibrary:
    if root is None:
        return QLibrary()
    base = Path(root)
    if (base / "manifest.json").is_file():
        return QLibrary.load(base)
    per_run = library_dir(base, run)
    if (per_run / "manifest.json").is_file():
        return QLibrary.load(per_run)
    if not base.exists():
        raise UsageError(f"cannot load Q-modules: {base} does not exist")
    raise UsageError(
        f"cannot load Q-modules for run {run}: neither {base} nor {per_run} holds a manifest.json"
    )


def greedy_summary(executor: PlanExecutor) -> GreedySummary | None:
    """Greedy paths from every non-goal state, when the environment knows BFS distances."""
    dist = executor.goal_distances()
    if dist is None:
        return None
    starts = [s for s, d in enumerate(dist) if d > 0]
    if not starts:
        return None
    everyone = [dist[s] for s in starts]
    lengths: list[int] = []
    optimal: list[int] = []
    within = 0
    for s, length in zip(starts, executor.greedy_lengths(starts), strict=True):
        if length >= 0:
            d = dist[s]
            lengths.append(length)
            optimal.append(d)
            if length <= 3 * d:
                within += 1
    mean_len = float(np.mean(lengths)) if lengths else math.nan
    mean_opt = float(np.mean(optimal)) if optimal else math.nan
    return GreedySummary(
        len(everyone), len(lengths), within, mean_len, mean_opt, float(np.mean(everyone))
    )


@dataclass(frozen=True)
class _Job:
    domain: Domain
    goal: str
    config: ExecutorConfig
    trials: int
    run: int
    seed: int
    runs_total: int
    load: str | None
    save: str | None
    keep_library: bool
    evaluate: bool


def _run_one(job: _Job, progress: Callable[[int], None] | None = None) -> RunResult:
    start = time.perf_counter()
    child = np.random.SeedSequence(job.seed).spawn(job.runs_total)[job.run]
    env = make_environment(job.domain)
    library = _load_library(job.load, job.run)
    executor = PlanExecutor(
        job.domain, job.goal, env, job.config, library=library, rng=np.random.default_rng(child)
    )
    records: list[TrialRecord] = []
    for i in range(job.trials):
        records.append(executor.trial())
        if progress is not None:
            progress(i + 1)
    greedy = greedy_summary(executor) if job.evaluate else None
    if job.save is not None:
        library.save(library_dir(job.save, job.run))
    seconds = time.perf_counter() - start
    return RunResult(job.run, records, seconds, greedy, library if job.keep_library else None)


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what Ctrl-C means


def default_jobs() -> int:
    return max(
        1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )


class _Progress:
    """A one-line progress bar on a terminal's stderr; silent otherwise."""

    def __init__(self, label: str, total: int, enabled: bool | None = None) -> None:
        self.label = label
        self.total = total
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._last = -1.0

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if done < self.total and now - self._last < 0.1:
            return
        self._last = now
        width = 30
        filled = int(width * done / max(self.total, 1))
        bar = "█" * filled + "·" * (width - filled)
        sys.stderr.write(f"\r{self.label} {bar} {done}/{self.total}")
        if done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self._last >= 0:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self._last = -1.0


def learn(
    domain: Domain,
    goal: str | Goal,
    config: ExecutorConfig | None = None,
    *,
    trials: int = 400,
    runs: int = 1,
    seed: int = 0,
    jobs: int | None = 1,
    load: str | os.PathLike[str] | None = None,
    save: str | os.PathLike[str] | None = None,
    keep_libraries: bool = True,
    evaluate: bool = True,
    progress: bool | None = None,
    on_run: Callable[[RunResult], None] | None = None,
) -> LearningResult:
    """Learn ``goal`` in ``runs`` independent runs of ``trials`` trials each.

    ``load``: a Q-library folder (one ``manifest.json``) used by every run, or
    a folder of ``run-NNN`` libraries as written by ``save``, one per run.
    ``jobs``: worker processes (``None``: one per core); results do not depend on it.
    ``evaluate``: after learning, follow the greedy policy from every state (tabular
    environments with BFS distances) and summarise it against the optimum.
    A Ctrl-C stops the job: the finished runs are returned, ``interrupted`` set.
    """
    cfg = config or ExecutorConfig()
    goal_name = goal if isinstance(goal, str) else goal.name
    domain.goal(goal_name)  # a clear error before any process starts
    if trials < 1 or runs < 1:
        raise UsageError(f"need at least one trial and one run, not {trials} trials × {runs} runs")
    if domain.environment is None:
        raise UsageError(
            f"domain {domain.name} has no `environment` line: learning needs a world to act in"
        )
    n_jobs = default_jobs() if jobs is None else max(1, jobs)
    result = LearningResult(domain.name, goal_name, cfg, seed, trials)
    jobs_list = [
        _Job(
            domain,
            goal_name,
            cfg,
            trials,
            r,
            seed,
            runs,
            None if load is None else os.fspath(load),
            None if save is None else os.fspath(save),
            keep_libraries,
            evaluate,
        )
        for r in range(runs)
    ]
    start = time.perf_counter()
    done: dict[int, RunResult] = {}
    label = f"{domain.name}:{goal_name}"
    try:
        if n_jobs == 1 or runs == 1:
            for job in jobs_list:
                bar = _Progress(f"{label} run {job.run + 1}/{runs}", trials, progress)
                res = _run_one(job, bar.update)
                done[job.run] = res
                if on_run is not None:
                    on_run(res)
        else:
            bar = _Progress(f"{label} runs", runs, progress)
            _parallel(jobs_list, n_jobs, done, bar, on_run)
    except KeyboardInterrupt:
        result.interrupted = True
    result.runs = [done[r] for r in sorted(done)]
    result.seconds = time.perf_counter() - start
    return result


def _context() -> multiprocessing.context.BaseContext:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (Ctrl-C, or an error)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()


def _parallel(
    jobs: Sequence[_Job],
    n_jobs: int,
    done: dict[int, RunResult],
    bar: _Progress,
    on_run: Callable[[RunResult], None] | None,
) -> None:
    pool = ProcessPoolExecutor(max_workers=n_jobs, mp_context=_context(), initializer=_worker_init)
    futures: dict[Future[RunResult], int] = {}
    try:
        for job in jobs:
            futures[pool.submit(_run_one, job)] = job.run
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                res = fut.result()
                done[res.run] = res
                if on_run is not None:
                    on_run(res)
                bar.update(len(done))
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown()


def write_outputs(
    result: LearningResult, out: str | os.PathLike[str], *, plot: bool = True
) -> list[Path]:
    """``trials.csv``, ``summary.json`` and (with matplotlib) ``curve.png`` in ``out``."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    lines = ["run,trial,steps,capped,successes,failures,tops_used"]
    for run in result.runs:
        for i, t in enumerate(run.trials, 1):
            tops = " ".join(t.tops_used)
            lines.append(
                f"{run.run},{i},{t.steps},{int(t.capped)},{t.successes},{t.failures},{tops}"
            )
    written = [folder / "trials.csv", folder / "summary.json"]
    atomic_write_text(written[0], "\n".join(lines) + "\n")
    atomic_write_text(written[1], json.dumps(result.summary(), indent=2) + "\n")
    if plot and result.runs:
        png = plot_curve(result, folder / "curve.png")
        if png is not None:
            written.append(png)
    return written


def plot_curve(result: LearningResult, path: Path) -> Path | None:
    """Cumulative trial length against trial: mean over runs with a 95 % band (Graph 1's form)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    from rltops.fileio import atomic_write_bytes

    cum = np.cumsum(result.steps, axis=1)
    mean = cum.mean(axis=0)
    x = np.arange(1, cum.shape[1] + 1)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    label = f"{result.goal} ({result.config.learner}{', monolithic' if result.config.monolithic else ''}"
    label += ", concurrent)" if result.config.concurrent else ")"
    ax.plot(x, mean, color="black", lw=1.4, label=label)
    if cum.shape[0] > 1:
        half = 1.96 * cum.std(axis=0, ddof=1) / math.sqrt(cum.shape[0])
        ax.fill_between(
            x, mean - half, mean + half, color="0.75", alpha=0.6, lw=0, label="95 % band"
        )
    ax.set_xlabel("trial")
    ax.set_ylabel("cumulative primitive steps")
    ax.set_title(f"{result.domain}: {len(result.runs)} runs × {result.trials} trials")
    ax.grid(True, color="0.9")
    ax.legend(frameon=False)
    fig.tight_layout()
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path
