"""Taxi measured the way hierarchical RL reports it: Taxi's own reward per episode, 128-step cap.

Dietterich's MAXQ experiments (and the HAMQ and flat-Q curves beside them)
plot the mean reward per episode of Taxi's own scheme — −1 a step, +20 for a
delivery, −10 for an illegal pick-up or drop-off — against episodes, with
episodes cut at 128 steps, on deterministic and on stochastic ("rainy": the
intended move with probability 0.8, each sideways one 0.1) Taxi.  rltops
learns from the RL-TOPs schema only (the monolithic learner: +1 on delivery),
never from that reward; this script only *measures* it, per episode, on
Gymnasium's Taxi-v4 stepped (``is_rainy`` makes it stochastic, so there is no
table to run on)::

    .venv/bin/python benchmarks/taxi_maxq.py [--runs 10] [--episodes 16384] [--csv FILE]
        [--jobs 2] [--world rainy|deterministic|both] [--only TEXT] [--set KEY=VALUE]
        [--baseline] [--eval-episodes 100] [--out out/taxi_maxq]

For each configuration, world and run it records Taxi's return of every learning
(on-line, exploration included) episode, and at every checkpoint 1, 2, 4, …,
2^k episodes the **greedy** policy's (ε = 0, ties at random) mean return over
``--eval-episodes`` fixed evaluation episodes (seeded the same at every
checkpoint and in every run), and its exact expected return (finite-horizon
policy evaluation over Taxi's transition table ``P``, averaged over Taxi's 300
starts).  Beside them it prints the **optimum**: the exact optimal expected
return per episode under the 128-step cap (finite-horizon value iteration over
``P``, averaged over the start distribution), and the published HAMQ-INT and
MAXQ-Q curves (stochastic Taxi, aijunbai/maxq-op).

``--csv FILE`` writes one row per configuration and checkpoint:
``config, episodes, online_mean, online_half_width, greedy_mean, optimum,
greedy_exact, world, runs``; ``online_mean`` at checkpoint *n* is the mean over
runs of each run's mean return over episodes *n*/2 + 1 … *n* (episode 1 alone
at *n* = 1), ``online_half_width`` its 95 % half-width over runs (normal
approximation).  Each finished run is kept under ``--out``/runs (atomically),
so an interrupted measurement resumes where it stopped, and a shorter
``--runs`` summarises the runs already kept.  Also writes ``summary.md``,
``curves.md`` and ``reward.png`` under ``--out``.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import math
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rltops  # noqa: E402
from rltops.envs import make_environment  # noqa: E402
from rltops.exec import ExecutorConfig, PlanExecutor  # noqa: E402
from rltops.fileio import atomic_write_bytes, atomic_write_text  # noqa: E402

HORIZON = 128
GOTO = "    post taxi_at(s)\n"
CELL = "    sees taxi_row, taxi_col\n"

SCHEDULE: dict[str, Any] = {
    "epsilon_schedule": "exponential",
    "epsilon_per": "episode",
    "epsilon_span": 80.0,
    "initial_q": 0.7,
    "known_after": 1,
    "explore_beta": 0.03,
    "beta_schedule": "polynomial",
    "beta": 0.002,
    "count_bonus": 0.1,
    "certain_beta": 0.5,
}
"""The exploration schedule the best configuration and flat Q-learning share (tuned by
measurement on seeds 99 and 7: docs/exploration.md): the behaviour acts on exploration values
that start at 0.7 (``known_after``) and move at max(0.03, n^−¾) — at max(0.5, n^−¾) while a
pair's transitions have all been one (``certain_beta``) — plus a bonus 0.1/√(1 + n) that
retries a pair learnt from a few times early; greedy evaluation on Q from 0 at
max(0.002, n^−¾) — fast, noisy exploration values keep retrying close choices, which the slow
Q averages."""

BEST = "RL-TOPs, Q-learning, goto sees the taxi's cell, concurrent"
FLAT = "flat Q-learning (monolithic)"
CONFIGS: dict[str, tuple[str, ExecutorConfig]] = {
    BEST: ("goto", ExecutorConfig(concurrent=True, learner="q")),
    FLAT: ("plain", ExecutorConfig(monolithic=True, learner="q")),
}
BASELINES: dict[str, tuple[str, ExecutorConfig]] = {
    "RL-TOPs, C-Trace, goto sees the taxi's cell, concurrent": (
        "goto",
        ExecutorConfig(concurrent=True),
    ),
    "RL-TOPs, C-Trace, goto sees the taxi's cell": ("goto", ExecutorConfig()),
}
"""Today's defaults (constant ε = 0.1): ``--baseline`` adds them, unscheduled."""

PUBLISHED: dict[str, dict[int, float]] = {
    "HAMQ-INT": {256: -73.4, 1024: -15.4, 2048: 0.1, 4096: 2.4, 16384: 2.5, 65536: 3.1},
    "MAXQ-Q": {256: -118.2, 1024: -46.6, 2048: -15.6, 4096: -6.8, 16384: 1.5, 65536: 2.1},
    "MaxQ-OP": {256: 4.0, 1024: 4.3, 2048: 4.2, 4096: 4.2, 16384: 4.5, 65536: 4.1},
}
"""Stochastic Taxi, on-line reward per episode at 2^k episodes, 200 runs (aijunbai/maxq-op)."""


# -- Taxi's transition table: the optimum and a policy's exact value --------------------------


def taxi_table(rainy: bool) -> tuple[np.ndarray, ...]:
    """Taxi-v4's ``P`` flattened: (state·A + action, probability, successor, reward, done) per
    outcome, and the start distribution."""
    import gymnasium as gym

    env = gym.make("Taxi-v4", is_rainy=rainy)
    unwrapped: Any = env.unwrapped
    rows: list[tuple[int, float, int, float, bool]] = []
    n_a = unwrapped.action_space.n
    for s, actions in unwrapped.P.items():
        for a, outcomes in actions.items():
            rows.extend((s * n_a + a, p, s2, r, d) for p, s2, r, d in outcomes)
    sa, p, s2, r, done = (np.asarray(c) for c in zip(*rows, strict=True))
    start = np.asarray(unwrapped.initial_state_distrib, dtype=np.float64)
    env.close()
    return sa, p.astype(np.float64), s2, r.astype(np.float64), done.astype(bool), start


def value_iteration(
    table: tuple[np.ndarray, ...], horizon: int = HORIZON
) -> tuple[np.ndarray, np.ndarray]:
    """Finite-horizon value iteration over ``table`` (V₀ = 0, Vₜ(s) = maxₐ Σ p (r + [not done]
    Vₜ₋₁(s′))): the values ``V_horizon`` and the last step's Q, states × actions."""
    sa, p, s2, r, done, start = table
    n_s = len(start)
    n_a = (int(sa.max()) + 1) // n_s
    v = np.zeros(n_s)
    q = np.zeros((n_s, n_a))
    for _ in range(horizon):
        q = np.bincount(sa, weights=p * (r + np.where(done, 0.0, v[s2])), minlength=n_s * n_a)
        q = q.reshape(n_s, n_a)
        v = q.max(axis=1)
    return v, q


def optimum(table: tuple[np.ndarray, ...], horizon: int = HORIZON) -> float:
    """The optimal expected return per episode within ``horizon`` steps, averaged over the
    starts (:func:`value_iteration`)."""
    v, _q = value_iteration(table, horizon)
    return float(table[-1] @ v)


def policy_value(
    table: tuple[np.ndarray, ...], policy: np.ndarray, horizon: int = HORIZON
) -> float:
    """The exact expected return per episode of the stochastic ``policy`` (``policy[s, a]``: the
    chance of ``a`` in ``s``) within ``horizon`` steps, averaged over the starts."""
    sa, p, s2, r, done, start = table
    n_s = len(start)
    n_a = policy.shape[1]
    weight = p * policy.reshape(-1)[sa]
    states = sa // n_a
    v = np.zeros(n_s)
    for _ in range(horizon):
        v = np.bincount(states, weights=weight * (r + np.where(done, 0.0, v[s2])), minlength=n_s)
    return float(start @ v)


LANDMARKS = ((0, 0), (0, 4), (4, 0), (4, 3))
"""Taxi's R, G, Y, B cells (row, column)."""


def decomposition_optimum(table: tuple[np.ndarray, ...], rainy: bool, gamma: float = 0.9) -> float:
    """The exact expected return of the RL-TOPs plan with every TOP optimal for its own schema:
    ``goto(l)`` maximising E[γ^T] of reaching ``l`` (value iteration over the taxi's 25 cells,
    the moves' outcomes read from ``P``), pick-up and drop-off where the tree runs them.  What
    the decomposition and its discount cost against the optimum, learning apart."""
    import gymnasium as gym

    env: Any = gym.make("Taxi-v4", is_rainy=rainy).unwrapped
    moves: list[list[list[tuple[float, int]]]] = []
    for cell in range(25):
        s = env.encode(cell // 5, cell % 5, 0, 1)
        moves.append(
            [[(p, 5 * env.decode(s2)[0] + env.decode(s2)[1]) for p, s2, _r, _d in env.P[s][a]]
             for a in range(6)]
        )  # fmt: skip
    values = []
    for row, col in LANDMARKS:
        goal, v = 5 * row + col, np.zeros(25)
        for _ in range(1000):
            q = np.array(
                [[sum(p * (1.0 if c2 == goal else gamma * v[c2]) for p, c2 in moves[c][a])
                  for a in range(6)] for c in range(25)]
            )  # fmt: skip
            v = q.max(axis=1)
        values.append(q)
    policy = np.zeros((500, 6))
    for s in range(500):
        row, col, passenger, destination = env.decode(s)
        target = passenger if passenger < 4 else destination
        if (row, col) == LANDMARKS[target]:
            policy[s, 4 if passenger < 4 else 5] = 1.0
        else:
            q = values[target][5 * row + col]
            best = np.flatnonzero(q == q.max())
            policy[s, best] = 1.0 / len(best)
    return policy_value(table, policy)


def optimal_on_evaluation(rainy: bool, episodes: int, seed: int) -> float:
    """The optimal (stationary, value-iteration) policy's mean return over the very evaluation
    episodes the greedy curves use (same seeded starts and rain): their yardstick, since a
    fixed set of episodes has a mean of its own."""
    _v, q = value_iteration(taxi_table(rainy))
    best = q.argmax(axis=1)
    domain = rltops.loads(domain_text("plain", rainy), name=str(ROOT / "domains" / "taxi.tops"))
    env: Any = make_environment(domain)
    goal = domain.goals[0].condition
    total = 0.0
    for j in range(episodes):
        obs = env.reset(np.random.default_rng([seed, j]), avoid=goal)
        while not env.episode_over:
            obs = env.step(int(best[env.state_index(obs)]))
        total += env.episode_return
    return total / max(episodes, 1)


# -- one run ----------------------------------------------------------------------------------


def domain_text(variant: str, rainy: bool) -> str:
    """The shipped domain, stepped, 128-step episodes, rainy or not, with or without `sees`."""
    text = (ROOT / "domains" / "taxi.tops").read_text(encoding="utf-8")
    world = "is_rainy = true" if rainy else "is_rainy = false"
    text = text.replace("tabular = true", f"{world}, max_episode_steps = {HORIZON}")
    if variant == "goto":
        assert GOTO in text
        text = text.replace(GOTO, GOTO + CELL, 1)
    return text


def checkpoints(episodes: int) -> list[int]:
    """1, 2, 4, …, 2^k ≤ ``episodes``, and ``episodes`` itself."""
    out = [2**k for k in range(episodes.bit_length()) if 2**k <= episodes]
    return out if out[-1] == episodes else [*out, episodes]


def greedy_policy(ex: PlanExecutor, n_states: int, n_actions: int = 6) -> np.ndarray:
    """The executor's greedy policy in every Taxi state: its greedy actions, ties uniformly (as
    the loop breaks them); where no TOP acts (the goal), any action (Taxi ends there)."""
    policy = np.zeros((n_states, n_actions))
    for s in range(n_states):
        choice = ex.greedy_actions(s)
        actions = (0,) if choice is None else choice[1]
        policy[s, list(actions)] = 1.0 / len(actions)
    return policy


def one_run(task: tuple[str, str, dict[str, Any], bool, int, int, int, int]) -> dict[str, Any]:
    """One run: Taxi's return of every learning episode, and at each checkpoint the greedy
    policy's mean return over the fixed evaluation episodes and its exact expected return."""
    variant, _name, overrides, rainy, episodes, seed, eval_episodes, eval_seed = task
    base = CONFIGS.get(_name) or BASELINES[_name]
    cfg = replace(base[1], **overrides)
    domain = rltops.loads(domain_text(variant, rainy), name=str(ROOT / "domains" / "taxi.tops"))
    env = make_environment(domain)
    ex = PlanExecutor(domain, "delivered", env, cfg, rng=seed)
    table = taxi_table(rainy)
    goal = ex.goal.condition
    marks = checkpoints(episodes)
    returns = np.zeros(episodes)
    steps = np.zeros(episodes, dtype=np.int64)
    delivered = np.zeros(episodes, dtype=bool)
    greedy = np.zeros(len(marks))
    exact = np.zeros(len(marks))
    t0 = time.perf_counter()
    done = 0
    for i, mark in enumerate(marks):
        for e in range(done, mark):
            rec = ex.trial()
            returns[e] = env.episode_return  # type: ignore[attr-defined]
            steps[e] = rec.steps
            delivered[e] = not rec.capped
        done = mark
        total = 0.0
        for j in range(eval_episodes):
            obs = env.reset(np.random.default_rng([eval_seed, j]), avoid=goal)
            ex.greedy_episode(obs, max_steps=HORIZON, ties="random")
            total += env.episode_return  # type: ignore[attr-defined]
        greedy[i] = total / max(eval_episodes, 1)
        exact[i] = policy_value(table, greedy_policy(ex, len(table[-1])))
    return {
        "returns": returns,
        "steps": steps,
        "delivered": delivered,
        "greedy": greedy,
        "exact": exact,
        "wall": np.asarray(time.perf_counter() - t0),
    }


# -- many runs, kept as they finish ------------------------------------------------------------


def run_key(name: str, overrides: dict[str, Any], rainy: bool, episodes: int, eval_n: int) -> str:
    """A short digest naming the runs of one configuration (kept runs of another are not mixed)."""
    text = repr((name, sorted(overrides.items()), rainy, episodes, eval_n, HORIZON))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def run_paths(
    args: argparse.Namespace, name: str, overrides: dict[str, Any], rainy: bool
) -> list[Path]:
    """Where each run of one configuration is kept (runs of another are never mixed in)."""
    key = run_key(name, overrides, rainy, args.episodes, args.eval_episodes)
    folder = Path(args.out) / "runs"
    return [folder / f"{key}-{r}.npz" for r in range(args.runs)]


def compute(args: argparse.Namespace, jobs: list[tuple[str, dict[str, Any], bool]]) -> None:
    """Every run not kept yet, of every configuration, interleaved (run 0 of each, then run 1,
    …, so an interrupted measurement has about as many runs of each), in ``--jobs`` processes;
    each kept atomically as it finishes."""
    seeds = [
        int(s.generate_state(1)[0]) for s in np.random.SeedSequence(args.seed).spawn(args.runs)
    ]
    todo: list[tuple[Path, tuple[Any, ...]]] = []
    for r in range(args.runs):
        for name, overrides, rainy in jobs:
            path = run_paths(args, name, overrides, rainy)[r]
            if not path.exists():
                variant = (CONFIGS.get(name) or BASELINES[name])[0]
                task = (variant, name, overrides, rainy, args.episodes, seeds[r],
                        args.eval_episodes, args.seed)  # fmt: skip
                todo.append((path, task))
    if not todo:
        return
    (Path(args.out) / "runs").mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = {pool.submit(one_run, task): path for path, task in todo}
        for future in as_completed(futures):
            buf = io.BytesIO()
            np.savez(buf, **future.result())
            atomic_write_bytes(futures[future], buf.getvalue())


def measure(
    args: argparse.Namespace, name: str, overrides: dict[str, Any], rainy: bool
) -> dict[str, np.ndarray] | None:
    """The kept runs of one configuration, the first ``--runs`` (fewer with ``--summarize``:
    as many as are kept in a row from run 0); None if none is."""
    runs = []
    for p in run_paths(args, name, overrides, rainy):
        if not p.exists():
            break
        with np.load(p, allow_pickle=False) as data:
            runs.append({k: data[k] for k in data.files})
    if not runs:
        return None
    return {k: np.stack([run[k] for run in runs]) for k in runs[0]}


def half_width(x: np.ndarray) -> float:
    """The 95 % half-width of the mean of ``x`` over runs (normal approximation)."""
    return 1.96 * float(x.std(ddof=1)) / math.sqrt(len(x)) if len(x) > 1 else 0.0


def online(returns: np.ndarray, mark: int) -> np.ndarray:
    """Each run's mean return over episodes mark/2 + 1 … mark (episode 1 at mark 1)."""
    return returns[:, mark // 2 : mark].mean(axis=1) if mark > 1 else returns[:, 0]


def parse_overrides(pairs: Sequence[str]) -> dict[str, Any]:
    """``--set KEY=VALUE`` pairs as ExecutorConfig fields (numbers as numbers)."""
    out: dict[str, Any] = {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        try:
            out[key] = float(value) if "." in value or "e" in value else int(value)
        except ValueError:
            out[key] = {"true": True, "false": False}.get(value, value)
    return out


def main() -> None:
    """Measure, print the tables beside the optimum and the published curves, write the CSV."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--episodes", type=int, default=16384)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--eval-episodes", type=int, default=100)
    ap.add_argument("--world", choices=("rainy", "deterministic", "both"), default="rainy")
    ap.add_argument("--csv", help="write one row per configuration and checkpoint here")
    ap.add_argument("--out", default=str(ROOT / "out" / "taxi_maxq"))
    ap.add_argument("--only", action="append", help="configurations containing this text")
    ap.add_argument("--set", action="append", default=[], help="schedule KEY=VALUE (all rows)")
    ap.add_argument("--baseline", action="store_true", help="add today's constant-ε rows")
    ap.add_argument("--summarize", action="store_true", help="only summarise the runs kept")
    args = ap.parse_args()
    schedule = {**SCHEDULE, **parse_overrides(args.set)}
    worlds = {"rainy": (True,), "deterministic": (False,), "both": (False, True)}[args.world]
    rows = [
        "config,episodes,online_mean,online_half_width,greedy_mean,optimum,greedy_exact,world,runs"
    ]
    summary = [
        "| configuration | world | schedule | reward/episode, 1–100 | 1–512 | last 100 | "
        "greedy (exact), end | optimum | delivered | steps | wall/run |",
        "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    curves: dict[str, np.ndarray] = {}
    marks = checkpoints(args.episodes)
    tables: list[str] = []
    jobs = [(n, schedule) for n in CONFIGS]
    if args.baseline:
        jobs += [(n, {}) for n in BASELINES]
    chosen = [(n, o) for n, o in jobs if not args.only or any(x in n for x in args.only)]
    if not args.summarize:
        compute(args, [(n, o, rainy) for rainy in worlds for n, o in chosen])
    for rainy in worlds:
        world = "rainy" if rainy else "deterministic"
        best = optimum(taxi_table(rainy))
        plan = decomposition_optimum(taxi_table(rainy), rainy)
        print(f"optimum, {world} Taxi, {HORIZON}-step cap: {best:.4f} per episode", flush=True)
        print(f"the plan with every TOP optimal for its schema (γ = 0.9): {plan:.4f}", flush=True)
        fixed = optimal_on_evaluation(rainy, args.eval_episodes, args.seed)
        print(f"the optimal policy over the {args.eval_episodes} evaluation episodes: {fixed:.4f}")
        head = ["| episodes |", "| ---: |"]
        cols: list[list[str]] = [[f"| {m:,} |"] for m in marks]
        for name, overrides in chosen:
            label = name + (", scheduled" if overrides else ", constant ε")
            res = measure(args, name, overrides, rainy)
            if res is None:
                continue
            ret = res["returns"]
            curves[f"{label}, {world}"] = ret.mean(axis=0)
            head[0] += f" {label}: on-line | greedy | exact |"
            head[1] += " ---: | ---: | ---: |"
            for i, m in enumerate(marks):
                per_run = online(ret, m)
                g, x = res["greedy"][:, i].mean(), res["exact"][:, i].mean()
                rows.append(
                    f'"{label}",{m},{per_run.mean():.4f},{half_width(per_run):.4f},'
                    f"{g:.4f},{best:.4f},{x:.4f},{world},{len(ret)}"
                )
                cols[i][0] += (
                    f" {per_run.mean():.2f} ± {half_width(per_run):.2f} | {g:.2f} | {x:.2f} |"
                )

            def band(x: np.ndarray) -> str:
                per_run = x.mean(axis=1)
                return f"{per_run.mean():.2f} ± {half_width(per_run):.2f}"

            deliv = res["delivered"]
            summary.append(
                f"| {label} | {world} | {'; '.join(f'{k}={v}' for k, v in overrides.items()) or '—'} | "
                f"{band(ret[:, :100])} | {band(ret[:, :512])} | {band(ret[:, -100:])} | "
                f"{res['exact'][:, -1].mean():.2f} | {best:.2f} | {100 * deliv.mean():.1f} % | "
                f"{res['steps'].sum(axis=1).mean():,.0f} | {res['wall'].mean():.0f} s |"
            )
            print(summary[-1], flush=True)
        head[0] += " HAMQ-INT | MAXQ-Q | optimum |"
        head[1] += " ---: | ---: | ---: |"
        for i, m in enumerate(marks):
            pub = [PUBLISHED[k].get(m) for k in ("HAMQ-INT", "MAXQ-Q")]
            cols[i][0] += "".join(f" {v:+.1f} |" if v is not None else " — |" for v in pub)
            cols[i][0] += f" {best:.2f} |"
        tables.append(
            f"{world} Taxi, runs as in the CSV, seed {args.seed}:\n\n"
            + "\n".join(head + [c[0] for c in cols])
        )
        print("\n" + tables[-1] + "\n", flush=True)
    out = Path(args.out)
    atomic_write_text(out / "summary.md", "\n".join(summary) + "\n")
    atomic_write_text(out / "curves.md", "\n\n".join(tables) + "\n")
    if args.csv:
        atomic_write_text(args.csv, "\n".join(rows) + "\n")
    plot(curves, marks, out)


def plot(curves: dict[str, np.ndarray], marks: list[int], out: Path) -> None:
    """reward.png: each configuration's mean reward per episode (a moving mean) against
    episode, on a log axis, with the published curves' points."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(9, 5))
    for key, curve in curves.items():
        width = 32 if len(curve) >= 64 else 1
        smooth = np.convolve(curve, np.ones(width) / width, mode="valid")
        ax.plot(np.arange(width, len(curve) + 1), smooth, label=key, lw=1)
    for name, points in PUBLISHED.items():
        xs = [x for x in points if x <= marks[-1]]
        ax.plot(xs, [points[x] for x in xs], "o--", label=f"{name} (published)", ms=4)
    ax.set_xscale("log", base=2)
    ax.set_ylim(-150, 12)
    ax.set_xlabel("episode")
    ax.set_ylabel("Taxi's reward per episode (32-episode mean)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "reward.png", dpi=110)


if __name__ == "__main__":
    main()
