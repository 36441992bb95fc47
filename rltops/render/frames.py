"""Frames of a greedy run for ``rltops run --video``: the world's picture beside its TR-tree.

A :class:`Film` makes one frame per primitive step: the world's picture, the
TR-tree with the active node highlighted (a :class:`TreePanel`) to its right,
and a caption line above both (step, active TOP).  :meth:`Film.on_step` has the
signature of the executors' ``on_step`` hooks, ``(step, top, observation)``
with the TOP's name or its index, so a stepped run films itself; a tabular run
is replayed from its path, state by state.  :meth:`Film.save` writes the GIF or
MP4 through :func:`rltops.render.video.write_video`.

How a world gives its picture (:func:`world_frames`), first match wins:

* the gridworld is drawn here with Pillow (:class:`GridFrames`): walls, rooms,
  the goal's cells, the agent and its trail so far; so is Mountain Car
  (:class:`MountainCarFrames`: the hill, the car and its energy gauge);
* a world with ``rgb_frame(observation)`` returning an H×W×3 ``uint8`` array
  (a Gymnasium world made with ``render_mode="rgb_array"``);
* a world whose ``render()`` returns such an array.

The tree is drawn by Graphviz's ``dot`` once per distinct active node (cached)
and scaled to the world picture's height.  Without Graphviz (the ``dot``
program or the ``graphviz`` package) it falls back to the tree as text, the
active line filled; :attr:`TreePanel.kind` says which.  Pillow is imported
only when a frame is drawn.
"""

from __future__ import annotations

import io
import zlib
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, overload

import numpy as np

from rltops.envs.base import Env
from rltops.envs.gridworld import Gridworld
from rltops.envs.mountain_car import MountainCar, energy_fraction
from rltops.errors import RltopsError, UsageError
from rltops.model import Atom, Literal
from rltops.planning.trtree import TRTree
from rltops.render.dot import ACTIVE_FILL, PATH_COLOR, render_bytes, to_dot
from rltops.render.text import render_text
from rltops.render.video import side_by_side, write_video

if TYPE_CHECKING:
    from PIL import Image as PILImage
    from PIL import ImageFont

__all__ = [
    "ACTIVE_RGB",
    "CAPTION_HEIGHT",
    "FPS",
    "HOLD",
    "Film",
    "FrameSource",
    "GridFrames",
    "MountainCarFrames",
    "RgbFrames",
    "TreePanel",
    "active_node",
    "world_frames",
]

FPS = 6
"""Frames (primitive steps) per second of a filmed path."""
HOLD = 1.5
"""Seconds the last frame is held (the goal reached, or where the run stopped)."""
CAPTION_HEIGHT = 20
"""Pixels of the caption line above the picture and the tree."""

_WALL = (64, 64, 64)
_ROOMS = (
    (236, 236, 226),
    (224, 232, 244),
    (244, 230, 220),
    (240, 228, 242),
    (228, 240, 240),
    (244, 240, 214),
    (232, 226, 218),
    (220, 228, 232),
    (242, 222, 230),
    (230, 236, 222),
)
_GOAL = (186, 228, 170)
_TRAIL = (52, 101, 164)
_AGENT = (214, 39, 40)
_CAPTION_BG = (32, 32, 32)
_CAPTION_FG = (255, 255, 255)
_WHITE = (255, 255, 255)


def _hex(color: str) -> tuple[int, int, int]:
    value = color.lstrip("#")
    return int(value[0:2], 16), int(value[2:4], 16), int(value[4:6], 16)


ACTIVE_RGB = _hex(ACTIVE_FILL)
"""The fill of the active node (as in ``rltops plan --render``), in the tree panel too."""


def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, ImportError, OSError):  # an old Pillow, or one without FreeType
        return ImageFont.load_default()


class FrameSource(Protocol):
    """A world's picture of an observation: an H×W×3 ``uint8`` array, the same size every time."""

    def __call__(self, observation: Any) -> np.ndarray:
        """The picture of the world in ``observation``."""
        ...


class GridFrames:
    """The gridworld drawn with Pillow: walls, rooms, goal cells, the agent and its trail so far.

    Each call draws the observed cell as the agent's and adds it to the trail,
    so frames are to be asked for in the order of the run (:meth:`reset` starts
    a new trail).  ``cell``: pixels per cell (default: up to 16, the map at most
    480 pixels across).
    """

    def __init__(
        self,
        env: Gridworld,
        *,
        goal_states: Iterable[int] = (),
        cell: int | None = None,
    ) -> None:
        from PIL import Image, ImageDraw

        lay = env.layout
        self.env = env
        self.cell = cell if cell is not None else max(4, min(16, 480 // max(lay.width, lay.height)))
        self.goal_states = frozenset(goal_states)
        c = self.cell
        image = Image.new("RGB", (lay.width * c, lay.height * c), _WALL)
        draw = ImageDraw.Draw(image)
        for s in range(env.n_states):
            x, y = env.xy(s)
            color = _GOAL if s in self.goal_states else _ROOMS[env.room_of[s] % len(_ROOMS)]
            draw.rectangle([x * c, y * c, (x + 1) * c - 1, (y + 1) * c - 1], fill=color)
        self._map = image
        self.reset()

    @property
    def size(self) -> tuple[int, int]:
        """The picture's (width, height) in pixels."""
        return self._map.size

    def reset(self) -> None:
        """Forget the trail: the next frame starts a new one."""
        self._trail = self._map.copy()
        self._last: tuple[float, float] | None = None

    def _centre(self, state: int) -> tuple[float, float]:
        x, y = self.env.xy(state)
        half = (self.cell - 1) / 2
        return x * self.cell + half, y * self.cell + half

    def __call__(self, observation: Any) -> np.ndarray:
        """The map with the agent on the observed cell and the trail that led there."""
        from PIL import ImageDraw

        s = self.env.state_index(observation)
        here = self._centre(s)
        trail = ImageDraw.Draw(self._trail)
        r = max(1.0, self.cell * 0.18)
        if self._last is None:  # the start: a ring
            trail.ellipse(
                [here[0] - 2 * r, here[1] - 2 * r, here[0] + 2 * r, here[1] + 2 * r],
                outline=_TRAIL,
                width=max(1, round(r / 2)),
            )
        elif self._last != here:
            trail.line([self._last, here], fill=_TRAIL, width=max(1, round(r)))
        self._last = here
        image = self._trail.copy()
        a = self.cell * 0.38
        ImageDraw.Draw(image).ellipse(
            [here[0] - a, here[1] - a, here[0] + a, here[1] + a], fill=_AGENT
        )
        return np.asarray(image)


class MountainCarFrames:
    """Mountain Car drawn with Pillow: the hill, the goal flag, the car, and an energy gauge
    marked at the ``swinging`` and ``charged`` levels (what the atoms are read from)."""

    def __init__(self, env: MountainCar, *, width: int = 400, height: int = 260) -> None:
        from PIL import Image, ImageDraw

        self.env = env
        self.width, self.height = width, height
        image = Image.new("RGB", (width, height), (255, 255, 255))
        draw = ImageDraw.Draw(image)
        xs = np.linspace(-1.2, 0.6, 200)
        draw.line([self._at(x) for x in xs.tolist()], fill=(60, 60, 60), width=2)
        fx, fy = self._at(0.5)
        draw.line([(fx, fy), (fx, fy - 28)], fill=(0, 0, 0), width=2)
        draw.polygon([(fx, fy - 28), (fx + 14, fy - 23), (fx, fy - 18)], fill=(40, 160, 60))
        self._background = image

    def _at(self, x: float) -> tuple[float, float]:
        """Pixel of the hill at position ``x`` (the hill is sin 3x, as Gymnasium draws it)."""
        u = (x + 1.2) / 1.8
        y = 0.45 * np.sin(3 * x) + 0.55
        return 30 + u * (self.width - 60), self.height - 40 - y * (self.height - 90)

    def __call__(self, observation: Any) -> np.ndarray:
        """The car at ``observation = (x, v)`` and its energy on the gauge."""
        from PIL import ImageDraw

        x, v = float(observation[0]), float(observation[1])
        image = self._background.copy()
        draw = ImageDraw.Draw(image)
        cx, cy = self._at(x)
        draw.ellipse([cx - 7, cy - 14, cx + 7, cy], fill=_AGENT)
        # the gauge: energy as a fraction of the climb, levels marked
        left, top, length = 30, 12, self.width - 60
        e = max(0.0, min(1.2, energy_fraction(x, v)))
        draw.rectangle([left, top, left + length, top + 10], outline=(120, 120, 120))
        draw.rectangle([left, top, left + length * e / 1.2, top + 10], fill=_TRAIL)
        for level in (self.env.swinging, self.env.charged, 1.0):
            mark = left + length * level / 1.2
            draw.line([(mark, top - 3), (mark, top + 13)], fill=(0, 0, 0), width=1)
        return np.asarray(image)


class RgbFrames:
    """A world's own pictures: ``env.rgb_frame(observation)``, else ``env.render()``, checked
    to be H×W×3 ``uint8`` (an alpha channel is dropped)."""

    def __init__(self, env: Any) -> None:
        self.env = env
        rgb_frame = getattr(env, "rgb_frame", None)
        self._draw: Callable[[Any], Any]
        if callable(rgb_frame):
            self._draw = rgb_frame
            self.how = "rgb_frame(observation)"
        else:
            render = env.render
            self._draw = lambda _observation: render()
            self.how = "render()"

    def __call__(self, observation: Any) -> np.ndarray:
        """The world's picture of ``observation`` (of its current state, for ``render()``)."""
        try:
            got = self._draw(observation)
        except RltopsError:
            raise
        except Exception as exc:
            detail = str(exc).strip().splitlines()
            raise UsageError(
                f"--video: {self.env!r} could not draw a frame with {self.how}: "
                f"{type(exc).__name__}: {detail[0] if detail else ''}"
            ) from None
        return _rgb(got, f"{self.env!r}'s {self.how}")


def _rgb(got: Any, what: str) -> np.ndarray:
    """``got`` as an H×W×3 ``uint8`` array, or a one-line error naming ``what`` gave it."""
    array = np.asarray(got) if isinstance(got, np.ndarray) else None
    if array is None or array.ndim != 3 or array.shape[2] not in (3, 4) or array.size == 0:
        kind = type(got).__name__ if array is None else f"an array of shape {array.shape}"
        raise UsageError(f"--video: {what} gave {kind}, not an H×W×3 RGB picture")
    if array.dtype != np.uint8:
        array = np.clip(array, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(array[:, :, :3])


def world_frames(env: Env[Any] | Any, *, goal: Sequence[Literal] | None = None) -> FrameSource:
    """How ``env`` is filmed: the gridworld drawn here (``goal``'s cells shaded), else the
    world's ``rgb_frame(observation)``, else its ``render()`` returning an RGB array."""
    if isinstance(env, Gridworld):
        goal_states: Iterable[int] = ()
        if goal:
            try:
                outside = set(env.start_states(goal))
            except UsageError:  # the goal holds in every cell
                outside = set()
            goal_states = (s for s in range(env.n_states) if s not in outside)
        return GridFrames(env, goal_states=goal_states)
    if isinstance(env, MountainCar):
        return MountainCarFrames(env)
    if callable(getattr(env, "rgb_frame", None)) or callable(getattr(env, "render", None)):
        return RgbFrames(env)
    raise UsageError(
        f"--video: {env!r} gives no pictures (a world is filmed through "
        "rgb_frame(observation) or render() returning an RGB array)"
    )


def _fit(image: PILImage.Image, width: int, height: int, most: float) -> PILImage.Image:
    """``image`` scaled to fit ``width`` × ``height`` (aspect kept, enlarged ``most`` times at
    most), centred on white."""
    from PIL import Image

    w0, h0 = image.size
    scale = min(width / w0, height / h0, most)
    w, h = max(1, round(w0 * scale)), max(1, round(h0 * scale))
    scaled = image.convert("RGB").resize((w, h), Image.Resampling.LANCZOS)
    canvas = Image.new("RGB", (width, height), _WHITE)
    canvas.paste(scaled, ((width - w) // 2, (height - h) // 2))
    return canvas


_ASCII = (("├── ", "|-- "), ("└── ", "`-- "), ("│   ", "|   "), (" ← ", " <- "))


def _text_tree(tree: TRTree, node: int | None) -> PILImage.Image:
    """The tree as text (:func:`render_text`, in ASCII), the active line filled, its path red."""
    from PIL import Image, ImageDraw

    lines = render_text(tree, highlight=node).rstrip("\n").split("\n")
    font = _font(14)
    pad, step = 8, 20
    shown: list[tuple[str, str]] = []
    for line in lines:
        kind = "active" if line.endswith("◀ active") else "path" if line.endswith("◀") else ""
        text = line.removesuffix("  ◀ active").removesuffix("  ◀")
        for wide, narrow in _ASCII:
            text = text.replace(wide, narrow)
        shown.append((text, kind))
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    width = max(int(probe.textlength(text, font=font)) for text, _ in shown) + 2 * pad
    image = Image.new("RGB", (width, len(shown) * step + 2 * pad), _WHITE)
    draw = ImageDraw.Draw(image)
    for i, (text, kind) in enumerate(shown):
        top = pad + i * step
        if kind == "active":
            draw.rectangle([0, top, width - 1, top + step - 1], fill=ACTIVE_RGB)
        color = _hex(PATH_COLOR) if kind else (0, 0, 0)
        draw.text((pad, top + 3), text, fill=color, font=font)
    return image


class TreePanel:
    """The TR-tree beside the frames: one picture per active node, drawn once and cached.

    ``drawer``: ``"graphviz"`` (``dot -Tpng`` on :func:`~rltops.render.dot.to_dot`
    with the node highlighted), ``"text"`` (:func:`~rltops.render.text.render_text`
    drawn with Pillow, the active line filled) or ``"auto"`` (Graphviz, else text:
    :attr:`kind` says which).  Every picture is ``height`` pixels high and
    :attr:`width` wide: the un-highlighted tree scaled to the height (enlarged
    1.25 times at most, text not at all), between half and three times the height.
    """

    def __init__(self, tree: TRTree, height: int, *, drawer: str = "auto") -> None:
        if drawer not in ("auto", "graphviz", "text"):
            raise UsageError(f"unknown tree drawer {drawer!r} (choices: auto, graphviz, text)")
        self.tree = tree
        self.height = height
        self.kind = "text" if drawer == "text" else "graphviz"
        self.why_text = ""
        """Why Graphviz was not used (its one-line error), when ``drawer="auto"`` fell back."""
        self._cache: dict[tuple[int | None, int], PILImage.Image] = {}
        try:
            plain = self._draw(None)
        except RltopsError as exc:
            if drawer == "graphviz":
                raise
            self.kind, self.why_text = "text", str(exc)
            plain = self._draw(None)
        w0, h0 = plain.size
        self._most = 1.0 if self.kind == "text" else 1.25
        width = round(w0 * min(height / h0, self._most))
        self.width = max(height // 2, min(3 * height, width))

    def source(self, node: int | None) -> str:
        """The DOT text drawn for ``node`` highlighted (``None``: no node active)."""
        return to_dot(self.tree, highlight=node)

    def _draw(self, node: int | None) -> PILImage.Image:
        from PIL import Image

        if self.kind == "text":
            return _text_tree(self.tree, node)
        image = Image.open(io.BytesIO(render_bytes(self.source(node), "png")))
        image.load()
        return image

    def image(self, node: int | None) -> PILImage.Image:
        """The panel for ``node`` active: :attr:`width` × :attr:`height`, cached per node
        (and per tree size, so a tree the run grows is drawn again)."""
        key = (node, len(self.tree))
        found = self._cache.get(key)
        if found is None:
            found = _fit(self._draw(node), self.width, self.height, self._most)
            self._cache[key] = found
        return found


def active_node(tree: TRTree, atoms: Iterable[Atom], top: str | None) -> int | None:
    """The node of ``tree`` active in the high-level state ``atoms``: of the tied nodes, the one
    whose TOP is ``top`` (the executor's choice), else the nearest the goal; ``None`` if none
    covers the state."""
    act = tree.active(frozenset(atoms), ties=True)
    if not act.covered or act.node is None:
        return None
    for n in act.candidates:
        t = tree.top(n)
        if t is not None and t.name == top:
            return n
    return act.node


class _Frames(Sequence[np.ndarray]):
    """Frames kept zlib-compressed (a 1,000-step run stays small), unpacked when read."""

    def __init__(self) -> None:
        self._packed: list[bytes] = []
        self.shape: tuple[int, ...] = ()

    def append(self, frame: np.ndarray) -> None:
        self.shape = frame.shape
        self._packed.append(zlib.compress(np.ascontiguousarray(frame).tobytes(), 1))

    def __len__(self) -> int:
        return len(self._packed)

    @overload
    def __getitem__(self, i: int) -> np.ndarray: ...
    @overload
    def __getitem__(self, i: slice) -> list[np.ndarray]: ...
    def __getitem__(self, i: int | slice) -> np.ndarray | list[np.ndarray]:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        raw = zlib.decompress(self._packed[i])
        return np.frombuffer(raw, dtype=np.uint8).reshape(self.shape)


class Film:
    """A run's frames: the world's picture, the tree beside it with the active node
    highlighted, and a caption line (step, active TOP) above both.

    ``atoms`` reads an observation's high-level state (``env.atoms``), to find
    the active node; ``tops`` names the TOPs when :meth:`on_step` is given their
    indices.  ``tree=None`` (a monolithic run) films the world alone.
    """

    def __init__(
        self,
        source: FrameSource,
        tree: TRTree | None,
        atoms: Callable[[Any], Iterable[Atom]],
        *,
        tops: Sequence[str] = (),
        title: str = "",
        drawer: str = "auto",
    ) -> None:
        self.source = source
        self.tree = tree
        self.atoms = atoms
        self.tops = tuple(tops)
        self.title = title
        self.drawer = drawer
        self.panel: TreePanel | None = None
        self.frames = _Frames()
        """The frames made so far (H×W×3 ``uint8`` each, unpacked when read)."""
        self.highlights: list[int | None] = []
        """The tree node highlighted in each frame (``None``: none active, or no tree)."""
        self.captions: list[str] = []
        """Each frame's caption."""

    def active_node(self, observation: Any, top: str | None) -> int | None:
        """The tree node active in ``observation``: of the tied nodes, the one whose TOP is
        ``top`` (the executor's choice), else the nearest the goal; ``None`` if none covers it."""
        if self.tree is None:
            return None
        return active_node(self.tree, self.atoms(observation), top)

    def on_step(self, step: int, top: str | int, observation: Any) -> None:
        """The executors' per-step hook: a frame of ``observation`` with ``top`` about to act."""
        name = self.tops[top] if isinstance(top, int) else top
        node = self.active_node(observation, name)
        self._add(observation, node, f"step {step}: {name}")

    def end(self, step: int, observation: Any, *, reached: bool) -> None:
        """The last frame: where the run stopped, the root highlighted if the goal holds."""
        node = self.active_node(observation, None)
        how = "goal reached" if reached else "stopped, goal not reached"
        self._add(observation, node, f"step {step}: {how}")

    def _add(self, observation: Any, node: int | None, caption: str) -> None:
        from PIL import Image, ImageDraw

        world = Image.fromarray(self.source(observation))
        w, h = world.size
        if self.panel is None and self.tree is not None:
            self.panel = TreePanel(self.tree, h, drawer=self.drawer)
        body = side_by_side(world, self.panel.image(node) if self.panel is not None else None)
        width = body.size[0]
        frame = Image.new("RGB", (width, CAPTION_HEIGHT + h), _CAPTION_BG)
        frame.paste(body, (0, CAPTION_HEIGHT))
        draw = ImageDraw.Draw(frame)
        draw.rectangle([0, 0, width - 1, CAPTION_HEIGHT - 1], fill=_CAPTION_BG)
        font = _font(13)
        draw.text((6, 3), caption, fill=_CAPTION_FG, font=font)
        if self.title:
            right = width - 6 - draw.textlength(self.title, font=font)
            if right > 6 + draw.textlength(caption, font=font) + 12:
                draw.text((right, 3), self.title, fill=_CAPTION_FG, font=font)
        if self.frames and frame.size != (self.frames.shape[1], self.frames.shape[0]):
            raise UsageError(
                f"--video: the world's pictures changed size ({w}x{h} at frame {len(self.frames)})"
            )
        self.frames.append(np.asarray(frame))
        self.highlights.append(node)
        self.captions.append(caption)

    def save(self, path: str | Path, *, fps: int = FPS, hold: float = HOLD) -> Path:
        """Write the frames as a GIF or an MP4 (by the suffix); returns the path."""
        return write_video(path, self.frames, fps=fps, hold=hold)
