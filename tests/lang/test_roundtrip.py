"""parse → format → parse gives an equal model: the shipped domains and generated ones."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

import rltops
from rltops.lang import parse_file
from rltops.lang.format import format_domain, format_file
from rltops.lang.parser import parse_file_text

from .strategies import Generated, domains

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "domains").glob("*.tops"))
GENERATED = settings(
    max_examples=60,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)


def comments_of(text: str) -> list[str]:
    return [c.text for c in parse_file_text(text, "<text>").comments]


def test_the_domains_folder_is_not_empty() -> None:
    assert len(SHIPPED) >= 3


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_format_domain_round_trips(path: Path) -> None:
    domain = rltops.load(str(path))
    text = format_domain(domain)
    again = rltops.loads(text, name=str(path))
    assert again == domain
    assert again.tops == domain.tops
    assert format_domain(again) == text


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_files_are_formatted(path: Path) -> None:
    source = path.read_text(encoding="utf-8")
    assert format_file(parse_file(str(path))) == source


def scramble(source: str) -> str:
    """The same declarations with a messy layout: odd indents, clause breaks, spaced commas."""
    out = []
    for line in source.split("\n"):
        if not line.lstrip().startswith("#"):
            line = re.sub(r"^(top|goal|predicate)\b", r"  \1 ", line)
            line = re.sub(r" (pre|post|effects|where) ", r"\n        \1   ", line)
            parts = line.split('"')  # commas inside strings are the string's own
            parts[::2] = [part.replace(", ", " ,  ") for part in parts[::2]]
            line = '"'.join(parts)
        out.append(line)
    return "\n".join(out)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_fmt_restores_a_scrambled_layout(path: Path) -> None:
    source = path.read_text(encoding="utf-8")
    messy = scramble(source)
    assert messy != source
    assert rltops.loads(messy, name=str(path)) == rltops.load(str(path))
    assert format_file(parse_file_text(messy, str(path))) == source


def test_a_comment_inside_a_declaration_moves_above_it() -> None:
    source = (
        "domain d\n"
        "type R = {a, b}\n"
        "predicate p(x: R)\n"
        "\n"
        "top t(x: R)\n"
        "    # why t exists\n"
        "    pre  p(x)  # trailing\n"
        "    post p(a)\n"
        "# the end\n"
    )
    formatted = format_file(parse_file_text(source, "d.tops"))
    assert formatted == (
        "domain d\n"
        "type R = {a, b}\n"
        "predicate p(x: R)\n"
        "\n"
        "# why t exists\n"
        "# trailing\n"
        "top t(x: R)\n"
        "    pre  p(x)\n"
        "    post p(a)\n"
        "# the end\n"
    )
    assert rltops.loads(formatted) == rltops.loads(source)


def test_one_line_tops_are_aligned_as_a_table_and_blank_lines_kept() -> None:
    source = (
        "domain d\n"
        "type Room = {0, 1, 22}\n"
        "predicate room(r: Room) exclusive\n"
        "\n\n\n"
        "top a pre room(0) post room(1)\n"
        "top long_name pre room(22) post room(0)\n"
        "\n"
        "top b pre room(1)   post   room(22)\n"
    )
    assert format_file(parse_file_text(source, "d.tops")) == (
        "domain d\n"
        "type Room = {0, 1, 22}\n"
        "predicate room(r: Room) exclusive\n"
        "\n"
        "top a          pre room(0)   post room(1)\n"
        "top long_name  pre room(22)  post room(0)\n"
        "\n"
        "top b pre room(1) post room(22)\n"
    )


def check_generated(gen: Generated) -> None:
    domain = rltops.loads(gen.text, name="gen.tops")
    assert (len(domain.types), len(domain.predicates)) == (gen.n_types, gen.n_predicates)
    assert (len(domain.schemas), len(domain.goals)) == (gen.n_schemas, gen.n_goals)
    # the model printed and read back
    text = format_domain(domain)
    assert rltops.loads(text, name="gen.tops") == domain
    assert format_domain(rltops.loads(text)) == text
    # the file reformatted as written: same meaning, same comments, a fixed point
    formatted = format_file(parse_file_text(gen.text, "gen.tops"))
    assert rltops.loads(formatted, name="gen.tops") == domain
    assert sorted(comments_of(formatted)) == sorted(gen.comments)
    assert format_file(parse_file_text(formatted, "gen.tops")) == formatted


@pytest.mark.slow
@GENERATED
@given(domains())
def test_generated_domains_round_trip(gen: Generated) -> None:
    check_generated(gen)


DIAG_FILES = sorted((Path(__file__).parent / "diagnostics").rglob("*.tops"))


@pytest.mark.parametrize("path", DIAG_FILES, ids=lambda p: p.name)
def test_format_file_is_idempotent_on_every_file_that_parses(path: Path) -> None:
    """The broken files of the diagnostics folder too, as long as their syntax is sound."""
    source = path.read_text(encoding="utf-8")
    try:
        once = format_file(parse_file_text(source, path.name))
    except rltops.SourceError:
        return  # a syntax error: nothing to format
    assert comments_of(once) == comments_of(source)
    assert format_file(parse_file_text(once, path.name)) == once
