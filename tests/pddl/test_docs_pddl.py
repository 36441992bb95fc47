"""docs/pddl.md stays true: its example runs, its conversion is current, its table is complete."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from rltops.cli import main
from rltops.lang.pddl import IGNORED_REQUIREMENTS, SUPPORTED_REQUIREMENTS, UNSUPPORTED_REQUIREMENTS

from .helpers import ROOT, fixture_paths

DOC = (ROOT / "docs" / "pddl.md").read_text(encoding="utf-8")


def test_python_examples_run() -> None:
    code = "\n".join(re.findall(r"^```python\n(.*?)^```", DOC, re.M | re.S))
    assert "load_pddl" in code
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, timeout=1200)


def test_the_conversion_shown_is_current(capsys: pytest.CaptureFixture[str]) -> None:
    d, p = fixture_paths("blocks", "blocks-3")
    assert main(["convert", str(d), str(p)]) == 0
    out = capsys.readouterr().out
    assert f"```\n{out}```" in DOC


def test_the_plan_shown_is_current(capsys: pytest.CaptureFixture[str]) -> None:
    d, p = fixture_paths("blocks", "blocks-3")
    assert main(["plan", str(d), str(p)]) == 0
    lines = capsys.readouterr().out.split("\n")
    shown = DOC.split("```\n(unstack c a)\n", 1)[1].split("```", 1)[0].split("\n")
    assert ["(unstack c a)", *shown[:7]] == lines[:8]


def test_every_requirement_is_in_the_subset_table() -> None:
    table = DOC.split("## The supported subset", 1)[1].split("## ", 1)[0]
    for flag in SUPPORTED_REQUIREMENTS | IGNORED_REQUIREMENTS | UNSUPPORTED_REQUIREMENTS:
        assert f"`{flag}`" in table, flag
