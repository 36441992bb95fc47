"""``rltops settings``: the one settings table (name, flag, range, default, help)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops settings``."""
    p = sub.add_parser(
        "settings",
        help="list every setting: its flag, range, default and what it does",
        description="Every learning and study setting, from the one table that the command "
        "line, experiment files and sweeps all read (docs/settings.md).",
    )
    p.add_argument(
        "--markdown", action="store_true", help="print the table in Markdown, as docs/settings.md"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the table: one block per setting, or Markdown."""
    from rltops.exec.settings import table_markdown, table_rows

    if args.markdown:
        print(table_markdown(), end="")
        return 0
    for row in table_rows():
        print(f"{row['name']}  ({row['flag']}; {row['scope']})")
        print(f"    {row['value']}; default {row['default']}")
        print(f"    {row['help']}")
    return 0
