"""Issue 18: the CLI refuses what cannot work before it starts, in one line: exit code 2 for a
malformed command line (argparse's convention), 1 for everything else (issue 30)."""

from __future__ import annotations

from pathlib import Path

import pytest

from rltops.cli import main
from rltops.errors import UsageError
from rltops.fileio import writable_file, writable_folder

ROOT = Path(__file__).resolve().parents[2]
ROOMS = str(ROOT / "domains" / "five_rooms.tops")
ROUTES = str(ROOT / "domains" / "two_routes.tops")
LEARN = ["learn", ROOMS, "--goal", "room4", "--runs", "1", "--trials", "2", "--jobs", "1"]


def one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


USAGE = 2
"""A malformed command line (argparse's convention, docs/reliability.md): exit code 2."""
REFUSED = 1
"""A well-formed command the machine or the files refuse: exit code 1."""


@pytest.mark.parametrize(
    ("args", "message", "expected"),
    [
        ([*LEARN, "--seed", "-1"], "--seed must be a whole number ≥ 0, got -1", USAGE),
        (["experiment", "paper", "--seed", "-1"], "--seed must be a whole number ≥ 0", USAGE),
        (["sweep", "x.toml", "--seed", "-1"], "--seed must be a whole number ≥ 0", USAGE),
        (["run", ROOMS, "--load", "x", "--seed", "-1"], "expected a non-negative integer", USAGE),
        (
            [*LEARN, "--runs", "1000000000"],
            "--runs 1,000,000,000 × 2 trials would hold about",
            REFUSED,
        ),
        (
            ["experiment", "paper", "--runs", "1000000000"],
            "1,000,000,000 runs of 4 configuration(s) of up to 800 trials would hold about",
            REFUSED,
        ),
        ([*LEARN, "--param", "lamda=0.5"], "learner c-trace has no parameter lamda", USAGE),
        ([*LEARN, "--no-such-option"], "unrecognized arguments: --no-such-option", USAGE),
        ([*LEARN, "--param", "max_segment=1e400"], "max_segment: expected a finite number", USAGE),
        ([*LEARN, "--param", "lam=nan"], "lam: expected a finite number, not 'nan'", USAGE),
        (
            [*LEARN, "--step-cap", "99999999999999999999"],
            "--step-cap must be a whole number in [1, 2,147,483,647], got 99999999999999999999",
            USAGE,
        ),
        (
            ["experiment", "paper", "--step-cap", "3000000000"],
            "in [1, 2,147,483,647], got 3000000000",
            USAGE,
        ),
        (
            ["run", ROOMS, "--load", "x", "--run", "-1"],
            "--run: expected a non-negative integer",
            USAGE,
        ),
        (["experiment", "paper", "--only", ","], "--only ',' names no configuration", USAGE),
        (["hexapod", "measure", "--cycles", "0"], "--cycles: expected a positive integer", USAGE),
        (
            [*LEARN, "--jobs", "100000"],
            "--jobs 100,000: more than 16 worker processes per core",
            USAGE,
        ),
        (["experiment", "paper", "--out", "a", "--resume", "b"], "not both", USAGE),
        ([*LEARN, "--address", "auto"], "--address is for --backend ray", USAGE),
        ([*LEARN, "--goal", "nowhere"], "nowhere", REFUSED),  # the file decides: not usage
        (["experiment", "no_such_definition"], "no experiment named", REFUSED),
    ],
)
def test_refused_before_starting(
    args: list[str], message: str, expected: int, capsys: pytest.CaptureFixture[str]
) -> None:
    try:
        code = main(args)
    except SystemExit as exc:
        code = int(exc.code or 0)
    assert code == expected
    assert message in one_line(capsys)


def test_unknown_options_point_to_the_sub_commands_help(
    capsys: pytest.CaptureFixture[str],
) -> None:
    for args, prog in [
        ([*LEARN, "--bogus"], "rltops learn"),
        (["experiment", "paper", "--lerner", "q"], "rltops experiment"),
        (["hexapod", "measure", "--bogus"], "rltops hexapod measure"),
        (["plan", ROOMS, "-z"], "rltops plan"),
    ]:
        with pytest.raises(SystemExit) as done:
            main(args)
        assert done.value.code == USAGE
        err = one_line(capsys)
        assert err.startswith(f"{prog}: unrecognized arguments: ")
        assert err.endswith(f"(see {prog} --help)")


def test_the_two_exit_codes_agree() -> None:
    from rltops import cli, errors

    assert cli.COMMAND_LINE_EXIT == errors.COMMAND_LINE_EXIT == errors.CommandLineError.exit_code
    assert errors.UsageError.exit_code == errors.RltopsError.exit_code == 1


def test_unwritable_outputs_are_refused_before_learning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    afile = tmp_path / "afile"
    afile.write_text("x", encoding="utf-8")
    assert main([*LEARN, "--out", str(afile)]) == 1
    assert one_line(capsys) == f"--out {afile}: it is a file, not a folder"
    assert main([*LEARN, "--save", str(afile / "lib")]) == 1
    assert one_line(capsys).startswith(f"--save {afile / 'lib'}: cannot write there (")
    assert main(["experiment", "paper", "--runs", "1", "--out", str(afile)]) == 1
    assert one_line(capsys) == f"--out {afile}: it is a file, not a folder"
    with pytest.raises(UsageError, match="it is a folder, not a file"):
        writable_file(tmp_path, "--video")
    with pytest.raises(UsageError, match=r"film.gif: its folder .*afile: it is a file"):
        writable_file(afile / "film.gif", "--video")
    assert writable_folder(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"


def test_a_library_of_another_domain_is_refused_by_run_and_warned_by_learn(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lib = tmp_path / "lib"
    assert main([*LEARN, "--save", str(lib), "--no-eval"]) == 0
    capsys.readouterr()
    near = ["--start", "22,12"]  # two steps from room 4: two trials' modules walk it
    assert main(["run", ROOMS, "--goal", "room4", "--load", str(lib), *near]) == 0
    shown = capsys.readouterr().out.splitlines()[0]
    assert shown == f"{lib / 'run-000'}: 4 of 4 Q-module(s) match TOPs of five_rooms"
    assert main(["run", ROUTES, "--load", str(lib)]) == 1
    assert one_line(capsys) == (
        f"{lib / 'run-000'}: none of its Q-modules is for a TOP of two_routes in its world "
        "(saved for another domain?): there is nothing to run"
    )
    args = ["learn", ROUTES, "--runs", "1", "--trials", "2", "--jobs", "1", "--load", str(lib)]
    assert main([*args, "--no-eval"]) == 0
    warned = capsys.readouterr().err
    assert warned.startswith(f"WARNING: none of the Q-modules in {lib / 'run-000'} is for a TOP")


def test_learn_out_over_an_experiment_folder_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "experiment.toml").write_text("# an experiment's\n", encoding="utf-8")
    assert main([*LEARN, "--out", str(tmp_path)]) == 1
    assert one_line(capsys) == (
        f"--out {tmp_path} holds an experiment's or a sweep's results (experiment.toml); "
        "use another --out"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["experiment.toml"]


def test_a_sweep_is_sized_by_its_points_own_trials(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A point's `trials` wins over the base's, so the memory guard counts it (it counted the
    base's 800 and let a sweep of thousands of GB start)."""
    paper = ROOT / "experiments" / "paper.toml"
    sweep = tmp_path / "big.toml"
    sweep.write_text(
        f'name = "big"\nexperiment = "{paper}"\n[grid]\ntrials = [10, 50000000]\n',
        encoding="utf-8",
    )
    code = main(["sweep", str(sweep), "--out", str(tmp_path / "out")])
    assert code == 1
    message = one_line(capsys)
    assert message.startswith(
        "160 runs at 2 point(s), of up to 100,000,000 trials would hold about 4,096.0 GB"
    )
    assert not (tmp_path / "out").exists()
