"""SIGTERM is Ctrl-C for learn, experiment and sweep; no worker outlives its driver, however it ends."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from robust_cli import ROOT, kill_session, require_linux, run, start, wait_until_gone

SLOW = f"""\
name = "slow"
domain = "{ROOT / "domains" / "five_rooms.tops"}"
runs = 400
trials = 100
learner = "q"
[[configs]]
name = "a"
phases = [{{ goal = "room4" }}]
"""


def wait_for(path: Path, pattern: str, count: int, patience: float = 600.0) -> None:
    """Poll until ``count`` files match ``pattern`` under ``path``."""
    deadline = time.monotonic() + patience
    while len(list(path.glob(pattern))) < count:
        assert time.monotonic() < deadline, f"no {pattern} under {path}"
        time.sleep(0.02)


def signalled(
    args: list[str], cwd: Path, folder: Path, pattern: str, count: int, sig: signal.Signals
) -> tuple[subprocess.Popen[str], str]:
    """Start ``rltops args``, send ``sig`` once ``count`` files match ``pattern`` under
    ``folder``, and wait for it to end: the process and what it wrote to stderr."""
    proc = start(args, cwd)
    try:
        wait_for(folder, pattern, count)
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=600)  # a hang's cap, not a clock
    finally:
        kill_session(proc)
    return proc, err


@pytest.fixture
def slow(tmp_path: Path) -> Path:
    require_linux()
    definition = tmp_path / "slow.toml"
    definition.write_text(SLOW, encoding="utf-8")
    return definition


@pytest.mark.slow
def test_sigterm_to_an_experiment_keeps_finished_runs_and_resumes(
    slow: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    args = ["experiment", str(slow), "--jobs", "2", "--out", str(out), "--no-plot"]
    proc, err = signalled(args, tmp_path, out, "runs/a/run-*.json", 2, signal.SIGTERM)
    assert proc.returncode == 130, err
    assert f"finish with --resume {out}" in err and "Traceback" not in err
    assert json.loads((out / "summary.json").read_text(encoding="utf-8"))["interrupted"] is True
    assert not wait_until_gone(proc.pid)
    kept = len(list(out.glob("runs/a/run-*.json")))
    assert 2 <= kept < 400
    again = run(
        [
            "experiment",
            str(slow),
            "--runs",
            "400",
            "--resume",
            str(out),
            "--no-plot",
            "--jobs",
            "2",
            "--only",
            "a",
        ],
        tmp_path,
        timeout=1200,  # a cap against a hang only, ≥ 10 × a loaded run (cold compile included): not a clock
    )
    assert again.code == 0, again.err
    assert len(list(out.glob("runs/a/run-*.json"))) == 400


@pytest.mark.slow
def test_sigterm_to_learn_writes_the_finished_runs(tmp_path: Path) -> None:
    require_linux()
    out, save = tmp_path / "out", tmp_path / "lib"
    domain = str(ROOT / "domains" / "five_rooms.tops")
    args = [
        "learn",
        domain,
        "--goal",
        "room4",
        "--runs",
        "400",
        "--trials",
        "100",
        "--learner",
        "q",
    ]
    args += ["--jobs", "2", "--out", str(out), "--save", str(save)]
    proc, err = signalled(args, tmp_path, save, "run-*/manifest.json", 2, signal.SIGTERM)
    assert proc.returncode == 130, err
    assert "interrupted; kept" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["interrupted"] is True and 2 <= summary["runs"] < 400
    assert not wait_until_gone(proc.pid)


@pytest.mark.slow
def test_workers_die_with_a_killed_driver(slow: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    args = ["experiment", str(slow), "--jobs", "2", "--out", str(out), "--no-plot"]
    proc, _ = signalled(args, tmp_path, out, "runs/a/run-*.json", 1, signal.SIGKILL)
    assert not wait_until_gone(proc.pid), "a worker outlived its SIGKILLed driver"


STORM = """
import os, signal, sys, threading, time
from rltops.studies.jobs import run_jobs

def job(n, tick):
    time.sleep(0.002)
    return n

def storm():
    time.sleep(0.5)
    os.kill(os.getpid(), signal.SIGTERM)  # lands wherever the main thread is: mostly in wait

threading.Thread(target=storm, daemon=True).start()
outcome = run_jobs(job, list(range(4000)), workers=2)
print(outcome.interrupted, len(outcome.results))
"""


@pytest.mark.slow
def test_sigterm_while_waiting_on_thousands_of_jobs_never_hangs(tmp_path: Path) -> None:
    """A signal that lands while the loop waits on thousands of futures stops it cleanly."""
    require_linux()
    import sys

    for _ in range(5):
        proc = subprocess.Popen(
            [sys.executable, "-c", STORM],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        try:
            out, err = proc.communicate(timeout=600)  # a hang's cap, not a clock
        finally:
            kill_session(proc)
        assert proc.returncode == 0, err
        interrupted, kept = out.split()
        assert interrupted == "True" and int(kept) < 4000


def test_reports_are_written_whole_before_an_interrupt_counts() -> None:
    """SIGTERM while the reports are written: they are finished first, then it counts."""
    from rltops.studies.jobs import interrupts_deferred

    before = signal.getsignal(signal.SIGTERM)
    steps: list[str] = []
    with pytest.raises(KeyboardInterrupt), interrupts_deferred():
        steps.append("trials.csv")
        os.kill(os.getpid(), signal.SIGTERM)
        steps.append("summary.json")
    assert steps == ["trials.csv", "summary.json"]
    assert signal.getsignal(signal.SIGTERM) == before
