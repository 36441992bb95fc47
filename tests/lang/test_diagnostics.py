"""Golden diagnostics: every broken file in ``diagnostics/`` and the exact text a user sees.

Each ``NAME.tops`` has a ``NAME.expected`` holding the exact standard error of
``rltops check NAME.tops`` run inside the folder: ``path:line:col: error:
message``, the source line and a caret under the offending token, for every
error of the file.  Files under ``diagnostics/lib/`` are only imported.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import rltops
from rltops.cli import main
from rltops.errors import SourceError

DIAG = Path(__file__).parent / "diagnostics"
CASES = sorted(p.stem for p in DIAG.glob("*.tops"))
HEAD = re.compile(r"^(?P<path>[^\s:]+\.tops):(?P<line>\d+):(?P<col>\d+): error: \S")

# a sample of syntax and semantic cases also run through the command line
CLI_CASES = [
    "syntax_missing_post",
    "syntax_several_errors",
    "syntax_unterminated_string",
    "syntax_unexpected_eof",
    "unknown_type",
    "all_semantic_errors",
    "circular_a",
    "import_broken",
    "missing_import",
]


@pytest.fixture
def in_diag(monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(DIAG)
    return DIAG


def expected(case: str) -> str:
    return (DIAG / f"{case}.expected").read_text(encoding="utf-8")


def test_there_are_enough_cases() -> None:
    assert len(CASES) >= 30


def test_every_case_has_an_expected_file_and_back() -> None:
    tops = {p.stem for p in DIAG.glob("*.tops")}
    golden = {p.stem for p in DIAG.glob("*.expected")}
    assert tops == golden


@pytest.mark.parametrize("case", CASES)
def test_load_reports_exactly(case: str, in_diag: Path) -> None:
    with pytest.raises(SourceError) as info:
        rltops.load(f"{case}.tops")
    assert str(info.value) + "\n" == expected(case)


@pytest.mark.parametrize("case", CASES)
def test_every_diagnostic_has_position_line_and_caret(case: str, in_diag: Path) -> None:
    with pytest.raises(SourceError) as info:
        rltops.load(f"{case}.tops")
    for diag in info.value.diagnostics:
        lines = diag.render().split("\n")
        m = HEAD.match(lines[0])
        assert m, lines[0]
        assert (int(m["line"]), int(m["col"])) == (diag.span.line, diag.span.column)
        if len(lines) > 1:  # only an empty file has no source line to show
            source, caret = lines[1], lines[2]
            assert (
                source
                == Path(m["path"]).read_text(encoding="utf-8").split("\n")[diag.span.line - 1]
            )
            assert re.fullmatch(r"[ \t]*\^~*", caret), caret
            assert len(caret) - len(caret.lstrip()) == diag.span.column - 1
            # the caret never runs past the end of its line (one past, for end of file)
            assert len(caret) <= len(source) + 1


@pytest.mark.parametrize("case", CASES)
def test_loads_reports_the_same_text(case: str, in_diag: Path) -> None:
    text = (DIAG / f"{case}.tops").read_text(encoding="utf-8")
    with pytest.raises(SourceError) as info:
        rltops.loads(text, name=f"{case}.tops")
    assert str(info.value) + "\n" == expected(case)


@pytest.mark.parametrize("case", CLI_CASES)
def test_check_prints_the_diagnostics_and_exits_1(
    case: str, in_diag: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["check", f"{case}.tops"])
    out, err = capsys.readouterr()
    assert code == 1
    assert out == ""
    assert err == expected(case)
    assert "Traceback" not in err


def test_check_reports_every_broken_file_and_the_good_ones(
    in_diag: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = "../../../domains/five_rooms.tops"
    code = main(["check", "duplicate_type.tops", good, "wrong_arity.tops"])
    out, err = capsys.readouterr()
    assert code == 1
    assert out == f"{good}: ok — domain five_rooms: 1 type, 1 predicate, 8 ground TOPs, 2 goals\n"
    assert err == expected("duplicate_type") + expected("wrong_arity")


def test_several_syntax_errors_come_from_one_run(in_diag: Path) -> None:
    with pytest.raises(SourceError) as info:
        rltops.load("syntax_several_errors.tops")
    assert [d.span.line for d in info.value.diagnostics] == [3, 4, 5, 7]


def test_all_semantic_errors_come_from_one_run(in_diag: Path) -> None:
    with pytest.raises(SourceError) as info:
        rltops.load("all_semantic_errors.tops")
    assert len(info.value.diagnostics) >= 10
    assert len({d.span.line for d in info.value.diagnostics}) >= 8


def test_an_error_two_imports_deep_names_the_whole_chain(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("main.tops").write_text('domain main\nimport "lib/mid.tops"\n', encoding="utf-8")
    Path("lib").mkdir()
    Path("lib/mid.tops").write_text('# middle\nimport "deep.tops"\n', encoding="utf-8")
    Path("lib/deep.tops").write_text("predicate room(r: Nowhere)\n", encoding="utf-8")
    with pytest.raises(SourceError) as info:
        rltops.load("main.tops")
    assert str(info.value) == (
        "lib/deep.tops:1:19: error: unknown type 'Nowhere'\n"
        "predicate room(r: Nowhere)\n"
        "                  ^~~~~~~\n"
        "lib/mid.tops:2:1: note: imported from here\n"
        'import "deep.tops"\n'
        "^~~~~~~~~~~~~~~~~~\n"
        "main.tops:2:1: note: imported from here\n"
        'import "lib/mid.tops"\n'
        "^~~~~~~~~~~~~~~~~~~~~"
    )
    # the error itself is still the first line, at its own file and position
    assert info.value.first.span.path == "lib/deep.tops"
