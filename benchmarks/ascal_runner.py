"""ASCAL's sound model (Aineto, Scala & Copete, KR 2024; ``pip install ascal``) on rltops's
traces: run by ``benchmarks/induce.py --ascal-python PATH`` in that (separate) interpreter.

Usage: ``PATH benchmarks/ascal_runner.py IN.json OUT.json``.  ``IN.json`` holds the PDDL domain
and one problem (for Unified Planning's fluents and actions), the static predicates, and the
demonstrations: per transition the action, its arguments and the ground literals over them
before and after (closed world, both signs).  ``OUT.json`` gets, per action, the sound model's
pre-condition and effect literals over the action's parameter positions, or null when ASCAL's
sound model has none for it (its L boundaries are not singletons, or the effect is empty).
Standard library and ``ascal`` (with its ``unified_planning``) only: nothing of rltops.
"""

from __future__ import annotations

import json
import sys


def main() -> int:
    """Learn and write the sound model's literals."""
    from ascal import Action, Demonstration, Learner, Literal, State, lift_demonstrations
    from unified_planning.io import PDDLReader

    with open(sys.argv[1], encoding="utf-8") as f:
        data = json.load(f)
    problem = PDDLReader().parse_problem(data["domain"], data["problem"])
    statics = [f for f in problem.fluents if f.name in set(data["statics"])]
    learner = Learner(list(problem.fluents), list(problem.actions), statics)

    def state(lits: list[list[object]]) -> State:
        return State(frozenset(Literal(str(f), tuple(a), bool(v)) for f, a, v in lits))  # type: ignore[arg-type]

    demos = [
        Demonstration(state(d["pre"]), Action(d["action"], tuple(d["args"])), state(d["post"]))
        for d in data["demos"]
    ]
    lifted = lift_demonstrations(demos, list(problem.actions))
    learner.update_batch(lifted)
    out: dict[str, object] = {}
    for action in problem.actions:
        params = [p.name for p in action.parameters]
        pre, eff = learner.L_pre[action.name], learner.L_eff[action.name]
        if len(pre) != 1 or len(eff) != 1 or not next(iter(eff)):
            out[action.name] = None
            continue

        def lits(h: frozenset[Literal], params: list[str] = params) -> list[list[object]]:
            return [
                [x.fluent, [params.index(a) for a in x.arguments], x.value]
                for x in sorted(h, key=str)
            ]

        out[action.name] = {"pre": lits(next(iter(pre))), "eff": lits(next(iter(eff)))}
    with open(sys.argv[2], "w", encoding="utf-8") as f:
        json.dump(out, f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
