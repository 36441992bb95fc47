"""Films of every world (rltops.render.frames): the gridworld drawn, a Gymnasium world's own
rgb_array frames, the TR-tree beside each frame with the active node lit, and the writer."""

from __future__ import annotations

import importlib.util
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("PIL", reason="--video draws with Pillow (the plot extra)")

from PIL import Image

import rltops
from rltops.envs import Gridworld, make_environment
from rltops.errors import UsageError
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.model import Domain
from rltops.render.frames import (
    ACTIVE_RGB,
    CAPTION_HEIGHT,
    Film,
    GridFrames,
    RgbFrames,
    TreePanel,
    world_frames,
)
from rltops.render.video import video_target, write_video

HAS_DOT = shutil.which("dot") is not None
HAS_GYM = importlib.util.find_spec("gymnasium") is not None
HAS_PYGAME = importlib.util.find_spec("pygame") is not None
ROOT = Path(__file__).resolve().parents[2]

needs_dot = pytest.mark.skipif(not HAS_DOT, reason="needs Graphviz's dot program")
needs_gym = pytest.mark.skipif(not HAS_GYM, reason="needs gymnasium (the gym extra)")


@pytest.fixture(scope="module")
def learnt(five_rooms: Domain) -> tuple[PlanExecutor, Gridworld]:
    """Seed 0, 100 trials of room4 on the python engine: greedy from (3, 2) reaches room 4."""
    env = make_environment(five_rooms)
    assert isinstance(env, Gridworld)
    ex = PlanExecutor(five_rooms, "room4", env, ExecutorConfig(engine="python"), rng=0)
    ex.trials(100)
    return ex, env


def _film(ex: PlanExecutor, env: Gridworld, drawer: str = "auto") -> tuple[Film, Any]:
    path = ex.greedy_path(env.state_at(3, 2), ties="first")
    film = Film(
        world_frames(env, goal=ex.goal.condition),
        ex.tree,
        env.atoms,
        tops=[t.name for t in ex.tops],
        title="five_rooms: room4",
        drawer=drawer,
    )
    for i, s in enumerate(path.states):
        if i < len(path.tops):
            film.on_step(i, path.tops[i], env.set_state(s))
        else:
            film.end(i, env.set_state(s), reached=path.reached)
    return film, path


def _active_rows(frame: np.ndarray, x0: int) -> float:
    """Mean row of the active node's fill in the panel (right of column ``x0``)."""
    ys, _xs = np.nonzero(np.all(frame[:, x0:] == ACTIVE_RGB, axis=2))
    assert len(ys), "no highlighted node in the panel"
    return float(ys.mean())


def test_grid_frames_draw_walls_rooms_goal_agent_and_trail(five_rooms: Domain) -> None:
    env = make_environment(five_rooms)
    assert isinstance(env, Gridworld)
    source = world_frames(env, goal=five_rooms.goal("room4").condition)
    assert isinstance(source, GridFrames) and source.cell == 16 and source.size == (480, 336)
    first = source(env.state_at(3, 2))
    second = source(env.state_at(4, 2))
    assert first.shape == second.shape == (336, 480, 3) and first.dtype == np.uint8

    def at(frame: np.ndarray, x: int, y: int, dx: int = 8, dy: int = 8) -> tuple[int, ...]:
        return tuple(int(v) for v in frame[y * 16 + dy, x * 16 + dx])

    assert at(second, 0, 0) == (64, 64, 64)  # a wall
    assert at(second, 20, 17) == (186, 228, 170)  # a goal cell (room 4)
    assert at(second, 1, 1) == (236, 236, 226)  # room 0
    assert at(second, 4, 2) == (214, 39, 40)  # the agent, now at (4, 2)
    assert at(first, 3, 2) == (214, 39, 40)  # ... where it was a step before
    assert at(second, 3, 2, dx=12) == (52, 101, 164)  # and the trail that left (3, 2)
    source.reset()
    assert at(source(env.state_at(4, 2)), 3, 2, dx=12) == (236, 236, 226)  # a new trail


@needs_dot
def test_gridworld_film_lights_the_active_node(learnt: tuple[PlanExecutor, Gridworld]) -> None:
    ex, env = learnt
    film, path = _film(ex, env)
    # seeded: 39 steps from (3, 2), go02 out of room 0, then go24 through room 2 into room 4
    assert path.reached and path.length == 39
    assert path.tops == ("go02",) * 13 + ("go24",) * 26
    assert len(film.frames) == 40 and len(film.highlights) == 40
    tree = ex.tree
    assert tree is not None and film.panel is not None and film.panel.kind == "graphviz"
    lit = [tree.condition(n) for n in film.highlights if n is not None]
    assert len(lit) == 40
    assert {str(next(iter(c))) for c in lit[:13]} == {"room(0)"}
    assert {str(next(iter(c))) for c in lit[13:39]} == {"room(2)"}
    assert film.highlights[-1] == tree.root and film.captions[-1] == "step 39: goal reached"
    assert film.captions[0] == "step 0: go02" and film.captions[13] == "step 13: go24"
    for node in {n for n in film.highlights if n is not None}:  # the DOT text of each panel
        assert f'n{node} [label="' in film.panel.source(node)
        assert 'style="rounded,filled,bold", fillcolor="#ffe08a"' in film.panel.source(node)
    height, width = film.frames.shape[:2]
    assert height == CAPTION_HEIGHT + 336 and width == 480 + 2 + film.panel.width
    assert 336 // 2 <= film.panel.width <= 3 * 336
    # the lit node climbs the picture as the executor switches behaviours
    rows = [_active_rows(film.frames[i], 482) for i in (0, 12, 13, 38, 39)]
    assert rows[0] == rows[1] > rows[2] == rows[3] > rows[4]
    assert film.frames[0][CAPTION_HEIGHT - 1, 0].tolist() == [32, 32, 32]  # the caption line


def test_text_panel_when_asked_or_without_dot(
    learnt: tuple[PlanExecutor, Gridworld], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ex, env = learnt
    film, _path = _film(ex, env, drawer="text")
    assert film.panel is not None and film.panel.kind == "text"
    rows = [_active_rows(film.frames[i], 482) for i in (0, 13, 39)]
    assert rows[0] > rows[1] > rows[2]  # the active line moves up the text to the goal
    assert ex.tree is not None
    monkeypatch.setenv("PATH", str(tmp_path))  # no dot: auto falls back to text, saying why
    panel = TreePanel(ex.tree, 100)
    assert panel.kind == "text" and "dot" in panel.why_text
    assert panel.image(0).size == (panel.width, 100)
    with pytest.raises(UsageError, match="unknown tree drawer"):
        TreePanel(ex.tree, 100, drawer="svg")


class _Pictured:
    """A world that draws itself by ``rgb_frame``, or ``render``, or gives something else."""

    def __init__(self, got: Any, how: str = "rgb_frame") -> None:
        setattr(self, how, (lambda *_a: got))


def test_any_world_with_rgb_frames_or_render_is_filmed() -> None:
    red = np.zeros((6, 8, 3), np.uint8)
    red[..., 0] = 255
    rgba = np.concatenate([red, np.full((6, 8, 1), 9, np.uint8)], axis=2)
    by_rgb = world_frames(_Pictured(red))  # type: ignore[arg-type]
    by_render = world_frames(_Pictured(rgba, "render"))  # type: ignore[arg-type]
    assert isinstance(by_rgb, RgbFrames) and by_rgb.how == "rgb_frame(observation)"
    assert isinstance(by_render, RgbFrames) and by_render.how == "render()"
    assert by_rgb(0).tolist() == by_render(0).tolist() == red.tolist()
    with pytest.raises(UsageError, match=r"gave str, not an H×W×3 RGB picture"):
        world_frames(_Pictured("#..#", "render"))(0)  # type: ignore[arg-type]
    with pytest.raises(UsageError, match=r"gives no pictures"):
        world_frames(object())  # type: ignore[arg-type]
    film = Film(by_rgb, None, lambda _obs: ())
    film.on_step(0, "t", 0)
    film.end(1, 0, reached=False)
    assert film.frames.shape == (CAPTION_HEIGHT + 6, 8, 3) and film.highlights == [None, None]
    assert film.frames[1][-1, 0].tolist() == [255, 0, 0]


def test_gif_holds_the_last_frame_and_checks_its_target(tmp_path: Path) -> None:
    frames = [np.full((4, 6, 3), v, np.uint8) for v in (0, 120, 240)]
    gif = write_video(tmp_path / "sub" / "x.gif", frames, fps=5, hold=1.0)
    with Image.open(gif) as im:
        assert (im.n_frames, im.size) == (3, (6, 4))
        durations = []
        for i in range(3):
            im.seek(i)
            durations.append(im.info["duration"])
    assert durations == [200, 200, 1200]
    with pytest.raises(UsageError, match=r"^--video: write a \.gif or an \.mp4, not 'x\.avi'$"):
        video_target(tmp_path / "x.avi")
    with pytest.raises(UsageError, match="no frames"):
        write_video(tmp_path / "y.gif", [], fps=5)


def test_mp4_without_ffmpeg_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(UsageError) as caught:
        video_target(tmp_path / "x.mp4")
    assert str(caught.value) == "--video: an .mp4 needs ffmpeg on the PATH; write a .gif instead"


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="needs an ffmpeg program on the PATH")
def test_mp4_is_written_whole(tmp_path: Path) -> None:
    frames = [np.full((5, 7, 3), v, np.uint8) for v in (0, 200)]  # odd sizes: padded
    mp4 = write_video(tmp_path / "x.mp4", frames, fps=4, hold=0.5)
    assert mp4.read_bytes()[4:8] == b"ftyp"
    assert [p.name for p in tmp_path.iterdir()] == ["x.mp4"]  # no temporary left behind


# -- Gymnasium: the world's own rgb_array frames -----------------------------------------------

STRIP = """\
domain strip
predicate middle
predicate at_end
top to_end    pre middle post at_end
top to_middle pre true   post middle
goal reach = at_end
environment gymnasium(id = "RltopsFilmStrip-v0", labels = "2..3: middle; 4: at_end", tabular = true)
"""


def _strip_class() -> type:
    import gymnasium
    from gymnasium import spaces

    class Strip(gymnasium.Env):  # type: ignore[type-arg]
        """Five cells in a row, left/right; its rgb_array picture lights the agent's cell."""

        metadata = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012

        def __init__(self, render_mode: str | None = None) -> None:
            self.render_mode = render_mode
            self.observation_space = spaces.Discrete(5)
            self.action_space = spaces.Discrete(2)
            self.P = {
                s: {a: [(1.0, max(0, min(4, s + (1 if a else -1))), 0.0, False)] for a in (0, 1)}
                for s in range(5)
            }
            self.s = 0

        def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[int, dict]:  # type: ignore[type-arg]
            super().reset(seed=seed)
            self.s = int(self.np_random.integers(0, 2))
            return self.s, {}

        def step(self, action: int) -> tuple[int, float, bool, bool, dict]:  # type: ignore[type-arg]
            self.s = self.P[self.s][action][0][1]
            return self.s, 0.0, self.s == 4, False, {}

        def render(self) -> Any:
            if self.render_mode != "rgb_array":
                return None
            picture = np.full((10, 50, 3), 255, np.uint8)
            picture[:, self.s * 10 : self.s * 10 + 10] = (0, 128, 0)
            return picture

    return Strip


@pytest.fixture
def strip() -> Iterator[Domain]:
    """The strip world registered with Gymnasium for one test, and its domain."""
    import gymnasium

    gymnasium.register("RltopsFilmStrip-v0", entry_point=_strip_class())
    try:
        yield rltops.loads(STRIP, name="strip.tops")
    finally:
        gymnasium.registry.pop("RltopsFilmStrip-v0", None)


@needs_gym
def test_gymnasium_rgb_array_only_when_filming(strip: Domain) -> None:
    plain = make_environment(strip)
    filmed = make_environment(strip, render_mode="rgb_array")
    assert plain.env.render_mode is None and filmed.env.render_mode == "rgb_array"  # type: ignore[attr-defined]
    assert plain.state_space_id == filmed.state_space_id  # a library matches either
    with pytest.raises(UsageError, match="render_mode=None, not 'rgb_array'"):
        world_frames(plain)(0)
    ex = PlanExecutor(strip, "reach", filmed, ExecutorConfig(engine="python"), rng=0)
    ex.trials(30)
    path = ex.greedy_path(0, ties="first")
    assert path.tops == ("to_middle", "to_middle", "to_end", "to_end") and path.reached
    film = Film(world_frames(filmed), ex.tree, filmed.atoms, title="strip")
    for i, s in enumerate(path.states):
        obs = filmed.set_state(s)  # type: ignore[attr-defined]
        if i < len(path.tops):
            film.on_step(i, path.tops[i], obs)
        else:
            film.end(i, obs, reached=True)
    assert ex.tree is not None and film.panel is not None
    cond = [
        ", ".join(map(str, ex.tree.condition(n))) if n is not None else "-" for n in film.highlights
    ]
    assert cond == ["", "", "middle", "middle", "at_end"]  # true, true, middle, middle, the goal
    assert film.frames.shape[:2] == (CAPTION_HEIGHT + 10, 50 + 2 + film.panel.width)
    for i, s in enumerate(path.states):  # the world's own picture: the agent's cell in green
        assert film.frames[i][CAPTION_HEIGHT + 5, s * 10 + 5].tolist() == [0, 128, 0]


@needs_gym
@pytest.mark.skipif(not HAS_PYGAME, reason="Gymnasium's Taxi draws rgb_array frames with pygame")
def test_taxi_frames_are_gymnasiums_own() -> None:
    taxi = rltops.load(ROOT / "domains" / "taxi.tops")
    env = make_environment(taxi, render_mode="rgb_array")
    source = world_frames(env)
    assert isinstance(source, RgbFrames)
    env.set_state(0)  # type: ignore[attr-defined]
    frame = source(0)
    assert frame.shape == (456, 536, 3) and frame.dtype == np.uint8
    env.close()  # type: ignore[attr-defined]
