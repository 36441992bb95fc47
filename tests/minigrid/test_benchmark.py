"""benchmarks/minigrid.py's bookkeeping on fake runs: the table, the CSV, kept runs, and the
flat agents' evaluation layouts being rltops's (no learning run: the figures are the
benchmark's to measure, docs/minigrid.md)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

pytest.importorskip("minigrid")

ROOT = Path(__file__).resolve().parents[2]


def _bench() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "minigrid_bench", ROOT / "benchmarks" / "minigrid.py"
    )
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("minigrid_bench", bench)  # its dataclasses look their module up
    spec.loader.exec_module(bench)
    return bench


def _fake(bench: ModuleType, seed: int, successes: list[float]) -> object:
    curve = [
        {"steps": 10_000 * (k + 1), "success_rate": s, "mean_reward": 0.9 * s, "mean_length": 50.0}
        for k, s in enumerate(successes)
    ]
    return bench.Run("DoorKey-5x5", "RL-TOPs, tuned", seed, curve, 100.0 + seed)


def test_table_csv_and_kept_runs(tmp_path: Path) -> None:
    bench = _bench()
    runs = [_fake(bench, 0, [0.2, 0.6, 1.0]), _fake(bench, 1, [0.0, 0.4, 0.8])]
    kept = {("DoorKey-5x5", "RL-TOPs, tuned"): runs}
    text = bench.table(kept, 30_000, [10_000, 20_000])
    row = next(line for line in text.splitlines() if "RL-TOPs" in line)
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells.pop(2) == "—"  # no zero-shot checkpoint
    assert cells[0] == "DoorKey-5x5 (0.964 at 100,000)"
    assert cells[1] == "RL-TOPs, tuned (2)"
    # two seeds: mean ± t(1) · sd / √2, then the range
    assert cells[2] == "0.10 ± 1.27 [0.00, 0.20]"
    assert cells[4].startswith("0.90 ± 1.27 [0.80, 1.00] at 30,000")
    assert cells[5] == "0.810 ± 1.144 [0.720, 0.900]"
    lines = bench.csv_text(kept).splitlines()
    assert lines[0] == "env,row,seed,steps,success_rate,mean_reward,mean_length"
    assert len(lines) == 1 + 6 and lines[3] == 'DoorKey-5x5,"RL-TOPs, tuned",0,30000,1,0.9,50'
    # a kept run reads back as it was; another row's settings never share its file
    path = bench.run_path(tmp_path, "DoorKey-5x5", "RL-TOPs, tuned", {}, 0, 30_000, 10_000, 100)
    other = bench.run_path(tmp_path, "DoorKey-5x5", "RL-TOPs, tuned", {"gamma": 0.98}, 0,
                           30_000, 10_000, 100)  # fmt: skip
    assert path != other
    # a tuning candidate with the tuned row's settings is the same runs
    tune = bench.run_path(tmp_path, "DoorKey-5x5", "tune: x", {"gamma": 0.98}, 0,
                          30_000, 10_000, 100)  # fmt: skip
    assert tune == other
    sb3 = bench.run_path(tmp_path, "DoorKey-5x5", "SB3 PPO, flat", {}, 0, 30_000, 10_000, 100)
    assert sb3 != path
    bench.save_run(path, runs[0], {"budget": 30_000})
    back = bench.load_run(path)
    assert back.curve == runs[0].curve and back.seed == 0 and back.seconds == 100.0
    assert back.at(20_000) == runs[0].curve[1] and back.at(35_000) is None


def test_flat_agents_are_evaluated_on_rltops_layouts() -> None:
    import rltops
    from rltops.envs import make_environment

    bench = _bench()
    world = make_environment(rltops.load(ROOT / "domains" / "minigrid.tops"))
    flat = bench.make_flat("MiniGrid-DoorKey-5x5-v0")
    for i, s in enumerate(bench.eval_seeds(3, 4)):
        ours = world.reset(np.random.default_rng([3, 0, 1, i]))
        theirs, _ = flat.reset(seed=s)
        assert theirs.shape == (7 * 7 * 3 + 4,)
        assert np.array_equal(theirs[:147], ours["image"].astype(np.float32).ravel())
        assert theirs[147:].tolist() == [float(k == ours["direction"]) for k in range(4)]


def test_rows_are_chosen_by_a_text_or_an_exact_name() -> None:
    bench = _bench()
    assert bench.row_matches("RL-TOPs, lifted, from DoorKey-5x5's modules", "RL-TOPs, lifted")
    assert not bench.row_matches("RL-TOPs, lifted, from DoorKey-5x5's modules", "RL-TOPs, lifted$")
    assert bench.row_matches("RL-TOPs, lifted", "RL-TOPs, lifted$")
    assert bench.MINIGRID_LIFTED == {**bench.MINIGRID_TUNED, "dqn_lifted": True}
    job = bench.Job("DoorKey-5x5", 0, 100, 50, 1, Path("unused"), 100)
    with pytest.raises(bench.NotAvailable, match="not there"):
        bench._transfer(job, "RL-TOPs, lifted, from DoorKey-5x5's modules", {"source": "x"})


def test_a_transfer_row_names_its_source_and_the_run_it_needs(tmp_path: Path) -> None:
    bench = _bench()
    row = "RL-TOPs, lifted, from KeyCorridorS3R1's modules"
    settings = bench.agents()[row][0]
    assert settings["from"] == "KeyCorridorS3R1" and settings["source"] == "RL-TOPs, lifted"
    job = bench.Job("KeyCorridorS3R1", 0, 100, 50, 1, tmp_path, 200_000)
    with pytest.raises(bench.NotAvailable, match="not there"):
        bench._transfer(job, row, settings)
    job = bench.Job("ObstructedMaze-2Dlh", 0, 100, 50, 1, tmp_path, 200_000, 40_000)
    with pytest.raises(bench.NotAvailable, match=r"KeyCorridorS3R1.*evaluated every 40,000"):
        bench._transfer(job, row, settings)
    # the source's folder is the source row's own run's (its budget and evaluation schedule)
    source = bench.Job("KeyCorridorS3R1", 0, 200_000, 40_000, 1, tmp_path, 0)
    folder = bench.libs_dir(source, "RL-TOPs, lifted", bench.agents()["RL-TOPs, lifted"][0])
    assert folder.name.startswith("KeyCorridorS3R1--RL-TOPs--")
