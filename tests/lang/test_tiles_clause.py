"""The ``tiles(…)`` clause: a TOP's own tile coding, parsed, checked, formatted, and tiled."""

from __future__ import annotations

from pathlib import Path

import pytest

import rltops
from rltops.envs.features import RealFeature
from rltops.errors import SourceError
from rltops.exec import Engine, ExecutorConfig
from rltops.exec.continuous import ContinuousExecutor, TilingDefaults, tile_coding_for
from rltops.lang.format import format_domain, format_file
from rltops.lang.parser import parse_file_text
from rltops.lang.pddl.writer import domain_to_pddl
from rltops.learning import ModuleMismatchError
from tests.continuous.lineworld import LINE_TOPS, LineWorld

SOURCE = """domain car
type Side = {L, R}
predicate swinging
predicate charged
predicate at_goal
predicate pushed(s: Side)
top rock pre true post swinging tiles(tilings = 4)
top climb pre swinging and charged post at_goal sees position, velocity
    tiles(tilings = 16, resolution = "10, 10", memory = 8192)
top push(s: Side) pre true post pushed(s) tiles(resolution = 3, memory = 0)
top coast pre swinging post charged
goal over = at_goal
environment mountain_car(tilings = 8, resolution = "8, 8", memory = 4096)
"""

CANONICAL = """domain car
type Side = {L, R}
predicate swinging
predicate charged
predicate at_goal
predicate pushed(s: Side)
top rock pre true post swinging tiles(tilings = 4)
top climb
    pre  swinging and charged
    post at_goal
    sees position, velocity
    tiles(tilings = 16, resolution = "10, 10", memory = 8192)
top push(s: Side)
    pre  true
    post pushed(s)
    tiles(resolution = 3, memory = 0)
top coast pre swinging post charged
goal over = at_goal
environment mountain_car(tilings = 8, resolution = "8, 8", memory = 4096)
"""


def test_the_clause_reaches_its_schema_and_every_ground_top() -> None:
    domain = rltops.loads(SOURCE, name="car.tops")
    schemas = {s.name: s for s in domain.schemas}
    assert schemas["climb"].tiles == (("tilings", 16), ("resolution", "10, 10"), ("memory", 8192))
    assert schemas["climb"].sees == ("position", "velocity")
    assert schemas["rock"].tiles == (("tilings", 4),)  # without `sees`
    assert schemas["coast"].tiles == ()
    assert schemas["coast"].tiles_span is None
    span = schemas["climb"].tiles_span
    assert span is not None
    assert (span.path, span.line, span.column, span.end_line, span.end_column) == (
        "car.tops",
        9,
        5,
        9,
        62,
    )
    assert {t.name: t.tiles for t in domain.tops} == {
        "rock": (("tilings", 4),),
        "climb": (("tilings", 16), ("resolution", "10, 10"), ("memory", 8192)),
        "push(L)": (("resolution", 3), ("memory", 0)),
        "push(R)": (("resolution", 3), ("memory", 0)),
        "coast": (),
    }


def test_a_domain_without_the_clause_is_unchanged() -> None:
    domain = rltops.loads(LINE_TOPS)
    assert all(t.tiles == () for t in domain.tops)
    assert all(s.tiles == () and s.tiles_span is None for s in domain.schemas)
    out = format_file(parse_file_text(LINE_TOPS, "line.tops"))
    assert "tiles" not in out
    assert rltops.loads(out) == domain


def test_the_span_does_not_count_when_comparing() -> None:
    one = rltops.loads(SOURCE, name="a.tops")
    other = rltops.loads("\n" + SOURCE, name="b.tops")
    assert one == other


def test_fmt_writes_the_canonical_form_and_is_a_fixed_point() -> None:
    out = format_file(parse_file_text(SOURCE, "car.tops"))
    assert out == CANONICAL
    assert format_file(parse_file_text(out, "car.tops")) == out
    assert rltops.loads(out) == rltops.loads(SOURCE)


def test_fmt_canonicalises_the_values_and_keeps_their_order() -> None:
    messy = (
        "domain d\npredicate a\n"
        "top t pre true post a tiles (  memory=0100 ,resolution= lots,tilings =2 )\n"
    )
    out = format_file(parse_file_text(messy, "d.tops"))
    assert out == (
        'domain d\npredicate a\ntop t pre true post a tiles(memory = 100, resolution = "lots", '
        "tilings = 2)\n"
    )
    assert format_file(parse_file_text(out, "d.tops")) == out


def test_a_long_one_line_top_is_wrapped_with_the_clause_last() -> None:
    text = "domain d\npredicate a\npredicate b\ntop t pre a post b sees x, y tiles(tilings = 2)\n"
    assert format_file(parse_file_text(text, "d.tops")) == text  # fits: one line
    long = text.replace("tilings = 2", "tilings = 2, resolution = " + '"' + "9, " * 20 + '9"')
    assert format_file(parse_file_text(long, "d.tops")) == (
        "domain d\npredicate a\npredicate b\ntop t\n    pre  a\n    post b\n    sees x, y\n"
        '    tiles(tilings = 2, resolution = "' + "9, " * 20 + '9")\n'
    )


def test_an_empty_clause_means_the_defaults_and_is_dropped_by_fmt() -> None:
    text = "domain d\npredicate a\ntop t pre true post a tiles()\n"
    assert rltops.loads(text).tops[0].tiles == ()
    assert (
        format_file(parse_file_text(text, "d.tops"))
        == "domain d\npredicate a\ntop t pre true post a\n"
    )


def test_the_model_prints_and_reads_back() -> None:
    domain = rltops.loads(SOURCE)
    printed = format_domain(domain)
    assert 'tiles(tilings = 16, resolution = "10, 10", memory = 8192)' in printed
    assert rltops.loads(printed) == domain


def test_pddl_export_ignores_the_clause() -> None:
    domain = rltops.loads(SOURCE)
    plain = rltops.loads(SOURCE.replace("tiles(", "# tiles("))
    assert domain_to_pddl(domain) == domain_to_pddl(plain)


def test_fmt_refuses_a_number_no_float_holds() -> None:
    text = "domain d\npredicate a\ntop t pre true post a tiles(tilings = 1e400)\n"
    with pytest.raises(SourceError) as err:
        format_file(parse_file_text(text, "d.tops"))
    assert str(err.value) == (
        "d.tops:3:39: error: number 1e400 is too large for a floating-point value\n"
        "top t pre true post a tiles(tilings = 1e400)\n"
        "                                      ^~~~~"
    )


def test_tiles_is_a_reserved_word() -> None:
    with pytest.raises(SourceError) as err:
        rltops.loads("domain d\npredicate tiles\n", name="d.tops")
    assert str(err.value) == (
        "d.tops:2:11: error: `tiles` is a reserved word and cannot be used as a name\n"
        "predicate tiles\n"
        "          ^~~~~"
    )


def test_the_clause_without_parentheses_is_a_syntax_error() -> None:
    with pytest.raises(SourceError) as err:
        rltops.loads("domain d\npredicate a\ntop t pre true post a tiles tilings = 2\n", "d.tops")
    assert str(err.value) == (
        "d.tops:3:29: error: expected `(`, found name 'tilings'\n"
        "top t pre true post a tiles tilings = 2\n"
        "                            ^~~~~~~"
    )


_HEAD = "domain d\npredicate a\ntop t pre true post a "
_KEYS = "the keys are tilings, resolution and memory"
_RES = 'must be an integer ≥ 1 or a string such as "8, 8"'


@pytest.mark.parametrize(
    ("clause", "column", "width", "message"),
    [
        (
            "tiles(tiling = 2)",
            29,
            6,
            f"unknown tiles argument 'tiling' of TOP 't': {_KEYS} (did you mean 'tilings'?)",
        ),
        ("tiles(size = 2)", 29, 4, f"unknown tiles argument 'size' of TOP 't': {_KEYS}"),
        (
            "tiles(tilings = 2, tilings = 3)",
            42,
            7,
            "tiles argument 'tilings' of TOP 't' is given twice",
        ),
        (
            "tiles(tilings = 0)",
            29,
            7,
            "tiles argument 'tilings' of TOP 't' must be an integer ≥ 1, not 0",
        ),
        (
            "tiles(tilings = 2.5)",
            29,
            7,
            "tiles argument 'tilings' of TOP 't' must be an integer ≥ 1, not 2.5",
        ),
        (
            "tiles(tilings = true)",
            29,
            7,
            "tiles argument 'tilings' of TOP 't' must be an integer ≥ 1, not true",
        ),
        (
            'tiles(tilings = "8")',
            29,
            7,
            "tiles argument 'tilings' of TOP 't' must be an integer ≥ 1, not \"8\"",
        ),
        (
            "tiles(memory = -1)",
            29,
            6,
            "tiles argument 'memory' of TOP 't' must be an integer ≥ 0, not -1",
        ),
        (
            "tiles(memory = big)",
            29,
            6,
            "tiles argument 'memory' of TOP 't' must be an integer ≥ 0, not big",
        ),
        ("tiles(resolution = 0)", 29, 10, f"tiles argument 'resolution' of TOP 't' {_RES}, not 0"),
        (
            "tiles(resolution = 1.5)",
            29,
            10,
            f"tiles argument 'resolution' of TOP 't' {_RES}, not 1.5",
        ),
        (
            "tiles(resolution = false)",
            29,
            10,
            f"tiles argument 'resolution' of TOP 't' {_RES}, not false",
        ),
        (
            "tiles(resolution = 1e400)",
            42,
            5,
            "number 1e400 is too large for a floating-point value",
        ),
    ],
)
def test_every_mistake_is_shown_at_its_key(
    clause: str, column: int, width: int, message: str
) -> None:
    line = f"top t pre true post a {clause}"
    with pytest.raises(SourceError) as err:
        rltops.loads(_HEAD + clause + "\n", name="d.tops")
    caret = " " * (column - 1) + "^" + "~" * (width - 1)
    assert str(err.value) == f"d.tops:3:{column}: error: {message}\n{line}\n{caret}"


def test_every_mistake_of_a_file_is_reported_at_once() -> None:
    text = (
        _HEAD + "tiles(tiling = 2, memory = -1)\ntop u pre a post a tiles(memory = 1, memory = 2)\n"
    )
    with pytest.raises(SourceError) as err:
        rltops.loads(text, name="d.tops")
    assert [(d.span.line, d.span.column) for d in err.value.diagnostics] == [
        (3, 29),
        (3, 41),
        (4, 38),
    ]


def test_a_resolution_text_is_accepted_unread() -> None:
    # what "10, 10" or "velocity: 12" means is the executor's to check, against the world
    for value in ('"10, 10"', '"velocity: 12"', '"nonsense"', "bare"):
        domain = rltops.loads(_HEAD + f"tiles(resolution = {value})\n")
        assert domain.tops[0].tiles == (("resolution", value.strip('"')),)


# -- the executor's tile codings ----------------------------------------------------------------


def _line(tmp_path: Path, clause: str) -> rltops.Domain:
    path = tmp_path / "line.tops"
    text = LINE_TOPS.replace("post right_half\n", f"post right_half {clause}\n")
    assert clause in text
    path.write_text(text, encoding="utf-8")
    return rltops.load(path)


def test_a_top_tiles_as_it_chooses_and_the_others_as_the_defaults(tmp_path: Path) -> None:
    domain = _line(tmp_path, "tiles(tilings = 4, resolution = 2)")
    ex = ContinuousExecutor(domain, "end", LineWorld(), ExecutorConfig(engine=Engine.PYTHON))
    codings = {t.name: ex.codings[k] for k, t in enumerate(ex.tops)}
    assert (codings["go_mid"].tilings, codings["go_mid"].resolutions) == (4, (2,))
    for other in ("go_end", "idle"):
        assert (codings[other].tilings, codings[other].resolutions) == (8, (4,))
    ex.trials(2)  # and it learns


def test_the_clause_overrides_the_environment_line_key_by_key(tmp_path: Path) -> None:
    path = tmp_path / "line.tops"
    text = LINE_TOPS.replace("post right_half\n", "post right_half tiles(memory = 64)\n")
    path.write_text(text + 'environment line(tilings = 2, resolution = "x: 3")\n', encoding="utf-8")
    domain = rltops.load(path)
    ex = ContinuousExecutor(domain, "end", LineWorld(), ExecutorConfig(engine=Engine.PYTHON))
    codings = {t.name: ex.codings[k] for k, t in enumerate(ex.tops)}
    mine = codings["go_mid"]
    assert (mine.tilings, mine.resolutions, mine.memory) == (2, (3,), 64)
    assert codings["go_end"].memory != 64
    assert (codings["go_end"].tilings, codings["go_end"].resolutions) == (2, (3,))


def test_a_resolution_the_world_cannot_take_is_an_error_at_the_clause(tmp_path: Path) -> None:
    domain = _line(tmp_path, 'tiles(resolution = "3, 3")')
    with pytest.raises(SourceError) as err:
        ContinuousExecutor(domain, "end", LineWorld(), ExecutorConfig(engine=Engine.PYTHON))
    assert str(err.value) == (
        f"{tmp_path / 'line.tops'}:7:43: error: TOP go_mid: resolution '3, 3' gives 2 sizes; "
        "it sees 1 feature (x)\n"
        'top go_mid pre true       post right_half tiles(resolution = "3, 3")\n'
        "                                          ^~~~~~~~~~~~~~~~~~~~~~~~~~"
    )


def test_a_resolution_naming_an_unknown_feature_is_an_error_at_the_clause(tmp_path: Path) -> None:
    domain = _line(tmp_path, 'tiles(resolution = "y: 3")')
    with pytest.raises(
        SourceError, match=r"line.tops:7:43: error: TOP go_mid: resolution names 'y'"
    ):
        ContinuousExecutor(domain, "end", LineWorld(), ExecutorConfig(engine=Engine.PYTHON))


CAR = (RealFeature("position", -1.2, 0.5, 8), RealFeature("velocity", -0.07, 0.07, 8))


@pytest.mark.parametrize(
    ("clause", "resolutions"),
    [
        ('sees velocity tiles(resolution = "12")', (12,)),  # the features it sees, in order
        ('sees velocity, position tiles(resolution = "3, 4")', (3, 4)),
        ('sees velocity, position tiles(resolution = "velocity: 3")', (3, 5)),
        ("tiles(resolution = 2)", (2, 2)),
        ("tiles(tilings = 2)", (5, 6)),  # the environment line's sizes
    ],
)
def test_a_resolution_counts_the_features_the_top_sees(
    clause: str, resolutions: tuple[int, ...]
) -> None:
    domain = rltops.loads(_HEAD + clause + "\n")
    defaults = TilingDefaults(resolution=(("position", 5), ("velocity", 6)))
    coding, cols = tile_coding_for(domain.tops[0], CAR, defaults, domain)
    assert coding.resolutions == resolutions
    assert len(cols) == len(resolutions)


def test_a_module_saved_with_the_default_coding_is_refused_by_the_top_s_own(
    tmp_path: Path,
) -> None:
    config = ExecutorConfig(engine=Engine.PYTHON)
    first = ContinuousExecutor(rltops.loads(LINE_TOPS), "end", LineWorld(), config, rng=1)
    first.trials(3)
    domain = _line(tmp_path, "tiles(tilings = 4)")
    with pytest.raises(ModuleMismatchError, match="tiled by 8 tilings of x"):
        ContinuousExecutor(domain, "end", LineWorld(), config, library=first.library)
