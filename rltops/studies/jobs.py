"""The one job runner of ``learn`` and ``experiment``: processes, seeds, progress, Ctrl-C.

:func:`run_jobs` runs independent jobs, in this process (``workers=1``) or in a
pool of worker processes (fork where available; workers ignore SIGINT so the
parent alone decides what Ctrl-C means), calls back as each one finishes, and
on Ctrl-C — or SIGTERM, which it turns into Ctrl-C while it runs — ends the
workers and returns what finished.  An error in a job or a callback ends the
workers too and propagates.

A job's randomness comes from a :class:`numpy.random.SeedSequence` that depends
only on the seed and the job's identity (:func:`keyed_seed`; the tree: :mod:`rltops.studies.job`),
never on the order jobs run in or on ``workers``, so results are the same
whatever the number of processes.

The backend (:class:`Backend`) decides where the jobs run: ``local`` is this
machine's process pool; ``ray`` makes each job one Ray task with one CPU
(:mod:`rltops.studies.ray_backend`, the only module that imports Ray).  Both fit
one wait-for-first-completed loop: a Ray task's ``ObjectRef.future()`` is a
:class:`concurrent.futures.Future`.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
import zlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Future,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
    wait,
)
from dataclasses import dataclass
from types import FrameType
from typing import TYPE_CHECKING, Any, Generic, Protocol, TypeVar

import numpy as np
from tqdm import tqdm

from rltops.fileio import libc_function
from rltops.studies.dispatch import (
    DEFAULT_BACKEND,
    Backend,
    Dispatch,
    Tick,
    default_jobs,
    no_tick,
)

if TYPE_CHECKING:
    from rltops.exec.settings import Engine
    from rltops.model import Domain

__all__ = [
    "DEFAULT_BACKEND",
    "WRITERS",
    "Backend",
    "Dispatch",
    "DomainText",
    "Outcome",
    "Tick",
    "compile_ahead",
    "default_jobs",
    "die_with_parent",
    "interrupts_deferred",
    "keyed_seed",
    "progress_bar",
    "run_jobs",
    "say",
    "sigterm_as_interrupt",
    "stop_pool",
]

J = TypeVar("J")
R = TypeVar("R")
_JIn = TypeVar("_JIn", contravariant=True)

_DOMAINS: dict[tuple[str, str], Domain] = {}
"""Domains parsed in this process, by (path, text): a worker parses each one once."""


@dataclass(frozen=True)
class DomainText:
    """A domain as it is sent to workers: its canonical text and its path, never a pickled object.

    A worker parses it once (imports and layout files are found from ``path``,
    so on a cluster they must be at the same path on every machine).
    """

    text: str
    path: str

    @classmethod
    def of(cls, domain: Domain) -> DomainText:
        """The text of ``domain`` (``format_domain``), checked to read back as ``domain`` here
        (a worker must not learn in another world than this process would)."""
        from rltops.errors import UsageError
        from rltops.lang import loads
        from rltops.lang.format import format_domain

        path = os.path.abspath(domain.path) if os.path.isfile(domain.path) else domain.path
        sent = cls(format_domain(domain), path)
        key = (sent.path, sent.text)
        if key not in _DOMAINS:
            again = loads(sent.text, sent.path)
            if again != domain or again.tops != domain.tops:
                raise UsageError(
                    f"domain {domain.name}: its text does not read back as the same domain, "
                    "so it cannot be sent to workers (please report this)"
                )
            _DOMAINS[key] = domain  # forked workers inherit it
        return sent

    def load(self) -> Domain:
        """The domain, parsed on first use in this process."""
        key = (self.path, self.text)
        domain = _DOMAINS.get(key)
        if domain is None:
            from rltops.lang import loads

            domain = _DOMAINS[key] = loads(self.text, self.path)
        return domain


def keyed_seed(seed: int, key: str, run: int) -> np.random.SeedSequence:
    """Run ``run`` of the configuration named ``key``: ``SeedSequence(seed, spawn_key=(crc32(key),
    run))``, the root of a job's seed tree (:mod:`rltops.studies.job`)."""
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


_WORLDS_AHEAD: set[tuple[str, str, tuple[str, ...]]] = set()
"""The (path, name, engines) of domains whose compiled world loop this process has warmed."""


def compile_ahead(engines: Iterable[Engine], domains: Iterable[Domain]) -> float:
    """Compile, or load from numba's cache, what the runs will run compiled — the tabular
    kernel, a continuous world's loop — before any worker forks (each inherits it) and before
    any progress bar starts; the seconds it took, which ``timing.json`` records apart
    (``compile_seconds``) and no ETA or throughput counts.  A cold kernel cache is said first
    (:func:`say`), since compiling takes a while once per machine."""
    from rltops.exec.continuous import preload_world
    from rltops.exec.core import preload

    wanted = list(engines)
    began = time.perf_counter()
    preload(wanted, notice=say)
    for domain in domains:
        key = (domain.path, domain.name, tuple(sorted(e.value for e in wanted)))
        if key not in _WORLDS_AHEAD:
            preload_world(domain, wanted)
            _WORLDS_AHEAD.add(key)
    return time.perf_counter() - began


def say(message: str) -> None:
    """One line on stderr for whoever waits (``rltops: compiling the learning kernel …``),
    written above a progress bar rather than through it."""
    tqdm.write(f"rltops: {message}", file=sys.stderr)


def _in_forked_child(owner: int, signum: int) -> bool:
    """In a process forked from ``owner`` before its initializer ran (it still holds the
    driver's handlers), do what a worker does with ``signum`` now, and say so: end on the
    SIGTERM that stops it, ignore Ctrl-C (the driver decides what it means)."""
    if os.getpid() == owner:
        return False
    if signum == signal.SIGINT:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        return True
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)
    return True


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While inside, SIGTERM raises :class:`KeyboardInterrupt` (main thread only); then restored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    owner = os.getpid()

    def interrupt(signum: int, frame: FrameType | None) -> None:
        if not _in_forked_child(owner, signum):
            raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if old is None else old)


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Ctrl-C or SIGTERM while inside waits until the end, then raises KeyboardInterrupt."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    owner = os.getpid()

    def hold(signum: int, frame: FrameType | None) -> None:
        if not _in_forked_child(owner, signum):
            caught.append(signum)

    old_int = signal.signal(signal.SIGINT, hold)
    old_term = signal.signal(signal.SIGTERM, hold)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)
    if caught:
        raise KeyboardInterrupt


def _worker_init(parent: int | None = None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what Ctrl-C means
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's handler, inherited by fork
    die_with_parent(parent)


_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int | None = None) -> None:
    """This (worker) process gets SIGKILL when its parent ends, however it ends (Linux's
    ``PR_SET_PDEATHSIG``): a killed driver leaves no worker behind blocked on a pipe.
    ``parent``: the pid expected; already gone (re-parented) means end now."""
    prctl = libc_function("prctl")
    if prctl is not None:
        prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if parent is not None and os.getppid() != parent:  # the parent ended before prctl
        os._exit(1)


def _context() -> multiprocessing.context.BaseContext:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


STOP_GRACE = 2.0
"""Seconds a stopped worker is given to end on SIGTERM before it gets SIGKILL."""


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (Ctrl-C, or an error)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    results = getattr(pool, "_result_queue", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()
    deadline = time.monotonic() + STOP_GRACE  # one grace for all, not one each
    for proc in procs:
        proc.join(timeout=max(0.0, deadline - time.monotonic()))
    # A worker that ignores SIGTERM (a job may set that) gets SIGKILL.
    for proc in procs:
        if proc.is_alive():
            proc.kill()
            proc.join()
    # A worker ended halfway through sending its result leaves half a message, which the
    # pool's manager thread would wait for ever to read, since this process holds the
    # pipe's writing end too (and exit joins that thread).  Closing it ends the read.
    writer = getattr(results, "_writer", None)
    if writer is not None:
        writer.close()


def _call(fn: Callable[[J, Tick], R], job: J) -> R:
    return fn(job, no_tick)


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
    dispatch: Dispatch | None = None,
    write: Callable[[R], None] | None = None,
) -> Outcome[R]:
    """Run ``fn(job, tick)`` for every job; ``on_done(result)`` as each finishes.

    ``dispatch`` (a :class:`Dispatch`) picks the backend and, when given, its
    ``jobs`` replaces ``workers``.  On Ray every job is a task, even with one
    worker, and ``fn`` and the jobs must pickle.  ``write(result)``, when
    given, runs in this process before the result counts as finished — in a
    few threads (:data:`WRITERS`) while the loop goes on — for results that
    come back to be written here (Ray's); on Ctrl-C the ones being written
    are finished and counted.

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
            with interrupts_deferred():  # a result being written is written whole
                on_done(res)

    tick = on_tick or no_tick
    how = dispatch or Dispatch(jobs=max(1, workers))
    count = how.workers
    ray_pool = None
    if how.backend is Backend.RAY:  # before our SIGTERM handler: Ray's start-up sets its own
        from rltops.studies.ray_backend import RayPool

        ray_pool = RayPool(fn, how)
    try:
        with sigterm_as_interrupt():
            try:
                if ray_pool is not None:
                    _in_pool(ray_pool, jobs, finished, follow_up, write)
                elif count <= 1:
                    _in_process(fn, jobs, tick, finished, follow_up, write)
                else:
                    # fork starts every worker at once: never more than there are jobs
                    size = count if follow_up is not None else max(1, min(count, len(jobs)))
                    _in_pool(_LocalPool(fn, size), jobs, finished, follow_up, write)
            except KeyboardInterrupt:
                return Outcome(tuple(results), interrupted=True)
    finally:
        if ray_pool is not None:
            ray_pool.release()
    return Outcome(tuple(results))


class Pool(Protocol[_JIn, R]):
    """What the wait loop needs of a backend: submit a job, read a result, stop, close."""

    def submit(self, job: _JIn) -> Future[R]:
        """Start ``fn(job)`` somewhere; its future."""
        ...

    def result(self, future: Future[R]) -> R:
        """A finished job's result (its error raised as the job raised it)."""
        ...

    def stop(self) -> None:
        """Cancel what has not finished and end the workers now (Ctrl-C, or an error)."""
        ...

    def close(self) -> None:
        """Every job has finished: release the workers."""
        ...


class _LocalPool(Generic[J, R]):
    """This machine's process pool (fork where available; workers ignore SIGINT)."""

    def __init__(self, fn: Callable[[J, Tick], R], workers: int) -> None:
        self._fn = fn
        self._pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=_context(),
            initializer=_worker_init,
            initargs=(os.getpid(),),
        )

    def submit(self, job: J) -> Future[R]:
        """``fn(job)`` in a worker process."""
        return self._pool.submit(_call, self._fn, job)

    def result(self, future: Future[R]) -> R:
        """The job's result."""
        return future.result()

    def stop(self) -> None:
        """:func:`stop_pool`."""
        stop_pool(self._pool)

    def close(self) -> None:
        """Wait for the workers to end."""
        self._pool.shutdown()


def _in_process(
    fn: Callable[[J, Tick], R],
    jobs: Sequence[J],
    tick: Tick,
    finished: Callable[[R], None],
    follow_up: Callable[[R], Sequence[J]] | None,
    write: Callable[[R], None] | None,
) -> None:
    """The jobs one after the other here; with ``write``, up to :data:`WRITERS` results are
    written in threads while the next jobs run, and count finished in the order they ran."""
    queue = list(jobs)
    writers = ThreadPoolExecutor(WRITERS, thread_name_prefix="rltops-write") if write else None
    writing: list[tuple[Future[None], R]] = []

    def settle(oldest: bool) -> None:
        """Count the written results at the front (waiting for the oldest when asked)."""
        while writing and (oldest or writing[0][0].done()):
            wfut, res = writing.pop(0)
            wfut.result()  # a failed write is an error
            oldest = False
            finished(res)
            if follow_up is not None:
                queue.extend(follow_up(res))

    try:
        while queue or writing:
            if not queue or len(writing) >= WRITERS:
                settle(oldest=True)
                continue
            res = fn(queue.pop(0), tick)
            if writers is None or write is None:
                finished(res)
                if follow_up is not None:
                    queue.extend(follow_up(res))
                continue
            writing.append((writers.submit(write, res), res))
            settle(oldest=False)
    except KeyboardInterrupt:
        _count_written(writing, finished)  # computed and being written: finished whole
        raise
    finally:
        if writers is not None:
            writers.shutdown(wait=True)


def _count_written(
    writing: Iterable[tuple[Future[None], R]], finished: Callable[[R], None]
) -> None:
    """On Ctrl-C: count the results whose write succeeded (waiting for each), so none is lost."""
    for wfut, res in writing:
        if wfut.exception() is None:
            with contextlib.suppress(KeyboardInterrupt):
                finished(res)


WRITERS = 8
"""Threads that write returned results in the driver (``write=``): the writes wait on the
disk's flushes, which overlap (12 ms a Q-library one at a time, 1.6 ms with 8 here)."""


def _in_pool(
    pool: Pool[J, R],
    jobs: Sequence[J],
    finished: Callable[[R], None],
    follow_up: Callable[[R], Sequence[J]] | None,
    write: Callable[[R], None] | None = None,
) -> None:
    """The wait-for-first-completed loop over the jobs and, with ``write``, their writes."""
    writers = ThreadPoolExecutor(WRITERS, thread_name_prefix="rltops-write") if write else None
    running: set[Future[R]] = set()
    writing: dict[Future[None], R] = {}

    def done(res: R) -> None:
        finished(res)
        if follow_up is not None:
            running.update(pool.submit(job) for job in follow_up(res))

    with _interrupts_flagged() as stop:
        _pool_loop(pool, jobs, finished, done, running, writing, writers, write, stop)
    pool.close()


@contextlib.contextmanager
def _interrupts_flagged() -> Iterator[Future[None]]:
    """While inside, Ctrl-C and SIGTERM complete the future yielded (main thread only).

    A KeyboardInterrupt raised by a handler at any point could leave a future's lock held
    (``concurrent.futures.wait`` takes every future's lock in turn), and the pool's threads
    would wait for it for ever; so the handler only sets an event, a watching thread
    completes the future, and the loop — which waits on it with the jobs — stops there.
    """
    stop: Future[None] = Future()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    event = threading.Event()
    closing = False
    owner = os.getpid()

    def flag(signum: int, frame: FrameType | None) -> None:
        if not _in_forked_child(owner, signum):
            event.set()

    def watch() -> None:
        event.wait()
        if not closing:
            stop.set_result(None)

    watcher = threading.Thread(target=watch, name="rltops-interrupts", daemon=True)
    old_int = signal.signal(signal.SIGINT, flag)
    old_term = signal.signal(signal.SIGTERM, flag)
    watcher.start()
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)
        closing = True
        event.set()
        watcher.join()


def _pool_loop(
    pool: Pool[J, R],
    jobs: Sequence[J],
    finished: Callable[[R], None],
    done: Callable[[R], None],
    running: set[Future[R]],
    writing: dict[Future[None], R],
    writers: ThreadPoolExecutor | None,
    write: Callable[[R], None] | None,
    stop: Future[None],
) -> None:
    """:func:`_in_pool`'s loop: an interrupt (``stop`` done) is raised only here, between waits."""
    try:
        running.update(pool.submit(job) for job in jobs)
        while running or writing:
            either: set[Future[Any]] = {*running, *writing, stop}
            ready, _ = wait(either, return_when=FIRST_COMPLETED)
            if stop.done():
                raise KeyboardInterrupt
            for fut in ready:
                if fut in writing:
                    res = writing.pop(fut)
                    fut.result()  # a failed write is an error
                    done(res)
                    continue
                running.discard(fut)
                res = pool.result(fut)
                if writers is None or write is None:
                    done(res)
                else:
                    writing[writers.submit(write, res)] = res
    except BaseException as exc:
        pool.stop()
        if writing:  # results already here are written whole, and on Ctrl-C they count
            wait(writing)
            if isinstance(exc, KeyboardInterrupt):
                _count_written(writing.items(), finished)
        raise
    finally:
        if writers is not None:
            writers.shutdown(wait=True)
