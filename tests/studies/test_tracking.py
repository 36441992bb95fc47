"""``--tensorboard DIR``: event files read back by TensorBoard's own reader, against trials.csv."""

from __future__ import annotations

import csv
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rltops
from rltops.cli import main
from rltops.envs import make_environment
from rltops.errors import UsageError
from rltops.exec.factory import make_executor
from rltops.studies import tracking, write_outputs
from rltops.studies.experiment import load_experiment, run_experiment, with_overrides
from rltops.studies.jobs import keyed_seed
from rltops.studies.sweep import parse_sweep, run_sweep
from rltops.studies.tracking import GREEDY_STARTS, Tracker, clean_tag

pytest.importorskip("tensorboardX", reason="the track extra: pip install 'rltops[track]'")
accumulator = pytest.importorskip(
    "tensorboard.backend.event_processing.event_accumulator",
    reason="TensorBoard's reader: pip install tensorboard (the dev extra)",
)

ROOT = Path(__file__).resolve().parents[2]


def _read(folder: Path) -> accumulator.EventAccumulator:
    """Every event of one run folder, nothing sampled away."""
    files = list(folder.glob("events.out.tfevents.*"))
    assert len(files) == 1, files
    events = accumulator.EventAccumulator(str(folder), size_guidance={"scalars": 0, "images": 0})
    events.Reload()
    return events


def _scalars(events: accumulator.EventAccumulator, tag: str) -> list[tuple[int, float]]:
    return [(e.step, e.value) for e in events.Scalars(tag)]


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as handle:
        return list(csv.DictReader(handle))


def test_learn_logs_every_trial_as_trials_csv_has_it(tmp_path: Path) -> None:
    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    result = rltops.learn(
        domain, "room4", trials=40, runs=2, seed=3, jobs=2, tensorboard=tmp_path / "tb"
    )
    write_outputs(result, tmp_path / "out", plot=False)
    rows = _rows(tmp_path / "out" / "trials.csv")
    for run in (0, 1):
        events = _read(tmp_path / "tb" / "learn" / f"run-{run:03d}")
        mine = [r for r in rows if r["run"] == str(run)]
        assert len(mine) == 40
        trials = [int(r["trial"]) for r in mine]
        assert _scalars(events, "trial/steps") == [
            (n, float(r["steps"])) for n, r in zip(trials, mine, strict=True)
        ]
        assert [v for _, v in _scalars(events, "trial/capped")] == [
            float(r["capped"]) for r in mine
        ]
        reward = [int(r["successes"]) - int(r["failures"]) for r in mine]
        assert [v for _, v in _scalars(events, "trial/reward")] == reward
        assert [v for _, v in _scalars(events, "trial/epsilon")] == pytest.approx([0.1] * 40)
        tops = sorted({t for r in mine for t in r["tops_used"].split()})
        assert tops  # the modular learner ran some TOPs
        for top in tops:
            acted = [float(top in r["tops_used"].split()) for r in mine]
            assert [v for _, v in _scalars(events, f"trial/acted.{clean_tag(top)}")] == acted
        greedy = result.runs[run].greedy
        assert greedy is not None
        assert _scalars(events, "trial/greedy_reached") == [
            (40, pytest.approx(greedy.reached / greedy.states))
        ]
        _check_top_figures(domain, result, run, events)
        _check_documented(events)
    tree = _read(tmp_path / "tb" / "trtree")
    assert "trtree/room4/text_summary" in tree.Tags()["tensors"]
    text = tree.Tensors("trtree/room4/text_summary")[0].tensor_proto.string_val[0].decode()
    assert "go24" in text and "room(4)" in text
    if tree.Tags()["images"]:  # Graphviz drew it
        image = tree.Images("trtree/room4")[0]
        assert image.encoded_image_string.startswith(b"\x89PNG")


def _check_top_figures(domain: Any, result: Any, run: int, events: Any) -> None:
    """Each TOP's success and duration as logged, counted again here from the executor's
    own greedy paths (its tabular lookups, not the stepped episodes the tracker ran)."""
    env = make_environment(domain)
    library = result.runs[run].library
    executor = make_executor(domain, "room4", env, result.config, library=library, rng=0)
    rng = np.random.default_rng(keyed_seed(result.seed, "tracking learn", run))
    tops = {t.name: t for t in executor.tops}
    counts: dict[str, list[int]] = {}
    for _ in range(GREEDY_STARTS):
        start = env.reset(rng, avoid=executor.goal.condition)
        path = executor.greedy_path(start, ties="first", max_steps=env.n_states)
        began = 0
        for i, name in enumerate(path.tops):
            if i + 1 == len(path.tops) or path.tops[i + 1] != name:  # the activation ends
                c = counts.setdefault(name, [0, 0, 0])
                c[0] += 1
                after = env.state_atoms(path.states[i + 1])
                if all((lit.atom in after) == lit.positive for lit in tops[name].post):
                    c[1] += 1
                    c[2] += i + 1 - began  # its steps
                began = i + 1
    assert any(c[1] for c in counts.values())  # some TOP reached its post-condition
    last = result.trials
    for name, (activations, successes, steps) in counts.items():
        tag = f"trial/top.{clean_tag(name)}"
        assert _scalars(events, f"{tag}.activations") == [(last, activations)]
        assert _scalars(events, f"{tag}.success") == [
            (last, pytest.approx(successes / activations))
        ]
        if successes:
            assert _scalars(events, f"{tag}.duration") == [(last, pytest.approx(steps / successes))]


def _check_documented(events: Any) -> None:
    """Every tag written has its row in docs/tracking.md (a TOP's name read as ``TOP``)."""
    text = (ROOT / "docs" / "tracking.md").read_text(encoding="utf-8")
    for tag in events.Tags()["scalars"]:
        name = tag.split("/", 1)[1]
        if name.startswith(("acted.", "top.")):
            head, _, rest = name.partition(".")
            name = f"{head}.TOP" + ("." + rest.rsplit(".", 1)[1] if head == "top" else "")
        assert f"`{name}`" in text, tag


def test_tracking_changes_no_result(tmp_path: Path) -> None:
    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    plain = rltops.learn(domain, "room4", trials=15, runs=2, seed=1)
    tracked = rltops.learn(domain, "room4", trials=15, runs=2, seed=1, tensorboard=tmp_path / "tb")
    write_outputs(plain, tmp_path / "plain", plot=False)
    write_outputs(tracked, tmp_path / "tracked", plot=False)
    for name in ("trials.csv", "summary.json"):
        assert (tmp_path / "plain" / name).read_bytes() == (
            tmp_path / "tracked" / name
        ).read_bytes()


@pytest.mark.slow
def test_an_experiment_logs_each_configuration_and_run(tmp_path: Path) -> None:
    spec = with_overrides(load_experiment("paper"), runs=2, trials=20)
    run_experiment(spec, tmp_path / "plain", jobs=2, plot=False)
    run_experiment(spec, tmp_path / "tracked", jobs=2, plot=False, tensorboard=tmp_path / "tb")
    csv_bytes = (tmp_path / "tracked" / "trials.csv").read_bytes()
    assert csv_bytes == (tmp_path / "plain" / "trials.csv").read_bytes()
    rows = _rows(tmp_path / "tracked" / "trials.csv")
    for c in spec.configs:
        for run in range(spec.runs):
            events = _read(tmp_path / "tb" / c.name / f"run-{run:03d}")
            mine = [r for r in rows if r["config"] == c.name and r["run"] == str(run)]
            phases = sorted({int(r["phase"]) for r in mine})
            for phase in phases:
                got = [r for r in mine if int(r["phase"]) == phase]
                group = "trial" if len(phases) == 1 else clean_tag(f"phase{phase}-{got[0]['goal']}")
                steps = [(int(r["trial"]), float(r["steps"])) for r in got]
                assert _scalars(events, f"{group}/steps") == steps
                if c.phases[phase].record:  # a job returns details of recorded phases only
                    assert len(_scalars(events, f"{group}/reward")) == len(got)
                else:
                    assert f"{group}/reward" not in events.Tags()["scalars"]
    goals = {p.goal for c in spec.configs for p in c.phases}
    tree = _read(tmp_path / "tb" / "trtree")
    assert {f"trtree/{clean_tag(g)}/text_summary" for g in goals} <= set(tree.Tags()["tensors"])


@pytest.mark.slow
def test_a_resumed_experiment_logs_the_runs_it_finds(tmp_path: Path) -> None:
    spec = with_overrides(load_experiment("paper"), runs=1, trials=10, only=["1b"])
    run_experiment(spec, tmp_path / "out", jobs=1, plot=False)
    run_experiment(
        spec, tmp_path / "out", jobs=1, plot=False, resume=True, tensorboard=tmp_path / "tb"
    )
    events = _read(tmp_path / "tb" / "1b" / "run-000")
    rows = _rows(tmp_path / "out" / "trials.csv")
    assert [v for _, v in _scalars(events, "trial/steps")] == [float(r["steps"]) for r in rows]
    assert "trial/reward" not in events.Tags()["scalars"]  # the record keeps no rewards


@pytest.mark.slow
def test_a_sweep_logs_each_point(tmp_path: Path) -> None:
    text = f"""
name = "small"
experiment = "{ROOT / "experiments" / "paper.toml"}"
only = ["1b"]
runs = 1
trials = 10

[grid]
epsilon = [0.1, 0.2]
"""
    run_sweep(parse_sweep(text, str(tmp_path / "s.toml")), tmp_path / "out", jobs=2, plot=False,
              tensorboard=tmp_path / "tb")  # fmt: skip
    for point, epsilon in ((0, 0.1), (1, 0.2)):
        events = _read(tmp_path / "tb" / f"point-{point:03d}" / "1b" / "run-000")
        assert [v for _, v in _scalars(events, "trial/epsilon")] == pytest.approx([epsilon] * 10)
        assert (tmp_path / "tb" / f"point-{point:03d}" / "trtree").is_dir()


def test_the_command_line_flag(tmp_path: Path) -> None:
    args = ["learn", str(ROOT / "domains" / "five_rooms.tops"), "--goal", "room4"]
    args += ["--trials", "5", "--runs", "1", "--jobs", "1", "--no-eval"]
    assert main([*args, "--tensorboard", str(tmp_path / "tb")]) == 0
    assert len(_scalars(_read(tmp_path / "tb" / "learn" / "run-000"), "trial/steps")) == 5


def test_without_tensorboardx_it_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "tensorboardX", None)
    with pytest.raises(UsageError, match=r"pip install 'rltops\[track\]'"):
        Tracker(tmp_path / "tb")
    assert not (tmp_path / "tb").exists()  # refused before anything was made


def _all_scalars(folder: Path) -> dict[str, list[tuple[int, float]]]:
    events = _read(folder)
    return {tag: _scalars(events, tag) for tag in events.Tags()["scalars"]}


@pytest.mark.slow  # starts Ray
def test_the_same_log_on_ray_as_in_one_process(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="the ray extra")
    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    for backend, jobs in (("ray", 2), ("local", 1)):
        rltops.learn(domain, "room4", trials=20, runs=2, seed=5, jobs=jobs, backend=backend,
                     tensorboard=tmp_path / backend)  # fmt: skip
    for run in ("run-000", "run-001"):
        ray = _all_scalars(tmp_path / "ray" / "learn" / run)
        assert ray == _all_scalars(tmp_path / "local" / "learn" / run)
        assert "trial/reward" in ray


def test_a_failure_while_logging_leaves_the_finished_runs_whole(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    written = tracking._EventFile.scalars
    calls: list[int] = []

    def fail_on_the_second(self: Any, scalars: Any) -> None:
        calls.append(1)
        if len(calls) == 2:
            written(self, scalars[: len(scalars) // 2])  # half a file written, then the crash
            raise OSError("disk full")
        written(self, scalars)

    monkeypatch.setattr(tracking._EventFile, "scalars", fail_on_the_second)
    with pytest.raises(OSError, match="disk full"):
        rltops.learn(domain, "room4", trials=10, runs=2, seed=0, tensorboard=tmp_path / "tb")
    assert sorted(p.name for p in (tmp_path / "tb" / "learn").iterdir()) == ["run-000"]
    assert len(_scalars(_read(tmp_path / "tb" / "learn" / "run-000"), "trial/steps")) == 10
    assert not [p for p in (tmp_path / "tb").rglob(".*")]  # no half-written folder either
