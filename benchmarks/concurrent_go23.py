"""The paper's claim that with concurrent learning `go23` is "almost completely optimised before
it was even run", checked directly on the five-room world.

For each seed: 400 trials for goal room4 with concurrent learning (the first phase of the paper's
configuration 3), then, before any room-3 trial, the greedy (ε = 0) path from every room-2 cell
to room 3 (that is `go23`, never executed) and to room 4 (`go24`, the behaviour that was run).
Prints per TOP the seeds whose every room-2 cell arrives within 3 × its BFS distance, the failing
cells per seed, and the greedy/BFS length ratio over the cells that arrive::

    .venv/bin/python benchmarks/concurrent_go23.py [--seeds 20] [--trials 400]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rltops  # noqa: E402
from rltops.envs import make_environment  # noqa: E402
from rltops.exec import ExecutorConfig, PlanExecutor  # noqa: E402
from rltops.learning import QLibrary  # noqa: E402


def room2_greedy(executor: PlanExecutor, env: object, room: int) -> tuple[int, float]:
    """Failing room-2 cells (no arrival within 3 × BFS) and the length ratio of the others."""
    dist = env.distances_to_room(room)  # type: ignore[attr-defined]
    length = optimal = fail = 0
    for s in env.states_in_room(2):  # type: ignore[attr-defined]
        path = executor.greedy_path(s)
        if path.reached and path.length <= 3 * dist[s]:
            length += path.length
            optimal += dist[s]
        else:
            fail += 1
    return fail, length / optimal


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--trials", type=int, default=400)
    args = ap.parse_args(argv)
    domain = rltops.load(str(ROOT / "domains" / "five_rooms.tops"))
    rows: dict[str, list[tuple[int, float]]] = {"go23 (never run)": [], "go24 (run)": []}
    for seed in range(args.seeds):
        env = make_environment(domain)
        library = QLibrary()
        rng = np.random.default_rng(seed)
        learner = PlanExecutor(
            domain, "room4", env, ExecutorConfig(concurrent=True), library=library, rng=rng
        )
        for _ in range(args.trials):
            learner.trial()
        room3 = PlanExecutor(domain, "room3", env, ExecutorConfig(), library=library, rng=seed)
        rows["go23 (never run)"].append(room2_greedy(room3, env, 3))
        rows["go24 (run)"].append(room2_greedy(learner, env, 4))
    print(f"{args.seeds} seeds × {args.trials} trials of room4 with concurrent learning")
    for name, results in rows.items():
        fails = [f for f, _ in results]
        ratios = [r for _, r in results]
        print(
            f"{name:17} all room-2 cells within 3x: {sum(f == 0 for f in fails)}/{len(fails)} seeds; "
            f"failing cells {fails}; greedy/BFS mean {np.mean(ratios):.3f} "
            f"(median {np.median(ratios):.3f}, {min(ratios):.3f}-{max(ratios):.3f})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
