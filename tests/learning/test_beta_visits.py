"""Q-learning's β by visits (``beta_schedule = visits``): a sample average, then β."""

from __future__ import annotations

import pytest

from rltops.errors import UsageError
from rltops.exec import ExecutorConfig
from rltops.learning import QModule
from rltops.learning.arrays import LearnerArrays
from rltops.learning.learners import QLearning, learner_settings


def _terminal_updates(learner: QLearning, rewards: list[float]) -> list[float]:
    seen = []
    for r in rewards:
        learner.observe(0, 1, r, 0, True)
        seen.append(float(learner.module.q[0][1]))
    return seen


def test_the_first_updates_are_a_sample_average_then_beta_takes_over() -> None:
    rewards = [1.0, 0.0, 0.0, 1.0, 1.0]
    learner = QLearning(QModule(1, 2), beta=0.25, visits=True)
    seen = _terminal_updates(learner, rewards)
    # n = 1..4: 1/n >= 0.25, the running mean; n = 5: 1/5 < 0.25, so β = 0.25
    mean4 = 2.0 / 4.0
    assert seen[:4] == pytest.approx([1.0, 0.5, 1.0 / 3.0, mean4])
    assert seen[4] == pytest.approx(mean4 + 0.25 * (1.0 - mean4))


def test_constant_beta_is_unchanged() -> None:
    learner = QLearning(QModule(1, 2), beta=0.25)
    seen = _terminal_updates(learner, [1.0, 1.0])
    assert seen == pytest.approx([0.25, 0.25 + 0.25 * 0.75])
    assert "visits" not in learner.describe()


def test_each_pair_counts_its_own_updates() -> None:
    learner = QLearning(QModule(2, 2), beta=0.1, visits=True)
    learner.observe(0, 0, 1.0, 0, True)
    learner.observe(1, 1, 0.5, 0, True)
    learner.observe(0, 0, 0.0, 0, True)
    assert float(learner.module.q[0][0]) == pytest.approx(0.5)
    assert float(learner.module.q[1][1]) == pytest.approx(0.5)
    assert learner.describe()["visits"] is True


def test_a_bootstrapped_update_uses_the_same_rate() -> None:
    learner = QLearning(QModule(2, 1, q=[[0.0], [0.8]]), beta=0.1, gamma=0.5, visits=True)
    learner.observe(0, 0, 0.2, 1, False)  # n = 1: Q = r + γ max Q(s') = 0.2 + 0.4
    assert float(learner.module.q[0][0]) == pytest.approx(0.6)


def test_a_table_taken_with_learnt_values_moves_at_beta_at_once() -> None:
    spec, _ = learner_settings("q", beta=0.25, visits=True)
    arrays = LearnerArrays(spec, 2, 1, 1)
    arrays.set_visits(0, learnt=True)
    from rltops.learning import rules as R

    arrays.table(0)[:] = 1.0
    R.observe(arrays.floats.py, arrays.ints.py, 0, 1, 1, 0, 0, 0.0, 0, True, R.NOT_ACTING)
    R.observe(arrays.floats.py, arrays.ints.py, 1, 1, 1, 0, 0, 0.0, 0, True, R.NOT_ACTING)
    assert float(arrays.table(0)[0, 0]) == pytest.approx(0.75)  # learnt: β
    assert float(arrays.table(1)[0, 0]) == pytest.approx(0.0)  # fresh: 1/1 overwrites
    arrays.set_visits(0, learnt=False)
    R.observe(arrays.floats.py, arrays.ints.py, 0, 1, 1, 0, 0, 0.5, 0, True, R.NOT_ACTING)
    assert float(arrays.table(0)[0, 0]) == pytest.approx(0.5)


def test_constant_beta_allocates_no_counts() -> None:
    plain = LearnerArrays(learner_settings("q")[0], 3, 10, 4)
    counted = LearnerArrays(learner_settings("q", visits=True)[0], 3, 10, 4)
    assert len(counted.ints.py) - len(plain.ints.py) == 3 * 10 * 4
    plain.set_visits(0, learnt=True)  # nothing to set, no error


@pytest.mark.parametrize("learner", ["c-trace", "q-lambda", "sarsa-lambda"])
def test_other_learners_refuse_it_in_one_line(learner: str) -> None:
    with pytest.raises(UsageError, match="one-step Q-learning's"):
        ExecutorConfig(learner=learner, beta_schedule="visits")  # type: ignore[arg-type]


def test_the_neural_learner_refuses_it() -> None:
    with pytest.raises(UsageError, match="a network learns at dqn_lr"):
        ExecutorConfig(learner="dqn", beta_schedule="visits")  # type: ignore[arg-type]


def test_the_learner_checks_its_flag() -> None:
    with pytest.raises(UsageError, match="visits must be true or false"):
        QLearning(QModule(1, 1), visits=1)  # type: ignore[arg-type]
