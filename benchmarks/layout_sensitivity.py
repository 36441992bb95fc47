"""How much the first-20-trial ratio monolithic / RL-TOPs depends on the lost Figure 2.

The paper's five-room world is lost; ours is a stand-in (docs/environments.md).
This script builds plausible variants of it — doors moved along their walls,
doors two cells wide, a wider or narrower middle band — and runs configurations
(1a) and (1b) of the `paper` experiment on each: 20 runs × 400 trials, the
default learner, seed 0.  It prints, per layout, the first-20-trial steps of
both, their ratio with its 95 % interval, and the cumulative steps at trial 400::

    .venv/bin/python benchmarks/layout_sensitivity.py [--runs 20] [--trials 400] [--jobs 2]

The paper reports 25,372 against 11,253 (a ratio of 2.25).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

from graph1_shape import layout  # noqa: E402  (the stand-in's shape, doors and band as parameters)

from rltops.studies.experiment import parse_experiment, run_experiment  # noqa: E402

VARIANTS: dict[str, dict[str, object]] = {
    "stand-in (doors x=7, 22)": {},
    "doors at the outer walls (x=1, 28)": {"doors_top": (1, 28), "doors_bottom": (1, 28)},
    "doors by the centre wall (x=13, 15)": {"doors_top": (13, 15), "doors_bottom": (13, 15)},
    "top doors outer, bottom doors centre": {"doors_top": (1, 28), "doors_bottom": (13, 15)},
    "doors two cells wide": {"door_width": 2},
    "narrow band (3 rows)": {"band": (8, 12)},
    "wide band (7 rows)": {"band": (6, 14)},
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--trials", type=int, default=400)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    domain_text = (ROOT / "domains" / "five_rooms.tops").read_text(encoding="utf-8")
    print(f"{'layout':38} {'1a first 20':>12} {'1b first 20':>12} {'ratio (95 % CI)':>20}", end="")
    print(f" {'1a @end':>9} {'1b @end':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, kw) in enumerate(VARIANTS.items()):
            folder = Path(tmp) / f"v{i}"
            folder.mkdir()
            (folder / "rooms.txt").write_text(layout(**kw), encoding="utf-8")  # type: ignore[arg-type]
            text = domain_text.replace('layout = "five_rooms"', 'layout = "rooms.txt"')
            (folder / "rooms.tops").write_text(text, encoding="utf-8")
            spec = parse_experiment(
                f'name = "layout"\ndomain = "rooms.tops"\nruns = {args.runs}\n'
                f"trials = {args.trials}\nseed = {args.seed}\n"
                '[[configs]]\nname = "1a"\nphases = [{ goal = "room4", monolithic = true }]\n'
                '[[configs]]\nname = "1b"\nphases = [{ goal = "room4" }]\n'
                '[paper]\nratio_configs = ["1a", "1b"]\n',
                str(folder / "layout.toml"),
            )
            result = run_experiment(
                spec, folder / "out", jobs=args.jobs, progress=False, plot=False
            )
            a, b = result.recorded_steps("1a"), result.recorded_steps("1b")
            fa, fb = a[:, :20].sum(axis=1).mean(), b[:, :20].sum(axis=1).mean()
            summary = json.loads((folder / "out" / "summary.json").read_text(encoding="utf-8"))
            r = summary["first_20_ratio"]
            lo, hi = r["ci95"]
            ci = f"{r['ratio']:.2f} ({lo:.2f}-{hi:.2f})"
            print(f"{name:38} {fa:12,.0f} {fb:12,.0f} {ci:>20}", end="")
            print(f" {a.sum(axis=1).mean():9,.0f} {b.sum(axis=1).mean():9,.0f}")
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
