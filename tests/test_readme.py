"""Every ```python block of README.md runs, as written, from the repository root."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
FENCE = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.M | re.S)


def python_blocks() -> list[tuple[int, str]]:
    """(line number, code) of every ```python block."""
    if not README.exists():
        return []
    text = README.read_text(encoding="utf-8")
    return [(text.count("\n", 0, m.start()) + 1, m.group(1)) for m in FENCE.finditer(text)]


BLOCKS = python_blocks()


@pytest.mark.slow  # each block in a fresh interpreter; the quick start learns
@pytest.mark.skipif(not BLOCKS, reason="README.md has no ```python blocks yet")
@pytest.mark.parametrize(("line", "code"), BLOCKS, ids=[f"line{n}" for n, _ in BLOCKS] or None)
def test_readme_block_runs(line: int, code: str) -> None:
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, (
        f"README.md block at line {line} failed:\n{result.stdout}\n{result.stderr}"
    )
