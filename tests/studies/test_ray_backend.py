"""The Ray backend: the same bytes as local, a killed worker retried once, resume across backends.

One local Ray instance (2 CPUs) serves the whole module; every test is skipped without Ray.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

ray = pytest.importorskip("ray")

from rltops.cli import main  # noqa: E402
from rltops.studies import job as job_body  # noqa: E402
from rltops.studies.experiment import (  # noqa: E402
    ExperimentSpec,
    RunRecord,
    load_experiment,
    run_experiment,
    with_overrides,
)
from rltops.studies.jobs import Dispatch, Tick, run_jobs  # noqa: E402

pytestmark = pytest.mark.slow  # a Ray instance: seconds per test

ROOT = Path(__file__).resolve().parents[2]
FIVE = ROOT / "domains" / "five_rooms.tops"
OUTPUTS = ("trials.csv", "summary.json", "table.md")


@pytest.fixture(scope="session", autouse=True)
def ray_instance() -> Iterator[None]:
    """One local Ray instance for every test here; this module's functions travel by value."""
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray.init(num_cpus=2, include_dashboard=False, logging_level=logging.WARNING)
    yield
    ray.shutdown()


def _small() -> ExperimentSpec:
    return with_overrides(load_experiment("paper"), runs=2, trials=30)


@pytest.fixture(scope="module")
def local_ref(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The reduced paper experiment on the local backend, one process."""
    out = tmp_path_factory.mktemp("local")
    run_experiment(_small(), out, jobs=1, plot=False)
    return out


def _same_results(a: Path, b: Path) -> None:
    for name in OUTPUTS:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    libs_a = sorted(p.relative_to(a) for p in (a / "qlib").rglob("*") if p.is_file())
    libs_b = sorted(p.relative_to(b) for p in (b / "qlib").rglob("*") if p.is_file())
    assert libs_a == libs_b and libs_a
    for rel in libs_a:
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


def _square(job: int, tick: Tick) -> int:
    return job * job


def test_run_jobs_on_ray_follows_up_and_keeps_the_instance() -> None:
    out = run_jobs(
        _square,
        [1, 2, 3],
        dispatch=Dispatch("ray", 2),
        follow_up=lambda r: [10] if r == 4 else [],
    )
    assert not out.interrupted and sorted(out.results) == [1, 4, 9, 100]
    assert ray.is_initialized()  # started by the fixture: left running


def _allowed(job: int, tick: Tick) -> str:
    import os

    return os.environ.get("RLTOPS_ALLOW_MODULES", "")


def test_allowed_labeller_modules_reach_ray_workers(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RLTOPS_ALLOW_MODULES", "mypkg.labels")
    out = run_jobs(_allowed, [1], dispatch=Dispatch("ray", 2))
    assert list(out.results) == ["mypkg.labels"]


def test_paper_on_ray_equals_local_byte_for_byte(local_ref: Path, tmp_path: Path) -> None:
    args = ["experiment", "paper", "--runs", "2", "--trials", "30", "--no-plot"]
    assert main([*args, "--backend", "ray", "--out", str(tmp_path)]) == 0
    _same_results(local_ref, tmp_path)


def test_learn_on_ray_equals_local(tmp_path: Path) -> None:
    outs = []
    for backend, jobs in (("local", "2"), ("ray", "2")):
        out = tmp_path / backend
        args = ["learn", str(FIVE), "--goal", "room4", "--runs", "3", "--trials", "20"]
        args += ["--jobs", jobs, "--backend", backend, "--out", str(out)]
        assert main([*args, "--save", str(out / "q")]) == 0
        again = ["learn", str(FIVE), "--goal", "room3", "--runs", "3", "--trials", "10"]
        again += ["--jobs", jobs, "--backend", backend, "--load", str(out / "q")]
        assert main([*again, "--save", str(out / "q3"), "--out", str(out / "re-use")]) == 0
        outs.append(out)
    names = ["trials.csv", "summary.json", "q/run-002/manifest.json", "q/run-002/go24.npz"]
    names += ["re-use/trials.csv", "q3/run-001/go23.npz", "q3/run-001/go24.npz"]
    for name in names:
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name


def _dies_once(marker: Path, victim: tuple[str, int]) -> Callable[[Any, Tick], Any]:
    """The experiment's job, but the worker running ``victim`` kills itself on the first attempt."""
    real = job_body.run_job

    def job(j: Any, tick: Tick) -> Any:
        if (j.name, j.run) == victim:
            with (marker.parent / "attempts").open("a") as log:
                log.write(f"{os.getpid()}\n")
            if not marker.exists():
                marker.touch()
                os.kill(os.getpid(), signal.SIGKILL)
        return real(j, tick)

    return job


def test_a_killed_worker_is_retried_and_counted_once(
    local_ref: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    marker = tmp_path / "killed"
    monkeypatch.setattr(job_body, "run_job", _dies_once(marker, ("1b", 1)))
    seen: list[tuple[str, int]] = []
    out = tmp_path / "out"
    result = run_experiment(
        _small(), out, plot=False, backend="ray", on_job=lambda r: seen.append((r.config, r.run))
    )
    assert not result.interrupted and marker.exists()
    attempts = (tmp_path / "attempts").read_text().split()
    assert len(attempts) == 2 and attempts[0] != attempts[1]  # a second worker ran it
    assert sorted(seen) == sorted(set(seen)) and len(seen) == 8  # 4 configurations × 2 runs
    _same_results(local_ref, out)


def _interrupt_after(n: int) -> Callable[[RunRecord], None]:
    seen: list[RunRecord] = []

    def on_job(rec: RunRecord) -> None:
        seen.append(rec)
        if len(seen) == n:
            raise KeyboardInterrupt

    return on_job


@pytest.mark.parametrize(("first", "then"), [("local", "ray"), ("ray", "local")])
def test_resume_across_backends(local_ref: Path, tmp_path: Path, first: str, then: str) -> None:
    spec = _small()
    cut = run_experiment(
        spec, tmp_path, jobs=2, plot=False, backend=first, on_job=_interrupt_after(3)
    )
    assert cut.interrupted
    kept = sum(len(v) for v in cut.runs.values())
    on_disk = len(list(tmp_path.glob("runs/*/run-*.json")))  # and what a local worker finished
    assert 3 <= kept <= on_disk < 8  # Ray: results being written when stopped count too
    assert json.loads((tmp_path / "summary.json").read_text())["interrupted"] is True
    redone: list[RunRecord] = []
    again = run_experiment(
        spec, tmp_path, jobs=2, resume=True, plot=False, backend=then, on_job=redone.append
    )
    assert not again.interrupted and len(redone) == 8 - on_disk
    _same_results(local_ref, tmp_path)


def test_a_sweep_interrupted_on_ray_resumes_to_the_local_results(tmp_path: Path) -> None:
    from test_sweep import SMALL  # the same small sweep

    from rltops.studies.sweep import parse_sweep, run_sweep

    sweep = parse_sweep(SMALL, str(tmp_path / "small.toml"))
    ref = run_sweep(sweep, tmp_path / "local", jobs=2, plot=False)
    cut = run_sweep(sweep, tmp_path / "ray", plot=False, backend="ray", on_job=_interrupt_after(4))
    assert cut.interrupted and not ref.interrupted
    again = run_sweep(sweep, tmp_path / "ray", resume=True, plot=False, backend="ray")
    assert not again.interrupted
    for name in ("results.csv", "summary.md"):
        assert (tmp_path / "ray" / name).read_bytes() == (tmp_path / "local" / name).read_bytes()


def test_a_sweep_whose_driver_gets_sigterm_resumes_from_the_command_line(tmp_path: Path) -> None:
    import subprocess
    import textwrap

    from test_sweep import SMALL

    from rltops.studies.sweep import load_sweep, run_sweep

    sweep_file = tmp_path / "small.toml"
    sweep_file.write_text(SMALL, encoding="utf-8")
    run_sweep(load_sweep(sweep_file), tmp_path / "local", jobs=1, plot=False)
    address = ray.get_runtime_context().gcs_address  # the driver joins this instance
    code = f"""
    import os, signal
    from rltops.studies.sweep import load_sweep, run_sweep
    done = []
    def on_job(rec):
        done.append(rec)
        if len(done) == 4:
            os.kill(os.getpid(), signal.SIGTERM)
    result = run_sweep(load_sweep({str(sweep_file)!r}), {str(tmp_path / "ray")!r}, plot=False,
                       backend="ray", address={address!r}, on_job=on_job)
    print(result.interrupted, sum(len(v) for p in result.points for v in p.runs.values()))
    """
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=1200,  # a cap against a hang only, ≥ 10 × a loaded run (cold compile included): not a clock
    )
    assert proc.returncode == 0, proc.stderr
    interrupted, kept = proc.stdout.split()
    assert interrupted == "True" and 4 <= int(kept) < 12  # and what was being written then
    args = ["sweep", str(sweep_file), "--resume", str(tmp_path / "ray"), "--backend", "ray"]
    assert main([*args, "--no-plot"]) == 0
    for name in ("results.csv", "summary.md"):
        assert (tmp_path / "ray" / name).read_bytes() == (tmp_path / "local" / name).read_bytes()


def test_an_unreachable_address_is_a_one_line_error() -> None:
    import socket

    from rltops.errors import UsageError
    from rltops.studies.ray_backend import _probe

    with socket.socket() as sock:  # a port nobody listens on once closed
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    with pytest.raises(UsageError, match=f"cannot reach a Ray cluster at 127.0.0.1:{port}"):
        _probe(f"127.0.0.1:{port}")
    _probe("auto")  # Ray's to resolve
    _probe(ray.get_runtime_context().gcs_address)  # a running instance: no error
