"""Labellers: from a (discrete) observation to the high-level state, the ground atoms that hold.

Two ways to give one in a ``.tops`` file:

* ``labeller = "package.module:function"`` names a Python callable, found by
  :func:`importlib.import_module` and one plain name (never ``eval``, never a dotted
  walk).  A domain file is data, so only allowed modules are imported
  (:func:`allowed_modules`): rltops's own (``rltops.gym``), those of the ``rltops.labellers``
  entry-point group, and those the user names (``--allow-module``, or
  :data:`ALLOW_ENV`); any other is refused before it is imported, and the name must be a
  callable defined in that module itself (:func:`import_labeller`).  It is
  called with one observation — an ``int`` for a ``Discrete`` space, a cell's
  centre (a numpy array) for a discretised ``Box`` — and returns an iterable
  of :class:`~rltops.model.Atom` or atom text such as ``"taxi_at(R)"``.  If it
  has a ``predicates`` attribute, that is the set of predicates it evaluates;
  otherwise it is taken to evaluate every dynamic predicate of the domain.
* ``labels = "5, 7, 11..12: hole; 15: at_goal"`` (``Discrete`` spaces only) is
  a table: entries separated by ``;``, each a list of states (integers and
  inclusive ranges ``a..b``, or ``*`` for every state), a ``:``, and the atoms
  that hold there joined by ``and``.  A state in several entries gets the atoms
  of all of them; it evaluates the predicates it mentions.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from importlib import metadata
from typing import Any, cast

from rltops.envs.registry import load_plugin
from rltops.errors import RltopsError, SourceError, UsageError
from rltops.model import Atom, Domain

__all__ = [
    "ALLOW_ENV",
    "ENTRY_POINT_GROUP",
    "AtomReader",
    "Labeller",
    "TableLabeller",
    "allow_modules",
    "allowed_modules",
    "import_labeller",
    "labeller_items",
    "parse_label_table",
    "require_allowed",
]

ENTRY_POINT_GROUP = "rltops.labellers"
"""Entry points (``name = "module:function"``) whose modules labellers may come from."""

ALLOW_ENV = "RLTOPS_ALLOW_MODULES"
"""Comma-separated modules labellers may come from; :func:`allow_modules` sets it for workers."""

_MODULE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


def allow_modules(names: Iterable[str]) -> None:
    """Let labellers come from these modules and their submodules (``--allow-module``);
    recorded in :data:`ALLOW_ENV` too, so worker processes allow them as well."""
    wanted = [n.strip() for n in names]
    for name in wanted:
        if not _MODULE.fullmatch(name):
            raise UsageError(f"--allow-module {name!r} is not a module name such as mypkg.labels")
    known = _from_env() | set(wanted)
    if known:
        os.environ[ALLOW_ENV] = ",".join(sorted(known))


def _from_env() -> set[str]:
    return {n.strip() for n in os.environ.get(ALLOW_ENV, "").split(",") if n.strip()}


def allowed_modules() -> frozenset[str]:
    """The modules labellers may be imported from: rltops, the entry-point group's, the user's."""
    found = {"rltops.gym"} | _from_env()
    try:
        for entry in metadata.entry_points(group=ENTRY_POINT_GROUP):
            found.add(entry.value.partition(":")[0].strip())
    except Exception:  # a broken distribution's metadata allows nothing more
        pass
    return frozenset(found)


def _allowed(module: str) -> bool:
    return any(module == m or module.startswith(m + ".") for m in allowed_modules())


_AND = re.compile(r"\s+and\s+")

Labeller = Callable[[Any], Iterable[Atom | str]]
"""Observation (discrete value or cell centre) → the dynamic ground atoms that hold."""


def require_allowed(module: str, what: str) -> None:
    """Refuse, before it is imported, a module a domain file names (``what`` quotes where)
    unless it is allowed (:func:`allowed_modules`)."""
    if not _MODULE.fullmatch(module):
        raise UsageError(f"{what}: {module!r} is not a module name")
    if not _allowed(module):
        raise UsageError(
            f"{what}: module {module!r} is not allowed (a domain file is data: "
            f"modules come from rltops, the {ENTRY_POINT_GROUP!r} entry points, or modules "
            f"named on the command line, --allow-module {module})"
        )


def import_labeller(spec: str) -> Labeller:
    """The callable a ``module:function`` string names, from an allowed module only
    (:func:`require_allowed`, checked before the import) and by the plug-in rule of
    :func:`rltops.envs.registry.load_plugin`: a plain public name defined in that module
    itself (or re-exported from its own submodules), callable — never a dotted walk into
    another module (``rltops.gym.labelling:os._exit``), a builtin or an import from elsewhere."""
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name.strip() or not attr.strip():
        raise UsageError(
            f"labeller {spec!r} is not of the form 'package.module:function' "
            "(it is imported, never evaluated)"
        )
    require_allowed(module_name.strip(), f"labeller {spec!r}")
    try:
        return cast(Labeller, load_plugin(spec, f"labeller {spec!r}"))
    except ImportError as exc:
        raise UsageError(f"labeller {spec!r}: cannot import {module_name!r}: {exc}") from None


def labeller_items(out: object, where: object) -> Iterable[Atom | str]:
    """What a labeller returned, as its items: one Atom or atom text, or an iterable of them
    (a set, a list, a generator); anything else (an ``int``, ``None``, a mapping, bytes) is a
    one-line :class:`~rltops.errors.UsageError` naming the labeller and what it returned."""
    kind = type(out)
    if kind is frozenset or kind is set or kind is tuple or kind is list:  # the usual, fast
        return out  # type: ignore[return-value]
    if isinstance(out, str | Atom):
        return (out,)
    if isinstance(out, Iterable) and not isinstance(out, bytes | bytearray | Mapping):
        try:
            return tuple(out)
        except RltopsError:
            raise
        except Exception as exc:
            raise UsageError(f"{where}: iterating what it returned failed: {exc}") from None
    shown = repr(out)
    shown = shown if len(shown) <= 60 else shown[:57] + "..."
    raise UsageError(
        f"{where} returned {type(out).__name__} {shown}, not the atoms that hold "
        "(a set of Atoms or atom text such as 'taxi_at(R)')"
    )


class AtomReader:
    """Turns what a labeller returns into checked ground atoms of a domain's dynamic predicates."""

    def __init__(self, domain: Domain) -> None:
        self.domain = domain
        self._text: dict[str, Atom] = {}
        self._checked: set[Atom] = set()

    def atom(self, item: Atom | str, where: object) -> Atom:
        """A checked ground atom of a dynamic predicate, from an Atom or its text."""
        if isinstance(item, str):
            got = self._text.get(item)
            if got is None:
                got = self._parse(item, where)
                self._text[item] = got
            return got
        if not isinstance(item, Atom):
            raise UsageError(f"{where}: {item!r} is neither an Atom nor atom text")
        if item not in self._checked:
            self._check(item, where)
            self._checked.add(item)
        return item

    def atoms(self, items: object, where: object) -> frozenset[Atom]:
        """Every item checked as :meth:`atom` does; one item alone is accepted too, and what
        is neither is an error naming it (:func:`labeller_items`)."""
        return frozenset(self.atom(x, where) for x in labeller_items(items, where))

    def _parse(self, text: str, where: object) -> Atom:
        from rltops.lang import parse_condition

        try:
            lits = parse_condition(text, self.domain)
        except SourceError as exc:
            raise UsageError(f"{where}: {text!r}: {exc.first.message}") from None
        if len(lits) != 1 or not lits[0].positive:
            raise UsageError(f"{where}: {text!r} is not one atom")
        atom = lits[0].atom
        self._check(atom, where)
        self._checked.add(atom)
        return atom

    def _check(self, atom: Atom, where: object) -> None:
        try:
            pred = self.domain.predicate(atom.predicate)
        except UsageError as exc:
            raise UsageError(f"{where}: {exc}") from None
        if pred.static:
            raise UsageError(
                f"{where}: {atom} is static (its atoms are the domain's facts), "
                "a labeller reports dynamic atoms only"
            )
        if pred.arity != len(atom.args):
            raise UsageError(
                f"{where}: {atom} has {len(atom.args)} arguments, {pred.name} takes {pred.arity}"
            )
        for arg, param in zip(atom.args, pred.params, strict=True):
            if arg not in self.domain.type(param.type).constants:
                raise UsageError(f"{where}: {atom}: {arg!r} is not a constant of type {param.type}")


def _states(text: str, first: int, n_states: int, entry: str) -> list[int]:
    out: list[int] = []
    for item in text.split(","):
        item = item.strip()
        if item == "*":
            out.extend(range(n_states))
            continue
        lo_text, dots, hi_text = item.partition("..")
        try:
            lo = int(lo_text)
            hi = int(hi_text) if dots else lo
        except ValueError:
            raise UsageError(
                f"labels entry {entry!r}: {item!r} is not a state, a range a..b or *"
            ) from None
        if hi < lo:
            raise UsageError(f"labels entry {entry!r}: range {item!r} is empty")
        if lo < first or hi >= first + n_states:
            raise UsageError(
                f"labels entry {entry!r}: {item!r} is outside the states "
                f"{first}..{first + n_states - 1}"
            )
        out.extend(range(lo - first, hi - first + 1))
    return out


def parse_label_table(text: str, domain: Domain, n_states: int, *, first: int = 0) -> TableLabeller:
    """Read a ``labels`` table (see the module's text) for observations ``first .. first + n_states - 1``."""
    reader = AtomReader(domain)
    table: list[set[Atom]] = [set() for _ in range(n_states)]
    predicates: set[str] = set()
    entries = [e.strip() for e in text.split(";")]
    if not any(entries):
        raise UsageError("labels table is empty")
    for entry in entries:
        if not entry:
            continue
        states_text, colon, atoms_text = entry.partition(":")
        if not colon or not states_text.strip() or not atoms_text.strip():
            raise UsageError(f"labels entry {entry!r} is not 'STATES: ATOMS'")
        states = _states(states_text, first, n_states, entry)
        atoms_text = atoms_text.strip()
        atoms: list[Atom] = []
        if atoms_text != "true":
            for part in _AND.split(atoms_text):
                atoms.append(reader.atom(part.strip(), f"labels entry {entry!r}"))
        for atom in atoms:
            predicates.add(atom.predicate)
        for s in states:
            table[s].update(atoms)
    return TableLabeller(tuple(frozenset(t) for t in table), frozenset(predicates), first)


@dataclass(frozen=True)
class TableLabeller:
    """A ``labels`` table: ``table[obs - first]`` holds when the observation is ``obs``."""

    table: tuple[frozenset[Atom], ...]
    predicates: frozenset[str]
    first: int = 0

    def __call__(self, observation: int) -> frozenset[Atom]:
        return self.table[int(observation) - self.first]
