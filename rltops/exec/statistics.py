"""Execution statistics from the engines: each TOP's executions as the trial loops record them.

Every executor keeps one :class:`ExecutionLog`.  Its loop records an execution (a segment:
from the step the TR-tree hands a TOP control to its +1, its −1, or its interruption) as a
row of integers — the TOP, the high-level state it started in, the one it ended in, the
outcome, the primitive steps — and the log counts identical rows, so that a run of a million
steps keeps a few hundred keys.  :meth:`ExecutionLog.table` turns the counts into the
:class:`~rltops.learning.top_stats.StatisticsTable` a run saves beside its Q-modules
(``top_stats.json``).  The tabular kernel fills its rows in a preallocated buffer
(:mod:`rltops.exec.kernel`, ``Scratch.segments``), the continuous loop likewise
(:mod:`rltops.exec.linear_loop`), the neural executor from its Python loop; the outcome codes
are the kernel's ``SEG_*``.  Recording draws nothing and changes nothing a trial learns.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass

import numpy as np

from rltops.exec import kernel as K
from rltops.learning.top_stats import Execution, Outcome, StatisticsTable
from rltops.model import Atom, Top

__all__ = ["OUTCOME_NAMES", "ExecutionLog", "TopExecution"]

OUTCOME_NAMES: dict[int, Outcome] = {
    K.SEG_SUCCESS: "success",
    K.SEG_FAILURE: "failure",
    K.SEG_INTERRUPTED: "interrupted",
}
"""The loops' outcome codes by name."""

PENDING_ROWS = 1 << 18
"""Recorded executions kept as rows (40 bytes each) before they are counted."""


@dataclass(frozen=True)
class TopExecution:
    """Executions of one ground TOP from one labelled state to another with one outcome, counted:
    what a run's TOP-level traces are made of (``rltops learn --traces``, docs/induce.md)."""

    top: str
    """The ground TOP's name (``go24``)."""
    action: Atom
    """The ground TOP as a trace names it: its schema and arguments (``go(r2, r4)``)."""
    outcome: Outcome
    start: frozenset[Atom]
    """The labelled atoms true where it started."""
    end: frozenset[Atom]
    """The labelled atoms true where it ended."""
    count: int
    """How many executions went so (any number of primitive steps each)."""


class ExecutionLog:
    """A run's executions of its TOPs, counted by (TOP index, start, end, outcome, steps)."""

    def __init__(self, tops: Sequence[Top]) -> None:
        self._tops = tuple(tops)
        self._counts: Counter[tuple[int, Hashable, Hashable, int, int]] = Counter()
        self._pending: list[np.ndarray] = []
        self._pending_rows = 0

    def add_tops(self, tops: Sequence[Top]) -> None:
        """More TOPs, after those logged so far (their indices stay)."""
        self._tops = (*self._tops, *tops)

    def __len__(self) -> int:
        """Executions recorded."""
        self._compact()
        return sum(self._counts.values())

    def add(self, k: int, start: Hashable, end: Hashable, outcome: int, steps: int) -> None:
        """One execution of TOP ``k`` from high-level state ``start`` to ``end``."""
        self._counts[(k, start, end, outcome, steps)] += 1

    def add_rows(self, rows: np.ndarray, state_ids: Callable[[np.ndarray], np.ndarray]) -> None:
        """A loop's rows (``SEG_SIZE`` ints each, low-level states), their states mapped to
        high-level ids by ``state_ids`` now, in a copy (the loop reuses its buffer); counted
        later, in bulk (a batch of a compiled loop's trials costs less than counting its rows
        one block at a time would)."""
        if not len(rows):
            return
        mapped = np.array(rows, dtype=np.int64)
        cols = [K.SEG_START, K.SEG_END]
        mapped[:, cols] = state_ids(mapped[:, cols])
        self._pending.append(mapped)
        self._pending_rows += len(mapped)
        if self._pending_rows >= PENDING_ROWS:
            self._compact()

    def _compact(self) -> None:
        """Count the pending rows into the keys."""
        if not self._pending:
            return
        rows = np.concatenate(self._pending)
        self._pending, self._pending_rows = [], 0
        # one int per row in mixed radix, so that counting is a 1-D sort: np.unique over rows
        # sorts structured records, which cost as much as the compiled loop's whole batch
        radix = rows.max(axis=0) + 1
        if float(np.prod(radix.astype(np.float64))) < 2.0**62:
            strides = np.cumprod(np.r_[radix[1:], 1][::-1])[::-1].astype(np.int64)
            packed, counts = np.unique(rows @ strides, return_counts=True)
            keys = (packed[:, None] // strides[None, :]) % radix[None, :]
        else:  # pragma: no cover - more states or steps than one int can pack
            keys, counts = np.unique(rows, axis=0, return_counts=True)
        for key, n in zip(keys.tolist(), counts.tolist(), strict=True):
            self._counts[(key[0], key[1], key[2], key[3], key[4])] += n

    def clear(self) -> None:
        """Forget every execution recorded."""
        self._counts.clear()
        self._pending, self._pending_rows = [], 0

    def table(self, atoms_of: Callable[[Hashable], frozenset[Atom]]) -> StatisticsTable:
        """The statistics of every execution recorded, each state's atoms by ``atoms_of``."""
        self._compact()
        texts: dict[Hashable, frozenset[str]] = {}

        def text(h: Hashable) -> frozenset[str]:
            found = texts.get(h)
            if found is None:
                found = texts[h] = frozenset(str(a) for a in atoms_of(h))
            return found

        pres = [tuple((str(lit.atom), lit.positive) for lit in t.pre) for t in self._tops]
        executions = [
            Execution(
                self._tops[k].name,
                OUTCOME_NAMES[outcome],
                steps,
                text(start),
                text(end),
                pres[k],
                n,
            )
            for (k, start, end, outcome, steps), n in sorted(
                self._counts.items(), key=lambda item: repr(item[0])
            )
        ]
        return StatisticsTable.from_executions(executions)

    def executions(self, atoms_of: Callable[[Hashable], frozenset[Atom]]) -> list[TopExecution]:
        """Every execution recorded, at the TOP level (durations summed out), in an order that
        depends on the atoms' text alone: the same for a seed on every engine and any ``--jobs``."""
        self._compact()
        atoms: dict[Hashable, frozenset[Atom]] = {}
        counts: Counter[tuple[int, int, frozenset[Atom], frozenset[Atom]]] = Counter()
        for (k, start, end, outcome, _steps), n in self._counts.items():
            for h in (start, end):
                if h not in atoms:
                    atoms[h] = atoms_of(h)
            counts[(k, outcome, atoms[start], atoms[end])] += n
        found = [
            TopExecution(
                self._tops[k].name,
                Atom(self._tops[k].schema, self._tops[k].args),
                OUTCOME_NAMES[outcome],
                start,
                end,
                n,
            )
            for (k, outcome, start, end), n in counts.items()
        ]
        return sorted(
            found,
            key=lambda e: (
                e.top,
                e.outcome,
                sorted(str(a) for a in e.start),
                sorted(str(a) for a in e.end),
            ),
        )
