"""Helpers of the robustness suite: the CLI as a subprocess, with time and memory limits."""

from __future__ import annotations

import contextlib
import os
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MEMORY = 3 * 1024**3
"""Address space a child may map (numba and numpy reserve much more than they touch)."""
CPU_SECONDS = 60
"""CPU seconds a child may use: a runaway input is killed, never waited for."""


def _limits() -> None:
    # a child of a process that ignores Ctrl-C inherits SIG_IGN through exec (Python then keeps
    # it ignored); the signal tests need the default disposition, whatever ran pytest
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_SECONDS, CPU_SECONDS))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def environment() -> dict[str, str]:
    """The child's environment: this interpreter's, no allowed labeller modules, no colour."""
    env = {k: v for k, v in os.environ.items() if k != "RLTOPS_ALLOW_MODULES"}
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["MPLBACKEND"] = "Agg"
    return env


def command(args: Sequence[str]) -> list[str]:
    """``python -m rltops ARGS`` with this interpreter."""
    return [sys.executable, "-m", "rltops", *args]


def start(args: Sequence[str], cwd: Path) -> subprocess.Popen[str]:
    """The CLI started in its own session (so what it leaves behind can be found), limited."""
    return subprocess.Popen(
        command(args),
        cwd=cwd,
        env=environment(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_limits,
        start_new_session=True,
    )


def session_members(sid: int) -> list[int]:
    """Processes still alive in session ``sid`` (zombies do not count)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if fields[0] != "Z" and int(fields[3]) == sid:
            found.append(int(entry.name))
    return found


def wait_until_gone(sid: int, patience: float = 300.0) -> list[int]:
    """Poll until no process of session ``sid`` is left (or ``patience`` s); those left."""
    deadline = time.monotonic() + patience
    left = session_members(sid)
    while left and time.monotonic() < deadline:
        time.sleep(0.05)
        left = session_members(sid)
    return left


def kill_session(proc: subprocess.Popen[str]) -> None:
    """End whatever is left of a test's command (its own process group), then its pipes."""
    for pid in session_members(proc.pid):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, 9)
    for pipe in (proc.stdout, proc.stderr):
        if pipe is not None:
            pipe.close()
    proc.wait()


class Outcome:
    """A finished CLI run: exit code, stdout, stderr."""

    def __init__(self, code: int, out: str, err: str) -> None:
        self.code, self.out, self.err = code, out, err


def run(args: Sequence[str], cwd: Path, timeout: float = 600) -> Outcome:
    """Run the CLI to the end under the limits; none of its processes may outlive it.

    ``timeout`` only catches a hang (a FIFO read for ever): it is ten times and more what a
    case takes on a loaded machine, so no case depends on the clock."""
    proc = start(args, cwd)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        kill_session(proc)
        pytest.fail(f"rltops {' '.join(args)} ran longer than {timeout} s")
    left = wait_until_gone(proc.pid)
    assert not left, f"processes left behind: {left}"
    return Outcome(proc.returncode, out, err)


def require_linux() -> None:
    """Skip where /proc (to find what a command leaves behind) is missing."""
    if not Path("/proc/self/stat").is_file():
        pytest.skip("needs /proc")
