"""The ``rltops`` command line: one module per sub-command, registered below.

Each sub-command module exposes ``register(subparsers)`` which adds its parser
and sets ``func`` to a ``run(args) -> int`` function.  :func:`main` turns every
:class:`~rltops.errors.RltopsError` into its message and exit code 1, except a
malformed command line, exit code 2 (argparse's convention:
:data:`rltops.errors.COMMAND_LINE_EXIT`); ``docs/reliability.md`` lists the codes.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Sequence
from types import FrameType
from typing import NoReturn

from rltops import __version__

COMMAND_LINE_EXIT = 2
"""Exit code of a malformed command line (:data:`rltops.errors.COMMAND_LINE_EXIT`, stated here
too so that ``rltops --version`` imports nothing but this module; a test checks they agree)."""

_COMMANDS = (
    "check_cmd",
    "fmt_cmd",
    "plan_cmd",
    "learn_cmd",
    "experiment_cmd",
    "sweep_cmd",
    "settings_cmd",
    "hexapod_cmd",
    "convert_cmd",
    "export_cmd",
    "traces_cmd",
    "induce_cmd",
)


_VERSION = f"rltops {__version__}"


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line on stderr naming the sub-command's ``--help``."""

    def error(self, message: str) -> NoReturn:
        """``rltops learn: --seed: expected a non-negative integer, got '-1' (see rltops learn
        --help)``, exit code 2 (a usage error, as argparse and Unix tools have it)."""
        self.exit(COMMAND_LINE_EXIT, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _chosen(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The innermost sub-command's parser that ``args`` chose (``rltops hexapod measure``'s)."""
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        name = getattr(args, subs[0].dest, None) if subs else None
        if name is None or name not in subs[0].choices:
            return parser
        parser = subs[0].choices[name]


def build_parser() -> argparse.ArgumentParser:
    """The ``rltops`` parser with every sub-command."""
    parser = _Parser(
        prog="rltops",
        description="RL-TOPs: plan teleo-reactive trees and learn their behaviours.",
    )
    parser.add_argument("--version", action="version", version=_VERSION)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    import importlib

    for name in _COMMANDS:
        module = importlib.import_module(f"rltops.cli.{name}")
        module.register(sub)
    for command in sub.choices.values():  # a domain file is data: the user names its code
        command.add_argument(
            "--allow-module",
            action="append",
            default=[],
            metavar="MODULE",
            help="let a domain's labeller come from MODULE (and its submodules); repeatable",
        )
    return parser


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Run one sub-command: errors are one line (or diagnostics) and exit code 1 (a malformed
    command line: 2); Ctrl-C or
    SIGTERM (what kill, systemd and container stops send) exit code 130.

    ``rltops --version`` alone answers before the parser is built (it imports no sub-command)."""
    if list(sys.argv[1:] if argv is None else argv) == ["--version"]:
        print(_VERSION)  # what argparse's version action prints, without its parser
        return 0
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # argparse's parent would name `rltops --help`: the sub-command's help is the one
        _chosen(parser, args).error(f"unrecognized arguments: {' '.join(unknown)}")
    main_thread = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGTERM, _interrupt) if main_thread else None  # like Ctrl-C
    try:
        return _run(args)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if old is None else old)


def _run(args: argparse.Namespace) -> int:
    from rltops.errors import RltopsError

    try:
        if getattr(args, "allow_module", None):
            from rltops.gym.labelling import allow_modules

            allow_modules(args.allow_module)
        code: int = args.func(args)
    except RltopsError as exc:
        print(str(exc), file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("rltops: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 1
    except OSError as exc:  # a file that could not be read or written: one line, no traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"rltops: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except RecursionError:
        print("rltops: an input is nested too deeply", file=sys.stderr)
        return 1
    except MemoryError:
        print("rltops: out of memory (an input is too large for this machine)", file=sys.stderr)
        return 1
    return code
