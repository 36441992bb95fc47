"""Gridworld flags: named true/false atoms that cells switch on or off when the agent stands on them.

A lantern lit at the fireplace and blown out in the windy yard, a key picked up in one room
and dropped in another: ``environment gridworld(layout = …, set = "lit: (2, 5)", clear =
"lit: room 1")`` gives the world a nullary atom ``lit`` that every step onto cell (2, 5) makes
true and every step onto a cell of room 1 makes false.  The world's state is then the agent's
cell *and* its flags, so a TOP's behaviour can change more than the room it ends in — the
side effects a domain must declare (:mod:`rltops.studies.contradictions` reports them when it
does not).

A spec is ``"FLAG: PLACE, PLACE; FLAG: PLACE"``, each place a cell ``(x, y)`` (column and row,
0-based from the top-left, as :meth:`~rltops.envs.gridworld.Gridworld.xy` gives them) or
``room R`` (every cell of that room).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from rltops.errors import UsageError

__all__ = ["MAX_FLAGS", "NO_FLAGS", "FlagMarks", "Place", "parse_marks"]

MAX_FLAGS = 8
"""The most flags one world may have: each doubles the state space (8 flags: × 256)."""

Place = tuple[int, int] | int
"""A cell ``(x, y)`` or a room number (every cell of that room)."""

_PLACE = re.compile(r"\s*(?:\(\s*(\d+)\s*,\s*(\d+)\s*\)|room\s+(\d+))\s*")
_NAME = re.compile(r"[a-z_][a-z0-9_]*\Z")
_RESERVED = frozenset({"x", "y"})  # the gridworld's own features


def _place_text(place: Place) -> str:
    return f"room {place}" if isinstance(place, int) else f"({place[0]}, {place[1]})"


def parse_marks(text: str, what: str) -> tuple[tuple[str, tuple[Place, ...]], ...]:
    """``"lit: (2, 5), room 3; wet: room 1"`` as ``(flag, places)`` pairs, or a one-line
    :class:`~rltops.errors.UsageError` naming ``what`` (the parameter) and the mistake."""
    out: list[tuple[str, tuple[Place, ...]]] = []
    if not text.strip():
        raise UsageError(f"{what}: expected 'FLAG: (x, y), room R; …', not an empty string")
    for part in text.split(";"):
        name, colon, rest = part.partition(":")
        name = name.strip()
        if not colon:
            raise UsageError(f"{what}: expected 'FLAG: places' in {part.strip()!r} (no ':')")
        if not _NAME.match(name):
            raise UsageError(
                f"{what}: {name!r} is not a flag name (lower-case letters, digits and _, "
                "not starting with a digit)"
            )
        if name in _RESERVED:
            raise UsageError(f"{what}: {name!r} is the gridworld's own feature, not a flag name")
        if any(n == name for n, _ in out):
            raise UsageError(f"{what}: flag {name} is named twice (list its places once)")
        places: list[Place] = []
        pos = 0
        while True:
            m = _PLACE.match(rest, pos)
            if m is None:
                found = rest[pos:].strip() or "nothing"
                raise UsageError(
                    f"{what}: expected a cell (x, y) or room R for flag {name}, found {found!r}"
                )
            x, y, room = m.groups()
            places.append(int(room) if room is not None else (int(x), int(y)))
            pos = m.end()
            if pos == len(rest):
                break
            if rest[pos] != ",":
                raise UsageError(
                    f"{what}: expected ',' or ';' after {_place_text(places[-1])} for flag "
                    f"{name}, found {rest[pos:].strip()!r}"
                )
            pos += 1
        out.append((name, tuple(places)))
    return tuple(out)


@dataclass(frozen=True)
class FlagMarks:
    """Which places set and which clear each flag; ``FlagMarks()`` is a world without flags."""

    sets: tuple[tuple[str, tuple[Place, ...]], ...] = ()
    clears: tuple[tuple[str, tuple[Place, ...]], ...] = ()

    @classmethod
    def parse(cls, sets: str | None = None, clears: str | None = None) -> FlagMarks:
        """The marks of an ``environment gridworld(set = "…", clear = "…")`` line."""
        marks = cls(
            parse_marks(sets, "set") if sets is not None else (),
            parse_marks(clears, "clear") if clears is not None else (),
        )
        if len(marks.names) > MAX_FLAGS:
            raise UsageError(
                f"has {len(marks.names)} flags ({', '.join(marks.names)}): at most {MAX_FLAGS}, "
                "since each doubles the world's states"
            )
        return marks

    @property
    def names(self) -> tuple[str, ...]:
        """Every flag set or cleared somewhere, sorted: bit ``i`` of a state's plane is
        ``names[i]``."""
        return tuple(sorted({n for n, _ in self.sets} | {n for n, _ in self.clears}))

    def __bool__(self) -> bool:
        return bool(self.sets or self.clears)

    @property
    def text(self) -> str:
        """The marks canonically (sorted), for cache keys and the state space's id."""

        def side(marks: tuple[tuple[str, tuple[Place, ...]], ...]) -> str:
            return "; ".join(
                f"{n}: {', '.join(_place_text(p) for p in sorted(ps, key=_place_key))}"
                for n, ps in sorted(marks)
            )

        return f"set {side(self.sets)} | clear {side(self.clears)}"

    def masks(
        self, cells: tuple[tuple[int, int], ...], room_of: tuple[int, ...], layout: str
    ) -> tuple[tuple[int, ...], tuple[int, ...]]:
        """Per cell (in ``cells``' order), the bits of the flags stepping on it sets and clears.

        A place that is a wall or outside the grid, a room the layout lacks, or a cell that
        both sets and clears one flag is a one-line :class:`~rltops.errors.UsageError`.
        """
        names = self.names
        index = {c: i for i, c in enumerate(cells)}
        rooms = set(room_of)

        def bits(marks: tuple[tuple[str, tuple[Place, ...]], ...], what: str) -> list[int]:
            out = [0] * len(cells)
            for name, places in marks:
                bit = 1 << names.index(name)
                for place in places:
                    if isinstance(place, int):
                        if place not in rooms:
                            known = ", ".join(map(str, sorted(rooms)))
                            raise UsageError(
                                f"{what}: flag {name}: layout {layout} has no room {place} "
                                f"(rooms: {known})"
                            )
                        hit = [i for i, r in enumerate(room_of) if r == place]
                    elif place in index:
                        hit = [index[place]]
                    else:
                        raise UsageError(
                            f"{what}: flag {name}: {_place_text(place)} is not a free cell of "
                            f"layout {layout}"
                        )
                    for i in hit:
                        out[i] |= bit
            return out

        sets, clears = bits(self.sets, "set"), bits(self.clears, "clear")
        for i, (s, c) in enumerate(zip(sets, clears, strict=True)):
            if s & c:
                both = [n for b, n in enumerate(names) if s & c & (1 << b)]
                raise UsageError(
                    f"flag {both[0]}: cell {_place_text(cells[i])} both sets and clears it"
                )
        return tuple(sets), tuple(clears)


def _place_key(place: Place) -> tuple[int, int, int]:
    return (0, place, 0) if isinstance(place, int) else (1, place[0], place[1])


NO_FLAGS = FlagMarks()
"""A world of rooms only: no flag set or cleared anywhere."""
