"""``rltops learn … --learner dqn`` end to end: the neural engine from the command line, its
modules saved and loaded again (``--save``/``--load``), and the library API."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch", reason="the neural engine needs torch (rltops[deep])")

import rltops
from rltops.cli import main
from rltops.exec import ExecutorConfig

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["--runs", "1", "--trials", "2", "--step-cap", "30", "--dqn-hidden", "8"]
SMALL += ["--dqn-layers", "1", "--dqn-learning-starts", "10", "--dqn-batch", "4"]


def test_learn_with_dqn_saves_and_loads_networks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rooms = str(ROOT / "domains" / "five_rooms.tops")
    lib = tmp_path / "lib"
    args = ["learn", rooms, "--goal", "room4", "--learner", "dqn", *SMALL]
    assert main([*args, "--save", str(lib)]) == 0
    out = capsys.readouterr().out
    assert "with dqn" in out and "Q-modules saved" in out
    saved = next(lib.glob("**/manifest.json"))
    manifest = json.loads(saved.read_text())
    assert manifest["version"] == 2 and all("network" in m for m in manifest["modules"])
    assert main([*args, "--load", str(saved.parent)]) == 0
    capsys.readouterr()
    code = main(["run", rooms, "--goal", "room4", "--load", str(saved.parent), "--max-steps", "20"])
    ran = capsys.readouterr().out
    assert code in (0, 1) and "steps with neural modules:" in ran and "go" in ran
    wider = [*args, "--dqn-hidden", "16", "--load", str(saved.parent)]
    assert main(wider) == 1
    assert "was learnt by another network" in capsys.readouterr().err


def test_the_library_api_learns_with_networks() -> None:
    rooms = rltops.load(ROOT / "domains" / "five_rooms.tops")
    config = ExecutorConfig(
        learner="dqn", step_cap=30, dqn_hidden=8, dqn_layers=1, dqn_learning_starts=10,
        dqn_batch=4,
    )  # fmt: skip
    result = rltops.learn(rooms, "room4", config, trials=2, runs=1, seed=0)
    assert result.steps.shape == (1, 2)
    library = result.runs[0].library
    assert library.networks() and all(m.signature.network for m in library.networks())
    tiny = dataclasses.replace(config, learner="c-trace")
    again = rltops.learn(rooms, "room4", tiny, trials=2, runs=1, seed=0, learner="dqn")
    assert again.steps.tolist() == result.steps.tolist()  # learner= is the config's learner


@pytest.mark.slow  # two worker processes, each importing torch
def test_the_same_seed_gives_the_same_steps_whatever_the_jobs() -> None:
    rooms = rltops.load(ROOT / "domains" / "five_rooms.tops")
    config = ExecutorConfig(
        learner="dqn", step_cap=30, dqn_hidden=8, dqn_layers=1, dqn_learning_starts=10,
        dqn_batch=4, concurrent=True,
    )  # fmt: skip
    one = rltops.learn(rooms, "room4", config, trials=3, runs=2, seed=1, jobs=1)
    two = rltops.learn(rooms, "room4", config, trials=3, runs=2, seed=1, jobs=2)
    assert one.steps.tolist() == two.steps.tolist()
    for a, b in zip(one.runs, two.runs, strict=True):
        for m in a.library.networks():
            other = b.library.network(m.signature.top)
            assert other is not None
            assert all(np.array_equal(m.params[n], other.params[n]) for n in m.params)
