"""Exploration values (``known_after``): optimistic until a pair is tried m times, apart from Q."""

from __future__ import annotations

from pathlib import Path

import pytest

import rltops
from rltops.cli import main as cli_main
from rltops.envs import make_environment
from rltops.errors import UsageError
from rltops.exec import Engine, ExecutorConfig, PlanExecutor
from rltops.learning import rules as R
from rltops.learning.arrays import LearnerArrays, LearnerSpec

ROOT = Path(__file__).resolve().parents[2]
FIVE = ROOT / "domains" / "five_rooms.tops"


def _arrays(visits: bool = True) -> LearnerArrays:
    spec = LearnerSpec(R.Q_LEARNING, 0.25, 0.5, visits=visits, known=2, optimism=0.5)
    arrays = LearnerArrays(spec, 1, 2, 2)
    arrays.set_visits(0, learnt=False)
    return arrays


def _observe(arrays: LearnerArrays, s: int, a: int, r: float, s2: int, terminal: bool) -> None:
    fb, ib = arrays.floats.py, arrays.ints.py
    R.observe(fb, ib, 0, 2, 2, s, a, r, s2, terminal, R.NOT_ACTING)


def _explored(arrays: LearnerArrays, s: int) -> list[float]:
    out = [0.0, 0.0]
    R.explore_row(arrays.floats.py, arrays.ints.py, arrays.offsets[0] + 2 * s, 2, out, 0, 1.0)
    return out


def test_a_hand_computed_sequence() -> None:
    """β by visits 0.25, γ = 0.5, m = 2, optimism 0.5: Q bootstraps Q, X bootstraps X̃ (X where
    a pair has had 2 updates, 0.5 where not)."""
    ar = _arrays()
    q, x = ar.table(0), ar.explore_table(0)
    assert x is not None
    assert q.tolist() == [[0.0, 0.0], [0.0, 0.0]] and x.tolist() == [[0.5, 0.5], [0.5, 0.5]]
    _observe(ar, 1, 0, 1.0, 0, True)  # n(1,0) = 1, rate 1: Q = X = 1.0; still unknown
    assert (q[1, 0], x[1, 0]) == (1.0, 1.0)
    assert _explored(ar, 1) == [0.5, 0.5]
    _observe(ar, 0, 0, 0.0, 1, False)  # n(0,0) = 1: Q = 0.5 · max(1, 0); X = 0.5 · max X̃(1)
    assert (q[0, 0], x[0, 0]) == (0.5, 0.25)
    _observe(ar, 1, 0, 0.4, 0, True)  # n(1,0) = 2, rate 1/2: Q = X = 1 + (0.4 − 1)/2 = 0.7
    assert q[1, 0] == pytest.approx(0.7) and x[1, 0] == pytest.approx(0.7)
    assert _explored(ar, 1) == pytest.approx([0.7, 0.5])  # (1,0) known, (1,1) untried
    _observe(ar, 0, 0, 0.0, 1, False)  # n(0,0) = 2, rate 1/2
    assert q[0, 0] == pytest.approx(0.5 + 0.5 * (0.5 * 0.7 - 0.5))  # 0.425
    assert x[0, 0] == pytest.approx(0.25 + 0.5 * (0.5 * 0.7 - 0.25))  # 0.30
    assert _explored(ar, 0) == pytest.approx([0.30, 0.5])


def test_constant_beta_keeps_its_rate_while_counting() -> None:
    ar = _arrays(visits=False)
    q, x = ar.table(0), ar.explore_table(0)
    assert x is not None
    _observe(ar, 1, 1, 1.0, 0, True)
    assert (q[1, 1], x[1, 1]) == (0.25, 0.5 + 0.25 * 0.5)
    assert _explored(ar, 1) == [0.5, 0.5]
    _observe(ar, 1, 1, 1.0, 0, True)  # the second update: known
    assert _explored(ar, 1)[1] == pytest.approx(0.625 + 0.25 * 0.375)


def test_a_learnt_table_is_known_at_once() -> None:
    ar = _arrays()
    ar.table(0)[:] = [[0.1, 0.2], [0.3, 0.4]]
    ar.set_visits(0, learnt=True)
    assert _explored(ar, 1) == [0.3, 0.4]  # X copies Q, every pair known
    ar.set_visits(0, learnt=False)
    assert _explored(ar, 1) == [0.5, 0.5]


def test_without_it_no_exploration_values_are_kept() -> None:
    spec = LearnerSpec(R.Q_LEARNING, 0.25, 0.5)
    arrays = LearnerArrays(spec, 1, 2, 2)
    assert arrays.explore_table(0) is None
    assert arrays.ints.py[R.IO_VISITS] == 0 and arrays.ints.py[R.IP_KNOWN] == 0


@pytest.fixture(scope="module")
def rooms() -> rltops.Domain:
    return rltops.load(FIVE)


def test_the_executor_starts_q_at_zero_and_the_exploration_values_at_the_optimism(
    rooms: rltops.Domain,
) -> None:
    """Q (what greedy reads) starts at 0, the exploration values at initial_q; the monolithic
    module counts one update a step, and an entry never updated keeps both starts."""
    cfg = ExecutorConfig(learner="q", monolithic=True, initial_q=0.5, known_after=3,
                         engine=Engine.PYTHON)  # type: ignore[arg-type]  # fmt: skip
    ex = PlanExecutor(rooms, "room4", make_environment(rooms), cfg, rng=3)
    x = ex._arrays.explore_table(0)
    assert x is not None and float(x.max()) == float(x.min()) == 0.5
    assert float(abs(ex._arrays.table(0)).max()) == 0.0
    steps = int(ex.trial_batch(5).steps.sum())
    ib = ex._arrays.ints.np
    q = ex._arrays.table(0)
    counts = ib[ib[R.IO_VISITS] : ib[R.IO_VISITS] + q.size].reshape(q.shape)
    assert int(counts.sum()) == steps
    assert (q[counts == 0] == 0.0).all() and (x[counts == 0] == 0.5).all()
    assert (ex.greedy_module(0).q == q).all()  # greedy reads Q, not the exploration values
    assert (x[counts > 0] != q[counts > 0]).any()


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"known_after": 2}, "known_after is one-step Q-learning's"),
        ({"known_after": 2, "learner": "q", "trq": True}, "known_after runs without --trq"),
        ({"known_after": 2, "learner": "q", "temperature": 0.3}, "explores ε-greedily"),
        ({"known_after": 2, "learner": "dqn"}, "a network has none"),
        ({"known_after": -1, "learner": "q"}, "known_after must be"),
    ],
)
def test_where_it_cannot_apply_it_is_refused_in_one_line(
    kw: dict[str, object], message: str
) -> None:
    with pytest.raises(UsageError, match=message):
        ExecutorConfig(**kw)  # type: ignore[arg-type]


def test_it_runs_on_a_continuous_world_from_the_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Tile-coded modules count their weights (tests/learning/test_linear_counts.py)."""
    code = cli_main(["learn", str(ROOT / "domains" / "mountain_car.tops"), "--learner", "q",
                     "--known-after", "1", "--initial-q", "0.7", "--count-bonus", "0.1",
                     "--engine", "python", "--runs", "1", "--trials", "2",
                     "--out", str(tmp_path / "car")])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert "2 trials with q" in capsys.readouterr().out


def test_the_cli_flag(capsys: pytest.CaptureFixture[str]) -> None:
    code = cli_main(["learn", str(FIVE), "--goal", "room4", "--known-after", "2",
                     "--runs", "1", "--trials", "1"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "known_after is one-step Q-learning's" in err[0]


def test_the_polynomial_rate_by_hand() -> None:
    """beta_schedule polynomial: each update at max(β, n^−¾): 1, 0.5946, 0.4387, 0.3536."""
    spec = LearnerSpec(R.Q_LEARNING, 0.02, 0.9, visits=True, polynomial=True)
    arrays = LearnerArrays(spec, 1, 1, 2)
    fb, ib = arrays.floats.py, arrays.ints.py
    seen = []
    for r in (1.0, 0.0, 0.0, 1.0):
        R.observe(fb, ib, 0, 1, 2, 0, 1, r, 0, True, R.NOT_ACTING)
        seen.append(float(arrays.table(0)[0, 1]))
    assert seen == pytest.approx([1.0, 0.4053964424986395, 0.22755253486002322, 0.5006539552154416])
    assert ib[R.IP_BETA_VISITS] == 2


def test_the_exploration_values_own_rate() -> None:
    """explore_beta: X moves at its own β (0.5 here) while Q keeps β = 0.25."""
    spec = LearnerSpec(R.Q_LEARNING, 0.25, 0.5, known=1, optimism=1.0, explore_beta=0.5)
    arrays = LearnerArrays(spec, 1, 1, 1)
    arrays.set_visits(0, learnt=False)
    R.observe(arrays.floats.py, arrays.ints.py, 0, 1, 1, 0, 0, 0.0, 0, True, R.NOT_ACTING)
    x = arrays.explore_table(0)
    assert x is not None
    assert (float(arrays.table(0)[0, 0]), float(x[0, 0])) == (0.0, 0.5)


def test_the_weight_blends_q_and_the_exploration_values() -> None:
    """explore_row at weight w gives Q + w·(X̃ − Q); explore_weight is ε now over ε at the
    start with explore_fades, else 1."""
    from rltops.learning.exploration import ExplorationSchedule, explore_weight

    ar = _arrays()
    ar.table(0)[1] = [0.2, 0.4]
    out = [0.0, 0.0]
    R.explore_row(ar.floats.py, ar.ints.py, ar.offsets[0] + 2, 2, out, 0, 0.25)
    assert out == pytest.approx([0.2 + 0.25 * 0.3, 0.4 + 0.25 * 0.1])
    fading = ExplorationSchedule(epsilon=0.1, kind="exponential", span=1.0, fades=True)
    xs = fading.state(2, 2)
    assert explore_weight(xs, 2, 1) == 1.0
    fading.after_episode(xs, 2)
    fading.after_episode(xs, 2)
    assert explore_weight(xs, 2, 1) == pytest.approx(0.25)  # ε halved twice
    plain = ExplorationSchedule(epsilon=0.1, kind="exponential", span=1.0)
    xs = plain.state(1, 2)
    plain.after_episode(xs, 1)
    assert explore_weight(xs, 1, 0) == 1.0


def test_the_bonus_on_exploration_values_reads_the_update_counts() -> None:
    """With a bonus c, the row is X̃ + c / √(1 + n), n the pair's updates: c = 0.3, pair (1, 0)
    updated twice (X 0.7, known), (1, 1) never (the optimism 0.5)."""
    ar = _arrays()
    _observe(ar, 1, 0, 1.0, 0, True)
    _observe(ar, 1, 0, 0.4, 0, True)
    out = [0.0, 0.0]
    R.explore_row(ar.floats.py, ar.ints.py, ar.offsets[0] + 2, 2, out, 0, 1.0, 0.3)
    assert out == pytest.approx([0.7 + 0.3 / 3**0.5, 0.5 + 0.3])
    q = ar.table(0)
    assert q[1].tolist() == pytest.approx([0.7, 0.0])  # Q itself carries no bonus


def test_a_large_bonus_on_exploration_values_tries_the_least_updated_action(
    rooms: rltops.Domain,
) -> None:
    """The learning behaviour acts on X̃ + bonus: at ε = 0 with a bonus far above every value,
    the monolithic module (one update a step, of the pair it took) takes in each state an
    action updated least so far, so a row's counts never differ by more than one; without the
    bonus they do."""
    spread = {}
    for bonus in (0.0, 100.0):
        cfg = ExecutorConfig(learner="q", monolithic=True, initial_q=0.5, known_after=1,
                             epsilon=0.0, count_bonus=bonus, engine=Engine.PYTHON)  # type: ignore[arg-type]  # fmt: skip
        ex = PlanExecutor(rooms, "room4", make_environment(rooms), cfg, rng=3)
        ex.trial_batch(3)
        ib = ex._arrays.ints.np
        q = ex._arrays.table(0)
        counts = ib[ib[R.IO_VISITS] : ib[R.IO_VISITS] + q.size].reshape(q.shape)
        seen = counts.sum(axis=1) > 0
        spread[bonus] = int((counts.max(axis=1) - counts.min(axis=1))[seen].max())
        assert (ex.greedy_module(0).q == q).all()  # greedy still reads Q alone
    assert spread[100.0] <= 1 < spread[0.0]


def test_a_certain_pair_learns_its_exploration_value_at_certain_beta() -> None:
    """certain_beta 1 (explore β 0.25, constant): while a pair's transitions agree, X moves at
    1; once two differ (here the reward) it is mixed for good and moves at 0.25."""
    spec = LearnerSpec(R.Q_LEARNING, 0.25, 0.5, known=1, optimism=0.5, certain_beta=1.0)
    ar = LearnerArrays(spec, 1, 2, 2)
    ar.set_visits(0, learnt=False)
    x = ar.explore_table(0)
    assert x is not None
    _observe(ar, 1, 0, 1.0, 0, True)
    assert x[1, 0] == 1.0  # certain: X = its target
    _observe(ar, 1, 0, 1.0, 0, True)
    assert x[1, 0] == 1.0
    _observe(ar, 1, 0, 0.0, 0, True)  # a different reward: mixed, β 0.25
    assert x[1, 0] == pytest.approx(0.75)
    _observe(ar, 1, 0, 1.0, 0, True)  # the first outcome again: still mixed
    assert x[1, 0] == pytest.approx(0.75 + 0.25 * 0.25)
    assert ar.table(0)[1, 0] == pytest.approx(0.49609375)  # Q at 0.25: .25, .4375, .328125, …
    outcomes = ar.ints.np[ar.ints.np[R.IO_OUTCOME] :][:4]
    assert outcomes[2] == R.OUTCOME_MIXED and outcomes[0] == R.OUTCOME_UNSEEN


def test_explore_settings_without_known_after_are_refused() -> None:
    with pytest.raises(UsageError, match="set known_after above 0"):
        ExecutorConfig(learner="q", explore_fades=True)  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="set known_after above 0"):
        ExecutorConfig(learner="q", explore_beta=0.1)  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="set known_after above 0"):
        ExecutorConfig(learner="q", certain_beta=0.5)  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="beta_schedule polynomial is one-step"):
        ExecutorConfig(beta_schedule="polynomial")  # type: ignore[arg-type]
