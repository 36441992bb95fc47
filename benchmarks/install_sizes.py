"""What each install of rltops puts on disk: the core, every extra, and ``all``.

Run: ``.venv/bin/python benchmarks/install_sizes.py`` (from the repository root, in a venv
where the extras are installed; the README's extras table is its output).

How it measures: the requirements are read from ``pyproject.toml``; each one is followed
through the installed distributions' own requirements (markers evaluated, an extra's
``rltops[...]`` expanded) to the set of distributions it installs; a distribution's size is
the sum of the sizes of the files its ``RECORD`` lists (what ``pip install`` wrote, the same as
``du`` of those files, byte-compiled ``.pyc`` files included once Python has written them).
An extra's figure counts only what it adds to the core install.  Versions are the ones
installed here, so the figures are of this machine's wheels (Linux x86-64, CPython 3.11).
"""

from __future__ import annotations

import contextlib
import importlib.metadata as md
import os
import re
import sys
import tomllib
from pathlib import Path

from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]


def _key(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _size(dist: md.Distribution) -> int:
    """Bytes of the files the distribution's RECORD lists (stat'ed where RECORD has no size)."""
    total = 0
    for f in dist.files or ():
        if f.size is not None:
            total += f.size
            continue
        with contextlib.suppress(OSError):  # a file gone since: not on disk
            total += os.stat(dist.locate_file(f)).st_size  # type: ignore[arg-type]
    return total


def closure(
    reqs: list[str], extras: dict[str, list[str]], missing: set[str]
) -> dict[str, md.Distribution]:
    """Every installed distribution ``reqs`` pull in, by normalised name; ``rltops[x]`` expanded
    from ``extras``; requirements not installed here are added to ``missing``."""
    found: dict[str, md.Distribution] = {}
    todo = [Requirement(r) for r in reqs]
    while todo:
        req = todo.pop()
        if _key(req.name) == "rltops":
            for extra in req.extras:
                todo += [Requirement(r) for r in extras[extra]]
            continue
        key = _key(req.name)
        if key in found:
            continue
        try:
            dist = md.distribution(req.name)
        except md.PackageNotFoundError:
            missing.add(req.name)
            continue
        found[key] = dist
        for text in dist.requires or ():
            sub = Requirement(text)
            if sub.marker is None or sub.marker.evaluate({"extra": ""}):
                todo.append(sub)
    return found


def main() -> int:
    """Print the table: install, what it adds, size on disk."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras: dict[str, list[str]] = project["optional-dependencies"]
    missing: set[str] = set()
    core = closure(project["dependencies"], extras, missing)
    core_bytes = sum(_size(d) for d in core.values())
    print(f"core: {len(core)} distributions, {core_bytes / 1e6:,.0f} MB")
    print("| install | adds | size |")
    print("| --- | --- | ---: |")
    print(f"| `pip install rltops` | {', '.join(sorted(core))} | {core_bytes / 1e6:,.0f} MB |")
    for extra in [*sorted(e for e in extras if e != "all"), "all"]:
        before = len(missing)
        added = {
            k: d for k, d in closure([f"rltops[{extra}]"], extras, missing).items() if k not in core
        }
        size = sum(_size(d) for d in added.values())
        top = sorted(added, key=lambda k: -_size(added[k]))[:4]
        note = " (some not installed here)" if len(missing) > before else ""
        print(f"| `[{extra}]` | {', '.join(top)}{', …' if len(added) > 4 else ''}{note} | "
              f"+{size / 1e6:,.0f} MB |")  # fmt: skip
    if missing:
        print(f"not installed here: {', '.join(sorted(missing))}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
