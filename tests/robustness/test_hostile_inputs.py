"""The CLI on hostile inputs, as a subprocess under time and memory limits (issue 18).

Every case must end with exit code 1 (2 for a malformed command line, :data:`USAGE`) and one
clear line on stderr (or a caret
diagnostic, for a source file), no traceback, nothing written outside the
output folder, and no process left behind (:func:`robust_cli.run` checks that).
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from pathlib import Path

import pytest
from robust_cli import ROOT, require_linux, run

ROOMS = str(ROOT / "domains" / "five_rooms.tops")
LEARN = ["learn", ROOMS, "--goal", "room4", "--runs", "1", "--trials", "2", "--jobs", "1"]
DIAGNOSTIC = re.compile(r"^\S+:\d+:\d+: error: .+\n.*\n *\^~*$")


def experiment(top: str = 'name = "x"\n', config: str = 'name = "a"\n', phase: str = "") -> str:
    """A small definition over the five-room domain, with the given parts."""
    return (
        f'{top}domain = "{ROOMS}"\nruns = 1\ntrials = 2\n'
        f'[[configs]]\n{config}phases = [{{ goal = "room4"{phase} }}]\n'
    )


def write(name: str, text: str | bytes) -> Callable[[Path], str]:
    """A setup that writes ``name`` in the case's folder and passes its path."""

    def setup(here: Path) -> str:
        path = here / name
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text, encoding="utf-8")
        return str(path)

    return setup


def fifo(here: Path) -> str:
    """A named pipe nobody writes to: reading it would hang for ever."""
    path = here / "pipe.toml"
    os.mkfifo(path)
    return str(path)


def deep_library(here: Path) -> str:
    """A Q-library folder whose manifest nests 100,000 deep."""
    lib = here / "lib"
    lib.mkdir()
    (lib / "manifest.json").write_text("[" * 100_000 + "]" * 100_000, encoding="utf-8")
    return str(lib)


def learn_folder(here: Path) -> str:
    """A folder holding what `rltops learn --out` writes."""
    folder = here / "out"
    folder.mkdir()
    (folder / "trials.csv").write_text("run,trial\n", encoding="utf-8")
    (folder / "summary.json").write_text("{}\n", encoding="utf-8")
    return str(folder)


def edited_after_start(here: Path) -> str:
    """An experiment run once into ``results``, then its domain edited: a resume must refuse."""
    from rltops.cli import main

    domain = here / "rooms.tops"
    domain.write_text(Path(ROOMS).read_text(encoding="utf-8"), encoding="utf-8")
    definition = here / "e.toml"
    definition.write_text(experiment().replace(ROOMS, str(domain)), encoding="utf-8")
    args = ["experiment", str(definition), "--out", str(here / "results"), "--no-plot"]
    assert main([*args, "--jobs", "1"]) == 0
    domain.write_text(domain.read_text(encoding="utf-8") + "goal room0 = room(0)\n")
    return str(definition)


def other_domains_library(here: Path) -> str:
    """A Q-library learnt on the five-room domain (``run`` on two_routes must refuse it)."""
    from rltops.cli import main

    assert main([*LEARN, "--no-eval", "--save", str(here / "lib")]) == 0
    return str(here / "lib")


EVIL = (
    "domain evil\npredicate at_goal\ntop go pre true post at_goal\ngoal g = at_goal\n"
    'environment gymnasium(id = "FrozenLake-v1", labeller = "os:_exit")\n'
)

# (id, setup → the file it made or "", args with {file} and {out}, what stderr must say)
CASES: list[tuple[str, Callable[[Path], str] | None, list[str], str]] = [
    ("seed", None, [*LEARN, "--seed", "-1"], "--seed must be a whole number ≥ 0, got -1"),
    ("runs", None, [*LEARN, "--runs", "1000000000"], "GB of results"),
    ("param", None, [*LEARN, "--param", "lamda=1"], "no parameter lamda (its parameters: "),
    ("out-file", write("afile", "x"), [*LEARN, "--out", "{file}"], "it is a file, not a folder"),
    (
        "name-abs",
        write("e.toml", experiment(top='name = "/tmp/rltops-escape"\n')),
        ["experiment", "{file}"],
        "e.toml:1: name must be a name of letters",
    ),
    (
        "name-up",
        write("e.toml", experiment(top='name = "../../escape"\n')),
        ["experiment", "{file}"],
        "e.toml:1: name must be a name of letters",
    ),
    (
        "config-up",
        write("e.toml", experiment(config='name = "../../x"\n')),
        ["experiment", "{file}", "--out", "{out}"],
        "configs[0].name must be a name",
    ),
    (
        "bool-string",
        write("e.toml", experiment(phase=', monolithic = "false"')),
        ["experiment", "{file}", "--out", "{out}"],
        "monolithic must be true or false",
    ),
    (
        "date",
        write("e.toml", experiment(top='name = "x"\nseed = 2024-01-01\n')),
        ["experiment", "{file}", "--out", "{out}"],
        "seed must not be a date or time",
    ),
    (
        "unknown-key",
        write("e.toml", experiment(top='name = "x"\nnotes = "x"\n')),
        ["experiment", "{file}", "--out", "{out}"],
        "unknown key(s) in the experiment: notes",
    ),
    (
        "not-utf8",
        write("e.toml", b'name = "caf\xe9"\n'),
        ["experiment", "{file}", "--out", "{out}"],
        "not UTF-8 text",
    ),
    (
        "deep-toml",
        write("e.toml", "a = " + "[" * 50_000 + "]" * 50_000 + "\n"),
        ["experiment", "{file}", "--out", "{out}"],
        "not valid TOML",
    ),
    (
        "huge-file",
        write("e.toml", "#" * 5_000_000 + "\n"),
        ["experiment", "{file}", "--out", "{out}"],
        "larger than 4,000,000 bytes",
    ),
    (
        "huge-runs",
        write("e.toml", experiment().replace("runs = 1", "runs = 1000000000")),
        ["experiment", "{file}", "--out", "{out}"],
        "GB of results",
    ),
    ("fifo", fifo, ["experiment", "{file}", "--out", "{out}"], "no experiment file"),
    (
        "resume-missing",
        write("e.toml", experiment()),
        ["experiment", "{file}", "--resume", "{out}"],
        "there is no experiment to finish there",
    ),
    (
        "over-learn",
        learn_folder,
        ["experiment", "paper", "--runs", "1", "--out", "{file}"],
        "holds results that are not an experiment's",
    ),
    (
        "sweep-name",
        write("s.toml", 'name = "../x"\nexperiment = "paper"\n[grid]\nbeta = [0.1]\n'),
        ["sweep", "{file}", "--out", "{out}"],
        "s.toml:1: name must be a name of letters",
    ),
    (
        "resume-edited",
        edited_after_start,
        ["experiment", "{file}", "--resume", "{out}"],
        "since they began, the domain",
    ),
    (
        "other-library",
        other_domains_library,
        ["run", str(ROOT / "domains" / "two_routes.tops"), "--load", "{file}"],
        "none of its Q-modules is for a TOP of two_routes",
    ),
    (
        "deep-manifest",
        deep_library,
        ["run", ROOMS, "--goal", "room4", "--load", "{file}"],
        "nested too deeply",
    ),
    (
        "labeller",
        write("evil.tops", EVIL),
        ["check", "--env", "{file}"],
        "module 'os' is not allowed",
    ),
    (
        "gym-id",
        write("evil.tops", EVIL.replace('"FrozenLake-v1"', '"evilmod:X-v0"')),
        ["check", "--env", "{file}"],
        "module 'evilmod' is not allowed",
    ),
    ("syntax", write("bad.tops", "domain d\npredicate\n"), ["check", "{file}"], "error:"),
]


USAGE = {"seed", "param"}
"""The cases whose command line is malformed in itself: exit code 2, argparse's usage code."""


@pytest.mark.slow  # a whole command in a child process per case: seconds each
@pytest.mark.parametrize(
    ("setup", "args", "message"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_hostile_input(
    tmp_path: Path,
    setup: Callable[[Path], str] | None,
    args: list[str],
    message: str,
    request: pytest.FixtureRequest,
) -> None:
    require_linux()
    here = tmp_path / "case"
    here.mkdir()
    file = setup(here) if setup is not None else ""
    out = here / "results"
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    got = run([a.format(file=file, out=out) for a in args], cwd=here)
    err = got.err.rstrip("\n")
    assert got.code == (2 if request.node.callspec.id in USAGE else 1), (got.code, err)
    assert "Traceback" not in err
    assert message in err, err
    assert "\n" not in err or DIAGNOSTIC.match(err), err  # one line, or one caret diagnostic
    after = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    written = [p for p in after if p not in before and not str(p).startswith("case/results")]
    assert not written, written  # nothing outside the output folder
    assert not Path("/tmp/rltops-escape").exists()
