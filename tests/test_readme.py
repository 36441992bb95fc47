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
        timeout=1200,  # a cap against a hang only, ≥ 10 × a loaded run (cold compile included): not a clock
    )
    assert result.returncode == 0, (
        f"README.md block at line {line} failed:\n{result.stdout}\n{result.stderr}"
    )


def test_the_install_table_names_every_extra() -> None:
    """README's "Installing less" table has a row for the core and for every extra of
    pyproject.toml (sizes: benchmarks/install_sizes.py), and the two commands stay first."""
    import tomllib

    text = README.read_text(encoding="utf-8")
    section = text.split("## Installing less", 1)[1].split("\n## ", 1)[0]
    assert "pip install rltops " in section and "| `rltops` |" in section
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    missing = [e for e in project["optional-dependencies"] if f"`[{e}]`" not in section]
    assert not missing, f"README's install table lacks {missing}"
    assert text.index("bash dev.sh demo") < text.index("## Installing less")
    assert "bash dev.sh test" in text.split("## Installing less", 1)[0]
