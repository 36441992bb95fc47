"""The continuous worlds: Mountain Car against Gymnasium's, its atoms, the Gymnasium wrapper."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rltops
from rltops.envs import is_continuous, is_tabular, make_environment
from rltops.envs.mountain_car import ATOMS, MountainCar, energy_fraction
from rltops.errors import SourceError, UsageError
from rltops.exec import Engine, ExecutorConfig
from rltops.exec.continuous import ContinuousExecutor
from rltops.model import Atom

ROOT = Path(__file__).resolve().parents[2]


def test_energy_levels_and_atoms() -> None:
    car = MountainCar()
    assert energy_fraction(-np.pi / 6, 0.0) == pytest.approx(0.0)  # the valley floor
    assert energy_fraction(0.5, 0.0) == pytest.approx(1.0)  # the goal's height
    assert car.atoms(np.array([-0.5, 0.0])) == frozenset()
    assert car.atoms(np.array([-0.5, 0.045])) == {Atom("swinging")}
    assert car.atoms(np.array([-0.5, 0.07])) == {Atom("swinging"), Atom("charged")}
    assert car.atoms(np.array([0.5, 0.01])) == {Atom("at_goal"), Atom("swinging"), Atom("charged")}
    assert [a.predicate for a in ATOMS] == ["at_goal", "swinging", "charged"]
    assert is_continuous(car) and not is_tabular(car)


def test_walls_and_speed_limit() -> None:
    car = MountainCar()
    car.state[:2] = (-1.19, -0.07)
    car.step(0)
    assert car.state[0] == -1.2 and car.state[1] == 0.0  # the inelastic left wall
    car.state[:2] = (0.55, 0.07)  # cos 3x < 0 here: gravity helps, the speed limit holds
    car.step(2)
    assert car.state[1] == 0.07 and car.state[0] == 0.6


def test_the_dynamics_are_gymnasiums() -> None:
    gymnasium = pytest.importorskip("gymnasium")
    gym = gymnasium.make("MountainCar-v0", max_episode_steps=None).unwrapped
    car = MountainCar()
    rng = np.random.default_rng(4)
    for episode in range(5):
        gym.reset(seed=episode)
        car.state[:2] = gym.state
        for _ in range(400):
            a = int(rng.integers(3))
            _obs, _r, terminated, _trunc, _info = gym.step(a)
            over = car.step(a)
            assert tuple(car.state[:2]) == tuple(float(v) for v in gym.state)
            assert car.episode_over == terminated
            if terminated:
                break
        del over


def test_the_gymnasium_labeller_agrees_with_the_native_world() -> None:
    from rltops.gym.mountain_car import labels

    car = MountainCar()
    rng = np.random.default_rng(0)
    for _ in range(2000):
        obs = np.array([rng.uniform(-1.2, 0.6), rng.uniform(-0.07, 0.07)])
        assert frozenset(labels(obs)) == car.atoms(obs)


@pytest.mark.slow
def test_gymnasium_mountain_car_learns_without_bins() -> None:
    pytest.importorskip("gymnasium")
    domain = rltops.load(ROOT / "domains" / "mountain_car_gym.tops")
    env = make_environment(domain)
    assert is_continuous(env) and [f.name for f in env.real_features] == ["position", "velocity"]
    config = ExecutorConfig(
        learner="sarsa-lambda", beta=0.5, gamma=0.99, epsilon=0.0, initial_q=1.0,
        engine=Engine.PYTHON, step_cap=3000,
    )  # fmt: skip
    ex = ContinuousExecutor(domain, "over_the_hill", env, config, rng=0)  # type: ignore[arg-type]
    assert ex.trial_batch(4).steps.tolist() == [840, 365, 241, 163]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ('id = "CartPole-v1", labeller = "rltops.gym.mountain_car:labels", continuous = true',
         "cart_velocity's range [-inf, inf] is not finite: give low and high for tile coding"),
        ('id = "MountainCar-v0", labeller = "rltops.gym.mountain_car:labels", continuous = true, '
         "bins = 4", "continuous = true takes no bins, tabular or labels"),
        ('id = "MountainCar-v0", labeller = "rltops.gym.mountain_car:labels", tilings = 4',
         "tilings, resolution and memory choose a tile coding: add continuous = true"),
        ('id = "MountainCar-v0", labeller = "rltops.gym.mountain_car:labels", continuous = true, '
         'features = "a, b, c"', "features: 3 names for 2 observation dimensions"),
    ],
)  # fmt: skip
def test_gymnasium_continuous_errors(tmp_path: Path, args: str, message: str) -> None:
    pytest.importorskip("gymnasium")
    text = (
        "domain d\npredicate swinging\npredicate charged\npredicate at_goal\n"
        "top t pre true post at_goal\ngoal g = at_goal\n"
        f"environment gymnasium({args})\n"
    )
    path = tmp_path / "d.tops"
    path.write_text(text)
    domain = rltops.load(path)
    with pytest.raises((SourceError, UsageError), match=message.replace("[", r"\[")):
        make_environment(domain)


def test_a_top_env_refuses_a_continuous_world() -> None:
    pytest.importorskip("gymnasium")
    from rltops.gym.top_env import TopEnv

    domain = rltops.load(ROOT / "domains" / "mountain_car.tops")
    with pytest.raises(UsageError, match="is a continuous world"):
        TopEnv(domain, domain.tops[0])


def test_a_video_target_is_checked_writable_before_the_run(tmp_path: Path) -> None:
    pytest.importorskip("PIL")
    from rltops.render.video import video_target

    (tmp_path / "film.gif").mkdir()
    with pytest.raises(UsageError, match="it is a folder, not a file"):
        video_target(tmp_path / "film.gif")
