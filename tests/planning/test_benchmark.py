"""The 10,000-room grid of benchmarks/planner.py plans whole and right (its time is the
benchmark's to measure: docs/planning.md has the figures).
"""

from __future__ import annotations

import importlib.util

import pytest

from rltops.planning import Status, build_tree

from .conftest import ROOT


@pytest.mark.slow
def test_grid_10000_universal_tree() -> None:
    spec = importlib.util.spec_from_file_location(
        "planner_bench", ROOT / "benchmarks" / "planner.py"
    )
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    domain = bench.grid(10_000)
    tree = build_tree(domain, "home")  # its time is benchmarks/planner.py's to measure
    assert tree.result.status is Status.SOLVED
    assert len(tree) == 10_000
    # the far corner is 99 + 99 moves from room 0
    assert tree.result.stats.depth == 198
