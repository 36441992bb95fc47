"""The flat buffers the learners' rules and the trial loop run on, and one learner's share.

A :class:`Buffer` is one allocation seen two ways: an ``array.array`` (the
Python engine indexes it as fast as a list) and a numpy array on the same
memory (the compiled engine, saving, and every reader).  :class:`LearnerArrays`
holds every module's Q-table and learner state in the layout of
:mod:`rltops.learning.rules`.
"""

from __future__ import annotations

import array
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rltops.learning import rules as R

__all__ = ["SEGMENT_LIMIT", "Buffer", "LearnerArrays", "LearnerSpec"]

SEGMENT_LIMIT = 4096
"""C-Trace's segment buffer per module: a segment that fills it closes there as a truncation
(corrected with max Q, like every cut).  With ε = 0.1 a segment of the acting module runs this
long with odds 0.9⁴⁰⁹⁶ ≈ 10⁻¹⁸⁷, and γ⁴⁰⁹⁶ ≈ 10⁻¹⁸⁷ for γ = 0.9: nothing measurable is cut,
and no step cap sizes the buffers."""

PW_LIMIT = 1_000_000
"""Trace weights kept by age at most (ages past it take the last weight, < 10⁻⁶ of the first
unless γλ is within 10⁻⁵ of 1)."""


class Buffer:
    """A flat typed buffer seen two ways: ``array.array`` (Python engine) and numpy (compiled)."""

    __slots__ = ("np", "py")

    def __init__(self, typecode: str, n: int, fill: float = 0) -> None:
        size = array.array(typecode).itemsize
        self.py: array.array[Any] = array.array(typecode, bytes(size * max(n, 1)))
        self.np: np.ndarray = np.frombuffer(self.py, dtype=self.py.typecode)
        if fill:
            self.np[:] = fill


@dataclass(frozen=True)
class LearnerSpec:
    """A learner as the kernel reads it: kind, float and int parameters, trace weights."""

    kind: int
    beta: float
    gamma: float
    lam: float = 1.0
    every_visit: bool = False
    cut_ties: bool = False
    correct_taken: bool = False
    max_segment: int = 0
    coin: bool = False
    trace_cutoff: float = 1e-3
    visits: bool = False
    """Q-learning's β by visits: each update at max(β, 1/n), ``n`` the entry's updates so far."""
    polynomial: bool = False
    """With ``visits``: each update at max(β, n^−¾) instead of max(β, 1/n)."""
    known: int = 0
    """Q-learning's exploration values (``known_after``): a pair is known after this many
    updates (0: no exploration values; :mod:`rltops.learning.rules`)."""
    optimism: float = 0.0
    """An unknown pair's exploration value (with ``known``)."""
    explore_beta: float = 0.0
    """The exploration values' β (0: ``beta``'s)."""
    certain_beta: float = 0.0
    """With ``known``: X's β for a pair whose transitions have all been one so far (0: none
    kept, ``explore_beta`` for every pair)."""

    def horizon(self) -> int:
        """Ages at which a replacing trace's weight (γλ)^age falls below the cut-off."""
        decay = self.gamma * self.lam
        if decay <= 0.0:
            return 1
        if decay >= 1.0:
            return sys.maxsize
        return max(1, math.ceil(math.log(self.trace_cutoff) / math.log(decay)))


class LearnerArrays:
    """Every module's Q-table and learner state in the two buffers of :mod:`rltops.learning.rules`."""

    def __init__(
        self,
        spec: LearnerSpec,
        n_modules: int,
        n_states: int,
        n_actions: int,
        capacity: int = SEGMENT_LIMIT,
        *,
        sizes: Sequence[int] | None = None,
    ) -> None:
        """``capacity``: the longest C-Trace segment kept (a longer one closes when it fills);
        ``sizes``: the states each module sees (its table's rows; default ``n_states`` each)."""
        self.spec = spec
        self.n_modules = n_modules
        self.n_states = n_states
        self.n_actions = n_actions
        self.sizes = tuple(sizes) if sizes is not None else (n_states,) * n_modules
        if len(self.sizes) != n_modules or min(self.sizes, default=1) < 1:
            raise ValueError(f"one table size >= 1 per module, not {sizes!r}")
        self.offsets = tuple(
            int(x) for x in np.cumsum((0, *(m * n_actions for m in self.sizes)))[:-1]
        )
        pairs = max(self.sizes, default=n_states) * n_actions
        traced = spec.kind in (R.Q_LAMBDA, R.SARSA_LAMBDA)
        ctrace = spec.kind == R.C_TRACE
        horizon = spec.horizon()
        if traced:
            cap = min(horizon, pairs) + 1
        elif ctrace:
            cap = min(spec.max_segment, capacity) if spec.max_segment > 0 else capacity
            cap = max(cap, 1)
        else:
            cap = 1
        self.capacity = cap
        decay = spec.gamma * spec.lam
        n_pw = min(horizon, PW_LIMIT) if traced and decay < 1.0 else 1
        # int buffer: header, table offsets, per-module ints, keys, times, first-visit marks,
        # stamp, update counts (β by visits)
        o_qoff = R.I_HEADER
        o_mi = o_qoff + n_modules
        o_keys = o_mi + n_modules * R.MI
        o_times = o_keys + n_modules * cap
        o_mark = o_times + (n_modules * cap if traced else 0)
        o_stamp = o_mark + (pairs if ctrace else 0)
        # float buffer: Q-tables, parameters, SARSA's pending rewards, segment rewards, returns,
        # trace weights
        o_fp = sum(m * n_actions for m in self.sizes)
        o_mf = o_fp + R.FP_SIZE
        o_values = o_mf + n_modules * R.MF
        o_ret = o_values + (n_modules * cap if ctrace else 0)
        o_pw = o_ret + (cap if ctrace else 0)
        o_visits = o_stamp + 1
        counted = spec.visits or spec.known > 0
        n_visits = o_fp if counted else 0
        o_explore = o_pw + n_pw  # the exploration values X, a copy of every table's layout
        certain = spec.known > 0 and spec.certain_beta > 0
        o_outcome = o_visits + n_visits  # each entry's outcome so far (certain_beta)
        o_outcome_r = o_explore + (o_fp if spec.known > 0 else 0)  # and its first reward
        self.ints = Buffer("q", o_outcome + (o_fp if certain else 0))
        self.floats = Buffer("d", o_outcome_r + (o_fp if certain else 0))
        ib = self.ints.py
        ib[R.IP_KIND] = spec.kind
        ib[R.IP_EVERY_VISIT] = int(spec.every_visit)
        ib[R.IP_CUT_TIES] = int(spec.cut_ties)
        ib[R.IP_CORRECT_TAKEN] = int(spec.correct_taken)
        ib[R.IP_MAX_SEGMENT] = spec.max_segment
        ib[R.IP_COIN] = int(spec.coin)
        ib[R.IP_HORIZON] = min(horizon, 2**62)
        ib[R.IP_CAP] = cap
        ib[R.IO_QOFF] = o_qoff
        for k, off in enumerate(self.offsets):
            ib[o_qoff + k] = off
        ib[R.IO_MI] = o_mi
        ib[R.IO_KEYS] = o_keys
        ib[R.IO_TIMES] = o_times
        ib[R.IO_MARK] = o_mark
        ib[R.IO_STAMP] = o_stamp
        ib[R.IO_VISITS] = o_visits if counted else 0
        ib[R.IP_BETA_VISITS] = (2 if spec.polynomial else 1) if spec.visits else 0
        ib[R.IP_KNOWN] = spec.known
        ib[R.IO_EXPLORE] = o_explore if spec.known > 0 else 0
        ib[R.IO_OUTCOME] = o_outcome if certain else 0
        ib[R.IO_OUTCOME_R] = o_outcome_r if certain else 0
        ib[R.IO_FP] = o_fp
        ib[R.IO_MF] = o_mf
        ib[R.IO_VALUES] = o_values
        ib[R.IO_RET] = o_ret
        ib[R.IO_PW] = o_pw
        ib[R.IP_NPW] = n_pw
        fb = self.floats.py
        fb[o_fp + R.FP_BETA] = spec.beta
        fb[o_fp + R.FP_GAMMA] = spec.gamma
        fb[o_fp + R.FP_LAM] = spec.lam
        fb[o_fp + R.FP_OPTIMISM] = spec.optimism
        fb[o_fp + R.FP_EXPLORE_BETA] = spec.explore_beta or spec.beta
        fb[o_fp + R.FP_CERTAIN_BETA] = spec.certain_beta
        for d in range(n_pw):
            fb[o_pw + d] = 1.0 if decay >= 1.0 else decay**d

    def set_visits(self, k: int, learnt: bool) -> None:
        """Module ``k``'s update counts as a fresh table's (0) or, for a table taken with learnt
        values (``learnt``), as if every entry had been updated 1/β times (β by visits: its
        values move at β from the first update) and at least ``known`` times (exploration
        values: every pair known, X a copy of the learnt Q; fresh, X is the optimism).
        Nothing happens with constant β and no exploration values."""
        base = self.ints.py[R.IO_VISITS]
        if base == 0:
            return
        off, size = self.offsets[k], self.sizes[k] * self.n_actions
        n = 0
        if learnt:
            n = max(math.ceil(1.0 / self.spec.beta) if self.spec.visits else 0, self.spec.known)
        self.ints.np[base + off : base + off + size] = n
        outcome = self.ints.py[R.IO_OUTCOME]
        if outcome > 0:  # certain_beta: no transition seen yet, whatever the values
            self.ints.np[outcome + off : outcome + off + size] = R.OUTCOME_UNSEEN
        x = self.ints.py[R.IO_EXPLORE]
        if x > 0:
            fresh = self.floats.np[off : off + size] if learnt else self.spec.optimism
            self.floats.np[x + off : x + off + size] = fresh

    def explore_table(self, k: int) -> np.ndarray | None:
        """Module ``k``'s exploration values X (``known_after``), ``sizes[k] × n_actions``, a
        view; None without them."""
        x = self.ints.py[R.IO_EXPLORE]
        if x == 0:
            return None
        off, rows = x + self.offsets[k], self.sizes[k]
        return self.floats.np[off : off + rows * self.n_actions].reshape(rows, self.n_actions)

    def table(self, k: int) -> np.ndarray:
        """Module ``k``'s Q-table, ``sizes[k] × n_actions``, a view that the loop writes into."""
        off, rows = self.offsets[k], self.sizes[k]
        return self.floats.np[off : off + rows * self.n_actions].reshape(rows, self.n_actions)

    def module_len(self, k: int) -> int:
        """Entries in module ``k``'s open segment or trace."""
        return int(self.ints.py[self.ints.py[R.IO_MI] + k * R.MI + R.MI_LEN])
