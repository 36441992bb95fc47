"""The linear rules, one update at a time, against the arithmetic done by hand."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from rltops.learning import linear as LR

A = 2  # actions
CAP = 16


@dataclass
class Module:
    """One module over states that each have ``len(rows[s])`` tiles (rows: ``i · A``)."""

    kind: int
    beta: float = 0.5
    gamma: float = 0.9
    lam: float = 1.0
    replacing: bool = True
    w: np.ndarray = field(default_factory=lambda: np.zeros(8 * A))

    def __post_init__(self) -> None:
        self.lp = np.zeros(LR.P_SIZE)
        self.lp[:4] = [self.beta, self.gamma, self.lam, 1e-6]
        self.li = np.zeros(LR.I_SIZE, dtype=np.int64)  # no counts: the paper's rules
        self.li[:6] = [self.kind, int(self.replacing), 1, 0, CAP, A]
        self.tiles = np.zeros((2, 1, 4), dtype=np.int64)
        self.tkey = np.zeros((1, CAP + 1), dtype=np.int64)
        self.tval = np.zeros((1, CAP + 1))
        self.tlen = np.zeros(1, dtype=np.int64)
        self.pos = np.full(len(self.w), -1, dtype=np.int64)
        self.seg = np.zeros((1, CAP + 2, 1, 4), dtype=np.int64)
        self.ret = np.zeros(CAP + 1)

    def observe(
        self, s: list[int], a: int, r: float, s2: list[int], *, a_next: int = -1,
        terminal: bool = False, coin: int = LR.COIN_HELD,
    ) -> None:  # fmt: skip
        n = len(s)
        self.tiles[0, 0, :n] = [i * A for i in s]
        self.tiles[1, 0, :n] = [i * A for i in s2]
        LR.linear_observe(
            self.w, self.lp, self.li, self.tiles, 0, 0, n, a, r, a_next, terminal, coin,
            self.tkey, self.tval, self.tlen, self.pos, self.seg, self.ret,
        )  # fmt: skip

    def end(self, n: int) -> None:
        LR.linear_end(
            self.w, self.lp, self.li, 0, n, self.tkey, self.tval, self.tlen, self.pos, self.seg,
            self.ret,
        )  # fmt: skip


def weights(**values: float) -> np.ndarray:
    """``w0a1=0.2`` sets the weight of tile 0, action 1."""
    w = np.zeros(8 * A)
    for key, v in values.items():
        tile, action = key[1:].split("a")
        w[int(tile) * A + int(action)] = v
    return w


def test_ctrace_segment_of_two_steps_by_hand() -> None:
    # s0 -a0-> s1 -a1-> terminal with r = 1; β = 0.5, γ = 0.9, λ = 0.5; one tile per state.
    # Returns, latest first: G1 = 1; G0 = 0 + 0.9 · ((1 − λ) max Q(s1) + λ G1)
    #   = 0.9 · (0.5 · 0.6 + 0.5 · 1) = 0.72, max Q(s1) = 0.6 read before any update.
    # Then Q(s1, a1) = 0.6 + 0.5 · (1 − 0.6) = 0.8; Q(s0, a0) = 0.5 + 0.5 · (0.72 − 0.5) = 0.61.
    m = Module(LR.LC_TRACE, lam=0.5, w=weights(w0a0=0.5, w1a0=0.4, w1a1=0.6))
    m.observe([0], 0, 0.0, [1])
    assert m.w[0] == 0.5  # nothing moves until the segment closes
    m.observe([1], 1, 1.0, [2], terminal=True)
    assert m.w.tolist() == pytest.approx(weights(w0a0=0.61, w1a0=0.4, w1a1=0.8).tolist())
    assert m.tlen[0] == 0


def test_ctrace_cuts_where_the_coin_fired() -> None:
    # the second action was exploratory: the segment [s0 a0] closes on max Q(s1) = 0.6 first:
    # Q(s0, a0) = 0.5 + 0.5 · (0.9 · 0.6 − 0.5) = 0.52; then s1 a1 → +1 alone: 0.8
    m = Module(LR.LC_TRACE, w=weights(w0a0=0.5, w1a0=0.4, w1a1=0.6))
    m.observe([0], 0, 0.0, [1])
    m.observe([1], 1, 1.0, [2], terminal=True, coin=LR.COIN_FIRED)
    assert m.w[0] == pytest.approx(0.52)
    assert m.w[1 * A + 1] == pytest.approx(0.8)


def test_ctrace_step_is_per_tiling() -> None:
    # two tiles per state: Q(s, a) is their sum, and each moves by (β / 2) δ
    m = Module(LR.LC_TRACE, w=weights(w0a0=0.25, w1a0=0.25))
    m.observe([0, 1], 0, 1.0, [2, 3], terminal=True)
    # δ = 1 − 0.5 = 0.5; each weight + 0.25 · 0.5
    assert m.w[0] == m.w[1 * A] == pytest.approx(0.375)


def test_ctrace_end_bootstraps_from_the_state_after() -> None:
    m = Module(LR.LC_TRACE, w=weights(w1a0=0.4, w1a1=0.6))
    m.observe([0], 0, 0.0, [1])
    m.end(1)  # another TOP runs now: G0 = 0.9 · max Q(s1) = 0.54
    assert m.w[0] == pytest.approx(0.5 * 0.54)


def test_sarsa_lambda_two_steps_by_hand() -> None:
    # β = 0.5, γ = 0.9, λ = 0.8, replacing traces.
    # step 1: δ = 0 + 0.9 Q(s1, a1) − Q(s0, a0) = 0.54 − 0.5 = 0.04; e(s0 a0) = 1:
    #   Q(s0, a0) = 0.52; then e decays to γλ = 0.72.
    # step 2 (terminal, r = 1): δ = 1 − Q(s1, a1) = 0.4; e(s1 a1) = 1:
    #   Q(s1, a1) = 0.6 + 0.5 · 0.4 = 0.8; Q(s0, a0) = 0.52 + 0.5 · 0.4 · 0.72 = 0.664.
    m = Module(LR.LSARSA_LAMBDA, lam=0.8, w=weights(w0a0=0.5, w1a1=0.6))
    m.observe([0], 0, 0.0, [1], a_next=1)
    assert m.w[0] == pytest.approx(0.52)
    assert m.tval[0, 0] == pytest.approx(0.72)
    m.observe([1], 1, 1.0, [2], terminal=True)
    assert m.w[0] == pytest.approx(0.664)
    assert m.w[1 * A + 1] == pytest.approx(0.8)
    assert m.tlen[0] == 0 and (m.pos == -1).all()


def test_accumulating_traces_add_up_and_replacing_ones_do_not() -> None:
    for replacing, want in ((True, 1.0), (False, 1.0 + 0.72)):
        m = Module(LR.LSARSA_LAMBDA, lam=0.8, replacing=replacing)
        m.observe([0], 0, 0.0, [0], a_next=0)
        m.observe([0], 0, 0.0, [0], a_next=0)
        assert m.tval[0, 0] == pytest.approx(want * 0.72)


def test_watkins_cuts_its_trace_at_an_exploratory_action() -> None:
    m = Module(LR.LQ_LAMBDA, lam=0.8)
    m.observe([0], 0, 0.0, [1])
    assert m.tlen[0] == 1
    m.observe([1], 1, 0.0, [2], coin=LR.COIN_FIRED)
    assert m.tlen[0] == 1 and m.tkey[0, 0] == 1 * A + 1  # only the new pair is traced


def test_q_learning_moves_only_the_taken_pair() -> None:
    m = Module(LR.LQ, w=weights(w1a0=0.4, w1a1=0.6))
    m.observe([0], 1, 0.0, [1])
    # δ = 0.9 · 0.6 − 0 = 0.54, step β = 0.5
    assert m.w.tolist() == pytest.approx(weights(w0a1=0.27, w1a0=0.4, w1a1=0.6).tolist())


def test_a_full_trace_drops_its_smallest_pair() -> None:
    m = Module(LR.LSARSA_LAMBDA, lam=0.99, gamma=1.0)
    m.w = np.zeros(64 * A)
    m.pos = np.full(len(m.w), -1, dtype=np.int64)
    for s in range(CAP + 3):
        m.observe([s], 0, 0.0, [s + 1], a_next=0)
    assert m.tlen[0] == CAP
    kept = sorted(int(k) // A for k in m.tkey[0, :CAP])
    assert kept == list(range(3, CAP + 3))  # the oldest (smallest) traces left
    assert all(m.pos[k] == i for i, k in enumerate(m.tkey[0, :CAP].tolist()))


def test_the_argmax_rule_counts_a_tie_as_greedy() -> None:
    # coin = false: a tie at s1 does not cut; the coin rule's non-acting module does cut there
    for coin_rule, kept in ((0, 2), (1, 1)):
        m = Module(LR.LC_TRACE, w=weights(w1a0=0.5, w1a1=0.5))
        m.li[2] = coin_rule  # I_COIN
        m.observe([0], 0, 0.0, [1], coin=LR.NOT_ACTING)
        m.observe([1], 1, 0.0, [2], coin=LR.NOT_ACTING)
        assert m.tlen[0] == kept
