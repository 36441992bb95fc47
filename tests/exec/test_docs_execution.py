"""The Python examples of docs/execution.md and docs/experiments.md run as written."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("doc", ["execution.md", "experiments.md"])
def test_doc_examples_run(doc: str, tmp_path: Path) -> None:
    text = (ROOT / "docs" / doc).read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    cwd = ROOT if doc == "execution.md" else tmp_path  # experiments.md writes out/small
    for block in blocks:
        proc = subprocess.run(
            [sys.executable, "-c", block], cwd=cwd, capture_output=True, text=True, timeout=120
        )
        assert proc.returncode == 0, proc.stderr


def test_experiment_file_keys_are_documented() -> None:
    from rltops.studies import experiment

    text = (ROOT / "docs" / "experiments.md").read_text(encoding="utf-8")
    for key in experiment._TOP_KEYS | experiment._CONFIG_KEYS | experiment._PHASE_KEYS:
        assert f"{key} =" in text or f"`{key}`" in text, key


def test_top_level_api() -> None:
    import rltops

    assert rltops.learn.__name__ == "learn"
    assert rltops.QLibrary.__name__ == "QLibrary"
