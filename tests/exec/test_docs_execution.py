"""The Python examples of docs/execution.md and docs/experiments.md run as written."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow  # each example learns (experiments.md runs a whole experiment) in a child
@pytest.mark.parametrize("doc", ["execution.md", "experiments.md"])
def test_doc_examples_run(doc: str, tmp_path: Path) -> None:
    text = (ROOT / "docs" / doc).read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    # each example writes its out/ in tmp_path, reading the shipped domains (and experiments)
    # there: a library another version of the code saved under the checkout's out/ would be
    # refused as another study's
    for shipped in ("domains", "experiments"):
        (tmp_path / shipped).symlink_to(ROOT / shipped, target_is_directory=True)
    cwd = tmp_path
    for block in blocks:
        proc = subprocess.run(
            [sys.executable, "-c", block], cwd=cwd, capture_output=True, text=True, timeout=1200
        )
        assert proc.returncode == 0, proc.stderr


def test_experiment_file_keys_are_documented() -> None:
    from rltops.studies import experiment

    text = (ROOT / "docs" / "experiments.md").read_text(encoding="utf-8")
    for key in experiment._TOP_KEYS | experiment._CONFIG_KEYS | experiment._PHASE_KEYS:
        assert f"{key} =" in text or f"`{key}`" in text, key


def test_top_level_api(tmp_path: Path) -> None:
    """Each public name of ``rltops`` does its job through ``import rltops`` alone: load a
    domain (from a file and from text), plan its tree, learn two trials and save them, read the
    saved library back, and the errors are the package's own classes."""
    import importlib.metadata

    import numpy as np

    import rltops

    assert sorted(rltops.__all__) == [
        "Domain", "QLibrary", "RltopsError", "SourceError", "UsageError", "__version__",
        "build_tree", "learn", "learnt_costs", "load", "load_statistics", "loads", "plan",
    ]  # fmt: skip
    assert rltops.__version__ == importlib.metadata.version("rltops")
    path = ROOT / "domains" / "five_rooms.tops"
    domain = rltops.load(path)
    assert isinstance(domain, rltops.Domain)
    assert (domain.name, len(domain.tops), [g.name for g in domain.goals]) == (
        "five_rooms", 8, ["room4", "room3"]
    )  # fmt: skip
    assert rltops.loads(path.read_text(encoding="utf-8"), str(path)) == domain

    tree = rltops.build_tree(domain, "room4")
    assert tree.result.ok and len(list(tree.nodes())) == 5
    assert [tree.top(n).name for n in tree.nodes() if tree.top(n) is not None] == [
        "go24", "go02", "go12", "go32"
    ]  # fmt: skip

    result = rltops.learn(domain, "room4", trials=2, seed=0, save=tmp_path / "lib")
    assert (result.domain, result.goal, result.seed) == ("five_rooms", "room4", 0)
    assert result.steps.tolist() == [[5120, 666]] and result.capped == 0  # seed 0, pinned
    learnt = result.runs[0].library
    assert learnt is not None and learnt.names() == ("go02", "go12", "go32", "go24")
    saved = rltops.QLibrary.load(tmp_path / "lib" / "run-000")
    assert sorted(saved.names()) == sorted(learnt.names())  # saved in name order
    for name in learnt.names():
        assert np.array_equal(saved[name].q, learnt[name].q)

    with pytest.raises(rltops.SourceError) as bad:
        rltops.loads("domain d\ngoal g = nowhere\n", "bad.tops")
    assert isinstance(bad.value, rltops.RltopsError) and "bad.tops:2" in str(bad.value)
    with pytest.raises(rltops.UsageError, match="room9"):
        rltops.learn(domain, "room9", trials=1)
