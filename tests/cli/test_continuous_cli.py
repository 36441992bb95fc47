"""``rltops learn`` and ``rltops run`` on a continuous world, end to end on the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rltops.cli import main

ROOT = Path(__file__).resolve().parents[2]
CAR = str(ROOT / "domains" / "mountain_car.tops")
LEARN = ["--learner", "sarsa-lambda", "--beta", "0.5", "--gamma", "0.99", "--epsilon", "0"]


pytestmark = pytest.mark.slow  # every test reads the library the module fixture learns


@pytest.fixture(scope="module")
def library(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """20 episodes of Mountain Car, seed 0, on the python engine."""
    base = tmp_path_factory.mktemp("car")
    argv = ["learn", CAR, *LEARN, "--initial-q", "1", "--trials", "20", "--runs", "1"]
    assert main([*argv, "--jobs", "1", "--engine", "python", "--save", str(base)]) == 0
    return base / "run-000"


def test_learn_saves_linear_modules(library: Path) -> None:
    manifest = json.loads((library / "manifest.json").read_text())
    assert sorted(m["top"] for m in manifest["modules"]) == ["charge", "climb", "rock"]
    for m in manifest["modules"]:
        assert m["n_states"] == 4096 and m["features"] == ["position", "velocity"]
        assert m["tiling"].startswith("8 tilings of position [-1.2, 0.6] / 8")


def test_run_follows_the_tree_on_raw_observations(
    library: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", CAR, "--load", str(library), "--seed", "3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].endswith("3 of 3 Q-module(s) match TOPs of mountain_car")
    assert lines[1].startswith("   0  position=") and lines[1].endswith("rock")
    assert lines[-1] == "140 steps: reached the goal over_the_hill (TOPs run: rock, charge, climb)"


def test_run_films_the_car_beside_its_tree(
    library: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    image = pytest.importorskip("PIL.Image")
    target = tmp_path / "car.gif"
    assert main(["run", CAR, "--load", str(library), "--seed", "3", "--video", str(target)]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith(f"wrote {target} (141 frames of 532x280)")
    with image.open(target) as gif:
        assert gif.n_frames == 141


def test_start_and_trq_are_refused_on_a_continuous_world(
    library: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", CAR, "--load", str(library), "--start", "4"]) == 1
    err = capsys.readouterr().err
    assert "--start names a state index or cell; a continuous world starts by --seed" in err
    assert len(err.strip().splitlines()) == 1
