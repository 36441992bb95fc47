"""`rltops sweep`: points are experiments, one tidy results.csv, summary, plot, resume."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest

from rltops.cli import main
from rltops.errors import UsageError
from rltops.studies.experiment import RunRecord, load_experiment, run_experiment, with_overrides
from rltops.studies.sweep import load_sweep, parse_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "experiments" / "paper.toml"

SMALL = f"""
name = "small"
experiment = "{PAPER}"
only = ["1b", "2"]
runs = 2
trials = 15

[grid]
"params.max_segment" = [2, 10]

[[points]]
learner = "q"
layout = "five_rooms"
epsilon = 0.2
"""


@pytest.fixture(scope="module")
def ref(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The small sweep, uninterrupted, on one process."""
    out = tmp_path_factory.mktemp("sweep")
    run_sweep(parse_sweep(SMALL, str(out / "small.toml")), out, jobs=1, plot=False)
    return out


def test_results_csv_is_one_row_per_point_config_and_run(ref: Path) -> None:
    with (ref / "results.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 3 * 2 * 2  # points × configurations × runs
    assert [(r["point"], r["config"], r["run"]) for r in rows[:4]] == [
        ("0", "1b", "0"),
        ("0", "1b", "1"),
        ("0", "2", "0"),
        ("0", "2", "1"),
    ]
    assert {r["params.max_segment"] for r in rows} == {"2", "10", ""}
    assert {r["learner"] for r in rows} == {"c-trace", "q"}
    assert {r["layout"] for r in rows} == {"", "five_rooms"}
    assert {(r["learner"], r["epsilon"]) for r in rows} == {("c-trace", "0.1"), ("q", "0.2")}
    assert {r["greedy_pass"] for r in rows} <= {"0", "1"}
    assert all(int(r["steps"]) >= int(r["first_20"]) > 0 for r in rows)
    summary = (ref / "summary.md").read_text()
    assert summary.count("\n| 00") == 6 and "± " in summary


def test_a_point_is_the_experiment_with_its_settings(ref: Path, tmp_path: Path) -> None:
    base = with_overrides(load_experiment(str(PAPER)), runs=2, trials=15, only=["1b", "2"])
    spec = with_overrides(base, params=(("max_segment", 2),))
    run_experiment(spec, tmp_path, jobs=2, plot=False)
    point = ref / "points" / "000"
    assert (point / "trials.csv").read_bytes() == (tmp_path / "trials.csv").read_bytes()
    assert (point / "summary.json").read_bytes() == (tmp_path / "summary.json").read_bytes()


def test_a_layout_point_writes_its_domain(ref: Path) -> None:
    text = (ref / "points" / "002" / "domain.tops").read_text()
    assert 'environment gridworld(layout = "five_rooms")' in text


def test_an_interrupted_sweep_resumes_to_the_same_results(ref: Path, tmp_path: Path) -> None:
    sweep = parse_sweep(SMALL, str(tmp_path / "small.toml"))
    seen: list[RunRecord] = []

    def stop_after_five(rec: RunRecord) -> None:
        seen.append(rec)
        if len(seen) == 5:
            raise KeyboardInterrupt

    cut = run_sweep(sweep, tmp_path, jobs=2, plot=False, on_job=stop_after_five)
    assert cut.interrupted and "Interrupted" in (tmp_path / "summary.md").read_text()
    with pytest.raises(UsageError, match="--resume"):
        run_sweep(sweep, tmp_path, jobs=1, plot=False)
    # what a local worker finished while the driver stopped is written whole, and kept too
    on_disk = len(list(tmp_path.glob("points/*/runs/*/run-*.json")))
    assert len(seen) <= on_disk < 12
    redone: list[RunRecord] = []
    again = run_sweep(sweep, tmp_path, jobs=2, resume=True, plot=False, on_job=redone.append)
    assert not again.interrupted and len(redone) == 12 - on_disk
    for name in ("results.csv", "summary.md"):
        assert (tmp_path / name).read_bytes() == (ref / name).read_bytes()


def test_the_command_writes_the_plot(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    path = tmp_path / "s.toml"
    path.write_text(SMALL.split("[[points]]")[0])
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--runs", "1", "--out", str(out), "--jobs", "1"]) == 0
    assert (out / "steps_vs_params_max_segment.png").stat().st_size > 0
    assert (out / "steps_vs_params_max_segment.svg").is_file()


def test_the_shipped_sweep() -> None:
    sweep = load_sweep(ROOT / "experiments" / "sweep_max_segment.toml")
    segments = [dict(p)["params.max_segment"] for p in sweep.points]
    assert segments == [2, 5, 10, 20, 50, 100] * 2
    assert [dict(p)["params.coin"] for p in sweep.points] == [True] * 6 + [False] * 6
    assert [c.name for c in sweep.base.configs] == ["1a", "1b"] and sweep.base.runs == 20
    assert sweep.fixed == (("step_cap", 20000),)  # every point's, not a column of the summary


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("colour = 1\n", "unknown key"),
        ("[grid]\nlamda = [1]\n", "unknown setting 'lamda'"),
        ('[grid]\n"params.lam" = []\n', "non-empty array"),
        ('[grid]\nbeta = [0.1]\n[plot]\nx = "gamma"\n', "plot.x 'gamma'"),
        ("[grid]\nepsilon = [2.0]\n", "s.toml: grid.epsilon must be a number in [0, 1], got 2.0"),
        ("[grid]\nruns = [0]\n", "runs must be a whole number"),
    ],
)
def test_bad_sweeps_are_one_line_errors(extra: str, message: str) -> None:
    text = f'name = "s"\nexperiment = "{PAPER}"\n' + extra
    with pytest.raises(UsageError, match=re.escape(message)):
        parse_sweep(text, "s.toml")


@pytest.mark.slow
def test_the_docs_example_runs_and_every_key_is_documented(tmp_path: Path) -> None:
    import re
    import subprocess
    import sys

    from rltops.studies import sweep

    text = (ROOT / "docs" / "sweeps.md").read_text(encoding="utf-8")
    for key in sweep._TOP_KEYS | sweep._PLOT_KEYS | set(sweep.SETTINGS) | set(sweep.METRICS):
        assert any(f in text for f in (f"{key} =", f"`{key}`", f"{key} |", f"[{key}]")), key
    (tmp_path / "experiments").symlink_to(ROOT / "experiments")
    for block in re.findall(r"```python\n(.*?)```", text, flags=re.S):
        proc = subprocess.run(
            [sys.executable, "-c", block],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=1200,
        )
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.split() == ["12", "49"]


def test_layout_files_and_domains_are_found_beside_the_sweep(tmp_path: Path) -> None:
    layout = ROOT / "rltops" / "envs" / "layouts" / "five_rooms.txt"
    (tmp_path / "rooms.txt").write_text(layout.read_text(encoding="utf-8"), encoding="utf-8")
    (tmp_path / "five.tops").write_text(
        (ROOT / "domains" / "five_rooms.tops").read_text(encoding="utf-8"), encoding="utf-8"
    )
    text = f"""
name = "places"
experiment = "{PAPER}"
only = ["1b"]
runs = 1
trials = 10

[[points]]
layout = "five_rooms"

[[points]]
layout = "rooms.txt"

[[points]]
domain = "five.tops"
"""
    (tmp_path / "places.toml").write_text(text, encoding="utf-8")
    result = run_sweep(load_sweep(tmp_path / "places.toml"), tmp_path / "out", jobs=1, plot=False)
    written = (tmp_path / "out" / "points" / "001" / "domain.tops").read_text()
    assert f'layout = "{tmp_path / "rooms.txt"}"' in written
    assert result.points[2].spec.domain_path == str(tmp_path / "five.tops")
    steps = [p.recorded_steps("1b").tolist() for p in result.points]
    assert steps[0] == steps[1] == steps[2]  # the same world three ways


def test_every_setting_reaches_every_phase() -> None:
    text = f"""
name = "all"
experiment = "{PAPER}"
only = ["3"]
gamma = 0.8

[[points]]
seed = 7
runs = 3
trials = 11
beta = 0.3
epsilon = 0.2
step_cap = 500
reselect = "on_termination"
mode = "universal"
starts = "anywhere"
engine = "python"
"params.max_segment" = 4

[[points]]
learner = "q"
gamma = 0.5
"""
    from rltops.studies.sweep import _point_spec

    sweep = parse_sweep(text, "all.toml")
    one = _point_spec(sweep, 0, sweep.settings(0), check_only=True)
    assert (one.seed, one.runs) == (7, 3)
    for phase in one.configs[0].phases:  # configuration 3 has two phases
        cfg = phase.config
        assert phase.trials == 11 and (cfg.beta, cfg.gamma, cfg.epsilon) == (0.3, 0.8, 0.2)
        assert (cfg.step_cap, str(cfg.reselect), str(cfg.mode)) == (
            500,
            "on_termination",
            "universal",
        )
        assert (str(cfg.starts), str(cfg.engine)) == ("anywhere", "python")
        assert dict(cfg.learner_params)["max_segment"] == 4
    two = _point_spec(sweep, 1, sweep.settings(1), check_only=True)
    cfg = two.configs[0].phases[0].config
    assert str(cfg.learner) == "q" and cfg.gamma == 0.5  # a point's own value wins
    assert sweep.axes == (
        "seed",
        "runs",
        "trials",
        "beta",
        "epsilon",
        "step_cap",
        "reselect",
        "mode",
        "starts",
        "engine",
        "params.max_segment",
        "learner",
        "gamma",
    )


@pytest.mark.slow
def test_a_sweep_varies_initial_q_and_the_monolithic_reward(tmp_path: Path) -> None:
    """Every learning setting of the table is a sweep axis: here the two the old sweep lacked."""
    text = f"""
name = "optimism"
experiment = "{ROOT / "experiments" / "mountain_car.toml"}"
only = ["flat"]
runs = 1
trials = 3
step_cap = 2000

[grid]
initial_q = [0.0, 1.0]
monolithic_reward = ["goal", "step-cost"]
"""
    sweep = parse_sweep(text, str(tmp_path / "optimism.toml"))
    assert sweep.axes == ("initial_q", "monolithic_reward")
    run_sweep(sweep, tmp_path / "out", jobs=1, plot=False)
    with (tmp_path / "out" / "results.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    got = {(r["initial_q"], r["monolithic_reward"]) for r in rows}
    assert got == {("0.0", "goal"), ("0.0", "step-cost"), ("1.0", "goal"), ("1.0", "step-cost")}
    steps = {(r["initial_q"], r["monolithic_reward"]): int(r["steps"]) for r in rows}
    assert len(set(steps.values())) > 1  # the settings reached the learner
