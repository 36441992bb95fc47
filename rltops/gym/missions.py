"""MiniGrid and BabyAI mission strings as goals of ``domains/minigrid.tops`` (docs/minigrid.md).

:func:`parse_mission` reads the families' grammar into a :class:`Mission`: stages done in
order ("…, then …", "… and then …", "… after you …"), each a conjunction of requirements
("… and …") over objects named by kind and colour::

    get to the green goal square            ->  at_goal
    open the red door                       ->  open(red)
    pick up the blue box                    ->  holding(box, blue)
    go to the grey key                      ->  facing(key, grey)
    put the yellow ball next to the purple box  ->  beside(ball, yellow, box, purple)
    use the key to open the door and then get to the goal  ->  open(?) ; at_goal

A reference without a colour ("the door", "a ball") is resolved against the world's objects
when the episode's goal is made (:meth:`Mission.resolve`): the one object of that kind, or
the nearest to the agent.  Words the grammar does not know are an error naming them.  No
MiniGrid import here: missions are text, objects are (kind, colour, cell) triples.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from rltops.errors import UsageError
from rltops.model import Atom, Goal, Literal

__all__ = [
    "COLOURS",
    "HEADINGS",
    "KINDS",
    "Mission",
    "MissionError",
    "Ref",
    "Requirement",
    "WorldObject",
    "parse_mission",
]

COLOURS = ("red", "green", "blue", "purple", "yellow", "grey")
"""MiniGrid's colours, as the domain's ``Colour`` type lists them."""
KINDS = ("key", "ball", "box", "door")
"""The kinds a mission names objects by (and ``goal``, the goal square)."""

_ITEMS = ("key", "ball", "box")


class MissionError(UsageError):
    """A mission the grammar cannot read: the message names the words not understood."""


@dataclass(frozen=True)
class Ref:
    """An object named by a mission: its kind and, when given, its colour."""

    kind: str
    colour: str | None = None
    where: str | None = None
    """BabyAI's location relative to the agent at the start: ``front``, ``behind``, ``left``
    or ``right`` (None: anywhere)."""

    def __str__(self) -> str:
        shown = f"the {self.colour + ' ' if self.colour else ''}{self.kind}"
        return shown + (f" {_WHERE_SHOWN[self.where]}" if self.where else "")


@dataclass(frozen=True)
class Requirement:
    """One thing a stage asks for: ``what`` is ``at_goal``, ``open``, ``holding``,
    ``facing`` or ``beside``, over one reference (two for ``beside``)."""

    what: str
    refs: tuple[Ref, ...] = ()


@dataclass(frozen=True)
class WorldObject:
    """An object of the world a reference may resolve to."""

    kind: str
    colour: str
    cell: tuple[int, int]


@dataclass(frozen=True)
class Mission:
    """A parsed mission: its text and its stages, each a conjunction of requirements."""

    text: str
    stages: tuple[tuple[Requirement, ...], ...]

    def resolve(
        self, objects: Sequence[WorldObject], agent: tuple[int, int] = (0, 0), heading: int = 0
    ) -> tuple[Goal, ...]:
        """One ground goal per stage: each reference's colour taken from the world where the
        mission leaves it out (the one such object, or the nearest to ``agent``), among the
        objects at the reference's location (BabyAI's: in front of, behind, left or right of
        the agent facing ``heading``, 0 east … 3 north, as MiniGrid counts)."""
        goals = []
        for i, stage in enumerate(self.stages):
            lits: list[Literal] = []
            for req in stage:
                colours = [self._colour(ref, objects, agent, heading) for ref in req.refs]
                lits.append(Literal(_atom(req, colours)))
            name = f"mission{i}" if len(self.stages) > 1 else "mission"
            goals.append(Goal(name, tuple(dict.fromkeys(lits))))
        return tuple(goals)

    def _colour(
        self, ref: Ref, objects: Sequence[WorldObject], agent: tuple[int, int], heading: int
    ) -> str:
        if ref.colour is not None:
            return ref.colour  # objects are named by kind and colour: the location adds nothing
        if ref.kind == "goal":
            return "green"
        found = [
            o for o in objects if o.kind == ref.kind and _located(o.cell, agent, heading, ref.where)
        ]
        if not found:
            raise MissionError(f"mission {self.text!r}: the world has no {ref.kind} for {ref}")
        best = min(found, key=lambda o: abs(o.cell[0] - agent[0]) + abs(o.cell[1] - agent[1]))
        return best.colour


HEADINGS = ((1, 0), (0, 1), (-1, 0), (0, -1))
"""MiniGrid's headings as steps on its grid: 0 east, 1 south, 2 west, 3 north."""
_WHERE = {
    ("in", "front", "of", "you"): "front",
    ("behind", "you"): "behind",
    ("on", "your", "left"): "left",
    ("on", "your", "right"): "right",
}
_WHERE_SHOWN = {v: " ".join(k) for k, v in _WHERE.items()}


def _located(
    cell: tuple[int, int], agent: tuple[int, int], heading: int, where: str | None
) -> bool:
    """Whether ``cell`` is at ``where`` from the agent at ``agent`` facing ``heading`` (BabyAI's
    test: the sign of the offset along the heading, or across it)."""
    if where is None:
        return True
    dx, dy = cell[0] - agent[0], cell[1] - agent[1]
    fx, fy = HEADINGS[heading % 4]
    ahead, right = dx * fx + dy * fy, dx * -fy + dy * fx
    return {"front": ahead > 0, "behind": ahead < 0, "right": right > 0, "left": right < 0}[where]


def _atom(req: Requirement, colours: list[str]) -> Atom:
    if req.what == "at_goal":
        return Atom("at_goal")
    if req.what == "open":
        return Atom("open", (colours[0],))
    if req.what == "beside":
        a, b = req.refs
        return Atom("beside", (a.kind, colours[0], b.kind, colours[1]))
    return Atom(req.what, (req.refs[0].kind, colours[0]))


# -- the grammar -------------------------------------------------------------------------------

_NO_GOAL = (  # phrases that constrain how, not what: they add no requirement
    ("avoid", "the", "lava"),
    ("find", "the", "opening"),
    ("traverse", "the", "rooms"),
)
_GO = (("get", "to"), ("go", "to"), ("reach",), ("go", "next", "to"))
_PICK = (
    ("pick", "up"),
    ("you", "must", "fetch"),
    ("go", "fetch"),
    ("fetch",),
    ("go", "get"),
    ("get",),
)
_OPEN = (("open",), ("unlock",), ("use", "the", "key", "to", "open"))
_NEAR = (("next", "to"), ("near",))


class _Reader:
    """Words of a mission and where the reading is; every failure names what is left."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.words = re.findall(r"[a-z]+|,", text.lower())
        self.i = 0

    def fail(self, why: str) -> MissionError:
        rest = " ".join(self.words[self.i :]).replace(" ,", ",") or "(the end)"
        return MissionError(f"mission {self.text!r}: cannot read {rest!r}: {why}")

    def at(self, *phrase: str) -> bool:
        return tuple(self.words[self.i : self.i + len(phrase)]) == phrase

    def take(self, *phrase: str) -> bool:
        if self.at(*phrase):
            self.i += len(phrase)
            return True
        return False

    def take_any(self, phrases: Sequence[tuple[str, ...]]) -> bool:
        return any(self.take(*p) for p in phrases)

    @property
    def done(self) -> bool:
        return self.i >= len(self.words)


def _ref(r: _Reader, *, kinds: Sequence[str]) -> Ref:
    """``the|a|an [colour] kind [square]`` (and a locative ``from the C room``)."""
    if not r.take_any((("the",), ("a",), ("an",))):
        raise r.fail("expected `the` or `a` before an object")
    colour = None
    if not r.done and r.words[r.i] in COLOURS:
        colour = r.words[r.i]
        r.i += 1
    if r.done or r.words[r.i] not in kinds:
        raise r.fail(f"expected an object ({', '.join(kinds)})")
    kind = r.words[r.i]
    r.i += 1
    if kind == "goal":
        r.take("square")
    if r.at("from", "the") and r.words[r.i + 3 : r.i + 4] == ["room"]:
        r.i += 4  # "get the red key from the blue room": the key's colour names it already
    where = next((w for phrase, w in _WHERE.items() if r.take(*phrase)), None)
    return Ref(kind, colour, where)


def _clause(r: _Reader) -> list[Requirement]:
    """One instruction; the phrases that ask for nothing give no requirement."""
    for phrase in _NO_GOAL:
        if r.take(*phrase):
            r.take("to")  # "traverse the rooms to get to the goal"
            return [] if not (r.at("get") or r.at("go") or r.at("reach")) else _clause(r)
    if r.take("put"):
        moved = _ref(r, kinds=_ITEMS)
        if not r.take_any(_NEAR):
            raise r.fail("expected `next to` or `near` after the object put")
        target = _ref(r, kinds=_ITEMS)
        return [Requirement("beside", (moved, target))]
    if r.take_any(_OPEN):
        return [Requirement("open", (_ref(r, kinds=("door",)),))]
    if r.take_any(_GO):
        ref = _ref(r, kinds=(*KINDS, "goal"))
        if ref.kind == "goal":
            return [Requirement("at_goal")]
        return [Requirement("facing", (ref,))]
    if r.take_any(_PICK):
        return [Requirement("holding", (_ref(r, kinds=_ITEMS),))]
    raise r.fail("expected an instruction (go to, get to, pick up, open, put … next to)")


def parse_mission(text: str) -> Mission:
    """The mission's stages; a :class:`MissionError` names the words it could not read.

    ``X and Y``: both (one stage); ``X, then Y``, ``X then Y``, ``X and then Y``, ``X, Y``:
    X first, then Y (a new stage); ``X after you Y``: Y first.  "open the red door then the
    blue door" repeats the verb for the object after ``then``.
    """
    r = _Reader(text)
    if r.done:
        raise MissionError("the mission is empty")
    stages: list[list[Requirement]] = [[]]
    after: list[list[Requirement]] | None = None
    last_verb: list[str] = []
    while True:
        if r.at("the") and last_verb:  # "open the red door then the blue door"
            r.words[r.i : r.i] = last_verb
        reqs = _clause(r)
        last_verb = ["open"] if reqs and reqs[-1].what == "open" else []
        stages[-1].extend(reqs)
        if r.done:
            break
        if r.take("after", "you"):
            after, stages = stages, [[]]
            continue
        if r.take(",", "then") or r.take("and", "then") or r.take("then") or r.take(","):
            r.take("and")  # "…, unlock the door and go to the goal": the last "and" joins
            stages.append([])
            continue
        if r.take("and"):
            continue
        raise r.fail("expected `and`, `then` or `,` between instructions")
    if after is not None:
        stages = stages + after
    kept = tuple(tuple(dict.fromkeys(s)) for s in stages if s)
    if not kept:
        raise MissionError(f"mission {text!r} asks for nothing the domain can state")
    return Mission(text, kept)
