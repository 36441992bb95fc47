"""Grounding is bounded: past the limit it stops with an error at the TOP, never exhausts memory."""

from __future__ import annotations

import inspect

import pytest

import rltops
import rltops.lang
from rltops.errors import SourceError
from rltops.strips.grounding import MAX_GROUND_TOPS


def six_parameters(n: int) -> str:
    consts = ", ".join(f"c{i}" for i in range(n))
    params = ", ".join(f"{v}: T" for v in "abcdef")
    return (
        f"domain huge\ntype T = {{{consts}}}\npredicate p({params})\n"
        f"top t({params}) pre true post p(a, b, c, d, e, f)\ngoal g = p(c0, c0, c0, c0, c0, c0)\n"
    )


def test_too_many_ground_tops_stop_at_the_top() -> None:
    # 50 constants, 6 parameters: 15.6 billion groundings without the bound
    with pytest.raises(SourceError) as err:
        rltops.loads(six_parameters(50), name="huge.tops", max_ground_tops=1000)
    assert str(err.value) == (
        "huge.tops:4:5: error: grounding stopped at TOP 't': its parameters give at least "
        "15,625,000,000 ground TOPs (50 × 50 × 50 × 50 × 50 × 50, counted before making any), "
        "more than the 1,000 allowed (0 made so far); narrow its parameters with `where`, or "
        "raise the limit "
        "(rltops.load(path, max_ground_tops=N), --max-ground-tops N)\n"
        "top t(a: T, b: T, c: T, d: T, e: T, f: T) pre true post p(a, b, c, d, e, f)\n"
        "    ^"
    )


def test_bindings_a_where_rejects_count_too() -> None:
    # `where f != f` rejects every binding, but only once all six parameters are bound
    source = six_parameters(40).replace("pre true", "where f != f pre true")
    with pytest.raises(SourceError, match=r"50,001 parameter bindings tried \(50 × the 1,000"):
        rltops.loads(source, name="huge.tops", max_ground_tops=1000)


def test_a_domain_within_the_limit_is_untouched() -> None:
    domain = rltops.loads(six_parameters(3), max_ground_tops=729)
    assert len(domain.tops) == 3**6


def test_a_count_the_where_leaves_uncertain_is_made_until_a_limit() -> None:
    # `where f = a` may leave any number of values of f, so nothing is refused by count
    source = six_parameters(50).replace("pre true", "where f = a pre true")
    with pytest.raises(SourceError, match=r"50,001 parameter bindings tried .*\(980 made so far\)"):
        rltops.loads(source, name="huge.tops", max_ground_tops=1000)


def test_grounding_honours_a_timeout() -> None:
    source = six_parameters(50).replace("pre true", "where f = a pre true")  # not refused by count
    with pytest.raises(
        SourceError, match=r"the --timeout of 0\.01 s ran out \([\d,]+ made so far\)"
    ):
        rltops.lang.loads(source, name="huge.tops", timeout=0.01)


def test_the_package_facade_passes_the_limits_on() -> None:
    """``rltops.load``/``loads`` take the same limits as ``rltops.lang`` (one default)."""
    assert inspect.signature(rltops.loads).parameters["max_ground_tops"].default == MAX_GROUND_TOPS
    with pytest.raises(SourceError, match=r"the --timeout of 0\.01 s ran out"):
        rltops.loads(
            six_parameters(50).replace("pre true", "where f = a pre true"),
            name="huge.tops",
            timeout=0.01,
        )
