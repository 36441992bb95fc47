"""The Python and compiled engines run one loop: the same seed gives bit-identical results.

This is what keeps the compiled kernel honest: every learner, modular,
monolithic and concurrent, re-selection and variants, on the gridworld and on
Gymnasium's Taxi read from its table — trials, every Q-table byte and the
greedy evaluation must be equal.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rltops
from rltops.envs import make_environment
from rltops.errors import UsageError
from rltops.exec import Engine, ExecutorConfig, PlanExecutor
from rltops.exec.core import compiled_unavailable
from rltops.studies import learn

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(compiled_unavailable() is not None, reason="numba is missing")

CONFIGS: list[dict[str, Any]] = [
    {},
    {"learner": "q"},
    {"learner": "q-lambda"},
    {"learner": "sarsa-lambda"},
    {"monolithic": True},
    {"monolithic": True, "learner": "q"},
    {"concurrent": True},
    {"concurrent": True, "learner": "q"},
    {"concurrent": True, "learner": "q-lambda", "learner_params": (("lam", 0.5),)},
    {"reselect": "on_termination"},
    {"learner_params": (("coin", False),)},
    {"learner_params": (("coin", False), ("max_segment", 10))},
    {"concurrent": True, "learner_params": (("coin", False),)},
    {"learner_params": (("every_visit", True), ("lam", 0.7), ("max_segment", 25))},
    {"learner_params": (("coin", False), ("cut_ties", True), ("correct_taken", True))},
    {"learner": "sarsa-lambda", "learner_params": (("lam", 1.0), ("trace_cutoff", 0.3))},
    {"step_cap": 300, "epsilon": 0.3},
    {"trq": True},
    {"trq": True, "learner": "q", "epsilon": 0.3},
    {"trq": True, "concurrent": True},
    {"trq": True, "reselect": "on_termination"},
]


def _run(domain: rltops.Domain, goal: str, engine: Engine, **kw: Any) -> tuple[Any, ...]:
    env = make_environment(domain)
    ex = PlanExecutor(domain, goal, env, ExecutorConfig(engine=engine, **kw), rng=7)
    assert ex.engine is engine
    records = ex.trials(60) + [ex.trial() for _ in range(3)]
    tables = b"".join(ex.greedy_module(k).q.tobytes() for k in range(len(ex.tops)))
    lengths = ex.greedy_lengths(range(0, env.n_states, 3))
    path = ex.greedy_path(1, ties="first")
    return records, tables, lengths, path, sorted(ex.library.names())


@pytest.fixture(scope="module")
def rooms() -> rltops.Domain:
    return rltops.load(ROOT / "domains" / "five_rooms.tops")


@pytest.mark.parametrize("kw", CONFIGS, ids=lambda kw: ",".join(f"{k}={v}" for k, v in kw.items()))
def test_engines_agree_on_the_gridworld(rooms: rltops.Domain, kw: dict[str, Any]) -> None:
    python = _run(rooms, "room4", Engine.PYTHON, **kw)
    compiled = _run(rooms, "room4", Engine.COMPILED, **kw)
    assert python == compiled
    assert any(r.successes for r in python[0])  # something was learnt, not a trivial agreement


def test_engines_agree_on_taxi_from_its_table() -> None:
    pytest.importorskip("gymnasium")
    taxi = rltops.load(ROOT / "domains" / "taxi.tops")
    goal = taxi.goals[0].name
    assert _run(taxi, goal, Engine.PYTHON) == _run(taxi, goal, Engine.COMPILED)


def test_learn_writes_the_same_libraries_with_either_engine(
    rooms: rltops.Domain, tmp_path: Path
) -> None:
    out = {}
    for engine in (Engine.PYTHON, Engine.COMPILED):
        cfg = ExecutorConfig(engine=engine, concurrent=True)
        result = learn(rooms, "room4", cfg, trials=40, runs=2, seed=3, save=tmp_path / engine)
        out[engine] = result.steps
        for run in (0, 1):
            folder = tmp_path / engine / f"run-{run:03d}"
            assert (folder / "manifest.json").is_file()
    assert np.array_equal(out[Engine.PYTHON], out[Engine.COMPILED])
    for run in ("run-000", "run-001"):
        files = sorted(p.name for p in (tmp_path / "python" / run).iterdir())
        for name in files:
            a = (tmp_path / "python" / run / name).read_bytes()
            b = (tmp_path / "compiled" / run / name).read_bytes()
            assert a == b, name


def test_auto_picks_the_compiled_engine_on_a_table(rooms: rltops.Domain) -> None:
    ex = PlanExecutor(rooms, "room4", make_environment(rooms), rng=0)
    assert ex.engine is Engine.COMPILED


def test_compiled_refuses_a_world_without_a_table(tmp_path: Path) -> None:
    pytest.importorskip("gymnasium")
    path = tmp_path / "lake.tops"
    path.write_text(
        "domain lake\n"
        "predicate at_goal\n"
        "top finish pre not at_goal post at_goal\n"
        "goal reach = at_goal\n"
        'environment gymnasium(id = "FrozenLake-v1", is_slippery = false, '
        'labels = "15: at_goal")\n',
        encoding="utf-8",
    )
    domain = rltops.load(path)
    env = make_environment(domain)
    with pytest.raises(UsageError, match=r"compiled engine cannot run here: .*no transition table"):
        PlanExecutor(domain, "reach", env, ExecutorConfig(engine=Engine.COMPILED), rng=0)
    auto = PlanExecutor(domain, "reach", env, ExecutorConfig(), rng=0)
    assert auto.engine is Engine.PYTHON


def test_unknown_engine_is_a_usage_error() -> None:
    with pytest.raises(
        UsageError, match="engine must be one of auto, python, compiled, got 'fast'"
    ):
        ExecutorConfig(engine="fast")  # type: ignore[arg-type]


def test_trials_do_not_depend_on_how_they_are_batched(rooms: rltops.Domain) -> None:
    def run(chunks: list[int]) -> tuple[Any, ...]:
        ex = PlanExecutor(rooms, "room4", make_environment(rooms), rng=11)
        records = [r for n in chunks for r in ex.trials(n)]
        return tuple(records), ex.greedy_module(0).q.tobytes()

    assert run([40]) == run([1, 9, 30]) == run([20, 20])


def test_cli_choices_are_the_enums() -> None:
    """``--learner`` and ``--engine`` offer the table's choices, which are the enums' values."""
    from rltops.cli import build_parser
    from rltops.exec import LearnerName
    from rltops.exec.settings import setting

    assert tuple(m.value for m in LearnerName) == setting("learner").choices
    assert tuple(m.value for m in Engine) == setting("engine").choices
    parser = build_parser()
    learn = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[
        "learn"
    ]
    offered = {a.dest: a.choices for a in learn._actions if a.choices}
    assert tuple(offered["learner"]) == setting("learner").choices
    assert tuple(offered["engine"]) == setting("engine").choices


@pytest.mark.slow
def test_experiment_gives_the_same_files_on_either_engine(tmp_path: Path) -> None:
    from rltops.studies.experiment import load_experiment, run_experiment, with_overrides

    spec = with_overrides(load_experiment("paper"), runs=2, trials=30)
    for engine in (Engine.PYTHON, Engine.COMPILED):
        run_experiment(with_overrides(spec, engine=engine), tmp_path / engine, jobs=1, plot=False)
    for name in ("trials.csv", "table.md", "experiment.toml"):
        assert (tmp_path / "python" / name).read_bytes() == (
            tmp_path / "compiled" / name
        ).read_bytes()
    libraries = sorted((tmp_path / "python" / "qlib").rglob("*.npz"))
    assert len(libraries) > 8
    for path in libraries:
        twin = tmp_path / "compiled" / path.relative_to(tmp_path / "python")
        assert path.read_bytes() == twin.read_bytes()


def test_greedy_episode_steps_the_world_through_the_same_loop(rooms: rltops.Domain) -> None:
    env = make_environment(rooms)
    ex = PlanExecutor(rooms, "room4", env, ExecutorConfig(epsilon=0.7), rng=2)
    ex.trials(300)
    seen: list[tuple[int, str, Any]] = []
    for start in (0, 57, 311):
        seen.clear()
        obs = env.set_state(start)  # type: ignore[attr-defined]
        episode = ex.greedy_episode(obs, on_step=lambda i, top, o: seen.append((i, top, o)))
        path = ex.greedy_path(start, ties="first")
        assert episode.reached and path.reached
        assert episode.states == path.states and episode.tops == path.tops
        assert [(i, top, o) for i, top, o in seen] == list(
            zip(range(episode.length), episode.tops, episode.states[:-1], strict=True)
        )
        assert env.state == episode.states[-1]  # type: ignore[attr-defined]


def test_an_experiment_folder_of_other_draws_is_not_resumed(tmp_path: Path) -> None:
    from rltops.studies.experiment import load_experiment, run_experiment, with_overrides

    spec = with_overrides(load_experiment("paper"), runs=1, trials=5, only=["1b"])
    run_experiment(spec, tmp_path, jobs=1, plot=False)
    definition = tmp_path / "experiment.toml"
    text = definition.read_text(encoding="utf-8")
    assert "draws = 2" in text
    run_experiment(spec, tmp_path, jobs=1, plot=False, resume=True)  # same draws: resumes
    definition.write_text(text.replace("draws = 2\n", ""), encoding="utf-8")  # an old folder
    with pytest.raises(UsageError, match=r"earlier rltops whose random draws differ"):
        run_experiment(spec, tmp_path, jobs=1, plot=False, resume=True)


def test_without_numba_the_compiled_engine_is_refused_with_the_install_hint(
    rooms: rltops.Domain, monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib.util

    from rltops.exec import core

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "numba" else real(name, *a)
    )
    assert core.compiled_unavailable() == "numba is not installed (pip install 'rltops[fast]')"
    env = make_environment(rooms)
    with pytest.raises(
        UsageError, match=r"numba is not installed \(pip install 'rltops\[fast\]'\)"
    ):
        PlanExecutor(rooms, "room4", env, ExecutorConfig(engine=Engine.COMPILED), rng=0)
    assert PlanExecutor(rooms, "room4", env, rng=0).engine is Engine.PYTHON


def test_the_kernel_cache_is_per_source_version(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from rltops.exec import native

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    folder = native.cache_dir()
    assert folder.parent == tmp_path and folder.name.startswith("rltops-kernel-")
    monkeypatch.setattr(native, "_SOURCES", (*native._SOURCES[:2], "rltops/exec/core.py"))
    assert native.cache_dir() != folder  # other sources, another folder: never a stale build


@pytest.mark.slow
def test_the_kernel_compiled_into_an_empty_cache_is_loaded_from_it_in_a_new_process(
    tmp_path: Path,
) -> None:
    """numba caches the compiled kernel in the keyed folder; a later process loads it there."""
    import subprocess
    import sys

    child = (
        "from rltops.exec import compiled, native; s = compiled.jit_entry().stats; "
        "print(sum(s.cache_hits.values()), sum(s.cache_misses.values()), native.cache_dir())"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [
        subprocess.run(
            [sys.executable, "-c", child], capture_output=True, text=True, env=env, check=True
        ).stdout.split()
        for _ in range(2)
    ]
    folder = Path(runs[0][-1])
    assert folder.parent == tmp_path
    assert any(p.suffix == ".nbi" for p in folder.rglob("*"))  # numba's index, in our folder
    assert runs[0][:2] == ["0", "1"]  # the first process compiled it (a miss) ...
    assert runs[1][:2] == ["1", "0"]  # ... and the second loaded that build (a hit)
