"""``rltops plan``: golden output, formats, --from, --render, and one-line errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from rltops.cli import main

ROOT = Path(__file__).resolve().parents[2]
DOMAINS = ROOT / "domains"
GOLDENS = ROOT / "tests" / "goldens"
FIGURE_3 = (GOLDENS / "figure3_room4.txt").read_text(encoding="utf-8")
FIGURE_4 = (GOLDENS / "figure4_room3.txt").read_text(encoding="utf-8")
DOT_ROOM4 = (GOLDENS / "five_rooms_room4.dot").read_text(encoding="utf-8")

FIVE = str(DOMAINS / "five_rooms.tops")
BLOCKS = str(DOMAINS / "blocks.tops")


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(["plan", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_figure_3_and_4(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(capsys, FIVE, "--goal", "room4") == (0, FIGURE_3, "")
    assert run(capsys, FIVE, "--goal", "room3") == (0, FIGURE_4, "")


def test_from_prints_the_prescribed_tops(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(capsys, FIVE, "--goal", "room4", "--from", "room(0)") == (0, "go02\ngo24\n", "")
    assert run(capsys, FIVE, "--goal", "room3", "--from", "room(4)", "--mode", "lazy")[1] == (
        "go42\ngo23\n"
    )
    code, out, err = run(capsys, FIVE, "--goal", "room4", "--from", "room(4)")
    assert (code, out) == (0, "")
    assert "already holds" in err
    start = "ontable(a) and ontable(b) and ontable(c) and clear(a) and clear(b) and clear(c)"
    code, out, _ = run(capsys, BLOCKS, "--from", start + " and handempty")
    assert (code, out) == (0, "pickup(b)\nstack(b,c)\npickup(a)\nstack(a,b)\n")


def test_goal_defaults_to_the_only_one(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, BLOCKS, "--max-depth", "1")
    assert code == 0 and out.startswith("on(a,b) and on(b,c)\n")


def test_goal_errors(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, FIVE)
    assert (code, out) == (1, "")
    assert err == ("domain 'five_rooms' has several goals; choose one with --goal: room4, room3\n")
    code, _, err = run(capsys, FIVE, "--goal", "room9")
    assert code == 1 and "no goal 'room9' (goals: room4, room3)" in err


def test_lazy_mode_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(capsys, FIVE, "--goal", "room4", "--mode", "lazy") == (0, "room(4)\n", "")


def test_dot_format(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(capsys, FIVE, "--goal", "room4", "--format", "dot") == (0, DOT_ROOM4, "")
    _, out, _ = run(capsys, FIVE, "--goal", "room4", "--format", "dot", "--from", "room(3)")
    assert 'n4 [label="room(3)", style="rounded,filled,bold"' in out


def test_json_format(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, FIVE, "--goal", "room4", "--format", "json", "--from", "room(1)")
    doc = json.loads(out)
    assert code == 0
    assert doc["status"] == "solved" and doc["goal"] == "room4"
    assert doc["plan"] == ["go12", "go24"] and doc["active"] == 3
    assert doc["nodes"][1] == {
        "id": 1,
        "depth": 1,
        "cost": 1,
        "condition": ["room(2)"],
        "parent": 0,
        "top": "go24",
    }
    assert set(doc["stats"]) == {"nodes", "edges", "depth", "expansions", "explored", "seconds"}


def test_render_dot_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "sub" / "t.dot"
    code, stdout, _ = run(capsys, FIVE, "--goal", "room4", "--render", str(out))
    assert (code, stdout) == (0, FIGURE_3)
    assert out.read_text(encoding="utf-8") == DOT_ROOM4


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz dot is not installed")
def test_render_svg(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "t.svg"
    assert run(capsys, FIVE, "--goal", "room3", "--render", str(out))[0] == 0
    svg = out.read_text(encoding="utf-8")
    assert "<svg" in svg and "go42" in svg


def test_render_bad_suffix(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, err = run(capsys, FIVE, "--goal", "room4", "--render", str(tmp_path / "t.gif"))
    assert (code, out) == (2, "")  # a malformed command line: argparse's usage code
    assert "use a .dot, .svg, .png or .pdf" in err


def test_unreachable_is_an_error(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    f = tmp_path / "d.tops"
    f.write_text(
        "domain d\ntype Room = {0, 1, 2}\npredicate room(r: Room) exclusive\npredicate key\n"
        "top go01 pre room(0) post room(1)\n"
        "goal far = room(2)\ngoal keyed = room(1) and key\n",
        encoding="utf-8",
    )
    assert run(capsys, str(f), "--goal", "far") == (
        1,
        "",
        "goal far (room(2)) is unreachable: no TOP achieves room(2)\n",
    )
    code, _, err = run(capsys, str(f), "--goal", "keyed", "--from", "room(0)")
    assert code == 1
    assert err == "goal keyed (key and room(1)) is unreachable from room(0): no TOP achieves key\n"


def test_limits(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, BLOCKS, "--max-nodes", "3")
    assert code == 0 and out.count("\n") == 3
    assert err.startswith("rltops: warning: the tree is incomplete")
    code, _, err = run(capsys, FIVE, "--goal", "room4", "--max-depth", "1", "--from", "room(0)")
    assert code == 1 and "stopped at max_depth=1" in err
    with pytest.raises(SystemExit):
        main(["plan", FIVE, "--max-nodes", "0"])


def test_bad_from(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, FIVE, "--goal", "room4", "--from", "room(0) and room(1)")
    assert (code, out) == (1, "")
    assert "room(0)" in err and "Traceback" not in err


def test_missing_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = run(capsys, str(tmp_path / "none.tops"), "--goal", "g")
    assert code == 1 and "cannot read" in err
