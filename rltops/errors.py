"""The one exception root of rltops, and source diagnostics.

Every error a user can cause derives from :class:`RltopsError`; the CLI prints
``str(error)`` and exits 1, so messages must read well on their own.  Errors
about a ``.tops`` file carry :class:`Diagnostic` objects that render as
``path:line:col: error: message`` followed by the source line and a caret.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "COMMAND_LINE_EXIT",
    "CommandLineError",
    "Diagnostic",
    "RltopsError",
    "SourceError",
    "Span",
    "UsageError",
]


@dataclass(frozen=True, slots=True, order=True)
class Span:
    """A region of one source file; lines and columns count from 1, ``end_column`` is exclusive."""

    path: str
    line: int
    column: int
    end_line: int
    end_column: int


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One message about one place in a source file."""

    span: Span
    message: str
    source_line: str = field(default="", compare=False)
    severity: str = field(default="error", compare=False)
    notes: tuple[Diagnostic, ...] = field(default=(), compare=False)
    """Follow-up places, rendered after this one (e.g. where its file was imported)."""

    def render(self) -> str:
        """``path:line:col: error: message``, the source line, a caret under the token, then notes."""
        text = self._render_one()
        return "\n".join([text, *(n.render() for n in self.notes)])

    def _render_one(self) -> str:
        head = (
            f"{self.span.path}:{self.span.line}:{self.span.column}: {self.severity}: {self.message}"
        )
        if not self.source_line:
            return head
        line = self.source_line.rstrip("\r\n")
        start = max(self.span.column - 1, 0)
        if self.span.end_line == self.span.line:
            width = max(self.span.end_column - self.span.column, 1)
        else:
            width = max(len(line) - start, 1)
        if len(line) > MAX_SHOWN:  # a long line: only a window around the caret
            left = max(0, min(start - MAX_SHOWN // 2, len(line) - MAX_SHOWN))
            right = left + MAX_SHOWN
            width = max(1, min(width, right - start))
            line = ("…" if left else "") + line[left:right] + ("…" if right < len(line) else "")
            start = start - left + (1 if left else 0)
        # keep tabs so the caret lines up with the source line in a terminal
        prefix = "".join(ch if ch == "\t" else " " for ch in line[:start])
        return f"{head}\n{line}\n{prefix}^{'~' * (width - 1)}"


MAX_SHOWN = 160
"""Characters of a source line a diagnostic shows at most: longer lines are cut around the caret."""


class RltopsError(Exception):
    """Root of every error rltops raises on purpose; the CLI turns it into exit code 1."""

    exit_code = 1
    """The CLI's exit code for it: 1, except a malformed command line (:class:`CommandLineError`)."""


class UsageError(RltopsError):
    """A request that cannot be honoured: unknown goal, bad option value, missing file."""


COMMAND_LINE_EXIT = 2
"""The exit code of a malformed command line, argparse's and Unix tools' convention for usage
errors (every other refusal or failure exits 1)."""


class CommandLineError(UsageError):
    """A command line that is wrong in itself: an option's value outside its range, two options
    that exclude each other (exit code 2, like argparse's own usage errors)."""

    exit_code = COMMAND_LINE_EXIT


class AbstractionWarning(UserWarning):
    """A TOP's ``sees`` claim that its reinforcement contradicts: states it cannot tell apart
    are rewarded differently for the same action."""


class SourceError(RltopsError):
    """One or more diagnostics about source files (``.tops`` or PDDL), sorted by position."""

    def __init__(self, diagnostics: list[Diagnostic] | tuple[Diagnostic, ...]) -> None:
        self.diagnostics: tuple[Diagnostic, ...] = tuple(
            sorted(diagnostics, key=lambda d: (d.span.path, d.span.line, d.span.column))
        )
        super().__init__("\n".join(d.render() for d in self.diagnostics))

    def __reduce__(self) -> tuple[type[SourceError], tuple[tuple[Diagnostic, ...]]]:
        """Rebuilt from its diagnostics, so it crosses from a worker process intact."""
        return (type(self), (self.diagnostics,))

    @property
    def first(self) -> Diagnostic:
        """The earliest diagnostic (they are sorted by position): for one-line reports."""
        return self.diagnostics[0]


def error_at(span: Span | None, message: str) -> RltopsError:
    """An error about a place in a source file: a diagnostic with its line and a caret when
    the place is known (the file is read again for the line), else a one-line usage error."""
    if span is None:
        return UsageError(message)
    return SourceError([Diagnostic(span, message, source_line(span))])


def source_line(span: Span) -> str:
    """The line ``span`` starts on, read again from its file (``""`` when it cannot be read):
    what a diagnostic made after loading quotes."""
    try:
        with open(span.path, encoding="utf-8") as f:
            return next((text for i, text in enumerate(f, 1) if i == span.line), "")
    except (OSError, UnicodeDecodeError):
        return ""
