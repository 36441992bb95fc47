"""Many independent learning runs of one goal: seeds, processes, results and files.

Run ``r`` draws all its randomness from child ``r`` of
``numpy.random.SeedSequence(seed)``, so a run's trials are the same whether it
runs alone, first or last, in this process or in a worker: results never depend
on ``jobs`` or on the backend (local processes or Ray tasks).  A run only
computes: its trials and Q-library come back to this process, which saves the
library (atomically) as soon as the run returns, so an interrupted job keeps
every finished run.  Processes, Ray, progress and Ctrl-C are
:mod:`rltops.studies.jobs`'s.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rltops.envs import make_environment
from rltops.errors import UsageError
from rltops.exec.continuous import (
    ContinuousExecutor,
    GreedySuccess,
    make_executor,
    preload_world,
)
from rltops.exec.core import preload
from rltops.exec.executor import ExecutorConfig, PlanExecutor, TrialRecord
from rltops.fileio import atomic_write_text
from rltops.learning import QLibrary
from rltops.model import Domain, Goal
from rltops.render.plots import plot_curve
from rltops.studies.jobs import (
    DEFAULT_BACKEND,
    Backend,
    Dispatch,
    DomainText,
    Tick,
    default_jobs,
    progress_bar,
    run_jobs,
    run_seed,
    stop_pool,
)

__all__ = [
    "GreedySummary",
    "LearningResult",
    "RunResult",
    "default_jobs",  # lives in rltops.studies.jobs; still importable from here
    "learn",
    "library_dir",
    "stop_pool",  # likewise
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
        """Whether the greedy policy reached the goal from every state."""
        return self.reached == self.states


@dataclass
class RunResult:
    """One run: its trials and (when kept) its Q-library."""

    run: int
    trials: list[TrialRecord]
    seconds: float
    greedy: GreedySummary | None = None
    library: QLibrary | None = None
    held_out: GreedySuccess | None = None
    """Continuous worlds: greedy episodes from held-out starts after learning."""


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
        """Trials cut by the step cap, over every run."""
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
            held = [r.held_out for r in self.runs if r.held_out is not None]
            if held:
                lengths = [h.mean_length for h in held if h.reached]
                out["greedy_held_out"] = {
                    "episodes": held[0].episodes,
                    "reached_mean": float(np.mean([h.reached for h in held])),
                    "mean_length_reached": float(np.mean(lengths)) if lengths else None,
                }
        return out

    def timing(self) -> dict[str, Any]:
        """Wall time, written apart (``timing.json``): ``summary.json`` is the same on any backend."""
        busy = sum(r.seconds for r in self.runs)
        return {
            "seconds": round(self.seconds, 3),
            "steps_per_second": float(self.steps.sum() / max(busy, 1e-9)) if self.runs else 0.0,
        }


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


def greedy_summary(executor: PlanExecutor | ContinuousExecutor) -> GreedySummary | None:
    """Greedy paths from every non-goal state, when the environment knows BFS distances."""
    if isinstance(executor, ContinuousExecutor):
        return None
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
    domain: DomainText
    goal: str
    config: ExecutorConfig
    trials: int
    run: int
    seed: int
    runs_total: int
    start: QLibrary | None  # read by the driver and sent: a worker needs no shared disk
    evaluate: bool
    keep_library: bool  # returned to the driver: kept, or saved there


HELD_OUT = 20
"""Greedy episodes from held-out starts a continuous world's run is evaluated on (the same
starts for every run of a seed: ``ContinuousExecutor.greedy_success``)."""

TRIAL_CHUNK = 50
"""Trials run per call to the loop (results do not depend on it; progress moves per chunk)."""


def _run_one(job: _Job, tick: Tick) -> RunResult:
    start = time.perf_counter()
    domain = job.domain.load()
    env = make_environment(domain)
    library = job.start if job.start is not None else QLibrary()
    executor = make_executor(
        domain,
        job.goal,
        env,
        job.config,
        library=library,
        rng=np.random.default_rng(run_seed(job.seed, job.run, job.runs_total)),
    )
    records: list[TrialRecord] = []
    for first in range(0, job.trials, TRIAL_CHUNK):
        chunk = executor.trials(min(TRIAL_CHUNK, job.trials - first))
        records.extend(chunk)
        for _ in chunk:
            tick()
    greedy = greedy_summary(executor) if job.evaluate else None
    held_out = None
    if job.evaluate and isinstance(executor, ContinuousExecutor):
        held_out = executor.greedy_success(HELD_OUT, cap=job.config.step_cap)
    seconds = time.perf_counter() - start
    return RunResult(
        job.run, records, seconds, greedy, library if job.keep_library else None, held_out
    )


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
    backend: Backend | str = DEFAULT_BACKEND,
    address: str | None = None,
) -> LearningResult:
    """Learn ``goal`` in ``runs`` independent runs of ``trials`` trials each.

    ``load``: a Q-library folder (one ``manifest.json``) used by every run, or
    a folder of ``run-NNN`` libraries as written by ``save``, one per run.
    ``jobs``: worker processes (``None``: one per core); results do not depend on it.
    ``evaluate``: after learning, follow the greedy policy from every state (tabular
    environments with BFS distances) and summarise it against the optimum, or from
    :data:`HELD_OUT` held-out starts (continuous worlds).
    ``progress``: a bar of trials on stderr (``None``: when stderr is a terminal).
    ``backend``/``address``: local processes or Ray tasks (:class:`rltops.studies.jobs.Dispatch`);
    the numbers do not depend on it.
    A Ctrl-C (or SIGTERM) stops the job: the finished runs are returned, ``interrupted`` set.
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
    dispatch = Dispatch(Backend(backend), default_jobs() if jobs is None else max(1, jobs), address)
    result = LearningResult(domain.name, goal_name, cfg, seed, trials)
    sent = DomainText.of(domain)
    source = None if load is None else os.fspath(load)
    todo = [
        _Job(
            sent,
            goal_name,
            cfg,
            trials,
            r,
            seed,
            runs,
            None if source is None else _load_library(source, r),
            evaluate,
            keep_libraries or save is not None,
        )
        for r in range(runs)
    ]
    start = time.perf_counter()
    finished = 0
    with progress_bar(f"{domain.name}:{goal_name}", runs * trials, progress, unit="trial") as bar:

        def done(res: RunResult) -> None:
            nonlocal finished
            if not keep_libraries:
                res.library = None
            finished += 1
            bar.update(finished * trials - bar.n)  # a worker's run arrives whole
            if on_run is not None:
                on_run(res)

        def tick() -> None:
            bar.update(1)

        preload([cfg.engine])  # the compiled kernel loaded once, before the workers fork
        preload_world(domain, [cfg.engine])  # likewise a continuous world's compiled loop

        def write(res: RunResult) -> None:  # a run's library, saved here
            if save is not None and res.library is not None:
                res.library.save(library_dir(save, res.run))

        outcome = run_jobs(
            _run_one,
            todo,
            dispatch=dispatch,
            on_done=done,
            on_tick=tick,
            write=None if save is None else write,
        )
    result.runs = sorted(outcome.results, key=lambda r: r.run)
    result.interrupted = outcome.interrupted
    result.seconds = time.perf_counter() - start
    return result


def write_outputs(
    result: LearningResult, out: str | os.PathLike[str], *, plot: bool = True
) -> list[Path]:
    """``trials.csv``, ``summary.json``, ``timing.json`` and (with matplotlib) ``curve.png``."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    table = io.StringIO()
    writer = csv.writer(table, lineterminator="\n")  # quotes a field that needs it: go(2,4)
    writer.writerow(["run", "trial", "steps", "capped", "successes", "failures", "tops_used"])
    for run in result.runs:
        writer.writerows(
            (run.run, i, t.steps, int(t.capped), t.successes, t.failures, " ".join(t.tops_used))
            for i, t in enumerate(run.trials, 1)
        )
    written = [folder / "trials.csv", folder / "summary.json", folder / "timing.json"]
    atomic_write_text(written[0], table.getvalue())
    atomic_write_text(written[1], json.dumps(result.summary(), indent=2) + "\n")
    atomic_write_text(written[2], json.dumps(result.timing()) + "\n")
    if plot and result.runs:
        cfg = result.config
        label = f"{result.goal} ({cfg.learner}{', monolithic' if cfg.monolithic else ''}"
        label += ", concurrent)" if cfg.concurrent else ")"
        title = f"{result.domain}: {len(result.runs)} runs × {result.trials} trials"
        png = plot_curve(np.cumsum(result.steps, axis=1), label, title, folder / "curve.png")
        if png is not None:
            written.append(png)
    return written
