"""``rltops run --video`` on the gridworld and Gymnasium worlds, end to end on the command line."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

pytest.importorskip("PIL", reason="--video draws with Pillow (the plot extra)")

from PIL import Image

from rltops.cli import main

ROOT = Path(__file__).resolve().parents[2]
FIVE = str(ROOT / "domains" / "five_rooms.tops")
TAXI = str(ROOT / "domains" / "taxi.tops")
HAS_DOT = shutil.which("dot") is not None
HAS_GYM = importlib.util.find_spec("gymnasium") is not None
HAS_PYGAME = importlib.util.find_spec("pygame") is not None

pytestmark = pytest.mark.slow  # a film per test: learning, then frames drawn and encoded


@pytest.fixture(scope="module")
def library(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One run of 100 room4 trials, seed 0, on the python engine (under a second)."""
    base = tmp_path_factory.mktemp("q")
    argv = ["learn", FIVE, "--goal", "room4", "--trials", "100", "--runs", "1", "--seed", "0"]
    assert main([*argv, "--jobs", "1", "--engine", "python", "--no-eval", "--save", str(base)]) == 0
    return base / "run-000"


def _run(library: Path, *extra: str) -> list[str]:
    return ["run", FIVE, "--goal", "room4", "--load", str(library), "--start", "3,2", *extra]


def test_gridworld_gif_one_frame_per_state(
    library: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(_run(library)) == 0
    plain = capsys.readouterr().out.splitlines()
    gif = tmp_path / "films" / "run.gif"
    assert main(_run(library, "--video", str(gif))) == 0
    out = capsys.readouterr().out.splitlines()
    # seeded: 49 steps from (3, 2); the printed run is the one without --video, then the film
    assert plain[-1] == "49 steps: reached the goal room4 (shortest path: 31 steps)"
    assert out[:-1] == plain
    assert out[-1] == f"wrote {gif} (50 frames of 650x356)"
    with Image.open(gif) as im:
        assert (im.n_frames, im.size) == (50, (650, 356))
        im.seek(49)
        assert im.info["duration"] == 170 + 1500  # 6 fps, the goal held 1.5 s longer


def test_gridworld_without_dot_draws_the_tree_as_text(
    library: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    empty = tmp_path / "bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    gif = tmp_path / "text.gif"
    assert main(_run(library, "--video", str(gif))) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[-1] == f"wrote {gif} (50 frames of 650x356)"
    note = captured.err.splitlines()
    assert len(note) == 1 and note[0].startswith("note: --video draws the TR-tree as text (")
    assert "Graphviz 'dot' program" in note[0]


@pytest.mark.parametrize(
    ("name", "message", "code"),
    [
        ("film.avi", "--video: write a .gif or an .mp4, not 'film.avi'", 2),  # usage
        ("film.mp4", "--video: an .mp4 needs ffmpeg on the PATH; write a .gif instead", 1),
    ],
)
def test_video_errors_are_one_line(
    library: Path,
    tmp_path: Path,
    name: str,
    message: str,
    code: int,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # no ffmpeg here
    assert main(_run(library, "--video", str(tmp_path / name))) == code
    captured = capsys.readouterr()
    assert captured.err == message + "\n"
    assert "steps" not in captured.out and not (tmp_path / name).exists()  # refused before running


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="needs an ffmpeg program on the PATH")
def test_gridworld_mp4(library: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mp4 = tmp_path / "run.mp4"
    assert main(_run(library, "--video", str(mp4))) == 0
    assert capsys.readouterr().out.splitlines()[-1] == f"wrote {mp4} (50 frames of 650x356)"
    assert mp4.read_bytes()[4:8] == b"ftyp"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mp4"]


def test_gui_is_still_for_the_hexapod(library: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(_run(library, "--gui")) == 1
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.skipif(not HAS_GYM, reason="needs gymnasium (the gym extra)")
@pytest.mark.skipif(not HAS_PYGAME, reason="Gymnasium's Taxi draws rgb_array frames with pygame")
def test_taxi_gif_is_gymnasiums_frames_beside_the_tree(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    q = tmp_path / "q"
    argv = ["learn", TAXI, "--trials", "300", "--runs", "1", "--seed", "0", "--jobs", "1"]
    assert main([*argv, "--engine", "python", "--no-eval", "--save", str(q)]) == 0
    capsys.readouterr()
    gif = tmp_path / "taxi.gif"
    assert (
        main(["run", TAXI, "--load", str(q / "run-000"), "--seed", "1", "--video", str(gif)]) == 0
    )
    out = capsys.readouterr().out.splitlines()
    # seeded: 17 steps; Taxi's own 536x456 picture, its tree beside it
    assert out[-2] == "17 steps: reached the goal delivered (shortest path: 13 steps)"
    assert out[-1] == f"wrote {gif} (18 frames of 766x476)"
    with Image.open(gif) as im:
        assert (im.n_frames, im.size) == (18, (766, 476))
