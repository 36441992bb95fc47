"""Argument types and small helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from rltops.errors import CommandLineError, UsageError
from rltops.model import Domain

if TYPE_CHECKING:
    from rltops.studies.experiment import ExperimentSpec

__all__ = [
    "BACKENDS",
    "add_backend_options",
    "add_folder_options",
    "add_setting_flag",
    "add_setting_flags",
    "add_tensorboard_option",
    "available_memory",
    "backend_options",
    "check_size",
    "finish_study",
    "given_settings",
    "goal_name",
    "learner_param",
    "natural",
    "positive",
    "seconds",
    "study_folder",
    "study_size",
]

BACKENDS = ("local", "ray")
"""``--backend``'s choices (the values of :class:`rltops.studies.jobs.Backend`; a test checks)."""


def natural(text: str) -> int:
    """A whole number ≥ 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def positive(text: str) -> int:
    """A whole number ≥ 1."""
    value = natural(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def seconds(text: str) -> float:
    """A positive number of seconds."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def learner_param(text: str) -> tuple[str, float | bool]:
    """``KEY=VALUE`` for ``--param``: numbers and true/false."""
    key, sep, raw = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, not {text!r}")
    low = raw.strip().lower()
    if low in ("true", "yes", "on"):
        return key.strip(), True
    if low in ("false", "no", "off"):
        return key.strip(), False
    try:
        value = float(raw)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{key}: expected a number or true/false, not {raw!r}"
        ) from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{key}: expected a finite number, not {raw!r}")
    return key.strip(), value


def available_memory() -> int:
    """Bytes this process may use: the machine's memory, or less under an address-space limit."""
    import os
    import resource

    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        total = 8 * 1024**3
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    return min(total, soft) if soft > 0 else total


BYTES_PER_TRIAL = 256
"""What one finished trial costs in memory while a study runs (its record), about."""
BYTES_PER_RUN = 8192
"""What one run costs beyond its trials (its job, record and bookkeeping), about."""


def study_size(specs: Sequence[ExperimentSpec]) -> tuple[int, int]:
    """The runs of ``specs`` (each configuration's runs, summed) and the most trials of any
    one run: what :func:`check_size` is given for an experiment or a sweep's points."""
    runs = sum(spec.runs * len(spec.configs) for spec in specs)
    longest = max(sum(p.trials for p in c.phases) for spec in specs for c in spec.configs)
    return runs, longest


def check_size(runs: int, trials: int, what: str | None = None) -> None:
    """Refuse, before anything starts, a study whose results cannot fit in half the memory
    available (``runs`` runs of ``trials`` trials each), with the estimate; ``what`` names it."""
    need = runs * (BYTES_PER_RUN + trials * BYTES_PER_TRIAL)
    have = available_memory() // 2
    if need > have:
        label = what or f"--runs {runs:,} × {trials:,} trials"
        raise UsageError(
            f"{label} would hold about {need / 1e9:,.1f} GB of results, more than the "
            f"{have / 1e9:,.1f} GB this machine can spare: use fewer runs or trials"
        )


def goal_name(domain: Domain, name: str | None) -> str:
    """The goal asked for, or the domain's only goal."""
    if name is not None:
        return domain.goal(name).name
    if len(domain.goals) == 1:
        return domain.goals[0].name
    if not domain.goals:
        raise UsageError(f"domain {domain.name!r} has no goals")
    known = ", ".join(g.name for g in domain.goals)
    raise UsageError(f"domain {domain.name!r} has several goals; choose one with --goal: {known}")


MAX_WORKERS_PER_CORE = 16
"""``--jobs`` on the local backend: at most this many worker processes per core."""


def add_backend_options(p: argparse._ActionsContainer) -> None:
    """``--jobs``, ``--backend local|ray`` and ``--address``, shared by learn, experiment, sweep."""
    p.add_argument(
        "--jobs", type=positive, default=None, help="worker processes or Ray CPUs (default: cores)"
    )
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default=None,
        help="where the runs go: this machine's processes (local, the default) or Ray tasks "
        "(pip install 'rltops[ray]'); both give identical results",
    )
    p.add_argument(
        "--address",
        metavar="auto|HOST:PORT",
        default=None,
        help="--backend ray: join a running Ray cluster (default: start a local Ray instance)",
    )


def backend_options(args: argparse.Namespace) -> tuple[str, str | None]:
    """``(backend, address)`` from the options; Ray asked for but absent is a one-line error."""
    from rltops.studies.jobs import DEFAULT_BACKEND, default_jobs

    backend: str = args.backend or DEFAULT_BACKEND.value
    address: str | None = args.address
    if address is not None and backend != "ray":
        raise CommandLineError("--address is for --backend ray")
    most = MAX_WORKERS_PER_CORE * default_jobs()
    if backend == "local" and args.jobs is not None and args.jobs > most:
        raise CommandLineError(
            f"--jobs {args.jobs:,}: more than {MAX_WORKERS_PER_CORE} worker processes per core "
            f"({most:,} here), each a copy of this one; the results do not depend on --jobs"
        )
    if backend == "ray":
        from rltops.studies.ray_backend import require_ray

        require_ray()
    return backend, address


def add_folder_options(p: argparse._ActionsContainer, what: str) -> None:
    """``--out``, ``--resume`` and ``--no-plot`` of a study (an experiment, a sweep)."""
    p.add_argument("--out", metavar="DIR", help="results folder (default: out/NAME)")
    p.add_argument("--resume", metavar="DIR", help=f"finish an interrupted {what} in DIR")
    p.add_argument("--no-plot", action="store_true", help="skip the pictures")


def study_folder(args: argparse.Namespace, name: str) -> str:
    """The results folder: ``--resume``, ``--out`` or ``out/NAME`` (not two different ones)."""
    if args.resume and args.out and args.resume != args.out:
        raise CommandLineError("give either --out or --resume (the folder to finish), not both")
    folder: str = args.resume or args.out or f"out/{name}"
    return folder


def finish_study(
    name: str, report: str, seconds: float, files: list[Any], out: Any, interrupted: bool
) -> int:
    """Print a finished study's report and files; exit code 130 (and how to resume) if cut short."""
    print(report)
    print(f"{name}: {seconds:.1f} s; wrote " + ", ".join(str(f) for f in files))
    if interrupted:
        print(f"interrupted: finished runs are kept; finish with --resume {out}", file=sys.stderr)
        return 130
    return 0


def add_ground_limit(parser: argparse.ArgumentParser) -> None:
    """``--max-ground-tops N``: grounding stops with an error at the TOP past N ground TOPs."""
    from rltops.strips.grounding import MAX_GROUND_TOPS

    parser.add_argument(
        "--max-ground-tops",
        type=positive,
        default=MAX_GROUND_TOPS,
        metavar="N",
        help=f"stop grounding past N ground TOPs, with an error at the TOP (default {MAX_GROUND_TOPS:,})",
    )


def add_setting_flag(g: argparse._ActionsContainer, s: Any) -> None:
    """The flag of one setting of the table (:mod:`rltops.exec.settings`): its kind, choices and
    help from there; no default here (``None``: not given), so the table's stays the one."""

    shown = f" (default {s.default})" if s.kind not in ("bool", "params") else ""
    if s.kind == "bool":
        g.add_argument(s.flag, action=argparse.BooleanOptionalAction, default=None, help=s.help)
    elif s.kind == "params":
        g.add_argument(
            s.flag, action="append", type=learner_param, default=None, metavar="KEY=VALUE",
            dest=s.name, help=s.help + " (repeatable)",
        )  # fmt: skip
    elif s.kind == "choice":
        g.add_argument(s.flag, choices=s.choices, default=None, help=s.help + shown)
    else:
        kind = int if s.kind == "int" else float
        metavar = s.name.upper().replace("_", "-")
        g.add_argument(s.flag, type=kind, default=None, metavar=metavar, help=s.help + shown)


def add_setting_flags(p: argparse.ArgumentParser, title: str, table: str) -> None:
    """A flag per setting of ``table`` (``"LEARNING"`` or ``"SETTINGS"`` of
    :mod:`rltops.exec.settings`), in one group headed ``title``."""
    from rltops.exec import settings

    g = p.add_argument_group(f"{title} (docs/settings.md: the settings table)")
    for s in getattr(settings, table):
        add_setting_flag(g, s)


def given_settings(args: argparse.Namespace, table: Any) -> dict[str, Any]:
    """The settings of ``table`` given on the command line, each checked by the table's one
    validator (the error names the flag: ``--beta must be a number in (0, 1], got 1.5``); a
    value out of range is a command-line error (exit code 2)."""
    out: dict[str, Any] = {}
    for s in table:
        value = getattr(args, s.name, None)
        if value is not None:
            try:
                out[s.name] = s.check(tuple(value) if s.kind == "params" else value, s.flag)
            except CommandLineError:
                raise
            except UsageError as exc:
                raise CommandLineError(str(exc)) from None
    return out


def add_tensorboard_option(p: argparse._ActionsContainer) -> None:
    """``--tensorboard DIR`` of learn, experiment and sweep: each run logged as it finishes."""
    p.add_argument(
        "--tensorboard",
        metavar="DIR",
        default=None,
        help="log every run (steps, reward, the TOPs that acted, ε) and the TR-tree to "
        "TensorBoard event files in DIR (pip install 'rltops[track]'; docs/tracking.md)",
    )
