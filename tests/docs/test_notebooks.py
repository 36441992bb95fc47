"""The tutorial notebooks (``docs/notebooks/*.py``, jupytext's percent format) run top to bottom
in a fresh kernel: a cell that raises fails the test (a cell's time is capped only against a
hang: no test depends on the clock)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted((ROOT / "docs" / "notebooks").glob("*.py"))
CELL_SECONDS = 1200
"""A cell's cap against a hang, ten times and more a loaded machine's slowest cell (a first
compiled run compiles the kernel: a minute under load)."""
COMPILING = "rltops: compiling the learning kernel"
"""The one line a first compiled run writes on stderr (a cold numba cache): not a failure."""


def test_the_four_tutorials_are_there() -> None:
    assert [p.stem for p in NOTEBOOKS] == ["five_rooms", "gymnasium", "own_domain", "pddl"]


@pytest.mark.slow  # each notebook learns for a few seconds in its own kernel
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path: Path, tmp_path: Path) -> None:
    jupytext = pytest.importorskip("jupytext", reason="the docs extra: pip install -e '.[docs]'")
    nbclient = pytest.importorskip("nbclient", reason="the docs extra: pip install -e '.[docs]'")
    notebook = jupytext.read(path)
    client = nbclient.NotebookClient(
        notebook,
        timeout=CELL_SECONDS,
        kernel_name="python3",
        resources={"metadata": {"path": str(tmp_path)}},  # runs outside the checkout
    )
    client.execute()  # raises CellExecutionError, naming the cell, when one fails
    outputs = [out for cell in notebook.cells if cell.cell_type == "code" for out in cell.outputs]
    pictures = [o for o in outputs if {"image/png", "image/svg+xml"} & set(o.get("data", {}))]
    assert pictures, f"{path.name} shows no picture"
    stderr = [
        line
        for o in outputs
        if o.output_type == "stream" and o.name == "stderr"
        for line in o.text.splitlines()
        if line.strip() and not line.startswith(COMPILING)
    ]
    assert not stderr, f"{path.name} wrote to stderr: {stderr}"
