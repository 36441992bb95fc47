"""Exploration schedules in the executors: what they do to ε and the temperature, the engines
bit-identical with every schedule, the rules between settings, and five rooms learnt."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rltops
from rltops.cli import main as cli_main
from rltops.envs import make_environment
from rltops.errors import UsageError
from rltops.exec import Engine, ExecutorConfig, PlanExecutor
from rltops.exec.core import compiled_unavailable
from rltops.learning.exploration import ExplorationSchedule

ROOT = Path(__file__).resolve().parents[2]
FIVE = ROOT / "domains" / "five_rooms.tops"

SCHEDULES: list[dict[str, Any]] = [
    {"epsilon_schedule": "linear", "epsilon_span": 30.0, "epsilon_floor": 0.01},
    {"epsilon_schedule": "exponential", "epsilon_per": "step", "epsilon_span": 500.0},
    {"epsilon_schedule": "exponential", "epsilon_span": 20.0, "concurrent": True, "learner": "q"},
    {"temperature": 0.3, "temperature_cooling": 0.95, "temperature_floor": 0.01},
    {"temperature": 0.2, "monolithic": True, "learner": "q"},
    {"count_bonus": 0.2, "epsilon": 0.0},
    {"count_bonus": 0.1, "epsilon_schedule": "linear", "epsilon_span": 20.0, "concurrent": True},
    {"epsilon_schedule": "exponential", "epsilon_span": 10.0, "trq": True},
    {"learner": "q", "beta_schedule": "visits", "beta": 0.05, "initial_q": 0.5, "concurrent": True},
    {"learner": "q", "beta_schedule": "visits", "monolithic": True, "epsilon_schedule": "linear"},
    {
        "learner": "q",
        "known_after": 2,
        "initial_q": 0.7,
        "beta_schedule": "polynomial",
        "beta": 0.02,
        "concurrent": True,
        "epsilon_schedule": "exponential",
        "epsilon_span": 20.0,
    },
    {
        "learner": "q",
        "known_after": 3,
        "initial_q": 1.0,
        "monolithic": True,
        "explore_fades": True,
        "explore_beta": 0.2,
        "epsilon_schedule": "linear",
        "epsilon_span": 30.0,
    },
    {"learner": "q", "known_after": 1, "initial_q": 0.5, "epsilon": 0.0},
    {
        "learner": "q",
        "known_after": 1,
        "initial_q": 0.7,
        "count_bonus": 0.2,
        "certain_beta": 0.6,
        "explore_beta": 0.05,
        "beta_schedule": "polynomial",
        "beta": 0.01,
        "concurrent": True,
        "epsilon_schedule": "exponential",
        "epsilon_span": 20.0,
    },
]


@pytest.fixture(scope="module")
def rooms() -> rltops.Domain:
    return rltops.load(FIVE)


def _executor(domain: rltops.Domain, **kw: Any) -> PlanExecutor:
    cfg = ExecutorConfig(**kw)
    return PlanExecutor(domain, "room4", make_environment(domain), cfg, rng=11)


def _run(domain: rltops.Domain, engine: Engine, **kw: Any) -> tuple[Any, ...]:
    ex = _executor(domain, engine=engine, **kw)
    batch = ex.trial_batch(40)
    records = [ex.trial() for _ in range(3)]
    tables = b"".join(ex.greedy_module(k).q.tobytes() for k in range(len(ex.tops)))
    explore = [ex._arrays.explore_table(k) for k in range(len(ex.tops))]  # known_after's
    tables += b"".join(x.tobytes() for x in explore if x is not None)
    lengths = ex.greedy_lengths(range(0, ex.env.n_states, 5))
    return batch.steps.tolist(), records, tables, lengths, ex.exploring()


@pytest.mark.skipif(compiled_unavailable() is not None, reason="numba is missing")
@pytest.mark.parametrize(
    "kw", SCHEDULES, ids=lambda kw: ",".join(f"{k}={v}" for k, v in kw.items())
)
def test_engines_agree_with_every_schedule(rooms: rltops.Domain, kw: dict[str, Any]) -> None:
    python = _run(rooms, Engine.PYTHON, **kw)
    compiled = _run(rooms, Engine.COMPILED, **kw)
    assert python == compiled
    assert any(r.successes for r in python[1])


def test_default_exploration_is_unchanged_by_a_constant_schedule(rooms: rltops.Domain) -> None:
    """Naming the defaults (constant ε, no temperature, no bonus) gives the very same run."""
    plain = _run(rooms, Engine.PYTHON)
    named = _run(
        rooms, Engine.PYTHON, epsilon_schedule="constant", epsilon_span=7.0, temperature=0.0
    )
    assert plain == named


def test_per_episode_decay_after_n_trials(rooms: rltops.Domain) -> None:
    ex = _executor(rooms, epsilon_schedule="linear", epsilon_span=10.0, engine=Engine.PYTHON)
    ex.trial_batch(4)
    expected = ExplorationSchedule(kind="linear", span=10.0).epsilons(4)[-1]  # 0.1 − 4 · 0.01
    assert expected == pytest.approx(0.06)
    assert {e for e, _t in ex.exploring().values()} == {expected}


def test_per_step_decay_counts_the_steps_the_module_acted(rooms: rltops.Domain) -> None:
    """The monolithic module acts every step: its ε has decayed once per primitive step."""
    ex = _executor(
        rooms, monolithic=True, epsilon_schedule="exponential", epsilon_per="step",
        epsilon_span=300.0, engine=Engine.PYTHON,
    )  # fmt: skip
    steps = int(ex.trial_batch(3).steps.sum())
    expected = ExplorationSchedule(kind="exponential", span=300.0).epsilons(steps)[-1]
    [(eps, _t)] = ex.exploring().values()
    assert eps == expected  # the same products, in the same order
    assert eps == pytest.approx(0.1 * 0.5 ** (steps / 300))


def test_temperature_cools_once_per_termination(rooms: rltops.Domain) -> None:
    """The monolithic module's TOP terminates once a trial (at the goal): T = 0.5^trials."""
    ex = _executor(rooms, monolithic=True, temperature=1.0, temperature_cooling=0.5,
                   temperature_floor=0.01, engine=Engine.PYTHON)  # fmt: skip
    batch = ex.trial_batch(3)
    assert not batch.capped.any()
    [(_e, temperature)] = ex.exploring().values()
    assert temperature == 0.125


def test_greedy_evaluation_ignores_the_schedule(rooms: rltops.Domain) -> None:
    """Greedy paths read Q alone: a bonus or a temperature changes behaviour, not evaluation."""
    ex = _executor(rooms, count_bonus=5.0, engine=Engine.PYTHON)
    ex.trial_batch(30)
    first = ex.greedy_path(1, ties="first")
    again = ex.greedy_path(1, ties="first")
    assert first == again
    name, actions = ex.greedy_actions(1) or ("", ())
    assert name and len(actions) >= 1


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"epsilon_schedule": "linear", "epsilon_floor": 0.5}, "epsilon_floor .0.5. is above"),
        ({"trq": True, "temperature": 0.5}, "TRQ acts on its goal-specific values"),
        ({"temperature": 0.1, "temperature_floor": 1.0}, "temperature_floor"),
        ({"temperature_cooling": 0.0}, r"temperature_cooling must be a number in \(0, 1\]"),
        ({"epsilon_span": 0.0}, "epsilon_span must be a number > 0"),
        ({"epsilon_schedule": "cosine"}, "epsilon_schedule must be one of constant"),
    ],
)
def test_bad_schedules_are_one_line_errors(kw: dict[str, Any], message: str) -> None:
    with pytest.raises(UsageError, match=message):
        ExecutorConfig(**kw)


def test_the_cli_refuses_a_bad_schedule(capsys: pytest.CaptureFixture[str]) -> None:
    code = cli_main(["learn", str(FIVE), "--goal", "room4", "--epsilon-schedule", "linear",
                     "--epsilon-floor", "0.3", "--runs", "1", "--trials", "1"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2  # a usage error, as every rule between settings
    assert len(err) == 1 and "epsilon_floor (0.3) is above epsilon (0.1)" in err[0]


ROOMS_SCHEDULE = [
    "--learner", "q", "--concurrent", "--epsilon-schedule", "linear",
    "--epsilon-span", "400", "--epsilon-floor", "0.01",
]  # fmt: skip
"""docs/exploration.md's schedule for the five rooms (measured there)."""


@pytest.mark.skipif(compiled_unavailable() is not None, reason="numba is missing")
def test_five_rooms_greedy_reaches_the_goal_from_every_start(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`rltops learn`'s default budget (20 runs × 400 trials, seed 0) with the documented
    schedule: every run's greedy policy reaches room4 from every one of the 384 starts."""
    out = tmp_path / "rooms"
    code = cli_main(["learn", str(FIVE), "--goal", "room4", "--out", str(out), *ROOMS_SCHEDULE])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "reached the goal from 384.0 of 384 states" in text
    import json

    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary, summary
    assert np.isfinite(float(text.split("path/BFS length ratio")[1].split()[0]))


TAXI_SCHEDULE = [
    "--learner", "q", "--concurrent", "--epsilon-schedule", "exponential",
    "--epsilon-span", "80", "--initial-q", "0.7", "--known-after", "1",
    "--explore-beta", "0.03", "--beta-schedule", "polynomial", "--beta", "0.002",
    "--count-bonus", "0.1", "--certain-beta", "0.5",
]  # fmt: skip
"""benchmarks/taxi_maxq.py's SCHEDULE as flags (docs/exploration.md: the same configuration
on the five rooms)."""


def _settings(flags: list[str]) -> dict[str, Any]:
    """``--learner q --concurrent --key value …`` as ExecutorConfig fields."""
    pairs = zip(flags[3::2], flags[4::2], strict=True)
    typed: dict[str, Any] = {k.removeprefix("--").replace("-", "_"): v for k, v in pairs}
    for key, value in typed.items():
        if value[0].isdigit():
            typed[key] = float(value) if "." in value else int(value)
    return {"learner": flags[1], "concurrent": True, **typed}


@pytest.mark.skipif(compiled_unavailable() is not None, reason="numba is missing")
def test_the_taxi_schedule_reaches_the_goal_from_every_start_on_five_rooms(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Taxi's measured schedule, unchanged, with `rltops learn`'s default budget: greedy (Q
    from 0, never the exploration values' optimism) reaches room4 from all 384 starts."""
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from taxi_maxq import SCHEDULE

    flags = {
        k.removeprefix("--").replace("-", "_"): v
        for k, v in zip(TAXI_SCHEDULE[3::2], TAXI_SCHEDULE[4::2], strict=True)
    }
    flags["epsilon_per"] = "episode"  # the default
    assert set(flags) == set(SCHEDULE)
    for key, want in SCHEDULE.items():
        assert float(flags[key]) == want if isinstance(want, int | float) else flags[key] == want
    code = cli_main(["learn", str(FIVE), "--goal", "room4", "--out", str(tmp_path / "r"),
                     *TAXI_SCHEDULE])  # fmt: skip
    text = capsys.readouterr().out
    assert code == 0, text
    assert "reached the goal from 384.0 of 384 states" in text


@pytest.mark.slow  # the linear loop compiled afresh (numba does not cache it)
@pytest.mark.numba
@pytest.mark.parametrize(
    "kw",
    [
        {"epsilon_schedule": "linear", "epsilon_span": 4.0},
        {"epsilon_schedule": "exponential", "epsilon_per": "step", "epsilon_span": 500.0},
        {"temperature": 0.5, "temperature_cooling": 0.9, "temperature_floor": 0.01},
        _settings(TAXI_SCHEDULE),
        {"learner": "q", "beta_schedule": "visits", "count_bonus": 0.05, "temperature": 0.3},
    ],
    ids=["linear", "exponential-per-step", "boltzmann", "taxi-schedule", "visits-bonus-softmax"],
)
def test_the_linear_loop_agrees_on_both_engines_with_a_schedule(kw: dict[str, Any]) -> None:
    from rltops.exec.factory import make_executor

    domain = rltops.load(ROOT / "domains" / "mountain_car.tops")
    results = []
    for engine in (Engine.PYTHON, Engine.COMPILED):
        cfg = ExecutorConfig(engine=engine, step_cap=3000, **kw)
        ex = make_executor(domain, "over_the_hill", make_environment(domain), cfg, rng=1)
        steps = ex.trial_batch(6).steps.tolist()
        results.append((steps, ex.w.copy(), ex.exploring()))  # type: ignore[attr-defined]
    (sa, wa, xa), (sb, wb, xb) = results
    assert sa == sb and np.array_equal(wa, wb) and xa == xb
