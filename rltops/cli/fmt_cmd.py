"""``rltops fmt FILE…``: rewrite files in canonical form (atomically), or ``--check`` them."""

from __future__ import annotations

import argparse
import difflib
import os
import sys

from rltops.errors import RltopsError, UsageError


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops fmt`` and its options."""
    p = sub.add_parser(
        "fmt",
        help="format .tops files",
        description="Rewrite .tops files in canonical form, keeping comments and imports.",
    )
    p.add_argument("files", nargs="+", metavar="FILE", help=".tops files")
    p.add_argument(
        "--check",
        action="store_true",
        help="change nothing; exit 1 and name the files that are not formatted",
    )
    p.add_argument("--diff", action="store_true", help="with --check, print a unified diff")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``rltops fmt``: rewrite (or with ``--check`` only compare) each file in canonical form."""
    from rltops.fileio import atomic_write_text
    from rltops.lang import read_source
    from rltops.lang.format import format_file
    from rltops.lang.parser import parse_file_text

    status = 0
    for path in args.files:
        try:
            try:
                text = read_source(path, keep_newlines=True)  # \r\n and \r become \n
            except OSError as exc:
                raise UsageError(f"cannot read {path}: {exc.strerror or exc}") from None
            formatted = format_file(parse_file_text(text, path))
        except RltopsError as exc:
            print(str(exc), file=sys.stderr)
            status = 1
            continue
        if formatted == text:
            continue
        if args.check:
            print(f"{path}: not formatted", file=sys.stderr)
            if args.diff:
                sys.stdout.writelines(
                    difflib.unified_diff(
                        text.splitlines(keepends=True),
                        formatted.splitlines(keepends=True),
                        fromfile=path,
                        tofile=f"{path} (formatted)",
                    )
                )
            status = 1
        else:
            try:
                atomic_write_text(os.path.realpath(path), formatted)  # through a link: its target
            except OSError as exc:
                print(f"cannot write {path}: {exc.strerror or exc}", file=sys.stderr)
                status = 1
                continue
            print(f"{path}: formatted")
    return status
