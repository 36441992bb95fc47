"""What the ``.tops`` resolver and the PDDL reader share to word a diagnostic: the file a message
points into (:class:`Unit`), "did you mean" (:func:`suggest`) and counted nouns (:func:`plural`).

One place for both readers, so their messages stay alike.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Protocol

from rltops.errors import Diagnostic, Span
from rltops.lang.source import normalise_newlines

__all__ = ["Unit", "plural", "suggest"]


class _Located(Protocol):
    """A region of a source file, lines and columns from 1 (``end_column`` exclusive): the
    ``.tops`` syntax tree's :class:`~rltops.lang.ast.Loc` or the PDDL reader's token spans."""

    @property
    def line(self) -> int: ...
    @property
    def column(self) -> int: ...
    @property
    def end_line(self) -> int: ...
    @property
    def end_column(self) -> int: ...


class Unit:
    """One source file, its path and its lines: what a diagnostic points at and quotes."""

    __slots__ = ("lines", "path", "text")

    def __init__(self, path: str, text: str) -> None:
        self.path = path
        self.text = text = normalise_newlines(text)  # a lone \r ends a line too
        self.lines = text.split("\n")

    def line(self, n: int) -> str:
        """Line ``n`` (from 1), or ``""`` when there is none."""
        return self.lines[n - 1] if 0 < n <= len(self.lines) else ""

    def span(self, loc: _Located) -> Span:
        """Where ``loc`` is in this file."""
        return Span(self.path, loc.line, loc.column, loc.end_line, loc.end_column)

    def where(self, loc: _Located) -> str:
        """``path:line:column`` of ``loc``, for a message that names another place."""
        return f"{self.path}:{loc.line}:{loc.column}"

    def at(self, loc: _Located, message: str, severity: str = "error") -> Diagnostic:
        """A message about ``loc`` (its whole span), quoting the line it starts on."""
        return Diagnostic(self.span(loc), message, self.line(loc.line), severity)

    def diag(self, loc: _Located, message: str) -> Diagnostic:
        """An error at ``loc``, its span cut to the first line (the caret stays on the line quoted)."""
        line = self.line(loc.line)
        end_col = loc.end_column if loc.end_line == loc.line else len(line) + 1
        return Diagnostic(Span(self.path, loc.line, loc.column, loc.line, end_col), message, line)


def suggest(name: str, known: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the known name closest to a misspelt one, else ``""``."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def plural(n: int, word: str) -> str:
    """``1 argument``, ``2 arguments``: a count and its noun."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"
