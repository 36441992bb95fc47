"""ASCII gridworld layouts: ``#`` is a wall, a digit is a free cell of that room.

Layouts ship as package data (``rltops/envs/layouts/NAME.txt``) and are named by
``NAME``; any other layout is a path to a text file.  Mistakes in a layout are
reported as diagnostics inside the layout file, so the caret points at the cell.
"""

from __future__ import annotations

import functools
import hashlib
import os
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

from rltops.errors import Diagnostic, SourceError, Span
from rltops.fileio import FileRefused, read_regular

__all__ = [
    "Layout",
    "LayoutError",
    "load_layout",
    "packaged_layouts",
    "parse_layout",
]

_WALL = "#"
_MAX_DIAGNOSTICS = 10


class LayoutError(SourceError):
    """A layout file that is not a rectangle of ``#`` and digits with at least one free cell."""


@dataclass(frozen=True)
class Layout:
    """A parsed layout; ``rows[y][x]`` is ``'#'`` or a room digit, (0, 0) the top-left cell."""

    name: str
    rows: tuple[str, ...]
    path: str = "<string>"

    @property
    def width(self) -> int:
        """Cells per row."""
        return len(self.rows[0])

    @property
    def height(self) -> int:
        """Number of rows."""
        return len(self.rows)

    def is_wall(self, x: int, y: int) -> bool:
        """Cells outside the grid count as walls, so open borders are closed too."""
        if not (0 <= x < self.width and 0 <= y < self.height):
            return True
        return self.rows[y][x] == _WALL

    def room(self, x: int, y: int) -> int:
        """Room number of a free cell."""
        ch = self.rows[y][x]
        if ch == _WALL:
            raise ValueError(f"({x}, {y}) is a wall")
        return int(ch)

    @property
    def fingerprint(self) -> str:
        """Hash of the grid alone: two files with the same grid index states identically."""
        return hashlib.sha256("\n".join(self.rows).encode("ascii")).hexdigest()[:16]


def _diag(path: str, line: int, column: int, width: int, message: str, text: str) -> Diagnostic:
    return Diagnostic(Span(path, line, column, line, column + width), message, text)


@functools.lru_cache(maxsize=64)
def parse_layout(
    text: str, *, name: str = "<string>", path: str | None = None, quote: bool = True
) -> Layout:
    """Parse layout text; surrounding blank lines and trailing spaces are ignored.

    ``quote=False`` (a layout file a domain names, which may be any file): the diagnostics
    give the place but never the file's content — no source line, no character — so a
    ``layout`` pointing at a secret echoes nothing of it."""
    where = path if path is not None else name
    shown = (lambda line: line) if quote else (lambda line: "")
    lines = text.splitlines()
    first = 0
    while first < len(lines) and not lines[first].strip():
        first += 1
    last = len(lines)
    while last > first and not lines[last - 1].strip():
        last -= 1
    if first == last:
        raise LayoutError([_diag(where, 1, 1, 1, "layout is empty", "")])
    rows = tuple(line.rstrip() for line in lines[first:last])
    diagnostics: list[Diagnostic] = []
    width = len(rows[0])
    for y, row in enumerate(rows):
        lineno = first + y + 1
        if len(row) != width:
            diagnostics.append(
                _diag(
                    where,
                    lineno,
                    1,
                    max(len(row), 1),
                    f"layout row {y} is {len(row)} cells wide, row 0 is {width}: "
                    "every row must be the same width",
                    shown(lines[first + y]),
                )
            )
        for x, ch in enumerate(row):
            if ch != _WALL and not ch.isdigit():
                diagnostics.append(
                    _diag(
                        where,
                        lineno,
                        x + 1,
                        1,
                        f"unknown layout character{f' {ch!r}' if quote else ''}: use '#' "
                        "for a wall and a digit 0-9 for a free cell of that room",
                        shown(lines[first + y]),
                    )
                )
        if len(diagnostics) >= _MAX_DIAGNOSTICS:
            break
    if diagnostics and not quote:  # the first place only: the others would map the file
        first_place = diagnostics[0]
        note = " (the first such place; a layout file's content is never quoted)"
        raise LayoutError([replace(first_place, message=first_place.message + note)])
    if diagnostics:
        raise LayoutError(diagnostics[:_MAX_DIAGNOSTICS])
    if all(ch == _WALL for row in rows for ch in row):
        raise LayoutError(
            [
                _diag(
                    where,
                    first + 1,
                    1,
                    width,
                    "layout has no free cells (only '#')",
                    shown(rows[0]),
                )
            ]
        )
    return Layout(name=name, rows=rows, path=where)


def packaged_layouts() -> tuple[str, ...]:
    """Names of the layouts shipped with rltops."""
    folder = resources.files("rltops.envs").joinpath("layouts")
    return tuple(
        sorted(p.name[: -len(".txt")] for p in folder.iterdir() if p.name.endswith(".txt"))
    )


def _looks_like_path(spec: str) -> bool:
    return "/" in spec or "\\" in spec or spec.endswith(".txt")


MAX_LAYOUT_BYTES = 4 * 1024 * 1024
"""The largest layout file read (a 2,000 × 2,000 grid); larger ones are refused unread."""


def load_layout(spec: str, *, base_dir: str | Path | None = None) -> Layout:
    """A packaged layout by name, or a layout file by path (relative paths from ``base_dir``).

    Raises FileNotFoundError or ValueError (unknown name) with a message that
    can be shown as is; the caller knows where the reference was written.
    """
    if not _looks_like_path(spec):
        resource = resources.files("rltops.envs").joinpath("layouts", f"{spec}.txt")
        if not resource.is_file():
            known = ", ".join(packaged_layouts()) or "none"
            raise ValueError(
                f"no packaged layout {spec!r} (packaged: {known}); "
                "give a file path such as 'layouts/mine.txt' for your own"
            )
        return parse_layout(
            resource.read_text(encoding="utf-8"),
            name=spec,
            path=f"<rltops>/envs/layouts/{spec}.txt",
        )
    candidate = Path(spec).expanduser()
    tried = [candidate]
    if not candidate.is_absolute() and base_dir is not None:
        candidate = Path(base_dir) / candidate
        tried.insert(0, candidate)
    if candidate.suffix != ".txt":
        raise ValueError(f"a layout file is a .txt file, not {spec!r}")
    for option in tried:
        if os.path.lexists(option) and option.exists():
            try:  # a regular file only (a FIFO, /dev/zero: refused unread), capped
                text = read_regular(option, MAX_LAYOUT_BYTES).decode("utf-8-sig")
            except FileRefused as exc:
                raise ValueError(f"layout file {exc}") from None
            except OSError as exc:
                raise ValueError(
                    f"cannot read layout file {str(option)!r}: {exc.strerror or exc}"
                ) from None
            except UnicodeDecodeError:
                raise ValueError(f"layout file {str(option)!r} is not UTF-8 text") from None
            return parse_layout(text, name=spec, path=str(option), quote=False)
    looked = ", ".join(repr(str(p)) for p in tried)
    raise FileNotFoundError(f"layout file {spec!r} not found (looked for {looked})")
