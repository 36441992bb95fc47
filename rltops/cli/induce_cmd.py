"""``rltops induce TRACES.jsonl --domain DOMAIN --out LEARNT``: TOP schemas learnt from traces
(SAM, :mod:`rltops.learning.sam`), written as a ``.tops`` file or a PDDL domain."""

from __future__ import annotations

import argparse
import sys

from rltops.model import Domain

SIGNATURE_OBJECT = "induce-signature-"
"""The prefix of the one placeholder object per type that stands in for a problem's objects
when a PDDL domain is read without one (its types need an object to exist)."""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops induce`` and its options."""
    p = sub.add_parser(
        "induce",
        help="learn TOP schemas (pre-images and effects) from a trace file (SAM)",
        description=(
            "Learn each operator of DOMAIN from the traces the way SAM does (Juba, Le & Stern, "
            "2021): pre-image = the lifted atoms that held before every observed use, effects "
            "= the lifted atoms that changed. DOMAIN supplies only predicates, types and "
            "operator signatures; its pre-images and effects are ignored. Operators never "
            "observed, or whose observations the learnt effects do not reproduce, are left "
            "out (never applicable: the learnt domain stays safe). The output is a .tops file "
            "or a PDDL domain, by LEARNT's extension (docs/induce.md)."
        ),
    )
    p.add_argument("traces", metavar="TRACES.jsonl", help="a trace file (docs/induce.md)")
    p.add_argument(
        "--domain",
        required=True,
        nargs="+",
        metavar="DOMAIN",
        help="the signature: a .tops file, or a PDDL domain file optionally followed by one "
        "of its problems (whose objects a .tops output's types then hold)",
    )
    p.add_argument("--out", required=True, metavar="LEARNT", help="LEARNT.tops or LEARNT.pddl")
    p.add_argument(
        "--constants",
        action="store_true",
        help="also learn literals naming objects that are not among an action's arguments "
        "(constants), for operators whose true literals mention constants (on by itself when "
        "no operator has parameters)",
    )
    p.set_defaults(func=run)


def signature_of_pddl(domain_path: str, problem_path: str | None = None) -> Domain:
    """The lifted domain of a PDDL domain file: from one of its problems, else from a made-up
    problem holding one placeholder object per declared type (so every type exists)."""
    from rltops.lang.diagnose import Unit
    from rltops.lang.pddl import load_pddl, loads_pddl
    from rltops.lang.pddl.reader import Reader
    from rltops.lang.source import read_source

    if problem_path is not None:
        return load_pddl(domain_path, problem_path).domain
    from rltops.errors import SourceError, UsageError

    try:
        text = read_source(domain_path)
    except OSError as exc:
        raise UsageError(f"cannot read {domain_path}: {exc.strerror or exc}") from None
    reader = Reader()
    reader.read_domain(Unit(domain_path, text))
    if reader.diags:
        raise SourceError(reader.diags)
    types = ["object", *(t for t in reader.type_order if t != "object")]
    types += [t for t in reader.parents if t not in types]
    objects = " ".join(f"{SIGNATURE_OBJECT}{i} - {t}" for i, t in enumerate(types))
    problem = (
        f"(define (problem induce-signature) (:domain {reader.domain_name}) "
        f"(:objects {objects}) (:init) (:goal (and)))"
    )
    return loads_pddl(text, problem, domain_path, "<signature>").domain


def _signature(paths: list[str]) -> tuple[Domain, bool]:
    """The signature domain and whether its objects are placeholders."""
    from rltops.errors import CommandLineError

    if len(paths) > 2:
        raise CommandLineError("--domain takes a domain file and at most one problem file")
    first = paths[0]
    if len(paths) == 2 or first.lower().endswith(".pddl"):
        return signature_of_pddl(first, paths[1] if len(paths) == 2 else None), len(paths) == 1
    from rltops.lang import load

    return load(first), False


def run(args: argparse.Namespace) -> int:
    """``rltops induce``: learn, write LEARNT atomically, and report each operator."""
    from dataclasses import replace

    from rltops.errors import CommandLineError
    from rltops.fileio import atomic_write_text
    from rltops.learning.sam import learn_sam
    from rltops.learning.traces import read_traces

    out = str(args.out)
    suffix = out.lower().rsplit(".", 1)[-1] if "." in out else ""
    if suffix not in ("tops", "pddl"):
        raise CommandLineError(f"--out {out}: the learnt domain's file ends in .tops or .pddl")
    signature, placeholders = _signature(list(args.domain))
    if placeholders and (suffix == "tops" or args.constants):
        why = (
            "a .tops file's types hold the problem's objects"
            if suffix == "tops"
            else ("--constants needs the objects' types")
        )
        raise CommandLineError(
            f"{why}: give one of the PDDL domain's problems too (--domain DOMAIN PROBLEM)"
        )
    traces = read_traces(args.traces)
    # a TOP without parameters (five_rooms' go02) binds nothing: its literals can only name
    # constants, so a signature of such TOPs alone is learnt as --constants would
    constants = args.constants or (
        bool(signature.schemas) and all(not s.params for s in signature.schemas)
    )
    result = learn_sam(
        traces.transitions(),
        signature,
        constants=constants,
        names=traces.places(str(args.traces)),
    )
    learnt = result.domain
    if placeholders:
        learnt = replace(learnt, goals=(), inits=())
    if suffix == "pddl":
        from rltops.lang.pddl import domain_to_pddl

        text = domain_to_pddl(
            learnt, compile_static=False
        )  # `(not (= ?x ?y))`: the problems stay as they are
    else:
        from rltops.lang.format import format_domain

        text = f"# learnt by rltops induce (SAM) from {args.traces}\n" + format_domain(learnt)
    atomic_write_text(out, text)
    for report in result.reports:
        note = f": {report.reason}" if report.reason else ""
        amb = f", {report.ambiguous} ambiguous changes" if report.ambiguous else ""
        print(
            f"{report.name}: {report.status} ({report.observations} observations{amb}){note}",
            file=sys.stderr,
        )
    print(
        f"{out}: {len(result.learnt)} of {len(result.reports)} operators learnt from "
        f"{result.transitions} transitions in {len(traces.traces)} traces",
        file=sys.stderr,
    )
    return 0
