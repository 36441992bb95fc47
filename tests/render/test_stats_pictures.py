"""TR-tree pictures with execution statistics: labels, line widths and colours by success."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import rltops
from rltops.learning.top_stats import StatisticsTable, TopStatistics
from rltops.planning import build_tree
from rltops.render import render_text, save, to_dot
from rltops.render.stats import UNSEEN_COLOR, penwidth, stats_text, success_color

ROOT = Path(__file__).resolve().parents[2]
HAS_DOT = shutil.which("dot") is not None

STATS = StatisticsTable(
    {
        "go01": TopStatistics(attempts=4, successes=1, failures=3, durations={6: 1}, steps=20),
        "go13": TopStatistics(attempts=3, interrupted=3, steps=9),
    }
)


def test_the_scale_golden() -> None:
    assert success_color(0.0) == "#c0392b"
    assert success_color(1.0) == "#1e8449"
    assert success_color(0.5) == "#6f5e3a"
    assert success_color(None) == UNSEEN_COLOR
    assert (penwidth(None), penwidth(0.0), penwidth(0.5), penwidth(1.0)) == (1.0, 1.0, 2.5, 4.0)
    assert stats_text(None) == "not seen"
    assert stats_text(STATS["go01"]) == "25% of 4, 6.0 steps"
    assert stats_text(STATS["go13"]) == "0 of 3 decided, no success"


def test_dot_edges_carry_the_statistics() -> None:
    tree = build_tree(rltops.load(ROOT / "domains" / "two_routes.tops"), "room3")
    text = to_dot(tree, stats=STATS)
    assert 'n3 -> n1 [label="go01\\n25% of 4, 6.0 steps", color="#984c32", penwidth=1.75];' in text
    assert (
        'n1 -> n0 [label="go13\\n0 of 3 decided, no success", color="#7f8c8d", penwidth=1.00];'
        in text
    )
    assert (
        'n2 -> n0 [label="go23\\nnot seen", color="#7f8c8d", penwidth=1.00, style=dashed];' in text
    )
    assert to_dot(tree) == to_dot(tree, stats=None)  # no statistics: the picture as before
    assert "[" not in render_text(tree)
    assert "go01 ← room(0)  [25% of 4, 6.0 steps]" in render_text(tree, stats=STATS)
    lit = to_dot(tree, stats=STATS, highlight=3)  # the active path stays red
    assert (
        'n3 -> n1 [label="go01\\n25% of 4, 6.0 steps", color="#c0392b", penwidth=1.75, fontcolor="#c0392b"];'
        in lit
    )


@pytest.mark.skipif(not HAS_DOT, reason="needs Graphviz's dot program")
def test_svg_with_statistics(tmp_path: Path) -> None:
    pytest.importorskip("graphviz")
    tree = build_tree(rltops.load(ROOT / "domains" / "two_routes.tops"), "room3")
    save(tree, tmp_path / "tree.svg", stats=STATS)
    svg = (tmp_path / "tree.svg").read_text(encoding="utf-8")
    assert "25% of 4, 6.0 steps" in svg and "stroke-dasharray" in svg
