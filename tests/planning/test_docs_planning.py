"""The ```python blocks of docs/planning.md run, in order, from the repository root."""

from __future__ import annotations

import re
import subprocess
import sys

from .conftest import ROOT

DOC = ROOT / "docs" / "planning.md"


def test_planning_doc_examples_run() -> None:
    text = DOC.read_text(encoding="utf-8")
    code = "\n".join(re.findall(r"^```python\n(.*?)^```", text, re.M | re.S))
    assert "build_tree" in code
    subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, check=True, timeout=1200, capture_output=True
    )


def test_planning_doc_cli_example_is_current() -> None:
    text = DOC.read_text(encoding="utf-8")
    shown = text.split("$ rltops plan domains/five_rooms.tops --goal room4\n", 1)[1].split("```")[0]
    out = subprocess.run(
        [sys.executable, "-m", "rltops", "plan", "domains/five_rooms.tops", "--goal", "room4"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,  # a cap against a hang only, ≥ 10 × a loaded run (cold compile included): not a clock
    ).stdout
    assert out == shown
