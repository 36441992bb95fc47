"""The one settings table: ExecutorConfig, the CLI, files, sweeps and the docs read it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from rltops.cli import main
from rltops.exec import ExecutorConfig
from rltops.exec.settings import (
    LEARNING,
    PAPER_BETA,
    PAPER_EPSILON,
    PAPER_GAMMA,
    SETTINGS,
    STUDY,
    SettingError,
    setting,
    table_markdown,
)
from rltops.learning.qmodule import DEFAULT_BETA, DEFAULT_EPSILON, DEFAULT_GAMMA

ROOT = Path(__file__).resolve().parents[2]


def test_executor_config_fields_are_the_learning_settings() -> None:
    fields = dataclasses.fields(ExecutorConfig)
    assert sorted(f.name for f in fields) == sorted(s.name for s in LEARNING)
    made = ExecutorConfig()
    for s in LEARNING:
        assert getattr(made, s.name) == s.default, s.name


def test_the_papers_constants_agree_with_the_learners() -> None:
    assert (PAPER_BETA, PAPER_GAMMA, PAPER_EPSILON) == (
        DEFAULT_BETA,
        DEFAULT_GAMMA,
        DEFAULT_EPSILON,
    )


def test_names_flags_and_keys_are_unique() -> None:
    for attr in ("name", "flag", "key"):
        values = [getattr(s, attr) for s in SETTINGS]
        assert len(values) == len(set(values)), attr
    assert {s.scope for s in STUDY} == {"study"}
    assert {s.scope for s in LEARNING} == {"learning"}


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("beta", 0.0, "beta must be a number in (0, 1], got 0.0"),
        ("beta", 1.5, "beta must be a number in (0, 1], got 1.5"),
        ("gamma", True, "gamma must be a number in [0, 1], got True"),
        ("epsilon", float("nan"), "epsilon must be a number in [0, 1], got nan"),
        ("step_cap", 0, "step_cap must be a whole number in [1, 2,147,483,647], got 0"),
        ("step_cap", 2.5, "step_cap must be a whole number in [1, 2,147,483,647], got 2.5"),
        ("initial_q", float("inf"), "initial_q must be a number (finite), got inf"),
        ("trq", "false", "trq must be true or false (no quotes), got 'false'"),
        ("mode", "eager", "mode must be one of lazy, universal, got 'eager'"),
        ("seed", -1, "seed must be a whole number ≥ 0, got -1"),
        ("params", {"lam": "x"}, "params.lam must be a finite number or true/false, got 'x'"),
    ],
)
def test_one_validator_one_style(name: str, value: object, message: str) -> None:
    with pytest.raises(SettingError) as err:
        setting(name).check(value)
    assert str(err.value) == message


def test_values_are_converted_and_bounds_included() -> None:
    assert setting("step_cap").check(3.0) == 3
    assert isinstance(setting("beta").check(1), float)
    assert setting("beta").check(1.0) == 1.0
    assert setting("gamma").check(0.0) == 0.0
    with pytest.raises(SettingError, match="unknown setting 'betta'"):
        setting("betta")


def test_executor_config_checks_through_the_table() -> None:
    with pytest.raises(SettingError, match="initial_q must be a number"):
        ExecutorConfig(initial_q=float("nan"))
    with pytest.raises(SettingError, match="epsilon must be a number in"):
        ExecutorConfig(epsilon=-0.1)


def test_docs_table_is_the_code_table() -> None:
    text = (ROOT / "docs" / "settings.md").read_text(encoding="utf-8")
    start = "<!-- table: rltops settings --markdown -->\n"
    block = text[text.index(start) + len(start) : text.index("<!-- end of table -->")]
    assert block == table_markdown(), "run rltops settings --markdown and paste it"


def test_settings_command_lists_every_setting(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["settings"]) == 0
    out = capsys.readouterr().out
    for s in SETTINGS:
        assert f"{s.key}  ({s.flag}" in out or f"{s.key}  (--param" in out, s.name
    assert main(["settings", "--markdown"]) == 0
    assert capsys.readouterr().out == table_markdown()


def test_every_setting_is_a_flag_of_learn_experiment_and_sweep() -> None:
    import argparse

    from rltops.cli import build_parser

    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for command in ("learn", "experiment", "sweep"):
        flags = {o for a in commands.choices[command]._actions for o in a.option_strings}
        missing = [s.flag for s in SETTINGS if s.flag not in flags]
        assert missing == [], command


def test_learn_reads_the_param_flag(capsys: pytest.CaptureFixture[str]) -> None:
    """``--param`` reaches the config (its dest is the setting's name): a bad one is refused."""
    rooms = str(ROOT / "domains" / "five_rooms.tops")
    code = main(["learn", rooms, "--goal", "room4", "--runs", "1", "--param", "lamda=1"])
    assert code == 2  # a malformed command line: argparse's usage code
    assert "no parameter lamda" in capsys.readouterr().err


def test_the_learner_choices_are_the_registered_learners() -> None:
    """``--learner``'s choices (the settings table's) are the learners ``learning`` registers,
    in the same order, then the neural engine's (``dqn``: networks, not a table's rule): a new
    learner is one class there and one enum member here."""
    from rltops.exec.settings import NEURAL_LEARNERS
    from rltops.learning.learners import LEARNERS

    assert setting("learner").choices == (*LEARNERS, *sorted(NEURAL_LEARNERS))
