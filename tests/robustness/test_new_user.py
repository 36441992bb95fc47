"""What a new user trips on (issue 30), each class with its variations.

* The first compiled run compiles the kernel: it is announced, kept out of the progress
  bar's ETA and of the throughput, and recorded apart in ``timing.json``.
* No test depends on wall time: every subprocess cap is generous (an AST scan of tests/).
* The command line says what it means: ``experiment --help`` lists the shipped experiments
  (not the sweeps), "first N trials" names what was shown, ``plan FILE.tops --init`` prints
  the file's names, exit codes follow one convention, an unknown option names the
  sub-command's help, every documented library name is in ``rltops.__all__``, and a name too
  long to be a file name is an error at its place before any work.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from robust_cli import ROOT, command, environment, require_linux, run

import rltops
from rltops.cli import build_parser, main
from rltops.exec import core
from rltops.exec.settings import Engine
from rltops.resources import shipped_experiments, shipped_sweeps

ROOMS = str(ROOT / "domains" / "five_rooms.tops")
NUMBA = importlib.util.find_spec("numba") is not None


# -- compiling the kernel -------------------------------------------------------------------


def test_kernel_cached_looks_for_numbas_index(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    from rltops.exec.native import cache_dir

    assert not core.kernel_cached()  # no folder at all
    where = cache_dir() / "exec_0123"
    where.mkdir(parents=True)
    (where / "compiled.other-12.py311.nbi").write_bytes(b"")  # another function's index
    assert not core.kernel_cached()
    (where / "compiled._entry-48.py311.nbi").write_bytes(b"")
    assert core.kernel_cached()


@pytest.fixture
def fake_kernel(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The compiled kernel not loaded yet, and a loader that only records that it ran."""
    loaded: list[str] = []

    def load() -> str:
        loaded.append("load")
        core._COMPILED = "kernel"  # type: ignore[attr-defined]
        return "kernel"

    monkeypatch.setattr(core, "_COMPILED", None)
    monkeypatch.setattr(core, "_compiled_entry", load)
    monkeypatch.setattr(core, "compiled_unavailable", lambda: None)
    return loaded


@pytest.mark.parametrize(
    ("engines", "cached", "notices", "loads"),
    [
        ([Engine.COMPILED], False, 1, 1),  # a cold cache: said first, then compiled
        ([Engine.AUTO], False, 1, 1),  # auto may run compiled
        ([Engine.COMPILED], True, 0, 1),  # a warm cache: loaded quietly
        ([Engine.PYTHON], False, 0, 0),  # nothing compiled, nothing said
        ([], False, 0, 0),
    ],
)
def test_a_cold_kernel_cache_is_announced_once(
    fake_kernel: list[str],
    monkeypatch: pytest.MonkeyPatch,
    engines: list[Engine],
    cached: bool,
    notices: int,
    loads: int,
) -> None:
    monkeypatch.setattr(core, "kernel_cached", lambda: cached)
    said: list[str] = []
    seconds = core.preload(engines, notice=said.append)
    assert len(said) == notices and len(fake_kernel) == loads and seconds >= 0.0
    if said:
        assert said[0] == (
            f"compiling the learning kernel (once, ~{core.COMPILE_SECONDS} s; more on a busy "
            "machine)"
        )
    assert core.preload(engines, notice=said.append) == 0.0  # loaded once per process
    assert len(said) == notices and len(fake_kernel) == loads


def test_compile_ahead_says_it_on_stderr(
    fake_kernel: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from rltops.studies.jobs import compile_ahead

    monkeypatch.setattr(core, "kernel_cached", lambda: False)
    assert compile_ahead([Engine.COMPILED], []) >= 0.0
    assert capsys.readouterr().err == (
        f"rltops: compiling the learning kernel (once, ~{core.COMPILE_SECONDS} s; more on a "
        "busy machine)\n"
    )


@pytest.fixture
def order(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[str]]:
    """Compiling (faked: 42 s) and the progress bars' starts, in the order they happen."""
    import importlib

    experiment, jobs, learn, sweep = (
        importlib.import_module(f"rltops.studies.{m}")
        for m in ("experiment", "jobs", "learn", "sweep")
    )
    events: list[str] = []

    def compile_ahead(engines: Any, domains: Any) -> float:
        events.append("compile")
        return 42.0

    def bar(*args: Any, **kwargs: Any) -> Any:
        events.append("bar")
        return jobs.progress_bar(*args, **kwargs)

    for module in (learn, experiment):
        monkeypatch.setattr(module, "compile_ahead", compile_ahead)
    for module in (learn, experiment, sweep):
        monkeypatch.setattr(module, "progress_bar", bar)
    yield events


def test_learn_compiles_before_its_bar_and_records_it_apart(
    order: list[str], tmp_path: Path
) -> None:
    from rltops.studies.learn import write_outputs

    result = rltops.learn(rltops.load(ROOMS), "room4", trials=3, runs=2, seed=0, progress=False)
    assert order == ["compile", "bar"]  # the bar's clock starts after the compiling
    write_outputs(result, tmp_path, plot=False)
    timing = json.loads((tmp_path / "timing.json").read_text(encoding="utf-8"))
    assert timing["compile_seconds"] == 42.0
    busy = sum(r.seconds for r in result.runs)  # the runs' own time: no compiling in it
    assert timing["steps_per_second"] == pytest.approx(result.steps.sum() / busy)


def _definition(folder: Path, trials: int = 3, runs: int = 1) -> Path:
    path = folder / "e.toml"
    path.write_text(
        f'name = "e"\ndomain = "{ROOMS}"\nruns = {runs}\ntrials = {trials}\n'
        '[[configs]]\nname = "a"\nphases = [{ goal = "room4" }]\n',
        encoding="utf-8",
    )
    return path


def test_an_experiment_compiles_before_its_bars(order: list[str], tmp_path: Path) -> None:
    from rltops.studies.experiment import load_experiment, run_experiment

    spec = load_experiment(str(_definition(tmp_path)))
    run_experiment(spec, tmp_path / "out", jobs=1, progress=False, plot=False)
    assert order == ["compile", "bar"]
    timing = json.loads((tmp_path / "out" / "timing.json").read_text(encoding="utf-8"))
    assert timing["compile_seconds"] == 42.0 and "this_session" not in timing


def test_a_sweep_compiles_before_its_bar(order: list[str], tmp_path: Path) -> None:
    from rltops.studies.sweep import load_sweep, run_sweep

    _definition(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(
        'name = "s"\nexperiment = "e.toml"\n[grid]\nbeta = [0.1, 0.2]\n', encoding="utf-8"
    )
    run_sweep(load_sweep(path), tmp_path / "out", jobs=1, progress=False, plot=False)
    assert order == ["compile", "bar"]
    timing = json.loads((tmp_path / "out" / "timing.json").read_text(encoding="utf-8"))
    assert timing["compile_seconds"] == 42.0


def test_an_old_timing_file_is_still_read_on_resume(tmp_path: Path) -> None:
    from rltops.studies.experiment import load_experiment, run_experiment

    spec = load_experiment(str(_definition(tmp_path)))
    out = tmp_path / "out"
    run_experiment(spec, out, jobs=1, progress=False, plot=False)
    (out / "timing.json").write_text('{"seconds": 7.5}\n', encoding="utf-8")  # before issue 30
    run_experiment(spec, out, jobs=1, resume=True, progress=False, plot=False)
    timing = json.loads((out / "timing.json").read_text(encoding="utf-8"))
    assert timing["seconds"] == pytest.approx(7.5 + timing["this_session"], abs=2e-3)
    assert "compile_seconds" in timing


@pytest.mark.slow  # compiles the kernel for real into an empty cache: a minute on a loaded machine
@pytest.mark.numba
def test_a_cold_cache_is_announced_and_timed_for_real(tmp_path: Path) -> None:
    require_linux()
    env = {**environment(), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    args = [ROOMS, "--goal", "room4", "--runs", "1", "--trials", "2", "--engine", "compiled"]
    said = "rltops: compiling the learning kernel (once, ~"
    for attempt, out in enumerate(("cold", "warm")):
        proc = subprocess.run(
            command(["learn", *args, "--jobs", "1", "--out", str(tmp_path / out)]),
            env=env,
            capture_output=True,
            text=True,
            timeout=1800,  # a cap against a hang only: the cold compile takes 15–80 s
        )
        assert proc.returncode == 0, proc.stderr
        assert (said in proc.stderr) is (attempt == 0), proc.stderr
        timing = json.loads((tmp_path / out / "timing.json").read_text(encoding="utf-8"))
        assert 0 < timing["compile_seconds"] <= timing["seconds"]


# -- no test depends on wall time ----------------------------------------------------------

WAITS = {"run", "communicate", "wait", "check_output", "check_call", "Popen", "join"}
WAITS |= {"NotebookClient"}  # nbclient's per-cell timeout: a wait on a kernel
"""Calls whose ``timeout=`` is how long a test waits for a process: a cap against a hang."""
FLOOR = 600
"""The least such cap, in seconds: ten times and more what the slowest of them takes on a
loaded machine (a README block learning with a cold kernel cache: about a minute)."""
PATIENCE = {"patience": 120, "within": 120}
"""Parameters of the tests' polling helpers, and their least default (processes end in ~2 s)."""


def _number(node: ast.expr, names: dict[str, float]) -> float | None:
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return float(node.value)
    if isinstance(node, ast.Name):
        return names.get(node.id)
    return None


def _wall_caps(tree: ast.Module) -> Iterator[tuple[int, str, float]]:
    """(line, what, seconds) of every wait on a process and every polling default in a file."""
    names = {
        t.id: float(n.value.value)
        for n in tree.body
        if isinstance(n, ast.Assign) and isinstance(n.value, ast.Constant)
        and isinstance(n.value.value, int | float)
        for t in n.targets if isinstance(t, ast.Name)
    }  # fmt: skip
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):  # clock() + N
            clock = node.left
            if (
                isinstance(clock, ast.Call)
                and isinstance(clock.func, ast.Attribute)
                and clock.func.attr in ("monotonic", "time", "perf_counter")
            ):
                value = _number(node.right, names)
                if value is not None and value < PATIENCE["patience"]:
                    yield node.lineno, f"{clock.func.attr}() + N", value - FLOOR
        if isinstance(node, ast.Call):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            for kw in node.keywords:
                value = _number(kw.value, names)
                if kw.arg == "timeout" and name in WAITS and value is not None:
                    yield node.lineno, f"{name}(timeout=)", value
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            args = node.args.args + node.args.kwonlyargs
            defaults = [None] * (len(node.args.args) - len(node.args.defaults))
            defaults += [*node.args.defaults, *node.args.kw_defaults]
            for arg, default in zip(args, defaults, strict=True):
                value = None if default is None else _number(default, names)
                if value is None:
                    continue
                if arg.arg == "timeout":
                    yield node.lineno, f"{node.name}(timeout=)", value
                elif arg.arg in PATIENCE and value < PATIENCE[arg.arg]:
                    yield node.lineno, f"{node.name}({arg.arg}=)", value - FLOOR


def test_no_test_waits_on_the_clock() -> None:
    short = []
    for path in sorted((ROOT / "tests").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for line, what, seconds in _wall_caps(tree):
            if seconds < FLOOR:
                short.append(f"{path.relative_to(ROOT)}:{line}: {what} {seconds:g} s")
    assert not short, "wall-time caps below a hang's: " + "; ".join(short)


def test_the_scan_finds_a_short_cap() -> None:
    code = (
        "import subprocess\nLIMIT = 120\n"
        "def helper(patience=5.0, timeout=30): ...\n"
        "subprocess.run(['x'], timeout=LIMIT)\nproc.communicate(timeout=60)\n"
        "build_tree(d, g, timeout=1e-9)\n"  # a planner's budget, not a wait: not counted
        "deadline = time.monotonic() + 60\nlater = time.monotonic() + 600\n"
    )
    found = sorted((what, s) for _, what, s in _wall_caps(ast.parse(code)))
    assert [w for w, _ in found] == [
        "communicate(timeout=)",
        "helper(patience=)",
        "helper(timeout=)",
        "monotonic() + N",  # the 60, not the 600
        "run(timeout=)",
    ]
    assert all(s < FLOOR for _, s in found)


# -- the command line says what it means -----------------------------------------------------


def _help(*args: str) -> str:
    parser = build_parser()
    with pytest.raises(SystemExit):
        parser.parse_args([*args, "--help"])
    return ""


def test_experiment_help_lists_every_shipped_experiment_and_no_sweep(
    capsys: pytest.CaptureFixture[str],
) -> None:
    _help("experiment")
    text = " ".join(capsys.readouterr().out.split())
    experiments, sweeps = shipped_experiments(), shipped_sweeps()
    assert len(experiments) >= 9 and sweeps
    for name in experiments:
        assert re.search(rf"\b{name}\b", text), name
    for name in sweeps:
        assert name not in text
    _help("sweep")
    text = " ".join(capsys.readouterr().out.split())
    assert all(name in text for name in sweeps)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["experiment", "sweep_max_segment"], "is a sweep, not an experiment: run it with `rltops sweep"),
        (["experiment", str(ROOT / "experiments" / "sweep_max_segment.toml")], "a sweep file, not an experiment"),
        (["sweep", "paper"], "paper is an experiment, not a sweep: run it with `rltops experiment paper`"),
        (["sweep", "nope"], "(shipped sweeps: sweep_max_segment"),
    ],
)  # fmt: skip
def test_a_sweep_and_an_experiment_name_their_command(
    args: list[str],
    message: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)  # no experiments/ folder here: the shipped names count
    assert main(args) == 1
    assert message in capsys.readouterr().err


def test_a_shipped_sweep_runs_by_name() -> None:
    from rltops.studies.sweep import load_sweep

    assert load_sweep("sweep_max_segment").name == "sweep_max_segment"


@pytest.mark.parametrize(("trials", "shown"), [(3, 3), (10, 10), (20, 20), (25, 20)])
def test_learn_says_how_many_trials_its_figures_cover(
    trials: int, shown: int, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["learn", ROOMS, "--goal", "room4", "--runs", "1", "--trials", str(trials)]
    assert main([*args, "--no-eval", "--engine", "python", "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert f"first {shown} trials" in out and f"last {shown} trials mean length" in out


@pytest.mark.parametrize(("trials", "shown"), [(4, 4), (30, 20)])
def test_an_experiment_table_says_how_many_trials(trials: int, shown: int, tmp_path: Path) -> None:
    from rltops.studies.experiment import load_experiment, run_experiment

    spec = load_experiment(str(_definition(tmp_path, trials)))
    run_experiment(spec, tmp_path / "out", jobs=1, progress=False, plot=False)
    table = (tmp_path / "out" / "table.md").read_text(encoding="utf-8")
    assert f"| first {shown} trials (mean ± s.e.) |" in table
    assert f"| last-{shown} mean length |" in table


TASK = """domain rooms
type Room = {0, 1, Kitchen}
predicate room(r: Room) exclusive
top go(a: Room, b: Room) where a != b pre room(a) post room(b)
top rest pre room(Kitchen) post done
predicate done
goal fed = done
init start = room(0)
"""


def test_plan_init_prints_the_files_own_names(tmp_path: Path) -> None:
    tops = tmp_path / "rooms.tops"
    tops.write_text(TASK, encoding="utf-8")
    plan = tmp_path / "plan.txt"
    got = run(["plan", str(tops), "--init", "--plan-out", str(plan)], cwd=tmp_path)
    assert got.code == 0, got.err
    lines = [x for x in got.out.splitlines() if not x.startswith(";")]
    assert lines == ["go(0,Kitchen)", "rest"]  # the .tops names, not PDDL's (go n__0 Kitchen)
    assert plan.read_text(encoding="utf-8").splitlines()[:2] == ["(go n__0 Kitchen)", "(rest)"]
    pddl = tmp_path / "pddl"
    assert run(["export", str(tops), "--pddl", str(pddl)], cwd=tmp_path).code == 0
    back = run(["plan", str(pddl / "domain.pddl"), str(pddl / "problem.pddl")], cwd=tmp_path)
    assert [x for x in back.out.splitlines() if not x.startswith(";")] == [
        "(go n__0 kitchen)",
        "(rest)",
    ]  # a PDDL task prints PDDL


@pytest.mark.slow  # a child process per case
@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["learn", ROOMS, "--bogus"], 2, "rltops learn: unrecognized arguments: --bogus (see rltops learn --help)"),
        (["experiment", "paper", "--trails", "3"], 2, "(see rltops experiment --help)"),
        (["hexapod", "measure", "--bogus"], 2, "(see rltops hexapod measure --help)"),
        (["bogus"], 2, "invalid choice: 'bogus'"),
        (["learn"], 2, "the following arguments are required: FILE (see rltops learn --help)"),
        (["learn", ROOMS, "--goal", "room4", "--seed", "-1"], 2, "--seed must be a whole number ≥ 0"),
        (["experiment", "paper", "--out", "a", "--resume", "b"], 2, "not both"),
        (["plan", ROOMS, "--goal", "room4", "--render", "t.gif"], 2, "use a .dot, .svg"),
        (["learn", ROOMS, "--goal", "nowhere"], 1, "nowhere"),
        (["check", "missing.tops"], 1, "missing.tops"),
        (["experiment", "no_such_experiment"], 1, "no experiment named 'no_such_experiment'"),
    ],
)  # fmt: skip
def test_exit_codes_follow_one_convention(
    tmp_path: Path, args: list[str], code: int, message: str
) -> None:
    require_linux()
    got = run(args, cwd=tmp_path)
    err = got.err.strip()
    assert got.code == code, (got.code, err)
    assert message in err and "\n" not in err and "Traceback" not in err, err


def _documented_names() -> set[str]:
    """``rltops.NAME`` in the README and docs/ that is neither a module nor an entry-point group."""
    text = "\n".join(
        p.read_text(encoding="utf-8") for p in [ROOT / "README.md", *(ROOT / "docs").glob("*.md")]
    )
    groups = set(re.findall(r"\"rltops\.([A-Za-z_]+)\"", text))  # entry-point groups, quoted
    names = set(re.findall(r"\brltops\.([A-Za-z][A-Za-z_0-9]*)\b", text)) - groups  # no __all__
    package = ROOT / "rltops"
    return {n for n in names if not (package / n).is_dir() and not (package / f"{n}.py").exists()}


def test_every_documented_library_name_is_in_all() -> None:
    documented = _documented_names()
    assert {"load", "loads", "build_tree", "learn"} <= documented
    assert documented <= set(rltops.__all__), documented - set(rltops.__all__)
    for name in rltops.__all__:
        assert getattr(rltops, name) is not None
    assert rltops.build_tree is __import__("rltops.planning").planning.build_tree


# -- names too long to be file names ---------------------------------------------------------


def _domain(top: str = "go", goal: str = "there", constant: str = "r1") -> str:
    return (
        f"domain long\ntype Room = {{r0, {constant}}}\npredicate room(r: Room) exclusive\n"
        f"top {top} pre room(r0) post room({constant})\ngoal {goal} = room({constant})\n"
        'environment gridworld(layout = "five_rooms")\n'
    )


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        (_domain(top="t" * 304), "4:5", "TOP name is 304 characters long, more than 100"),
        (_domain(goal="g" * 101), "5:6", "goal name is 101 characters long, more than 100"),
    ],
)
def test_a_name_too_long_for_a_file_is_refused_before_any_work(
    tmp_path: Path, text: str, where: str, message: str
) -> None:
    path = tmp_path / "long.tops"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    code = main(["learn", str(path), "--out", str(out), "--save", str(tmp_path / "lib")])
    assert code == 1
    assert not out.exists() and not (tmp_path / "lib").exists()  # refused before any work
    with pytest.raises(rltops.SourceError) as err:
        rltops.load(path)
    assert str(err.value).startswith(f"{path}:{where}: error: {message}")


def test_a_name_of_the_limit_is_accepted() -> None:
    domain = rltops.loads(_domain(top="t" * 100, goal="g" * 100))
    assert domain.tops[0].name == "t" * 100


def test_a_long_ground_name_is_saved_under_a_short_file_name(tmp_path: Path) -> None:
    from rltops.learning import QLibrary
    from rltops.learning.qmodule import ModuleSignature, QModule

    domain = rltops.loads(
        "domain long\ntype Room = {r0, " + "r" * 150 + "}\npredicate room(r: Room) exclusive\n"
        "top go(a: Room, b: Room) where a != b pre room(a) post room(b)\n"
        "goal there = room(" + "r" * 150 + ")\n"
    )
    long_top = next(t for t in domain.tops if t.name.startswith("go(r0"))
    assert len(long_top.name) > 150
    library = QLibrary()
    for top in (long_top.name, "go(r0,r1)"):
        sig = ModuleSignature(top, "room(r0)", "room(r1)", "grid", "cells", 4, ("a", "b"))
        library.add(QModule(4, 2, signature=sig, name=top))
    saved = library.save(tmp_path / "lib").parent
    names = [p.name for p in saved.iterdir()]
    assert all(len(n.encode()) <= 255 for n in names), names
    assert sorted(QLibrary.load(saved).names()) == sorted(library.names())


# -- the core install --------------------------------------------------------------------------

EXTRAS_MODULES = (
    "numba", "llvmlite", "matplotlib", "PIL", "graphviz", "gymnasium", "pygame", "pybullet",
    "ray", "torch", "safetensors", "tensorboardX", "py_trees", "stable_baselines3",
)  # fmt: skip
"""What the extras install (README's table): none of them is needed by the core's commands."""

CORE_ONLY = """
import sys
for name in {modules!r}:
    sys.modules[name] = None  # as if not installed: import fails, find_spec answers None
from rltops.cli import main
domain = {domain!r}
for args in (
    ["check", domain],
    ["plan", domain, "--goal", "room4", "--render", "tree.dot"],
    ["learn", domain, "--goal", "room4", "--runs", "1", "--trials", "2", "--out", "learn",
     "--save", "lib"],
    ["experiment", "paper", "--runs", "1", "--trials", "2", "--out", "paper", "--jobs", "1"],
    ["export", domain, "--pddl", "pddl"],
):
    code = main(args)
    if code != 0:
        sys.exit(f"{{args[0]}} exited {{code}}")
print("ok")
"""


@pytest.mark.slow  # every core command once in a fresh interpreter
def test_the_core_install_plans_and_learns_without_any_extra(tmp_path: Path) -> None:
    code = CORE_ONLY.format(modules=EXTRAS_MODULES, domain=ROOMS)
    proc = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=environment(),
        capture_output=True,
        text=True,
        timeout=1200,  # a cap against a hang only: it takes seconds
    )
    assert proc.returncode == 0 and proc.stdout.endswith("ok\n"), proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    assert (tmp_path / "learn" / "trials.csv").is_file()
    assert (tmp_path / "paper" / "table.md").is_file()
