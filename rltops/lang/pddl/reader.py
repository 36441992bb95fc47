"""Reading a PDDL domain and problem into their parts (:class:`Reader`): requirements, types
and ``(either …)`` unions, constants and objects, predicates, cost functions, actions,
``:init`` and the goal, with a diagnostic at the token for every error."""

from __future__ import annotations

import re
from collections.abc import Callable, Container, Sequence
from dataclasses import dataclass, field
from typing import Any

from rltops.errors import Diagnostic, SourceError
from rltops.lang.diagnose import Unit, plural, suggest
from rltops.lang.pddl.sexpr import List, Loc, Node, Sym, parse
from rltops.model import Atom

__all__ = ["IGNORED_REQUIREMENTS", "SUPPORTED_REQUIREMENTS", "UNSUPPORTED_REQUIREMENTS"]

SUPPORTED_REQUIREMENTS = frozenset({":strips", ":typing", ":negative-preconditions", ":equality"})
IGNORED_REQUIREMENTS = frozenset({":action-costs"})
UNSUPPORTED_REQUIREMENTS = frozenset(
    {
        ":disjunctive-preconditions",
        ":existential-preconditions",
        ":universal-preconditions",
        ":quantified-preconditions",
        ":conditional-effects",
        ":fluents",
        ":numeric-fluents",
        ":object-fluents",
        ":adl",
        ":durative-actions",
        ":duration-inequalities",
        ":continuous-effects",
        ":derived-predicates",
        ":timed-initial-literals",
        ":preferences",
        ":constraints",
    }
)


class _Fail(Exception):
    """Stop reading one construct; the diagnostic is already recorded."""


def _unsupported(feature: str) -> str:
    return f"unsupported PDDL feature '{feature}'"


@dataclass
class PAtom:
    """An atom as read, lifted (public: :mod:`.translate` turns it into a model literal)."""

    pred: str
    args: list[tuple[str, bool]]  # (term, is a variable)
    loc: Loc


@dataclass
class PAction:
    """An action schema as read (public: :mod:`.translate` turns it into a TOP schema)."""

    name: str
    loc: Loc
    params: list[tuple[str, str]]  # (variable without '?', PDDL type)
    pre: list[tuple[PAtom, bool]] = field(default_factory=list)
    eqs: list[tuple[bool, tuple[str, bool], tuple[str, bool]]] = field(default_factory=list)
    adds: list[PAtom] = field(default_factory=list)
    dels: list[PAtom] = field(default_factory=list)
    cost: int = 0  # the sum of its (increase (total-cost) N)
    cost_terms: list[tuple[str, list[tuple[str, bool]], Loc]] = field(default_factory=list)


class Reader:
    """Reads one domain file and one problem file into their parts, collecting diagnostics
    (public: :mod:`.task` drives it and :mod:`.translate` reads its parts)."""

    def __init__(self) -> None:
        self.diags: list[Diagnostic] = []
        self.unit: Unit | None = None
        self.domain_unit: Unit | None = None
        self.domain_name = ""
        self.domain_loc: Loc | None = None
        self.costs = False  # :action-costs or a (total-cost) function
        self.metric = False  # (:metric minimize (total-cost)) in the problem
        # static cost functions: (road-length ?a ?b - place) - number, used only in
        # (increase (total-cost) (road-length ?a ?b)), valued by (= (road-length a b) 5)
        self.cost_functions: dict[str, list[tuple[str, str]]] = {}
        self.function_values: dict[tuple[str, tuple[str, ...]], int] = {}
        self.parents: dict[str, str | None] = {}  # type -> parent (None: object)
        self.type_order: list[str] = []
        self.object_used = False
        self.predicates: dict[str, list[tuple[str, str]]] = {}  # name -> [(var, type)]
        self.broken: set[str] = set()  # predicates whose declaration has an error
        self.pred_order: list[str] = []
        self.objects: dict[str, str] = {}  # constant/object -> type, in declaration order
        self.constant_names: set[str] = set()
        self.actions: list[PAction] = []
        self.problem_name = ""
        self.init: list[Atom] = []
        self.init_negative: list[tuple[Atom, Loc]] = []
        self.goal: list[tuple[PAtom, bool]] = []
        self.goal_eqs: list[tuple[bool, tuple[str, bool], tuple[str, bool], Loc]] = []

    # -- reporting -----------------------------------------------------------------------
    def error(self, loc: Loc, message: str) -> None:
        """Record a diagnostic at ``loc`` (public: :mod:`.translate` reports its errors here too)."""
        assert self.unit is not None
        self.diags.append(self.unit.diag(loc, message))

    def _fail(self, loc: Loc, message: str) -> _Fail:
        self.error(loc, message)
        return _Fail()

    # -- shared shapes -------------------------------------------------------------------
    def _define(self, nodes: list[Node], kind: str) -> tuple[Sym, list[Node], Loc]:
        """``(define (KIND NAME) sections…)``: the name and the sections."""
        if not nodes:
            loc = Loc(1, 1, 1, 2)
            raise self._fail(loc, f"empty file: expected `(define ({kind} NAME) …)`")
        first = nodes[0]
        if not isinstance(first, List) or first.head != "define":
            raise self._fail(first.loc, f"expected `(define ({kind} NAME) …)`")
        for extra in nodes[1:]:
            self.error(extra.loc, "unexpected text after the `(define …)` that makes up the file")
        items = first.items
        if len(items) < 2 or not isinstance(items[1], List):
            raise self._fail(first.loc, f"expected `({kind} NAME)` after `define`")
        head = items[1]
        if head.head != kind:
            other = "problem" if kind == "domain" else "domain"
            if head.head == other:
                raise self._fail(
                    head.loc, f"this is a {other} file, but a {kind} file is expected here"
                )
            raise self._fail(head.loc, f"expected `({kind} NAME)` after `define`")
        if (
            len(head.items) != 2
            or not isinstance(head.items[1], Sym)
            or head.items[1].kind != "name"
        ):
            raise self._fail(head.loc, f"expected `({kind} NAME)`: one name")
        return head.items[1], list(items[2:]), first.loc

    def _section(self, node: Node) -> tuple[str, List]:
        if not isinstance(node, List) or not node.items:
            raise self._fail(node.loc, "expected a section such as `(:requirements …)`")
        head = node.items[0]
        if not isinstance(head, Sym) or head.kind != "keyword":
            raise self._fail(node.loc, "expected a section such as `(:requirements …)`")
        return head.text, node

    def _typed_list(self, items: Sequence[Node], want: str) -> list[tuple[Sym, str, bool, Loc]]:
        """``a b - t c`` → [(a, t, True, loc of t), (b, t, True, …), (c, object, False, loc of c)]."""
        out: list[tuple[Sym, str, bool, Loc]] = []
        pending: list[Sym] = []
        i = 0
        while i < len(items):
            node = items[i]
            if isinstance(node, Sym) and node.kind == "operator" and node.text == "-":
                if not pending:
                    raise self._fail(node.loc, f"`-` must follow the {want}s it gives a type to")
                if i + 1 >= len(items):
                    raise self._fail(node.loc, "expected a type after `-`")
                t = items[i + 1]
                if isinstance(t, List):
                    if t.head != "either":
                        raise self._fail(t.loc, "expected a type name or `(either …)` after `-`")
                    type_name = self._either(t)
                elif t.kind != "name":
                    raise self._fail(t.loc, "expected a type name after `-`")
                else:
                    type_name = t.text
                out.extend((p, type_name, True, t.loc) for p in pending)
                pending = []
                i += 2
                continue
            kind = "variable" if want == "variable" else "name"
            if not isinstance(node, Sym) or node.kind != kind:
                what = "a ?variable" if want == "variable" else f"a {want} name"
                raise self._fail(node.loc, f"expected {what}, found {_describe(node)}")
            pending.append(node)
            i += 1
        out.extend((p, "object", False, p.loc) for p in pending)
        return out

    def _either(self, node: List) -> str:
        """``(either a b …)``: the union of the types, coded ``a|b`` (a single type: ``a``)."""
        members: list[str] = []
        for item in node.items[1:]:
            if not isinstance(item, Sym) or item.kind != "name":
                raise self._fail(
                    item.loc, f"expected a type name in `(either …)`, found {_describe(item)}"
                )
            if item.text not in members:
                members.append(item.text)
        if not members:
            raise self._fail(node.loc, "`(either …)` needs at least one type")
        if "object" in members:
            return "object"
        return "|".join(members)

    def _requirements(self, sec: List) -> None:
        for node in sec.items[1:]:
            if not isinstance(node, Sym) or node.kind != "keyword":
                self.error(
                    node.loc, f"expected a requirement such as `:strips`, found {_describe(node)}"
                )
                continue
            flag = node.text
            if flag in SUPPORTED_REQUIREMENTS:
                continue
            if flag in IGNORED_REQUIREMENTS:
                self.costs = True
                continue
            if flag in UNSUPPORTED_REQUIREMENTS:
                self.error(node.loc, _unsupported(flag))
            else:
                self.error(node.loc, f"unknown PDDL requirement '{flag}'")

    def _check_type(self, loc: Loc, name: str) -> None:
        for member in name.split("|"):
            if member == "object":
                self.object_used = True
            elif member not in self.parents:
                raise self._fail(loc, f"unknown type '{member}'{suggest(member, self.parents)}")

    def _ancestors(self, t: str) -> set[str]:
        """``t`` and every type above it (a parent ``(either a b)`` puts ``t`` below both)."""
        seen: set[str] = set()
        todo = [t]
        while todo:
            u = todo.pop()
            if u in seen:
                continue
            seen.add(u)
            parent = self.parents.get(u)
            if parent is not None:
                todo.extend(parent.split("|"))
        return seen

    def _is_subtype(self, sub: str, sup: str) -> bool:
        """Whether every value of type ``sub`` is of type ``sup`` (either may be a union)."""
        if sup == "object" or sub == sup:
            return True
        wanted = sup.split("|")
        return all(not self._ancestors(s).isdisjoint(wanted) for s in sub.split("|"))

    def has_object(self, obj: str, t: str) -> bool:
        """Whether the object or constant ``obj`` is of type ``t`` (declared ``(either a b)``:
        it is of type ``a`` and of type ``b``)."""
        return any(self._is_subtype(m, t) for m in self.objects[obj].split("|"))

    # -- the domain ----------------------------------------------------------------------
    def read_domain(self, unit: Unit) -> None:
        """Read the domain file into this reader's parts; errors go to :attr:`diags`."""
        self.unit = self.domain_unit = unit
        try:
            name, sections, _ = self._define(_parse_or_record(self, unit), "domain")
        except _Fail:
            return
        self.domain_name = name.text
        self.domain_loc = name.loc
        # sections are read in their logical order so a :predicates before :types still works
        order = (":requirements", ":types", ":constants", ":predicates")
        self._read_sections(sections, order, self._domain_section, unique=order)

    def _read_sections(
        self,
        sections: Sequence[Node],
        order: Sequence[str],
        handle: Callable[[str, List], None],
        *,
        unique: Container[str] | None,
    ) -> set[str]:
        """Hand each section to ``handle``: those named in ``order`` first, in that order, then
        the rest as written.  A second section of a ``unique`` key (``None``: of any key) is an
        error.  Returns the keys read."""
        rank = {key: i for i, key in enumerate(order)}
        parsed: list[tuple[int, int, str, List]] = []
        for i, node in enumerate(sections):
            try:
                key, sec = self._section(node)
            except _Fail:
                continue
            parsed.append((rank.get(key, len(order)), i, key, sec))
        seen: set[str] = set()
        for _, _, key, sec in sorted(parsed, key=lambda p: (p[0], p[1])):
            try:
                if key in seen and (unique is None or key in unique):
                    raise self._fail(sec.loc, f"second `({key} …)` section")
                seen.add(key)
                handle(key, sec)
            except _Fail:
                continue
        return seen

    def _domain_section(self, key: str, sec: List) -> None:
        if key == ":requirements":
            self._requirements(sec)
        elif key == ":types":
            self._types(sec)
        elif key == ":constants":
            self._declare_objects(sec.items[1:], constants=True)
        elif key == ":predicates":
            for node in sec.items[1:]:
                try:
                    self._predicate(node)
                except _Fail:
                    continue
        elif key == ":functions":
            self._functions(sec)
        elif key == ":action":
            self._action(sec)
        elif key == ":durative-action":
            raise self._fail(sec.items[0].loc, _unsupported(":durative-actions"))
        elif key == ":derived":
            raise self._fail(sec.items[0].loc, _unsupported(":derived-predicates"))
        elif key == ":constraints":
            raise self._fail(sec.items[0].loc, _unsupported(":constraints"))
        else:
            raise self._fail(sec.items[0].loc, f"unknown domain section '{key}'")

    def _types(self, sec: List) -> None:
        entries = self._typed_list(sec.items[1:], "type")
        mentioned: list[str] = []
        for sym, parent, _, _ in entries:
            for t in (sym.text, *parent.split("|")):
                if t != "object" and t not in mentioned:
                    mentioned.append(t)
            if sym.text == "object" or sym.text == parent:
                continue  # `t - t` (lists like `city truck vehicle - vehicle`) adds nothing
            new_parent = None if parent == "object" else parent
            if self.parents.get(sym.text) not in (None, new_parent):
                raise self._fail(sym.loc, f"type '{sym.text}' is given two parent types")
            self.parents[sym.text] = None if parent == "object" else parent
        for t in mentioned:
            self.parents.setdefault(t, None)
        for sym, _, _, _ in entries:  # a cycle makes a type its own ancestor
            above = self.parents.get(sym.text)
            if above is not None and any(sym.text in self._ancestors(p) for p in above.split("|")):
                raise self._fail(sym.loc, f"type '{sym.text}' is its own ancestor")
        self.type_order = mentioned

    def _declare_objects(self, items: Sequence[Node], constants: bool) -> None:
        what = "constant" if constants else "object"
        for sym, type_name, typed, tloc in self._typed_list(items, what):
            if not typed:
                self.object_used = True
            try:
                self._check_type(tloc, type_name)
            except _Fail:
                continue
            if sym.text in self.objects:
                self.error(sym.loc, f"{what} '{sym.text}' is declared twice")
                continue
            self.objects[sym.text] = type_name
            if constants:
                self.constant_names.add(sym.text)

    def _predicate(self, node: Node) -> None:
        if not isinstance(node, List) or not node.items or not isinstance(node.items[0], Sym):
            raise self._fail(node.loc, "expected a predicate such as `(on ?x ?y)`")
        head = node.items[0]
        if head.kind != "name":
            raise self._fail(head.loc, f"expected a predicate name, found {_describe(head)}")
        if head.text in self.predicates:
            raise self._fail(head.loc, f"predicate '{head.text}' is declared twice")
        self.broken.add(head.text)  # until its parameters are read
        self.predicates[head.text] = self._parameters(node.items[1:])
        self.pred_order.append(head.text)
        self.broken.discard(head.text)

    def _parameters(self, items: Sequence[Node]) -> list[tuple[str, str]]:
        """A predicate's or a function's typed variables: (name without ``?``, type) each."""
        params: list[tuple[str, str]] = []
        for sym, type_name, typed, tloc in self._typed_list(items, "variable"):
            if not typed:
                self.object_used = True
            self._check_type(tloc, type_name)
            params.append((sym.text[1:], type_name))
        return params

    def _functions(self, sec: List) -> None:
        """``(:functions (total-cost) (f ?x - t …) - number)``: the other functions may only
        give action costs (checked where they are used), so only with action costs."""
        costs = self.costs or any(_is_cost_term(n) for n in sec.items[1:])
        for node in sec.items[1:]:
            if isinstance(node, List) and node.head == "total-cost" and len(node.items) == 1:
                self.costs = True
                continue
            if isinstance(node, Sym) and node.kind == "operator" and node.text == "-":
                continue
            if isinstance(node, Sym) and node.text == "number":
                continue
            if (
                costs
                and isinstance(node, List)
                and node.items
                and isinstance(node.items[0], Sym)
                and node.items[0].kind == "name"
                and node.head not in self.cost_functions
            ):
                params = self._parameters(node.items[1:])
                assert node.head is not None
                self.cost_functions[node.head] = params
                continue
            raise self._fail(node.loc, _unsupported(":numeric-fluents"))

    def _action(self, sec: List) -> None:
        items = sec.items
        if len(items) < 2 or not isinstance(items[1], Sym) or items[1].kind != "name":
            raise self._fail(sec.loc, "expected `(:action NAME :parameters (…) …)`")
        name = items[1]
        if any(a.name == name.text for a in self.actions):
            raise self._fail(name.loc, f"action '{name.text}' is declared twice")
        fields: dict[str, Node] = {}
        i = 2
        while i < len(items):
            key = items[i]
            if not isinstance(key, Sym) or key.kind != "keyword":
                raise self._fail(
                    key.loc,
                    f"expected `:parameters`, `:precondition` or `:effect`, found {_describe(key)}",
                )
            if key.text not in (":parameters", ":precondition", ":effect"):
                raise self._fail(key.loc, f"unknown action field '{key.text}'")
            if key.text in fields:
                raise self._fail(key.loc, f"`{key.text}` is given twice")
            if i + 1 >= len(items):
                raise self._fail(key.loc, f"expected a value after `{key.text}`")
            fields[key.text] = items[i + 1]
            i += 2
        params: list[tuple[str, str]] = []
        if ":parameters" in fields:
            plist = fields[":parameters"]
            if not isinstance(plist, List):
                raise self._fail(plist.loc, "expected `(?x - type …)` after `:parameters`")
            names: set[str] = set()
            for sym, type_name, typed, tloc in self._typed_list(plist.items, "variable"):
                if not typed:
                    self.object_used = True
                self._check_type(tloc, type_name)
                if sym.text in names:
                    raise self._fail(sym.loc, f"parameter '{sym.text}' appears twice")
                names.add(sym.text)
                params.append((sym.text[1:], type_name))
        act = PAction(name.text, name.loc, params)
        scope = dict(params)
        if ":precondition" in fields:
            self._condition(fields[":precondition"], scope, act.pre, act.eqs, None)
        if ":effect" in fields:
            self._effect(fields[":effect"], scope, act)
        self.actions.append(act)

    # -- conditions and effects ------------------------------------------------------------
    def _term(self, node: Node, scope: dict[str, str] | None) -> tuple[str, bool]:
        if isinstance(node, List):
            raise self._fail(node.loc, _unsupported(":numeric-fluents") + " (a function term)")
        if node.kind == "variable":
            if scope is None or node.text[1:] not in scope:
                where = (
                    "is not a parameter of the action"
                    if scope is not None
                    else ("cannot appear in a problem (no quantifiers)")
                )
                raise self._fail(node.loc, f"variable '{node.text}' {where}")
            return node.text[1:], True
        if node.kind == "number":
            raise self._fail(node.loc, _unsupported(":numeric-fluents") + " (a number)")
        if node.kind != "name":
            raise self._fail(
                node.loc, f"expected an object or a ?variable, found {_describe(node)}"
            )
        if node.text not in self.objects or (
            scope is not None and node.text not in self.constant_names
        ):
            what = "constant" if scope is not None else "object"
            known = self.constant_names if scope is not None else self.objects
            raise self._fail(node.loc, f"unknown {what} '{node.text}'{suggest(node.text, known)}")
        return node.text, False

    def _arguments(
        self, node: List, what: str, arity: int, scope: dict[str, str] | None
    ) -> list[tuple[str, bool]]:
        """The terms after ``node``'s head, as many as ``what`` (a predicate or a function) takes."""
        args = [self._term(n, scope) for n in node.items[1:]]
        if len(args) != arity:
            raise self._fail(
                node.loc, f"{what} takes {plural(arity, 'argument')}, given {len(args)}"
            )
        return args

    def _atom(self, node: List, scope: dict[str, str] | None) -> PAtom:
        head = node.items[0]
        assert isinstance(head, Sym)
        if head.kind != "name":
            raise self._fail(head.loc, f"expected a predicate name, found {_describe(head)}")
        if head.text in self.broken:
            raise _Fail()  # its declaration is reported already
        if head.text not in self.predicates:
            raise self._fail(
                head.loc, f"unknown predicate '{head.text}'{suggest(head.text, self.predicates)}"
            )
        params = self.predicates[head.text]
        args = self._arguments(node, f"predicate '{head.text}'", len(params), scope)
        for k, ((term, is_var), (_, want), arg) in enumerate(
            zip(args, params, node.items[1:], strict=True), 1
        ):
            have = (scope or {}).get(term, "object") if is_var else self.objects[term]
            fits = self._is_subtype(have, want) if is_var else self.has_object(term, want)
            if not fits:
                what = f"?{term}" if is_var else f"'{term}'"
                raise self._fail(
                    arg.loc,
                    f"argument {k} of '{head.text}' must be of type {_type_text(want)}, "
                    f"but {what} has type {_type_text(have)}",
                )
        return PAtom(head.text, args, node.loc)

    def _condition(
        self,
        node: Node,
        scope: dict[str, str] | None,
        lits: list[tuple[PAtom, bool]],
        eqs: list[Any],
        goal: bool | None,
    ) -> None:
        if isinstance(node, Sym):
            raise self._fail(
                node.loc, f"expected a condition in parentheses, found {_describe(node)}"
            )
        if not node.items:
            return  # `()`: the empty conjunction
        head = node.head
        if head is None:
            raise self._fail(node.items[0].loc, "expected a predicate, `and` or `not`")
        if head == "and":
            for item in node.items[1:]:
                self._condition(item, scope, lits, eqs, goal)
            return
        if head == "not":
            if len(node.items) != 2:
                raise self._fail(node.loc, "`not` takes one condition")
            inner = node.items[1]
            if isinstance(inner, List) and inner.items and inner.head == "=":
                self._equality(inner, scope, eqs, False, goal)
                return
            if (
                isinstance(inner, List)
                and inner.head is not None
                and inner.head not in _CONNECTIVES
                and isinstance(inner.items[0], Sym)
                and inner.items[0].kind == "name"
            ):
                lits.append((self._atom(inner, scope), False))
                return
            if isinstance(inner, List) and inner.head in _CONNECTIVES:
                raise self._fail(
                    inner.loc,
                    _unsupported(":disjunctive-preconditions") + " (`not` of a compound condition)",
                )
            raise self._fail(inner.loc, "expected an atom after `not`")
        if head == "=":
            self._equality(node, scope, eqs, True, goal)
            return
        feature = _CONDITION_FEATURES.get(head)
        if feature is not None:
            raise self._fail(node.items[0].loc, _unsupported(feature))
        lits.append((self._atom(node, scope), True))

    def _equality(
        self,
        node: List,
        scope: dict[str, str] | None,
        eqs: list[Any],
        positive: bool,
        goal: bool | None,
    ) -> None:
        if len(node.items) != 3:
            raise self._fail(node.loc, "`=` compares two terms")
        left, right = self._term(node.items[1], scope), self._term(node.items[2], scope)
        if goal is None:
            eqs.append((positive, left, right))
        else:
            eqs.append((positive, left, right, node.loc))

    def _effect(self, node: Node, scope: dict[str, str], act: PAction) -> None:
        if isinstance(node, Sym):
            raise self._fail(
                node.loc, f"expected an effect in parentheses, found {_describe(node)}"
            )
        if not node.items:
            return
        head = node.head
        if head is None:
            raise self._fail(node.items[0].loc, "expected a predicate, `and` or `not`")
        if head == "and":
            for item in node.items[1:]:
                self._effect(item, scope, act)
            return
        if head == "not":
            inner = node.items[1] if len(node.items) == 2 else None
            if not isinstance(inner, List) or inner.head in (None, *_CONNECTIVES, "="):
                raise self._fail(node.loc, "expected `(not (PREDICATE …))` in an effect")
            act.dels.append(self._atom(inner, scope))
            return
        if head in ("when", "forall"):
            raise self._fail(node.items[0].loc, _unsupported(":conditional-effects"))
        if head == "increase" and self.costs and _is_total_cost(node):
            amount = node.items[2]
            if isinstance(amount, List):
                if amount.head in self.cost_functions:
                    params = self.cost_functions[amount.head]
                    args = self._arguments(amount, f"function '{amount.head}'", len(params), scope)
                    act.cost_terms.append((amount.head, args, amount.loc))
                    return
                first = amount.items[0] if amount.items else None
                if isinstance(first, Sym) and first.kind == "name":
                    raise self._fail(
                        first.loc,
                        f"unknown function '{first.text}'{suggest(first.text, self.cost_functions)}",
                    )
                raise self._fail(amount.loc, _unsupported(":numeric-fluents") + " (arithmetic)")
            if amount.kind != "number" or not re.fullmatch(r"[0-9]+", amount.text):
                raise self._fail(
                    amount.loc,
                    f"an action cost must be a non-negative integer, found {_describe(amount)}",
                )
            act.cost += int(amount.text)
            return
        if head in ("increase", "decrease", "assign", "scale-up", "scale-down"):
            raise self._fail(node.items[0].loc, _unsupported(":numeric-fluents"))
        if head in _CONNECTIVES or head == "=":
            raise self._fail(node.items[0].loc, f"`{head}` cannot be an effect")
        act.adds.append(self._atom(node, scope))

    # -- the problem ---------------------------------------------------------------------
    def read_problem(self, unit: Unit) -> None:
        """Read the problem file (after the domain); errors go to :attr:`diags`."""
        self.unit = unit
        try:
            name, sections, _ = self._define(_parse_or_record(self, unit), "problem")
        except _Fail:
            return
        self.problem_name = name.text
        order = (":domain", ":requirements", ":objects", ":init", ":goal")
        seen = self._read_sections(sections, order, self._problem_section, unique=None)
        if ":goal" not in seen and not self.diags:
            self.error(
                Loc(name.loc.line, name.loc.column, name.loc.end_line, name.loc.end_column),
                "the problem has no `(:goal …)`",
            )

    def _problem_section(self, key: str, sec: List) -> None:
        items = sec.items
        if key == ":domain":
            if len(items) != 2 or not isinstance(items[1], Sym):
                raise self._fail(sec.loc, "expected `(:domain NAME)`")
            if self.domain_name and items[1].text != self.domain_name:
                raise self._fail(
                    items[1].loc,
                    f"the problem is for domain '{items[1].text}', "
                    f"but the domain file declares '{self.domain_name}'",
                )
        elif key == ":requirements":
            self._requirements(sec)
        elif key == ":objects":
            self._declare_objects(items[1:], constants=False)
        elif key == ":init":
            for node in items[1:]:
                try:
                    self._init_atom(node)
                except _Fail:
                    continue
        elif key == ":goal":
            if len(items) != 2:
                raise self._fail(sec.loc, "expected one condition in `(:goal …)`")
            self._condition(items[1], None, self.goal, self.goal_eqs, True)
        elif key == ":metric":
            if (
                self.costs
                and len(items) == 3
                and isinstance(items[1], Sym)
                and items[1].text == "minimize"
                and _is_cost_term(items[2])
            ):
                self.metric = True
                return
            raise self._fail(items[0].loc, _unsupported(":numeric-fluents") + " (a metric)")
        elif key == ":constraints":
            raise self._fail(items[0].loc, _unsupported(":constraints"))
        else:
            raise self._fail(items[0].loc, f"unknown problem section '{key}'")

    def _init_atom(self, node: Node) -> None:
        if not isinstance(node, List) or node.head is None:
            raise self._fail(
                node.loc, f"expected an atom such as `(on a b)`, found {_describe(node)}"
            )
        head = node.head
        if head == "=":
            if self.costs and len(node.items) == 3 and _is_cost_term(node.items[1]):
                return
            fn = node.items[1] if len(node.items) == 3 else None
            if isinstance(fn, List) and fn.head in self.cost_functions:
                value = node.items[2]
                if (
                    not isinstance(value, Sym)
                    or value.kind != "number"
                    or not re.fullmatch(r"[0-9]+", value.text)
                ):
                    raise self._fail(
                        value.loc,
                        f"an action cost must be a non-negative integer, found {_describe(value)}",
                    )
                assert fn.head is not None
                arity = len(self.cost_functions[fn.head])
                terms = self._arguments(fn, f"function '{fn.head}'", arity, None)
                args = tuple(term for term, _ in terms)
                self.function_values[(fn.head, args)] = int(value.text)
                return
            raise self._fail(node.items[0].loc, _unsupported(":numeric-fluents"))
        if head == "at" and "at" not in self.predicates:
            raise self._fail(node.items[0].loc, _unsupported(":timed-initial-literals"))
        if head == "not":
            inner = node.items[1] if len(node.items) == 2 else None
            if not isinstance(inner, List) or inner.head is None:
                raise self._fail(node.loc, "expected `(not (PREDICATE …))`")
            patom = self._atom(inner, None)
            self.init_negative.append((Atom(patom.pred, tuple(a for a, _ in patom.args)), node.loc))
            return
        if head in _CONNECTIVES:
            raise self._fail(node.items[0].loc, "the initial state lists atoms, not conditions")
        patom = self._atom(node, None)
        self.init.append(Atom(patom.pred, tuple(a for a, _ in patom.args)))


_CONNECTIVES = ("and", "not", "or", "imply", "forall", "exists", "when", "preference")
_CONDITION_FEATURES = {
    "or": ":disjunctive-preconditions",
    "imply": ":disjunctive-preconditions",
    "exists": ":existential-preconditions",
    "forall": ":universal-preconditions",
    "<": ":numeric-fluents",
    ">": ":numeric-fluents",
    "<=": ":numeric-fluents",
    ">=": ":numeric-fluents",
    "preference": ":preferences",
    "when": ":conditional-effects",
}


def _type_text(t: str) -> str:
    """A type as PDDL writes it: ``a``, or ``(either a b)`` for a union."""
    return f"(either {' '.join(t.split('|'))})" if "|" in t else t


def _is_cost_term(node: Node) -> bool:
    return isinstance(node, List) and node.head == "total-cost" and len(node.items) == 1


def _is_total_cost(node: List) -> bool:
    return len(node.items) == 3 and _is_cost_term(node.items[1])


def _parse_or_record(reader: Reader, unit: Unit) -> list[Node]:
    try:
        return parse(unit)
    except SourceError as exc:
        reader.diags.extend(exc.diagnostics)
        raise _Fail() from None


def _describe(node: Node) -> str:
    if isinstance(node, List):
        return f"`({node.head} …)`" if node.head else "a list"
    return {
        "name": f"name '{node.text}'",
        "variable": f"variable '{node.text}'",
        "keyword": f"'{node.text}'",
        "number": f"number {node.text}",
        "operator": f"'{node.text}'",
    }[node.kind]
