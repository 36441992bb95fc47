"""The canonical text of ``.tops`` sources and models.

Two entry points share one set of declaration printers:

* :func:`format_file` reformats a parsed file as written: imports stay imports,
  comments are kept (a comment inside a declaration moves above it), and one
  blank line is kept wherever the source had at least one;
* :func:`format_domain` prints a resolved :class:`~rltops.model.Domain` as one
  self-contained file (imports flattened).  ``loads(format_domain(d)) == d``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from rltops.errors import Diagnostic, SourceError, Span
from rltops.lang.ast import (
    AtomNode,
    ConditionNode,
    ConstraintNode,
    Decl,
    DomainDecl,
    EnvArgNode,
    EnvironmentDecl,
    FactDecl,
    FileNode,
    GoalDecl,
    ImportDecl,
    InitDecl,
    LiteralNode,
    ParamNode,
    PredicateDecl,
    TopDecl,
    TypeDecl,
)
from rltops.model import (
    Atom,
    Constraint,
    Domain,
    Environment,
    EnvValue,
    Goal,
    Init,
    Literal,
    Param,
    Predicate,
    TopSchema,
    TypeDef,
)

__all__ = ["format_domain", "format_file", "quoted"]

LINE_WIDTH = 100
INDENT = "    "


def _atom(atom: Atom) -> str:
    return atom.predicate if not atom.args else f"{atom.predicate}({', '.join(atom.args)})"


def _literal(lit: Literal) -> str:
    return _atom(lit.atom) if lit.positive else f"not {_atom(lit.atom)}"


def _condition(lits: Iterable[Literal]) -> str:
    text = " and ".join(_literal(lit) for lit in lits)
    return text or "true"


def _params(params: tuple[Param, ...]) -> str:
    return "(" + ", ".join(f"{p.name}: {p.type}" for p in params) + ")" if params else ""


def quoted(value: str) -> str:
    """A string as a ``.tops`` file writes it: in quotes, with its escapes (parse reads it back)."""
    escaped = (
        value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t")
    )
    return f'"{escaped}"'


def _value(value: EnvValue) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    return quoted(value)


def format_type(t: TypeDef) -> str:
    """A ``type`` line; shared by :func:`format_domain` and :func:`format_file`."""
    return f"type {t.name} = {{{', '.join(t.constants)}}}"


def format_predicate(p: Predicate) -> str:
    """A ``predicate`` line with its modifiers in canonical order (exclusive, keys, static)."""
    keys = "".join(f" exclusive({', '.join(p.params[i].name for i in key)})" for key in p.keys)
    mods = " exclusive" if p.exclusive else ""
    mods += keys + (" static" if p.static else "")
    return f"predicate {p.name}{_params(p.params)}{mods}"


def format_facts(atoms: Iterable[Atom]) -> str:
    """``fact a, b, …`` wrapped at :data:`LINE_WIDTH` with indented continuation lines."""
    lines: list[str] = []
    current = "fact "
    for i, atom in enumerate(atoms):
        piece = _atom(atom)
        sep = "" if i == 0 else ", "
        if i and len(current) + len(sep) + len(piece) > LINE_WIDTH:
            lines.append(current + ",")
            current = INDENT + piece
        else:
            current += sep + piece
    lines.append(current)
    return "\n".join(lines)


def format_top(t: TopSchema) -> str:
    """One line for a plain TOP, else one clause per line with aligned keywords."""
    head = f"top {t.name}{_params(t.params)}"
    pre, post = _condition(t.pre), _condition(t.post)
    cost = f" cost {t.cost}" if t.cost != 1 else ""
    sees = f" sees {', '.join(t.sees)}" if t.sees else ""
    tiles = f"tiles({_args(t.tiles)})" if t.tiles else ""
    if not t.params and not t.where and not t.effects:
        one = f"{head} pre {pre} post {post}{cost}{sees}{' ' if tiles else ''}{tiles}"
        if len(one) <= LINE_WIDTH:
            return one
    clauses: list[tuple[str, str]] = []
    if t.where:
        clauses.append(("where", " and ".join(_constraint(c) for c in t.where)))
    clauses.append(("pre", pre))
    clauses.append(("post", post))
    if t.effects:
        clauses.append(("effects", ", ".join(_literal(e) for e in t.effects)))
    if t.cost != 1:
        clauses.append(("cost", str(t.cost)))
    if t.sees:
        clauses.append(("sees", ", ".join(t.sees)))
    width = max(len(k) for k, _ in clauses) + 1
    lines = [head] + [f"{INDENT}{k.ljust(width)}{v}" for k, v in clauses]
    if tiles:  # written like an environment line's arguments, unpadded
        lines.append(INDENT + tiles)
    return "\n".join(lines)


def _constraint(c: Constraint) -> str:
    if c.kind == "literal":
        assert c.literal is not None
        return _literal(c.literal)
    return f"{c.left} {'=' if c.kind == 'eq' else '!='} {c.right}"


def _one_line_parts(t: TopSchema) -> tuple[str, str, str] | None:
    """(name, pre, post) of a TOP printed on one line, or None when it needs several."""
    if t.params or t.where or t.effects or t.cost != 1 or t.sees or t.tiles:
        return None
    pre, post = _condition(t.pre), _condition(t.post)
    if len(f"top {t.name} pre {pre} post {post}") > LINE_WIDTH:
        return None
    return t.name, pre, post


def align_tops(parts: list[tuple[str, str, str]]) -> list[str]:
    """A run of one-line TOPs as a table: names and pre-images padded to a common width."""
    if len(parts) == 1:
        name, pre, post = parts[0]
        return [f"top {name} pre {pre} post {post}"]
    wn = max(len(n) for n, _, _ in parts)
    wp = max(len(p) for _, p, _ in parts)
    return [f"top {n.ljust(wn)}  pre {p.ljust(wp)}  post {q}" for n, p, q in parts]


def format_goal(g: Goal) -> str:
    """A ``goal`` line; an empty condition prints as ``true``."""
    return f"goal {g.name} = {_condition(g.condition)}"


def format_init(i: Init) -> str:
    """An ``init`` line, wrapped like any other (see :func:`_init_text`)."""
    return _init_text(i.name, [_atom(a) for a in i.atoms])


def _init_text(name: str, atoms: list[str]) -> str:
    """``init NAME = a and b …`` wrapped at :data:`LINE_WIDTH`, continuation lines indented."""
    if not atoms:
        return f"init {name} = true"
    lines: list[str] = []
    current = f"init {name} = {atoms[0]}"
    for piece in atoms[1:]:
        # leave room for the " and" a later wrap appends to this line
        if len(current) + len(" and ") + len(piece) + len(" and") > LINE_WIDTH:
            lines.append(current + " and")
            current = INDENT + piece
        else:
            current += " and " + piece
    lines.append(current)
    return "\n".join(lines)


def format_environment(e: Environment) -> str:
    """An ``environment`` line with values re-quoted so they read back unchanged."""
    if not e.params:
        return f"environment {e.name}"
    return f"environment {e.name}({_args(e.params)})"


def _args(params: tuple[tuple[str, EnvValue], ...]) -> str:
    """``key = value, …``: an ``environment`` line's or a ``tiles`` clause's arguments."""
    return ", ".join(f"{k} = {_value(v)}" for k, v in params)


def format_domain(domain: Domain) -> str:
    """A resolved domain as one canonical, self-contained ``.tops`` file."""
    blocks: list[list[str]] = [[f"domain {domain.name}"]]
    blocks.append([format_type(t) for t in domain.types])
    blocks.append([format_predicate(p) for p in domain.predicates])
    if domain.facts:
        order = {p.name: i for i, p in enumerate(domain.predicates)}
        facts = sorted(domain.facts, key=lambda a: (order[a.predicate], a.args))
        blocks.append([format_facts(facts)])
    run: list[tuple[str, str, str]] = []
    for schema in domain.schemas:
        parts = _one_line_parts(schema)
        if parts is not None:
            run.append(parts)
            continue
        if run:
            blocks.append(align_tops(run))
            run = []
        blocks.append([format_top(schema)])
    if run:
        blocks.append(align_tops(run))
    blocks.append([format_goal(g) for g in domain.goals])
    blocks.append([format_init(i) for i in domain.inits])
    if domain.environment is not None:
        blocks.append([format_environment(domain.environment)])
    merged: list[list[str]] = []
    for block in blocks:
        if not block:
            continue
        plain = all("\n" not in line for line in block)
        same = merged and _kind(block) == _kind(merged[-1]) and _kind(block) != "top"
        if same and plain and all("\n" not in x for x in merged[-1]):
            merged[-1].extend(block)
        else:
            merged.append(block)
    return "\n\n".join("\n".join(b) for b in merged) + "\n"


def _kind(block: list[str]) -> str:
    return block[0].split(" ", 1)[0]


# ---------------------------------------------------------------------------
# syntax tree → model pieces (no resolution needed to print)


def _atom_of(node: AtomNode) -> Atom:
    """The model atom an atom node spells (the printers take model objects)."""
    return Atom(node.predicate.value, tuple(t.value for t in node.args))


def _literal_of(node: LiteralNode) -> Literal:
    """The model literal a literal node spells."""
    return Literal(_atom_of(node.atom), node.positive)


def _condition_of(node: ConditionNode) -> tuple[Literal, ...]:
    """The literals of a condition node, in source order."""
    return tuple(_literal_of(n) for n in node.literals)


def _params_of(params: tuple[ParamNode, ...]) -> tuple[Param, ...]:
    """Model parameters of a parameter list, as written (types unresolved)."""
    return tuple(Param(p.name.value, p.type.value) for p in params)


def _constraint_of(node: ConstraintNode) -> Constraint:
    """The model constraint a ``where`` clause node spells."""
    if node.kind == "literal":
        assert node.literal is not None
        return Constraint("literal", literal=_literal_of(node.literal))
    assert node.left is not None and node.right is not None
    return Constraint(node.kind, left=node.left.value, right=node.right.value)


def format_decl(decl: Decl) -> str:
    """The canonical text of one declaration as written."""
    if isinstance(decl, DomainDecl):
        return f"domain {decl.name.value}"
    if isinstance(decl, ImportDecl):
        return f"import {quoted(decl.path)}"
    if isinstance(decl, TypeDecl):
        return format_type(TypeDef(decl.name.value, tuple(c.value for c in decl.constants)))
    if isinstance(decl, PredicateDecl):
        mods = [m.value for m in decl.modifiers if m.value == "exclusive"]
        mods += [f"exclusive({', '.join(n.value for n in names)})" for _, names in decl.keys]
        mods += [m.value for m in decl.modifiers if m.value != "exclusive"]
        text = f"predicate {decl.name.value}{_params(_params_of(decl.params))}"
        return text + "".join(f" {m}" for m in mods)
    if isinstance(decl, FactDecl):
        return format_facts(_atom_of(a) for a in decl.atoms)
    if isinstance(decl, TopDecl):
        return format_top(_schema_of(decl))
    if isinstance(decl, GoalDecl):
        return f"goal {decl.name.value} = {_condition(_condition_of(decl.condition))}"
    if isinstance(decl, InitDecl):
        return _init_text(decl.name.value, [_literal(lit) for lit in _condition_of(decl.condition)])
    assert isinstance(decl, EnvironmentDecl)
    return format_environment(Environment(decl.name.value, _args_of(decl.args)))


def _args_of(args: tuple[EnvArgNode, ...]) -> tuple[tuple[str, EnvValue], ...]:
    """The ``key = value`` arguments as written, their values typed (a bare name: a string)."""
    params: list[tuple[str, EnvValue]] = []
    for arg in args:
        v = arg.value
        value: EnvValue = v.text
        if v.kind == "int":
            value = int(v.text)
        elif v.kind == "float":
            value = float(v.text)
        elif v.kind == "bool":
            value = v.text == "true"
        params.append((arg.key.value, value))
    return tuple(params)


def _schema_of(decl: TopDecl) -> TopSchema:
    return TopSchema(
        decl.name.value,
        _params_of(decl.params),
        tuple(_constraint_of(c) for c in decl.where),
        _condition_of(decl.pre),
        _condition_of(decl.post),
        tuple(_literal_of(e) for e in decl.effects),
        cost=int(decl.cost.value) if decl.cost is not None else 1,
        sees=tuple(i.value for i in decl.sees),
        tiles=_args_of(decl.tiles),
    )


def _check_numbers(node: FileNode, lines: list[str]) -> None:
    """Refuse a number no float can hold (``1e400``): formatted, it would read ``inf``."""
    diags = []
    for decl in node.decls:
        if isinstance(decl, EnvironmentDecl):
            args = decl.args
        elif isinstance(decl, TopDecl):
            args = decl.tiles
        else:
            continue
        for arg in args:
            v = arg.value
            if v.kind == "float" and not math.isfinite(float(v.text)):
                loc = v.loc
                span = Span(node.path, loc.line, loc.column, loc.end_line, loc.end_column)
                message = f"number {v.text} is too large for a floating-point value"
                diags.append(Diagnostic(span, message, lines[loc.line - 1]))
    if diags:
        raise SourceError(diags)


def format_file(node: FileNode) -> str:
    """Reformat a parsed file, keeping its imports, comments and paragraph breaks.

    Consecutive one-line TOPs (no blank line or comment between them) are
    aligned as a table.
    """
    lines = node.source.split("\n")
    _check_numbers(node, lines)
    blank = {i + 1 for i, text in enumerate(lines) if not text.strip()}
    out: list[str] = []
    comments = list(node.comments)
    ci = 0
    last_line = 0  # last source line already emitted
    run: list[tuple[str, str, str]] = []

    def gap(start: int, end: int) -> bool:
        return any(n in blank for n in range(start + 1, end))

    def flush() -> None:
        if run:
            out.extend(align_tops(run))
            run.clear()

    for decl in node.decls:
        first = decl.loc.line
        while ci < len(comments) and comments[ci].line < first:
            c = comments[ci]
            flush()
            if out and gap(last_line, c.line):
                out.append("")
            out.append(c.text.rstrip())
            last_line = c.line
            ci += 1
        if (out or run) and gap(last_line, first):
            flush()
            out.append("")
        inner: list[str] = []
        while ci < len(comments) and comments[ci].line <= decl.loc.end_line:
            inner.append(comments[ci].text.rstrip())
            ci += 1
        parts = _one_line_parts(_schema_of(decl)) if isinstance(decl, TopDecl) else None
        if inner or parts is None:
            flush()
        out.extend(inner)
        if parts is not None:
            run.append(parts)
        else:
            out.append(format_decl(decl))
        last_line = decl.loc.end_line
    flush()
    while ci < len(comments):
        c = comments[ci]
        if out and gap(last_line, c.line):
            out.append("")
        out.append(c.text.rstrip())
        last_line = c.line
        ci += 1
    return "\n".join(out) + "\n" if out else ""
