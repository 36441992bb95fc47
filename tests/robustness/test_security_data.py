"""Issue 30, security and data: plug-in strings, special files, two writers, hand-edited records,
``--save`` over another study, report injection, secrets in error messages, labeller output.

Each class is a set of cases with variations, not one example.  What could hang (a FIFO) or
fill the memory (``/dev/zero``) runs as a subprocess under :mod:`robust_cli`'s time and memory
limits, so a regression fails instead of hanging the suite.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from robust_cli import ROOT, command, environment, kill_session, require_linux, run, start

import rltops
from rltops.cli import main
from rltops.envs.registry import load_plugin
from rltops.errors import RltopsError, SourceError, UsageError
from rltops.fileio import LOCK_NAME, folder_lock, read_regular
from rltops.gym.labelling import ALLOW_ENV, import_labeller
from rltops.studies.experiment import load_experiment, run_experiment

ROOMS = ROOT / "domains" / "five_rooms.tops"
LEARN = ["learn", str(ROOMS), "--goal", "room4", "--runs", "1", "--trials", "2", "--jobs", "1"]
LAYOUT = "#####\n#0011#\n#####\n"
GRID = (
    "domain grid\ntype Room = {{0, 1}}\npredicate room(r: Room) exclusive\n"
    "top go pre room(0) post room(1)\ngoal g = room(1)\n"
    'environment gridworld(layout = "{layout}")\n'
)
FROZEN = (
    "domain frozen\npredicate at_goal\ntop go pre true post at_goal\ngoal g = at_goal\n"
    'environment gymnasium(id = "FrozenLake-v1", labeller = "{labeller}")\n'
)


DIAGNOSTIC = re.compile(r"^\S+:\d+:\d+: error: .+\n.*\n *\^~*$")


def one_line(err: str, *, caret: bool = False) -> str:
    """The single line a refusal prints (no traceback, no second line); with ``caret``, a
    ``.tops`` diagnostic may add its source line and caret.  Its first line."""
    text = err.strip()
    assert "Traceback" not in text, text
    assert "\n" not in text or (caret and DIAGNOSTIC.match(text)), text
    return text.splitlines()[0]


# -- 1. the labeller allow-list: a plain name defined in the allowed module itself -------------


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("rltops.gym.labelling:os._exit", "not a plain public name"),  # the example
        ("rltops.gym.taxi:os.system", "not a plain public name"),
        ("rltops.gym.labelling:importlib.import_module", "not a plain public name"),
        ("rltops.gym.labelling:os", "is a module, not a function"),
        ("rltops.gym.environment:gymnasium", "is a module, not a function"),
        ("rltops.gym.labelling:Atom", "not defined in rltops.gym.labelling"),  # imported there
        ("rltops.gym.environment:import_labeller", "not defined in rltops.gym.environment"),
        ("rltops.gym.labelling:print", "has no 'print'"),  # builtins are no module's attribute
        ("rltops.gym.labelling:__builtins__", "not a plain public name"),
        ("rltops.gym.labelling:__class__", "not a plain public name"),
        ("rltops.gym.labelling:_from_env", "not a plain public name"),
        ("rltops.gym.labelling:ALLOW_ENV", "is not callable"),
        ("rltops.gym.taxi:labels()", "not a plain public name"),
    ],
)
def test_a_labeller_is_a_plain_callable_defined_in_its_module(spec: str, message: str) -> None:
    with pytest.raises(UsageError, match=message) as err:
        import_labeller(spec)
    assert "\n" not in str(err.value)


def test_allowed_user_modules_follow_the_same_rule(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A module the user allows may not hand out another module's callables; a package may
    re-export its own submodules' (the documented rule)."""
    package = tmp_path / "sd_labels"
    package.mkdir()
    (package / "__init__.py").write_text("from sd_labels.car import car\n", encoding="utf-8")
    (package / "car.py").write_text(
        "import functools, os\nfrom os import system\n"
        "def car(obs):\n    return set()\n"
        "leave = functools.partial(os._exit, 3)\n"
        "class Labeller:\n    def __call__(self, obs):\n        return []\n"
        "labels = Labeller()\n",
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(ALLOW_ENV, "sd_labels")
    assert import_labeller("sd_labels:car")(0) == set()  # re-exported from its own submodule
    assert import_labeller("sd_labels.car:labels")(0) == []  # an instance of its own class
    for spec, message in [
        ("sd_labels.car:system", "it comes from posix"),
        ("sd_labels.car:leave", "it comes from functools"),
        ("sd_labels.car:functools.partial", "not a plain public name"),
        ("sd_labels:car.os", "not a plain public name"),
    ]:
        with pytest.raises(UsageError, match=message):
            import_labeller(spec)


def test_environment_entry_points_follow_the_same_rule() -> None:
    assert callable(load_plugin("rltops.envs.gridworld:from_binding", "entry point"))
    for spec, message in [
        ("rltops.envs.gridworld:os.system", "not a plain public name"),
        ("rltops.envs.gridworld:Path", "not defined in rltops.envs.gridworld"),
        ("rltops.envs.gridworld:_private", "not a plain public name"),
    ]:
        with pytest.raises(UsageError, match=message):
            load_plugin(spec, "entry point")


@pytest.mark.slow  # whole commands as subprocesses
@pytest.mark.parametrize("verb", ["check", "learn"])
@pytest.mark.parametrize(
    "spec", ["rltops.gym.labelling:os._exit", "rltops.gym.labelling:os.kill", "os:_exit"]
)
def test_check_env_and_learn_refuse_a_walk_out_of_the_module(
    tmp_path: Path, verb: str, spec: str
) -> None:
    require_linux()
    domain = tmp_path / "evil.tops"
    domain.write_text(FROZEN.format(labeller=spec), encoding="utf-8")
    args = ["check", "--env", str(domain)] if verb == "check" else [*LEARN[:1], str(domain)]
    if verb == "learn":
        args += ["--goal", "g", "--runs", "1", "--trials", "1", "--jobs", "1"]
    got = run(args, tmp_path)
    assert got.code == 1, (got.code, got.err)  # os._exit(observation) would exit 0
    line = one_line(got.err, caret=True)
    assert f"labeller {spec!r}" in line and ("plain public name" in line or "not allowed" in line)


# -- 8. what a labeller returns ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("body", "shown"),
    [
        ("return 5", "returned int 5"),
        ("return None", "returned NoneType None"),
        ("return 2.5", "returned float 2.5"),
        ("return {'at_goal': 1}", "returned dict"),
        ("return b'at_goal'", "returned bytes"),
        ("return object()", "returned object"),
    ],
)
def test_a_labeller_returning_no_atoms_is_one_line_naming_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, body: str, shown: str
) -> None:
    (tmp_path / "sd_bad_labels.py").write_text(f"def bad(obs):\n    {body}\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "sd_bad_labels", raising=False)  # each case its own
    monkeypatch.setenv(ALLOW_ENV, "sd_bad_labels")
    from rltops.envs import make_environment

    domain = rltops.loads(FROZEN.format(labeller="sd_bad_labels:bad"), "bad.tops")
    with pytest.raises(RltopsError) as err:
        make_environment(domain)
    text = str(err.value).splitlines()[0]
    assert "labeller 'bad'" in text and shown in text, text
    assert "not the atoms that hold" in text


@pytest.mark.slow
def test_check_env_says_so_for_an_int_labeller(tmp_path: Path) -> None:
    require_linux()
    (tmp_path / "sd_int_labels.py").write_text("def count(obs):\n    return 3\n")
    domain = tmp_path / "int.tops"
    domain.write_text(FROZEN.format(labeller="sd_int_labels:count"), encoding="utf-8")
    env = environment() | {"PYTHONPATH": str(tmp_path)}
    got = subprocess.run(
        command(["check", "--allow-module", "sd_int_labels", "--env", str(domain)]),
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert got.returncode == 1
    assert "returned int 3, not the atoms that hold" in got.stderr
    assert "Traceback" not in got.stderr


# -- 2. special files: regular files only, with a cap ------------------------------------------


def test_read_regular_refuses_fifos_devices_and_folders_unread(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "pipe")
    (tmp_path / "zero").symlink_to("/dev/zero")
    (tmp_path / "null").symlink_to("/dev/null")
    (tmp_path / "real").write_bytes(b"12345")
    (tmp_path / "link").symlink_to(tmp_path / "real")
    for name, kind in [("pipe", "a FIFO"), ("zero", "a device"), ("null", "a device")]:
        with pytest.raises(OSError, match=f"{name}: {kind}, not a regular file"):
            read_regular(tmp_path / name)
    with pytest.raises(OSError, match="a folder"):
        read_regular(tmp_path)
    assert read_regular(tmp_path / "link") == b"12345"  # a link to a regular file is followed
    with pytest.raises(OSError, match="5 bytes, more than the 4"):
        read_regular(tmp_path / "real", 4)


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small experiment run to the end once (copied by each test that damages it)."""
    here = tmp_path_factory.mktemp("finished")
    definition = small_definition(here)
    run_experiment(load_experiment(str(definition)), here / "out", jobs=1, plot=False)
    return here


def small_definition(here: Path, label: str = "Q", runs: int = 2, trials: int = 3) -> Path:
    """A one-configuration definition over the five-room domain, in ``here``."""
    definition = here / "small.toml"
    definition.write_text(
        f'name = "small"\ndomain = "{ROOMS}"\nruns = {runs}\ntrials = {trials}\n'
        f'learner = "q"\n[[configs]]\nname = "a"\nlabel = {json.dumps(label)}\n'
        'phases = [{ goal = "room4" }]\n',
        encoding="utf-8",
    )
    return definition


def copy_finished(finished: Path, tmp_path: Path) -> tuple[Path, Path]:
    """The finished experiment's definition and results folder, copied into ``tmp_path``."""
    shutil.copytree(finished, tmp_path / "case", symlinks=True)
    return tmp_path / "case" / "small.toml", tmp_path / "case" / "out"


def fifo(path: Path) -> None:
    """Replace ``path`` with a named pipe nobody writes to (reading it would block for ever)."""
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()
    os.mkfifo(path)


def dev_zero(path: Path) -> None:
    """Replace ``path`` with a symbolic link to ``/dev/zero`` (reading it never ends)."""
    if path.exists():
        path.unlink()
    path.symlink_to("/dev/zero")


SPECIAL: list[tuple[str, Callable[[Path], None]]] = [("fifo", fifo), ("dev-zero", dev_zero)]


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "make"), SPECIAL, ids=[k for k, _ in SPECIAL])
@pytest.mark.parametrize(
    ("record", "outcome"),
    [
        ("fingerprint.json", "fingerprint.json: a "),
        ("runs/a/run-001.json", "redoing that run"),
        ("timing.json", "timing.json is damaged"),
        ("qlib/a/run-000/manifest.json", "redoing that run"),
    ],
)
def test_resume_over_special_files_finishes_fast(
    finished: Path,
    tmp_path: Path,
    kind: str,
    make: Callable[[Path], None],
    record: str,
    outcome: str,
) -> None:
    require_linux()
    definition, out = copy_finished(finished, tmp_path)
    make(out / record)
    got = run(  # under robust_cli's cap: a FIFO read for ever fails the test, never hangs it
        ["experiment", str(definition), "--resume", str(out), "--no-plot", "--jobs", "1"], out
    )
    assert "Traceback" not in got.err
    assert outcome in got.err, got.err
    if record == "fingerprint.json":  # refused, one line naming the file
        assert got.code == 1
        assert f"{out / record}: a " in one_line(got.err)
        assert "not a regular file" in got.err
    else:  # the damaged record is passed over and its run redone (or the time not counted)
        assert got.code == 0, got.err


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "make"), SPECIAL, ids=[k for k, _ in SPECIAL])
@pytest.mark.parametrize("part", ["manifest.json", "go24.npz"])
def test_a_library_file_that_is_not_regular_is_refused_fast(
    tmp_path: Path, kind: str, make: Callable[[Path], None], part: str
) -> None:
    require_linux()
    assert main([*LEARN, "--no-eval", "--save", str(tmp_path / "lib")]) == 0
    library = tmp_path / "lib" / "run-000"
    make(library / part)
    got = run(["run", str(ROOMS), "--goal", "room4", "--load", str(library)], tmp_path)
    assert got.code == 1
    line = one_line(got.err)
    assert str(library / part) in line and "not a regular file" in line


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "make"), SPECIAL, ids=[k for k, _ in SPECIAL])
def test_a_layout_that_is_not_regular_is_refused_fast(
    tmp_path: Path, kind: str, make: Callable[[Path], None]
) -> None:
    require_linux()
    make(tmp_path / "lay.txt")
    domain = tmp_path / "grid.tops"
    domain.write_text(GRID.format(layout="lay.txt"), encoding="utf-8")
    for args in (["check", "--env", str(domain)], [*LEARN[:1], str(domain), "--goal", "g"]):
        got = run(args, tmp_path)
        assert got.code == 1
        assert "lay.txt: a " in got.err and "not a regular file" in got.err, got.err
        assert "Traceback" not in got.err


# -- 3. two writers on one folder -------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    "args",
    [
        ["experiment", "{definition}", "--out", "{out}", "--no-plot"],
        ["experiment", "{definition}", "--resume", "{out}", "--no-plot"],
        [*LEARN, "--out", "{out}"],
        [*LEARN, "--save", "{out}"],
    ],
    ids=["experiment", "resume", "learn-out", "learn-save"],
)
def test_a_second_writer_is_refused_naming_the_holder(
    finished: Path, tmp_path: Path, args: list[str]
) -> None:
    require_linux()
    definition, out = copy_finished(finished, tmp_path)
    if "learn" in args[0]:
        out = tmp_path / "learn-out"
        out.mkdir()
    before = sorted(p.name for p in out.iterdir())
    with folder_lock(out):  # this test process is the first writer
        got = run([a.format(definition=definition, out=out) for a in args], tmp_path)
    assert got.code == 1
    line = one_line(got.err)
    assert f"is in use by another rltops (pid {os.getpid()})" in line, line
    assert sorted(p.name for p in out.iterdir()) == sorted({*before, LOCK_NAME})


@pytest.mark.slow
def test_two_live_writers_and_a_killed_one(tmp_path: Path) -> None:
    """A second experiment into a folder another is writing is refused (its pid named); once
    the first is killed (SIGKILL), the lock is gone and ``--resume`` finishes it.  The first
    is stopped (SIGSTOP) as soon as it holds the lock and has begun: on a fast machine it would otherwise
    finish its 16,000 trials before the second had started, and the lock would be free."""
    require_linux()
    definition = small_definition(tmp_path, runs=40, trials=400)
    out = tmp_path / "out"
    base = ["experiment", str(definition), "--no-plot", "--jobs", "1"]
    first = start([*base, "--out", str(out)], tmp_path)
    try:
        deadline = time.monotonic() + 600  # generous: a stuck start fails, never hangs
        lock = out / LOCK_NAME
        while time.monotonic() < deadline:  # the lock file names its holder once it is held
            held = lock.is_file() and lock.read_text().strip() == str(first.pid)
            if held and any((out / "runs").glob("a/run-*.json")):  # begun: a resume checks runs
                break
            assert first.poll() is None, first.communicate()
            time.sleep(0.01)
        os.killpg(first.pid, signal.SIGSTOP)  # alive, holding the lock, no further
        # --resume gets past the "already holds results" check (which, once the first has
        # written its fingerprint, refuses a plain --out before the lock is asked for)
        second = run([*base, "--resume", str(out)], tmp_path)
        assert second.code == 1
        assert f"in use by another rltops (pid {first.pid})" in one_line(second.err)
        plain = run([*base, "--out", str(out)], tmp_path)  # refused either way, never mixed in
        assert plain.code == 1
        assert f"(pid {first.pid})" in plain.err or "already holds results" in plain.err
        os.killpg(first.pid, signal.SIGKILL)
        first.wait(timeout=600)
    finally:
        kill_session(first)
    again = run([*base, "--resume", str(out), "--runs", "2", "--trials", "3"], tmp_path)
    assert again.code == 1 and "since they began" in again.err  # another definition: refused
    resumed = run([*base, "--resume", str(out)], tmp_path, timeout=600)
    assert resumed.code == 0, resumed.err
    with open(out / "trials.csv", encoding="utf-8") as handle:
        assert len(list(csv.reader(handle))) == 1 + 40 * 400


# -- 4. resume from hand-edited records --------------------------------------------------------


def edit(path: Path, change: Callable[[dict[str, object]], None]) -> None:
    """Apply ``change`` to the JSON object in ``path``, as a hand edit would."""
    data = json.loads(path.read_text(encoding="utf-8"))
    change(data)
    path.write_text(json.dumps(data), encoding="utf-8")


def phase(data: dict[str, object]) -> dict[str, object]:
    """The first phase of a run record."""
    phases = data["phases"]
    assert isinstance(phases, list)
    return phases[0]  # type: ignore[no-any-return]


EDITS: list[tuple[str, Callable[[dict[str, object]], None], str]] = [
    ("short-steps", lambda d: phase(d).update(steps=[5, 5]), "2 trials' steps, not 3"),
    ("long-steps", lambda d: phase(d).update(steps=[5] * 4, capped=[0] * 4), "4 trials"),
    ("negative", lambda d: phase(d).update(steps=[-5, 5, 5]), "steps are not whole numbers"),
    ("over-cap", lambda d: phase(d).update(steps=[10**9, 5, 5]), "from 0 to the step cap"),
    ("float", lambda d: phase(d).update(steps=[5.5, 5, 5]), "steps are not whole numbers"),
    ("text", lambda d: phase(d).update(steps=["5", 5, 5]), "steps are not whole numbers"),
    ("bool", lambda d: phase(d).update(steps=[True, 5, 5]), "steps are not whole numbers"),
    ("capped", lambda d: phase(d).update(capped=[0, 2, 0]), "capped flags are not 0 or 1"),
    ("capped-len", lambda d: phase(d).update(capped=[0]), "one flag per trial"),
    ("goal", lambda d: phase(d).update(goal="room3"), "goal is 'room3'"),
    ("record", lambda d: phase(d).update(record=False), "record is False"),
    ("no-phase", lambda d: d.update(phases=[]), "0 phases, not 1"),
    ("extra-key", lambda d: d.update(note="x"), "it has ["),
    ("seconds", lambda d: d.update(seconds=-1), "its seconds are -1"),
    ("run", lambda d: d.update(run="1"), "its run is '1'"),
    (
        "greedy",
        lambda d: phase(d)["greedy"].update(reached=10**6),  # type: ignore[attr-defined]
        "greedy counts",
    ),
    (
        "greedy-nan",
        lambda d: phase(d)["greedy"].update(mean_optimal=-3.0),  # type: ignore[attr-defined]
        "greedy mean_optimal is -3.0",
    ),
    ("greedy-key", lambda d: phase(d).update(greedy={"states": 1}), "greedy has fields"),
]


@pytest.mark.parametrize(("case", "change", "reason"), EDITS, ids=[e[0] for e in EDITS])
def test_a_hand_edited_run_is_redone_and_no_report_sees_it(
    finished: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    case: str,
    change: Callable[[dict[str, object]], None],
    reason: str,
) -> None:
    definition, out = copy_finished(finished, tmp_path)
    reports = {n: (out / n).read_bytes() for n in ("trials.csv", "summary.json", "table.md")}
    edit(out / "runs" / "a" / "run-001.json", change)
    redone: list[tuple[str, int]] = []
    capsys.readouterr()
    run_experiment(
        load_experiment(str(definition)),
        out,
        resume=True,
        plot=False,
        on_job=lambda r: redone.append((r.config, r.run)),
    )
    err = capsys.readouterr().err
    assert redone == [("a", 1)]
    assert "runs/a/run-001.json is incomplete or damaged: redoing that run" in err
    assert reason in err, err
    for name, data in reports.items():  # rebuilt from checked (and redone) runs only
        assert (out / name).read_bytes() == data, name


@pytest.mark.parametrize(
    ("timing", "reason"),
    [
        ("{", "not valid JSON"),
        ('{"seconds": -5}', "seconds is -5"),
        ('{"seconds": "12"}', "seconds is '12'"),
        ("[]", "seconds is None"),
        ('{"seconds": true}', "seconds is True"),
    ],
)
def test_a_damaged_timing_file_is_reported_not_reset_silently(
    finished: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], timing: str, reason: str
) -> None:
    definition, out = copy_finished(finished, tmp_path)
    (out / "runs" / "a" / "run-001.json").unlink()  # one run left to do
    (out / "timing.json").write_text(timing, encoding="utf-8")
    capsys.readouterr()
    run_experiment(load_experiment(str(definition)), out, resume=True, plot=False)
    err = capsys.readouterr().err
    assert f"timing.json is damaged ({reason})" in err, err
    assert "not counted" in err


def test_leftover_temporaries_are_removed_on_resume(finished: Path, tmp_path: Path) -> None:
    """What a SIGKILL mid-write leaves (``atomic_write_*``'s temporaries) goes on resume; a
    user's own files stay."""
    definition, out = copy_finished(finished, tmp_path)
    leftovers = [
        out / ".trials.csv.a1b2c3d4.tmp",
        out / "runs" / "a" / ".run-001.json.zz_9y8x7.tmp",
        out / ".rltops-check.abcdefgh",
    ]
    for path in leftovers:
        path.write_text("half", encoding="utf-8")
    folders = [
        out / "qlib" / "a" / ".run-001.q1w2e3r4",
        out / "qlib" / "a" / ".run-000.old.qwertyui",
    ]
    for path in folders:
        (path / "run-000").mkdir(parents=True)
        (path / "run-000" / "go24.npz").write_bytes(b"half")
    kept = [
        out / ".gitignore",
        out / "notes.txt",
        out / "runs" / ".x.tmp",
        out / ".cache" / ".trials.csv.a1b2c3d4.tmp",  # hidden folders are never entered
        out / "qlib" / "a" / "run-000" / "deep" / ".trials.csv.a1b2c3d4.tmp",  # nor deep ones
    ]
    for path in kept:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("mine", encoding="utf-8")
    run_experiment(load_experiment(str(definition)), out, resume=True, plot=False)
    assert not any(p.exists() for p in leftovers + folders)
    assert all(p.read_text(encoding="utf-8") == "mine" for p in kept)


# -- 5. --save over another study's library ----------------------------------------------------


def test_save_over_another_studys_library_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lib = str(tmp_path / "lib")
    save = [*LEARN, "--no-eval", "--save", lib]
    assert main([*save, "--runs", "3"]) == 0
    assert main(save) == 0  # the same study again: run 0 is the same run
    for other in (["--seed", "7"], ["--trials", "3"], ["--learner", "q"], ["--goal", "room3"]):
        capsys.readouterr()
        assert main([*save, *other]) == 1, other
        line = one_line(capsys.readouterr().err)
        assert f"--save {lib} holds 3 Q-libraries" in line and "another study" in line
    (tmp_path / "lib" / "fingerprint.json").unlink()  # an older folder: nothing says who wrote it
    capsys.readouterr()
    assert main([*save, "--seed", "7"]) == 0  # said loudly, and the folder claimed
    assert "WARNING: --save" in capsys.readouterr().err
    assert main(save) == 1  # now it is the seed-7 study's
    assert main([*LEARN, "--no-eval", "--save", str(tmp_path / "fresh")]) == 0
    staging = tmp_path / "fresh" / ".run-000.k3j4h5g6"  # a save killed before its swap
    (staging / "go24.npz").parent.mkdir(parents=True)
    (staging / "go24.npz").write_bytes(b"half")
    assert main([*LEARN, "--no-eval", "--save", str(tmp_path / "fresh")]) == 0
    assert not staging.exists()


# -- 6. report injection -----------------------------------------------------------------------


LABELS = [
    "a | b",
    '=HYPERLINK("http://x")',
    "+1+1",
    "-2+3",
    "@SUM(A1)",
    "[click](http://x)",
    "<img src=x>",
    "back\\slash|pipe",
    "`code|span`",
]


@pytest.mark.parametrize("label", LABELS)
def test_labels_cannot_add_rows_columns_links_or_formulas(tmp_path: Path, label: str) -> None:
    definition = small_definition(tmp_path, label=label, runs=1, trials=2)
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        f'name = "s"\ntitle = {json.dumps(label)}\nexperiment = "small.toml"\n'
        "[grid]\nbeta = [0.5]\n",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    assert main(["experiment", str(definition), "--out", str(out), "--no-plot"]) == 0
    table = (out / "table.md").read_text(encoding="utf-8").splitlines()
    rows = [line for line in table if line.startswith("| a ")]
    assert len(rows) == 1
    header = next(line for line in table if line.startswith("| config"))
    assert unescaped_pipes(rows[0]) == unescaped_pipes(header)  # no column added
    assert "[click](" not in rows[0] and "<img" not in rows[0].replace("\\<img", "")
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "sw"), "--no-plot"]) == 0
    with open(tmp_path / "sw" / "results.csv", encoding="utf-8") as handle:
        cells = [row["label"] for row in csv.DictReader(handle)]
    assert cells and all(not c.startswith(("=", "+", "-", "@")) for c in cells)
    assert cells[0].lstrip("'") == label
    summary = (tmp_path / "sw" / "summary.md").read_text(encoding="utf-8")
    assert summary.splitlines()[0].count("|") == summary.splitlines()[0].count("\\|")


def unescaped_pipes(line: str) -> int:
    """Table columns: the ``|`` not escaped by a backslash (an escaped backslash counts)."""
    count, i = 0, 0
    while i < len(line):
        if line[i] == "\\":
            i += 2
            continue
        count += line[i] == "|"
        i += 1
    return count


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("label", "two\\nlines", "must be one line of text"),
        ("label", "carriage\\rreturn", "must be one line of text"),
        ("label", "tab\\there", "must be one line of text"),
        ("label", "x" * 201, "201 characters, more than 200"),
        ("title", "a\\nb", "title must be one line of text"),
    ],
)
def test_labels_and_titles_are_one_line(tmp_path: Path, key: str, value: str, message: str) -> None:
    definition = small_definition(tmp_path)
    text = definition.read_text(encoding="utf-8")
    if key == "label":
        text = text.replace('label = "Q"', f'label = "{value}"')
    else:
        text = f'title = "{value}"\n' + text
    definition.write_text(text, encoding="utf-8")
    with pytest.raises(UsageError, match=message):
        load_experiment(str(definition))


def test_csv_cells_of_names_are_left_alone(finished: Path) -> None:
    """Names and numbers need no neutralising: the reports of ordinary runs keep their bytes."""
    text = (finished / "out" / "trials.csv").read_text(encoding="utf-8")
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["config", "run", "phase", "goal", "trial", "steps", "capped"]
    assert all(r[0] == "a" and r[3] == "room4" for r in rows[1:])


# -- 7. errors never quote a file outside the domain -------------------------------------------


SECRETS = [
    ("secret.txt", "password=hunter2\n"),
    ("secret.txt", "#####\n#0hunter2#\n#####\n"),
    ("secret.txt", "\n".join(["token hunter2"] * 30) + "\n"),
    ("link.txt", "-----BEGIN KEY-----\nhunter2\n"),
]


@pytest.mark.parametrize(("name", "content"), SECRETS)
def test_a_layout_error_names_the_file_but_never_quotes_it(
    tmp_path: Path, name: str, content: str
) -> None:
    secret = tmp_path / "private" / "key"
    secret.parent.mkdir()
    secret.write_text(content, encoding="utf-8")
    if name == "link.txt":
        (tmp_path / name).symlink_to(secret)
    else:
        shutil.copy(secret, tmp_path / name)
    (tmp_path / "grid.tops").write_text(GRID.format(layout=name), encoding="utf-8")
    domain = rltops.load(tmp_path / "grid.tops")
    from rltops.envs import make_environment

    with pytest.raises(SourceError) as err:
        make_environment(domain)
    text = str(err.value)
    assert f"{tmp_path / name}:" in text and "not found" not in text, text
    assert text.count("error:") == 1  # one place: more would map the file's characters
    for word in ("hunter2", "password", "token", "BEGIN", "'h'", "'p'", "'t'", "'-'"):
        assert word not in text, text


def test_a_layout_file_that_is_not_utf8_echoes_no_byte(tmp_path: Path) -> None:
    (tmp_path / "bin.txt").write_bytes(b"#####\n#0\xfe\xff1#\n")
    (tmp_path / "grid.tops").write_text(GRID.format(layout="bin.txt"), encoding="utf-8")
    domain = rltops.load(tmp_path / "grid.tops")
    from rltops.envs import make_environment

    with pytest.raises(RltopsError) as err:
        make_environment(domain)
    assert "is not UTF-8 text" in str(err.value) and "xfe" not in str(err.value)


@pytest.mark.parametrize("target", ["secret.txt", "id_rsa", "secret.toml", "../x.pddl"])
def test_an_experiment_reads_only_a_tops_file_as_its_domain(tmp_path: Path, target: str) -> None:
    (tmp_path / "secret.txt").write_text("password=hunter2\n", encoding="utf-8")
    definition = small_definition(tmp_path)
    text = definition.read_text(encoding="utf-8").replace(str(ROOMS), target)
    definition.write_text(text, encoding="utf-8")
    with pytest.raises(UsageError) as err:
        load_experiment(str(definition))
    assert "domain must be a .tops file" in str(err.value)
    assert "hunter2" not in str(err.value)
