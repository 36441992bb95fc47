"""Many independent learning runs of one goal: ``rltops learn``'s driver.

A ``learn`` run is the one-phase job of :mod:`rltops.studies.job`, under the
configuration name ``learn``: run ``r`` draws all its randomness from
``SeedSequence(seed, spawn_key=(crc32("learn"), r)).spawn(1)[0]``, so ``rltops
learn`` and a one-configuration experiment named ``learn`` with the same
settings and seed give the same trials, and a run's trials are the same whether
it runs alone, first or last, in this process or in a worker, on local
processes or Ray.  A run only computes: its trials and Q-library come back to
this process, which saves the library (atomically) as soon as the run returns,
so an interrupted job keeps every finished run.  Processes, Ray, progress and
Ctrl-C are :mod:`rltops.studies.jobs`'s.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import io
import json
import os
import re
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, TypedDict, Unpack

import numpy as np

from rltops.errors import UsageError
from rltops.exec.continuous import GreedySuccess
from rltops.exec.executor import ExecutorConfig, TrialRecord
from rltops.exec.statistics import TopExecution
from rltops.fileio import (
    MAX_SMALL_RECORD_BYTES,
    atomic_write_text,
    folder_lock,
    read_regular_text,
    remove_leftovers,
    writable_folder,
)
from rltops.learning import QLibrary
from rltops.learning.top_stats import FILE_NAME as STATS_FILE
from rltops.learning.top_stats import StatisticsTable
from rltops.model import Domain, Goal
from rltops.render.plots import plot_curve
from rltops.studies.cells import csv_text
from rltops.studies.contradictions import Contradiction, contradictions
from rltops.studies.job import LEARN, Job, JobResult, PhaseSpec, run_job
from rltops.studies.jobs import (
    DEFAULT_BACKEND,
    Backend,
    Dispatch,
    DomainText,
    compile_ahead,
    default_jobs,
    progress_bar,
    run_jobs,
    stop_pool,
)
from rltops.studies.metrics import (
    GreedySummary,
    curve_figures,
    greedy_figures,
    held_out_figures,
)
from rltops.studies.tracking import Evaluation, Tracker

__all__ = [
    "GreedySummary",
    "LearningResult",
    "RunResult",
    "default_jobs",  # lives in rltops.studies.jobs; still importable from here
    "learn",
    "library_dir",
    "library_folder",
    "stop_pool",  # likewise
    "write_outputs",
]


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
    statistics: StatisticsTable = field(default_factory=StatisticsTable)
    """What each TOP's executions did in this run's trials, counted (docs/contradictions.md)."""
    executions: tuple[TopExecution, ...] = ()
    """With the ``traces`` option: this run's TOP executions at the TOP level, counted
    (:func:`rltops.studies.run_traces.run_traces` writes them as traces)."""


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
    compile_seconds: float = 0.0
    """Of ``seconds``, those spent compiling (or loading) the compiled code before the runs
    began: in no throughput and no progress estimate."""
    contradictions: list[Contradiction] = field(default_factory=list)
    """Where the runs' executions contradict the domain (docs/contradictions.md)."""

    @property
    def steps(self) -> np.ndarray:
        """``runs × trials`` primitive steps."""
        return np.array([[t.steps for t in r.trials] for r in self.runs], dtype=np.int64)

    @property
    def statistics(self) -> StatisticsTable:
        """Every run's execution statistics, merged (what ``top_stats.json`` holds)."""
        return StatisticsTable.merge_all(r.statistics for r in self.runs)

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
            "contradictions": [c.to_json() for c in self.contradictions],
            "top_stats": self.statistics.summary(),
        }
        if n:
            out |= curve_figures(steps)
            out |= greedy_figures([r.greedy for r in self.runs if r.greedy is not None])
            out |= held_out_figures([r.held_out for r in self.runs if r.held_out is not None])
        return out

    def timing(self) -> dict[str, Any]:
        """Wall time, written apart (``timing.json``): ``summary.json`` is the same on any backend."""
        busy = sum(r.seconds for r in self.runs)  # the runs' own time: no compiling in it
        return {
            "seconds": round(self.seconds, 3),
            "steps_per_second": float(self.steps.sum() / max(busy, 1e-9)) if self.runs else 0.0,
            "compile_seconds": round(self.compile_seconds, 3),
        }


def library_dir(root: str | os.PathLike[str], run: int) -> Path:
    """Where run ``run``'s Q-library lives under a ``--save``/``--load`` folder."""
    return Path(root) / f"run-{run:03d}"


def _load_library(root: str | None, run: int) -> QLibrary:
    if root is None:
        return QLibrary()
    base = Path(root)
    if (base / "manifest.json").exists():  # not is_file: a FIFO there is refused by name
        return QLibrary.load(base)
    per_run = library_dir(base, run)
    if (per_run / "manifest.json").exists():
        return QLibrary.load(per_run)
    if not base.exists():
        raise UsageError(f"cannot load Q-modules: {base} does not exist")
    raise UsageError(
        f"cannot load Q-modules for run {run}: neither {base} nor {per_run} holds a manifest.json"
    )


def _result(res: JobResult, keep_library: bool) -> RunResult:
    """A finished job as ``learn`` reports it: its one phase's trials and evaluations."""
    phase = res.record.phases[0]
    library = res.library if keep_library else None
    return RunResult(
        res.record.run,
        list(res.trials),
        res.record.seconds,
        phase.greedy,
        library,
        phase.held_out,
        res.statistics,
        res.executions,
    )


class LearnOptions(TypedDict, total=False):
    """:func:`learn`'s options beyond the study itself: files, evaluation, progress, backend."""

    load: str | os.PathLike[str] | None
    """A Q-library folder (one ``manifest.json``) used by every run, or a folder of
    ``run-NNN`` libraries as written by ``save``, one per run."""
    save: str | os.PathLike[str] | None
    """Save each run's Q-library in ``save/run-NNN`` as the run returns."""
    keep_libraries: bool
    """Keep each run's library in its :class:`RunResult` (default true)."""
    evaluate: bool
    """After learning, follow the greedy policy from every state (tabular worlds with BFS
    distances) or from :data:`~rltops.studies.metrics.HELD_OUT` held-out starts (continuous
    worlds), and summarise it (default true)."""
    progress: bool | None
    """A bar of trials on stderr (``None``, the default: when stderr is a terminal)."""
    on_run: Callable[[RunResult], None] | None
    """Called with each run as it finishes."""
    backend: Backend | str
    """Local processes (default) or Ray tasks: the numbers do not depend on it."""
    address: str | None
    """The Ray cluster's address (``None``: a local Ray instance)."""
    tensorboard: str | os.PathLike[str] | None
    """Log each run to TensorBoard in ``tensorboard/learn/run-NNN`` as it finishes, and the
    TR-tree once (:mod:`rltops.studies.tracking`, the ``track`` extra)."""
    traces: bool
    """Keep each run's TOP executions in its :class:`RunResult` (``executions``), for
    :func:`rltops.studies.run_traces.run_traces` (default false)."""
    learner: str
    """The learner, over the configuration's (``learn(domain, goal, learner="dqn")``: the
    neural engine, docs/deep.md)."""


def _checked(domain: Domain, goal: str | Goal, trials: int, runs: int) -> str:
    """The goal's name, after the checks that need no process: a clear error first."""
    goal_name = goal if isinstance(goal, str) else goal.name
    domain.goal(goal_name)
    if trials < 1 or runs < 1:
        raise UsageError(f"need at least one trial and one run, not {trials} trials × {runs} runs")
    if domain.environment is None:
        raise UsageError(
            f"domain {domain.name} has no `environment` line: learning needs a world to act in"
        )
    return goal_name


def learn(
    domain: Domain,
    goal: str | Goal,
    config: ExecutorConfig | None = None,
    *,
    trials: int = 400,
    runs: int = 1,
    seed: int = 0,
    jobs: int | None = 1,
    **options: Unpack[LearnOptions],
) -> LearningResult:
    """Learn ``goal`` in ``runs`` independent runs of ``trials`` trials each: the one-phase job
    of :mod:`rltops.studies.job` per run (``jobs``: worker processes, ``None`` one per core;
    results do not depend on it).  ``options``: :class:`LearnOptions`.  A Ctrl-C (or SIGTERM)
    stops it: the finished runs are returned, ``interrupted`` set.
    """
    cfg = config or ExecutorConfig()
    if "learner" in options:
        cfg = dataclasses.replace(cfg, learner=options["learner"])  # type: ignore[arg-type]
    goal_name = _checked(domain, goal, trials, runs)
    load, save = options.get("load"), options.get("save")
    keep = options.get("keep_libraries", True)
    on_run = options.get("on_run")
    workers = default_jobs() if jobs is None else max(1, jobs)
    dispatch = Dispatch(
        Backend(options.get("backend", DEFAULT_BACKEND)), workers, options.get("address")
    )
    result = LearningResult(domain.name, goal_name, cfg, seed, trials)
    sent = DomainText.of(domain)
    phases = (PhaseSpec(goal_name, trials, cfg),)
    tracker = _tracker(options.get("tensorboard"), domain, goal_name)
    evaluate = options.get("evaluate", True)
    wanted = keep or save is not None or tracker is not None
    todo = [
        Job(sent, LEARN, phases, r, seed, _start(load, r), evaluate=evaluate, details=True,
            keep_library=wanted, executions=options.get("traces", False))
        for r in range(runs)
    ]  # fmt: skip
    start = time.perf_counter()
    # compiled (or loaded) before the workers fork and before the bar starts: its ETA and the
    # throughput leave it out; a cold cache is announced first
    result.compile_seconds = compile_ahead([cfg.engine], [domain])
    label = f"{domain.name}:{goal_name}"
    with (
        library_folder(save, _save_fingerprint(sent, phases[0], seed)),
        progress_bar(label, runs * trials, options.get("progress"), unit="trial") as bar,
    ):
        finished: list[RunResult] = []

        def done(res: JobResult) -> None:
            if tracker is not None:  # here, from the finished record: not in a worker
                tracker.log_run(
                    res.record, phases, res.trials, evaluation=Evaluation(domain, res.library, seed)
                )
            finished.append(_result(res, keep))
            bar.update(len(finished) * trials - bar.n)  # a worker's run arrives whole
            if on_run is not None:
                on_run(finished[-1])

        def write(res: JobResult) -> None:  # a run's library, saved here
            if save is not None:
                res.library.save(library_dir(save, res.record.run))

        def tick() -> None:
            bar.update(1)

        outcome = run_jobs(
            run_job,
            todo,
            dispatch=dispatch,
            on_done=done,
            on_tick=tick,
            write=None if save is None else write,
        )
    result.runs = sorted(finished, key=lambda r: r.run)
    result.interrupted = outcome.interrupted
    result.contradictions = contradictions(result.statistics, domain)
    result.seconds = time.perf_counter() - start
    return result


def _tracker(root: str | os.PathLike[str] | None, domain: Domain, goal: str) -> Tracker | None:
    """``--tensorboard``'s writer (checked before any run starts), the TR-tree logged once."""
    if root is None:
        return None
    tracker = Tracker(root)
    tracker.log_trees(domain, [goal])
    return tracker


SAVE_FINGERPRINT = "fingerprint.json"
"""In a ``--save`` folder: what its ``run-NNN`` libraries were learnt from (hashed)."""

_RUN_FOLDER = re.compile(r"run-\d{3,}")


def _save_fingerprint(domain: DomainText, phase: PhaseSpec, seed: int) -> dict[str, str]:
    """What a ``--save`` folder's libraries depend on: rltops and its draws, the domain's
    canonical text, the goal, the learning settings, trials and seed (not the number of runs:
    run ``r`` learns the same whatever the count)."""
    from rltops import __version__
    from rltops.exec.core import DRAWS

    study = json.dumps(
        [phase.goal, phase.trials, seed, asdict(phase.config)], sort_keys=True, default=str
    )
    return {
        "study": "learn",
        "rltops": __version__,
        "draws": str(DRAWS),
        "domain": hashlib.sha256(domain.text.encode("utf-8")).hexdigest(),
        "settings": hashlib.sha256(study.encode("utf-8")).hexdigest(),
    }


@contextlib.contextmanager
def library_folder(
    save: str | os.PathLike[str] | None, fingerprint: dict[str, str]
) -> Iterator[Path | None]:
    """Hold a ``--save`` folder for a study (its lock: a second writer is refused, naming its
    pid) and claim it: a folder whose ``run-NNN`` libraries another study wrote (another
    domain, goal or settings: its :data:`SAVE_FINGERPRINT` differs) is refused, as ``--out``
    refuses another experiment's results, rather than mixed; libraries with no such record
    (saved by an earlier rltops) are said so on stderr, and the folder is claimed."""
    if save is None:
        yield None
        return
    folder = writable_folder(save, "--save")
    with folder_lock(folder, "--save"):
        remove_leftovers(folder, depth=0)  # a save killed mid-write left its staging folder
        marker = folder / SAVE_FINGERPRINT
        runs = sorted(p.name for p in folder.iterdir() if _RUN_FOLDER.fullmatch(p.name))
        try:
            old: object = json.loads(read_regular_text(marker, MAX_SMALL_RECORD_BYTES))
        except FileNotFoundError:
            old = None
        except (OSError, ValueError, RecursionError):
            old = {}
        if runs and old is None:  # saved by an rltops that kept no record: said, not refused
            print(
                f"WARNING: --save {folder} holds {len(runs)} Q-libraries ({runs[0]} …) with no "
                "record of what learnt them (saved before rltops kept one): this study's runs "
                "replace theirs, any others stay beside them",
                file=sys.stderr,
            )
        elif runs and old != fingerprint:
            raise UsageError(
                f"--save {folder} holds {len(runs)} Q-libraries ({runs[0]} …) learnt by another "
                "study (another domain, goal, settings or rltops): new runs would be mixed with "
                "them; use another --save, or remove them first"
            )
        atomic_write_text(marker, json.dumps(fingerprint, indent=2) + "\n")
        yield folder


def _start(load: str | os.PathLike[str] | None, run: int) -> QLibrary | None:
    """The library run ``run`` starts from: read here and sent, a worker needs no shared disk."""
    return None if load is None else _load_library(os.fspath(load), run)


def write_outputs(
    result: LearningResult, out: str | os.PathLike[str], *, plot: bool = True
) -> list[Path]:
    """``trials.csv``, ``summary.json``, ``timing.json``, ``top_stats.json`` (every run's
    execution statistics, merged) and (with matplotlib) ``curve.png``."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    table = io.StringIO()
    writer = csv.writer(table, lineterminator="\n")  # quotes a field that needs it: go(2,4)
    writer.writerow(["run", "trial", "steps", "capped", "successes", "failures", "tops_used"])
    for run in result.runs:
        writer.writerows(
            (
                run.run,
                i,
                t.steps,
                int(t.capped),
                t.successes,
                t.failures,
                csv_text(" ".join(t.tops_used)),
            )
            for i, t in enumerate(run.trials, 1)
        )
    written = [folder / "trials.csv", folder / "summary.json", folder / "timing.json"]
    atomic_write_text(written[0], table.getvalue())
    atomic_write_text(written[1], json.dumps(result.summary(), indent=2) + "\n")
    atomic_write_text(written[2], json.dumps(result.timing()) + "\n")
    statistics = result.statistics
    if len(statistics):
        statistics.save(folder / STATS_FILE)
        written.append(folder / STATS_FILE)
    if plot and result.runs:
        cfg = result.config
        label = f"{result.goal} ({cfg.learner}{', monolithic' if cfg.monolithic else ''}"
        label += ", concurrent)" if cfg.concurrent else ")"
        title = f"{result.domain}: {len(result.runs)} runs × {result.trials} trials"
        png = plot_curve(np.cumsum(result.steps, axis=1), label, title, folder / "curve.png")
        if png is not None:
            written.append(png)
    return written
