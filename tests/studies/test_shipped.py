"""Every shipped experiment and sweep runs (one run, one trial, a short step cap: a smoke run of
the whole pipeline — file, jobs, records, reports — not of what it measures)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from rltops.resources import shipped_experiments
from rltops.studies.experiment import load_experiment, run_experiment, with_overrides
from rltops.studies.sweep import load_sweep

ROOT = Path(__file__).resolve().parents[2]
SWEEPS = {p.stem for p in (ROOT / "experiments").glob("sweep_*.toml")}
EXPERIMENTS = [n for n in shipped_experiments() if n not in SWEEPS]


def _marks(name: str) -> list[pytest.MarkDecorator]:
    if name.startswith("mountain_car"):  # compiles the continuous loop: seconds
        return [pytest.mark.slow]
    if not name.startswith("hexapod"):
        return []
    needs = pytest.mark.skipif(
        importlib.util.find_spec("pybullet") is None, reason="the hexapod needs pybullet"
    )
    return [pytest.mark.slow, needs]


@pytest.mark.parametrize("name", [pytest.param(n, marks=_marks(n)) for n in EXPERIMENTS])
def test_every_shipped_experiment_runs(name: str, tmp_path: Path) -> None:
    spec = with_overrides(load_experiment(name), runs=1, trials=1, step_cap=40)
    result = run_experiment(spec, tmp_path, jobs=1, plot=False)
    assert not result.interrupted
    assert sorted(result.runs) == sorted(c.name for c in spec.configs)
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert [row["runs"] for row in summary["configs"]] == [1] * len(spec.configs)


@pytest.mark.parametrize("name", sorted(SWEEPS))
def test_every_shipped_sweep_reads(name: str) -> None:
    sweep = load_sweep(str(ROOT / "experiments" / f"{name}.toml"))
    assert sweep.axes and len(sweep.points) > 1
