"""Pictures: DOT text (golden), highlighting, Graphviz rendering and its error messages."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

import rltops
from rltops.errors import RltopsError, UsageError
from rltops.model import Atom, Domain
from rltops.planning import build_tree
from rltops.render import Picture, render_bytes, render_text, save, to_dot

HAS_DOT = shutil.which("dot") is not None
GOLDENS = Path(__file__).resolve().parents[1] / "goldens"
DOT_ROOM4 = (GOLDENS / "five_rooms_room4.dot").read_text(encoding="utf-8")


def test_dot_golden(five_rooms: Domain) -> None:
    assert to_dot(build_tree(five_rooms, "room4")) == DOT_ROOM4


def test_dot_highlight_path(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4")
    node = tree.active(frozenset({Atom("room", ("1",))})).node
    assert node == 3
    text = to_dot(tree, highlight=node, title="from room(1)")
    assert 'label="from room(1)", labelloc=t' in text
    assert 'n3 [label="room(1)", style="rounded,filled,bold", fillcolor="#ffe08a"' in text
    assert 'n3 -> n1 [label="go12", color="#c0392b"' in text
    assert 'n1 -> n0 [label="go24", color="#c0392b"' in text
    assert 'n2 -> n1 [label="go02"];' in text
    with pytest.raises(UsageError, match="not in the tree"):
        to_dot(tree, highlight=99)


def test_dot_multi_literal_labels_and_escaping(blocks: Domain) -> None:
    text = to_dot(build_tree(blocks, "tower", max_nodes=2))
    assert 'n0 [label="on(a,b)\\non(b,c)", peripheries=2];' in text
    assert 'n1 -> n0 [label="stack(a,b)"];' in text


def test_text_highlight(five_rooms: Domain) -> None:
    tree = build_tree(five_rooms, "room4")
    assert render_text(tree, highlight=3) == (
        "room(4)  ◀\n"
        "└── go24 ← room(2)  ◀\n"
        "    ├── go02 ← room(0)\n"
        "    ├── go12 ← room(1)  ◀ active\n"
        "    └── go32 ← room(3)\n"
    )


@pytest.mark.slow
def test_text_deep_chain_needs_no_recursion() -> None:
    n = 3000
    rooms = ", ".join(str(i) for i in range(n + 1))
    tops = "".join(f"top go{i + 1}_{i} pre room({i + 1}) post room({i})\n" for i in range(n))
    d = rltops.loads(
        f"domain chain\ntype Room = {{{rooms}}}\npredicate room(r: Room) exclusive\n"
        f"{tops}goal home = room(0)\n"
    )
    text = render_text(build_tree(d, "home"))
    assert text.count("\n") == n + 1


@pytest.mark.skipif(not HAS_DOT, reason="Graphviz dot is not installed")
def test_svg_render(five_rooms: Domain, tmp_path: Path) -> None:
    tree = build_tree(five_rooms, "room4")
    svg = render_bytes(to_dot(tree), "svg").decode("utf-8")
    assert "<svg" in svg and "go24" in svg and "room(4)" in svg
    out = tmp_path / "tree.svg"
    save(tree, out, highlight=3)
    assert out.read_text(encoding="utf-8").lstrip().startswith("<?xml")
    png = tmp_path / "tree.png"
    save(tree, png)
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_repr_svg(five_rooms: Domain, monkeypatch: pytest.MonkeyPatch) -> None:
    # the planner does not render: Jupyter's SVG comes from render's Picture wrapper
    tree = build_tree(five_rooms, "room4")
    picture = Picture(tree)
    assert not hasattr(tree, "_repr_svg_")
    assert repr(picture) == repr(tree)
    if HAS_DOT:
        svg = picture._repr_svg_()
        assert svg is not None and "<svg" in svg and "go24" in svg
        highlighted = Picture(tree, highlight=3)._repr_svg_()
        assert highlighted is not None and "#ffe08a" in highlighted
    monkeypatch.setenv("PATH", "")
    assert picture._repr_svg_() is None


def test_save_dot_needs_no_graphviz(five_rooms: Domain, tmp_path: Path) -> None:
    out = tmp_path / "t.dot"
    save(build_tree(five_rooms, "room4"), out)
    assert out.read_text(encoding="utf-8") == DOT_ROOM4
    with pytest.raises(UsageError, match=r"\.dot, \.svg, \.png or \.pdf"):
        save(build_tree(five_rooms, "room4"), tmp_path / "t.gif")


def test_missing_graphviz_package(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "graphviz", None)
    with pytest.raises(RltopsError) as info:
        render_bytes("digraph {}", "svg")
    message = str(info.value)
    assert message == "rendering SVG needs the graphviz Python package: pip install graphviz"
    assert "\n" not in message


def test_missing_dot_program(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("graphviz")
    monkeypatch.setenv("PATH", "")
    with pytest.raises(RltopsError) as info:
        render_bytes("digraph {}", "png")
    assert "apt-get install graphviz" in str(info.value)
    assert "\n" not in str(info.value)


def test_unknown_format() -> None:
    with pytest.raises(UsageError):
        render_bytes("digraph {}", "gif")
    assert render_bytes("digraph {}", "dot") == b"digraph {}"


def test_planning_does_not_import_render() -> None:
    import subprocess

    code = (
        "import sys, rltops.planning\n"
        "bad = sorted(m for m in sys.modules if m.startswith(('rltops.render', 'graphviz')))\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=600)
