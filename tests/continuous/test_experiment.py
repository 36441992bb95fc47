"""An experiment on a continuous world: held-out greedy results recorded, summarised, resumed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rltops.studies.experiment import parse_experiment, run_experiment

ROOT = Path(__file__).resolve().parents[2]

SPEC = f"""
name = "car"
domain = "{ROOT / "domains" / "mountain_car.tops"}"
runs = 2
trials = 8
learner = "sarsa-lambda"
beta = 0.5
gamma = 0.99
epsilon = 0.0
step_cap = 3000
curve = "steps"

[[configs]]
name = "tops"
phases = [{{ goal = "over_the_hill", initial_q = 1.0 }}]

[[configs]]
name = "flat"
phases = [{{ goal = "over_the_hill", monolithic = true, monolithic_reward = "step-cost", gamma = 1.0 }}]
"""


@pytest.mark.slow  # a whole experiment on mountain car, both phases
def test_a_continuous_experiment_records_held_out_greedy_results(tmp_path: Path) -> None:
    spec = parse_experiment(SPEC, str(tmp_path / "car.toml"))
    out = tmp_path / "out"
    run_experiment(spec, out, jobs=1, progress=False, plot=False)
    summary = json.loads((out / "summary.json").read_text())
    rows = {r["config"]: r for r in summary["configs"]}
    assert rows["tops"]["held_out_episodes"] == 20
    assert (rows["tops"]["held_out_reached_mean"], rows["tops"]["held_out_mean_length"]) == (
        20.0,
        146.47500000000002,
    )
    assert rows["flat"]["held_out_reached_mean"] == 3.5  # 8 episodes are few for one module
    run_file = next((out / "runs" / "tops").glob("run-*.json"))
    phase = json.loads(run_file.read_text())["phases"][0]
    assert set(phase["held_out"]) == {"episodes", "reached", "mean_length"}
    table = (out / "table.md").read_text()
    assert "| greedy: held-out starts reached | greedy length |" in table
    again = run_experiment(spec, out, jobs=1, resume=True, progress=False, plot=False)
    assert len(again.runs["tops"]) == 2  # read back from the run files, nothing run again
    assert json.loads((out / "summary.json").read_text()) == summary


def test_a_continuous_key_in_a_tabular_phase_is_refused(tmp_path: Path) -> None:
    text = SPEC.replace('monolithic_reward = "step-cost", ', "").replace(
        "initial_q = 1.0", 'monolithic_reward = "step-cost"'
    )
    from rltops.errors import UsageError

    with pytest.raises(UsageError, match="the step-cost reward is the monolithic baseline's"):
        parse_experiment(text, str(tmp_path / "car.toml"))
