"""Pass 3: syntax trees → the resolved, grounded :class:`~rltops.model.Domain`.

Checks names, types, arities and the meaning of ``exclusive``/``static``, and
reports *every* semantic error of the files at once, each at its token.
Declarations may come in any order; imported files are resolved first and
their types, predicates, facts and TOPs join the importing domain.  The lifted
domain is grounded by :mod:`rltops.strips.grounding`; a grounding budget that
runs out is reported here, at the TOP it stopped at.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import replace

from rltops.errors import Diagnostic, SourceError
from rltops.lang.ast import (
    AtomNode,
    ConditionNode,
    ConstraintNode,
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
from rltops.lang.diagnose import Unit, plural, suggest
from rltops.lang.format import quoted
from rltops.model import (
    TILE_MINIMUM,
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
    Top,
    TopSchema,
    TypeDef,
    format_condition,
)
from rltops.strips.gcpause import paused_gc
from rltops.strips.grounding import (
    MAX_GROUND_TOPS,
    GroundingBudget,
    GroundingLimit,
    GroundingLimitError,
    ground_schemas,
)

__all__ = ["MAX_GROUND_TOPS", "MAX_NAME_LENGTH", "resolve_files", "resolve_literals"]

MAX_NAME_LENGTH = 100
"""The longest TOP or goal name: they become file names (a saved Q-module is ``goal@top.npz``,
and a file name holds at most 255 bytes), so a longer one is an error at the name, before any
work, not an ``OSError`` once learning is done."""

FileLoader = Callable[[str], FileNode]


class _Unit(Unit):
    """One parsed file: its syntax tree, and its lines for diagnostics."""

    __slots__ = ("node",)

    def __init__(self, node: FileNode) -> None:
        super().__init__(node.path, node.source)
        self.node = node


_TILE_KEYS = tuple(TILE_MINIMUM)
"""The keys of a TOP's ``tiles(…)`` clause."""


def _shown(v: ValueNode) -> str:
    """A ``tiles`` value as written (a string in its quotes)."""
    return quoted(v.text) if v.kind == "string" else v.text


def _text(node: LiteralNode) -> str:
    atom = node.atom
    args = f"({', '.join(t.value for t in atom.args)})" if atom.args else ""
    return f"{'' if node.positive else 'not '}{atom.predicate.value}{args}"


class _Resolver:
    def __init__(
        self,
        units: list[_Unit],
        extra: list[Diagnostic],
        max_ground_tops: int = MAX_GROUND_TOPS,
        timeout: float | None = None,
    ) -> None:
        self.max_ground_tops = max_ground_tops
        self.timeout = timeout
        self.units = units
        self.diags: list[Diagnostic] = list(extra)
        self.types: dict[str, tuple[TypeDef, _Unit, Loc]] = {}
        self.constants: dict[str, frozenset[str]] = {}
        self.predicates: dict[str, tuple[Predicate, _Unit, Loc]] = {}
        self.facts: list[Atom] = []
        self.fact_set: set[Atom] = set()
        self.fact_where: dict[Atom, tuple[_Unit, Loc]] = {}
        self.schemas: list[TopSchema] = []
        self.schema_where: dict[str, tuple[_Unit, Loc]] = {}
        self.goals: list[Goal] = []
        self.goal_where: dict[str, tuple[_Unit, Loc]] = {}
        self.inits: list[Init] = []
        self.init_where: dict[str, tuple[_Unit, Loc]] = {}
        self.environment: Environment | None = None
        self.env_where: tuple[_Unit, Loc] | None = None
        self.domain_name: str | None = None
        self.domain_where: tuple[_Unit, Loc] | None = None
        self.warnings: list[Diagnostic] = []
        self.idle_warned: list[tuple[str, Loc]] = []
        """Schemas whose every grounding achieves nothing (warned at the declaration)."""

    # -- reporting ---------------------------------------------------------
    def error(self, unit: _Unit, loc: Loc, message: str) -> None:
        self.diags.append(unit.at(loc, message))

    # -- driver ------------------------------------------------------------
    def run(self) -> Domain:
        root = self.units[-1]
        for unit in self.units:
            for decl in unit.node.decls:
                if isinstance(decl, TypeDecl):
                    self.declare_type(unit, decl)
        for unit in self.units:
            for decl in unit.node.decls:
                if isinstance(decl, PredicateDecl):
                    self.declare_predicate(unit, decl)
        for unit in self.units:  # facts before goals, which test static literals against them
            for decl in unit.node.decls:
                if isinstance(decl, FactDecl):
                    self.declare_facts(unit, decl)
        for unit in self.units:
            is_root = unit is root
            for decl in unit.node.decls:
                if isinstance(decl, DomainDecl):
                    self.declare_domain(unit, decl, is_root)
                elif isinstance(decl, TopDecl):
                    self.declare_top(unit, decl)
                elif isinstance(decl, GoalDecl) and is_root:
                    self.declare_goal(unit, decl)
                elif isinstance(decl, InitDecl) and is_root:
                    self.declare_init(unit, decl)
                elif isinstance(decl, EnvironmentDecl) and is_root:
                    self.declare_environment(unit, decl)
        self.check_exclusive_facts()
        if self.domain_name is None:
            self.missing_domain(root)
        tops: list[Top] = []
        if not self.diags:
            domain_types = {n: t for n, (t, _, _) in self.types.items()}
            static = frozenset(n for n, (p, _, _) in self.predicates.items() if p.static)
            exclusive = frozenset(n for n, (p, _, _) in self.predicates.items() if p.exclusive)
            budget = GroundingBudget.start(self.max_ground_tops, self.timeout)
            try:
                tops = ground_schemas(
                    self.schemas, domain_types, self.facts, static, exclusive, budget
                )
            except GroundingLimitError as exc:
                self.limit_reached(exc)
        if self.diags:
            raise SourceError(self.diags)
        self.warn_idle_groundings(tops)
        return Domain(
            name=self.domain_name or "",
            types=tuple(t for t, _, _ in self.types.values()),
            predicates=tuple(p for p, _, _ in self.predicates.values()),
            facts=frozenset(self.fact_set),
            schemas=tuple(self.schemas),
            tops=tuple(tops),
            goals=tuple(self.goals),
            environment=self.environment,
            path=root.node.path,
            inits=tuple(self.inits),
            warnings=tuple(self.warnings),
        )

    def warn_idle_groundings(self, tops: Sequence[Top]) -> None:
        """A warning at each schema with a grounding whose post-condition its pre-image already
        gives (``go(a, b)`` at ``a = b``): that TOP achieves nothing (the first grounding named)."""
        warned = {name for name, _ in self.idle_warned}
        could = {  # schemas where each post literal meets a pre literal of its predicate and sign
            s.name
            for s in self.schemas
            if s.params
            and all(
                any(
                    p.positive == q.positive and p.atom.predicate == q.atom.predicate for p in s.pre
                )
                for q in s.post
            )
        }
        for top in tops:
            if top.schema in warned or top.schema not in could:
                continue
            pre = set(top.pre)
            if all(lit in pre for lit in top.post):
                warned.add(top.schema)
                unit, loc = self.schema_where[top.schema]
                self.warnings.append(
                    unit.at(
                        loc,
                        f"TOP '{top.schema}' at {top.name}: its post-condition "
                        f"{format_condition(top.post)} already holds in its pre-image, so it achieves "
                        "nothing there (add a `where` to leave that grounding out)",
                        "warning",
                    )
                )

    # -- declarations ------------------------------------------------------
    def missing_domain(self, root: _Unit) -> None:
        """Report a file without ``domain NAME`` at its first declaration's keyword."""
        loc = Loc(1, 1, 1, 2)
        if root.node.decls:
            start = root.node.decls[0].loc
            text = root.line(start.line)
            word = text[start.column - 1 :].split(None, 1)[0].split("(", 1)[0]
            loc = Loc(start.line, start.column, start.line, start.column + max(len(word), 1))
        self.error(
            root,
            loc,
            "missing `domain NAME` line: a file must name the domain it declares "
            "(e.g. `domain five_rooms`)",
        )

    def declare_domain(self, unit: _Unit, decl: DomainDecl, is_root: bool) -> None:
        if not is_root:
            return
        if self.domain_where is not None:
            u, loc = self.domain_where
            self.error(
                unit,
                decl.loc,
                "second `domain` line: a file declares one domain "
                f"(first declared at {u.where(loc)})",
            )
            return
        self.domain_name = decl.name.value
        self.domain_where = (unit, decl.loc)

    def declare_type(self, unit: _Unit, decl: TypeDecl) -> None:
        name = decl.name.value
        if name in self.types:
            _, u, loc = self.types[name]
            self.error(
                unit, decl.name.loc, f"duplicate type '{name}' (first declared at {u.where(loc)})"
            )
            return
        seen: set[str] = set()
        consts: list[str] = []
        for c in decl.constants:
            if c.value in seen:
                self.error(unit, c.loc, f"type '{name}' lists constant '{c.value}' twice")
                continue
            seen.add(c.value)
            consts.append(c.value)
        if not decl.constants:
            self.error(unit, decl.name.loc, f"type '{name}' has no constants")
        self.types[name] = (
            TypeDef(name, tuple(consts), unit.span(decl.name.loc)),
            unit,
            decl.name.loc,
        )
        self.constants[name] = frozenset(consts)

    def check_params(
        self, unit: _Unit, params: tuple[ParamNode, ...], owner: str
    ) -> tuple[tuple[Param, ...], bool]:
        """The parameters as written, and whether they are all well-formed.

        Parameters of an unknown type are kept so the owner keeps its arity
        (no follow-on "takes 0 arguments" errors); the type error is reported here.
        """
        ok = True
        seen: set[str] = set()
        out: list[Param] = []
        for p in params:
            if p.name.value in seen:
                self.error(unit, p.name.loc, f"parameter '{p.name.value}' appears twice in {owner}")
                ok = False
            seen.add(p.name.value)
            if p.type.value not in self.types:
                self.error(
                    unit,
                    p.type.loc,
                    f"unknown type '{p.type.value}'{suggest(p.type.value, self.types)}",
                )
                ok = False
            out.append(Param(p.name.value, p.type.value))
        return tuple(out), ok

    def declare_predicate(self, unit: _Unit, decl: PredicateDecl) -> None:
        name = decl.name.value
        if name in self.predicates:
            _, u, loc = self.predicates[name]
            self.error(
                unit,
                decl.name.loc,
                f"duplicate predicate '{name}' (first declared at {u.where(loc)})",
            )
            return
        params, _ = self.check_params(unit, decl.params, f"predicate '{name}'")
        mods: set[str] = set()
        for m in decl.modifiers:
            if m.value in mods:
                self.error(unit, m.loc, f"`{m.value}` is given twice")
            mods.add(m.value)
        exclusive, static = "exclusive" in mods, "static" in mods
        if exclusive and not decl.params:
            loc = next(m.loc for m in decl.modifiers if m.value == "exclusive")
            self.error(
                unit,
                loc,
                f"predicate '{name}' has no parameters, so `exclusive` "
                "(at most one atom holds) means nothing",
            )
        keys: list[tuple[int, ...]] = []
        position = {p.name.value: i for i, p in enumerate(decl.params)}
        for word, names in decl.keys:
            key: list[int] = []
            text = f"exclusive({', '.join(n.value for n in names)})"
            for n in names:
                if n.value not in position:
                    self.error(
                        unit,
                        n.loc,
                        f"'{n.value}' is not a parameter of predicate '{name}'"
                        f"{suggest(n.value, position)}",
                    )
                elif position[n.value] in key:
                    self.error(unit, n.loc, f"'{n.value}' is named twice in `{text}`")
                else:
                    key.append(position[n.value])
            if len(key) != len(names):
                continue
            if len(key) == len(decl.params):
                self.error(
                    unit,
                    word.loc,
                    f"`{text}` names every parameter of predicate '{name}', "
                    "so it means nothing (no two atoms have equal arguments)",
                )
            elif tuple(sorted(key)) in keys:
                self.error(unit, word.loc, f"`{text}` is given twice")
            else:
                keys.append(tuple(sorted(key)))
        pred = Predicate(
            name, params, exclusive, static, unit.span(decl.name.loc), keys=tuple(keys)
        )
        self.predicates[name] = (pred, unit, decl.name.loc)

    def check_exclusive_facts(self) -> None:
        seen: dict[str, Atom] = {}
        for atom in self.facts:
            pred = self.predicates[atom.predicate][0]
            if not pred.exclusive:
                continue
            if atom.predicate in seen and seen[atom.predicate] != atom:
                unit, loc = self.fact_where[atom]
                self.error(
                    unit,
                    loc,
                    f"predicate '{atom.predicate}' is exclusive (at most one atom holds), "
                    f"but it has two facts: {seen[atom.predicate]} and {atom}",
                )
                continue
            seen.setdefault(atom.predicate, atom)

    def declare_facts(self, unit: _Unit, decl: FactDecl) -> None:
        for node in decl.atoms:
            atom = self.ground_atom(unit, node, "a fact")
            if atom is None:
                continue
            pred = self.predicates[atom.predicate][0]
            if not pred.static:
                self.error(
                    unit,
                    node.predicate.loc,
                    f"predicate '{pred.name}' is not static: only static predicates are given "
                    f"by `fact` (declare it `predicate {pred.name}(...) static`)",
                )
                continue
            if atom not in self.fact_set:
                self.fact_set.add(atom)
                self.facts.append(atom)
                self.fact_where[atom] = (unit, node.loc)

    def limit_reached(self, exc: GroundingLimitError) -> None:
        """Grounding stopped at a schema: an error at its name, with the counts reached."""
        raise_it = (
            "--timeout"
            if exc.limit is GroundingLimit.TIME
            else "the limit (rltops.load(path, max_ground_tops=N), --max-ground-tops N)"
        )
        message = (
            f"grounding stopped at TOP '{exc.schema}': {exc.why} "
            f"({exc.made:,} made so far); narrow its parameters with `where`, or raise "
            f"{raise_it}"
        )
        unit, loc = self.schema_where[exc.schema]
        self.error(unit, loc, message)

    def name_fits(self, unit: _Unit, ident: Ident, what: str) -> bool:
        """Whether a TOP or goal name is at most :data:`MAX_NAME_LENGTH` long; else an error."""
        if len(ident.value) <= MAX_NAME_LENGTH:
            return True
        self.error(
            unit,
            ident.loc,
            f"{what} name is {len(ident.value):,} characters long, more than {MAX_NAME_LENGTH} "
            "(names become file names: a saved Q-module, a results folder)",
        )
        return False

    def declare_goal(self, unit: _Unit, decl: GoalDecl) -> None:
        name = decl.name.value
        if not self.name_fits(unit, decl.name, "goal"):
            return
        if name in self.goal_where:
            u, loc = self.goal_where[name]
            self.error(
                unit, decl.name.loc, f"duplicate goal '{name}' (first declared at {u.where(loc)})"
            )
            return
        self.goal_where[name] = (unit, decl.name.loc)
        lits: list[Literal] = []
        seen: set[Literal] = set()  # a set beside the list: 10,000-atom goals stay linear
        ok = True
        for node in decl.condition.literals:
            atom = self.ground_atom(unit, node.atom, f"goal '{name}'")
            if atom is None:
                ok = False
                continue
            lit = Literal(atom, node.positive)
            if self.predicates[atom.predicate][0].static:
                if (atom in self.fact_set) != node.positive:
                    self.error(
                        unit,
                        node.loc,
                        f"goal '{name}' can never hold: '{atom}' is static and "
                        + ("not a fact" if node.positive else f"a fact, so '{lit}' is false"),
                    )
                    ok = False
                continue  # a true static literal adds nothing to a goal
            if lit not in seen:
                seen.add(lit)
                lits.append(lit)
        if ok and self.check_consistent(unit, decl.condition, lits, f"goal '{name}'"):
            self.goals.append(Goal(name, tuple(lits), unit.span(decl.name.loc)))

    def declare_init(self, unit: _Unit, decl: InitDecl) -> None:
        name = decl.name.value
        if name in self.init_where:
            u, loc = self.init_where[name]
            self.error(
                unit,
                decl.name.loc,
                f"duplicate initial state '{name}' (first declared at {u.where(loc)})",
            )
            return
        self.init_where[name] = (unit, decl.name.loc)
        owner = f"initial state '{name}'"
        atoms: list[Atom] = []
        seen: set[Atom] = set()
        ok = True
        for node in decl.condition.literals:
            if not node.positive:
                self.error(
                    unit,
                    node.loc,
                    f"{owner} lists the atoms that hold; '{_text(node)}' is not an atom "
                    "(every atom it does not list is false)",
                )
                ok = False
                continue
            atom = self.ground_atom(unit, node.atom, owner)
            if atom is None:
                ok = False
                continue
            if self.predicates[atom.predicate][0].static:
                if atom not in self.fact_set:
                    self.error(
                        unit,
                        node.loc,
                        f"{owner} is impossible: '{atom}' is static and not a fact",
                    )
                    ok = False
                continue  # facts hold in every state: they are not part of one
            if atom not in seen:
                seen.add(atom)
                atoms.append(atom)
        lits = [Literal(a) for a in atoms]
        if ok and self.check_consistent(unit, decl.condition, lits, owner):
            self.inits.append(Init(name, tuple(atoms), unit.span(decl.name.loc)))

    def declare_environment(self, unit: _Unit, decl: EnvironmentDecl) -> None:
        if self.env_where is not None:
            u, loc = self.env_where
            self.error(
                unit,
                decl.loc,
                "second `environment` line: a domain has one environment "
                f"(first declared at {u.where(loc)})",
            )
            return
        self.env_where = (unit, decl.loc)
        params: list[tuple[str, EnvValue]] = []
        keys: set[str] = set()
        for arg in decl.args:
            if arg.key.value in keys:
                self.error(
                    unit, arg.key.loc, f"environment argument '{arg.key.value}' is given twice"
                )
                continue
            keys.add(arg.key.value)
            value = self.env_value(unit, arg.value)
            if value is None:
                continue
            params.append((arg.key.value, value))
        self.environment = Environment(decl.name.value, tuple(params), unit.span(decl.loc))

    def env_value(self, unit: _Unit, v: ValueNode) -> EnvValue | None:
        """The value of an ``environment`` or ``tiles`` argument (a bare name is a string);
        None, reported, for a number no float can hold."""
        if v.kind == "int":
            return int(v.text)
        if v.kind == "float":
            value = float(v.text)
            if not math.isfinite(value):
                self.error(unit, v.loc, f"number {v.text} is too large for a floating-point value")
                return None
            return value
        if v.kind == "bool":
            return v.text == "true"
        return v.text

    def tiles(
        self, unit: _Unit, args: tuple[EnvArgNode, ...], owner: str
    ) -> tuple[tuple[str, EnvValue], ...] | None:
        """A TOP's ``tiles(…)`` arguments, checked (what a resolution text means is the
        executor's to check, against the world's features); None after an error."""
        out: dict[str, EnvValue] = {}
        seen: set[str] = set()
        ok = True
        for arg in args:
            key = arg.key.value
            where = f"tiles argument '{key}' of {owner}"
            if key not in _TILE_KEYS:
                self.error(
                    unit,
                    arg.key.loc,
                    f"unknown {where}: the keys are tilings, resolution and memory"
                    + suggest(key, _TILE_KEYS),
                )
                ok = False
                continue
            if key in seen:
                self.error(unit, arg.key.loc, f"{where} is given twice")
                ok = False
                continue
            seen.add(key)
            value = self.env_value(unit, arg.value)
            if value is None:
                ok = False
                continue
            out[key] = value
            whole = isinstance(value, int) and not isinstance(value, bool)
            low = TILE_MINIMUM[key]
            if whole and int(value) >= low:
                continue
            if key == "resolution":
                if isinstance(value, str):
                    continue
                wanted = 'an integer ≥ 1 or a string such as "8, 8"'
            else:
                wanted = f"an integer ≥ {low}"
            self.error(unit, arg.key.loc, f"{where} must be {wanted}, not {_shown(arg.value)}")
            ok = False
        return tuple(out.items()) if ok else None

    def declare_top(self, unit: _Unit, decl: TopDecl) -> None:
        name = decl.name.value
        if not self.name_fits(unit, decl.name, "TOP"):
            return
        if name in self.schema_where:
            u, loc = self.schema_where[name]
            self.error(
                unit, decl.name.loc, f"duplicate TOP '{name}' (first declared at {u.where(loc)})"
            )
            return
        self.schema_where[name] = (unit, decl.name.loc)
        owner = f"TOP '{name}'"
        params, ok = self.check_params(unit, decl.params, owner)
        scope = {p.name: p.type for p in params}
        where: list[Constraint] = []
        for c in decl.where:
            con = self.lifted_constraint(unit, c, scope, owner)
            if con is None:
                ok = False
            else:
                where.append(con)
        pre = self.lifted_condition(unit, decl.pre, scope, owner, "pre-image")
        if decl.post.literals == ():
            self.error(
                unit,
                decl.post.loc,
                "a post-condition cannot be `true`: a TOP must achieve something",
            )
            ok = False
        post = self.lifted_condition(unit, decl.post, scope, owner, "post-condition", changes=True)
        effects = self.lifted_literals(
            unit, decl.effects, scope, owner, "side effects", changes=True
        )
        if pre is None or post is None or effects is None or not ok:
            return
        post_set = set(post)
        if post_set <= set(pre):
            self.idle_warned.append((name, decl.post.loc))
            self.warnings.append(
                unit.at(
                    decl.post.loc,
                    f"the post-condition of {owner} already holds in its pre-image: "
                    "the TOP achieves nothing (its pre-image should say where it starts, "
                    "its post-condition what it makes true)",
                    "warning",
                )
            )
        for lit, node in zip(effects, decl.effects, strict=True):
            if lit.negate() in post_set:
                self.error(
                    unit, node.loc, f"side effect '{lit}' contradicts the post-condition of {owner}"
                )
                ok = False
        cost = 1
        if decl.cost is not None:
            cost = int(decl.cost.value)
            if cost < 0:
                self.error(
                    unit,
                    decl.cost.loc,
                    f"the cost of {owner} must be a non-negative integer, not {cost}",
                )
                ok = False
        seen: dict[str, Ident] = {}
        for ident in decl.sees:
            if ident.value in seen:
                self.error(unit, ident.loc, f"{owner} names feature {ident.value!r} twice")
                ok = False
            seen[ident.value] = ident
        tiles = self.tiles(unit, decl.tiles, owner)
        if not ok or tiles is None:
            return
        self.schemas.append(
            TopSchema(
                name,
                params,
                tuple(where),
                tuple(pre),
                tuple(post),
                tuple(effects),
                unit.span(decl.name.loc),
                cost,
                tuple(seen),
                tuple(unit.span(i.loc) for i in seen.values()),
                tiles,
                unit.span(decl.tiles_loc) if decl.tiles_loc is not None else None,
            )
        )

    # -- conditions and atoms ----------------------------------------------
    def lifted_constraint(
        self, unit: _Unit, node: ConstraintNode, scope: dict[str, str], owner: str
    ) -> Constraint | None:
        if node.kind == "literal":
            assert node.literal is not None
            atom = self.lifted_atom(unit, node.literal.atom, scope, owner)
            if atom is None:
                return None
            pred = self.predicates[atom.predicate][0]
            if not pred.static:
                self.error(
                    unit,
                    node.literal.atom.predicate.loc,
                    "`where` tests only static predicates and (in)equalities; "
                    f"'{pred.name}' is not static (put it in the pre-image instead)",
                )
                return None
            return Constraint("literal", literal=Literal(atom, node.literal.positive))
        assert node.left is not None and node.right is not None
        ok = True
        for term in (node.left, node.right):
            if not term.is_int and term.value in scope:
                continue
            if not any(term.value in consts for consts in self.constants.values()):
                self.error(
                    unit,
                    term.loc,
                    f"unknown name '{term.value}': not a parameter of {owner} "
                    "and not a constant of any type",
                )
                ok = False
        if not ok:
            return None
        return Constraint(node.kind, left=node.left.value, right=node.right.value)

    def lifted_condition(
        self,
        unit: _Unit,
        cond: ConditionNode,
        scope: dict[str, str],
        owner: str,
        what: str,
        changes: bool = False,
    ) -> list[Literal] | None:
        lits = self.lifted_literals(unit, cond.literals, scope, owner, what, changes)
        if lits is None:
            return None
        if not self.check_consistent(unit, cond, lits, f"the {what} of {owner}", scope):
            return None
        return lits

    def lifted_literals(
        self,
        unit: _Unit,
        nodes: tuple[LiteralNode, ...],
        scope: dict[str, str],
        owner: str,
        what: str,
        changes: bool = False,
    ) -> list[Literal] | None:
        out: list[Literal] = []
        seen: set[Literal] = set()
        ok = True
        for node in nodes:
            atom = self.lifted_atom(unit, node.atom, scope, owner)
            if atom is None:
                ok = False
                continue
            if changes and self.predicates[atom.predicate][0].static:
                self.error(
                    unit,
                    node.atom.predicate.loc,
                    f"{owner} changes static predicate '{atom.predicate}' in its {what}; "
                    "static predicates never change",
                )
                ok = False
                continue
            lit = Literal(atom, node.positive)
            if lit not in seen:
                seen.add(lit)
                out.append(lit)
        return out if ok else None

    def check_consistent(
        self,
        unit: _Unit,
        cond: ConditionNode,
        lits: list[Literal],
        what: str,
        scope: dict[str, str] | None = None,
    ) -> bool:
        """Reject ``p and not p`` and two ground atoms of one exclusive predicate."""
        if len(lits) < 2:
            return True
        negative = {lit.atom for lit in lits if not lit.positive}

        def at(*culprits: Literal) -> Loc:
            """The last-written literal among ``culprits``: the one that clashes."""
            found = cond.loc
            for node in cond.literals:
                atom = Atom(node.atom.predicate.value, tuple(t.value for t in node.atom.args))
                if Literal(atom, node.positive) in culprits:
                    found = node.loc
            return found

        for lit in lits:
            if lit.positive and lit.atom in negative:
                self.error(
                    unit,
                    at(lit, lit.negate()),
                    f"{what} requires both '{lit}' and 'not {lit.atom}'",
                )
                return False
        variables = scope or {}
        by_pred: dict[str, Atom] = {}
        for lit in lits:
            atom = lit.atom
            if not lit.positive or not self.predicates[atom.predicate][0].exclusive:
                continue
            if any(a in variables for a in atom.args):
                continue  # may coincide with another atom once grounded
            prev = by_pred.setdefault(atom.predicate, atom)
            if prev != atom:
                self.error(
                    unit,
                    at(Literal(prev), lit),
                    f"{what} requires two atoms of exclusive predicate '{atom.predicate}': "
                    f"{prev} and {atom}",
                )
                return False
        return True

    def check_atom_shape(self, unit: _Unit, node: AtomNode) -> Predicate | None:
        name = node.predicate.value
        if name not in self.predicates:
            self.error(
                unit,
                node.predicate.loc,
                f"unknown predicate '{name}'{suggest(name, self.predicates)}",
            )
            return None
        pred = self.predicates[name][0]
        if len(node.args) != pred.arity:
            self.error(
                unit,
                node.loc,
                f"predicate '{name}' takes {plural(pred.arity, 'argument')}, "
                f"given {len(node.args)}",
            )
            return None
        return pred

    def check_constant(self, unit: _Unit, term: Ident, type_name: str, where: str) -> bool:
        if type_name not in self.types:
            return False  # the unknown type is reported where the parameter is declared
        if term.value in self.constants[type_name]:
            return True
        listing = ", ".join(self.types[type_name][0].constants) if type_name in self.types else ""
        kind = (
            "constant"
            if term.is_int or any(term.value in c for c in self.constants.values())
            else "name"
        )
        self.error(
            unit,
            term.loc,
            f"{kind} '{term.value}' in {where} is not of type {type_name} "
            f"(its constants: {listing})",
        )
        return False

    def ground_atom(self, unit: _Unit, node: AtomNode, where: str) -> Atom | None:
        pred = self.check_atom_shape(unit, node)
        if pred is None:
            return None
        ok = True
        for term, param in zip(node.args, pred.params, strict=True):
            ok &= self.check_constant(unit, term, param.type, where)
        return Atom(pred.name, tuple(t.value for t in node.args)) if ok else None

    def lifted_atom(
        self, unit: _Unit, node: AtomNode, scope: dict[str, str], owner: str
    ) -> Atom | None:
        pred = self.check_atom_shape(unit, node)
        if pred is None:
            return None
        ok = True
        for i, (term, param) in enumerate(zip(node.args, pred.params, strict=True), 1):
            if not term.is_int and term.value in scope:
                known = scope[term.value] in self.types and param.type in self.types
                if known and not self.constants[scope[term.value]] <= self.constants[param.type]:
                    self.error(
                        unit,
                        term.loc,
                        f"parameter '{term.value}' has type {scope[term.value]}, "
                        f"but argument {i} of '{pred.name}' has type {param.type}",
                    )
                    ok = False
                continue
            if param.type not in self.types:
                ok = False  # reported at the predicate's declaration
                continue
            if term.value not in self.constants[param.type]:
                if not term.is_int and not any(term.value in c for c in self.constants.values()):
                    self.error(
                        unit,
                        term.loc,
                        f"unknown name '{term.value}': not a parameter of {owner} "
                        f"and not a constant of type {param.type}{suggest(term.value, scope)}",
                    )
                    ok = False
                    continue
                ok &= self.check_constant(unit, term, param.type, owner)
        return Atom(pred.name, tuple(t.value for t in node.args)) if ok else None


def resolve_literals(
    cond: ConditionNode, unit_path: str, source: str, domain: Domain
) -> tuple[Literal, ...]:
    """Ground literals of a lone condition (e.g. a ``--from`` state) checked against ``domain``."""
    unit = _Unit(FileNode(unit_path, (), (), source))
    res = _Resolver([unit], [])
    for t in domain.types:
        res.types[t.name] = (t, unit, Loc(1, 1, 1, 1))
        res.constants[t.name] = frozenset(t.constants)
    for p in domain.predicates:
        res.predicates[p.name] = (p, unit, Loc(1, 1, 1, 1))
    res.fact_set = set(domain.facts)
    lits: list[Literal] = []
    seen: set[Literal] = set()
    for node in cond.literals:
        atom = res.ground_atom(unit, node.atom, "the condition")
        if atom is not None:
            lit = Literal(atom, node.positive)
            if lit not in seen:
                seen.add(lit)
                lits.append(lit)
    if not res.diags:
        res.check_consistent(unit, cond, lits, "the condition")
    if res.diags:
        raise SourceError(res.diags)
    return tuple(lits)


def resolve_files(
    root_path: str,
    load_file: FileLoader,
    root: FileNode | None = None,
    *,
    max_ground_tops: int = MAX_GROUND_TOPS,
    timeout: float | None = None,
) -> Domain:
    """Resolve the file at ``root_path`` (or the already-parsed ``root``) and its imports
    (grounding stops past ``max_ground_tops`` ground TOPs, or ``timeout`` seconds)."""
    units: list[_Unit] = []
    extra: list[Diagnostic] = []
    done: set[str] = set()
    imported_at: dict[str, tuple[Diagnostic, str]] = {}  # file → (its import line, importer)

    def visit(node: FileNode, stack: list[str]) -> None:
        unit = _Unit(node)
        base = os.path.dirname(node.path) if not node.path.startswith("<") else os.getcwd()
        for decl in node.decls:
            if not isinstance(decl, ImportDecl):
                continue
            target = os.path.normpath(os.path.join(base, decl.path))
            key = os.path.realpath(target)
            if key in stack:
                chain = " → ".join(os.path.basename(p) for p in [*stack[stack.index(key) :], key])
                extra.append(unit.at(decl.path_loc, f"circular import: {chain}"))
                continue
            if key in done:
                continue
            if target not in imported_at:
                here = unit.at(decl.loc, "imported from here", "note")
                imported_at[target] = (here, node.path)
            if not target.endswith(".tops"):
                message = f"cannot import '{decl.path}': only .tops files can be imported"
                extra.append(unit.at(decl.path_loc, message))
                continue
            try:
                child = load_file(target)
            except OSError as exc:
                reason = exc.strerror or str(exc)
                extra.append(unit.at(decl.path_loc, f"cannot import '{decl.path}': {reason}"))
                continue
            except SourceError as exc:
                extra.extend(exc.diagnostics)
                done.add(key)
                continue
            visit(child, [*stack, key])
            done.add(key)
        units.append(unit)

    if root is None:
        root = load_file(root_path)
    root_key = os.path.realpath(root_path) if not root_path.startswith("<") else root_path
    visit(root, [root_key])
    try:
        with paused_gc():
            return _Resolver(units, extra, max_ground_tops, timeout).run()
    except SourceError as exc:
        if not imported_at:
            raise
        raise SourceError([_with_import_chain(d, imported_at) for d in exc.diagnostics]) from None


def _with_import_chain(
    diag: Diagnostic, imported_at: dict[str, tuple[Diagnostic, str]]
) -> Diagnostic:
    """``diag`` followed by where its file was imported, and where that file was, up to the root."""
    notes: list[Diagnostic] = []
    path, seen = diag.span.path, set()
    while path in imported_at and path not in seen:
        seen.add(path)
        here, path = imported_at[path]
        notes.append(here)
    return replace(diag, notes=tuple(notes)) if notes else diag
