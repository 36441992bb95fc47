"""``rltops check`` and ``rltops fmt`` on the command line."""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from rltops.cli import main

ROOT = Path(__file__).resolve().parents[2]
DOMAINS = ROOT / "domains"

SUMMARIES = {
    "blocks.tops": "domain blocks: 1 type, 5 predicates, 18 ground TOPs, 1 goal",
    "five_rooms.tops": "domain five_rooms: 1 type, 1 predicate, 8 ground TOPs, 2 goals",
    "five_rooms_param.tops": (
        "domain five_rooms_param: 1 type, 2 predicates, 8 ground TOPs, 1 goal"
    ),
    "taxi.tops": "domain taxi: 1 type, 5 predicates, 12 ground TOPs, 1 goal",
    "partition_hall.tops": "domain partition_hall: 1 type, 1 predicate, 4 ground TOPs, 2 goals",
    "two_routes.tops": "domain two_routes: 1 type, 1 predicate, 4 ground TOPs, 1 goal",
    "five_rooms_shape.tops": (
        "domain five_rooms_shape: 1 type, 1 predicate, 8 ground TOPs, 2 goals"
    ),
    "five_rooms_view.tops": ("domain five_rooms_view: 1 type, 1 predicate, 8 ground TOPs, 2 goals"),
    "hexapod.tops": "domain hexapod: 1 type, 6 predicates, 4 ground TOPs, 1 goal",
    "hexapod_continuous.tops": (
        "domain hexapod_continuous: 1 type, 6 predicates, 4 ground TOPs, 1 goal"
    ),
    "mountain_car.tops": "domain mountain_car: 0 types, 3 predicates, 3 ground TOPs, 1 goal",
    "mountain_car_gym.tops": (
        "domain mountain_car_gym: 0 types, 3 predicates, 3 ground TOPs, 1 goal"
    ),
    "hexapod_two_beacons.tops": (
        "domain hexapod_two_beacons: 1 type, 6 predicates, 7 ground TOPs, 2 goals"
    ),
    "hexapod_two_beacons_continuous.tops": (
        "domain hexapod_two_beacons_continuous: 1 type, 6 predicates, 7 ground TOPs, 2 goals"
    ),
    "hexapod_two_beacons_sees.tops": (
        "domain hexapod_two_beacons_sees: 1 type, 6 predicates, 7 ground TOPs, 2 goals"
    ),
    "hexapod_walk.tops": "domain hexapod_walk: 0 types, 2 predicates, 2 ground TOPs, 1 goal",
    "lantern.tops": "domain lantern: 1 type, 2 predicates, 10 ground TOPs, 1 goal",
    "lantern_fixed.tops": "domain lantern_fixed: 1 type, 2 predicates, 10 ground TOPs, 1 goal",
    "minigrid.tops": "domain minigrid: 3 types, 13 predicates, 961 ground TOPs, 2 goals",
    "parcel.tops": "domain parcel: 3 types, 13 predicates, 961 ground TOPs, 0 goals",
    "doorkey_tabular.tops": (
        "domain doorkey_tabular: 3 types, 13 predicates, 961 ground TOPs, 1 goal"
    ),
}

UNFORMATTED = """\
# a comment that stays
domain   messy
type Room={0,1}
predicate room( r : Room )   exclusive


top go01   pre room(0)
   post room(1)
top go10 pre room(1) post room(0)
goal there=room(1)   # trailing comment
"""

FORMATTED = """\
# a comment that stays
domain messy
type Room = {0, 1}
predicate room(r: Room) exclusive

top go01  pre room(0)  post room(1)
top go10  pre room(1)  post room(0)
# trailing comment
goal there = room(1)
"""


@pytest.fixture
def in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    return tmp_path


# -- check ------------------------------------------------------------------


def test_check_prints_one_summary_line_per_file(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(ROOT)
    files = [f"domains/{name}" for name in sorted(SUMMARIES)]
    assert main(["check", *files]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert out.splitlines() == [f"{f}: ok — {SUMMARIES[Path(f).name]}" for f in files]


def test_check_covers_every_shipped_domain() -> None:
    assert {p.name for p in DOMAINS.glob("*.tops")} == set(SUMMARIES)


def test_check_exits_1_when_any_file_is_broken(
    in_tmp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shutil.copy(DOMAINS / "blocks.tops", "good.tops")
    Path("bad.tops").write_text("domain bad\ntype T = {a, a}\n", encoding="utf-8")
    assert main(["check", "bad.tops", "good.tops"]) == 1
    out, err = capsys.readouterr()
    assert out == f"good.tops: ok — {SUMMARIES['blocks.tops']}\n"
    assert err == (
        "bad.tops:2:14: error: type 'T' lists constant 'a' twice\ntype T = {a, a}\n             ^\n"
    )


@pytest.mark.parametrize("command", ["check", "fmt", "fmt --check"])
def test_missing_file_is_a_one_line_error(
    command: str, in_tmp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*command.split(), "nothing.tops"]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    assert err == "cannot read nothing.tops: No such file or directory\n"


@pytest.mark.parametrize("command", ["check", "fmt"])
def test_a_folder_is_a_one_line_error(
    command: str, in_tmp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    Path("folder.tops").mkdir()
    assert main([command, "folder.tops"]) == 1
    assert capsys.readouterr().err == "cannot read folder.tops: Is a directory\n"


@pytest.mark.parametrize("command", ["check", "fmt"])
def test_a_binary_file_is_a_one_line_error(
    command: str, in_tmp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    Path("binary.tops").write_bytes(b"domain \xff\xfe\n")
    assert main([command, "binary.tops"]) == 1
    err = capsys.readouterr().err
    assert err == "cannot read binary.tops: not UTF-8 text (invalid start byte)\n"


@pytest.mark.skipif(
    sys.platform == "win32" or os.geteuid() == 0, reason="root reads files whatever their mode"
)
@pytest.mark.parametrize("command", ["check", "fmt"])
def test_an_unreadable_file_is_a_one_line_error(
    command: str, in_tmp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shutil.copy(DOMAINS / "blocks.tops", "locked.tops")
    os.chmod("locked.tops", 0)
    try:
        assert main([command, "locked.tops"]) == 1
    finally:
        os.chmod("locked.tops", 0o644)
    assert capsys.readouterr().err == "cannot read locked.tops: Permission denied\n"


def test_python_m_rltops_check_exits_1_without_a_traceback(in_tmp: Path) -> None:
    Path("broken.tops").write_text("domain d\ntop t pre x\n", encoding="utf-8")
    result = subprocess.run(
        [sys.executable, "-m", "rltops", "check", "broken.tops"],
        capture_output=True,
        text=True,
        timeout=600,  # a cap against a hang only, ≥ 10 × a loaded run (cold compile included): not a clock
    )
    assert result.returncode == 1
    assert result.stdout == ""
    assert result.stderr == (
        "broken.tops:2:12: error: unexpected end of file: expected `post` after the pre-image\n"
        "top t pre x\n"
        "           ^\n"
    )


# -- fmt --------------------------------------------------------------------


def test_fmt_leaves_a_formatted_file_alone(
    in_tmp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for src in sorted(DOMAINS.glob("*.tops")):
        shutil.copy(src, src.name)
        before = os.stat(src.name)
        assert main(["fmt", src.name]) == 0
        after = os.stat(src.name)
        assert (after.st_ino, after.st_mtime_ns) == (before.st_ino, before.st_mtime_ns)
        assert Path(src.name).read_bytes() == src.read_bytes()
    assert capsys.readouterr() == ("", "")


def test_fmt_rewrites_an_unformatted_file(in_tmp: Path, capsys: pytest.CaptureFixture[str]) -> None:
    Path("messy.tops").write_text(UNFORMATTED, encoding="utf-8")
    assert main(["fmt", "messy.tops"]) == 0
    assert capsys.readouterr() == ("messy.tops: formatted\n", "")
    assert Path("messy.tops").read_text(encoding="utf-8") == FORMATTED
    assert sorted(os.listdir(".")) == ["messy.tops"]  # no temporary file left behind
    assert main(["fmt", "--check", "messy.tops"]) == 0


def test_fmt_rewrites_a_copy_of_a_shipped_domain_back_to_it(in_tmp: Path) -> None:
    source = (DOMAINS / "blocks.tops").read_text(encoding="utf-8")
    Path("blocks.tops").write_text(source.replace("    ", "  ").replace(", ", ","), "utf-8")
    assert main(["fmt", "blocks.tops"]) == 0
    assert Path("blocks.tops").read_text(encoding="utf-8") == source


def test_fmt_replaces_the_file_atomically(in_tmp: Path) -> None:
    """The new text is renamed over the old file: never a half-written file."""
    Path("messy.tops").write_text(UNFORMATTED, encoding="utf-8")
    with open("messy.tops", encoding="utf-8") as before:
        inode = os.fstat(before.fileno()).st_ino
        assert main(["fmt", "messy.tops"]) == 0
        assert before.read() == UNFORMATTED  # an open reader still sees the old file whole
    assert os.stat("messy.tops").st_ino != inode


def test_fmt_keeps_the_file_mode(in_tmp: Path) -> None:
    Path("messy.tops").write_text(UNFORMATTED, encoding="utf-8")
    os.chmod("messy.tops", 0o644)
    assert main(["fmt", "messy.tops"]) == 0
    assert stat.S_IMODE(os.stat("messy.tops").st_mode) == 0o644


def test_fmt_check_exits_1_on_a_difference_and_changes_nothing(
    in_tmp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    Path("messy.tops").write_text(UNFORMATTED, encoding="utf-8")
    shutil.copy(DOMAINS / "five_rooms.tops", "good.tops")
    assert main(["fmt", "--check", "good.tops", "messy.tops"]) == 1
    assert capsys.readouterr() == ("", "messy.tops: not formatted\n")
    assert Path("messy.tops").read_text(encoding="utf-8") == UNFORMATTED


def test_fmt_check_exits_0_when_everything_is_formatted(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["fmt", "--check", *map(str, sorted(DOMAINS.glob("*.tops")))]) == 0
    assert capsys.readouterr() == ("", "")


def test_fmt_check_diff_prints_a_unified_diff(
    in_tmp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    Path("messy.tops").write_text(UNFORMATTED, encoding="utf-8")
    assert main(["fmt", "--check", "--diff", "messy.tops"]) == 1
    out, err = capsys.readouterr()
    assert err == "messy.tops: not formatted\n"
    assert out.startswith("--- messy.tops\n+++ messy.tops (formatted)\n")
    assert "\n-domain   messy\n" in out
    assert "\n+domain messy\n" in out


def test_fmt_refuses_a_file_with_errors_and_leaves_it(
    in_tmp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = "domain d\ntype T = {a b}\n"
    Path("bad.tops").write_text(text, encoding="utf-8")
    assert main(["fmt", "bad.tops"]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith("bad.tops:2:13: error: expected `,` or `}` in the type's list")
    assert Path("bad.tops").read_text(encoding="utf-8") == text


def test_fmt_only_needs_syntax_not_meaning(
    in_tmp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A file that parses but does not resolve (unknown type) can still be formatted."""
    Path("draft.tops").write_text("domain d\npredicate p(x:Nowhere)\n", encoding="utf-8")
    assert main(["fmt", "draft.tops"]) == 0
    assert Path("draft.tops").read_text(encoding="utf-8") == "domain d\npredicate p(x: Nowhere)\n"
    assert capsys.readouterr().out == "draft.tops: formatted\n"
