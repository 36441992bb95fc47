"""``rltops sweep FILE.toml``: one experiment definition at every point of a grid of settings."""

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
from rltops.resources import shipped_sweeps


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops sweep``."""
    p = sub.add_parser(
        "sweep",
        help="run an experiment at every point of a grid of settings (docs/sweeps.md)",
        description=(
            "Run an experiment definition at every point of a grid (and/or list) of settings — "
            "learner, learner parameters, β, γ, ε, engine settings, layouts, seeds — and write "
            "results.csv, summary.md and a plot of a metric against a setting."
        ),
    )
    p.add_argument(
        "definition",
        metavar="NAME|FILE.toml",
        help=f"a sweep file (docs/sweeps.md) or a shipped sweep: {', '.join(shipped_sweeps())}",
    )
    add_setting_flags(p, "overrides of every point's settings (a point's own win)", "SETTINGS")
    add_backend_options(p)
    add_tensorboard_option(p)
    add_folder_options(p, "sweep")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the sweep and print its summary."""
    from rltops.exec.settings import SETTINGS
    from rltops.studies.sweep import load_sweep, run_sweep, with_sweep_overrides

    backend, address = backend_options(args)
    given = given_settings(args, SETTINGS)  # checked before the file is read
    sweep = with_sweep_overrides(load_sweep(args.definition), **given)
    runs, longest = study_size(sweep.experiments())  # a point's own runs and trials count
    check_size(
        runs, longest, f"{runs:,} runs at {len(sweep.points)} point(s), of up to {longest:,} trials"
    )
    out = study_folder(args, sweep.name)
    result = run_sweep(
        sweep,
        out,
        jobs=args.jobs,
        resume=bool(args.resume),
        plot=not args.no_plot,
        backend=backend,
        address=address,
        tensorboard=args.tensorboard,
    )
    report = (result.out / "summary.md").read_text(encoding="utf-8")
    return finish_study(
        sweep.name, report, result.seconds, result.files, result.out, result.interrupted
    )
