"""Build the sdist and wheel, check them with twine, and run the wheel from a fresh venv.

What a user of ``pip install rltops`` gets, checked on a clean build: ``python -m build``
(isolated, so the build requirements are the declared ones; the wheel is built from the sdist,
so the sdist is complete), ``twine check --strict``, every shipped domain, experiment and layout
in the wheel byte for byte, no tests or docs in it; then a new venv with the wheel and only its
base dependencies (no numba, no matplotlib: the Python engine, no plots) runs ``rltops
experiment paper`` from a folder outside the checkout, and its ``trials.csv`` must equal the
checkout's own run of the same command (compiled engine) byte for byte.
Usage: ``.venv/bin/python .ci/wheel_check.py [--runs N] [--keep DIR]``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = {  # checkout folder → where the wheel carries it, and the files that count
    "domains": ("rltops/shipped/domains", "*.tops"),
    "domains/layouts": ("rltops/shipped/domains/layouts", "*.txt"),  # the drawn MiniGrid worlds
    "experiments": ("rltops/shipped/experiments", "*.toml"),
    "rltops/envs/layouts": ("rltops/envs/layouts", "*.txt"),
}
ALSO_SHIPPED = ["rltops/py.typed", "rltops/lang/tops.lark", "rltops/lang/pddl/pddl.lark"]


def run(*cmd: str | Path, cwd: Path = ROOT) -> str:
    """Run a command; its stdout, or exit with its output when it fails."""
    print("wheel check: $", " ".join(str(c) for c in cmd), flush=True)
    done = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"wheel check: failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")
    return done.stdout


def build(dist: Path) -> Path:
    """The sdist and the wheel in ``dist``, both passing ``twine check --strict``; the wheel."""
    run(sys.executable, "-m", "build", "--outdir", dist, ROOT)
    run(sys.executable, "-m", "twine", "check", "--strict", *sorted(dist.iterdir()))
    wheels = sorted(dist.glob("rltops-*.whl"))
    if len(wheels) != 1:
        sys.exit(f"wheel check: expected one wheel in {dist}, found {[w.name for w in wheels]}")
    return wheels[0]


def check_contents(wheel: Path) -> None:
    """Every shipped data file is in the wheel with the checkout's bytes; no tests or docs."""
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        missing, differ = [], []
        for folder, (inside, pattern) in SHIPPED.items():
            for path in sorted((ROOT / folder).glob(pattern)):
                name = f"{inside}/{path.name}"
                if name not in names:
                    missing.append(name)
                elif archive.read(name) != path.read_bytes():
                    differ.append(name)
        missing += [name for name in ALSO_SHIPPED if name not in names]
    stray = sorted(n for n in names if n.split("/")[0] in {"tests", "docs", "benchmarks"})
    problems = [
        *(f"missing from the wheel: {n}" for n in missing),
        *(f"differs from the checkout: {n}" for n in differ),
        *(f"should not be in the wheel: {n}" for n in stray),
    ]
    if problems:
        sys.exit("wheel check: " + "\n  ".join(problems))
    print(f"wheel check: {wheel.name}: {len(names)} files, every shipped data file present")


def fresh_venv(where: Path, wheel: Path) -> Path:
    """A new venv holding the wheel and its base dependencies only; its ``bin`` folder."""
    run(sys.executable, "-m", "venv", where)
    pip = where / "bin" / "pip"
    run(pip, "install", "--quiet", "--disable-pip-version-check", wheel)
    return where / "bin"


def main() -> None:
    """Build, check, install, run outside the checkout, compare with the checkout's run."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4, help="runs per configuration (paper: 20)")
    parser.add_argument("--keep", type=Path, help="work in DIR and keep it (default: a temp dir)")
    args = parser.parse_args()
    work = args.keep or Path(tempfile.mkdtemp(prefix="rltops-wheel-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        wheel = build(work / "dist")
        check_contents(wheel)
        bin_dir = fresh_venv(work / "venv", wheel)
        outside = work / "elsewhere"
        outside.mkdir()
        where = run(bin_dir / "python", "-c", "import rltops; print(rltops.__file__)", cwd=outside)
        if not Path(where.strip()).is_relative_to(work / "venv"):
            sys.exit(f"wheel check: rltops was imported from {where.strip()}, not the new venv")
        print("wheel check:", run(bin_dir / "rltops", "--version", cwd=outside).strip())
        runs = str(args.runs)
        experiment = ["experiment", "paper", "--runs", runs, "--jobs", "2", "--out"]
        run(bin_dir / "rltops", *experiment, "out", cwd=outside)
        reference = work / "reference"
        run(ROOT / ".venv" / "bin" / "rltops", *experiment, reference, "--engine", "compiled")
        ours, theirs = outside / "out" / "trials.csv", reference / "trials.csv"
        if ours.read_bytes() != theirs.read_bytes():
            sys.exit(f"wheel check: {ours} differs from the checkout's {theirs}")
        print(f"wheel check: rltops experiment paper --runs {runs} from the wheel: trials.csv same")
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
