"""One job body for ``rltops learn``, ``rltops experiment`` and ``rltops sweep``.

A job is one run of one configuration: a sequence of phases (goals) learnt one
after the other with one Q-library, optionally starting from another run's
library.  ``rltops learn`` is the one-phase case of a configuration named
``learn``; an experiment's (configuration, run) and a sweep point's are the same
job, so the three give the same trials for the same settings and seed (a test
holds it).

Seeding, the one scheme, as a :class:`numpy.random.SeedSequence` tree::

    SeedSequence(seed, spawn_key=(crc32(configuration name), run))   # the job
      ├── .spawn(phases)[0]  → default_rng → phase 0's executor (trials, ε coins,
      │                                       starts, greedy evaluation)
      ├── .spawn(phases)[1]  → phase 1's …
      …

so a job's numbers depend only on the seed, the configuration's name, the run
index and the settings: not on ``--jobs``, the backend, the order jobs run in,
or which other configurations the study holds.  A job only computes; its
record, its trials and its library come back to the driver, which writes them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from rltops.envs import make_environment
from rltops.exec.core import TrialRecord
from rltops.exec.executor import ExecutorConfig
from rltops.exec.factory import make_executor
from rltops.exec.statistics import TopExecution
from rltops.learning import QLibrary
from rltops.learning.top_stats import StatisticsTable
from rltops.studies.dispatch import Tick, no_tick
from rltops.studies.jobs import DomainText, keyed_seed
from rltops.studies.metrics import HELD_OUT, greedy_summary
from rltops.studies.records import PhaseRecord, RunRecord

__all__ = ["LEARN", "TRIAL_CHUNK", "Job", "JobResult", "PhaseSpec", "job_seeds", "run_job"]

LEARN = "learn"
"""The configuration name ``rltops learn``'s runs are seeded under."""

TRIAL_CHUNK = 50
"""Trials run per call to the loop while someone watches the progress (results do not depend
on it; progress moves per chunk); a job nobody watches (:func:`rltops.studies.dispatch.no_tick`: local workers and Ray tasks)
runs each phase in one call, which saves the loop's set-up per call."""


@dataclass(frozen=True)
class PhaseSpec:
    """One goal learnt for ``trials`` trials; ``record``: its trials are the configuration's curve."""

    goal: str
    trials: int
    config: ExecutorConfig
    record: bool = True


@dataclass(frozen=True)
class Job:
    """One (configuration, run): everything a worker needs, with no shared disk."""

    domain: DomainText
    name: str
    """The configuration's name: the key of the job's seed."""
    phases: tuple[PhaseSpec, ...]
    run: int
    seed: int
    start: QLibrary | None = None
    """The library the run starts from (read by the driver and sent); ``None``: empty."""
    evaluate: bool = True
    """Evaluate greedily at the end of each recorded phase (:mod:`rltops.studies.metrics`)."""
    details: bool = False
    """Return every recorded trial's :class:`TrialRecord` (TOPs used, rewards), not only steps."""
    keep_library: bool = True
    """Send the final library back (``False``: an empty one, when the driver neither keeps
    nor saves it, so a worker does not ship tables nobody reads)."""
    folder: int = 0
    """Which of the results folders run together (a sweep's points) the run belongs to."""
    fingerprint: str = ""
    """What the run depends on, hashed: written into its record."""
    executions: bool = False
    """Return the learning trials' TOP executions at the TOP level (``rltops learn --traces``)."""


@dataclass(frozen=True)
class JobResult:
    """What a job sends back: its record, its final library and (with ``details``) its trials."""

    folder: int
    record: RunRecord
    library: QLibrary
    trials: tuple[TrialRecord, ...] = ()
    statistics: StatisticsTable = field(default_factory=StatisticsTable)
    """What each TOP's executions did in this job's learning trials (every phase's), counted;
    the library's :attr:`~rltops.learning.QLibrary.statistics` add them to what it had."""
    executions: tuple[TopExecution, ...] = ()
    """With :attr:`Job.executions`: each phase's TOP executions, in phase order (each phase's
    sorted as :meth:`~rltops.exec.statistics.ExecutionLog.executions` sorts them)."""


def job_seeds(seed: int, name: str, run: int, phases: int) -> list[np.random.SeedSequence]:
    """The seeds of a job's phases: the tree in this module's docstring."""
    return keyed_seed(seed, name, run).spawn(phases)


def run_job(job: Job, tick: Tick) -> JobResult:
    """Run the job's phases one after the other on one library; ``tick()`` once per trial."""
    start = time.perf_counter()
    domain = job.domain.load()
    env = make_environment(domain)
    library = job.start if job.start is not None else QLibrary()
    phases: list[PhaseRecord] = []
    details: list[TrialRecord] = []
    statistics = StatisticsTable()
    executions: list[TopExecution] = []
    seeds = job_seeds(job.seed, job.name, job.run, len(job.phases))
    for phase, seed in zip(job.phases, seeds, strict=True):
        executor = make_executor(
            domain, phase.goal, env, phase.config, library=library, rng=np.random.default_rng(seed)
        )
        steps: list[int] = []
        capped: list[bool] = []
        chunk = max(1, phase.trials) if tick is no_tick else TRIAL_CHUNK
        for first in range(0, phase.trials, chunk):
            batch = executor.trial_batch(min(chunk, phase.trials - first))
            steps += batch.steps.tolist()
            capped += batch.capped.tolist()
            if job.details and phase.record:
                details += batch.records()
            for _ in range(len(batch)):
                tick()
        seen = executor.statistics()  # before the greedy evaluation: learning trials only
        statistics = statistics.merge(seen)
        if job.executions:
            executions += executor.top_executions()
        library.statistics = library.statistics.merge(seen)
        evaluate = job.evaluate and phase.record
        greedy = greedy_summary(executor) if evaluate else None
        held_out = None
        if evaluate and executor.capabilities.held_out:  # continuous worlds
            held_out = executor.greedy_success(HELD_OUT, cap=phase.config.step_cap)
        phases.append(
            PhaseRecord(phase.goal, phase.record, tuple(steps), tuple(capped), greedy, held_out)
        )
    seconds = time.perf_counter() - start
    record = RunRecord(job.name, job.run, seconds, tuple(phases), job.fingerprint)
    kept = library if job.keep_library else QLibrary()
    return JobResult(job.folder, record, kept, tuple(details), statistics, tuple(executions))
