"""How a study's jobs are dispatched — backend, workers, address — apart from how they run.

A leaf of :mod:`rltops.exec`: both the job runner (:mod:`rltops.studies.jobs`) and
its Ray backend (:mod:`rltops.studies.ray_backend`) import it, and neither imports
the other at module level.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

__all__ = ["DEFAULT_BACKEND", "Backend", "Dispatch", "Tick", "default_jobs", "no_tick"]

Tick = Callable[[], None]
"""What a job calls after each unit of work (a trial); live only in this process."""


def no_tick() -> None:
    """The tick of a job nobody watches (a worker's, a Ray task's): such a job may run each
    phase in one call."""
    return None


class Backend(StrEnum):
    """Where jobs run: this machine's process pool, or Ray tasks (a local instance or a cluster)."""

    LOCAL = "local"
    RAY = "ray"


DEFAULT_BACKEND = Backend.LOCAL
"""The backend when none is asked for."""


@dataclass(frozen=True)
class Dispatch:
    """How a study's jobs are run: backend, worker count, Ray address; never what they compute.

    ``jobs``: worker processes (local), or the CPUs of the Ray instance started
    here (``None``: one per core).  ``address``: ``None`` starts a local Ray
    instance; ``auto`` or ``HOST:PORT`` joins a running cluster (Ray only).
    """

    backend: Backend = DEFAULT_BACKEND
    jobs: int | None = None
    address: str | None = None

    def __post_init__(self) -> None:
        """Check the backend's name and that an address goes with Ray."""
        from rltops.errors import UsageError

        try:
            object.__setattr__(self, "backend", Backend(self.backend))
        except ValueError:
            known = ", ".join(b.value for b in Backend)
            raise UsageError(f"unknown backend {self.backend!r} (backends: {known})") from None
        if self.address is not None and self.backend is not Backend.RAY:
            raise UsageError("--address is for --backend ray")
        if self.jobs is not None and self.jobs < 1:
            raise UsageError(f"need at least one worker, not {self.jobs}")

    @property
    def workers(self) -> int:
        """The worker count: ``jobs``, or one per core."""
        return default_jobs() if self.jobs is None else self.jobs


def default_jobs() -> int:
    """Worker processes by default: one per core this process may use."""
    return max(
        1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )
