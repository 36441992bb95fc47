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
from rltops.exec.lifting import Lift, relabel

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
        self._table_of = np.zeros(0, dtype=np.int64)
        self._lookup = torch.zeros((0, 256), dtype=torch.long, device=device)
        self._mask = torch.zeros(256, dtype=torch.bool, device=device)
        self._channels = (0, 0)
        self._members: dict[int, tuple[int, ...]] = {}

    def extend(self, lifts: Sequence[Lift | None], names: Sequence[str]) -> None:
        """More modules, with their lifts (``names``: their TOPs', the keys of those without)."""
        for lift, name in zip(lifts, names, strict=True):
            if lift is not None:
                first = next((x for x in self.lifts if x is not None), lift)
                channels = (lift.channel, lift.where_channel)
                if channels != (first.channel, first.where_channel) or (
                    lift.where_values != first.where_values
                ):
                    raise UsageError(
                        f"the world's lifts relabel different channels ({lift.key} against "
                        f"{first.key}); the neural engine takes one relabelling rule"
                    )
                self._channels = channels
                self._mask = torch.as_tensor(lift.mask(), device=self.device)
            self.lifts.append(lift)
            self.keys.append(lift.key if lift is not None else name)
        self._members = {}
        number: dict[str, int] = {}
        self.groups = np.array([number.setdefault(k, len(number)) for k in self.keys], np.int64)
        table_of = []
        for lift in self.lifts:
            table = () if lift is None or lift.identity else lift.table
            if table not in self._tables:
                self._tables.append(table)
            table_of.append(self._tables.index(table))
        self._table_of = np.array(table_of, dtype=np.int64)
        rows = [np.arange(256) for _ in self._tables]
        for row, table in zip(rows, self._tables, strict=True):
            row[: len(table)] = table
        self._lookup = torch.as_tensor(np.stack(rows), dtype=torch.long, device=self.device)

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
        return int(np.flatnonzero(self.groups == self.groups[k])[0])

    def view(self, k: int, image: np.ndarray | None) -> np.ndarray | None:
        """Module ``k``'s view of one encoded image (C × H × W)."""
        lift = self.lifts[k] if k < len(self.lifts) else None
        if image is None or lift is None or lift.identity:
            return image
        return relabel(image, lift)

    def _relabel(self, img: torch.Tensor, tables: torch.Tensor) -> torch.Tensor:
        """Row ``r`` of ``img`` (R × B × C × H × W, uint8) through table ``tables[r]``."""
        channel, where = self._channels
        colour = img[:, :, channel]
        marked = self._mask[img[:, :, where].long()]
        lookup = self._lookup.index_select(0, tables)
        flat = colour.reshape(colour.shape[0], -1).long()
        new = lookup.gather(1, flat).reshape(colour.shape).to(img.dtype)
        out = img.clone()
        out[:, :, channel] = torch.where(marked, new, colour)
        return out

    def per_module(self, img: torch.Tensor, modules: torch.Tensor | None = None) -> torch.Tensor:
        """Each module's minibatch of images (K × B × …) as the module reads it (``modules``:
        which module each row is, if not all K in order)."""
        which = torch.as_tensor(self._table_of, device=self.device)
        if modules is not None:
            which = which.index_select(0, modules)
        return self._relabel(img, which)

    def per_table(self, img: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One minibatch shared by every module (1 × B × …) relabelled once per distinct
        table (T × B × …), and which of those rows each module reads (K)."""
        tables = torch.arange(len(self._tables), device=self.device)
        out = self._relabel(img.expand(len(self._tables), *img.shape[1:]), tables)
        return out, torch.as_tensor(self._table_of, device=self.device)
