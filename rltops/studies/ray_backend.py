"""The Ray backend of :func:`rltops.studies.jobs.run_jobs`: one Ray task per job.

The only module of rltops that imports Ray, and only when a pool opens, so
``import rltops`` never does.  Each job is a task with ``num_cpus = 1``; its
``ObjectRef.future()`` joins the runner's wait-for-first-completed loop.  A
task whose worker process dies (killed, out of memory, a lost node) is run
again by Ray (``max_retries``); a job never writes files itself — its result
comes back here and the driver writes it — so a retried job is counted once.

Without ``address`` a local Ray instance with ``jobs`` CPUs (default: the
cores) starts here and ends with the pool; with ``auto`` or ``HOST:PORT`` the
driver joins a running cluster.  A Ray already initialised in this process
(a test session, a notebook) is used as it is and left running.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
from collections.abc import Callable
from concurrent.futures import Future
from types import ModuleType
from typing import Any, Generic, TypeVar

from rltops.errors import RltopsError, UsageError
from rltops.studies.dispatch import Dispatch, Tick, no_tick

__all__ = ["INSTALL", "MAX_RETRIES", "RayPool", "require_ray"]

J = TypeVar("J")
R = TypeVar("R")

INSTALL = "pip install 'rltops[ray]'"
"""The command that installs the Ray extra."""

MAX_RETRIES = 3
"""Times a task is run again after its worker process died (never after a Python error)."""


def require_ray() -> ModuleType:
    """The ``ray`` module, or a one-line :class:`UsageError` with the install command."""
    try:
        import ray
    except ImportError:
        raise UsageError(f"--backend ray needs Ray, which is not installed: {INSTALL}") from None
    return ray


PROBE_SECONDS = 5.0
"""How long to try a ``HOST:PORT`` before saying the cluster cannot be reached (Ray would
retry for minutes)."""


def _probe(address: str) -> None:
    """A one-line error when ``HOST:PORT`` takes no connection (``auto`` and URLs are Ray's)."""
    host, sep, port = address.rpartition(":")
    if not sep or "://" in address or not port.isdigit():
        return
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=PROBE_SECONDS):
            return
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise UsageError(
            f"cannot reach a Ray cluster at {address}: {reason} "
            "(start one with `ray start --head`, or use --address auto on its head)"
        ) from None


def _task(fn: Callable[[J, Tick], R], job: J) -> R:
    """One job in a Ray worker (progress ticks stay in the driver)."""
    return fn(job, no_tick)


class RayPool(Generic[J, R]):
    """Jobs as Ray tasks; :meth:`release` ends the Ray instance it started."""

    def __init__(self, fn: Callable[[J, Tick], R], dispatch: Dispatch) -> None:
        """Start (or join) Ray and register the task."""
        ray = require_ray()
        self._ray = ray
        self._refs: dict[Future[R], Any] = {}
        self._started = False
        self._sigterm = signal.getsignal(signal.SIGTERM)
        if not ray.is_initialized():
            options: dict[str, Any] = {
                "include_dashboard": False,
                "logging_level": logging.WARNING,
                "configure_logging": True,
            }
            if dispatch.address is None:
                options["num_cpus"] = dispatch.workers
                # a study's own instance reports nothing to Ray's authors unless asked to
                os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
            else:
                _probe(dispatch.address)
                options["address"] = dispatch.address
            try:
                ray.init(**options)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                where = dispatch.address or "a local instance"
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                raise UsageError(f"cannot start Ray ({where}): {first}") from None
            self._started = True
        remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(_task)
        allowed = os.environ.get("RLTOPS_ALLOW_MODULES")  # --allow-module, as local workers get it
        if allowed:
            remote = remote.options(runtime_env={"env_vars": {"RLTOPS_ALLOW_MODULES": allowed}})
        self._remote = remote
        self._fn_ref = ray.put(fn)  # sent once, not with every task

    def submit(self, job: J) -> Future[R]:
        """One task; its future."""
        ref = self._remote.remote(self._fn_ref, job)
        future: Future[R] = ref.future()
        self._refs[future] = ref
        return future

    def result(self, future: Future[R]) -> R:
        """The task's result; a job's own rltops error is raised as itself (one line)."""
        self._refs.pop(future, None)
        try:
            return future.result()
        except self._ray.exceptions.RayTaskError as exc:
            cause = getattr(exc, "cause", None)
            if isinstance(cause, RltopsError):
                raise cause from None
            raise

    def stop(self) -> None:
        """Cancel every task not yet returned (running ones are ended)."""
        for ref in self._refs.values():
            with contextlib.suppress(Exception):  # already finished or gone: nothing to cancel
                self._ray.cancel(ref, force=True)
        self._refs.clear()

    def close(self) -> None:
        """Every task has returned: nothing to do until :meth:`release`."""

    def release(self) -> None:
        """End the Ray instance started here (and restore the SIGTERM handler it replaced)."""
        if self._started:
            self._ray.shutdown()
            self._started = False
            signal.signal(signal.SIGTERM, self._sigterm)
