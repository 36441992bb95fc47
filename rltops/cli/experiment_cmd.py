"""``rltops experiment NAME|FILE.toml``: run a declarative experiment (``paper`` ships)."""

from __future__ import annotations

import argparse

from rltops.cli.args import (
    add_backend_options,
    add_folder_options,
    add_setting_flags,
    add_tensorboard_option,
    backend_options,
    check_size,
    finish_study,
    given_settings,
    study_folder,
    study_size,
)
from rltops.errors import CommandLineError
from rltops.resources import shipped_experiments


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
        help="an experiment file, experiments/NAME.toml in this folder, or a shipped "
        f"definition: {', '.join(shipped_experiments())} (sweeps: rltops sweep)",
    )
    add_setting_flags(p, "overrides of the definition's settings", "SETTINGS")
    add_backend_options(p)
    add_tensorboard_option(p)
    p.add_argument(
        "--only", metavar="NAMES", help="comma-separated configurations to run (e.g. 1a,1b,2)"
    )
    add_folder_options(p, "experiment")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``rltops experiment``: run every configuration and write the tables and graphs."""
    from rltops.exec.settings import SETTINGS
    from rltops.studies.experiment import load_experiment, run_experiment, with_overrides

    backend, address = backend_options(args)
    only = [n.strip() for n in args.only.split(",") if n.strip()] if args.only is not None else None
    if only is not None and not only:
        raise CommandLineError(f"--only {args.only!r} names no configuration")
    spec = load_experiment(args.definition)
    spec = with_overrides(spec, only=only, **given_settings(args, SETTINGS))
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
        tensorboard=args.tensorboard,
    )
    report = (result.out / "table.md").read_text(encoding="utf-8")
    return finish_study(
        spec.name, report, result.seconds, result.files, result.out, result.interrupted
    )
