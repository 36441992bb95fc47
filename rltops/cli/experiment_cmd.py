"""``rltops experiment NAME|FILE.toml``: run a declarative experiment (``paper`` ships)."""

from __future__ import annotations

import argparse

from rltops.cli.args import (
    add_backend_options,
    add_folder_options,
    backend_options,
    check_size,
    finish_study,
    learner_param,
    natural,
    positive,
    step_cap,
    study_folder,
    study_size,
)
from rltops.cli.learn_cmd import _LEARNERS, add_engine_option
from rltops.errors import UsageError


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops experiment`` and its options."""
    p = sub.add_parser(
        "experiment",
        help="run an experiment definition (e.g. `paper`, the paper's Graph 1)",
        description=(
            "Run every configuration of an experiment definition (TOML) for runs × trials, "
            "in parallel, and write trials.csv, summary.json, table.md and graph1.png/.svg."
        ),
    )
    p.add_argument(
        "definition",
        metavar="NAME|FILE.toml",
        help="a shipped definition (paper, hexapod, hexapod_two_beacons) or an experiment file",
    )
    p.add_argument("--runs", type=positive, help="override the definition's runs")
    p.add_argument("--trials", type=positive, help="override every phase's trials")
    p.add_argument("--seed", type=natural, help="override the definition's seed")
    add_backend_options(p)
    p.add_argument("--learner", choices=_LEARNERS, help="override the learner of every phase")
    p.add_argument(
        "--step-cap", type=step_cap, metavar="N", help="override the primitive steps per trial"
    )
    p.add_argument(
        "--param",
        action="append",
        type=learner_param,
        default=None,
        metavar="KEY=VALUE",
        help="learner parameter",
    )
    p.add_argument(
        "--only", metavar="NAMES", help="comma-separated configurations to run (e.g. 1a,1b,2)"
    )
    add_folder_options(p, "experiment")
    add_engine_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``rltops experiment``: run every configuration and write the tables and graphs."""
    from rltops.exec import Engine
    from rltops.studies.experiment import load_experiment, run_experiment, with_overrides

    backend, address = backend_options(args)
    only = [n.strip() for n in args.only.split(",") if n.strip()] if args.only is not None else None
    if only is not None and not only:
        raise UsageError(f"--only {args.only!r} names no configuration")
    spec = load_experiment(args.definition)
    spec = with_overrides(
        spec,
        runs=args.runs,
        trials=args.trials,
        seed=args.seed,
        learner=args.learner,
        params=tuple(args.param) if args.param is not None else None,
        only=only,
        step_cap=args.step_cap,
        engine=Engine(args.engine) if args.engine else None,
    )
    runs, longest = study_size([spec])
    check_size(
        runs,
        longest,
        f"{spec.runs:,} runs of {len(spec.configs)} configuration(s) of up to {longest:,} trials",
    )
    out = study_folder(args, spec.name)
    result = run_experiment(
        spec,
        out,
        jobs=args.jobs,
        resume=bool(args.resume),
        plot=not args.no_plot,
        backend=backend,
        address=address,
    )
    report = (result.out / "table.md").read_text(encoding="utf-8")
    return finish_study(
        spec.name, report, result.seconds, result.files, result.out, result.interrupted
    )
