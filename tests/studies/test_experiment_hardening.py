"""Issue 18: experiment definitions checked key by key, names that stay folders, CSV quoting."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path
from typing import Any

import pytest

from rltops.errors import UsageError
from rltops.studies.experiment import load_experiment, parse_experiment, run_experiment

ROOT = Path(__file__).resolve().parents[2]
HEAD = 'name = "x"\ndomain = "d.tops"\n'
CONFIG = '[[configs]]\nname = "a"\nphases = [{ goal = "g"{phase} }]\n'


def definition(top: str = "", phase: str = "", config: str = "") -> str:
    """A small definition with extra top-level, phase and configuration keys."""
    return (
        HEAD
        + top
        + CONFIG.replace("{phase}", phase).replace('name = "a"\n', f'name = "a"\n{config}')
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            definition(phase=', monolithic = "false"'),
            "configs[0].phases[0].monolithic must be true or false (no quotes), got 'false'",
        ),
        (definition(phase=", record = 1"), "configs[0].phases[0].record must be true or false"),
        (definition(top='beta = "abc"\n'), "beta must be a number in (0, 1], got 'abc'"),
        (definition(top="beta = [1, 2]\n"), "beta must be a number in (0, 1], got [1, 2]"),
        (definition(top="gamma = true\n"), "gamma must be a number in [0, 1], got True"),
        (definition(phase=', epsilon = "0.1"'), "configs[0].phases[0].epsilon must be a number"),
        (definition(phase=", goal = 3").replace('goal = "g", ', ""), "goal must be a string"),
        (definition(top="seed = 2024-01-01\n"), "seed must not be a date or time"),
        (
            definition(config="label = 1979-05-27T07:32:00Z\n"),
            "configs[0].label must not be a date",
        ),
        (definition(top='notes = "x"\n'), "unknown key(s) in the experiment: notes"),
        (definition(top='[paper]\nnote = "x"\n'), "unknown key(s) in paper: note"),
        (
            definition(config="learner = 5\n"),
            "configs[0].learner must be one of c-trace, q, q-lambda, sarsa-lambda, dqn, got 5",
        ),
        (definition(top="title = 5\n"), "title must be a string"),
        (definition(top="runs = 2.5\n"), "runs must be a whole number"),
        (definition(top="beta = inf\n"), "beta must be a number in (0, 1], got inf"),
        (definition(top="params = { lam = nan }\n"), "params.lam must be a finite number"),
        (
            definition(top="step_cap = 3000000000\n"),
            "step_cap must be a whole number in [1, 2,147,483,647], got 3000000000",
        ),
        ("name = 5\n" + definition()[len('name = "x"\n') :], "name must be a name of letters"),
        ('name = "/abs/path"\n' + definition()[len('name = "x"\n') :], "name must be a name"),
        (definition().replace('name = "a"', 'name = "../../x"'), "configs[0].name must be a name"),
        (definition().replace('name = "a"', 'name = "a,b"'), "configs[0].name must be a name"),
        (definition().replace('name = "a"', 'name = ""'), "configs[0].name must be a name"),
        (definition(config='start_from = "../a"\n'), "configs[0].start_from must be a name"),
        ("a = " + "[" * 5000 + "]" * 5000, "not valid TOML"),
    ],
)
def test_every_key_and_type_is_checked(text: str, message: str) -> None:
    with pytest.raises(UsageError) as err:
        parse_experiment(text, "bad.toml")
    assert re.match(r"bad\.toml(:\d+)?: ", str(err.value))  # the file, and a name's line
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_a_definition_that_is_not_utf8_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "latin.toml"
    bad.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(UsageError, match=r"latin.toml: not UTF-8 text \(byte 11\)"):
        load_experiment(str(bad))


def test_trials_csv_quotes_fields_that_need_it(tmp_path: Path) -> None:
    """Every row of learn's trials.csv is as wide as its header, even with TOPs like go(2,4)."""
    from rltops.exec import ExecutorConfig
    from rltops.lang import load
    from rltops.studies import learn, write_outputs

    domain = load(ROOT / "domains" / "five_rooms_param.tops")
    result = learn(domain, "room4", ExecutorConfig(), trials=3, runs=1, evaluate=False)
    write_outputs(result, tmp_path, plot=False)
    with (tmp_path / "trials.csv").open(encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    assert len(rows) == 4 and {len(r) for r in rows} == {7}
    assert any("," in r[6] for r in rows[1:])  # a TOP name with a comma, quoted


def test_a_sweep_name_is_a_name(tmp_path: Path) -> None:
    from rltops.studies.sweep import parse_sweep

    text = 'name = "../../x"\nexperiment = "paper"\n[grid]\nbeta = [0.1]\n'
    with pytest.raises(UsageError, match=r"s.toml:1: name must be a name of letters"):
        parse_sweep(text, str(tmp_path / "s.toml"))


# -- resume: never mixing results ------------------------------------------------------------


def small_experiment(tmp_path: Path, goal: str = "room4", runs: int = 2) -> Path:
    """A copy of the five-room domain and a two-configuration definition beside it."""
    domain = tmp_path / "rooms.tops"
    domain.write_text((ROOT / "domains" / "five_rooms.tops").read_text(encoding="utf-8"))
    definition = tmp_path / "mine.toml"
    definition.write_text(
        f'name = "mine"\ndomain = "rooms.tops"\nruns = {runs}\ntrials = 4\nlearner = "q"\n'
        f'[[configs]]\nname = "a"\nphases = [{{ goal = "{goal}" }}]\n'
        f'[[configs]]\nname = "b"\nphases = [{{ goal = "{goal}", monolithic = true }}]\n',
        encoding="utf-8",
    )
    return definition


def test_resume_refuses_a_changed_domain_naming_it(tmp_path: Path) -> None:
    spec = load_experiment(str(small_experiment(tmp_path)))
    out = tmp_path / "out"
    run_experiment(spec, out, jobs=1, plot=False)
    fingerprint = json.loads((out / "fingerprint.json").read_text(encoding="utf-8"))
    assert set(fingerprint) == {"rltops", "draws", "domain", "definition"}
    run = json.loads((out / "runs" / "a" / "run-000.json").read_text(encoding="utf-8"))
    assert len(run["fingerprint"]) == 64
    domain = tmp_path / "rooms.tops"
    domain.write_text(domain.read_text(encoding="utf-8") + "\n# edited\ngoal room0 = room(0)\n")
    with pytest.raises(UsageError) as err:
        run_experiment(load_experiment(str(tmp_path / "mine.toml")), out, resume=True, plot=False)
    assert "since they began, the domain (its text" in str(err.value)
    assert "definition" not in str(err.value)


def test_resume_refuses_another_rltops_version(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import rltops

    spec = load_experiment(str(small_experiment(tmp_path)))
    run_experiment(spec, tmp_path / "out", jobs=1, plot=False)
    monkeypatch.setattr(rltops, "__version__", "99.0")
    with pytest.raises(UsageError, match=r"the rltops version \(.* → 99.0\) changed"):
        run_experiment(spec, tmp_path / "out", resume=True, plot=False)


def test_a_run_file_from_another_slot_is_refused(tmp_path: Path) -> None:
    spec = load_experiment(str(small_experiment(tmp_path)))
    out = tmp_path / "out"
    run_experiment(spec, out, jobs=1, plot=False)
    runs = out / "runs"
    (runs / "b" / "run-001.json").write_bytes((runs / "a" / "run-001.json").read_bytes())
    with pytest.raises(UsageError, match=r"runs/b/run-001.json was not written by this"):
        run_experiment(spec, out, resume=True, plot=False)


@pytest.mark.parametrize("damage", ["{}", '{"config": "a", "run": 1, "seconds": 0.1, "pha', "[[["])
def test_a_damaged_run_file_is_redone_and_said_so(
    tmp_path: Path, damage: str, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = load_experiment(str(small_experiment(tmp_path)))
    out = tmp_path / "out"
    run_experiment(spec, out, jobs=1, plot=False)
    reference = (out / "trials.csv").read_bytes()
    (out / "runs" / "a" / "run-001.json").write_text(damage, encoding="utf-8")
    seen: list[tuple[str, int]] = []
    capsys.readouterr()
    run_experiment(
        spec, out, resume=True, plot=False, on_job=lambda r: seen.append((r.config, r.run))
    )
    assert seen == [("a", 1)]
    assert (
        "runs/a/run-001.json is incomplete or damaged: redoing that run" in capsys.readouterr().err
    )
    assert (out / "trials.csv").read_bytes() == reference


def test_resume_of_a_missing_folder_is_an_error(tmp_path: Path) -> None:
    spec = load_experiment(str(small_experiment(tmp_path)))
    with pytest.raises(UsageError, match=r"--resume .*nowhere: there is no experiment to finish"):
        run_experiment(spec, tmp_path / "nowhere", resume=True, plot=False)
    assert not (tmp_path / "nowhere").exists()


def test_a_failed_first_start_does_not_block_the_corrected_definition(tmp_path: Path) -> None:
    from rltops.errors import RltopsError

    out = tmp_path / "out"
    bad = load_experiment(str(small_experiment(tmp_path, goal="room44")))
    with pytest.raises(RltopsError, match="room44"):
        run_experiment(bad, out, plot=False)
    assert not (out / "experiment.toml").exists()  # checked before anything is written
    (out / "experiment.toml").write_text("# a definition left by an earlier failed start\n")
    good = load_experiment(str(small_experiment(tmp_path)))
    assert not run_experiment(good, out, jobs=1, plot=False).interrupted


def test_experiment_out_over_a_learn_folder_is_refused(tmp_path: Path) -> None:
    from rltops.cli import main

    learnt = tmp_path / "learnt"
    args = ["learn", str(ROOT / "domains" / "five_rooms.tops"), "--goal", "room4"]
    assert main([*args, "--runs", "1", "--trials", "2", "--out", str(learnt), "--jobs", "1"]) == 0
    spec = load_experiment(str(small_experiment(tmp_path)))
    with pytest.raises(UsageError, match=r"learnt holds results that are not an experiment's"):
        run_experiment(spec, learnt, plot=False)


def test_a_resumed_report_counts_honestly(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import rltops.studies.job as job_body

    spec = load_experiment(str(small_experiment(tmp_path, runs=3)))
    out = tmp_path / "out"
    # Ctrl-C as the fourth run starts: three runs done, whatever the speed of their writes
    # (an interrupt from on_job could come after every run had finished, written in threads)
    calls = 0
    run_job = job_body.run_job

    def interrupted_job(job: Any, tick: Any) -> Any:
        nonlocal calls
        calls += 1
        if calls == 4:
            raise KeyboardInterrupt
        return run_job(job, tick)

    monkeypatch.setattr(job_body, "run_job", interrupted_job)
    cut = run_experiment(spec, out, jobs=1, plot=False)
    monkeypatch.undo()
    assert cut.interrupted
    done = {c: len(runs) for c, runs in cut.runs.items()}
    assert done == {"a": 2, "b": 1}  # the three jobs before the fourth, in order, one job
    table = (out / "table.md").read_text(encoding="utf-8")
    told = f"3 runs per configuration asked for, finished: a {done['a']}, b {done['b']}, seed 0"
    assert told in table
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["unfinished_runs"] == {c: 3 - n for c, n in done.items() if n < 3}
    before = json.loads((out / "timing.json").read_text(encoding="utf-8"))["seconds"]
    run_experiment(spec, out, jobs=1, resume=True, plot=False)
    timing = json.loads((out / "timing.json").read_text(encoding="utf-8"))
    assert timing["seconds"] == pytest.approx(before + timing["this_session"], abs=2e-3)
    assert "3 runs per configuration, seed 0" in (out / "table.md").read_text(encoding="utf-8")
    assert "unfinished_runs" not in json.loads((out / "summary.json").read_text(encoding="utf-8"))


def test_sweep_resume_of_a_missing_folder_and_a_failed_start(tmp_path: Path) -> None:
    from rltops.studies.sweep import parse_sweep, run_sweep

    small_experiment(tmp_path)
    text = 'name = "s"\nexperiment = "mine.toml"\nruns = 1\n[grid]\nbeta = [0.5]\n'
    sweep = parse_sweep(text, str(tmp_path / "s.toml"))
    with pytest.raises(UsageError, match=r"--resume .*nowhere: there is no sweep to finish"):
        run_sweep(sweep, tmp_path / "nowhere", resume=True, plot=False)
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.toml").write_text("# left by a failed start\n", encoding="utf-8")
    assert not run_sweep(sweep, out, jobs=1, plot=False).interrupted


def test_nothing_is_written_outside_the_results_folder(tmp_path: Path) -> None:
    from rltops.studies.experiment import inside

    out = tmp_path / "out"
    out.mkdir()
    assert inside(out, out / "runs" / "a" / "run-000.json") == out / "runs" / "a" / "run-000.json"
    for escape in (out / ".." / "x", tmp_path / "elsewhere", Path("/etc/passwd"), out):
        with pytest.raises(UsageError, match="not inside the results folder"):
            inside(out, escape)
    (out / "runs").symlink_to(tmp_path)  # a link out of the folder is no way out either
    with pytest.raises(UsageError, match="not inside the results folder"):
        inside(out, out / "runs" / "a")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ('[grid]\ntrq = ["false"]\n', "grid.trq must be true or false (no quotes), got 'false'"),
        ('[grid]\nbeta = ["0.1"]\n', "grid.beta must be a number in (0, 1], got '0.1'"),
        (
            "[grid]\nstep_cap = [1.5]\n",
            "grid.step_cap must be a whole number in [1, 2,147,483,647], got 1.5",
        ),
        ("[grid]\nepsilon = [true]\n", "grid.epsilon must be a number in [0, 1], got True"),
        ("[grid]\nbeta = [nan]\n", "grid.beta must be a number in (0, 1], got nan"),
        (
            '[grid]\n"params.lam" = ["x"]\n',
            "grid.params.lam must be a finite number or true/false, got 'x'",
        ),
        ('runs = "2"\n[grid]\nbeta = [0.1]\n', "runs must be a whole number ≥ 1, got '2'"),
        ('[grid]\nbeta = [0.1]\n[plot]\nlog_x = "false"\n', "plot.log_x must be true or false"),
        ("title = 3\n[grid]\nbeta = [0.1]\n", "title must be a string"),
    ],
)
def test_sweep_settings_are_typed(extra: str, message: str) -> None:
    from rltops.studies.sweep import parse_sweep

    with pytest.raises(UsageError) as err:
        parse_sweep(f'name = "s"\nexperiment = "paper"\n{extra}', "s.toml")
    assert str(err.value) == f"s.toml: {message}" or str(err.value).startswith(f"s.toml: {message}")


def test_a_folder_from_before_fingerprints_still_resumes(tmp_path: Path) -> None:
    spec = load_experiment(str(small_experiment(tmp_path)))
    out = tmp_path / "out"
    run_experiment(spec, out, jobs=1, plot=False)
    reference = (out / "trials.csv").read_bytes()
    (out / "fingerprint.json").unlink()  # as an earlier rltops left it
    for run in out.glob("runs/*/run-*.json"):
        data = json.loads(run.read_text(encoding="utf-8"))
        del data["fingerprint"]
        run.write_text(json.dumps(data) + "\n", encoding="utf-8")
    (out / "runs" / "a" / "run-001.json").unlink()
    for _ in range(2):  # and again, once it has a run written by this rltops
        run_experiment(spec, out, jobs=1, resume=True, plot=False)
        assert (out / "trials.csv").read_bytes() == reference
    assert not (out / "fingerprint.json").exists()


def test_a_bad_name_is_reported_at_its_line() -> None:
    text = definition() + '[[configs]]\nlabel = "b"\nname = "../b"\nphases = [{ goal = "g" }]\n'
    with pytest.raises(UsageError) as err:
        parse_experiment(text, "bad.toml")
    assert str(err.value).startswith("bad.toml:8: configs[1].name must be a name of letters")
