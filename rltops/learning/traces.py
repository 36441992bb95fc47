"""Traces of labelled states and the actions taken between them, as JSON Lines.

A trace is what action-model learning (:mod:`rltops.learning.sam`) reads: the states an agent
went through, each the set of ground atoms true in it, and the ground action (a TOP schema and
its arguments) taken between each two.  On disk (``docs/induce.md``) a trace file is JSON Lines:
a header line ``{"format": "rltops-traces", "version": 1, "domain": NAME}``, then one trace per
line::

    {"trace": "t1", "facts": ["road(a,b)"], "states": [["at(a)"], ["at(b)"]], "actions": ["go(a,b)"]}

``states`` has one state more than ``actions``; ``facts`` (optional) are atoms true in every
state of the trace, listed once.  An atom or an action is ``name(arg, …)`` (``name`` with no
arguments) or PDDL's ``(name arg …)``.  Every error names the file and the line:
``traces.jsonl:3: error: …``.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from rltops.errors import UsageError
from rltops.fileio import FileRefused, atomic_write_text, read_regular
from rltops.model import Atom

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "MAX_TRACE_BYTES",
    "Trace",
    "TraceError",
    "TraceFile",
    "Transition",
    "dumps_traces",
    "loads_traces",
    "parse_atom",
    "read_traces",
    "write_traces",
]

FORMAT = "rltops-traces"
FORMAT_VERSION = 1
MAX_TRACE_BYTES = 512 * 1024**2
"""A trace file larger than this is refused unread."""

_NAME = r"[^\s(),\"]+"
_FUNCTIONAL = re.compile(rf"^\s*({_NAME})\s*(?:\(\s*((?:{_NAME}\s*,\s*)*{_NAME})?\s*\))?\s*$")
_PDDL = re.compile(rf"^\s*\(\s*({_NAME})((?:\s+{_NAME})*)\s*\)\s*$")


class TraceError(UsageError):
    """A trace file that cannot be read: its message is ``path:line: error: reason``."""


def parse_atom(text: str) -> Atom:
    """``on(a, b)``, ``handempty`` or PDDL's ``(on a b)`` as an :class:`Atom`; ValueError else."""
    m = _FUNCTIONAL.match(text)
    if m is not None:
        args = tuple(a.strip() for a in m.group(2).split(",")) if m.group(2) else ()
        return Atom(m.group(1), args)
    m = _PDDL.match(text)
    if m is not None:
        return Atom(m.group(1), tuple(m.group(2).split()))
    raise ValueError(f"{text!r} is not an atom: write name(arg, …), name or (name arg …)")


@dataclass(frozen=True)
class Transition:
    """One observed step: the state before, the ground action taken, the state after."""

    before: frozenset[Atom]
    action: Atom
    after: frozenset[Atom]


@dataclass(frozen=True)
class Trace:
    """A sequence of states (full, static facts included) and the actions between them."""

    name: str
    states: tuple[frozenset[Atom], ...]
    actions: tuple[Atom, ...]
    problem: str = ""
    """The task the trace was observed in (free text; ``rltops traces`` writes the file name)."""
    kind: str = ""
    """How it was made (``walk``, ``plan``) or empty: for reports only."""
    line: int = field(default=0, compare=False)
    """The line of the file it was read from (0: made in memory), for errors."""

    def transitions(self) -> Iterator[Transition]:
        """The trace's steps, each with the state before and after."""
        for i, action in enumerate(self.actions):
            yield Transition(self.states[i], action, self.states[i + 1])


@dataclass(frozen=True)
class TraceFile:
    """A trace file's header (the domain's name) and its traces."""

    domain: str
    traces: tuple[Trace, ...]

    def transitions(self) -> Iterator[Transition]:
        """Every step of every trace, in file order."""
        for trace in self.traces:
            yield from trace.transitions()

    def places(self, path: str) -> list[str]:
        """Where each transition is, for errors: ``path:line: error: trace t1, step 2``."""
        return [
            f"{path}:{trace.line}: error: trace {trace.name}, step {k + 1}"
            for trace in self.traces
            for k in range(len(trace.actions))
        ]


def _fail(path: str, line: int, message: str) -> TraceError:
    return TraceError(f"{path}:{line}: error: {message}")


def _atoms(value: Any, path: str, line: int, what: str) -> frozenset[Atom]:
    if not isinstance(value, list):
        raise _fail(path, line, f"{what} must be a list of atom strings")
    out: set[Atom] = set()
    for item in value:
        if not isinstance(item, str):
            raise _fail(path, line, f"{what}: {json.dumps(item)} is not a string")
        try:
            out.add(parse_atom(item))
        except ValueError as exc:
            raise _fail(path, line, f"{what}: {exc}") from None
    return frozenset(out)


def _trace(data: Any, path: str, line: int) -> Trace:
    if not isinstance(data, dict):
        raise _fail(path, line, "a trace line must be a JSON object")
    unknown = sorted(set(data) - {"trace", "problem", "kind", "facts", "states", "actions"})
    if unknown:
        raise _fail(path, line, f"unknown key {unknown[0]!r} in a trace")
    for key in ("states", "actions"):
        if key not in data:
            raise _fail(path, line, f"a trace needs {key!r}")
    name = data.get("trace", f"line {line}")
    problem = data.get("problem", "")
    kind = data.get("kind", "")
    for key, value in (("trace", name), ("problem", problem), ("kind", kind)):
        if not isinstance(value, str):
            raise _fail(path, line, f"{key!r} must be a string")
    facts = _atoms(data.get("facts", []), path, line, "facts")
    states, actions = data["states"], data["actions"]
    if not isinstance(states, list) or not states:
        raise _fail(path, line, "'states' must be a non-empty list of states")
    if not isinstance(actions, list):
        raise _fail(path, line, "'actions' must be a list of action strings")
    if len(states) != len(actions) + 1:
        raise _fail(
            path,
            line,
            f"{len(states)} states and {len(actions)} actions: a trace has one state more "
            "than it has actions",
        )
    full = tuple(facts | _atoms(s, path, line, f"state {i}") for i, s in enumerate(states))
    acts: list[Atom] = []
    for i, a in enumerate(actions):
        if not isinstance(a, str):
            raise _fail(path, line, f"action {i}: {json.dumps(a)} is not a string")
        try:
            acts.append(parse_atom(a))
        except ValueError as exc:
            raise _fail(path, line, f"action {i}: {exc}".replace("an atom", "an action")) from None
    return Trace(name, full, tuple(acts), problem, kind, line)


def loads_traces(text: str, path: str = "<traces>") -> TraceFile:
    """Parse the text of a trace file (``path`` names it in errors); :class:`TraceError` else."""
    header: dict[str, Any] | None = None
    traces: list[Trace] = []
    for number, raw in enumerate(text.splitlines(), 1):
        if not raw.strip():
            continue
        try:
            data = json.loads(raw)
        except json.JSONDecodeError as exc:
            raise _fail(path, number, f"not JSON: {exc.msg} (column {exc.colno})") from None
        if header is None:
            if not isinstance(data, dict) or data.get("format") != FORMAT:
                raise _fail(
                    path,
                    number,
                    f'the first line must be the header {{"format": "{FORMAT}", "version": '
                    f'{FORMAT_VERSION}, "domain": NAME}}',
                )
            version = data.get("version")
            if not isinstance(version, int) or isinstance(version, bool):
                raise _fail(path, number, "the header's 'version' must be an integer")
            if version > FORMAT_VERSION:
                raise _fail(
                    path,
                    number,
                    f"format version {version} is newer than this rltops reads "
                    f"({FORMAT_VERSION}): upgrade rltops",
                )
            if not isinstance(data.get("domain", ""), str):
                raise _fail(path, number, "the header's 'domain' must be a string")
            header = data
            continue
        traces.append(_trace(data, path, number))
    if header is None:
        raise TraceError(f"{path}:1: error: empty trace file (no header line)")
    return TraceFile(str(header.get("domain", "")), tuple(traces))


def read_traces(path: str | os.PathLike[str]) -> TraceFile:
    """Read a trace file (a regular file, bounded, UTF-8); every error is a :class:`TraceError`."""
    where = os.fspath(path)
    try:
        text = read_regular(path, MAX_TRACE_BYTES).decode("utf-8")
    except FileNotFoundError:
        raise TraceError(f"{where}: no such file") from None
    except FileRefused as exc:
        raise TraceError(str(exc)) from None
    except OSError as exc:
        raise TraceError(f"{where}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise TraceError(f"{where}: not UTF-8 text ({exc.reason})") from None
    return loads_traces(text, where)


def _atom_text(atom: Atom) -> str:
    return str(atom)


def _sorted(atoms: Iterable[Atom]) -> list[str]:
    return [_atom_text(a) for a in sorted(atoms)]


def dumps_traces(domain: str, traces: Sequence[Trace], facts_once: bool = True) -> str:
    """The text of a trace file; with ``facts_once`` the atoms true in every state of a trace
    are written once, as its ``facts``."""
    lines = [json.dumps({"format": FORMAT, "version": FORMAT_VERSION, "domain": domain})]
    for trace in traces:
        common = frozenset.intersection(*trace.states) if facts_once else frozenset()
        record: dict[str, Any] = {"trace": trace.name}
        if trace.problem:
            record["problem"] = trace.problem
        if trace.kind:
            record["kind"] = trace.kind
        if common:
            record["facts"] = _sorted(common)
        record["states"] = [_sorted(s - common) for s in trace.states]
        record["actions"] = [_atom_text(a) for a in trace.actions]
        lines.append(json.dumps(record, separators=(",", ":")))
    return "\n".join(lines) + "\n"


def write_traces(
    path: str | os.PathLike[str], domain: str, traces: Sequence[Trace], facts_once: bool = True
) -> None:
    """Write a trace file atomically (a crash leaves the old file or the new one)."""
    atomic_write_text(path, dumps_traces(domain, traces, facts_once))
