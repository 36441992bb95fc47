"""Relabelled replay: every transition stored once, each TOP's reward read from its atoms.

A transition keeps the encoded observations before and after, the action, who acted, and
the labelled atoms before and after as bit-vectors over the ground atoms the plan's
conditions name (:class:`Conditions`).  When a minibatch is drawn for TOP ``k``, its reward
and termination come from those bits by the paper's schema, evaluated then:

* +1 where ``k``'s post-condition holds after the step, else −1 where its pre-image no longer
  holds, else 0; the step ends ``k``'s episode where the reward is not 0 (or the world's
  episode terminated);
* the monolithic baseline's pseudo-TOP is eligible everywhere with the goal as its
  post-condition, or, with the step-cost reward, −1 on every step and terminal at the goal.

So one stream of experience teaches every TOP whose pre-image held before the step, whoever
acted (concurrent learning), as Reward Machines' counterfactual experiences (CRM) teach every
machine state from one transition.  numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rltops.model import Atom, Literal, Top

__all__ = ["ONE_ROW_MEMO", "TABLE_PATTERNS", "Conditions", "NStep", "Replay"]

ONE_ROW_MEMO = 4096
"""Pairs of patterns whose one-row relabelling :meth:`Conditions.relabel` remembers."""
TABLE_PATTERNS = 4096
"""Distinct high-level bit patterns up to which the replay relabels each (before, after) pair
of them once, when a minibatch first meets it, and keeps it; beyond, each sampled row is
relabelled from its bits.  (Until 2026-12-25 every pair of up to 64 patterns was relabelled
into a table, made again whenever a new pattern was stored: measured on KeyCorridorS3R1, whose
patterns keep coming, that took half of the learning time; the values are the same.)"""


@dataclass(frozen=True, eq=False)
class _Masks:
    """A conjunction per row over the atom bits: atoms that must hold, that must not, and the
    static literals' verdict (the domain's facts never change)."""

    pos: np.ndarray
    neg: np.ndarray
    const: np.ndarray

    def holds(self, bits: np.ndarray) -> np.ndarray:
        """``bits`` (M × atoms, bool) → (M × rows, bool): where each conjunction holds."""
        b = bits.astype(np.float32)
        need = self.pos.sum(axis=1)
        ok = (b @ self.pos.T.astype(np.float32)) == need
        ok &= (b @ self.neg.T.astype(np.float32)) == 0
        out: np.ndarray = ok & self.const
        return out


class Conditions:
    """The pre-images and post-conditions of K TOPs, and the goal, over one atom bit-vector.

    ``atoms`` are the dynamic atoms any of them names; an atom of a static predicate is read
    from the domain's facts once (a literal over it is a constant), and atoms the world
    reports that no condition names are left out of the bits.
    """

    def __init__(
        self,
        tops: Sequence[Top],
        goal: Sequence[Literal],
        facts: frozenset[Atom],
        static: frozenset[str],
        *,
        layout: Sequence[Top] | None = None,
    ) -> None:
        """``layout``: the TOPs whose atoms the bits cover (default ``tops``): a wider layout
        keeps stored bits readable as more TOPs join (:meth:`Replay.widen`)."""
        names: dict[Atom, int] = {}
        over = tops if layout is None else layout
        for cond in [*(t.pre for t in over), *(t.post for t in over), tuple(goal)]:
            for lit in cond:
                if lit.atom.predicate not in static and lit.atom not in names:
                    names[lit.atom] = len(names)
        self.atoms: tuple[Atom, ...] = tuple(names)
        self._index = names
        self.n_bytes = max(1, (len(names) + 7) // 8)
        self.pre = self._masks([t.pre for t in tops], facts, static)
        self.post = self._masks([t.post for t in tops], facts, static)
        self.goal = self._masks([tuple(goal)], facts, static)
        self._one: dict[tuple[bytes, bytes, bool], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def _masks(
        self, conds: Sequence[Sequence[Literal]], facts: frozenset[Atom], static: frozenset[str]
    ) -> _Masks:
        n = len(self.atoms)
        pos = np.zeros((len(conds), n), dtype=bool)
        neg = np.zeros((len(conds), n), dtype=bool)
        const = np.ones(len(conds), dtype=bool)
        for k, cond in enumerate(conds):
            for lit in cond:
                if lit.atom.predicate in static:
                    const[k] &= (lit.atom in facts) == lit.positive
                elif lit.positive:
                    pos[k, self._index[lit.atom]] = True
                else:
                    neg[k, self._index[lit.atom]] = True
        return _Masks(pos, neg, const)

    def bits(self, atoms: frozenset[Atom]) -> np.ndarray:
        """A high-level state as packed bits (uint8, :attr:`n_bytes`)."""
        flags = np.zeros(self.n_bytes * 8, dtype=bool)
        for atom in atoms:
            i = self._index.get(atom)
            if i is not None:
                flags[i] = True
        return np.packbits(flags)

    def unpack(self, packed: np.ndarray) -> np.ndarray:
        """Packed bits (… × n_bytes) → bool (… × atoms)."""
        return np.unpackbits(packed, axis=-1, count=len(self.atoms)).astype(bool)

    def relabel(
        self, before: np.ndarray, after: np.ndarray, *, step_cost: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each TOP's view of transitions given by their packed bits (M × n_bytes each):
        ``(reward, terminal, eligible)``, each M × K — the schema's +1 / −1 / 0, whether the
        step ends the TOP's episode, and whether its pre-image held before (it learns).  One
        transition's (M = 1, the executor's every step) is remembered per pair of patterns."""
        if before.shape[0] == 1:
            key = (before.tobytes(), after.tobytes(), step_cost)
            found = self._one.get(key)
            if found is None:
                found = self._relabel(before, after, step_cost)
                for part in found:
                    part.flags.writeable = False
                if len(self._one) < ONE_ROW_MEMO:
                    self._one[key] = found
            return found
        return self._relabel(before, after, step_cost)

    def _relabel(
        self, before: np.ndarray, after: np.ndarray, step_cost: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        b, a = self.unpack(before), self.unpack(after)
        eligible = self.pre.holds(b)
        if step_cost:  # the flat baseline's −1 per step, terminal at the goal
            done = np.repeat(self.goal.holds(a), eligible.shape[1], axis=1)
            return np.full(eligible.shape, -1, dtype=np.int8), done, eligible
        pre_after, post_after = self.pre.holds(a), self.post.holds(a)
        reward = np.where(post_after, 1, np.where(pre_after, 0, -1)).astype(np.int8)
        return reward, reward != 0, eligible


@dataclass(frozen=True, eq=False)
class NStep:
    """A minibatch per TOP (K × B), relabelled: n-step returns and where to bootstrap."""

    index: np.ndarray
    """The sampled transitions (K × B positions)."""
    returns: np.ndarray
    """Σ γ^j r_j over the steps taken until the TOP terminated, the chain broke or n."""
    discount: np.ndarray
    """γ^m at the bootstrap (0 where the TOP's episode ended there)."""
    last: np.ndarray
    """Where the bootstrap observation is: the next observation of this position."""
    active: np.ndarray
    """K: whether TOP k had any transition to learn from (else its rows are padding)."""


_PAIR_BASE = 1 << 32
"""A (before, after) pair of pattern codes as one integer: before × this + after."""


class _PairCache:
    """Relabelled (before, after) pattern pairs: each pair's row of rewards and terminals."""

    def __init__(self, n_modules: int) -> None:
        self.rows: dict[int, int] = {}
        self.reward = np.zeros((0, n_modules), dtype=np.int8)
        self.terminal = np.zeros((0, n_modules), dtype=bool)

    def add(self, keys: list[int], reward: np.ndarray, terminal: np.ndarray) -> np.ndarray:
        """Keep new pairs' rows; their row numbers."""
        start = len(self.reward)
        self.reward = np.concatenate([self.reward, reward.astype(np.int8)])
        self.terminal = np.concatenate([self.terminal, terminal.astype(bool)])
        for i, key in enumerate(keys):
            self.rows[key] = start + i
        return np.arange(start, start + len(keys))


class Replay:
    """A ring of transitions: encoded observations (vector, optional image), action, actor,
    the atoms before and after (packed bits), the trial and step, and the world's end."""

    def __init__(
        self,
        capacity: int,
        width: int,
        image: tuple[int, int, int] | None,
        conditions: Conditions,
        n_modules: int,
    ) -> None:
        self.capacity = capacity
        self.conditions = conditions
        self.n_modules = n_modules
        self.vec = np.zeros((capacity, width), dtype=np.float32)
        self.next_vec = np.zeros((capacity, width), dtype=np.float32)
        shape = (capacity, *image) if image is not None else (0,)
        self.img = np.zeros(shape, dtype=np.uint8)
        self.next_img = np.zeros(shape, dtype=np.uint8)
        self.action = np.zeros(capacity, dtype=np.int64)
        self.actor = np.full(capacity, -1, dtype=np.int16)
        self.before = np.zeros((capacity, conditions.n_bytes), dtype=np.uint8)
        self.after = np.zeros((capacity, conditions.n_bytes), dtype=np.uint8)
        self.trial = np.full(capacity, -1, dtype=np.int64)
        self.step = np.zeros(capacity, dtype=np.int64)
        self.world_end = np.zeros(capacity, dtype=bool)
        self.learns = np.zeros((capacity, n_modules), dtype=bool)
        """Which TOPs learn from each transition (the executor's rule, from the same bits)."""
        self.size = 0
        self.head = 0
        self._codes: dict[bytes, int] = {}
        self._code_bits = np.zeros((0, conditions.n_bytes), dtype=np.uint8)
        self.before_code = np.zeros(capacity, dtype=np.int64)
        self.after_code = np.zeros(capacity, dtype=np.int64)
        """Each stored bit pattern's index among the distinct ones met (a cache: a world has
        few high-level states, so each is relabelled once, not once per sampled row)."""
        self._pairs: dict[bool, _PairCache] = {}

    def widen(self, conditions: Conditions, columns: np.ndarray) -> None:
        """More TOPs: ``conditions`` over them all (the same bit layout) and their
        :attr:`learns` columns (capacity × new TOPs)."""
        self.learns = np.concatenate([self.learns, columns], axis=1)
        self.n_modules = self.learns.shape[1]
        self.conditions = conditions
        self._pairs.clear()  # the kept pairs were over the old TOPs

    def _code(self, bits: np.ndarray) -> int:
        """The index of a packed bit pattern among the distinct ones stored so far."""
        key = bits.tobytes()
        found = self._codes.get(key)
        if found is None:
            found = self._codes[key] = len(self._codes)
            if found < TABLE_PATTERNS:
                self._code_bits = np.concatenate([self._code_bits, bits[None]])
        return found

    def _relabel_pairs(
        self, before: np.ndarray, after: np.ndarray, step_cost: bool
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Reward and terminal (``before.shape`` × K) of the stored pattern pairs ``before`` →
        ``after`` (their codes), each distinct pair relabelled once and kept (what
        :meth:`Conditions.relabel` gives); None once there are too many patterns to keep
        (:data:`TABLE_PATTERNS`)."""
        if len(self._codes) > TABLE_PATTERNS:
            return None
        cache = self._pairs.setdefault(step_cost, _PairCache(self.n_modules))
        keys = before.reshape(-1) * _PAIR_BASE + after.reshape(-1)
        unique, inverse = np.unique(keys, return_inverse=True)
        rows = np.fromiter((cache.rows.get(k, -1) for k in unique.tolist()), np.int64, len(unique))
        new = np.flatnonzero(rows < 0)
        if new.size:
            b, a = unique[new] // _PAIR_BASE, unique[new] % _PAIR_BASE
            reward, terminal, _ = self.conditions.relabel(
                self._code_bits[b], self._code_bits[a], step_cost=step_cost
            )
            rows[new] = cache.add(unique[new].tolist(), reward, terminal)
        at = rows[inverse.reshape(-1)]
        shape = (*before.shape, self.n_modules)
        return cache.reward[at].reshape(shape), cache.terminal[at].reshape(shape)

    def add(
        self,
        obs: tuple[np.ndarray, np.ndarray | None],
        action: int,
        nxt: tuple[np.ndarray, np.ndarray | None],
        bits: tuple[np.ndarray, np.ndarray],
        actor: int,
        where: tuple[int, int],
        world_end: bool,
        learns: np.ndarray,
    ) -> None:
        """Store one transition (``where``: its trial and step there), overwriting the oldest."""
        i = self.head
        self.vec[i] = obs[0]
        self.next_vec[i] = nxt[0]
        if obs[1] is not None and nxt[1] is not None:
            self.img[i] = obs[1]
            self.next_img[i] = nxt[1]
        self.action[i] = action
        self.actor[i] = actor
        self.before[i], self.after[i] = bits
        self.before_code[i], self.after_code[i] = self._code(bits[0]), self._code(bits[1])
        self.trial[i], self.step[i] = where
        self.world_end[i] = world_end
        self.learns[i] = learns
        self.head = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(
        self, rng: np.random.Generator, batch: int, allowed: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``batch`` positions per TOP (K × B), uniformly among those it learns from, and which
        TOPs had any (``allowed``: K, the TOPs that may learn now)."""
        k_mod = self.n_modules
        index = np.zeros((k_mod, batch), dtype=np.int64)
        active = np.zeros(k_mod, dtype=bool)
        learns = self.learns[: self.size]
        for k in range(k_mod):
            if not allowed[k]:
                continue
            where = np.flatnonzero(learns[:, k])
            if where.size:
                index[k] = where[rng.integers(where.size, size=batch)]
                active[k] = True
        return index, active

    def sample_shared(
        self, rng: np.random.Generator, batch: int, allowed: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """One minibatch for every TOP (a shared torso's): ``batch`` positions uniformly among
        those any allowed TOP learns from (B), and which TOP learns from each (K × B)."""
        learns = self.learns[: self.size] & allowed
        where = np.flatnonzero(learns.any(axis=1))
        if not where.size:
            return np.zeros(batch, dtype=np.int64), np.zeros((self.n_modules, batch), dtype=bool)
        index = where[rng.integers(where.size, size=batch)]
        return index, learns[index].T.copy()

    def n_step(
        self, index: np.ndarray, active: np.ndarray, n: int, gamma: float, *, step_cost: bool
    ) -> NStep:
        """Each sampled transition's n-step return for its own TOP, relabelled from the bits:
        the chain follows the same trial's next steps until the TOP's episode ends or n."""
        k_mod, batch = index.shape
        offsets = np.arange(n)
        chain = (index[:, :, None] + offsets) % self.capacity  # K × B × n
        same = (self.trial[chain] == self.trial[index][:, :, None]) & (
            self.step[chain] == self.step[index][:, :, None] + offsets
        )
        tops = np.arange(k_mod)[:, None, None]
        same &= self.learns[chain, tops]  # a step the TOP does not learn from is not its own
        same &= np.cumprod(same, axis=2).astype(bool)  # a break ends the chain
        kept = self._relabel_pairs(self.before_code[chain], self.after_code[chain], step_cost)
        if kept is not None:  # the same as relabelling the bits
            own = np.broadcast_to(tops, chain.shape)[..., None]
            r = np.take_along_axis(kept[0], own, axis=-1)[..., 0].astype(np.float64)
            t = np.take_along_axis(kept[1], own, axis=-1)[..., 0]
        else:
            flat = chain.reshape(-1)
            reward, terminal, _ = self.conditions.relabel(
                self.before[flat], self.after[flat], step_cost=step_cost
            )
            own = np.arange(k_mod).repeat(batch * n)
            r = reward[np.arange(flat.size), own].reshape(k_mod, batch, n).astype(np.float64)
            t = terminal[np.arange(flat.size), own].reshape(k_mod, batch, n)
        t = t | self.world_end[chain]
        # steps counted: up to and including the first terminal, within the chain
        ended_before = np.concatenate(
            [np.zeros((k_mod, batch, 1), dtype=bool), np.cumsum(t, axis=2)[:, :, :-1] > 0], axis=2
        )
        take = same & ~ended_before
        m = take.sum(axis=2)  # ≥ 1: the sampled step itself
        powers = gamma ** offsets.astype(np.float64)
        returns = (r * take * powers).sum(axis=2)
        done = (t & take).any(axis=2)
        last = np.take_along_axis(chain, (m - 1)[:, :, None], axis=2)[:, :, 0]
        discount = np.where(done, 0.0, gamma ** m.astype(np.float64))
        return NStep(index, returns, discount, last, active)
