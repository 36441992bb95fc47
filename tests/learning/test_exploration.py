"""Exploration schedules against hand-computed sequences (rltops.learning.exploration)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rltops.errors import UsageError
from rltops.learning.exploration import (
    XS_EPSILON,
    XS_SCALE,
    XS_SIZE,
    XS_TEMPERATURE,
    ExplorationSchedule,
    boltzmann_index,
    cool,
    decay_after_episode,
    decay_after_step,
)


def test_the_default_is_the_papers_constant_epsilon() -> None:
    schedule = ExplorationSchedule()
    assert schedule.epsilons(5) == [0.1] * 6
    assert not schedule.decays


def test_linear_decay_falls_by_the_same_amount_to_the_floor() -> None:
    # (0.1 − 0.02) / 4 = 0.02 a unit: 0.1, 0.08, 0.06, 0.04, 0.02, then the floor holds
    got = ExplorationSchedule(kind="linear", span=4, floor=0.02).epsilons(6)
    assert got == pytest.approx([0.1, 0.08, 0.06, 0.04, 0.02, 0.02, 0.02], abs=1e-15)
    assert got[-1] == 0.02  # exactly the floor, never below it


def test_exponential_decay_halves_every_span_units() -> None:
    # half-life 2: ×2^(−1/2) a unit; 0.1, 0.0707…, 0.05, 0.0354…, then the floor 0.03
    got = ExplorationSchedule(kind="exponential", span=2, floor=0.03).epsilons(5)
    r = 0.5**0.5
    assert got == pytest.approx([0.1, 0.1 * r, 0.05, 0.05 * r, 0.03, 0.03], rel=1e-12)


def test_step_and_episode_units_decay_what_they_say() -> None:
    per_step = ExplorationSchedule(kind="linear", per="step", span=10, epsilon=0.1)
    xs = per_step.state(2, 4)
    decay_after_step(xs, 2, 1)
    decay_after_step(xs, 2, 1)
    decay_after_episode(xs, 2)  # per step: an episode changes nothing
    assert xs[XS_EPSILON] == 0.1  # module 0 never acted
    assert xs[XS_SIZE + XS_EPSILON] == pytest.approx(0.08)
    assert xs[XS_SIZE + XS_SCALE] == pytest.approx(4 / 0.08)  # the quotient follows ε
    per_episode = ExplorationSchedule(kind="linear", per="episode", span=10)
    xs = per_episode.state(2, 4)
    decay_after_step(xs, 2, 0)  # per episode: a step changes nothing
    decay_after_episode(xs, 2)
    assert [xs[k * XS_SIZE + XS_EPSILON] for k in (0, 1)] == pytest.approx([0.09, 0.09])


def test_temperature_cools_per_module_at_each_termination_to_its_floor() -> None:
    schedule = ExplorationSchedule(temperature=1.0, cooling=0.5, temperature_floor=0.2)
    xs = schedule.state(2, 3)
    temps = []
    for _ in range(4):
        cool(xs, 2, 0)
        temps.append(xs[XS_TEMPERATURE])
    assert temps == [0.5, 0.25, 0.2, 0.2]
    assert xs[XS_SIZE + XS_TEMPERATURE] == 1.0  # module 1's TOP never terminated


def test_boltzmann_picks_by_the_cumulative_softmax_weights() -> None:
    # values 0, ln 2, ln 3 at T = 1: weights 1, 2, 3 → P = 1/6, 1/3, 1/2
    v = np.array([9.0, 0.0, math.log(2), math.log(3)])
    assert [boltzmann_index(v, 1, 3, u, 1.0) for u in (0.1, 0.2, 0.49, 0.51, 0.99)] == [
        0, 1, 1, 2, 2,
    ]  # fmt: skip
    # a cold temperature is greedy, a hot one near uniform
    assert boltzmann_index(v, 1, 3, 0.001, 1e-3) == 2
    assert boltzmann_index(v, 1, 3, 0.34, 1e6) == 1


def test_choose_for_other_engines() -> None:
    schedule = ExplorationSchedule(epsilon=0.5)
    xs = schedule.state(1, 4)
    assert schedule.choose(xs, 0, np.array([0.0, 1.0, 0.0, 0.0]), 0.6) == (1, False)
    assert schedule.choose(xs, 0, np.array([0.0, 1.0, 0.0, 0.0]), 0.3) == (2, True)  # 0.3 · 4/0.5
    bonus = ExplorationSchedule(epsilon=0.0, bonus=1.0)
    xs = bonus.state(1, 2)
    # Q = (0.5, 0): the untried action's bonus 1/√1 beats the tried one's 1/√(1 + 8) = 1/3
    assert bonus.choose(xs, 0, np.array([0.5, 0.0]), 0.9, counts=np.array([8.0, 0.0])) == (1, True)


def test_a_floor_above_the_start_is_refused() -> None:
    with pytest.raises(UsageError, match=r"epsilon_floor \(0.2\) is above epsilon \(0.1\)"):
        ExplorationSchedule(kind="linear", floor=0.2)
    with pytest.raises(UsageError, match="temperature_floor"):
        ExplorationSchedule(temperature=0.1, temperature_floor=0.5)
