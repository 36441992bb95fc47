"""Action models learnt by ``rltops induce`` (SAM) against the true domains, side by side.

Run ``python benchmarks/induce.py`` (``--markdown`` for the table of ``docs/induce.md``;
``--quick``: N = 1 and 10 only, one seed).  For every domain — the IPC STRIPS domains of
``../shared/pddl`` (blocks, gripper, logistics, movie; skipped with a message when the folder
is absent) and the benchmark's own in ``benchmarks/data/induce`` (ferry, hanoi, grid-visit,
miconic) — the tasks are split in two: traces are generated in the first half
(:func:`rltops.studies.traces.generate_traces`: walks of 20 steps and plans, alternating), the
second half is held out.  For N = 1, 3, 10, 30 traces and each seed it learns the domain from
the traces (the signature alone: predicates, types, operator names and parameters) and reports

* precision and recall of pre-conditions, add effects and delete effects against the true
  domain (syntactic, lifted, micro-averaged over the operators: AMLGym's definitions; an
  operator left out counts as learnt empty);
* **solved**: the share of held-out tasks the learnt domain solves (greedy best-first on h_FF,
  node-bounded) with a plan valid in the true domain; **valid**: the share of the plans it
  found that are valid in the true domain, checked by simulating each step there (the
  safety target: 100 %).

``--ascal-python PATH`` names a Python (a separate venv) holding the ``ascal`` package; ASCAL's
sound model is then learnt on the same traces in that interpreter, by subprocess, and scored
the same way.  Without it, or when it fails, the column says why.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rltops.lang.pddl import PddlTask, load_pddl  # noqa: E402
from rltops.learning.sam import learn_sam, model_scores  # noqa: E402
from rltops.learning.traces import Trace  # noqa: E402
from rltops.model import Atom, Constraint, Domain, Literal, Top  # noqa: E402
from rltops.planning import applicable_tops, progress  # noqa: E402
from rltops.strips.grounding import ground_reachable  # noqa: E402
from rltops.strips.relaxed import h2_mutexes, operators_of  # noqa: E402
from rltops.studies.traces import TraceTask, generate_traces, plan_from  # noqa: E402

IPC = Path(os.environ.get("RLTOPS_PDDL_DATA", ROOT.parent / "shared" / "pddl"))
OWN = ROOT / "benchmarks" / "data" / "induce"
IPC_DOMAINS = ("blocks", "gripper", "logistics", "movie")
OWN_DOMAINS = ("ferry", "hanoi", "grid-visit", "miconic")
NS = (1, 3, 10, 30)


@dataclass
class Row:
    """One domain at one N, summed over the seeds."""

    domain: str
    n: int
    scores: dict[str, tuple[int, int, int]]
    solved: int
    held_out: int
    plans: int
    valid: int
    learnt: int
    operators: int
    seconds: float


def _tasks(folder: Path) -> list[tuple[str, PddlTask]]:
    files = sorted(p for p in folder.glob("task*.pddl"))
    return [(p.stem, load_pddl(folder / "domain.pddl", p)) for p in files]


def _trace_task(name: str, task: PddlTask) -> TraceTask:
    return TraceTask(name, task.domain, task.initial, task.domain.goal(task.goal).condition)


def _with_schemas(task: PddlTask, learnt: Domain) -> Domain:
    """The held-out task's domain (its objects and facts) with the learnt schemas, grounded to
    what is relaxed-reachable; a schema over a type the task has no object of is dropped (it
    could not ground)."""
    types = {t.name for t in task.domain.types}
    schemas = tuple(s for s in learnt.schemas if all(p.type in types for p in s.params))
    domain = replace(task.domain, schemas=schemas, tops=())
    grounding = ground_reachable(domain, task.initial)
    # `not p` holds wherever the rest of the pre-image does in a state the task reaches when p
    # is unreachable or an h² mutex of a positive pre-image atom: dropped, which changes no
    # plan and spares the regression planner subgoals (a learnt model has many)
    reached, mutex = h2_mutexes(
        operators_of(grounding.tops, domain.static_predicates), task.initial
    )

    def needed(lit: Literal, top: Top) -> bool:
        if lit.positive:
            return True
        if lit.atom not in reached:
            return False
        never = mutex.get(lit.atom, frozenset())
        return not any(q.positive and q.atom in never for q in top.pre)

    tops = tuple(
        replace(top, pre=tuple(lit for lit in top.pre if needed(lit, top)))
        for top in grounding.tops
    )
    return replace(domain, tops=tops)


def _valid(plan: tuple[object, ...], task: PddlTask) -> bool:
    """Whether the plan (ground TOPs of the learnt domain) runs in the true domain and reaches
    the goal there, simulated step by step."""
    truth = {(t.schema, t.args): t for t in task.domain.tops}
    state = task.initial
    for top in plan:
        real = truth.get((top.schema, top.args))  # type: ignore[attr-defined]
        if real is None or real not in applicable_tops(task.domain, state):
            return False
        state = progress(state, real, task.domain)
    goal = task.domain.goal(task.goal).condition
    return all((lit.atom in state) == lit.positive for lit in goal)


MAX_NODES = 10_000
"""The planner's node bound on a held-out task (``--max-nodes``): a bound, not a clock, so the
table is reproducible; the true domains' plans need far fewer."""


def _evaluate(
    learnt: Domain, held: list[tuple[str, PddlTask]], max_nodes: int = MAX_NODES
) -> tuple[int, int, int]:
    """(solved with a valid plan, plans found, plans valid) over the held-out tasks."""
    solved = plans = valid = 0
    for name, task in held:
        model = _with_schemas(task, learnt)
        goal = task.domain.goal(task.goal).condition
        plan = plan_from(TraceTask(name, model, task.initial, goal), task.initial, max_nodes)
        if plan is None:
            continue
        plans += 1
        if _valid(plan, task):
            valid += 1
            solved += 1
    return solved, plans, valid


def _demos(
    traces: list[Trace], domains: dict[str, Domain], true: Domain
) -> list[dict[str, object]]:
    """ASCAL's demonstrations: per transition the ground literals (both signs) of every
    predicate over distinct arguments of the action that fit its types."""
    import itertools

    schemas = {s.name: s for s in true.schemas}
    out: list[dict[str, object]] = []
    for trace in traces:
        members = {t.name: set(t.constants) for t in domains[trace.problem].types}
        for tr in trace.transitions():
            args = tr.action.args
            if tr.action.predicate not in schemas or len(set(args)) != len(args):
                continue  # ASCAL skips repeated arguments too
            pre: list[list[object]] = []
            post: list[list[object]] = []
            for pred in true.predicates:
                for combo in itertools.permutations(args, pred.arity):
                    if all(
                        c in members.get(p.type, ())
                        for c, p in zip(combo, pred.params, strict=True)
                    ):
                        atom = Atom(pred.name, combo)
                        pre.append([pred.name, list(combo), atom in tr.before])
                        post.append([pred.name, list(combo), atom in tr.after])
            out.append(
                {"action": tr.action.predicate, "args": list(args), "pre": pre, "post": post}
            )
    return out


def _ascal(
    python: str,
    traces: list[Trace],
    domains: dict[str, Domain],
    true: Domain,
    files: tuple[Path, Path],
) -> Domain | str:
    """ASCAL's sound model learnt on the same traces (in its own interpreter), as a domain
    with rltops's schemas, or why there is none."""
    changed = {a.predicate for t in traces for tr in t.transitions() for a in tr.before ^ tr.after}
    data = {
        "domain": str(files[0]),
        "problem": str(files[1]),
        "statics": [p.name for p in true.predicates if p.name not in changed],
        "demos": _demos(traces, domains, true),
    }
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "in.json", Path(tmp) / "out.json"
        src.write_text(json.dumps(data), encoding="utf-8")
        runner = ROOT / "benchmarks" / "ascal_runner.py"
        try:
            out = subprocess.run(
                [python, str(runner), str(src), str(dst)],
                capture_output=True,
                text=True,
                timeout=600,
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            return f"failed: {exc}"
        if out.returncode != 0:
            return "failed: " + (out.stderr.strip().splitlines() or ["?"])[-1]
        model = json.loads(dst.read_text(encoding="utf-8"))
    schemas = []
    for schema in true.schemas:
        got = model.get(schema.name)
        if got is None:
            continue
        names = [p.name for p in schema.params]

        def lit(x: list[object], names: list[str] = names) -> Literal:
            pred, pos, value = x
            return Literal(Atom(str(pred), tuple(names[i] for i in pos)), bool(value))  # type: ignore[attr-defined]

        pre = tuple(lit(x) for x in got["pre"])
        eff = [lit(x) for x in got["eff"]]
        adds = tuple(x for x in eff if x.positive)
        dels = tuple(x for x in eff if not x.positive)
        where = tuple(
            Constraint("neq", left=a.name, right=b.name)
            for i, a in enumerate(schema.params)
            for b in schema.params[i + 1 :]
            if a.type == b.type
        )
        post, effects = (adds, dels) if adds else (dels, ())
        schemas.append(replace(schema, where=where, pre=pre, post=post, effects=effects))
    return replace(true, schemas=tuple(schemas), tops=())


def run_domain(
    name: str,
    folder: Path,
    ns: tuple[int, ...],
    seeds: int,
    ascal: str | None,
    ascal_seeds: int = 1,
    max_nodes: int = MAX_NODES,
) -> list[Row]:
    """Every N for one domain folder (the first half of its tasks for traces); with ``ascal``
    a row more per N for ASCAL's sound model on the same traces."""
    tasks = _tasks(folder)
    half = max(1, len(tasks) // 2)
    train, held = tasks[:half], tasks[half:]
    true = train[0][1].domain
    domains = {n: t.domain for n, t in train}
    files = (folder / "domain.pddl", folder / f"{train[0][0]}.pddl")
    rows = []
    notes: list[str] = []
    for n in ns:
        acc = {m: _Acc() for m in (["sam", "ascal"] if ascal else ["sam"])}
        for seed in range(seeds):
            traces = generate_traces([_trace_task(*t) for t in train], n, seed, length=20)
            start = time.perf_counter()
            learnt = learn_sam((tr for t in traces for tr in t.transitions()), true).domain
            acc["sam"].add(learnt, true, held, time.perf_counter() - start, max_nodes)
            if ascal is not None and seed < ascal_seeds:
                start = time.perf_counter()
                got = _ascal(ascal, traces, domains, true, files)
                if isinstance(got, str):
                    notes.append(f"{name} N={n} seed {seed}: ASCAL {got}")
                    acc["ascal"].failed += 1
                else:
                    acc["ascal"].add(got, true, held, time.perf_counter() - start, max_nodes)
        for method, a in acc.items():
            rows.append(
                a.row(
                    f"{name}" + (" (ASCAL)" if method == "ascal" else ""),
                    n,
                    len(true.schemas),
                    len(held),
                )
            )
    for note in notes:
        print(note, file=sys.stderr)
    return rows


@dataclass
class _Acc:
    """Sums over the seeds of one method at one N."""

    totals: dict[str, list[int]] | None = None
    solved: int = 0
    plans: int = 0
    valid: int = 0
    learnt: int = 0
    runs: int = 0
    failed: int = 0
    seconds: float = 0.0

    def add(
        self,
        learnt: Domain,
        true: Domain,
        held: list[tuple[str, PddlTask]],
        secs: float,
        max_nodes: int,
    ) -> None:
        if self.totals is None:
            self.totals = {c: [0, 0, 0] for c in ("pre", "add", "del")}
        for comp, score in model_scores(learnt, true).items():
            for i, v in enumerate((score.both, score.learnt, score.true)):
                self.totals[comp][i] += v
        s, p, v = _evaluate(learnt, held, max_nodes)
        self.solved, self.plans, self.valid = self.solved + s, self.plans + p, self.valid + v
        self.learnt += len(learnt.schemas)
        self.runs += 1
        self.seconds += secs

    def row(self, name: str, n: int, operators: int, held: int) -> Row:
        totals = self.totals or {c: [0, 0, 0] for c in ("pre", "add", "del")}
        return Row(
            name,
            n,
            {c: (v[0], v[1], v[2]) for c, v in totals.items()},
            self.solved,
            held * self.runs,
            self.plans,
            self.valid,
            self.learnt,
            operators * self.runs,
            self.seconds,
        )


def _ratio(a: int, b: int) -> str:
    return f"{a / b:.2f}" if b else "1.00"


def _pct(a: int, b: int) -> str:
    return f"{100 * a / b:.0f} %" if b else "-"


def main() -> int:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    parser.add_argument("--quick", action="store_true", help="N = 1 and 10 only, one seed")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per N (default 3)")
    parser.add_argument("--domains", nargs="*", help="only these domains")
    parser.add_argument("--ascal-python", metavar="PATH", help="a Python with `ascal` installed")
    parser.add_argument("--json", type=Path, help="also write the rows as JSON")
    parser.add_argument(
        "--ascal-seeds", type=int, default=1, help="seeds ASCAL runs on (default 1: seed 0)"
    )
    parser.add_argument(
        "--max-nodes",
        type=int,
        default=MAX_NODES,
        help=f"the planner's node bound per held-out task (default {MAX_NODES:,})",
    )
    args = parser.parse_args()
    ns = (1, 10) if args.quick else NS
    seeds = 1 if args.quick else args.seeds
    folders: list[tuple[str, Path]] = []
    if IPC.is_dir():
        folders += [(d, IPC / d) for d in IPC_DOMAINS if (IPC / d / "domain.pddl").is_file()]
    else:
        print(f"skipping the IPC domains: {IPC} is absent", file=sys.stderr)
    folders += [(d, OWN / d) for d in OWN_DOMAINS]
    if args.domains:
        folders = [f for f in folders if f[0] in args.domains]
    if args.ascal_python is None:
        print("ASCAL / AMLGym: not run (no --ascal-python; see docs/induce.md)", file=sys.stderr)
    rows: list[Row] = []
    for name, folder in folders:
        rows.extend(
            run_domain(name, folder, ns, seeds, args.ascal_python, args.ascal_seeds, args.max_nodes)
        )
        print(f"  {name} done", file=sys.stderr)
    head = [
        "domain",
        "N",
        "pre P",
        "pre R",
        "add P",
        "add R",
        "del P",
        "del R",
        "ops learnt",
        "solved",
        "valid plans",
        "learn s",
    ]
    lines = []
    for r in rows:
        cells = [r.domain, str(r.n)]
        for comp in ("pre", "add", "del"):
            both, learnt, true = r.scores[comp]
            cells += [_ratio(both, learnt), _ratio(both, true)]
        cells += [
            f"{r.learnt}/{r.operators}",
            _pct(r.solved, r.held_out),
            f"{r.valid}/{r.plans}",
            f"{r.seconds:.1f}",
        ]
        lines.append(cells)
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("| " + " | ".join(["---"] + ["---:"] * (len(head) - 1)) + " |")
        for cells in lines:
            print("| " + " | ".join(cells) + " |")
    else:
        widths = [max(len(h), *(len(c[i]) for c in lines)) for i, h in enumerate(head)]
        print("  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True)))
        for cells in lines:
            print("  ".join(c.rjust(w) for c, w in zip(cells, widths, strict=True)))
    for n, method in ((n, m) for m in ("SAM", "ASCAL") for n in ns):
        at = [r for r in rows if r.n == n and ("(ASCAL)" in r.domain) == (method == "ASCAL")]
        if not at:
            continue
        plans = sum(r.plans for r in at)
        valid = sum(r.valid for r in at)
        solved = sum(r.solved for r in at)
        held = sum(r.held_out for r in at)
        eff = all(
            r.scores[c][0] == r.scores[c][1] == r.scores[c][2] for r in at for c in ("add", "del")
        )
        print(
            f"{method} N = {n}: {valid}/{plans} plans valid in the true domain, {solved}/{held} held-out "
            f"tasks solved ({_pct(solved, held)}), effect precision and recall 1.0 in every "
            f"domain: {'yes' if eff else 'no'}"
        )
    if args.json:
        args.json.write_text(json.dumps([r.__dict__ for r in rows], indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
