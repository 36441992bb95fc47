"""What recording execution statistics costs the tabular kernel (docs/contradictions.md).

The same seeded five-room runs (C-Trace, modular and concurrent) with recording on, with the
kernel recording but Python ignoring the rows, and off, interleaved run by run; the fastest
nanoseconds per primitive step of each::

    .venv/bin/python benchmarks/top_stats_overhead.py compiled 400 15
    .venv/bin/python benchmarks/top_stats_overhead.py python 100 4
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rltops  # noqa: E402
from rltops.envs import make_environment  # noqa: E402
from rltops.exec import ExecutorConfig, PlanExecutor  # noqa: E402
from rltops.exec.core import Engine  # noqa: E402


def main(argv: list[str]) -> None:
    """Print on / kernel-only / off ns per step and the overheads."""
    engine = Engine(argv[0] if argv else "compiled")
    trials = int(argv[1]) if len(argv) > 1 else 400
    reps = int(argv[2]) if len(argv) > 2 else 15
    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    for kw in ({}, {"concurrent": True}):
        times: dict[str, list[float]] = {"on": [], "kernel": [], "off": []}
        for r in range(reps):
            for mode in times:
                config = ExecutorConfig(engine=engine, **kw)  # type: ignore[arg-type]
                ex = PlanExecutor(domain, "room4", make_environment(domain), config, rng=r)
                if mode == "off":
                    ex._loop.on_segments = None
                elif mode == "kernel":
                    ex._loop.on_segments = lambda rows: None
                began = time.perf_counter()
                batch = ex.trial_batch(trials)
                seconds = time.perf_counter() - began
                times[mode].append(seconds / int(batch.steps.sum()) * 1e9)
        on, kern, off = (min(times[m]) for m in ("on", "kernel", "off"))
        print(
            f"{engine.value} {kw or 'modular'}: on {on:.1f}, kernel only {kern:.1f}, off "
            f"{off:.1f} ns/step; overhead {100 * (on / off - 1):+.1f}% "
            f"(kernel {100 * (kern / off - 1):+.1f}%)"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
