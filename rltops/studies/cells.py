"""Text from definitions, made safe for the reports: Markdown table cells and CSV text cells.

A configuration's label, a title or a sweep's setting is written by whoever wrote the
definition; in ``table.md`` or ``summary.md`` a ``|`` would add a column, a newline a row, and
``[…](…)`` or ``<…>`` a link or HTML; in ``results.csv`` or ``trials.csv`` a cell starting with
``=``, ``+``, ``-``, ``@`` (or a tab or carriage return) is a formula to a spreadsheet.  Every
report writer passes such text through :func:`markdown_cell` or :func:`csv_text`; text without
those characters comes out unchanged, so existing reports keep their bytes.
"""

from __future__ import annotations

import re

__all__ = ["FORMULA_PREFIXES", "csv_text", "markdown_cell"]

_MARKDOWN = re.compile(r"[\\|`<>\[\]]")
_LINE_BREAKS = re.compile(r"[\r\n\v\f\x85\u2028\u2029]+")

FORMULA_PREFIXES = ("=", "+", "-", "@", "\t", "\r")
"""First characters that make a spreadsheet read a cell as a formula (OWASP's list)."""


def markdown_cell(text: object) -> str:
    """``text`` as one Markdown table cell (or heading): line breaks become spaces, and
    ``\\ | ` < > [ ]`` are backslash-escaped, so it can add no column, row, link or HTML."""
    flat = _LINE_BREAKS.sub(" ", str(text))
    return _MARKDOWN.sub(lambda m: "\\" + m.group(0), flat)


def csv_text(text: str) -> str:
    """A CSV text cell a spreadsheet will not run: one starting with a formula prefix
    (:data:`FORMULA_PREFIXES`) gets a leading ``'``; quoting is the :mod:`csv` writer's."""
    return "'" + text if text.startswith(FORMULA_PREFIXES) else text
