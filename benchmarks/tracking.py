"""What ``--tensorboard`` costs the driver: CPU per logged run, beside the run's own learning.

    python benchmarks/tracking.py [--trials 400] [--repeat 20]

One run of the five rooms (goal room4, C-Trace, compiled engine where numba is there) is
learnt once; then its log is written ``--repeat`` times, without and with the per-TOP greedy
episodes, and the CPU seconds per log are printed beside the CPU seconds the run's learning
took (the reference, in the same process).  A second process does the same with tensorboardX's
pure-Python checksums (the ``crc32c`` package hidden), the case the ``track`` extra avoids.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def measure(trials: int, repeat: int) -> str:
    """One line: the run's learning CPU and the CPU of one log, both ways."""
    import rltops
    from rltops.exec import ExecutorConfig
    from rltops.studies import tracking
    from rltops.studies.dispatch import no_tick
    from rltops.studies.job import LEARN, Job, PhaseSpec, run_job
    from rltops.studies.jobs import DomainText

    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    phases = (PhaseSpec("room4", trials, ExecutorConfig()),)
    job = Job(DomainText.of(domain), LEARN, phases, 0, 0, details=True)
    run_job(job, no_tick)  # the compiled loop loaded, outside the timing
    start = time.process_time()
    done = run_job(job, no_tick)
    learning = time.process_time() - start
    with tempfile.TemporaryDirectory() as root:
        tracker = tracking.Tracker(root)
        evaluation = tracking.Evaluation(domain, done.library, 0)
        tracker.log_run(done.record, phases, done.trials, evaluation=evaluation)  # warm
        cpu = []
        for ev in (None, evaluation):
            start = time.process_time()
            for _ in range(repeat):
                tracker.log_run(done.record, phases, done.trials, evaluation=ev)
            cpu.append((time.process_time() - start) / repeat)
        size = sum(p.stat().st_size for p in Path(root, "learn").rglob("*") if p.is_file())
    import tensorboardX.crc32c as crc

    how = "crc32c in C" if crc._crc32c_native is not None else "pure-Python crc32c"
    return (
        f"{how:>18s}: learning {learning * 1e3:7.1f} ms CPU | log {cpu[0] * 1e3:6.1f} ms, "
        f"with per-TOP greedy episodes {cpu[1] * 1e3:6.1f} ms | file {size / 1e3:.0f} KB"
    )


def main() -> None:
    """Both ways, each in its own process."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=400)
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--pure", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.pure:
        sys.modules["crc32c"] = None  # type: ignore[assignment]  # tensorboardX falls back
        print(measure(args.trials, args.repeat))
        return
    print(f"one run of the five rooms, {args.trials} trials; one log's CPU, mean of {args.repeat}")
    print(measure(args.trials, args.repeat))
    again = [sys.executable, __file__, "--pure", "--trials", str(args.trials)]
    subprocess.run([*again, "--repeat", str(args.repeat)], check=True)


if __name__ == "__main__":
    main()
