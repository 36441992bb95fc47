"""One job body: ``rltops learn``, a one-configuration experiment and a sweep point agree."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from rltops.cli import main
from rltops.studies.experiment import load_experiment, run_experiment
from rltops.studies.sweep import load_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[2]
ROOMS = ROOT / "domains" / "five_rooms.tops"

SETTINGS = {"learner": "q", "epsilon": 0.2, "gamma": 0.8, "step_cap": 3000}
"""Not the defaults: the settings must reach all three the same way."""


def _experiment(tmp_path: Path) -> Path:
    lines = [
        'name = "one"',
        f'domain = "{ROOMS}"',
        "runs = 3",
        "trials = 12",
        "seed = 5",
        'learner = "q"',
        "epsilon = 0.2",
        "gamma = 0.8",
        "step_cap = 3000",
        "[[configs]]",
        'name = "learn"',
        'label = "as rltops learn"',
        'phases = [{ goal = "room4" }]',
    ]
    path = tmp_path / "one.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _learn_steps(tmp_path: Path) -> dict[tuple[int, int], int]:
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in SETTINGS.items()]
    argv = ["learn", str(ROOMS), "--goal", "room4", "--runs", "3", "--trials", "12"]
    out = tmp_path / "learn"
    assert main([*argv, "--seed", "5", "--jobs", "2", *flags, "--out", str(out)]) == 0
    with (out / "trials.csv").open(newline="") as handle:
        return {(int(r["run"]), int(r["trial"])): int(r["steps"]) for r in csv.DictReader(handle)}


def _experiment_steps(folder: Path) -> dict[tuple[int, int], int]:
    with (folder / "trials.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert {r["config"] for r in rows} == {"learn"}
    return {(int(r["run"]), int(r["trial"])): int(r["steps"]) for r in rows}


@pytest.fixture(scope="module")
def learnt(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[int, int], int]:
    return _learn_steps(tmp_path_factory.mktemp("job"))


def test_learn_writes_the_steps_of_a_one_configuration_experiment(
    learnt: dict[tuple[int, int], int], tmp_path: Path
) -> None:
    spec = load_experiment(str(_experiment(tmp_path)))
    run_experiment(spec, tmp_path / "exp", jobs=1, plot=False)
    assert len(learnt) == 3 * 12
    assert _experiment_steps(tmp_path / "exp") == learnt


def test_a_sweep_at_one_point_writes_the_same_steps(
    learnt: dict[tuple[int, int], int], tmp_path: Path
) -> None:
    experiment = _experiment(tmp_path)
    sweep = tmp_path / "one_point.toml"
    sweep.write_text(
        f'name = "one_point"\nexperiment = "{experiment}"\n[grid]\ngamma = [0.8]\n',
        encoding="utf-8",
    )
    run_sweep(load_sweep(str(sweep)), tmp_path / "sweep", jobs=2, plot=False)
    assert _experiment_steps(tmp_path / "sweep" / "points" / "000") == learnt
    with (tmp_path / "sweep" / "results.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    totals = {int(r["run"]): int(r["steps"]) for r in rows}
    assert totals == {run: sum(n for (r, _t), n in learnt.items() if r == run) for run in range(3)}


def test_learn_and_experiment_summaries_use_the_same_names(tmp_path: Path) -> None:
    """One name per figure: the learn summary's figures are the experiment row's."""
    argv = ["learn", str(ROOMS), "--goal", "room4", "--runs", "2", "--trials", "5", "--jobs", "1"]
    assert main([*argv, "--out", str(tmp_path / "l")]) == 0
    learn_summary = json.loads((tmp_path / "l" / "summary.json").read_text())
    spec = load_experiment(str(_experiment(tmp_path)))
    run_experiment(spec, tmp_path / "e", jobs=1, plot=False)
    row = json.loads((tmp_path / "e" / "summary.json").read_text())["configs"][0]
    shared = {"steps_mean", "first_20_mean", "first_20_se", "last_20_mean_length"}
    shared |= {"greedy_states", "greedy_reached_mean", "greedy_ratio", "greedy_mean_length"}
    assert shared <= set(learn_summary) and shared <= set(row)
