"""What starting the command costs: ``rltops --version`` and ``--help`` import nothing heavy.

Checked in fresh interpreters by what they import, never by a clock: ``import rltops`` loads
no module of the package, ``python -m rltops --version`` answers before any sub-command is
imported, and the parser (every sub-command's ``--help``) needs none of numpy, Lark, networkx,
numba or matplotlib, which the commands import when they run.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from rltops import __version__
from rltops.cli import build_parser, main

HEAVY = ("numpy", "lark", "networkx", "numba", "matplotlib")


def _imported(*args: str) -> tuple[str, set[str]]:
    """stdout and the modules a fresh ``python -X importtime ARGS`` imported."""
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", *args],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,  # a cap against a hang only, ≥ 10 × a loaded run (cold compile included): not a clock
    )
    modules = {
        line.rpartition("|")[2].strip()
        for line in proc.stderr.splitlines()
        if line.startswith("import time:")
    }
    assert "rltops" in modules, proc.stderr  # the log was read
    return proc.stdout, modules


def _heavy(modules: set[str]) -> list[str]:
    return sorted(m for m in modules if m.split(".")[0] in HEAVY)


def test_version_imports_no_sub_command() -> None:
    out, modules = _imported("-m", "rltops", "--version")
    assert out == f"rltops {__version__}\n"
    assert _heavy(modules) == []
    assert sorted(m for m in modules if m.startswith("rltops")) == ["rltops", "rltops.cli"]


def test_importing_rltops_loads_none_of_the_package_until_a_name_is_used() -> None:
    code = (
        "import sys, rltops\n"
        "print(sorted(m for m in sys.modules if m.startswith('rltops')))\n"
        "print(rltops.UsageError.__module__, rltops.Domain.__module__)\n"
        "print(sorted(m for m in ('numpy', 'lark') if m in sys.modules))\n"
    )
    out, _ = _imported("-c", code)
    assert out.splitlines() == ["['rltops']", "rltops.errors rltops.model", "[]"]


def test_help_of_every_command_imports_nothing_heavy() -> None:
    code = (
        "import contextlib, io, sys\n"
        "import rltops.cli\n"
        "parser = rltops.cli.build_parser()\n"
        "commands = sorted(parser._subparsers._group_actions[0].choices)\n"
        "for argv in [['--help'], *([c, '--help'] for c in commands)]:\n"
        "    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "        parser.parse_args(argv)\n"
        "print(' '.join(commands))\n"
    )
    out, modules = _imported("-c", code)
    here = build_parser()._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert out.split() == sorted(here) and "learn" in here  # every command's --help ran
    assert _heavy(modules) == []


def test_the_quick_version_is_the_parsers(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    quick = capsys.readouterr().out
    with pytest.raises(SystemExit) as done:
        build_parser().parse_args(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == quick == f"rltops {__version__}\n"
