"""Golden values for the C-Trace variants (cut_ties, lam, correct_taken, max_segment)."""

from __future__ import annotations

import numpy as np
import pytest
from chainworld import L, R, chain_step

from rltops.errors import UsageError
from rltops.learning import CTrace, QModule, make_learner

B, G = 0.1, 0.9


def run(learner: CTrace, script: list[tuple[int, int]], n: int = 4, *, end: bool = False) -> None:
    for s, a in script:
        s2, r, done = chain_step(s, a, n)
        learner.observe(s, a, r, s2, done)
    if end:
        learner.end_episode()


def test_defaults_are_the_bounded_segment_rule() -> None:
    learner = CTrace(QModule(4, 2))
    assert learner.params() == {"beta": B, "gamma": G, "every_visit": False, "max_segment": 10}
    assert (learner.cut_ties, learner.lam, learner.correct_taken, learner.max_segment) == (
        False,
        1.0,
        False,
        10,
    )
    literal = CTrace(QModule(4, 2), max_segment=0)
    assert literal.params()["max_segment"] == 0


def test_cut_ties_bootstraps_at_a_tied_row() -> None:
    # Q(1) ties at 0: literal C-Trace passes the return through, cut_ties closes there
    script = [(0, R), (1, R), (2, R)]  # reaches 3: +1
    literal = QModule(4, 2, q=[[0, 0.2], [0, 0], [0, 0.5], [0, 0]])
    tied = QModule(4, 2, q=[[0, 0.2], [0, 0], [0, 0.5], [0, 0]])
    run(CTrace(literal), script)
    run(CTrace(tied, cut_ties=True), script)
    assert literal.q[0][R] == pytest.approx(0.2 + B * (G**2 - 0.2))
    # the segment [(0,R)] closes at the tie with max Q(1) = 0: target γ·0
    assert tied.q[0][R] == pytest.approx(0.2 + B * (0.0 - 0.2))
    assert tied.q[1][R] == pytest.approx(B * G)  # next segment [(1,R),(2,R)] is a return
    assert tied.q[2][R] == pytest.approx(0.5 + B * (1.0 - 0.5))


def test_lambda_mixes_one_step_targets() -> None:
    q0 = [[0.0, 0.2], [0.0, 0.4], [0.0, 0.6], [0.0, 0.0]]
    module = QModule(4, 2, q=q0)
    run(CTrace(module, lam=0.5, every_visit=True), [(0, R), (1, R), (2, R)])
    g2 = 1.0
    g1 = 0.0 + G * (0.5 * 0.6 + 0.5 * g2)  # bootstraps from the table before the close
    g0 = 0.0 + G * (0.5 * 0.4 + 0.5 * g1)
    assert module.q[2][R] == pytest.approx(0.6 + B * (g2 - 0.6))
    assert module.q[1][R] == pytest.approx(0.4 + B * (g1 - 0.4))
    assert module.q[0][R] == pytest.approx(0.2 + B * (g0 - 0.2))


@pytest.mark.parametrize("every_visit", [False, True])
def test_lambda_one_and_lambda_zero(every_visit: bool) -> None:
    rng = np.random.default_rng(3)
    q0 = rng.random((6, 2))
    q0[:, R] += 1.0
    script = [(0, R), (1, R), (2, R), (3, R)]
    ref, one, zero = QModule(6, 2, q=q0), QModule(6, 2, q=q0), QModule(6, 2, q=q0)
    run(CTrace(ref, every_visit=every_visit), script, 6, end=True)
    run(CTrace(one, every_visit=every_visit, lam=1.0), script, 6, end=True)
    run(CTrace(zero, every_visit=every_visit, lam=0.0), script, 6, end=True)
    assert np.array_equal(one.q, ref.q)
    assert not np.array_equal(ref.q, q0)
    for s in range(4):  # λ = 0: one-step Q targets from the table before the close
        target = G * q0[s + 1].max()
        assert zero.q[s][R] == pytest.approx(q0[s, R] + B * (target - q0[s, R]))


def test_correct_taken_seeds_with_the_exploratory_action() -> None:
    q0 = [[0.0, 0.5], [0.1, 0.5], [0.0, 0.5], [0.0, 0.0]]
    plain, taken = QModule(4, 2, q=q0), QModule(4, 2, q=q0)
    script = [(0, R), (1, L)]  # L at 1 is exploratory: closes [(0,R)]
    run(CTrace(plain), script)
    run(CTrace(taken, correct_taken=True), script)
    assert plain.q[0][R] == pytest.approx(0.5 + B * (G * 0.5 - 0.5))
    assert taken.q[0][R] == pytest.approx(0.5 + B * (G * 0.1 - 0.5))


def test_max_segment_truncates_long_segments() -> None:
    module = QModule(8, 2, q=[[0, 0.1 * (i + 1)] for i in range(8)])
    learner = CTrace(module, max_segment=2)
    run(learner, [(0, R), (1, R)], 8)
    # closed after two transitions, seeded with max Q(2) = 0.3
    assert learner.segment_length == 0
    assert module.q[1][R] == pytest.approx(0.2 + B * (G * 0.3 - 0.2))
    assert module.q[0][R] == pytest.approx(0.1 + B * (G * G * 0.3 - 0.1))
    run(learner, [(2, R)], 8)
    assert learner.segment_length == 1
    assert module.q[2][R] == pytest.approx(0.3)


def test_variant_parameters_are_checked_and_described() -> None:
    module = QModule(4, 2)
    lr = make_learner("c-trace", module, every_visit=True, max_segment=10, cut_ties=True)
    assert module.learner == {
        "name": "c-trace",
        "beta": B,
        "gamma": G,
        "every_visit": True,
        "cut_ties": True,
        "max_segment": 10,
    }
    assert isinstance(lr, CTrace)
    with pytest.raises(UsageError, match="max_segment"):
        CTrace(module, max_segment=-1)
    with pytest.raises(UsageError, match="lam"):
        CTrace(module, lam=1.5)
