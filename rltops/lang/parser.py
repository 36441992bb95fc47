"""Pass 1 and 2: text → Lark (LALR, grammar in ``tops.lark``) → syntax tree with locations.

Syntax errors are translated into words a user knows ("expected `post` after
the pre-image") and, after an error, parsing resumes at the next line that
starts a declaration so one run reports several errors.
"""

from __future__ import annotations

import difflib
import re
from functools import cache
from importlib import resources
from typing import Any

from lark import Lark, Token, Transformer
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from rltops.errors import Diagnostic, SourceError, Span
from rltops.lang.ast import (
    AtomNode,
    Comment,
    ConditionNode,
    ConstraintNode,
    Decl,
    DomainDecl,
    EnvArgNode,
    EnvironmentDecl,
    FactDecl,
    FileNode,
    GoalDecl,
    Ident,
    ImportDecl,
    InitDecl,
    LiteralNode,
    Loc,
    ParamNode,
    PredicateDecl,
    TopDecl,
    TypeDecl,
    ValueNode,
)
from rltops.lang.source import normalise_newlines
from rltops.strips.gcpause import paused_gc

__all__ = ["KEYWORDS", "parse_condition_text", "parse_file_text", "unescape_string"]

DECL_KEYWORDS = frozenset(
    {"domain", "import", "type", "predicate", "fact", "top", "goal", "init", "environment"}
)
KEYWORDS = DECL_KEYWORDS | {
    "exclusive",
    "static",
    "where",
    "pre",
    "post",
    "effects",
    "cost",
    "sees",
    "tiles",
    "and",
    "not",
    "true",
    "false",
}
_MAX_SYNTAX_ERRORS = 20
_COMMENT = "COMMENT"
"""The grammar's comment terminal: ignored by the parser, kept by the lexer for the formatter."""


def _loc(tok: Token) -> Loc:
    return Loc(tok.line, tok.column, tok.end_line, tok.end_column)  # type: ignore[arg-type]


def _ident(tok: Token) -> Ident:
    if tok.type == "INT":
        return Ident(str(int(tok.value)), _loc(tok), is_int=True)
    return Ident(tok.value, _loc(tok))


_ESCAPES = {"n": "\n", "t": "\t", '"': '"', "\\": "\\"}


def unescape_string(text: str) -> str:
    """The value of a double-quoted string token (``\\"``, ``\\\\``, ``\\n``, ``\\t``); any
    other backslash is kept as it is (``"C:\\x"`` is ``C:\\x``, never ``C:x``)."""
    body = text[1:-1]
    return re.sub(r"\\(.)", lambda m: _ESCAPES.get(m.group(1), m.group(0)), body)


class _ToAst(Transformer[Token, Any]):
    """Builds AST nodes while parsing (no intermediate parse tree, for speed).

    Each rule's children are unpacked into names in the order of its production in
    ``tops.lark`` (an absent ``[optional]`` part is None: ``maybe_placeholders``).
    """

    def start(self, decls: list[Decl]) -> list[Decl]:
        return decls

    def domain_decl(self, c: list[Token]) -> DomainDecl:
        keyword, name = c
        return DomainDecl(_ident(name), _loc(keyword).to(_loc(name)))

    def import_decl(self, c: list[Token]) -> ImportDecl:
        keyword, path = c
        return ImportDecl(unescape_string(path.value), _loc(path), _loc(keyword).to(_loc(path)))

    def type_decl(self, c: list[Any]) -> TypeDecl:
        keyword, name, _eq, _open, *items, close = c
        consts = tuple(_ident(t) for t in items if t is not None and t.type != "COMMA")
        return TypeDecl(_ident(name), consts, _loc(keyword).to(_loc(close)))

    def params(self, c: list[Any]) -> tuple[tuple[ParamNode, ...], Loc]:
        _open, *items, close = c
        return tuple(p for p in items if isinstance(p, ParamNode)), _loc(close)

    def param(self, c: list[Token]) -> ParamNode:
        name, _colon, type_name = c
        return ParamNode(_ident(name), _ident(type_name))

    def key(self, c: list[Any]) -> tuple[tuple[Ident, ...], Loc]:
        _open, *items, close = c
        return tuple(_ident(t) for t in items if t.type == "NAME"), _loc(close)

    def modifier(self, c: list[Any]) -> Ident | tuple[Ident, tuple[Ident, ...], Loc]:
        word, *rest = c  # EXCLUSIVE [key] | STATIC
        key = rest[0] if rest else None
        if key is not None:
            names, end = key
            return _ident(word), names, end
        return _ident(word)

    def predicate_decl(self, c: list[Any]) -> PredicateDecl:
        keyword, name_tok, params_part, *modifiers = c
        name = _ident(name_tok)
        params: tuple[ParamNode, ...] = ()
        end = name.loc
        if params_part is not None:
            params, end = params_part
        mods: list[Ident] = []
        keys: list[tuple[Ident, tuple[Ident, ...]]] = []
        for m in modifiers:
            if isinstance(m, tuple):
                keys.append((m[0], m[1]))
                end = m[2]
            else:
                mods.append(m)
                end = m.loc
        return PredicateDecl(name, params, tuple(mods), _loc(keyword).to(end), tuple(keys))

    def fact_decl(self, c: list[Any]) -> FactDecl:
        keyword, *items = c
        atoms = tuple(a for a in items if isinstance(a, AtomNode))
        return FactDecl(atoms, _loc(keyword).to(atoms[-1].loc))

    def args(self, c: list[Any]) -> tuple[tuple[Ident, ...], Loc]:
        _open, *items, close = c
        terms = tuple(_ident(t) for t in items if t is not None and t.type != "COMMA")
        return terms, _loc(close)

    def atom(self, c: list[Any]) -> AtomNode:
        name_tok, args_part = c
        name = _ident(name_tok)
        if args_part is None:
            return AtomNode(name, (), name.loc)
        args, end = args_part
        return AtomNode(name, args, name.loc.to(end))

    def literal(self, c: list[Any]) -> LiteralNode:
        negation, atom = c
        if negation is None:
            return LiteralNode(atom, True, atom.loc)
        return LiteralNode(atom, False, _loc(negation).to(atom.loc))

    def condition(self, c: list[Any]) -> ConditionNode:
        first = c[0]  # TRUE | literal (AND literal)*
        if not isinstance(first, LiteralNode):
            return ConditionNode((), _loc(first))
        lits = tuple(x for x in c if isinstance(x, LiteralNode))
        return ConditionNode(lits, lits[0].loc.to(lits[-1].loc))

    def constraint(self, c: list[Any]) -> ConstraintNode:
        (lit,) = c
        return ConstraintNode("literal", lit.loc, literal=lit)

    def neq_constraint(self, c: list[Token]) -> ConstraintNode:
        left, _neq, right = c
        return ConstraintNode(
            "neq", _loc(left).to(_loc(right)), left=_ident(left), right=_ident(right)
        )

    def eq_constraint(self, c: list[Token]) -> ConstraintNode:
        left, _eq, right = c
        return ConstraintNode(
            "eq", _loc(left).to(_loc(right)), left=_ident(left), right=_ident(right)
        )

    def where_clause(self, c: list[Any]) -> tuple[ConstraintNode, ...]:
        return tuple(x for x in c if isinstance(x, ConstraintNode))

    def pre_clause(self, c: list[Any]) -> ConditionNode:
        _keyword, cond = c
        assert isinstance(cond, ConditionNode)
        return cond

    post_clause = pre_clause

    def effects_clause(self, c: list[Any]) -> tuple[LiteralNode, ...]:
        return tuple(x for x in c if isinstance(x, LiteralNode))

    def cost_clause(self, c: list[Any]) -> Ident:
        _keyword, amount = c
        return _ident(amount)

    def sees_clause(self, c: list[Any]) -> tuple[Ident, ...]:
        _keyword, *items = c  # NAME (COMMA NAME)*
        return tuple(_ident(t) for t in items[::2])

    def tiles_clause(self, c: list[Any]) -> tuple[tuple[EnvArgNode, ...], Loc]:
        keyword, (args, end) = c  # TILES env_args
        return args, _loc(keyword).to(end)

    def top_decl(self, c: list[Any]) -> TopDecl:
        keyword, name, params_part, where_part, pre, post, effects_part, cost, sees_part, tiles = c
        params: tuple[ParamNode, ...] = params_part[0] if params_part is not None else ()
        where: tuple[ConstraintNode, ...] = where_part or ()
        effects: tuple[LiteralNode, ...] = effects_part or ()
        sees: tuple[Ident, ...] = sees_part or ()
        end = effects[-1].loc if effects else post.loc
        if cost is not None:
            end = cost.loc
        if sees:
            end = sees[-1].loc
        tiles_args: tuple[EnvArgNode, ...] = ()
        tiles_loc: Loc | None = None
        if tiles is not None:
            tiles_args, tiles_loc = tiles
            end = tiles_loc
        loc = _loc(keyword).to(end)
        return TopDecl(
            _ident(name), params, where, pre, post, effects, loc, cost, sees, tiles_args, tiles_loc
        )

    def goal_decl(self, c: list[Any]) -> GoalDecl:
        keyword, name, _eq, cond = c
        return GoalDecl(_ident(name), cond, _loc(keyword).to(cond.loc))

    def init_decl(self, c: list[Any]) -> InitDecl:
        keyword, name, _eq, cond = c
        return InitDecl(_ident(name), cond, _loc(keyword).to(cond.loc))

    def env_arg(self, c: list[Token]) -> EnvArgNode:
        name, _eq, tok = c
        kinds = {"STRING": "string", "INT": "int", "FLOAT": "float", "NAME": "name"}
        if tok.type in ("TRUE", "FALSE"):
            value = ValueNode("bool", tok.value, _loc(tok))
        elif tok.type == "STRING":
            value = ValueNode("string", unescape_string(tok.value), _loc(tok))
        else:
            value = ValueNode(kinds[tok.type], tok.value, _loc(tok))  # type: ignore[arg-type]
        return EnvArgNode(_ident(name), value)

    def env_args(self, c: list[Any]) -> tuple[tuple[EnvArgNode, ...], Loc]:
        _open, *items, close = c
        return tuple(x for x in items if isinstance(x, EnvArgNode)), _loc(close)

    def environment_decl(self, c: list[Any]) -> EnvironmentDecl:
        keyword, name_tok, args_part = c
        name = _ident(name_tok)
        if args_part is None:
            return EnvironmentDecl(name, (), _loc(keyword).to(name.loc))
        args, end = args_part
        return EnvironmentDecl(name, args, _loc(keyword).to(end))


def _previous_token(text: str, tok: Token) -> Token | None:
    """The token before ``tok`` in ``text`` (the last one the parser accepted), or None.

    Found again by Lark's lexer when an error is reported, so no parse keeps state aside.
    """
    previous = None
    try:
        for seen in _parser().lex(text):
            if seen.start_pos is None or tok.start_pos is None or seen.start_pos >= tok.start_pos:
                break
            previous = seen
    except UnexpectedInput:  # a character the lexer refuses, after the tokens wanted
        pass
    return previous


def _grammar() -> str:
    return resources.files("rltops.lang").joinpath("tops.lark").read_text(encoding="utf-8")


@cache
def _parser() -> Lark:
    """Lark's LALR(1) parser of ``tops.lark``, its basic lexer (keywords are reserved
    everywhere), and the syntax tree built while parsing (``transformer=``)."""
    return Lark(
        _grammar(),
        parser="lalr",
        lexer="basic",
        maybe_placeholders=True,
        transformer=_ToAst(),
        start=["start", "condition"],
    )


@cache
def _recovery_parser() -> Lark:
    """The same grammar without the transformer: used only to find further syntax errors."""
    return Lark(_grammar(), parser="lalr", lexer="basic", maybe_placeholders=True, start="start")


@cache
def _comment_scanner() -> re.Pattern[str]:
    """Strings or comments, from the grammar's own terminals: the leftmost match is a string
    wherever a ``#`` is inside one, so the comments found are the lexer's ``COMMENT`` tokens."""
    lark = _parser()
    string = lark.get_terminal("STRING").pattern.to_regexp()
    comment = lark.get_terminal(_COMMENT).pattern.to_regexp()
    return re.compile(f"(?:{string})|(?P<comment>{comment})")


def _comments(text: str) -> tuple[Comment, ...]:
    """The comments of ``text`` (which parsed), with their 1-based lines and columns."""
    out: list[Comment] = []
    line, line_start, pos = 1, 0, 0
    for m in _comment_scanner().finditer(text):
        start = m.start("comment")
        if start < 0:
            continue
        newlines = text.count("\n", pos, start)
        if newlines:
            line += newlines
            line_start = text.rfind("\n", pos, start) + 1
        out.append(Comment(line, start - line_start + 1, m.group("comment")))
        pos = start
    return tuple(out)


# ---------------------------------------------------------------------------
# syntax error messages

_WORDS = {
    "NAME": "a name",
    "INT": "an integer",
    "FLOAT": "a number",
    "STRING": 'a string in double quotes ("...")',
    "NEQ": "`!=`",
    "EQ": "`=`",
    "LPAR": "`(`",
    "RPAR": "`)`",
    "LBRACE": "`{`",
    "RBRACE": "`}`",
    "COMMA": "`,`",
    "COLON": "`:`",
    "$END": "the end of the file",
}


def _word(terminal: str) -> str:
    if terminal in _WORDS:
        return _WORDS[terminal]
    return f"`{terminal.lower()}`"


_VALUE_TERMS = frozenset({"STRING", "INT", "FLOAT", "NAME", "TRUE", "FALSE"})


def _describe_expected(expected: set[str]) -> str:
    decl_starts = {k.upper() for k in DECL_KEYWORDS}
    terms = set(expected)
    parts: list[str] = []
    new_decl = decl_starts <= terms
    if new_decl:
        terms -= decl_starts | {"$END"}
    if terms >= _VALUE_TERMS:
        terms -= _VALUE_TERMS
        parts.append("a value (a string, a number, `true`, `false` or a name)")
    elif {"NAME", "NOT", "TRUE"} <= terms:
        terms -= {"NAME", "NOT", "TRUE"}
        parts.append("a condition (`true`, or literals joined by `and`)")
    elif {"NAME", "NOT", "INT"} <= terms:
        terms -= {"NAME", "NOT", "INT"}
        parts.append("a `where` test (a static literal, `x = y` or `x != y`)")
    elif {"NAME", "NOT"} <= terms:
        terms -= {"NAME", "NOT"}
        parts.append("a literal (such as `p(a)` or `not p(a)`)")
    order = sorted(terms, key=lambda t: (t == "$END", t))
    parts.extend(_word(t) for t in order)
    if new_decl:
        if parts:
            parts.append("a new declaration")
        else:
            parts.append("a declaration (`domain`, `type`, `predicate`, `top`, `goal`, …)")
    if len(parts) == 1:
        return parts[0]
    return ", ".join(parts[:-1]) + " or " + parts[-1]


def _found(tok: Token) -> str:
    if tok.type == "$END":
        return "the end of the file"
    if tok.type == "NAME":
        return f"name '{tok.value}'"
    if tok.type in ("INT", "FLOAT"):
        return f"number {tok.value}"
    if tok.type == "STRING":
        return f"string {tok.value}"
    if tok.value.lower() in KEYWORDS:
        return f"`{tok.value}`"
    return f"'{tok.value}'"


def _context(stack: list[Any]) -> str | None:
    """The keyword of the declaration being parsed when the error happened."""
    for item in reversed(stack):
        if isinstance(item, Token) and item.value in DECL_KEYWORDS and item.type != "NAME":
            return str(item.value)
    return None


_CHAR_HINTS = {
    "&": " (the literals of a condition are joined by `and`)",
    "|": " (a condition is a conjunction: there is no `or`)",
    "!": " (negation is written `not`)",
    "'": ' (strings are written in double quotes: "...")',
    ";": " (use `,` between the items of a list)",
}


def _last_token(stack: list[Any]) -> str | None:
    """The type of the token just before the error, when it is still on the parser's stack."""
    if stack and isinstance(stack[-1], Token):
        return str(stack[-1].type)
    return None


def _starts_new_declaration(tok: Token, previous: Token | None) -> bool:
    """Whether ``tok`` is a declaration keyword on a later line than the token before it.

    Then the declaration before it is incomplete, and the message is about that.
    """
    if str(tok.type) in ("NAME", "$END") or str(tok.value) not in DECL_KEYWORDS:
        return False
    return previous is not None and int(previous.end_line or 0) < int(tok.line or 0)


def _syntax_message(
    err: UnexpectedToken, stack: list[Any], previous: Token | None, offset: int = 0
) -> str:
    """Words for one unexpected token; at the end of the file, no "found …" tail.

    ``offset`` is the number of lines before the text that was parsed.
    """
    # ``accepts`` is exact; ``expected`` may hold tokens of merged LALR states
    expected: set[str] = set(getattr(err, "accepts", None) or err.expected)
    decl = _context(stack)
    prev = _last_token(stack)
    tok = err.token
    kind = str(tok.type)
    starts_line = _starts_new_declaration(tok, previous)
    if kind == "$END":
        tail = ""
    elif starts_line:
        tail = f", but line {int(tok.line or 0) + offset} starts a new `{tok.value}`"
    else:
        tail = f", found {_found(tok)}"
    if kind == "NAME":
        words = [t.lower() for t in expected if t.lower() in KEYWORDS]
        close = difflib.get_close_matches(str(tok.value), words, n=1, cutoff=0.7)
        if close:
            tail += f" (did you mean `{close[0]}`?)"
    keyword = kind not in ("NAME", "$END") and str(tok.value) in KEYWORDS
    # a wrong separator
    if decl == "top" and kind == "AND" and "COMMA" in expected:
        return "side effects are separated by `,`, not `and`"
    if decl == "fact" and kind == "AND":
        return "facts are separated by `,`, not `and`"
    if kind == "COMMA" and "AND" in expected:
        return "the literals of a condition are joined by `and`, not `,`"
    # nothing after a connective
    if prev == "AND" and "NAME" in expected:
        return f"expected {_describe_expected(expected)} after `and`{tail}"
    if prev == "NOT" and "NAME" in expected:
        return f"expected an atom after `not`{tail}"
    if prev == "FACT":
        return f"expected an atom after `fact`{tail}"
    if prev == "COMMA" and decl == "top" and "NOT" in expected:
        return f"expected a side effect after `,`{tail}"
    if prev == "COMMA" and decl == "fact" and expected == {"NAME"}:
        return f"expected a fact after `,`{tail}"
    # a keyword where a name is wanted, unless it starts a new declaration: then
    # the declaration before it is incomplete
    if keyword and "NAME" in expected and not starts_line:
        return f"`{tok.value}` is a reserved word and cannot be used as a name"
    if decl == "top":
        if "POST" in expected:
            return f"expected `post` after the pre-image{tail}"
        if "PRE" in expected:
            return f"expected `pre` (the pre-image) after the TOP's header{tail}"
    if decl == "goal" and expected == {"EQ"}:
        return f"expected `=` after the goal's name{tail}"
    if decl == "init" and expected == {"EQ"}:
        return f"expected `=` after the initial state's name{tail}"
    if decl == "type" and "RBRACE" in expected and "COMMA" in expected:
        return f"expected `,` or `}}` in the type's list of constants{tail}"
    if decl == "type" and "LBRACE" in expected:
        return f"expected `{{` to start the type's constants{tail}"
    if decl == "predicate" and "COLON" in expected:
        return f"expected `:` and a type after the parameter name{tail}"
    return f"expected {_describe_expected(expected)}{tail}"


def _end_position(text: str) -> tuple[int, int]:
    stripped = text.rstrip()
    if not stripped:
        return 1, 1
    line = stripped.count("\n") + 1
    col = len(stripped) - (stripped.rfind("\n") + 1)
    return line, col + 1


def _line_starts(lines: list[str]) -> list[int]:
    """1-based numbers of lines whose first word is a declaration keyword."""
    starts = []
    for i, raw in enumerate(lines, 1):
        word = raw.lstrip().split("(", 1)[0].split(None, 1)
        if word and word[0] in DECL_KEYWORDS:
            starts.append(i)
    return starts


def _diagnostic(
    path: str, lines: list[str], line: int, col: int, width: int, msg: str
) -> Diagnostic:
    text = lines[line - 1] if 0 < line <= len(lines) else ""
    return Diagnostic(Span(path, line, col, line, col + width), msg, text)


def _translate(
    err: UnexpectedInput, path: str, lines: list[str], offset: int, text: str
) -> tuple[Diagnostic, int]:
    """A diagnostic for one Lark error, and the (absolute) line where it happened."""
    if isinstance(err, UnexpectedToken):
        tok = err.token
        if tok.type == "$END":
            if getattr(tok, "end_line", None) and tok.end_column is not None:
                # Lark gives the end-of-file token the position of the last real token
                line, col = int(tok.end_line), int(tok.end_column)
            else:
                line, col = _end_position(text)
            line += offset
            diag = _diagnostic(
                path,
                lines,
                line,
                col,
                1,
                "unexpected end of file: " + _syntax_message(err, _stack(err), None),
            )
            return diag, line
        line = int(tok.line) + offset
        previous = _previous_token(text, tok)
        msg = _syntax_message(err, _stack(err), previous, offset)
        if previous is not None and _starts_new_declaration(tok, previous):
            # point just after the incomplete declaration, not at the next one
            at_line = int(previous.end_line or 0) + offset
            diag = _diagnostic(path, lines, at_line, int(previous.end_column or 1), 1, msg)
            return diag, line
        width = max(len(str(tok.value)), 1) if tok.end_line == tok.line else 1
        return _diagnostic(path, lines, line, int(tok.column), width, msg), line
    if isinstance(err, UnexpectedCharacters):
        line = int(err.line) + offset
        bad = lines[line - 1][err.column - 1] if 0 < line <= len(lines) else "?"
        if bad == '"':
            msg = 'unterminated string: a string must close with `"` on the same line'
        else:
            msg = f"unexpected character {bad!r}{_CHAR_HINTS.get(bad, '')}"
        return _diagnostic(path, lines, line, int(err.column), 1, msg), line
    line = int(getattr(err, "line", 1) or 1) + offset
    return _diagnostic(path, lines, line, int(getattr(err, "column", 1) or 1), 1, str(err)), line


def _stack(err: UnexpectedToken) -> list[Any]:
    ip = getattr(err, "interactive_parser", None)
    if ip is None:
        return []
    return list(getattr(ip.parser_state, "value_stack", []))


def _collect_syntax_errors(first: UnexpectedInput, path: str, text: str) -> list[Diagnostic]:
    """All syntax errors: after each, resume at the next line that starts a declaration."""
    lines = text.split("\n")
    starts = _line_starts(lines)
    diags: list[Diagnostic] = []
    err: UnexpectedInput | None = first
    offset = 0
    chunk = text
    while err is not None and len(diags) < _MAX_SYNTAX_ERRORS:
        diag, line = _translate(err, path, lines, offset, chunk)
        diags.append(diag)
        at_start = (
            isinstance(err, UnexpectedToken)
            and err.token.type != "$END"
            and str(err.token.value) in DECL_KEYWORDS
            and lines[line - 1].lstrip().startswith(str(err.token.value))
        )
        nxt = [s for s in starts if s > line or (at_start and s == line)]
        if not nxt or nxt[0] <= offset:
            break
        offset = nxt[0] - 1
        chunk = "\n".join(lines[offset:])
        try:
            _recovery_parser().parse(chunk)
            err = None
        except UnexpectedInput as again:
            err = again
    return diags


def parse_file_text(text: str, path: str) -> FileNode:
    """Parse ``.tops`` source into a :class:`FileNode`, or raise :class:`SourceError`
    (``\\r\\n`` and a lone ``\\r`` end lines as ``\\n`` does)."""
    text = normalise_newlines(text)
    try:
        with paused_gc():
            decls: Any = _parser().parse(text, start="start")
    except UnexpectedInput as err:
        raise SourceError(_collect_syntax_errors(err, path, text)) from None
    return FileNode(path, tuple(decls), _comments(text), text)


def parse_condition_text(text: str, path: str) -> ConditionNode:
    """Parse a lone condition (``room(0)``, ``on(a, b) and not clear(a)``), e.g. from a CLI."""
    text = normalise_newlines(text)
    try:
        node: Any = _parser().parse(text, start="condition")
        assert isinstance(node, ConditionNode)
    except UnexpectedInput as err:
        lines = text.split("\n")
        diag, _ = _translate(err, path, lines, 0, text)
        message = diag.message.replace("end of file", "end of the condition").replace(
            "end of the file", "end of the condition"
        )
        raise SourceError([Diagnostic(diag.span, message, diag.source_line)]) from None
    return node
