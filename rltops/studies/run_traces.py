"""Traces from rltops's own runs: each run's TOP executions, at the TOP level, as a trace file.

``rltops learn … --traces FILE.jsonl`` (``learn(…, traces=True)`` then :func:`write_run_traces`)
writes what the executors recorded (:class:`~rltops.exec.statistics.ExecutionLog`) in the trace
format of :mod:`rltops.learning.traces`, so that ``rltops induce`` learns the TOPs' pre-images and
effects from what the world did (docs/induce.md, "Traces from rltops runs").

* One trace per distinct **successful** execution of a run: two states, the labelled atoms where
  the TOP started and where it ended, and one action, the ground TOP (its schema and arguments,
  as the domain's TOP signatures name it).  The log counts executions rather than keeping their
  order (a million-step run keeps a few hundred keys), so a trial's executions are not chained
  into one trace; SAM reads each transition on its own (intersections and unions, which repeats
  do not change), so nothing it learns from is lost.
* Failed and interrupted executions are left out: the TOP did not complete its action, so the
  step is no valid transition of it (their counts are in ``top_stats.json`` and the
  contradiction report).
* Traces are in run order, each run's sorted by the TOP's name and the atoms' text: the same
  file for a seed on every engine and for any ``--jobs``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from rltops.learning.traces import Trace, write_traces
from rltops.studies.learn import LearningResult

__all__ = ["RunTraces", "run_traces", "write_run_traces"]

KIND = "run"
"""The ``kind`` of a trace made from a run (``rltops traces`` writes ``walk`` and ``plan``)."""


@dataclass(frozen=True)
class RunTraces:
    """A learning result's traces and what was left out of them, for the command's report."""

    traces: tuple[Trace, ...]
    successes: int
    """Successful executions written (a trace stands for one or more of them)."""
    failures: int
    """Failed executions left out."""
    interrupted: int
    """Interrupted executions left out."""
    runs: int


def run_traces(result: LearningResult) -> RunTraces:
    """The traces of ``result``'s runs (learnt with ``traces=True``): one per distinct
    successful TOP execution of each run, named ``run-NNN/K``."""
    traces: list[Trace] = []
    counts = {"success": 0, "failure": 0, "interrupted": 0}
    for run in result.runs:
        k = 0
        for e in run.executions:
            counts[e.outcome] += e.count
            if e.outcome != "success":
                continue
            k += 1
            traces.append(
                Trace(
                    f"run-{run.run:03d}/{k}",
                    (e.start, e.end),
                    (e.action,),
                    problem=f"{result.domain} goal {result.goal} run {run.run}",
                    kind=KIND,
                )
            )
    return RunTraces(
        tuple(traces), counts["success"], counts["failure"], counts["interrupted"], len(result.runs)
    )


def write_run_traces(path: str | os.PathLike[str], result: LearningResult) -> RunTraces:
    """Write :func:`run_traces` of ``result`` to ``path`` atomically; what was written."""
    found = run_traces(result)
    write_traces(path, result.domain, found.traces, facts_once=False)
    return found
