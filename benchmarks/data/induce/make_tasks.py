"""Writes the tasks of the benchmark's own domains (benchmarks/induce.py): run once, seeded."""

from __future__ import annotations

import random
from pathlib import Path

HERE = Path(__file__).resolve().parent


def ferry(k: int, rng: random.Random) -> str:
    locs, cars = [f"l{i}" for i in range(2 + k)], [f"c{i}" for i in range(1 + k)]
    start = [f"(at {c} {rng.choice(locs)})" for c in cars]
    goal = [f"(at {c} {rng.choice(locs)})" for c in cars]
    return (
        f"(define (problem ferry-{k}) (:domain ferry)\n  (:objects {' '.join(locs)} - location "
        f"{' '.join(cars)} - car)\n  (:init (at-ferry l0) (empty-ferry) {' '.join(start)})\n"
        f"  (:goal (and {' '.join(goal)})))\n"
    )


def hanoi(k: int, rng: random.Random) -> str:
    discs = [f"d{i}" for i in range(1, 2 + k)]  # d1 smallest
    pegs = ["p1", "p2", "p3"]
    smaller = [f"(smaller {p} {d})" for p in pegs for d in discs]
    smaller += [f"(smaller {b} {a})" for i, a in enumerate(discs) for b in discs[i + 1 :]]
    tower = [f"(on {a} {b})" for a, b in zip(discs, [*discs[1:], "p1"], strict=True)]
    goal = [f"(on {a} {b})" for a, b in zip(discs, [*discs[1:], "p3"], strict=True)]
    return (
        f"(define (problem hanoi-{k}) (:domain hanoi)\n  (:objects {' '.join(pegs + discs)})\n"
        f"  (:init {' '.join(smaller)}\n    (clear d1) (clear p2) (clear p3) {' '.join(tower)})\n"
        f"  (:goal (and {' '.join(goal)})))\n"
    )


def grid(k: int, rng: random.Random) -> str:
    w, h = 2 + k // 3, 2 + (k + 1) // 3
    cells = [f"c{x}-{y}" for x in range(w) for y in range(h)]
    links = []
    for x in range(w):
        for y in range(h):
            for dx, dy in ((1, 0), (0, 1), (-1, 0), (0, -1)):
                if 0 <= x + dx < w and 0 <= y + dy < h:
                    links.append(f"(connected c{x}-{y} c{x + dx}-{y + dy})")
    start = rng.choice(cells)
    return (
        f"(define (problem grid-visit-{k}) (:domain grid-visit)\n  (:objects {' '.join(cells)} "
        f"- place)\n  (:init (at-robot {start}) (visited {start})\n    {' '.join(links)})\n"
        f"  (:goal (and {' '.join(f'(visited {c})' for c in cells)})))\n"
    )


def miconic(k: int, rng: random.Random) -> str:
    floors, people = [f"f{i}" for i in range(3 + k)], [f"p{i}" for i in range(1 + k)]
    above = [f"(above {a} {b})" for i, a in enumerate(floors) for b in floors[i + 1 :]]
    trips = []
    for p in people:
        o, d = rng.sample(floors, 2)
        trips.append(f"(origin {p} {o}) (destin {p} {d})")
    return (
        f"(define (problem miconic-{k}) (:domain miconic)\n  (:objects {' '.join(floors)} - floor "
        f"{' '.join(people)} - passenger)\n  (:init (lift-at f0) {' '.join(above)}\n"
        f"    {' '.join(trips)})\n  (:goal (and {' '.join(f'(served {p})' for p in people)})))\n"
    )


if __name__ == "__main__":
    for name, make in (
        ("ferry", ferry),
        ("hanoi", hanoi),
        ("grid-visit", grid),
        ("miconic", miconic),
    ):
        rng = random.Random(f"induce-{name}")
        for k in range(1, 7):
            (HERE / name / f"task{k:02d}.pddl").write_text(make(k, rng), encoding="utf-8")
