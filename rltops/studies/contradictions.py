"""The contradiction report: where the executions a run counted contradict what the domain says.

:func:`contradictions` compares a :class:`~rltops.learning.top_stats.StatisticsTable` with a
:class:`~rltops.model.Domain` and returns one :class:`~rltops.errors.Diagnostic` (severity
``warning``) per contradiction, at the TOP's ``file:line:col``, with the evidence counted and
the clause that would fix it written in ``.tops`` syntax.  Four kinds (docs/contradictions.md):

* **undeclared side effect** — an atom that changed (``+p`` became true, ``-p`` false) in more
  than :attr:`ReportSettings.side_effect_share` of a TOP's successful executions, over at least
  :attr:`ReportSettings.min_successes`, that the TOP's post-condition and effects do not make
  (STRIPS progression: an ``exclusive`` predicate's other atoms going false is declared);
* **declared effect never seen** — an effect literal that no success made change, over at
  least ``min_successes`` successes (an effect that already held at every start reads the same);
* **pre-image conjunct not needed** — a pre-image literal that did not hold where at least
  ``min_successes`` successful executions started (traces and exploratory runs give these;
  an RL-TOPs run only starts a TOP where its pre-image holds);
* **post-condition never reached** — at least :attr:`ReportSettings.min_attempts` decided
  executions and not one success.

Statistics of a TOP the domain does not have are left out (another domain's run), and said in
:func:`unmatched`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rltops.errors import Diagnostic, Span, source_line
from rltops.learning.top_stats import (
    Execution,
    Outcome,
    StatisticsTable,
    TopStatistics,
    load_statistics,
)
from rltops.learning.traces import TraceFile, parse_atom, read_traces
from rltops.model import Domain, Literal, Top, TopSchema, format_condition
from rltops.planning import progress

__all__ = [
    "KINDS",
    "Contradiction",
    "ReportSettings",
    "contradictions",
    "load_evidence",
    "render_report",
    "trace_statistics",
    "unmatched",
]

KINDS = ("side-effect", "unseen-effect", "unneeded-pre", "never-reached")
"""The kinds of contradiction, as ``summary.json`` and the tests name them."""


@dataclass(frozen=True)
class ReportSettings:
    """The report's thresholds (docs/contradictions.md): evidence below them says nothing."""

    side_effect_share: float = 0.5
    """An undeclared change is reported when it happened in more than this share of the
    successes ("most" of them)."""
    min_successes: int = 5
    """Successes a TOP needs before a side effect, an unseen effect or an unneeded pre-image
    literal is reported."""
    min_attempts: int = 5
    """Decided executions (successes + failures) a TOP needs before "never reached" is said."""


@dataclass(frozen=True)
class Contradiction:
    """One place where experience contradicts the domain: what, how much evidence, the fix."""

    top: str
    kind: str
    message: str
    evidence: int
    """Executions that show it."""
    out_of: int
    """Executions it was judged over (successes, or decided executions)."""
    fix: str
    """The TOP written as it would be fixed, in ``.tops`` syntax."""
    span: Span | None

    def diagnostic(self) -> Diagnostic:
        """The contradiction as a warning at the TOP, the fix as a note on its line."""
        span = self.span or Span("<domain>", 1, 1, 1, 1)
        line = source_line(span)
        note = Diagnostic(span, f"fix: {self.fix}", "", severity="note")
        return Diagnostic(span, self.message, line, severity="warning", notes=(note,))

    def to_json(self) -> dict[str, Any]:
        """The entry ``summary.json`` lists under ``contradictions``."""
        where = (
            None if self.span is None else f"{self.span.path}:{self.span.line}:{self.span.column}"
        )
        return {
            "top": self.top,
            "kind": self.kind,
            "message": self.message,
            "evidence": self.evidence,
            "out_of": self.out_of,
            "fix": self.fix,
            "where": where,
        }


def _literal(text: str) -> Literal:
    """A pre-image literal from its text (``p(a)``, ``not p(a)``)."""
    if text.startswith("not "):
        return Literal(parse_atom(text[4:]), False)
    return Literal(parse_atom(text))


def _top_line(
    top: Top, pre: Sequence[Literal], post: Sequence[Literal], effects: Sequence[Literal]
) -> str:
    """A ground TOP in ``.tops`` syntax (one line)."""
    text = f"top {top.name} pre {format_condition(tuple(pre))} post {format_condition(tuple(post))}"
    if effects:
        text += " effects " + ", ".join(str(e) for e in effects)
    return text


def _schema_span(domain: Domain, top: Top) -> Span | None:
    schema: TopSchema | None = next((s for s in domain.schemas if s.name == top.schema), None)
    return schema.span if schema is not None else None


def _declared_change(change: str, top: Top, domain: Domain) -> bool:
    """Whether the TOP's post-condition and effects make this signed change (STRIPS
    progression: deletes, adds, and an exclusive group's other atoms cleared)."""
    atom = parse_atom(change[1:])
    if atom.predicate in domain.static_predicates:
        return True
    if change.startswith("+"):
        return atom in progress(frozenset(), top, domain)
    return atom not in progress(frozenset({atom}), top, domain)


def _for_top(
    top: Top, stats: TopStatistics, domain: Domain, settings: ReportSettings
) -> list[Contradiction]:
    span = _schema_span(domain, top)
    found: list[Contradiction] = []
    pre, post, effects = list(top.pre), list(top.post), list(top.effects)
    n = stats.successes
    if stats.decided >= settings.min_attempts and n == 0:
        found.append(
            Contradiction(
                top.name,
                "never-reached",
                f"TOP {top.name}: its post-condition {format_condition(top.post)} was never "
                f"reached in {stats.decided} decided executions ({stats.failures} left the "
                "pre-image first)",
                stats.decided,
                stats.decided,
                f"check the world, or declare what it reaches: {_top_line(top, pre, post, effects)}",
                span,
            )
        )
    if n < settings.min_successes:
        return found
    for change, count in sorted(stats.changed.items()):
        if count / n <= settings.side_effect_share or _declared_change(change, top, domain):
            continue
        lit = Literal(parse_atom(change[1:]), change.startswith("+"))
        fixed = _top_line(top, pre, post, [*effects, lit])
        found.append(
            Contradiction(
                top.name,
                "side-effect",
                f"TOP {top.name}: undeclared side effect: {lit} after {count} of {n} successful "
                "executions",
                count,
                n,
                fixed,
                span,
            )
        )
    for lit in effects:
        change = ("+" if lit.positive else "-") + str(lit.atom)
        if lit.atom.predicate in domain.static_predicates or stats.changed.get(change, 0):
            continue
        fixed = _top_line(top, pre, post, [e for e in effects if e != lit])
        found.append(
            Contradiction(
                top.name,
                "unseen-effect",
                f"TOP {top.name}: declared effect {lit} never seen in {n} successful executions",
                0,
                n,
                fixed,
                span,
            )
        )
    for text, count in sorted(stats.succeeded_without.items()):
        if count < settings.min_successes:
            continue
        lit = _literal(text)
        if lit not in top.pre:  # counted against another version of the domain
            continue
        fixed = _top_line(top, [p for p in pre if p != lit], post, effects)
        started = stats.started_without.get(text, count)
        found.append(
            Contradiction(
                top.name,
                "unneeded-pre",
                f"TOP {top.name}: pre-image conjunct {lit} not needed: {count} of {started} "
                "executions started without it succeeded",
                count,
                started,
                fixed,
                span,
            )
        )
    return found


def contradictions(
    table: Mapping[str, TopStatistics], domain: Domain, settings: ReportSettings | None = None
) -> list[Contradiction]:
    """Every contradiction between the executions counted and the domain, in the domain's
    order of TOPs (none where the evidence agrees or is too thin)."""
    settings = settings or ReportSettings()
    found: list[Contradiction] = []
    for top in domain.tops:
        stats = table.get(top.name)
        if stats is not None:
            found += _for_top(top, stats, domain, settings)
    return found


def unmatched(table: StatisticsTable | Mapping[str, TopStatistics], domain: Domain) -> list[str]:
    """The TOPs the statistics count that the domain has not (left out of the report)."""
    names = {t.name for t in domain.tops}
    return sorted(t for t in table if t not in names)


def trace_statistics(traces: TraceFile, domain: Domain) -> tuple[StatisticsTable, int]:
    """The statistics of a trace file's steps, each one execution of the ground TOP its action
    names (``schema(args)``): a success where the TOP's post-condition holds after it, else a
    failure; also how many steps name no TOP of the domain (left out)."""
    by_action = {(t.schema, t.args): t for t in domain.tops}
    by_name = {t.name: t for t in domain.tops}
    executions: list[Execution] = []
    unknown = 0
    for step in traces.transitions():
        action = step.action
        top = by_action.get((action.predicate, action.args)) or by_name.get(str(action))
        if top is None:
            unknown += 1
            continue
        before = frozenset(str(a) for a in step.before)
        after = frozenset(str(a) for a in step.after)
        reached = all((str(lit.atom) in after) == lit.positive for lit in top.post)
        pre = tuple((str(lit.atom), lit.positive) for lit in top.pre)
        outcome: Outcome = "success" if reached else "failure"
        executions.append(Execution(top.name, outcome, 1, before, after, pre))
    return StatisticsTable.from_executions(executions), unknown


def load_evidence(path: str | os.PathLike[str], domain: Domain) -> tuple[StatisticsTable, str]:
    """The statistics ``path`` holds — a traces file (JSON Lines, docs/induce.md), a
    ``top_stats.json``, a run's, results or library folder — and a few words on what they are."""
    target = Path(path)
    if target.is_file() and target.suffix in (".jsonl", ".ndjson"):
        table, unknown = trace_statistics(read_traces(target), domain)
        skipped = f"; {unknown} step(s) name no TOP of {domain.name}" if unknown else ""
        return table, f"{sum(s.attempts for s in table.values())} trace steps{skipped}"
    table = load_statistics(target)
    return table, f"{sum(s.attempts for s in table.values())} executions of {len(table)} TOPs"


def render_report(found: Sequence[Contradiction]) -> str:
    """The report as ``rltops`` prints it: each contradiction a warning with its fix."""
    return "\n".join(c.diagnostic().render() for c in found)
