"""Lifted modules in the neural engine: tied groups and each module's relabelled view.

:mod:`rltops.exec.lifting` says what a lift is; :class:`LiftedViews` is how the engine keeps
them for its K modules: which group each module is in (:attr:`LiftedViews.groups`, what
:meth:`~rltops.exec.neural.dqn.DoubleDQN.tie_modules` ties), and each module's view relabelled
on its way into the network, for one observation (acting) or a minibatch (learning).  The
relabellings of a minibatch are made once per distinct table (at most one per colour
permutation in use), not once per module: with a shared torso the torso runs once per table
and only the heads once per module.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from rltops.errors import UsageError
from rltops.exec.lifting import Lift, group_key, lookup_table, relabel

__all__ = ["LiftedViews"]


class LiftedViews:
    """The lifts of K modules (None: a module of its own), in module order."""

    def __init__(self, device: torch.device) -> None:
        self.device = device
        self.lifts: list[Lift | None] = []
        self.keys: list[str] = []
        """Each module's group key: its lift's, or its TOP's own name."""
        self.groups = np.zeros(0, dtype=np.int64)
        """Each module's group (numbered by first appearance)."""
        self._tables: list[tuple[int, ...]] = []
        self._table_of = torch.zeros(0, dtype=torch.long, device=device)
        """Which of :attr:`_tables` each module reads through."""
        self._lookup = torch.zeros((0, 256), dtype=torch.long, device=device)
        self._mask = torch.zeros(256, dtype=torch.bool, device=device)
        self._rule: Lift | None = None
        """The first lift met: every lift must relabel the same channels of the same cells."""
        self._members: dict[int, tuple[int, ...]] = {}

    def extend(self, lifts: Sequence[Lift | None], names: Sequence[str]) -> None:
        """More modules, with their lifts (``names``: their TOPs', the keys of those without)."""
        for lift, name in zip(lifts, names, strict=True):
            if lift is not None:
                self._check_rule(lift)
            self.lifts.append(lift)
            self.keys.append(group_key(lift, name))
        self._members = {}
        number: dict[str, int] = {}
        self.groups = np.array([number.setdefault(k, len(number)) for k in self.keys], np.int64)
        table_of = []
        for lift in self.lifts:
            table = () if lift is None or lift.identity else lift.table
            if table not in self._tables:
                self._tables.append(table)
            table_of.append(self._tables.index(table))
        self._table_of = torch.as_tensor(table_of, dtype=torch.long, device=self.device)
        rows = np.stack([lookup_table(t) for t in self._tables])
        self._lookup = torch.as_tensor(rows, dtype=torch.long, device=self.device)

    def _check_rule(self, lift: Lift) -> None:
        """The first lift sets the channels and cells relabelled; a lift that differs is refused."""
        rule = self._rule
        if rule is None:
            self._rule = lift
            self._mask = torch.as_tensor(lift.mask(), device=self.device)
        elif (lift.channel, lift.where_channel, lift.where_values) != (
            rule.channel, rule.where_channel, rule.where_values
        ):  # fmt: skip
            raise UsageError(
                f"the world's lifts relabel different channels ({lift.key} against "
                f"{rule.key}); the neural engine takes one relabelling rule"
            )

    @property
    def any(self) -> bool:
        """Whether some module reads a relabelled view (else views pass unchanged)."""
        return any(t for t in self._tables)

    def members(self, k: int) -> tuple[int, ...]:
        """Every module of ``k``'s group (``(k,)`` for a module of its own), in order."""
        found = self._members.get(k)
        if found is None:
            found = tuple(int(i) for i in np.flatnonzero(self.groups == self.groups[k]))
            self._members[k] = found
        return found

    def first_member(self, k: int) -> int:
        """The first module of ``k``'s group (``k`` itself when it is the first)."""
        return self.members(k)[0]

    def view(self, k: int, image: np.ndarray | None) -> np.ndarray | None:
        """Module ``k``'s view of one encoded image (C × H × W)."""
        lift = self.lifts[k]
        if image is None or lift is None or lift.identity:
            return image
        return relabel(image, lift)

    def _relabel(self, img: torch.Tensor, tables: torch.Tensor) -> torch.Tensor:
        """Row ``r`` of ``img`` (R × B × C × H × W, uint8) through table ``tables[r]``."""
        assert self._rule is not None  # tables other than () come from lifts
        channel, where = self._rule.channel, self._rule.where_channel
        colour = img[:, :, channel]
        marked = self._mask[img[:, :, where].long()]
        lookup = self._lookup.index_select(0, tables)
        flat = colour.reshape(colour.shape[0], -1).long()
        new = lookup.gather(1, flat).reshape(colour.shape).to(img.dtype)
        out = img.clone()
        out[:, :, channel] = torch.where(marked, new, colour)
        return out

    def per_module(self, img: torch.Tensor) -> torch.Tensor:
        """Each module's minibatch of images (K × B × …) as the module reads it."""
        return self._relabel(img, self._table_of)

    def per_table(self, img: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One minibatch shared by every module (1 × B × …) relabelled once per distinct
        table (T × B × …), and which of those rows each module reads (K)."""
        tables = torch.arange(len(self._tables), device=self.device)
        out = self._relabel(img.expand(len(self._tables), *img.shape[1:]), tables)
        return out, self._table_of
