"""The Python examples of docs/gymnasium.md run as written, from the repository root."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("gymnasium")

ROOT = Path(__file__).resolve().parents[2]
BLOCKS = re.findall(
    r"```python\n(.*?)```", (ROOT / "docs" / "gymnasium.md").read_text(encoding="utf-8"), re.S
)


def test_the_doc_has_examples_of_both_directions() -> None:
    assert len(BLOCKS) == 3
    assert any('environment gymnasium(id = "FrozenLake-v1"' in b for b in BLOCKS)
    assert any("TopEnv(" in b and "use_policy(" in b for b in BLOCKS)


@pytest.mark.slow  # each example learns in a fresh interpreter
@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_gymnasium_doc_example_runs(index: int) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", BLOCKS[index]],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=1200,  # a cap against a hang only, ≥ 10 × a loaded run (cold compile included): not a clock
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip()
