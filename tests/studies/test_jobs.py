"""The one job runner (rltops.studies.jobs): processes, seeds, errors, Ctrl-C and SIGTERM, run records."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import rltops
from rltops.envs import make_environment
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.studies import jobs as jobs_module
from rltops.studies import learn
from rltops.studies.experiment import (
    PhaseRecord,
    RunRecord,
    load_experiment,
    run_experiment,
    with_overrides,
)
from rltops.studies.jobs import Tick, keyed_seed, run_jobs

ROOT = Path(__file__).resolve().parents[2]
FIVE = ROOT / "domains" / "five_rooms.tops"


@pytest.fixture(scope="module")
def domain() -> rltops.Domain:
    return rltops.load(FIVE)


# --- jobs run in workers must be module-level functions (they are pickled) ---


def _draws(job: tuple[int, str, int], tick: Tick) -> tuple[int, list[float]]:
    seed, key, run = job
    rng = np.random.default_rng(keyed_seed(seed, key, run))
    out = []
    for _ in range(5):
        out.append(float(rng.random()))
        tick()
    return run, out


def _sleep_or_fail(job: tuple[str, str], tick: Tick) -> str:
    kind, folder = job
    if kind == "fail":
        time.sleep(0.5)  # let the sleepers start and write their pids
        raise ValueError("job failed on purpose")
    Path(folder, f"{os.getpid()}.pid").write_text("", encoding="utf-8")
    if kind == "quick":
        return kind
    if kind == "deaf":  # as a worker forked a moment before the stop, with the driver's handler
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        Path(folder, "deaf").write_text("", encoding="utf-8")
    time.sleep(60)
    Path(folder, f"{os.getpid()}.done").write_text("", encoding="utf-8")  # never, if stopped
    return kind


def _ignore_sigint(job: int, tick: Tick) -> int:
    os.kill(os.getpid(), signal.SIGINT)  # a worker ignores Ctrl-C: only the parent decides
    time.sleep(0.05)
    return job


def _alive(pid: int) -> bool:
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().split(") ", 1)[1][0] != "Z"
    except (FileNotFoundError, IndexError):
        return False


def _all_ended(pids: list[int], within: float = 120.0) -> bool:
    deadline = time.monotonic() + within
    while any(_alive(p) for p in pids):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


# --- the runner itself ---


def test_results_do_not_depend_on_workers() -> None:
    jobs = [(7, "cfg", r) for r in range(6)]
    ticks: list[int] = []
    one = run_jobs(_draws, jobs, workers=1, on_tick=lambda: ticks.append(1))
    two = run_jobs(_draws, jobs, workers=3)
    assert not one.interrupted and not two.interrupted
    assert [r for r, _ in one.results] == list(range(6))  # in-process: in order
    assert sorted(one.results) == sorted(two.results)
    assert len(ticks) == 6 * 5  # in-process ticks are live
    assert len({tuple(d) for _, d in one.results}) == 6  # every run its own stream


def test_on_done_sees_every_result_as_it_finishes() -> None:
    seen: list[int] = []
    out = run_jobs(
        _draws, [(0, "x", r) for r in range(4)], workers=2, on_done=lambda r: seen.append(r[0])
    )
    assert sorted(seen) == [0, 1, 2, 3]
    assert [r for r, _ in out.results] == seen


def test_a_failing_job_propagates_and_ends_the_workers(tmp_path: Path) -> None:
    jobs = [("sleep", str(tmp_path)), ("sleep", str(tmp_path)), ("fail", str(tmp_path))]
    with pytest.raises(ValueError, match="on purpose"):
        run_jobs(_sleep_or_fail, jobs, workers=3)
    assert not list(tmp_path.glob("*.done"))  # did not wait for the 60 s sleepers
    pids = [int(p.stem) for p in tmp_path.glob("*.pid")]
    assert len(pids) == 2
    assert _all_ended(pids)


def test_an_error_in_the_callback_propagates_in_process() -> None:
    def boom(res: tuple[int, list[float]]) -> None:
        raise RuntimeError(f"callback failed on run {res[0]}")

    with pytest.raises(RuntimeError, match="run 0"):
        run_jobs(_draws, [(0, "x", r) for r in range(3)], workers=1, on_done=boom)


@pytest.mark.parametrize("workers", [1, 2])
def test_an_interrupt_keeps_what_finished(workers: int) -> None:
    seen: list[int] = []

    def stop_after_two(res: tuple[int, list[float]]) -> None:
        seen.append(res[0])
        if len(seen) == 2:
            raise KeyboardInterrupt

    out = run_jobs(_draws, [(0, "x", r) for r in range(8)], workers=workers, on_done=stop_after_two)
    assert out.interrupted
    assert [r for r, _ in out.results] == seen
    assert len(out.results) == 2
    if workers == 1:
        assert seen == [0, 1]


def test_an_interrupt_ends_running_workers(tmp_path: Path) -> None:
    jobs = [("quick", str(tmp_path))] + [("sleep", str(tmp_path))] * 2

    def interrupt(res: str) -> None:
        raise KeyboardInterrupt

    out = run_jobs(_sleep_or_fail, jobs, workers=3, on_done=interrupt)
    assert out.interrupted and out.results == ("quick",)
    assert not list(tmp_path.glob("*.done"))  # did not wait for the sleepers
    pids = [int(p.stem) for p in tmp_path.glob("*.pid")]
    assert pids and _all_ended(pids)


def test_a_worker_deaf_to_sigterm_is_killed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(jobs_module, "STOP_GRACE", 0.2)
    jobs = [("quick", str(tmp_path)), ("deaf", str(tmp_path))]

    def interrupt(res: str) -> None:
        while not (tmp_path / "deaf").exists():  # the deaf job has started
            time.sleep(0.01)
        raise KeyboardInterrupt

    out = run_jobs(_sleep_or_fail, jobs, workers=2, on_done=interrupt)
    assert out.interrupted and out.results == ("quick",)
    pids = [int(p.stem) for p in tmp_path.glob("*.pid")]
    assert pids and not any(_alive(p) for p in pids)  # ended before run_jobs returned


def test_workers_ignore_sigint() -> None:
    out = run_jobs(_ignore_sigint, [1, 2, 3], workers=2)
    assert not out.interrupted and sorted(out.results) == [1, 2, 3]


def test_sigterm_handler_is_restored() -> None:
    before = signal.getsignal(signal.SIGTERM)
    seen: list[object] = []
    run_jobs(_draws, [(0, "x", 0)], on_done=lambda r: seen.append(signal.getsignal(signal.SIGTERM)))
    assert seen and seen[0] is not before  # installed while running
    assert signal.getsignal(signal.SIGTERM) is before


def test_an_empty_job_list() -> None:
    out = run_jobs(_draws, [], workers=4)
    assert out.results == () and not out.interrupted


# --- seeding: the two formulas, exactly ---


def test_seed_formulas() -> None:
    import zlib

    ref = np.random.SeedSequence(3, spawn_key=(zlib.crc32(b"1b"), 2))
    assert keyed_seed(3, "1b", 2).generate_state(4).tolist() == ref.generate_state(4).tolist()


def test_learn_run_r_is_the_job_seed_of_configuration_learn(domain: rltops.Domain) -> None:
    """``learn``'s run r: ``SeedSequence(seed, spawn_key=(crc32("learn"), r)).spawn(1)[0]``."""
    import zlib

    cfg = ExecutorConfig(learner="q")
    result = learn(domain, "room4", cfg, trials=15, runs=3, seed=4, jobs=2, evaluate=False)
    child = np.random.SeedSequence(4, spawn_key=(zlib.crc32(b"learn"), 2)).spawn(1)[0]
    alone = PlanExecutor(
        domain, "room4", make_environment(domain), cfg, rng=np.random.default_rng(child)
    )
    assert [t.steps for t in result.runs[2].trials] == [alone.trial().steps for _ in range(15)]


# --- learn through the runner ---


def test_learn_is_identical_for_one_and_two_jobs(domain: rltops.Domain) -> None:
    a = learn(domain, "room4", trials=25, runs=3, seed=2, jobs=1)
    b = learn(domain, "room4", trials=25, runs=3, seed=2, jobs=2)
    assert np.array_equal(a.steps, b.steps)
    assert [r.greedy for r in a.runs] == [r.greedy for r in b.runs]
    assert [r.run for r in b.runs] == [0, 1, 2]


@pytest.mark.parametrize("jobs", [1, 2])
def test_learn_interrupted_from_a_callback_keeps_finished_runs(
    domain: rltops.Domain, jobs: int
) -> None:
    seen: list[int] = []

    def on_run(res: rltops.exec.RunResult) -> None:
        seen.append(res.run)
        if len(seen) == 2:
            raise KeyboardInterrupt

    result = learn(
        domain, "room4", trials=10, runs=5, seed=1, jobs=jobs, on_run=on_run, evaluate=False
    )
    assert result.interrupted
    assert [r.run for r in result.runs] == sorted(seen)
    if jobs == 1:
        assert seen == [0, 1]
    full = learn(domain, "room4", trials=10, runs=5, seed=1, jobs=1, evaluate=False)
    assert np.array_equal(result.steps, full.steps[sorted(seen)])


def test_progress_bar_on_stderr_only_when_asked(
    domain: rltops.Domain, capsys: pytest.CaptureFixture[str]
) -> None:
    learn(domain, "room4", trials=5, runs=2, seed=0, evaluate=False)
    err = capsys.readouterr().err  # stderr is not a terminal here: no bar
    compiling = "rltops: compiling the learning kernel"  # a cold cache's one line, not a bar
    assert [line for line in err.splitlines() if not line.startswith(compiling)] == []
    learn(domain, "room4", trials=5, runs=2, seed=0, evaluate=False, progress=True)
    err = capsys.readouterr().err
    assert "five_rooms:room4" in err and "10/10" in err


def _python(code: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=1200,  # a cap against a hang only, ≥ 10 × a loaded run (cold compile included): not a clock
    )


@pytest.mark.slow
def test_sigterm_to_the_main_process_keeps_finished_runs(tmp_path: Path) -> None:
    code = f"""
    import json, os, signal
    import rltops
    from rltops.studies import learn
    domain = rltops.load({str(FIVE)!r})
    def on_run(res):
        os.kill(os.getpid(), signal.SIGTERM)
    result = learn(domain, "room4", trials=10, runs=6, seed=0, jobs=2, on_run=on_run)
    print(json.dumps({{"interrupted": result.interrupted, "runs": [r.run for r in result.runs],
                      "restored": signal.getsignal(signal.SIGTERM) == signal.SIG_DFL}}))
    """
    proc = _python(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["interrupted"] and out["restored"]
    assert 1 <= len(out["runs"]) < 6


# --- experiments: interrupt, resume, run records ---


@pytest.mark.slow
def test_experiment_sigterm_then_resume_gives_the_uninterrupted_results(tmp_path: Path) -> None:
    spec = with_overrides(load_experiment("paper"), runs=2, trials=12, only=["1a", "1b", "2"])
    ref = run_experiment(spec, tmp_path / "ref", jobs=1, plot=False)
    assert not ref.interrupted
    code = f"""
    import os, signal
    from rltops.studies.experiment import load_experiment, run_experiment, with_overrides
    spec = with_overrides(load_experiment("paper"), runs=2, trials=12, only=["1a", "1b", "2"])
    done = []
    def on_job(rec):
        done.append(rec)
        if len(done) == 3:
            os.kill(os.getpid(), signal.SIGTERM)
    result = run_experiment(spec, {str(tmp_path / "cut")!r}, jobs=2, plot=False, on_job=on_job)
    print(result.interrupted, sum(len(v) for v in result.runs.values()))
    """
    proc = _python(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    interrupted, kept = proc.stdout.split()
    assert interrupted == "True" and 3 <= int(kept) < 6
    assert json.loads((tmp_path / "cut" / "summary.json").read_text())["interrupted"] is True
    again = run_experiment(spec, tmp_path / "cut", jobs=2, resume=True, plot=False)
    assert not again.interrupted
    for name in ("trials.csv", "table.md"):
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "ref" / name).read_bytes()


OLD_RUN_JSON = (
    '{"config": "1b", "run": 3, "seconds": 0.25, "phases": [{"goal": "room4", "record": false, '
    '"steps": [12, 7], "capped": [0, 1], "greedy": null}, {"goal": "room3", "record": true, '
    '"steps": [5], "capped": [0], "greedy": {"states": 4, "reached": 0, "within_3x": 0, '
    '"mean_length": NaN, "mean_optimal": NaN, "mean_optimal_all": 2.5}}]}'
)


def test_run_record_reads_and_writes_the_old_json() -> None:
    rec = RunRecord.from_json(json.loads(OLD_RUN_JSON))
    assert rec.config == "1b" and rec.run == 3 and rec.seconds == 0.25
    assert rec.phases[0] == PhaseRecord("room4", False, (12, 7), (False, True), None)
    greedy = rec.phases[1].greedy
    assert greedy is not None and greedy.states == 4 and math.isnan(greedy.mean_length)
    assert rec.recorded_steps == [5]
    assert json.dumps(rec.to_json()) == OLD_RUN_JSON
    assert rec["run"] == 3 and rec["config"] == "1b"  # dict-style access still works


def test_experiment_run_files_round_trip(tmp_path: Path) -> None:
    spec = with_overrides(load_experiment("paper"), runs=1, trials=6, only=["1a", "1b", "3"])
    seen: list[RunRecord] = []
    run_experiment(spec, tmp_path, jobs=1, plot=False, on_job=seen.append)
    assert {r.config for r in seen} == {"1a", "1b", "3"}
    for rec in seen:
        text = (tmp_path / "runs" / rec.config / "run-000.json").read_text(encoding="utf-8")
        assert text == json.dumps(rec.to_json()) + "\n"
        assert RunRecord.from_json(json.loads(text)) == rec
    three = next(r for r in seen if r.config == "3")
    assert [p.record for p in three.phases] == [False, True]


def test_render_plots_does_not_import_exec() -> None:
    code = (
        "import sys, rltops.render.plots\n"
        "assert not [m for m in sys.modules if m.startswith('rltops.exec')], sorted(sys.modules)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr


def test_plots_write_pictures(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from rltops.render.plots import plot_curve, plot_graph

    cum = np.cumsum(np.array([[5, 3, 2], [6, 2, 2]]), axis=1)
    assert plot_curve(cum, "a", "t", tmp_path / "c.png") == tmp_path / "c.png"
    paths = plot_graph([cum, np.zeros((0,))], ["a", "b"], "t", tmp_path / "g")
    assert [p.name for p in paths] == ["g.png", "g.svg"]
    assert all(p.stat().st_size > 0 for p in paths)


def test_painter_draws_in_its_child_what_plot_graph_draws(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from rltops.render.plots import Painter, plot_graph

    rng = np.random.default_rng(0)
    curves = [np.cumsum(rng.integers(10, 90, (3, 50)), axis=1) for _ in range(2)]
    direct = plot_graph(curves, ["a", "b"], "t", tmp_path / "direct")
    painter = Painter()
    child = painter._proc
    painted = painter.plot_graph(curves, ["a", "b"], "t", tmp_path / "painted")
    assert [p.name for p in painted] == ["painted.png", "painted.svg"]
    assert painted[0].read_bytes() == direct[0].read_bytes()
    assert child is None or not child.is_alive()  # the child ends once it has drawn
    painter.close()


# --- backends: the options, and Ray asked for without Ray ---


def test_backend_choices_are_the_enum(capsys: pytest.CaptureFixture[str]) -> None:
    from rltops.cli import build_parser
    from rltops.cli.args import BACKENDS
    from rltops.studies.jobs import DEFAULT_BACKEND, Backend

    assert tuple(b.value for b in Backend) == BACKENDS
    with pytest.raises(SystemExit):
        build_parser().parse_args(["experiment", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert f"({DEFAULT_BACKEND.value}, the default)" in help_text


def test_dispatch_checks_its_options() -> None:
    from rltops.errors import UsageError
    from rltops.studies.jobs import Backend, Dispatch

    assert Dispatch("ray", 2).backend is Backend.RAY and Dispatch(jobs=3).workers == 3
    with pytest.raises(UsageError, match="unknown backend 'spark'"):
        Dispatch("spark")
    with pytest.raises(UsageError, match="--address is for --backend ray"):
        Dispatch(address="auto")


def test_importing_rltops_never_imports_ray() -> None:
    code = (
        "import sys, rltops, rltops.cli, rltops.studies.experiment, rltops.studies.jobs\n"
        "from rltops.cli import build_parser\n"
        "build_parser()\n"
        "assert 'ray' not in sys.modules\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("command", ["learn", "experiment", "sweep"])
def test_backend_ray_without_ray_is_a_one_line_error(command: str, tmp_path: Path) -> None:
    target = {
        "learn": [str(FIVE), "--goal", "room4"],
        "experiment": ["paper"],
        "sweep": [str(ROOT / "experiments" / "sweep_max_segment.toml")],
    }[command]
    code = (
        "import sys\n"
        "sys.modules['ray'] = None  # as if Ray were not installed\n"
        "from rltops.cli import main\n"
        f"sys.exit(main({[command, *target, '--backend', 'ray', '--out', str(tmp_path / 'o')]!r}))\n"
    )
    proc = _python(code, tmp_path)
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        "--backend ray needs Ray, which is not installed: pip install 'rltops[ray]'"
    ]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_on_done_waits_until_it_has_written(signum: int) -> None:
    written: list[int] = []

    def write(res: tuple[int, list[float]]) -> None:
        os.kill(os.getpid(), signum)  # Ctrl-C while the driver writes a result
        time.sleep(0.01)
        written.append(res[0])  # still reached: the write is whole

    out = run_jobs(_draws, [(0, "x", r) for r in range(4)], workers=1, on_done=write)
    assert out.interrupted and written == [0] and len(out.results) == 1


@pytest.mark.parametrize("workers", [1, 2])
def test_write_runs_here_before_a_result_counts(workers: int) -> None:
    import threading

    written: set[int] = set()
    where: set[str] = set()

    def write(res: tuple[int, list[float]]) -> None:
        time.sleep(0.01)
        where.add(threading.current_thread().name)
        written.add(res[0])

    def on_done(res: tuple[int, list[float]]) -> None:
        assert res[0] in written  # written before it counts
        assert threading.current_thread() is threading.main_thread()

    jobs = [(0, "x", r) for r in range(6)]
    out = run_jobs(_draws, jobs, workers=workers, write=write, on_done=on_done)
    assert written == set(range(6)) and len(out.results) == 6
    assert all(name.startswith("rltops-write") for name in where)  # while the next jobs run
    if workers == 1:
        assert [r for r, _ in out.results] == list(range(6))  # in-process: counted in order


def test_an_interrupt_in_process_counts_what_was_being_written() -> None:
    written: list[int] = []

    def write(res: tuple[int, list[float]]) -> None:
        time.sleep(0.02)
        written.append(res[0])

    def stop_at_two(res: tuple[int, list[float]]) -> None:
        if res[0] == 1:
            raise KeyboardInterrupt

    out = run_jobs(_draws, [(0, "x", r) for r in range(8)], write=write, on_done=stop_at_two)
    kept = [r for r, _ in out.results]
    assert out.interrupted and kept == list(range(len(kept))) and len(kept) >= 2
    assert sorted(written) == kept  # every result counted was written, and only those


def test_a_domain_travels_as_its_text(domain: rltops.Domain) -> None:
    import pickle

    from rltops.studies.jobs import _DOMAINS, DomainText

    sent = DomainText.of(domain)
    assert sent.path == str(FIVE) and "top go24" in sent.text
    _DOMAINS.clear()  # as in a fresh worker: parsed from the text
    again = pickle.loads(pickle.dumps(sent)).load()
    assert again == domain and again.tops == domain.tops
    assert again is sent.load()  # once per process


def test_a_child_forked_inside_the_handlers_acts_as_a_worker(tmp_path: Path) -> None:
    """A process forked while the runner's handlers are installed (as a pool worker is, before
    its initializer runs) ends on SIGTERM and ignores Ctrl-C, whichever handler it inherited."""
    from rltops.studies.jobs import _interrupts_flagged, interrupts_deferred, sigterm_as_interrupt

    cases = [
        (_interrupts_flagged, True),
        (interrupts_deferred, True),
        (sigterm_as_interrupt, False),
    ]
    for handlers, takes_sigint in cases:
        with handlers():
            pid = os.fork()
            if pid == 0:  # the child: Ctrl-C must not end it, SIGTERM must
                if takes_sigint:
                    os.kill(os.getpid(), signal.SIGINT)
                Path(tmp_path, "alive").write_text("", encoding="utf-8")
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(120)  # SIGTERM ends it at once; only a swallowed one waits
                os._exit(0)  # SIGTERM was swallowed: exit 0 tells the parent
            _, status = os.waitpid(pid, 0)
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGTERM, handlers
        assert (tmp_path / "alive").exists(), handlers
        (tmp_path / "alive").unlink()
