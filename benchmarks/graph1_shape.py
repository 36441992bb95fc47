"""Graph 1's shape: which worlds, learners and start distributions give the paper's curve.

The paper (section 5.1) reports more than a first-20 ratio: the monolithic
learner (1a) is "about 40,000 more steps" behind RL-TOPs (1b) when both have
converged, "within about 200 trials", and "a large part of this difference is
established in the first 20 trials", 25,372 against 11,253 steps — a gap of
14,119 at trial 20, so about a third of the trial-200 gap, and about 144 extra
steps per trial of (1a) over (1b) from trial 20 to 200.  Here, in the default
setting, almost all of the gap forms in the first 20 trials.

For each setting (world, learner, start distribution, step cap, ε) this script
runs configurations (1a) and (1b) of the paper's experiment — 20 runs × 400
trials, seeds given by ``--seeds`` (each seed is one 20-run experiment; the
figures are means over seeds) — and prints, beside the paper's figures:

* ``1a20``/``1b20``/``ratio``: steps in the first 20 trials and their ratio,
* ``gap20``/``gap200``/``gap400``: mean cumulative steps of (1a) minus (1b),
* ``frac``: gap20 / gap200, the share of the trial-200 gap formed by trial 20,
* ``x/trial``: (gap200 − gap20) / 180, extra steps per trial after trial 20,
* ``set a``/``set b``: the trial each settles (20-trial moving mean within
  1.1 × its plateau, the mean of the last 100 trials: ``summary.json``'s rule),
* ``gap95``: the first trial at which the gap reaches 95 % of its trial-400 value,
* ``capped``: trials cut by the step cap, (1a)+(1b), summed over seeds,
* ``dist``: sum of |ln(figure / paper's)| over 1a20, 1b20, gap200 and frac.

Worlds are generated into a temporary folder (``layout()`` below); the paper's
world is 30 × 21 cells, and every setting keeps that unless its name says
otherwise.  ``--sweep LEARNER`` runs the 150 worlds of 30 × 21 of
``sweep_settings()`` instead, closest to the paper first; ``--greedy`` prints how
many cells' greedy paths reach room 4 after 1 … 200 trials.  The study and its
results: ``docs/graph1.md``::

    .venv/bin/python benchmarks/graph1_shape.py [--seeds 0-4] [--only PREFIX ...]
        [--sweep coin|q|seg2|seg3] [--greedy] [--runs 20] [--trials 400] [--jobs 1]
        [--list] [--curves FILE.npz]
"""

from __future__ import annotations

import argparse
import itertools
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rltops.studies.experiment import (  # noqa: E402
    config_summary,
    parse_experiment,
    run_experiment,
)

PAPER = {
    "1a20": 25_372,
    "1b20": 11_253,
    "ratio": 25_372 / 11_253,
    "gap20": 14_119,
    "gap200": 40_000,
    "frac": 14_119 / 40_000,
    "x/trial": (40_000 - 14_119) / 180,
    "gap95": 200,
    "set a": 200,
    "set b": 200,
}
"""The paper's figures; gap200 is its "about 40,000", the settling trials its "about 200"."""


def layout(
    width: int = 30,
    height: int = 21,
    band: tuple[int, int] = (7, 13),
    split: int = 14,
    doors_top: tuple[int, ...] = (7, 22),
    doors_bottom: tuple[int, ...] = (7, 22),
    door_width: int = 1,
    split_bottom: int | None = None,
) -> str:
    """The stand-in's topology: rooms 0 | 1 over a band 2 over rooms 3 | 4, outer walls included.

    ``band`` gives the rows of the two walls around room 2, ``split`` the column of
    the wall between rooms 0 and 1 (``split_bottom`` between 3 and 4, default the
    same), the doors the x of their left cell in the upper and the lower wall.
    """
    top_wall, bottom_wall = band
    lower_split = split if split_bottom is None else split_bottom
    rows = []
    for y in range(height):
        row = []
        for x in range(width):
            if x in (0, width - 1) or y in (0, height - 1):
                row.append("#")
            elif y in (top_wall, bottom_wall):
                doors = doors_top if y == top_wall else doors_bottom
                row.append("2" if any(d <= x < d + door_width for d in doors) else "#")
            elif top_wall < y < bottom_wall:
                row.append("2")
            elif y < top_wall:
                row.append("#" if x == split else "0" if x < split else "1")
            else:
                row.append("#" if x == lower_split else "3" if x < lower_split else "4")
        rows.append("".join(row))
    return "\n".join(rows) + "\n"


def scaled(k: int, **kw: Any) -> str:
    """The stand-in with every length multiplied by ``k`` (walls stay one cell thick)."""
    w, h = 30 * k, 21 * k
    return layout(
        width=w,
        height=h,
        band=(7 * k, 13 * k),
        split=14 * k + (k - 1) // 2,
        doors_top=(7 * k, 22 * k),
        doors_bottom=(7 * k, 22 * k),
        **kw,
    )


@dataclass(frozen=True)
class Setting:
    """One row: a world and the experiment's top-level keys."""

    world: str = ""  # layout text; "" is the shipped five_rooms layout
    learner: str = "c-trace"
    params: dict[str, Any] = field(default_factory=dict)
    starts: str = "outside_goal"
    step_cap: int = 20_000
    epsilon: float = 0.1


NO_CAP = 10_000_000
"""No cap in effect: the longest trial measured in any setting here is far below it."""
ARGMAX = {"coin": False}
ANY = {"starts": "anywhere", "step_cap": NO_CAP}
"""The paper's text: starts "at a random location in the world", no step cap."""

SHAPE = layout(doors_bottom=(10, 19), door_width=2, band=(6, 14))
"""The closest match's world (``rltops/envs/layouts/five_rooms_shape.txt``): the stand-in with
doors two cells wide, the lower two moved 3 cells towards the centre, and a 7-row middle
band; the closest of the 150 worlds of ``--sweep q`` (sweep name ``aiw2b7``)."""
RUNNER_UP = layout(doors_bottom=(13, 15), band=(6, 14))
"""The closest with one-cell doors (sweep name ``acw1b7``): lower doors by the centre wall."""

SETTINGS: dict[str, Setting] = {
    "default (coin C-Trace, outside goal, cap 20k)": Setting(),
    # start distribution and cap
    "starts anywhere": Setting(starts="anywhere"),
    "no cap": Setting(step_cap=NO_CAP),
    "anywhere, no cap (paper's text)": Setting(**ANY),
    # learners, by how far one update carries the reward back
    "coin, every visit": Setting(params={"every_visit": True}, **ANY),
    "argmax C-Trace": Setting(params=ARGMAX, **ANY),
    "argmax, max_segment 10": Setting(params={**ARGMAX, "max_segment": 10}, **ANY),
    "coin, max_segment 10": Setting(params={"max_segment": 10}, **ANY),
    "coin, max_segment 5": Setting(params={"max_segment": 5}, **ANY),
    "coin, max_segment 3": Setting(params={"max_segment": 3}, **ANY),
    "coin, max_segment 2": Setting(params={"max_segment": 2}, **ANY),
    "coin, max_segment 1": Setting(params={"max_segment": 1}, **ANY),
    "Q-learning": Setting(learner="q", **ANY),
    "Watkins Q(lambda .9)": Setting(learner="q-lambda", **ANY),
    "Watkins Q(lambda .3)": Setting(learner="q-lambda", params={"lam": 0.3}, **ANY),
    # exploration
    "epsilon 0.05": Setting(epsilon=0.05, **ANY),
    "epsilon 0.2": Setting(epsilon=0.2, **ANY),
    # worlds of 30 x 21 cells, coin C-Trace
    "doors 2 wide": Setting(world=layout(door_width=2), **ANY),
    "doors at the outer walls": Setting(
        world=layout(doors_top=(1, 28), doors_bottom=(1, 28)), **ANY
    ),
    "doors by the centre wall": Setting(
        world=layout(doors_top=(13, 15), doors_bottom=(13, 15)), **ANY
    ),
    "band 7 rows": Setting(world=layout(band=(6, 14)), **ANY),
    "shape world": Setting(world=SHAPE, **ANY),
    # bigger worlds (the paper says 30 x 21)
    "32 x 23 (30 x 21 inside the walls)": Setting(
        world=layout(32, 23, band=(8, 14), split=15, doors_top=(8, 23), doors_bottom=(8, 23)),
        **ANY,
    ),
    "world x2 (60 x 42)": Setting(world=scaled(2), **ANY),
    "world x3 (90 x 63)": Setting(world=scaled(3), **ANY),
    # one-step backups in other worlds
    "Q, doors 2 wide": Setting(learner="q", world=layout(door_width=2), **ANY),
    "Q, doors at the outer walls": Setting(
        learner="q", world=layout(doors_top=(1, 28), doors_bottom=(1, 28)), **ANY
    ),
    "Q, band 7 rows": Setting(learner="q", world=layout(band=(6, 14)), **ANY),
    "Q, shape world (closest match)": Setting(learner="q", world=SHAPE, **ANY),
    "Q, shape world, outside goal, cap 20k": Setting(learner="q", world=SHAPE),
    "Q, shape world, epsilon 0.05": Setting(learner="q", world=SHAPE, epsilon=0.05, **ANY),
    "Q, shape world, epsilon 0.2": Setting(learner="q", world=SHAPE, epsilon=0.2, **ANY),
    "max_segment 2, shape world": Setting(params={"max_segment": 2}, world=SHAPE, **ANY),
    "max_segment 3, shape world": Setting(params={"max_segment": 3}, world=SHAPE, **ANY),
    "Q, runner-up world (1-cell doors)": Setting(learner="q", world=RUNNER_UP, **ANY),
}

# --sweep: every combination of door places, door width and band height in 30 x 21
SWEEP_DOORS = {"a": (7, 22), "o": (1, 28), "c": (13, 15), "m": (4, 25), "i": (10, 19)}
"""x of the two doors' left cells in a wall: a = the stand-in's, o = by the outer walls,
c = by the centre wall, m and i between."""
SWEEP_BANDS = {"3": (8, 12), "5": (7, 13), "7": (6, 14)}
"""Rows of room 2 (the walls around it)."""
SWEEP_LEARNERS = {
    "coin": ("c-trace", {}),
    "q": ("q", {}),
    "seg2": ("c-trace", {"max_segment": 2}),
    "seg3": ("c-trace", {"max_segment": 3}),
}


def sweep_settings(learner: str) -> dict[str, Setting]:
    """150 worlds, named TBwWbH: top doors T, bottom doors B, width W, band of H rows."""
    name, params = SWEEP_LEARNERS[learner]
    out = {}
    for top, bottom, width, band in itertools.product(
        SWEEP_DOORS, SWEEP_DOORS, (1, 2), SWEEP_BANDS
    ):
        world = layout(
            doors_top=SWEEP_DOORS[top],
            doors_bottom=SWEEP_DOORS[bottom],
            door_width=width,
            band=SWEEP_BANDS[band],
        )
        out[f"{learner} {top}{bottom}w{width}b{band}"] = Setting(
            learner=name, params=params, world=world, **ANY
        )
    return out


def distance(row: dict[str, Any]) -> float:
    """How far a row is from the paper: |log| of 1a20, 1b20 and gap200 ratios and of frac's."""
    if row["gap200"] <= 0 or row["gap20"] <= 0:
        return float("inf")
    keys = ("1a20", "1b20", "gap200", "frac")
    return float(sum(abs(np.log(row[k] / PAPER[k])) for k in keys))


def seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def experiment(s: Setting, folder: Path, seed: int, runs: int, trials: int, jobs: int) -> Any:
    """(1a) and (1b) of the paper's experiment in setting ``s``, run in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    domain = (ROOT / "domains" / "five_rooms.tops").read_text(encoding="utf-8")
    if s.world:
        (folder / "rooms.txt").write_text(s.world, encoding="utf-8")
        domain = domain.replace('layout = "five_rooms"', 'layout = "rooms.txt"')
    (folder / "rooms.tops").write_text(domain, encoding="utf-8")
    params = ", ".join(f"{k} = {str(v).lower()}" for k, v in s.params.items())
    spec = parse_experiment(
        f'name = "shape"\ndomain = "rooms.tops"\nruns = {runs}\ntrials = {trials}\n'
        f'seed = {seed}\nlearner = "{s.learner}"\nparams = {{ {params} }}\n'
        f'starts = "{s.starts}"\nstep_cap = {s.step_cap}\nepsilon = {s.epsilon}\n'
        '[[configs]]\nname = "1a"\nphases = [{ goal = "room4", monolithic = true }]\n'
        '[[configs]]\nname = "1b"\nphases = [{ goal = "room4" }]\n',
        str(folder / "shape.toml"),
    )
    return run_experiment(spec, folder / "out", jobs=jobs, progress=False, plot=False)


def run_setting(
    s: Setting, folder: Path, seed: int, runs: int, trials: int, jobs: int
) -> dict[str, Any]:
    """Run (1a) and (1b) once; the figures of one experiment (one seed)."""
    result = experiment(s, folder, seed, runs, trials, jobs)
    spec = result.spec
    a, b = result.recorded_steps("1a"), result.recorded_steps("1b")
    ca, cb = np.cumsum(a, axis=1).mean(axis=0), np.cumsum(b, axis=1).mean(axis=0)
    sa, sb = (config_summary(result, c) for c in spec.configs)
    return {
        "1a20": ca[19],
        "1b20": cb[19],
        "gap20": ca[19] - cb[19],
        "gap200": ca[199] - cb[199],
        "gap400": ca[-1] - cb[-1],
        "set a": sa["settled_trial"],
        "set b": sb["settled_trial"],
        "capped": sa["capped_trials"] + sb["capped_trials"],
        "mean a": a.mean(axis=0),
        "mean b": b.mean(axis=0),
    }


def combine(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over seeds (the capped trials summed); derived figures from the means."""
    out = {k: float(np.mean([r[k] for r in rows])) for k in ("1a20", "1b20", "gap20")}
    out.update({k: float(np.mean([r[k] for r in rows])) for k in ("gap200", "gap400")})
    for k in ("set a", "set b"):
        vals = [r[k] for r in rows if r[k] is not None]
        out[k] = float(np.median(vals)) if vals else None
    out["capped"] = sum(r["capped"] for r in rows)
    out["ratio"] = out["1a20"] / out["1b20"]
    out["frac"] = out["gap20"] / out["gap200"] if out["gap200"] else float("nan")
    out["x/trial"] = (out["gap200"] - out["gap20"]) / 180
    out["mean a"] = np.mean([r["mean a"] for r in rows], axis=0)
    out["mean b"] = np.mean([r["mean b"] for r in rows], axis=0)
    gap = np.cumsum(out["mean a"] - out["mean b"])
    formed = np.nonzero(gap >= 0.95 * gap[-1])[0] if gap[-1] > 0 else []
    out["gap95"] = int(formed[0]) + 1 if len(formed) else None
    return out


COLUMNS = [
    ("1a20", "{:8,.0f}"),
    ("1b20", "{:8,.0f}"),
    ("ratio", "{:6.2f}"),
    ("gap20", "{:8,.0f}"),
    ("gap200", "{:8,.0f}"),
    ("gap400", "{:8,.0f}"),
    ("frac", "{:6.2f}"),
    ("x/trial", "{:7.0f}"),
    ("gap95", "{:6d}"),
    ("set a", "{:6.0f}"),
    ("set b", "{:6.0f}"),
    ("capped", "{:6d}"),
]
WIDTHS = {"1a20": 8, "1b20": 8, "gap20": 8, "gap200": 8, "gap400": 8, "x/trial": 7}


def fmt_row(name: str, row: dict[str, Any], name_width: int) -> str:
    cells = []
    for key, f in COLUMNS:
        w = WIDTHS.get(key, 6)
        v = row.get(key)
        cells.append(" " * (w - 1) + "-" if v is None else f.format(v))
    return f"{name:{name_width}} " + " ".join(cells)


GREEDY_AFTER = (1, 5, 20, 50, 100, 200)
GREEDY_SETTINGS = (
    "anywhere, no cap (paper's text)",
    "Q-learning",
    "shape world",
    "Q, shape world (closest match)",
)


def greedy_table(names: list[str], seed_list: list[int], runs: int, jobs: int) -> None:
    """After t trials: the share of cells outside room 4 whose greedy path reaches it."""
    print("cells whose greedy (epsilon = 0) path reaches room 4 after t trials, mean over runs")
    print(f"{'setting':40} {'':3}" + "".join(f"{f't={t}':>8}" for t in GREEDY_AFTER))
    with tempfile.TemporaryDirectory() as tmp:
        for i, name in enumerate(names):
            share: dict[str, list[float]] = {"1a": [], "1b": []}
            for t in GREEDY_AFTER:
                got: dict[str, list[float]] = {"1a": [], "1b": []}
                for seed in seed_list:
                    folder = Path(tmp) / f"g{i}-{t}-{seed}"
                    result = experiment(SETTINGS[name], folder, seed, runs, t, jobs)
                    for c in got:
                        got[c].extend(g.reached / g.states for g in result.greedy(c))
                for c in got:
                    share[c].append(float(np.mean(got[c])))
            for c, label in (("1a", name), ("1b", "")):
                cells = "".join(f"{100 * v:7.0f}%" for v in share[c])
                print(f"{label:40} {c:3}{cells}")
            sys.stdout.flush()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-4", help="e.g. 0-4 or 0,3 (default 0-4)")
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--trials", type=int, default=400)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument(
        "--only",
        action="append",
        metavar="PREFIX",
        help="run the settings whose names start with PREFIX (repeatable; names hold commas)",
    )
    ap.add_argument(
        "--sweep",
        choices=sorted(SWEEP_LEARNERS),
        help="instead of the settings: the 150 worlds of 30 x 21 with this learner, "
        "closest to the paper first",
    )
    ap.add_argument(
        "--greedy",
        action="store_true",
        help="instead: how much of the world each learner's greedy policy covers after "
        f"{', '.join(map(str, GREEDY_AFTER))} trials (settings: --only, default a few)",
    )
    ap.add_argument("--list", action="store_true", help="list the settings and exit")
    ap.add_argument("--curves", help="write mean trial lengths per setting to this .npz")
    args = ap.parse_args(argv)
    shipped = ROOT / "rltops" / "envs" / "layouts" / "five_rooms_shape.txt"
    if shipped.is_file() and shipped.read_text(encoding="utf-8") != SHAPE:
        print(f"warning: {shipped} is not SHAPE any more", file=sys.stderr)
    table = sweep_settings(args.sweep) if args.sweep else SETTINGS
    if args.greedy:
        names = list(GREEDY_SETTINGS)
        if args.only:
            names = [n for n in SETTINGS if any(n.startswith(w) for w in args.only)]
        greedy_table(names, seeds(args.seeds), args.runs, args.jobs)
        return 0
    if args.list:
        print("\n".join(table))
        return 0
    chosen = list(table)
    if args.only:
        chosen = [n for n in table if any(n.startswith(w) for w in args.only)]
    width = max(len(n) for n in [*chosen, "paper (section 5.1)"])
    head = [f"{k:>{WIDTHS.get(k, 6)}}" for k, _ in COLUMNS]
    print(f"{'setting':{width}} " + " ".join(head) + "   dist")
    print(fmt_row("paper (section 5.1)", {**PAPER, "gap400": None, "capped": None}, width))
    curves: dict[str, np.ndarray] = {}
    done: list[tuple[str, dict[str, Any]]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, name in enumerate(chosen):
            rows = [
                run_setting(
                    table[name], Path(tmp) / f"s{i}-{seed}", seed, args.runs, args.trials, args.jobs
                )
                for seed in seeds(args.seeds)
            ]
            row = combine(rows)
            curves[f"{name}|a"], curves[f"{name}|b"] = row["mean a"], row["mean b"]
            done.append((name, row))
            if not args.sweep:
                print(fmt_row(name, row, width) + f" {distance(row):6.2f}")
                sys.stdout.flush()
    if args.sweep:
        for name, row in sorted(done, key=lambda nr: distance(nr[1])):
            print(fmt_row(name, row, width) + f" {distance(row):6.2f}")
        fracs = np.array([r["frac"] for _, r in done if r["gap20"] > 0 and r["gap200"] > 0])
        print(
            f"share formed by trial 20 (worlds with a positive gap, {fracs.size}): "
            f"min {fracs.min():.2f}, median {np.median(fracs):.2f}, max {fracs.max():.2f}; "
            f"below 0.5 in {int((fracs < 0.5).sum())}"
        )
    if args.curves:
        np.savez(args.curves, **curves)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
