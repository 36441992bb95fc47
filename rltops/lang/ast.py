"""The syntax tree of a ``.tops`` file: what was written, where, before any meaning.

Every node carries a :class:`Loc` so that the resolver can point at the
offending token.  Locations have no path; the :class:`FileNode` holds it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal as TypingLiteral
from typing import NamedTuple


class Loc(NamedTuple):
    """Lines and columns from 1; ``end_column`` is exclusive.

    A named tuple rather than a frozen dataclass: the parser makes one per
    token, and a tuple is built several times faster.
    """

    line: int
    column: int
    end_line: int
    end_column: int

    def to(self, other: Loc) -> Loc:
        """The region from the start of ``self`` to the end of ``other``."""
        return Loc(self.line, self.column, other.end_line, other.end_column)


@dataclass(frozen=True, slots=True)
class Ident:
    """A name or an integer as written; ``value`` is canonical (integers without leading zeros)."""

    value: str
    loc: Loc
    is_int: bool = False


@dataclass(frozen=True, slots=True)
class AtomNode:
    """An atom as written, ``p(a, b)``: names not yet resolved against the domain."""

    predicate: Ident
    args: tuple[Ident, ...]
    loc: Loc


@dataclass(frozen=True, slots=True)
class LiteralNode:
    """An atom or its negation (``not p(a)``) as written."""

    atom: AtomNode
    positive: bool
    loc: Loc


@dataclass(frozen=True, slots=True)
class ConditionNode:
    """A conjunction; ``literals`` is empty for ``true``."""

    literals: tuple[LiteralNode, ...]
    loc: Loc


@dataclass(frozen=True, slots=True)
class ParamNode:
    """A parameter ``name: Type`` of a predicate or a TOP schema."""

    name: Ident
    type: Ident


@dataclass(frozen=True, slots=True)
class ConstraintNode:
    """A ``where`` test as written: a literal, or ``x = y`` / ``x != y``."""

    kind: TypingLiteral["literal", "eq", "neq"]
    loc: Loc
    literal: LiteralNode | None = None
    left: Ident | None = None
    right: Ident | None = None


@dataclass(frozen=True, slots=True)
class DomainDecl:
    """``domain NAME``."""

    name: Ident
    loc: Loc


@dataclass(frozen=True, slots=True)
class ImportDecl:
    """``import "path"``, with the path's own location for errors about the file."""

    path: str
    path_loc: Loc
    loc: Loc


@dataclass(frozen=True, slots=True)
class TypeDecl:
    """``type NAME = {constants}``."""

    name: Ident
    constants: tuple[Ident, ...]
    loc: Loc


@dataclass(frozen=True, slots=True)
class PredicateDecl:
    """``predicate NAME(params) modifiers``."""

    name: Ident
    params: tuple[ParamNode, ...]
    modifiers: tuple[Ident, ...]
    loc: Loc
    keys: tuple[tuple[Ident, tuple[Ident, ...]], ...] = ()
    """``exclusive(x, …)`` modifiers: the keyword and the parameter names, in order."""


@dataclass(frozen=True, slots=True)
class FactDecl:
    """``fact a, b, …``: atoms of static predicates that hold."""

    atoms: tuple[AtomNode, ...]
    loc: Loc


@dataclass(frozen=True, slots=True)
class TopDecl:
    """``top NAME(params) where … pre … post …`` with its optional clauses."""

    name: Ident
    params: tuple[ParamNode, ...]
    where: tuple[ConstraintNode, ...]
    pre: ConditionNode
    post: ConditionNode
    effects: tuple[LiteralNode, ...]
    loc: Loc
    cost: Ident | None = None
    """The ``cost N`` clause (``N`` as an integer :class:`Ident`), when written."""
    sees: tuple[Ident, ...] = ()
    """The ``sees f1, f2`` clause: the low-level features its behaviour depends on."""
    tiles: tuple[EnvArgNode, ...] = ()
    """The ``tiles(key = value, …)`` clause's arguments: its own tile coding."""
    tiles_loc: Loc | None = None
    """Where the ``tiles(…)`` clause is (its keyword to its ``)``), when written."""


@dataclass(frozen=True, slots=True)
class GoalDecl:
    """``goal NAME = condition``."""

    name: Ident
    condition: ConditionNode
    loc: Loc


@dataclass(frozen=True, slots=True)
class InitDecl:
    """``init NAME = condition``: a named initial state (positive atoms, or ``true``)."""

    name: Ident
    condition: ConditionNode
    loc: Loc


@dataclass(frozen=True, slots=True)
class ValueNode:
    """An environment argument value: a string, integer, float, boolean or bare name."""

    kind: TypingLiteral["string", "int", "float", "bool", "name"]
    text: str
    loc: Loc


@dataclass(frozen=True, slots=True)
class EnvArgNode:
    """One ``key = value`` argument of an ``environment`` line."""

    key: Ident
    value: ValueNode


@dataclass(frozen=True, slots=True)
class EnvironmentDecl:
    """``environment NAME(key = value, …)``: the world the domain runs in."""

    name: Ident
    args: tuple[EnvArgNode, ...]
    loc: Loc


Decl = (
    DomainDecl
    | ImportDecl
    | TypeDecl
    | PredicateDecl
    | FactDecl
    | TopDecl
    | GoalDecl
    | InitDecl
    | EnvironmentDecl
)


@dataclass(frozen=True, slots=True)
class Comment:
    """A ``#`` comment and where it starts, so the formatter can keep it."""

    line: int
    column: int
    text: str


@dataclass(frozen=True, slots=True)
class FileNode:
    """A parsed file: its declarations in order, its comments, and the source for diagnostics."""

    path: str
    decls: tuple[Decl, ...]
    comments: tuple[Comment, ...]
    source: str
