"""The one job runner of ``learn`` and ``experiment``: processes, seeds, progress, Ctrl-C.

:func:`run_jobs` runs independent jobs, in this process (``workers=1``) or in a
pool of worker processes (fork where available; workers ignore SIGINT so the
parent alone decides what Ctrl-C means), calls back as each one finishes, and
on Ctrl-C — or SIGTERM, which it turns into Ctrl-C while it runs — ends the
workers and returns what finished.  An error in a job or a callback ends the
workers too and propagates.

A job's randomness comes from a :class:`numpy.random.SeedSequence` that depends
only on the seed and the job's identity (:func:`run_seed`, :func:`keyed_seed`),
never on the order jobs run in or on ``workers``, so results are the same
whatever the number of processes.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import zlib
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from types import FrameType
from typing import Any, Generic, TypeVar

import numpy as np
from tqdm import tqdm

__all__ = [
    "Outcome",
    "Tick",
    "default_jobs",
    "keyed_seed",
    "progress_bar",
    "run_jobs",
    "run_seed",
    "sigterm_as_interrupt",
    "stop_pool",
]

J = TypeVar("J")
R = TypeVar("R")

Tick = Callable[[], None]
"""What a job calls after each unit of work (a trial); live only in this process."""


def default_jobs() -> int:
    """Worker processes by default: one per core this process may use."""
    return max(
        1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )


def run_seed(seed: int, run: int, runs: int) -> np.random.SeedSequence:
    """Run ``run`` of ``runs``: child ``run`` of ``SeedSequence(seed)`` (``learn``'s runs)."""
    return np.random.SeedSequence(seed).spawn(runs)[run]


def keyed_seed(seed: int, key: str, run: int) -> np.random.SeedSequence:
    """Run ``run`` of a named job: ``SeedSequence(seed, spawn_key=(crc32(key), run))`` (experiments)."""
    return np.random.SeedSequence(seed, spawn_key=(zlib.crc32(key.encode("utf-8")), run))


def progress_bar(
    label: str,
    total: int,
    enabled: bool | None = None,
    *,
    unit: str = "run",
    initial: int = 0,
    position: int | None = None,
) -> tqdm[Any]:
    """A tqdm bar on stderr; ``enabled=None``: only when stderr is a terminal."""
    return tqdm(
        total=total,
        desc=label,
        unit=unit,
        initial=initial,
        position=position,
        file=sys.stderr,
        disable=None if enabled is None else not enabled,
        dynamic_ncols=True,
        leave=True,
    )


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While inside, SIGTERM raises :class:`KeyboardInterrupt` (main thread only); then restored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    owner = os.getpid()

    def interrupt(signum: int, frame: FrameType | None) -> None:
        if os.getpid() != owner:  # a forked worker before its initializer ran: just end
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            return
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if old is None else old)


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what Ctrl-C means
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's handler, inherited by fork


def _context() -> multiprocessing.context.BaseContext:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (Ctrl-C, or an error)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    results = getattr(pool, "_result_queue", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.join(timeout=5)
    # A worker ended halfway through sending its result leaves half a message, which the
    # pool's manager thread would wait for ever to read, since this process holds the
    # pipe's writing end too (and exit joins that thread).  Closing it ends the read.
    writer = getattr(results, "_writer", None)
    if writer is not None:
        writer.close()


def _no_tick() -> None:
    return None


def _call(fn: Callable[[J, Tick], R], job: J) -> R:
    return fn(job, _no_tick)


@dataclass(frozen=True)
class Outcome(Generic[R]):
    """What :func:`run_jobs` finished, in the order the jobs finished."""

    results: tuple[R, ...]
    interrupted: bool = False


def run_jobs(
    fn: Callable[[J, Tick], R],
    jobs: Sequence[J],
    *,
    workers: int = 1,
    on_done: Callable[[R], None] | None = None,
    on_tick: Tick | None = None,
    follow_up: Callable[[R], Sequence[J]] | None = None,
) -> Outcome[R]:
    """Run ``fn(job, tick)`` for every job; ``on_done(result)`` as each finishes.

    ``follow_up(result)`` names jobs that can start once that one has finished
    (an experiment's configuration that starts from another's run): they join
    the queue then, so no worker waits for a whole wave.

    ``workers=1`` (or a single job) runs them here, one after the other, and
    ``tick`` is ``on_tick``; otherwise up to ``workers`` processes run them
    (``fn`` and the jobs must pickle) and ``tick`` does nothing.  A result
    counts as finished before ``on_done`` sees it.  Ctrl-C or SIGTERM: the
    workers are ended and the finished results returned, ``interrupted`` set.
    An exception from a job or from ``on_done`` ends the workers and propagates.
    """
    results: list[R] = []

    def finished(res: R) -> None:
        results.append(res)
        if on_done is not None:
            on_done(res)

    tick = on_tick or _no_tick
    with sigterm_as_interrupt():
        try:
            if workers <= 1:
                queue = list(jobs)
                while queue:
                    res = fn(queue.pop(0), tick)
                    finished(res)
                    if follow_up is not None:
                        queue.extend(follow_up(res))
            else:
                _in_pool(fn, jobs, workers, finished, follow_up)
        except KeyboardInterrupt:
            return Outcome(tuple(results), interrupted=True)
    return Outcome(tuple(results))


def _in_pool(
    fn: Callable[[J, Tick], R],
    jobs: Sequence[J],
    workers: int,
    finished: Callable[[R], None],
    follow_up: Callable[[R], Sequence[J]] | None,
) -> None:
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_context(), initializer=_worker_init)
    try:
        pending: set[Future[R]] = {pool.submit(_call, fn, job) for job in jobs}
        while pending:
            ready, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in ready:
                res = fut.result()
                finished(res)
                if follow_up is not None:
                    pending |= {pool.submit(_call, fn, job) for job in follow_up(res)}
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown()
