"""The PDDL reader's own s-expression scanner gives exactly what Lark's parser of pddl.lark gives."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rltops.errors import SourceError
from rltops.lang.diagnose import Unit
from rltops.lang.pddl import sexpr

from .helpers import SHARED

HERE = Path(__file__).resolve().parent
FILES = sorted(HERE.glob("fixtures/*.pddl")) + sorted(HERE.glob("diagnostics/*/*.pddl"))


def _dump(node: object) -> object:
    if isinstance(node, sexpr.List):
        loc = node.loc
        return (
            "list",
            loc.line,
            loc.column,
            loc.end_line,
            loc.end_column,
            [_dump(x) for x in node.items],
        )
    assert isinstance(node, sexpr.Sym)
    loc = node.loc
    return (node.text, node.kind, loc.line, loc.column, loc.end_line, loc.end_column)


def _both(text: str) -> tuple[object, object]:
    unit = Unit("t.pddl", text)
    out: list[object] = []
    for read in (sexpr._parse_with_lark, sexpr._read):
        try:
            out.append([_dump(n) for n in read(unit)])
        except SourceError as exc:
            out.append(str(exc))
    return out[0], out[1]


@pytest.mark.parametrize("path", FILES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_files_read_the_same(path: Path) -> None:
    lark, mine = _both(path.read_text(encoding="utf-8"))
    assert mine == lark


def test_shared_files_read_the_same() -> None:
    files = sorted(SHARED.glob("*/*.pddl"))
    if not files:
        pytest.skip("the IPC PDDL files are not there")
    for path in files:
        lark, mine = _both(path.read_text(encoding="utf-8"))
        assert mine == lark, path


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="( )\n\t;?:-=<>+*/.aZ09_x\u00e9", max_size=40))
def test_any_text_reads_the_same(text: str) -> None:
    lark, mine = _both(text)
    assert mine == lark
