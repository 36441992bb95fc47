"""Fuzzing: whatever the text, ``rltops.loads`` returns a Domain or raises RltopsError.

Inputs are the shipped domains mutated (characters and tokens deleted,
inserted, swapped or duplicated), soups of the language's own tokens, and
random text.  Every diagnostic must render as ``name:line:col: error: …`` at a
position inside the text, and any text that loads must survive ``fmt``.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rltops
from rltops.errors import RltopsError, SourceError
from rltops.lang import parser
from rltops.lang.format import format_file
from rltops.lang.parser import parse_file_text

from .strategies import domains

ROOT = Path(__file__).resolve().parents[2]
# the language issue's three domains: exhaustive truncations/deletions of the larger shipped files
# (hexapod, taxi) cost minutes and exercise nothing these do not
_CORE = ("blocks.tops", "five_rooms.tops", "five_rooms_param.tops")
SOURCES = [(ROOT / "domains" / name).read_text(encoding="utf-8") for name in _CORE]
NAME = "fuzz.tops"
TOKEN = re.compile(r'"(?:[^"\\\n]|\\.)*"|#[^\n]*|[A-Za-z_][A-Za-z0-9_\-]*|-?\d+(?:\.\d+)?|!=|\s+|.')
HEAD = re.compile(r"^fuzz\.tops:(\d+):(\d+): error: \S")

FUZZ = settings(
    max_examples=100,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

WORDS = [
    "domain", "import", "type", "predicate", "exclusive", "static", "fact", "top", "where",
    "pre", "post", "effects", "goal", "environment", "and", "not", "true", "false",
    "room", "Room", "go", "a", "b", "x", "0", "1", "-2", "2.5", "1e3", '"five_rooms"',
    '"nowhere.tops"', "(", ")", "{", "}", ",", ":", "=", "!=", "\n", " ", "# c\n", "&", '"',
]  # fmt: skip


def lexer_comments(text: str) -> list[tuple[int, int, str]]:
    """The comments as Lark's own lexer sees them (``dont_ignore``): what the scan must find."""
    return [
        (int(t.line or 0), int(t.column or 0), str(t))
        for t in parser._parser().lex(text, dont_ignore=True)
        if t.type == "COMMENT"
    ]


def check(text: str) -> None:
    """The property every input must have."""
    try:
        domain = rltops.loads(text, name=NAME)
    except SourceError as exc:
        rendered = str(exc)
        assert rendered
        n_lines = text.count("\n") + 1
        for diag in exc.diagnostics:
            if diag.span.path != NAME:
                continue  # an imported file's own diagnostics
            head = diag.render().split("\n", 1)[0]
            m = HEAD.match(head)
            assert m, head
            assert 1 <= int(m[1]) <= n_lines, head
            assert int(m[2]) >= 1, head
        return
    except RltopsError as exc:
        assert str(exc)
        return
    # it loaded: its comments are the lexer's, and formatting keeps its meaning
    node = parse_file_text(text, NAME)
    assert [(c.line, c.column, c.text) for c in node.comments] == lexer_comments(text)
    formatted = format_file(node)
    assert rltops.loads(formatted, name=NAME) == domain


def tokens(text: str) -> list[str]:
    return TOKEN.findall(text)


@st.composite
def mutated(draw: st.DrawFn, sources: st.SearchStrategy[str] | None = None) -> str:
    """A shipped (or given) file after a few random edits of its characters or tokens."""
    toks = tokens(draw(sources if sources is not None else st.sampled_from(SOURCES)))
    for _ in range(draw(st.integers(1, 4))):
        n = len(toks)
        i = draw(st.integers(0, max(n - 1, 0)))
        op = draw(st.sampled_from(["delete", "insert", "swap", "duplicate", "chars"]))
        if op == "delete" and toks:
            del toks[i : i + draw(st.integers(1, 3))]
        elif op == "insert":
            toks.insert(i, draw(st.sampled_from(WORDS)))
        elif op == "swap" and n > 1:
            j = draw(st.integers(0, n - 1))
            toks[i], toks[j] = toks[j], toks[i]
        elif op == "duplicate" and toks:
            toks.insert(i, toks[i])
        elif op == "chars":
            text = "".join(toks)
            k = draw(st.integers(0, len(text)))
            cut = draw(st.integers(0, 3))
            extra = draw(st.text(max_size=3))
            toks = tokens(text[:k] + extra + text[k + cut :])
    return "".join(toks)


@pytest.mark.slow
@FUZZ
@given(mutated())
def test_mutated_shipped_files(text: str) -> None:
    check(text)


@pytest.mark.slow
@FUZZ
@given(mutated(domains().map(lambda g: g.text)))
def test_mutated_generated_domains(text: str) -> None:
    check(text)


@FUZZ
@given(st.lists(st.sampled_from(WORDS), max_size=40).map(" ".join))
def test_token_soup(text: str) -> None:
    check(text)


@FUZZ
@given(st.lists(st.sampled_from(WORDS), max_size=40).map("".join))
def test_glued_token_soup(text: str) -> None:
    check(text)


@FUZZ
@given(st.text(max_size=200))
def test_random_text(text: str) -> None:
    check(text)


@FUZZ
@given(st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=200))
def test_random_printable_text(text: str) -> None:
    check("domain d\n" + text)


@pytest.mark.slow
def test_truncations_of_every_shipped_file() -> None:
    """Every prefix of every shipped file (cut at token boundaries)."""
    for source in SOURCES:
        toks = tokens(source)
        for i in range(len(toks) + 1):
            check("".join(toks[:i]))


@pytest.mark.slow
def test_single_token_deletions_of_every_shipped_file() -> None:
    for source in SOURCES:
        toks = tokens(source)
        for i in range(len(toks)):
            check("".join(toks[:i] + toks[i + 1 :]))
