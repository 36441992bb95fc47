"""`rltops experiment`: the paper's definition at a reduced size, parsing, resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rltops.cli import main
from rltops.errors import UsageError
from rltops.studies.experiment import (
    ExperimentResult,
    load_experiment,
    ordering_check,
    parse_experiment,
    run_experiment,
    with_overrides,
)

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The `paper` definition at 3 runs × 60 trials, once with one job and once with two."""
    base = tmp_path_factory.mktemp("paper")
    one, two = base / "jobs1", base / "jobs2"
    for out, jobs in ((one, "1"), (two, "2")):
        args = ["experiment", "paper", "--runs", "3", "--trials", "60", "--out", str(out)]
        assert main([*args, "--jobs", jobs]) == 0
    return one, two


@pytest.mark.slow
def test_paper_files_are_written(small: tuple[Path, Path]) -> None:
    one, _ = small
    for name in ("trials.csv", "summary.json", "table.md", "graph1.png", "graph1.svg"):
        assert (one / name).is_file(), name
    lines = (one / "trials.csv").read_text().splitlines()
    assert lines[0] == "config,run,phase,goal,trial,steps,capped"
    # 1a, 1b, 2: 3 runs × 60 trials; 3: two phases of 60 trials
    assert len(lines) - 1 == 3 * 60 * 3 + 3 * 120
    summary = json.loads((one / "summary.json").read_text())
    assert [c["config"] for c in summary["configs"]] == ["1a", "1b", "2", "3"]
    assert "first_20_ratio" in summary
    assert (one / "qlib" / "1b" / "run-002" / "manifest.json").is_file()


def test_rl_tops_beats_monolithic_on_the_first_20_trials(small: tuple[Path, Path]) -> None:
    summary = json.loads((small[0] / "summary.json").read_text())
    rows = {c["config"]: c for c in summary["configs"]}
    assert rows["1b"]["first_20_mean"] < rows["1a"]["first_20_mean"]


def test_results_do_not_depend_on_jobs(small: tuple[Path, Path]) -> None:
    one, two = small
    assert (one / "trials.csv").read_bytes() == (two / "trials.csv").read_bytes()


def test_resume_finishes_without_redoing(small: tuple[Path, Path], tmp_path: Path) -> None:
    spec = with_overrides(load_experiment("paper"), runs=2, trials=15)
    first = run_experiment(spec, tmp_path, jobs=1, plot=False)
    ref = (tmp_path / "trials.csv").read_bytes()
    # lose one finished run of (2), as if interrupted before it ended
    (tmp_path / "runs" / "2" / "run-001.json").unlink()
    seen: list[tuple[str, int]] = []
    again = run_experiment(
        spec,
        tmp_path,
        jobs=1,
        resume=True,
        plot=False,
        on_job=lambda r: seen.append((r["config"], r["run"])),
    )
    assert seen == [("2", 1)]
    assert (tmp_path / "trials.csv").read_bytes() == ref
    assert not first.interrupted and not again.interrupted
    with pytest.raises(UsageError, match="--resume"):
        run_experiment(spec, tmp_path, jobs=1, plot=False)


def test_a_custom_definition(tmp_path: Path) -> None:
    definition = tmp_path / "mine.toml"
    definition.write_text(
        f'name = "mine"\ndomain = "{ROOT / "domains" / "five_rooms.tops"}"\nruns = 2\ntrials = 10\n'
        'learner = "q"\n\n[[configs]]\nname = "q4"\nphases = [{ goal = "room4" }]\n',
        encoding="utf-8",
    )
    assert main(["experiment", str(definition), "--out", str(tmp_path / "out"), "--no-plot"]) == 0
    steps = np.loadtxt(tmp_path / "out" / "trials.csv", delimiter=",", skiprows=1, usecols=5)
    assert steps.shape == (20,)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('name = "x"\ndomain = "d.tops"\n', "missing `configs`"),
        ('name = "x"\ndomain = "d.tops"\nconfigs = []\n', "non-empty"),
        ('name = "x"\ndomain = "d.tops"\nfoo = 1\nconfigs = []\n', "unknown key"),
        (
            'name = "x"\ndomain = "d.tops"\n[[configs]]\nname = "a"\nstart_from = "b"\nphases = [{ goal = "g" }]\n',
            "not another configuration",
        ),
        (
            'name = "x"\ndomain = "d.tops"\n[[configs]]\nname = "a"\n'
            'phases = [{ goal = "g", concurrent = true, learner = "sarsa-lambda" }]\n',
            "on-policy",
        ),
        (
            'name = "x"\ndomain = "d.tops"\nruns = 0\n[[configs]]\nname = "a"\nphases = [{ goal = "g" }]\n',
            "runs",
        ),
        ("name = ", "not valid TOML"),
    ],
)
def test_bad_definitions_are_one_line_errors(text: str, message: str) -> None:
    with pytest.raises(UsageError, match=message):
        parse_experiment(text, "bad.toml")


def test_unknown_experiment_name() -> None:
    with pytest.raises(UsageError, match="no experiment named"):
        load_experiment("no-such-experiment")


def test_only_and_on_policy_learners() -> None:
    spec = load_experiment("paper")
    with pytest.raises(UsageError, match="leave it out with --only"):
        with_overrides(spec, learner="sarsa-lambda")
    kept = with_overrides(spec, learner="sarsa-lambda", only=["1a", "1b", "2"])
    assert [c.name for c in kept.configs] == ["1a", "1b", "2"]
    with pytest.raises(UsageError, match="keep both"):
        with_overrides(spec, only=["2"])


def test_summary_tests_the_claimed_ordering(small: tuple[Path, Path]) -> None:
    summary = json.loads((small[0] / "summary.json").read_text())
    pairs = [(o["higher"], o["lower"]) for o in summary["ordering"]]
    assert pairs == [("1a", "1b"), ("1b", "2"), ("2", "3")]
    for o in summary["ordering"]:
        lo, hi = o["ci95"]
        # the verdict is the interval's sign, and the interval is centred on the difference
        want = "holds" if lo > 0 else "reversed" if hi < 0 else "unresolved"
        assert o["verdict"] == want
        assert (lo + hi) / 2 == pytest.approx(o["difference"], rel=1e-12)
        assert o["runs"] == 3
    assert "Claimed order" in (small[0] / "table.md").read_text()


def _fake_result(finals: dict[str, list[int]]) -> ExperimentResult:
    """One trial per run whose steps are the given final cumulative counts."""
    text = 'name = "x"\ndomain = "d.tops"\n'
    for name in finals:
        text += f'[[configs]]\nname = "{name}"\nphases = [{{ goal = "g" }}]\n'
    text += "[paper]\nordering = [" + ", ".join(f'"{n}"' for n in finals) + "]\n"
    spec = parse_experiment(text, "x.toml", base_dir=".")
    runs = {
        name: [
            {"run": i, "phases": [{"record": True, "steps": [v], "greedy": None}]}
            for i, v in enumerate(values)
        ]
        for name, values in finals.items()
    }
    return ExperimentResult(spec, Path("."), runs, 0.0)


def test_ordering_verdicts_follow_the_interval() -> None:
    result = _fake_result({"a": [100, 102, 98, 101], "b": [50, 52, 49, 51], "c": [51, 48, 55, 50]})
    checks = ordering_check(result)
    assert [o["verdict"] for o in checks] == ["holds", "unresolved"]
    assert checks[0]["difference"] == pytest.approx(49.75)
    # b − c = 50.5 − 51 = −0.5: against the claim, within noise
    assert checks[1]["difference"] == pytest.approx(-0.5)
    reversed_ = ordering_check(_fake_result({"b": [50, 52, 49, 51], "a": [100, 102, 98, 101]}))
    assert reversed_[0]["verdict"] == "reversed"


def test_ordering_must_name_configurations() -> None:
    text = 'name = "x"\ndomain = "d.tops"\n[[configs]]\nname = "a"\nphases = [{ goal = "g" }]\n'
    with pytest.raises(UsageError, match=r"paper\.ordering names no configuration: zz"):
        parse_experiment(text + '[paper]\nordering = ["a", "zz"]\n', "x.toml", base_dir=".")
    with pytest.raises(UsageError, match="at least two"):
        parse_experiment(text + '[paper]\nordering = ["a"]\n', "x.toml", base_dir=".")


@pytest.mark.parametrize("name", ["paper", "hexapod", "hexapod_two_beacons"])
def test_shipped_definitions_parse(name: str) -> None:
    spec = load_experiment(name)
    assert spec.name == name
    assert Path(spec.domain_path).is_file()
    claim = spec.paper.get("ordering")
    assert isinstance(claim, list) and set(claim) <= {c.name for c in spec.configs}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["hexapod", "hexapod_two_beacons"])
def test_hexapod_definitions_run_through_the_same_machinery(name: str, tmp_path: Path) -> None:
    pytest.importorskip("pybullet", reason="the hexapod needs pybullet (the `hexapod` extra)")
    out = tmp_path / name
    args = ["experiment", name, "--runs", "1", "--trials", "2", "--step-cap", "4"]
    assert main([*args, "--jobs", "1", "--no-plot", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    spec = load_experiment(name)
    assert [c["config"] for c in summary["configs"]] == [c.name for c in spec.configs]
    lines = (out / "trials.csv").read_text().splitlines()[1:]
    assert lines and all(int(line.split(",")[5]) <= 4 for line in lines)
    assert "step_cap = 4" in (out / "experiment.toml").read_text()
    header = (out / "table.md").read_text().splitlines()[4]
    assert "cumulative @2 |" in header  # the last trial, when runs are shorter than 200
    assert "optimal" not in header  # no BFS distances on the hexapod: no greedy columns
    assert "paper" not in header  # the definition quotes no published figures
    rows = {c["config"]: c for c in summary["configs"]}
    assert all(r["capped_recorded_trials"] <= r["capped_trials"] for r in rows.values())
