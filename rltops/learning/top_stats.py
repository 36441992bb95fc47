"""Execution statistics per TOP: what each behaviour really did, counted over executions.

One :class:`TopStatistics` per ground TOP name as the TR-tree's nodes carry it (``go24``),
kept in a :class:`StatisticsTable`.  An *execution* (a segment) starts on the step the tree
hands control to a TOP and ends with one outcome:

* ``success`` — its post-condition holds (the schema's +1);
* ``failure`` — its pre-image stopped holding first (the schema's −1); ``failure_atoms``
  counts the pre-image literals that no longer held;
* ``interrupted`` — neither: the episode ended (goal reached, step limit) or the tree
  chose another TOP while both were undecided.

Over successful executions only, ``durations`` is the histogram of lengths in primitive steps
(so the mean and every quantile stay exact after merging) and ``changed`` counts the signed
atoms that differ between the state the TOP started in and the state it ended in (``+p(a)``
became true, ``-p(a)`` became false) — everything that changed, declared or not: the
contradiction report (:mod:`rltops.studies.contradictions`) decides what is beyond the
declared post-condition and effects.  ``started_without`` and ``succeeded_without`` count,
per pre-image literal, the executions that started where it did *not* hold and the successful
ones among them: never in an RL-TOPs run (a TOP only runs where its pre-image holds), but
traces and exploratory runs give them.

Atoms are their text (``at(taxi,r1)``, :class:`rltops.model.Atom`'s ``str``), so this module
needs no environment and no plan (the ``learning`` layer).  On disk a table is JSON
(:data:`FILE_NAME`, ``top_stats.json``) with a ``format`` and a ``version``; merging is
exact and associative (every field is a count).
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from rltops.errors import RltopsError
from rltops.fileio import FileRefused, atomic_write_text, is_regular, read_regular

__all__ = [
    "FILE_NAME",
    "FORMAT",
    "FORMAT_VERSION",
    "OUTCOMES",
    "Execution",
    "StatisticsError",
    "StatisticsTable",
    "TopStatistics",
    "load_statistics",
    "signed",
]

FORMAT = "rltops-top-stats"
FORMAT_VERSION = 1
FILE_NAME = "top_stats.json"
"""The file a run, a results folder and a Q-library keep their statistics in."""
MAX_STATS_BYTES = 64 * 1024**2
"""A statistics file larger than this is refused unread."""

Outcome = Literal["success", "failure", "interrupted"]
OUTCOMES: tuple[Outcome, ...] = ("success", "failure", "interrupted")


class StatisticsError(RltopsError):
    """A statistics file or folder that cannot be read: missing, damaged or too new."""


def signed(atom: str, became_true: bool) -> str:
    """The text of a change: ``+p(a)`` for an atom that became true, ``-p(a)`` for false."""
    return ("+" if became_true else "-") + atom


def _add(a: Mapping[Any, int], b: Mapping[Any, int]) -> dict[Any, int]:
    """Two count maps summed key by key, sorted by key (zero counts dropped)."""
    total: Counter[Any] = Counter(a)
    total.update(b)
    return {k: total[k] for k in sorted(total) if total[k]}


@dataclass(frozen=True)
class TopStatistics:
    """What one TOP's executions did, counted: the evidence the report and the costs read."""

    attempts: int = 0
    successes: int = 0
    failures: int = 0
    interrupted: int = 0
    failure_atoms: Mapping[str, int] = field(default_factory=dict)
    """Per pre-image literal (``p(a)`` or ``not p(a)``): failures after which it did not hold."""
    durations: Mapping[int, int] = field(default_factory=dict)
    """Length in primitive steps → how many successful executions took it."""
    steps: int = 0
    """Primitive steps spent in the TOP over every execution, whatever its outcome."""
    changed: Mapping[str, int] = field(default_factory=dict)
    """Signed atom (``+p``, ``-p``) → successful executions over which it changed."""
    started_without: Mapping[str, int] = field(default_factory=dict)
    """Pre-image literal → executions started where it did not hold."""
    succeeded_without: Mapping[str, int] = field(default_factory=dict)
    """Pre-image literal → successful executions started where it did not hold."""

    def __post_init__(self) -> None:
        if min(self.attempts, self.successes, self.failures, self.interrupted, self.steps) < 0:
            raise StatisticsError("execution statistics: a negative count")
        if self.successes + self.failures + self.interrupted != self.attempts:
            raise StatisticsError(
                f"execution statistics: {self.successes} successes + {self.failures} failures "
                f"+ {self.interrupted} interrupted is not {self.attempts} attempts"
            )
        if sum(self.durations.values()) != self.successes:
            raise StatisticsError(
                f"execution statistics: {sum(self.durations.values())} durations for "
                f"{self.successes} successes"
            )

    @property
    def decided(self) -> int:
        """Executions that ended in success or failure (the interrupted ones tell neither)."""
        return self.successes + self.failures

    @property
    def success_rate(self) -> float | None:
        """successes / (successes + failures); None when no execution was decided (no
        evidence either way: a caller chooses its prior, e.g. the costs' ``1.0``)."""
        return self.successes / self.decided if self.decided else None

    @property
    def mean_duration(self) -> float | None:
        """Mean length in primitive steps of the successful executions; None without one."""
        if not self.successes:
            return None
        return sum(n * c for n, c in self.durations.items()) / self.successes

    def duration_quantile(self, q: float) -> int | None:
        """The ``q``-quantile (0 ≤ q ≤ 1) of successful lengths, nearest rank (an observed
        length: the smallest with at least ``ceil(q × successes)`` executions at or below it);
        None without a success."""
        if not 0.0 <= q <= 1.0:
            raise ValueError(f"quantile {q} is not in [0, 1]")
        if not self.successes:
            return None
        rank = max(1, math.ceil(q * self.successes))
        seen = 0
        for length in sorted(self.durations):
            seen += self.durations[length]
            if seen >= rank:
                return length
        raise AssertionError("unreachable: the durations sum to the successes")

    def merge(self, other: TopStatistics) -> TopStatistics:
        """Both sets of executions counted together: exact, associative and commutative."""
        return TopStatistics(
            attempts=self.attempts + other.attempts,
            successes=self.successes + other.successes,
            failures=self.failures + other.failures,
            interrupted=self.interrupted + other.interrupted,
            failure_atoms=_add(self.failure_atoms, other.failure_atoms),
            durations=_add(self.durations, other.durations),
            steps=self.steps + other.steps,
            changed=_add(self.changed, other.changed),
            started_without=_add(self.started_without, other.started_without),
            succeeded_without=_add(self.succeeded_without, other.succeeded_without),
        )

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of one TOP (maps sorted; durations as ``[length, count]`` pairs)."""
        return {
            "attempts": self.attempts,
            "successes": self.successes,
            "failures": self.failures,
            "interrupted": self.interrupted,
            "steps": self.steps,
            "durations": [[n, c] for n, c in sorted(self.durations.items())],
            "failure_atoms": dict(sorted(self.failure_atoms.items())),
            "changed": dict(sorted(self.changed.items())),
            "started_without": dict(sorted(self.started_without.items())),
            "succeeded_without": dict(sorted(self.succeeded_without.items())),
        }

    @classmethod
    def from_dict(cls, data: Any, where: str = "statistics") -> TopStatistics:
        """One TOP's statistics from its JSON object; :class:`StatisticsError` if malformed."""
        if not isinstance(data, dict):
            raise StatisticsError(f"{where}: not a JSON object")

        def count(key: str) -> int:
            value = data.get(key, 0)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise StatisticsError(f"{where}: {key!r} is not a count")
            return value

        def counts(key: str) -> dict[str, int]:
            value = data.get(key, {})
            if not isinstance(value, dict) or not all(
                isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value.values()
            ):
                raise StatisticsError(f"{where}: {key!r} is not a map of positive counts")
            return {str(k): int(v) for k, v in sorted(value.items())}

        pairs = data.get("durations", [])
        durations: dict[int, int] = {}
        if not isinstance(pairs, list):
            raise StatisticsError(f"{where}: 'durations' is not a list of [length, count]")
        for pair in pairs:
            if (
                not isinstance(pair, list)
                or len(pair) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in pair)
                or pair[0] < 0
                or pair[1] <= 0
                or pair[0] in durations
            ):
                raise StatisticsError(f"{where}: 'durations' is not a list of [length, count]")
            durations[pair[0]] = pair[1]
        return cls(
            attempts=count("attempts"),
            successes=count("successes"),
            failures=count("failures"),
            interrupted=count("interrupted"),
            steps=count("steps"),
            durations=durations,
            failure_atoms=counts("failure_atoms"),
            changed=counts("changed"),
            started_without=counts("started_without"),
            succeeded_without=counts("succeeded_without"),
        )


@dataclass(frozen=True)
class Execution:
    """One execution of one TOP, as an engine or a trace saw it: the input of
    :meth:`StatisticsTable.from_executions` (atoms as text)."""

    top: str
    outcome: Outcome
    duration: int
    start: frozenset[str]
    """Atoms true where it started."""
    end: frozenset[str]
    """Atoms true where it ended."""
    pre: tuple[tuple[str, bool], ...] = ()
    """Its declared pre-image: (atom, positive) per literal."""
    count: int = 1
    """How many identical executions this one stands for (an engine's log counts them)."""


def _literal_text(atom: str, positive: bool) -> str:
    """A pre-image literal as ``.tops`` writes it: ``p(a)`` or ``not p(a)``."""
    return atom if positive else f"not {atom}"


class StatisticsTable(Mapping[str, TopStatistics]):
    """Statistics by ground TOP name: merged across runs, saved beside the Q-modules."""

    __slots__ = ("_by_top",)

    def __init__(self, by_top: Mapping[str, TopStatistics] | None = None) -> None:
        self._by_top: dict[str, TopStatistics] = dict(sorted((by_top or {}).items()))

    def __getitem__(self, top: str) -> TopStatistics:
        return self._by_top[top]

    def __iter__(self) -> Iterator[str]:
        return iter(self._by_top)

    def __len__(self) -> int:
        return len(self._by_top)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, StatisticsTable):
            return NotImplemented
        return self._by_top == other._by_top

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_json(), sort_keys=True))

    def __repr__(self) -> str:
        return f"StatisticsTable({len(self)} TOPs)"

    def merge(self, other: Mapping[str, TopStatistics]) -> StatisticsTable:
        """Both tables' executions counted together, TOP by TOP (exact and associative)."""
        merged = dict(self._by_top)
        for top, stats in other.items():
            merged[top] = merged[top].merge(stats) if top in merged else stats
        return StatisticsTable(merged)

    @classmethod
    def merge_all(cls, tables: Iterable[Mapping[str, TopStatistics]]) -> StatisticsTable:
        """Every table merged into one (an empty table for none)."""
        result = cls()
        for table in tables:
            result = result.merge(table)
        return result

    @classmethod
    def from_executions(cls, executions: Iterable[Execution]) -> StatisticsTable:
        """The statistics of a list of executions (engines' segments, or a trace's)."""
        by_top: dict[str, list[Execution]] = {}
        for execution in executions:
            by_top.setdefault(execution.top, []).append(execution)
        table: dict[str, TopStatistics] = {}
        for top, runs in by_top.items():
            outcomes: Counter[str] = Counter()
            failure_atoms: Counter[str] = Counter()
            durations: Counter[int] = Counter()
            changed: Counter[str] = Counter()
            started_without: Counter[str] = Counter()
            succeeded_without: Counter[str] = Counter()
            for run in runs:
                if run.outcome not in OUTCOMES or run.duration < 0 or run.count < 1:
                    raise StatisticsError(
                        f"execution of {top}: outcome {run.outcome!r}, duration {run.duration}, "
                        f"count {run.count}"
                    )
                n = run.count
                outcomes[run.outcome] += n
                unmet = [
                    _literal_text(atom, positive)
                    for atom, positive in run.pre
                    if (atom in run.start) != positive
                ]
                started_without.update(dict.fromkeys(unmet, n))
                if run.outcome == "failure":
                    left = (
                        _literal_text(atom, positive)
                        for atom, positive in run.pre
                        if (atom in run.end) != positive
                    )
                    failure_atoms.update(dict.fromkeys(left, n))
                elif run.outcome == "success":
                    succeeded_without.update(dict.fromkeys(unmet, n))
                    durations[run.duration] += n
                    gained = (signed(a, True) for a in run.end - run.start)
                    lost = (signed(a, False) for a in run.start - run.end)
                    changed.update(dict.fromkeys((*gained, *lost), n))
            table[top] = TopStatistics(
                attempts=sum(r.count for r in runs),
                successes=outcomes["success"],
                failures=outcomes["failure"],
                interrupted=outcomes["interrupted"],
                failure_atoms=dict(sorted(failure_atoms.items())),
                durations=dict(sorted(durations.items())),
                steps=sum(r.duration * r.count for r in runs),
                changed=dict(sorted(changed.items())),
                started_without=dict(sorted(started_without.items())),
                succeeded_without=dict(sorted(succeeded_without.items())),
            )
        return cls(table)

    def to_json(self) -> dict[str, Any]:
        """The file's JSON object: format, version, and each TOP's statistics by name."""
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "tops": {top: stats.to_dict() for top, stats in self._by_top.items()},
        }

    def dumps(self) -> str:
        """The file's text (indented, keys sorted: the same table is the same bytes)."""
        return json.dumps(self.to_json(), indent=1, sort_keys=True) + "\n"

    @classmethod
    def from_json(cls, data: Any, where: str = "statistics") -> StatisticsTable:
        """A table from the file's JSON object; :class:`StatisticsError` naming what is wrong."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise StatisticsError(f"{where}: not an rltops statistics file (format {FORMAT!r})")
        version = data.get("version")
        if not isinstance(version, int) or isinstance(version, bool) or version < 1:
            raise StatisticsError(f"{where}: no format version")
        if version > FORMAT_VERSION:
            raise StatisticsError(
                f"{where}: format version {version} is newer than this rltops reads "
                f"({FORMAT_VERSION}); upgrade rltops"
            )
        tops = data.get("tops")
        if not isinstance(tops, dict):
            raise StatisticsError(f"{where}: 'tops' is not a JSON object")
        return cls(
            {
                str(top): TopStatistics.from_dict(value, f"{where}: TOP {top}")
                for top, value in tops.items()
            }
        )

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the table to ``path`` atomically (a crash leaves the old file or the new)."""
        atomic_write_text(path, self.dumps())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> StatisticsTable:
        """Read one statistics file (a regular file, bounded); damage is a
        :class:`StatisticsError` naming the file."""
        where = os.fspath(path)
        try:
            data = json.loads(read_regular(path, MAX_STATS_BYTES).decode("utf-8"))
        except FileNotFoundError:
            raise StatisticsError(f"{where}: no such file") from None
        except FileRefused as error:
            raise StatisticsError(str(error)) from None
        except OSError as error:
            raise StatisticsError(f"{where}: {error.strerror or error}") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as error:
            raise StatisticsError(f"{where}: damaged statistics file ({error})") from None
        return cls.from_json(data, where)

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per TOP, the figures a ``summary.json`` shows (counts, rate, mean and quantiles)."""
        return {
            top: {
                "attempts": s.attempts,
                "successes": s.successes,
                "failures": s.failures,
                "interrupted": s.interrupted,
                "success_rate": s.success_rate,
                "mean_duration": s.mean_duration,
                "median_duration": s.duration_quantile(0.5),
                "p90_duration": s.duration_quantile(0.9),
            }
            for top, s in self._by_top.items()
        }


def _found_files(folder: Path) -> Sequence[Path]:
    """The ``top_stats.json`` files a folder stands for: its own (a run's, a library's, or a
    results folder's merged one) alone, else its sub-folders' (a ``--save`` folder's
    ``run-NNN/``), else theirs one level further (``runs/run-NNN/``); hidden folders (a save's
    staging) skipped, so no execution is counted twice."""
    own = folder / FILE_NAME
    if is_regular(own):
        return [own]
    for pattern in (f"*/{FILE_NAME}", f"*/*/{FILE_NAME}"):
        found = [
            p
            for p in sorted(folder.glob(pattern))
            if not any(part.startswith(".") for part in p.relative_to(folder).parts)
            and is_regular(p)
        ]
        if found:
            return found
    return []


def load_statistics(path: str | os.PathLike[str]) -> StatisticsTable:
    """The statistics of a ``top_stats.json`` file, a run's folder, an ``rltops learn --out``
    results folder (its runs merged) or a ``--save`` library folder; a folder holding its own
    ``top_stats.json`` is read from that file alone (a results folder's merged file).
    :class:`StatisticsError` when there is none."""
    target = Path(path)
    if not target.exists():
        raise StatisticsError(f"{target}: no such file or folder")
    if not target.is_dir():
        return StatisticsTable.load(target)
    files = _found_files(target)
    if not files:
        raise StatisticsError(
            f"{target}: no {FILE_NAME} in it (a run, results or library folder written by "
            "this rltops)"
        )
    return StatisticsTable.merge_all(StatisticsTable.load(f) for f in files)
