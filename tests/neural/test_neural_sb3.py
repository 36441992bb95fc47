"""An SB3 model trained on TopEnv plugs in as one TOP's behaviour beside neural modules (and
beside tables), acting as the model says and learning nothing."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch", reason="the neural engine needs torch (rltops[deep])")
sb3 = pytest.importorskip("stable_baselines3", reason="the plug-in's test needs stable-baselines3")
pytest.importorskip("gymnasium", reason="TopEnv needs the gym extra")

from rltops.envs import make_environment  # noqa: E402
from rltops.errors import UsageError  # noqa: E402
from rltops.exec import ExecutorConfig, make_executor  # noqa: E402
from rltops.exec.neural.sb3 import sb3_policy  # noqa: E402
from rltops.gym import TopEnv  # noqa: E402
from rltops.model import Atom, Domain  # noqa: E402


@pytest.mark.slow  # SB3's import and a model's training: seconds
def test_an_sb3_model_drives_one_top_beside_neural_and_tabular_modules(five_rooms: Domain) -> None:
    env = make_environment(five_rooms)
    model = sb3.DQN(
        "MlpPolicy", TopEnv(five_rooms, "go24", env), learning_starts=50, seed=0, device="cpu",
        policy_kwargs={"net_arch": [16]},
    )  # fmt: skip
    model.learn(200)
    policy = sb3_policy(model)
    room2 = [s for s in range(env.n_states) if env.state_atoms(s) == {Atom("room", ("2",))}]
    config = ExecutorConfig(
        learner="dqn", step_cap=30, dqn_hidden=8, dqn_layers=1, dqn_learning_starts=5,
        dqn_batch=4, concurrent=True,
    )  # fmt: skip
    neural = make_executor(five_rooms, "room4", env, config, rng=0)
    neural.use_policy("go24", policy)  # type: ignore[attr-defined]
    tables = make_executor(five_rooms, "room4", env, ExecutorConfig(step_cap=30), rng=0)
    tables.use_policy("go24", policy)  # type: ignore[attr-defined]
    for s in room2[:5]:
        want = int(model.predict(s, deterministic=True)[0])
        assert neural.greedy_choice(s) == ("go24", want)
        assert tables.greedy_choice(s) == ("go24", want)
    k = [t.name for t in neural.tops].index("go24")
    kept = neural.library.network("go24")
    before = None if kept is None else kept.to_arrays()
    neural.trials(2)
    assert neural.modules[k] is None  # the model acts for go24; its module learns nothing
    assert not neural.replay.learns[: neural.replay.size, k].any()
    after = neural.library.network("go24")
    if before is not None and after is not None:
        assert all(np.array_equal(before[n], after.params[n]) for n in before)
    assert neural.modules[[t.name for t in neural.tops].index("go20")] is not None


def test_what_is_not_a_model_is_refused() -> None:
    with pytest.raises(UsageError, match="has no predict"):
        sb3_policy(object())

    class Bad:
        def predict(self, observation: object, deterministic: bool = True) -> tuple[object, None]:
            return np.array([0.5]), None

    with pytest.raises(UsageError, match="not one action"):
        sb3_policy(Bad())(0)
