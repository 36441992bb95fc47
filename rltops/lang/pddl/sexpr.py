"""PDDL text → s-expressions: tokens (:class:`Sym`) in lists (:class:`List`), each with its
place in the file.

:func:`_read` scans with one regex and a stack of open lists; :func:`_parse_with_lark`
is the reference, Lark's LALR parser of the grammar ``pddl.lark`` (package data beside
this module).  A test checks that both give the same trees and the same syntax errors,
so no Lark parser is built to read a task.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

from lark import Lark, Token, Transformer
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from rltops.errors import Diagnostic, SourceError
from rltops.lang.diagnose import Unit


class Loc:
    """Where a token or list is: lines and columns from 1, ``end_column`` exclusive (a plain
    class: one is made per token, faster than a named tuple)."""

    __slots__ = ("column", "end_column", "end_line", "line")

    def __init__(self, line: int, column: int, end_line: int, end_column: int) -> None:
        self.line, self.column, self.end_line, self.end_column = line, column, end_line, end_column


@dataclass(frozen=True, slots=True, eq=False)
class Sym:
    """A token: ``kind`` is name, variable, keyword, number or operator; ``text`` lowercased."""

    text: str
    kind: str
    loc: Loc


@dataclass(frozen=True, slots=True, eq=False)
class List:
    """A parenthesised list of nodes (public, as :class:`Sym` and :class:`Loc`: the reader walks them)."""

    items: tuple[Node, ...]
    loc: Loc  # from `(` to `)`

    @property
    def head(self) -> str | None:
        """The text of the first item when it is a token (the list's keyword), else None."""
        first = self.items[0] if self.items else None
        return first.text if isinstance(first, Sym) else None


Node = Sym | List
"""A token or a list: what :func:`parse` gives and the reader walks."""

_KINDS = {
    "NAME": "name",
    "VARIABLE": "variable",
    "KEYWORD": "keyword",
    "NUMBER": "number",
    "OPERATOR": "operator",
}


def _tok_loc(tok: Token) -> Loc:
    return Loc(
        int(tok.line or 1), int(tok.column or 1), int(tok.end_line or 1), int(tok.end_column or 1)
    )


class _ToNodes(Transformer[Token, Any]):
    def start(self, children: list[Any]) -> list[Node]:
        return [_node(c) for c in children]

    def list(self, children: list[Any]) -> List:
        open_, close = children[0], children[-1]
        items = tuple(_node(c) for c in children[1:-1])
        loc = _tok_loc(open_)
        end = _tok_loc(close)
        return List(items, Loc(loc.line, loc.column, end.end_line, end.end_column))


def _node(c: Any) -> Node:
    if isinstance(c, List):
        return c
    assert isinstance(c, Token)
    return Sym(str(c.value).lower(), _KINDS[c.type], _tok_loc(c))


@cache
def _parser() -> Lark:
    grammar = resources.files("rltops.lang.pddl").joinpath("pddl.lark").read_text(encoding="utf-8")
    return Lark(grammar, parser="lalr", lexer="basic", transformer=_ToNodes())


def parse(unit: Unit) -> list[Node]:
    """The file's s-expressions (public: the reader's entry point), by :func:`_read` (Lark's
    parser of ``pddl.lark`` gives the same trees, a test checks; building it costs more than
    reading a task)."""
    return _read(unit)


def _parse_with_lark(unit: Unit) -> list[Node]:
    """The file's s-expressions by Lark's LALR parser of ``pddl.lark`` (the reference)."""
    try:
        nodes: list[Node] = _parser().parse(unit.text)  # type: ignore[assignment]
    except UnexpectedInput as err:
        raise SourceError([_syntax_diag(unit, err)]) from None
    return nodes


# the terminals of pddl.lark as one regex: NUMBER (priority 2) before the names, longest
# operators first; whitespace and comments are skipped in the same match as the next token
# (possessively: a comment never gives back what it took)
_TOKEN = re.compile(
    r"(?:\s+|;[^\n]*+)*+(?:(?P<number>-?[0-9]+(?:\.[0-9]+)?)|(?P<name>[A-Za-z][A-Za-z0-9_\-]*)"
    r"|(?P<variable>\?[A-Za-z][A-Za-z0-9_\-]*)|(?P<keyword>:[A-Za-z][A-Za-z0-9_\-]*)"
    r"|(?P<operator><=|>=|-|=|<|>|\+|\*|/)|(?P<open>\()|(?P<close>\)))"
)
_TRAILING = re.compile(r"(?:\s+|;[^\n]*+)*+\Z")


def _read(unit: Unit) -> list[Node]:
    """The s-expressions of ``pddl.lark`` read with one regex and a stack of open lists."""
    text = unit.text
    match = _TOKEN.match
    pos, line, line_start, end = 0, 1, 0, len(text)
    stack: list[tuple[Loc, list[Node]]] = []
    top: list[Node] = []
    items = top
    while pos < end:
        m = match(text, pos)
        if m is None:
            if _TRAILING.match(text, pos):
                break
            skipped = re.match(r"(?:\s+|;[^\n]*+)*+", text[pos:])
            bad = pos + (skipped.end() if skipped else 0)
            line += text.count("\n", pos, bad)
            line_start = text.rfind("\n", 0, bad) + 1
            col = bad - line_start + 1
            raise SourceError([_bad_character(unit, line, col, text[bad])])
        kind = m.lastgroup
        assert kind is not None
        start = m.start(kind)
        newlines = text.count("\n", pos, start)
        if newlines:
            line += newlines
            line_start = text.rfind("\n", pos, start) + 1
        col = start - line_start + 1
        value = m.group(kind)
        loc = Loc(line, col, line, col + len(value))
        pos = m.end()
        if kind == "open":
            stack.append((loc, items))
            items = []
        elif kind == "close":
            if not stack:
                raise SourceError([unit.diag(loc, _STRAY_CLOSE)])
            opened, outer = stack.pop()
            node = List(tuple(items), Loc(opened.line, opened.column, line, loc.end_column))
            items = outer
            items.append(node)
        else:
            items.append(Sym(value.lower(), kind, loc))
    if stack:
        raise SourceError([_unclosed(unit)])
    return top


# the syntax errors both readers report, worded in one place
_STRAY_CLOSE = "unexpected `)`: it closes no `(`"


def _bad_character(unit: Unit, line: int, col: int, char: str) -> Diagnostic:
    """The error at a character no token starts with."""
    return unit.diag(
        Loc(line, col, line, col + 1),
        f"unexpected character {char!r} (PDDL is made of names, ?variables, "
        ":keywords, numbers and parentheses)",
    )


def _unclosed(unit: Unit) -> Diagnostic:
    """The error of a file that ends inside a list, at the ``(`` most likely left open."""
    line, col = _unclosed_paren(unit.text)
    return unit.diag(
        Loc(line, col, line, col + 1),
        "unexpected end of file: this `(` is never closed (a `)` is missing)",
    )


def _unclosed_paren(text: str) -> tuple[int, int]:
    """(line, column) of the ``(`` most likely missing its ``)`` when ``text`` ends too early.

    That is the innermost ``(`` still open when a later line starts at or left of
    its column (the layout says it should have been closed by then), else the
    innermost one still open at the end.
    """
    stack: list[tuple[int, int]] = []
    suspect: tuple[int, int] | None = None
    for number, raw in enumerate(text.split("\n"), 1):
        body = raw.split(";", 1)[0]
        indent = len(body) - len(body.lstrip())
        if suspect is None and body.strip():
            for line, col in reversed(stack):
                if line < number and col >= indent + 1:
                    suspect = (line, col)
                    break
        for col, ch in enumerate(body, 1):
            if ch == "(":
                stack.append((number, col))
            elif ch == ")" and stack:
                stack.pop()
    if suspect is not None:
        return suspect
    return stack[-1] if stack else (1, 1)


def _syntax_diag(unit: Unit, err: UnexpectedInput) -> Diagnostic:
    """Lark's syntax error as the diagnostic :func:`_read` gives for the same text."""
    if isinstance(err, UnexpectedCharacters):
        line, col = int(err.line), int(err.column)
        text = unit.line(line)
        return _bad_character(unit, line, col, text[col - 1] if 0 < col <= len(text) else "?")
    if isinstance(err, UnexpectedEOF) or (
        isinstance(err, UnexpectedToken) and err.token.type == "$END"
    ):
        return _unclosed(unit)
    assert isinstance(err, UnexpectedToken)
    tok = err.token
    loc = _tok_loc(tok)
    if tok.type == "RPAR":
        return unit.diag(loc, _STRAY_CLOSE)
    return unit.diag(loc, f"unexpected {tok.value!r}")  # pragma: no cover - grammar is total
