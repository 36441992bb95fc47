"""How a build ended: :class:`Status`, :class:`BuildResult` and the one-line messages.

Every message a build or a lazy ``grow`` can end with is written by :class:`Outcomes`, so the
wording lives in one place (the command line prints these lines as they are).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from enum import Enum

from rltops.errors import RltopsError
from rltops.model import Domain, Literal, format_condition
from rltops.planning.regression import Condition, State, TopIndex, holds

__all__ = [
    "BuildResult",
    "LimitReachedError",
    "Outcomes",
    "PlanError",
    "Status",
    "TreeStats",
    "UnreachableGoalError",
]


class Status(Enum):
    """How a build (or a lazy :meth:`~rltops.planning.TRTree.grow`) ended."""

    SOLVED = "solved"
    """Universal: the tree is complete.  Lazy: the requested state is covered."""
    GOAL_ALREADY_TRUE = "goal_already_true"
    """The goal is ``true`` or holds in the requested state: the root is enough."""
    UNREACHABLE = "unreachable"
    """No TOP sequence achieves the goal (from the requested state, when one was given)."""
    LIMIT_REACHED = "limit_reached"
    """``max_nodes`` or ``max_depth`` stopped the search before it finished."""
    TIMEOUT = "timeout"
    """``timeout`` seconds passed before the search finished (a later ``grow`` may go on)."""


class PlanError(RltopsError):
    """A plan cannot be followed or built as asked."""


class UnreachableGoalError(PlanError):
    """The goal cannot be reached; ``literals`` are those no TOP makes true."""

    def __init__(self, message: str, literals: tuple[Literal, ...] = ()) -> None:
        super().__init__(message)
        self.literals = literals


class LimitReachedError(PlanError):
    """``max_nodes``, ``max_depth`` or ``timeout`` stopped the planner."""


@dataclass(frozen=True, slots=True)
class TreeStats:
    """Size of the visible tree and the work done so far (``seconds`` is cumulative)."""

    nodes: int
    edges: int
    depth: int
    expansions: int
    explored: int
    seconds: float

    def as_dict(self) -> dict[str, int | float]:
        """The statistics as JSON-ready numbers (seconds rounded to microseconds)."""
        return {
            "nodes": self.nodes,
            "edges": self.edges,
            "depth": self.depth,
            "expansions": self.expansions,
            "explored": self.explored,
            "seconds": round(self.seconds, 6),
        }


@dataclass(frozen=True, slots=True)
class BuildResult:
    """Outcome of :func:`~rltops.planning.build_tree` or ``TRTree.grow``; ``message`` is one line.

    ``limits`` names the limits that stopped the search (``"max_nodes"``,
    ``"max_depth"``, ``"timeout"``), empty unless the status is
    ``LIMIT_REACHED`` or ``TIMEOUT``.
    """

    status: Status
    stats: TreeStats
    message: str
    unachieved: tuple[Literal, ...] = ()
    limits: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """Whether the tree reaches the goal: solved, or the goal held already."""
        return self.status in (Status.SOLVED, Status.GOAL_ALREADY_TRUE)

    def check(self) -> BuildResult:
        """Raise :class:`UnreachableGoalError` / :class:`LimitReachedError` unless ``ok``."""
        if self.status is Status.UNREACHABLE:
            raise UnreachableGoalError(self.message, self.unachieved)
        if self.status in (Status.LIMIT_REACHED, Status.TIMEOUT):
            raise LimitReachedError(self.message)
        return self


class Outcomes:
    """The results of one tree's builds and grows, each with the tree's current statistics.

    ``inconsistent`` is why the goal can never hold (``None``: it can); ``stats`` is called
    for every result, so each carries the numbers of the moment it was made.
    """

    def __init__(
        self,
        domain: Domain,
        goal: Condition,
        goal_name: str,
        inconsistent: str | None,
        stats: Callable[[], TreeStats],
    ) -> None:
        self._domain = domain
        self._goal = goal
        self._goal_name = goal_name
        self._inconsistent = inconsistent
        self._stats = stats
        self._index: TopIndex | None = None  # built for messages only, see unachieved

    def result(
        self,
        status: Status,
        message: str,
        unachieved: tuple[Literal, ...] = (),
        limits: tuple[str, ...] = (),
    ) -> BuildResult:
        """A result with the tree's statistics as they are now."""
        return BuildResult(status, self._stats(), message, unachieved, limits)

    def refreshed(self, result: BuildResult) -> BuildResult:
        """The same result with the statistics (the timing) brought up to date."""
        return self.result(result.status, result.message, result.unachieved, result.limits)

    def goal_text(self) -> str:
        """``goal NAME (CONDITION)``, or ``goal CONDITION`` when the goal has no other name."""
        condition = format_condition(self._goal)
        if self._goal_name == condition:
            return f"goal {condition}"
        return f"goal {self._goal_name} ({condition})"

    def unachieved(self) -> tuple[Literal, ...]:
        """Goal literals no TOP makes true (sorted; static ones, which no TOP changes, left
        out), for error messages and the universal tree's verdict."""
        if self._index is None:
            self._index = TopIndex(self._domain)
        static = {p.name for p in self._domain.predicates if p.static}
        return tuple(
            lit for lit in self._index.unachieved(self._goal) if lit.atom.predicate not in static
        )

    def nothing_planned(self) -> BuildResult:
        """The placeholder result of a tree not built yet."""
        return self.result(Status.SOLVED, "nothing planned yet")

    def goal_holds(self) -> BuildResult:
        """The goal holds in the requested state: the root covers it."""
        return self.result(Status.GOAL_ALREADY_TRUE, "the goal already holds")

    def state_covered(self) -> BuildResult:
        """A visible node already covered the requested state: nothing was added."""
        return self.result(Status.SOLVED, "the state is covered")

    def covered(self, depth: int, cost: float, added: int) -> BuildResult:
        """The requested state is covered by a node at ``depth`` (``added`` nodes were shown)."""
        priced = "" if cost == depth else f", cost {cost:g}"
        return self.result(Status.SOLVED, f"covered at depth {depth}{priced} (+{added} nodes)")

    def unreachable_goal(self) -> BuildResult:
        """Nothing can be regressed from the goal: why (an inconsistency or missing TOPs)."""
        if self._inconsistent is not None:
            return self.result(
                Status.UNREACHABLE, f"{self.goal_text()} can never hold: {self._inconsistent}"
            )
        missing = self.unachieved()
        if missing:
            names = ", ".join(str(lit) for lit in missing)
            return self.result(
                Status.UNREACHABLE,
                f"{self.goal_text()} is unreachable: no TOP achieves {names}",
                missing,
            )
        return self.result(
            Status.UNREACHABLE,
            f"{self.goal_text()} is unreachable: every TOP that achieves part of it "
            "undoes another part or needs an impossible pre-image",
        )

    def unreachable_from(self, state: State) -> BuildResult:
        """The search ran out without covering ``state``."""
        where = format_condition(frozenset(Literal(a) for a in state))
        missing = tuple(lit for lit in self.unachieved() if not holds((lit,), state))
        if missing:
            names = ", ".join(str(lit) for lit in missing)
            why = f"no TOP achieves {names}"
        else:
            why = "no sequence of TOPs leads there"
        return self.result(
            Status.UNREACHABLE, f"{self.goal_text()} is unreachable from {where}: {why}", missing
        )

    def limit(self, limits: Iterable[str], explored: int) -> BuildResult:
        """``max_nodes`` / ``max_depth`` (``limits``: ``"name=value"``, in order) stopped it."""
        hit = list(limits)
        return self.result(
            Status.LIMIT_REACHED,
            f"planning for {self.goal_text()} stopped at {' and '.join(hit)} "
            f"after {explored} nodes",
            limits=tuple(k.split("=", 1)[0] for k in hit),
        )

    def timeout(self, seconds: float | None, explored: int) -> BuildResult:
        """``timeout`` seconds passed first."""
        return self.result(
            Status.TIMEOUT,
            f"planning for {self.goal_text()} stopped at timeout={seconds:g}s "
            f"after {explored} nodes",
            limits=("timeout",),
        )

    def universal(self, limits: Iterable[str], limit_hit: bool, explored: int) -> BuildResult:
        """A universal build that ran to its end (or to a limit)."""
        if not self._goal:
            return self.result(Status.GOAL_ALREADY_TRUE, "the goal is true")
        if self._inconsistent is not None or (explored == 1 and not limit_hit):
            return self.unreachable_goal()
        if limit_hit:
            return self.limit(limits, explored)
        missing = self.unachieved()
        if missing:  # every node needs it: only a state where it already holds gets there
            names = ", ".join(str(lit) for lit in missing)
            held = "it already holds" if len(missing) == 1 else "they already hold"
            return self.result(
                Status.UNREACHABLE,
                f"{self.goal_text()} is unreachable: no TOP achieves {names} (the tree covers "
                f"only states where {held})",
                missing,
            )
        stats = self._stats()
        return self.result(Status.SOLVED, f"{stats.nodes} nodes, depth {stats.depth}")

    def lazy(self) -> BuildResult:
        """A lazy build given no state: the root only."""
        if not self._goal:
            return self.result(Status.GOAL_ALREADY_TRUE, "the goal is true")
        if self._inconsistent is not None:
            return self.unreachable_goal()
        return self.result(Status.SOLVED, "lazy tree: the root only, grow it per state")
