"""Counted tile-coded weights: β schedules, exploration values and the bonus on linear modules."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rltops
from rltops.envs import make_environment
from rltops.exec import Engine, ExecutorConfig
from rltops.learning import linear as LR

ROOT = Path(__file__).resolve().parents[2]
W = 8  # 4 tile rows × 2 actions


def _module() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Two tilings, two actions, β by visits 0.25, γ = 0.5, known after 1, optimism 0.5:
    s0's tiles are rows 0 and 4, s1's rows 2 and 6."""
    lp = np.zeros(LR.P_SIZE)
    lp[[LR.P_BETA, LR.P_GAMMA, LR.P_EXPLORE_BETA, LR.P_OPTIMISM]] = [0.25, 0.5, 0.25, 0.5]
    li = np.zeros(LR.I_SIZE, dtype=np.int64)
    li[LR.I_KIND] = LR.LQ
    li[LR.I_N_ACTIONS] = 2
    li[LR.I_CAP] = 4
    li[LR.I_RATE] = 1
    li[LR.I_KNOWN] = 1
    li[LR.I_COFF] = W
    li[LR.I_XOFF] = 2 * W
    w = np.zeros(3 * W)
    w[2 * W :] = 0.25  # X(s, a) = 0.5, the optimism, over two tilings
    tiles = np.array([[[0, 4]], [[2, 6]]], dtype=np.int64)  # [p, k, tiling]
    return w, lp, li, tiles


def _observe(m: tuple[np.ndarray, ...], p: int, a: int, r: float, terminal: bool) -> None:
    w, lp, li, tiles = m
    z = np.zeros((1, 5), dtype=np.int64)
    LR.linear_observe(w, lp, li, tiles, p, 0, 2, a, r, -1, terminal, LR.NOT_ACTING,
                      z, z.astype(float), np.zeros(1, dtype=np.int64), np.full(3 * W, -1),
                      np.zeros((1, 6, 1, 2), dtype=np.int64), np.zeros(5))  # fmt: skip


def _q(m: tuple[np.ndarray, ...], p: int, a: int) -> float:
    w, _lp, _li, tiles = m
    return float(LR.q_value(w, tiles, p, 0, 2, a))


def _x(m: tuple[np.ndarray, ...], p: int, a: int) -> float:
    w, lp, li, tiles = m
    return float(LR.explored_value(w, lp, li, tiles, p, 0, 2, a))


def test_a_hand_computed_sequence() -> None:
    """Each weight counts its updates and moves at max(β, 1/n) over the tilings, so a pair's
    first updates average its targets; X bootstraps X̃ (the optimism until known)."""
    m = _module()
    w = m[0]
    _observe(m, 0, 0, 0.0, False)  # Q: δ 0; X: 0.5 · X̃(s1) = 0.25 against X 0.5
    assert (w[W + 0], w[W + 4]) == (1.0, 1.0)  # (s0, a0)'s two weights counted once
    assert _q(m, 0, 0) == 0.0 and _x(m, 0, 0) == pytest.approx(0.25)
    assert _x(m, 0, 1) == 0.5  # never updated: the optimism
    _observe(m, 1, 1, 1.0, True)  # rate 1: Q(s1, a1) = X(s1, a1) = 1
    assert _q(m, 1, 1) == pytest.approx(1.0) and _x(m, 1, 1) == pytest.approx(1.0)
    _observe(m, 0, 0, 0.0, False)  # n = 2, rate 1/2: the mean of the targets 0 and 0.5
    assert _q(m, 0, 0) == pytest.approx(0.25)
    assert _x(m, 0, 0) == pytest.approx(0.25 + 0.5 * (0.5 * 1.0 - 0.25))  # 0.375
    out = np.zeros(2)
    LR.behaviour_values(m[0], m[1], m[2], m[3], (1, 0, 2), 1.0, 0.3, out, 0)
    assert out.tolist() == pytest.approx([0.5 + 0.3, 1.0 + 0.3 / math.sqrt(2.0)])
    LR.behaviour_values(m[0], m[1], m[2], m[3], (0, 0, 2), 0.5, 0.0, out, 0)  # Q + ½(X̃ − Q)
    assert out.tolist() == pytest.approx([0.25 + 0.5 * 0.125, 0.0 + 0.5 * 0.5])


def test_without_counts_the_rule_is_unchanged() -> None:
    """Constant β, no exploration values: no counts are kept and Q moves by β/n · δ."""
    w, lp, li, tiles = _module()
    li[LR.I_COFF] = li[LR.I_XOFF] = 0
    _observe((w, lp, li, tiles), 1, 0, 1.0, True)
    assert float(LR.q_value(w, tiles, 1, 0, 2, 0)) == pytest.approx(0.25)
    assert not w[W : 2 * W].any() and (w[2 * W :] == 0.25).all()  # neither counted nor learnt


TAXI_LIKE: dict[str, Any] = {
    "learner": "q", "concurrent": True, "initial_q": 0.7, "known_after": 1,
    "explore_beta": 0.03, "beta_schedule": "polynomial", "beta": 0.002, "count_bonus": 0.1,
    "epsilon_schedule": "exponential", "epsilon_span": 80.0,
}  # fmt: skip


def _mountain_car(engine: Engine, **kw: Any) -> Any:
    from rltops.exec.factory import make_executor

    domain = rltops.load(ROOT / "domains" / "mountain_car.tops")
    cfg = ExecutorConfig(engine=engine, step_cap=3000, **kw)
    return make_executor(domain, "over_the_hill", make_environment(domain), cfg, rng=1)


def test_mountain_car_learns_with_the_counted_schedule() -> None:
    """Q starts at 0 and X at the optimism; learning counts updates; greedy reads Q alone."""
    ex = _mountain_car(Engine.PYTHON, **TAXI_LIKE)
    total = int(ex.li[LR.I_COFF])
    assert not ex.w[:total].any() and ex.w[2 * total :].max() > 0
    ex.trial_batch(2)
    counts = ex.w[total : 2 * total]
    assert counts.sum() > 0 and (counts == np.floor(counts)).all()
    assert ex.w[:total].any()  # Q learnt from the same transitions


@pytest.mark.parametrize(
    ("kw", "message"),
    [({"known_after": 1, "learner": "q", "temperature": 0.2}, "explores ε-greedily")],
)
def test_what_stays_refused(kw: dict[str, Any], message: str) -> None:
    from rltops.errors import UsageError

    with pytest.raises(UsageError, match=message):
        _mountain_car(Engine.PYTHON, **kw)
