"""Gymnasium's Taxi through ``domains/taxi.tops``: labels, plan, and a reduced learning run."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import pytest

pytest.importorskip("gymnasium")

import gymnasium

import rltops
from rltops.envs import make_environment
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.gym import TabularGymnasiumEnv
from rltops.gym.taxi import LANDMARKS, decode, encode, labels
from rltops.model import Atom
from rltops.studies import learn

TAXI = str(Path(__file__).resolve().parents[2] / "domains" / "taxi.tops")


def test_decode_encode_and_labels_agree_with_gymnasium() -> None:
    raw = gymnasium.make("Taxi-v4").unwrapped
    for s in range(500):
        assert decode(s) == tuple(raw.decode(s))
        assert encode(*decode(s)) == s
    state = raw.encode(4, 3, 4, 1)  # taxi on B, passenger in the taxi, destination G
    assert labels(state) == {Atom("taxi_at", ("B",)), Atom("in_taxi"), Atom("destination", ("G",))}
    state = raw.encode(2, 2, 0, 0)
    assert labels(state) == {
        Atom("waiting", ("R",)),
        Atom("destination", ("R",)),
        Atom("delivered"),
    }
    assert LANDMARKS == ("R", "G", "Y", "B")
    with pytest.raises(ValueError, match="not a Taxi state"):
        decode(500)


def test_bfs_optimum_over_taxis_500_states() -> None:
    """Our distances equal a BFS written directly on Gymnasium's P, to termination."""
    domain = rltops.load(TAXI)
    env = make_environment(domain)
    assert isinstance(env, TabularGymnasiumEnv)
    raw = env.env.unwrapped
    goal = domain.goal("delivered").condition
    starts = env.start_states(goal)
    delivered = [s for s in range(500) if Atom("delivered") in env.state_atoms(s)]
    dist = env.distances_to(delivered)

    def direct(s0: int) -> int:
        queue, seen = deque([(s0, 0)]), {s0}
        while queue:
            s, d = queue.popleft()
            for a in range(6):
                _, s2, _, terminated = raw.P[s][a][0]
                if terminated:
                    return d + 1
                if s2 not in seen:
                    seen.add(s2)
                    queue.append((s2, d + 1))
        return -1

    assert len(starts) == 300
    sample = starts[::7]
    assert [dist[s] for s in sample] == [direct(s) for s in sample]
    assert sum(dist[s] for s in starts) / 300 == pytest.approx(13.07)


def test_plan_covers_every_start() -> None:
    domain = rltops.load(TAXI)
    env = make_environment(domain)
    assert isinstance(env, TabularGymnasiumEnv)
    ex = PlanExecutor(domain, "delivered", env, ExecutorConfig(), rng=0)
    raw = env.env.unwrapped
    first = ex.active_top(raw.encode(2, 2, 1, 3))  # passenger waits at G, wants B
    assert first is not None and first.name == "goto(G)"
    top = ex.active_top(raw.encode(0, 4, 1, 3))
    assert top is not None and top.name == "pickup(G)"
    top = ex.active_top(raw.encode(0, 4, 4, 3))
    assert top is not None and top.name == "goto(B)"
    top = ex.active_top(raw.encode(4, 3, 4, 3))
    assert top is not None and top.name == "dropoff(B)"


def test_rl_tops_learns_to_deliver_from_every_start_state() -> None:
    """The reduced benchmark: C-Trace RL-TOPs on Taxi's reward-free success signal."""
    domain = rltops.load(TAXI)
    result = learn(domain, "delivered", ExecutorConfig(), trials=1000, runs=1, seed=0)
    run = result.runs[0]
    assert result.capped == 0
    assert run.library is not None
    assert {"goto(R)", "pickup(G)", "dropoff(B)"} <= set(run.library.names())
    env = make_environment(domain)
    assert isinstance(env, TabularGymnasiumEnv)
    ex = PlanExecutor(domain, "delivered", env, ExecutorConfig(), library=run.library, rng=1)
    starts = env.start_states(domain.goal("delivered").condition)
    delivered = [s for s in range(500) if Atom("delivered") in env.state_atoms(s)]
    dist = env.distances_to(delivered)
    lengths = []
    for s in starts:
        path = ex.greedy_path(s)
        assert path.reached, f"no delivery from {decode(s)}"
        lengths.append(path.length / dist[s])
    # seed 0, pinned: 1.26 × the BFS optimum on average; 8,840 steps in the first 100
    # episodes (the monolithic learners need several times more, docs/taxi.md)
    assert sum(lengths) / len(lengths) == pytest.approx(1.2608183363477483, rel=1e-12)
    assert int(result.steps[0, :100].sum()) == 8840
