"""MiniGrid worlds drawn as text: ``environment minigrid(layout = "layouts/parcel.txt", …)``.

A layout is a rectangle of **cells of two characters**, a kind then a colour (the legend
below, in docs/minigrid.md too), then, after the grid, optional lines saying what a box
holds::

    ################
    ##A>....##....##
    ##..Kr..Lr..Bp##
    ##......##Xb..##
    ################

    Xb holds Ky

=========  ========================================================================
cell       what is there
=========  ========================================================================
``##``     a wall
``..``     nothing (an empty cell)
``A>``     the agent, heading east (``A>``, ``Av`` south, ``A<`` west, ``A^`` north)
``Kc``     a key of colour ``c``
``Bc``     a ball of colour ``c``
``Xc``     a box of colour ``c`` (empty unless a ``holds`` line fills it)
``Dc``     a closed door of colour ``c`` (not locked)
``Lc``     a locked door of colour ``c`` (a key of its colour opens it)
``Oc``     an open door of colour ``c``
``GG``     the (green) goal square
``~~``     lava
=========  ========================================================================

Colours: ``r`` red, ``g`` green, ``b`` blue, ``p`` purple, ``y`` yellow, ``e`` grey.
``Xc holds Kc2`` (or ``Bc2``, ``Xc2``): the box of colour ``c`` holds that object (the layout
must have exactly one box of colour ``c``).

This module only reads text (no ``minigrid`` import); :mod:`rltops.gym.minigrid` builds the
environment.  A mistake is a ``path:line:col: error:`` diagnostic at the cell; as for the
gridworld's layouts, a file's content is never quoted back.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from rltops.errors import Diagnostic, SourceError, Span
from rltops.fileio import FileRefused, read_regular
from rltops.gym.missions import COLOURS as _COLOUR_NAMES

__all__ = [
    "COLOURS",
    "HEADINGS",
    "KINDS",
    "LayoutCell",
    "MiniGridLayout",
    "MiniGridLayoutError",
    "load_minigrid_layout",
    "parse_minigrid_layout",
]

COLOURS = dict(zip("rgbpye", _COLOUR_NAMES, strict=True))
"""A cell's second character: MiniGrid's six colours (``r`` red, … ``e`` grey)."""

KINDS = {"K": "key", "B": "ball", "X": "box", "D": "door", "L": "door", "O": "door"}
"""A coloured cell's first character: the object's kind (``D``/``L``/``O``: a door closed,
locked or open)."""

HEADINGS = {">": 0, "v": 1, "<": 2, "^": 3}
"""``A`` then one of these: the agent and its heading (MiniGrid's 0 east … 3 north)."""

_FIXED = {"##": "wall", "..": "", "GG": "goal", "~~": "lava"}
_FIXED_COLOUR = {"wall": "grey", "goal": "green", "lava": "red"}
_CARRIED = ("K", "B", "X")
MIN_SIDE = 3
"""MiniGrid's smallest grid side."""
MAX_MINIGRID_LAYOUT_BYTES = 1024 * 1024
"""The largest layout file read; larger ones are refused unread."""
_LEGEND = (
    "a cell is two characters: '##' wall, '..' empty, 'A>' / 'Av' / 'A<' / 'A^' the agent "
    "and its heading, 'GG' goal, '~~' lava, or K (key), B (ball), X (box), D (door), "
    "L (locked door), O (open door) then a colour r, g, b, p, y or e (grey)"
)


class MiniGridLayoutError(SourceError):
    """A MiniGrid layout that cannot be read (the diagnostic says where)."""


@dataclass(frozen=True)
class LayoutCell:
    """One object of a layout: its kind, colour, a door's state, a box's contents."""

    kind: str
    colour: str = "grey"
    is_open: bool = False
    is_locked: bool = False
    contains: tuple[str, str] | None = None
    """A box's contents, (kind, colour)."""


@dataclass(frozen=True)
class MiniGridLayout:
    """A parsed layout: its size, its objects by cell ``(x, y)`` ((0, 0) top left), the
    agent's cell and heading."""

    width: int
    height: int
    cells: dict[tuple[int, int], LayoutCell]
    agent: tuple[int, int]
    heading: int
    path: str = "<string>"
    text: str = ""

    @property
    def fingerprint(self) -> str:
        """A hash of the layout's text: two worlds from the same drawing share a state space."""
        return hashlib.sha256(self.text.encode()).hexdigest()[:12]


def _diag(path: str, line: int, column: int, width: int, message: str) -> Diagnostic:
    return Diagnostic(Span(path, line, column, line, column + width), message, "")


def parse_minigrid_layout(text: str, *, path: str = "<string>") -> MiniGridLayout:
    """A layout from its text (surrounding blank lines ignored); every mistake a
    :class:`MiniGridLayoutError` at its line and column."""
    lines = text.replace("\r\n", "\n").split("\n")
    first = 0
    while first < len(lines) and not lines[first].strip():
        first += 1
    if first == len(lines):
        raise MiniGridLayoutError([_diag(path, 1, 1, 1, "the layout is empty")])
    last = first
    while last < len(lines) and lines[last].strip():
        last += 1
    rows = [line.rstrip() for line in lines[first:last]]
    errors: list[Diagnostic] = []
    width = len(rows[0])
    if width % 2:
        errors.append(
            _diag(
                path,
                first + 1,
                width,
                1,
                f"a row is whole cells of two characters; row 1 has {width} characters",
            )
        )
    cells: dict[tuple[int, int], LayoutCell] = {}
    agents: list[tuple[int, int, int, int, int]] = []  # x, y, heading, line, column
    boxes: dict[str, list[tuple[int, int]]] = {}
    for y, row in enumerate(rows):
        lineno = first + y + 1
        if len(row) != width:
            errors.append(
                _diag(
                    path,
                    lineno,
                    1,
                    max(len(row), 1),
                    f"row {y + 1} is {len(row)} "
                    f"characters wide, row 1 is {width}: every row must be as wide",
                )
            )
            continue
        for x in range(width // 2):
            code, col = row[2 * x : 2 * x + 2], 2 * x + 1
            kind = _FIXED.get(code)
            if kind is not None:
                if kind:  # MiniGrid's own colours: grey walls, a green goal, red lava
                    cells[(x, y)] = LayoutCell(kind, _FIXED_COLOUR[kind])
            elif code[0] == "A" and code[1] in HEADINGS:
                agents.append((x, y, HEADINGS[code[1]], lineno, col))
            elif code[0] in KINDS and code[1] in COLOURS:
                colour = COLOURS[code[1]]
                cells[(x, y)] = LayoutCell(
                    KINDS[code[0]], colour, is_open=code[0] == "O", is_locked=code[0] == "L"
                )
                if code[0] == "X":
                    boxes.setdefault(code[1], []).append((x, y))
            else:
                errors.append(_diag(path, lineno, col, 2, f"unknown cell: {_LEGEND}"))
            if len(errors) >= 10:
                raise MiniGridLayoutError(errors)
    if not errors and not agents:
        errors.append(
            _diag(
                path,
                first + 1,
                1,
                2,
                "the layout has no agent: draw one cell 'A>' (or 'Av', 'A<', 'A^': its heading)",
            )
        )
    for _x, _y, _h, lineno, col in agents[1:]:
        errors.append(_diag(path, lineno, col, 2, "a second agent: a layout has one 'A' cell"))
    for n in range(last, len(lines)):  # what the boxes hold
        words = lines[n].split()
        if not words:
            continue
        column = len(lines[n]) - len(lines[n].lstrip()) + 1
        box, holds = [*words, "", ""][:2]
        if (
            len(words) != 3
            or holds != "holds"
            or len(box) != 2
            or box[0] != "X"
            or box[1] not in COLOURS
        ):
            errors.append(
                _diag(
                    path,
                    n + 1,
                    column,
                    max(len(lines[n].strip()), 1),
                    "after the grid, "
                    "a line says what a box holds: 'Xb holds Kr' (the blue box holds a red "
                    "key; K key, B ball, X box)",
                )
            )
            continue
        what = words[2]
        if len(what) != 2 or what[0] not in _CARRIED or what[1] not in COLOURS:
            at = column + lines[n].strip().index(what, 8)
            errors.append(
                _diag(
                    path,
                    n + 1,
                    at,
                    max(len(what), 1),
                    "a box holds a key (K), ball (B) or box (X) then a colour r, g, b, p, y or e",
                )
            )
            continue
        found = boxes.get(box[1], [])
        if len(found) != 1:
            errors.append(
                _diag(
                    path,
                    n + 1,
                    column,
                    2,
                    f"'holds' names the {COLOURS[box[1]]} box: the "
                    f"layout has {len(found)} of them, not one",
                )
            )
            continue
        cell = cells[found[0]]
        contents = (KINDS[what[0]], COLOURS[what[1]])
        cells[found[0]] = LayoutCell(cell.kind, cell.colour, contains=contents)
    if not errors and (width // 2 < MIN_SIDE or len(rows) < MIN_SIDE):
        errors.append(
            _diag(
                path,
                first + 1,
                1,
                2,
                f"a MiniGrid layout is at least {MIN_SIDE} × "
                f"{MIN_SIDE} cells; this one is {width // 2} × {len(rows)}",
            )
        )
    if errors:
        raise MiniGridLayoutError(errors[:10])
    x, y, heading, _l, _c = agents[0]
    return _walled(
        MiniGridLayout(
            width // 2, len(rows), cells, (x, y), heading, path, "\n".join(lines[first:]).strip()
        )
    )


def _walled(layout: MiniGridLayout) -> MiniGridLayout:
    """The layout inside a border of walls when its own edge is not all wall: MiniGrid's
    agent may not step off its grid (its ``step`` asserts), so an open edge gets one more
    cell of wall on every side, everything drawn moved one cell right and down."""
    w, h, cells = layout.width, layout.height, layout.cells
    edge = [(x, y) for x in range(w) for y in (0, h - 1)]
    edge += [(x, y) for y in range(h) for x in (0, w - 1)]
    if all(cells.get(c, LayoutCell("")).kind == "wall" for c in edge):
        return layout
    moved = {(x + 1, y + 1): cell for (x, y), cell in cells.items()}
    wall = LayoutCell("wall", _FIXED_COLOUR["wall"])
    for x in range(w + 2):
        moved[(x, 0)] = moved[(x, h + 1)] = wall
    for y in range(h + 2):
        moved[(0, y)] = moved[(w + 1, y)] = wall
    ax, ay = layout.agent
    return MiniGridLayout(
        w + 2, h + 2, moved, (ax + 1, ay + 1), layout.heading, layout.path, layout.text
    )


def load_minigrid_layout(spec: str, *, base_dir: str | Path | None = None) -> MiniGridLayout:
    """A layout file by path (a relative one from ``base_dir``, the domain's folder, first);
    a file that is missing, not a regular ``.txt`` file or not UTF-8 is a ``ValueError``
    whose message can be shown as is."""
    given = Path(spec).expanduser()
    if given.suffix != ".txt":
        raise ValueError(f"a MiniGrid layout is a .txt file, not {spec!r}")
    tried = [given]
    if not given.is_absolute() and base_dir is not None:
        tried.insert(0, Path(base_dir) / given)
    for option in tried:
        if option.exists():
            try:
                text = read_regular(option, MAX_MINIGRID_LAYOUT_BYTES).decode("utf-8-sig")
            except FileRefused as exc:
                raise ValueError(f"layout file {exc}") from None
            except OSError as exc:
                raise ValueError(f"cannot read layout file {str(option)!r}: {exc}") from None
            except UnicodeDecodeError:
                raise ValueError(f"layout file {str(option)!r} is not UTF-8 text") from None
            return parse_minigrid_layout(text, path=str(option))
    looked = ", ".join(repr(str(p)) for p in tried)
    raise ValueError(f"layout file {spec!r} not found (looked for {looked})")
