"""Gymnasium's raw observations of any space reach neural modules (``neural = true``): a Dict
of a position and a picture, labelled from the observation or from the environment's own
state; tables refuse such a world in one line."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the neural engine needs torch (rltops[deep])")
gymnasium = pytest.importorskip("gymnasium", reason="needs the gym extra")

import rltops  # noqa: E402
from rltops.envs import make_environment  # noqa: E402
from rltops.errors import RltopsError, UsageError  # noqa: E402
from rltops.exec import ExecutorConfig, make_executor  # noqa: E402
from rltops.gym.labelling import ALLOW_ENV  # noqa: E402

ID = "rltops-tests/NeuralCorridor-v0"


class Corridor(gymnasium.Env):  # type: ignore[type-arg]
    """Five cells in a row; the observation: the cell and a 7×7 picture with the cell lit."""

    def __init__(self) -> None:
        self.observation_space = gymnasium.spaces.Dict(
            {
                "cell": gymnasium.spaces.Discrete(5),
                "picture": gymnasium.spaces.Box(0, 255, (7, 7, 1), np.uint8),
            }
        )
        self.action_space = gymnasium.spaces.Discrete(2)
        self.pos = 0

    def _obs(self) -> dict[str, Any]:
        picture = np.zeros((7, 7, 1), dtype=np.uint8)
        picture[3, self.pos, 0] = 255
        return {"cell": self.pos, "picture": picture}

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self.pos = int(self.np_random.integers(0, 3))
        return self._obs(), {}

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        self.pos = min(4, max(0, self.pos + (1 if action == 1 else -1)))
        return self._obs(), 0.0, False, False, {}


def label(observation: Any) -> str:
    """The cell, read from the observation."""
    return f"cell({int(observation['cell'])})"


def label_state(observation: Any, env: Corridor) -> str:
    """The cell, read from the environment's own state (the hook)."""
    return f"cell({env.pos})"


label_state.sees_environment = True  # type: ignore[attr-defined]

DOMAIN = """
domain corridor
type Cell = {{0, 1, 2, 3, 4}}
predicate cell(c: Cell) exclusive
top r01 pre cell(0) post cell(1)
top r12 pre cell(1) post cell(2)
top r23 pre cell(2) post cell(3)
top r34 pre cell(3) post cell(4)
goal end = cell(4)
environment gymnasium(id = "{id}", labeller = "test_neural_gym:{labeller}", neural = true)
"""


@pytest.fixture(autouse=True)
def _registered(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ALLOW_ENV, "test_neural_gym")
    if ID not in gymnasium.registry:
        gymnasium.register(ID, entry_point=Corridor, max_episode_steps=50)


@pytest.mark.parametrize("labeller", ["label", "label_state"])
def test_a_dict_of_a_cell_and_a_picture_is_learnt_by_networks(labeller: str) -> None:
    domain = rltops.loads(DOMAIN.format(id=ID, labeller=labeller))
    env = make_environment(domain)
    config = ExecutorConfig(
        learner="dqn", step_cap=30, dqn_hidden=8, dqn_layers=1, dqn_learning_starts=5,
        dqn_batch=4, concurrent=True,
    )  # fmt: skip
    ex = make_executor(domain, "end", env, config, rng=0)
    assert ex.encoder.describe() == "dict(cell: onehot(5), picture: image(1x7x7 uint8/255))"  # type: ignore[attr-defined]
    assert "cnn(1x7x7" in ex._signatures[0].network
    batch = ex.trial_batch(3)
    assert len(batch) == 3 and ex.capabilities.held_out
    assert 0 <= ex.greedy_success(2, cap=20).reached <= 2
    with pytest.raises(UsageError, match=r"gives raw observations .* --learner dqn"):
        make_executor(domain, "end", env, ExecutorConfig(), rng=0)


def test_neural_takes_no_discretising_keys() -> None:
    text = DOMAIN.format(id=ID, labeller="label").replace(
        "neural = true", "neural = true, bins = 4"
    )
    with pytest.raises(RltopsError, match="neural = true hands raw observations"):
        make_environment(rltops.loads(text))
