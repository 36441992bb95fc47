"""K Q-networks as stacked weights: one forward and one backward pass for every TOP at once.

Every parameter carries a leading axis of K, one slice per TOP's network, so the K networks
run as batched matrix products (``torch.matmul`` over the K axis) and grouped convolutions
(``groups = K``): K concurrent modules cost one pass, not K.  With a shared torso the torso's
parameters have a leading axis of 1 (one torso, broadcast) and only the last layer, the head,
has K.  Each group of parameters (the modules' own; a shared torso's) lives in one contiguous
tensor, modules × the group's columns (:attr:`StackedQ.data`), every layer's weight and bias a
view into it, and the gradients likewise (:attr:`StackedQ.grad`): the optimiser, the gradient
clipping and the target's copy run once per group, not once per layer.

The networks: an MLP (``dqn_layers`` hidden layers of ``dqn_hidden`` units, ReLU) over the
encoded vector; where the observation holds an image, the usual MiniGrid CNN first (2×2
convolutions of 16, 32 and 64 channels, ReLU, a 2×2 max-pool after the first), its features
concatenated with the vector.  Weights start as torch's own ``nn.Linear``/``nn.Conv2d``
would (uniform in ±1/√fan-in), drawn from the run's numpy generator, so the same seed gives
the same networks on any machine.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from rltops.errors import UsageError

__all__ = ["CONV_CHANNELS", "NetShape", "StackedQ"]

CONV_CHANNELS = (16, 32, 64)
"""The CNN's channels (the MiniGrid agents' three 2×2 convolutions)."""


@dataclass(frozen=True)
class NetShape:
    """What a network is: its inputs, layers and outputs (a saved module must match)."""

    width: int
    """The encoded vector's length."""
    image: tuple[int, int, int] | None
    """The image's channels, height and width (None: no CNN)."""
    hidden: int
    layers: int
    n_actions: int
    image_high: float = 255.0
    """What the image's values are divided by (its space's upper bound)."""

    def cnn_out(self) -> int:
        """Features the CNN gives (0 without an image)."""
        if self.image is None:
            return 0
        _, h, w = self.image
        h, w = (h - 1) // 2, (w - 1) // 2  # first conv, then the 2×2 max-pool
        h, w = h - 2, w - 2  # two more 2×2 convolutions
        if h < 1 or w < 1:
            raise UsageError(
                f"an image of {self.image[1]}×{self.image[2]} is too small for the CNN "
                "(at least 7×7)"
            )
        return CONV_CHANNELS[-1] * h * w

    def describe(self, encoder: str) -> str:
        """The network as a saved module's signature records it."""
        cnn = ""
        if self.image is not None:
            c, h, w = self.image
            cnn = f"cnn({c}x{h}x{w}: {'-'.join(map(str, CONV_CHANNELS))}, 2x2) + "
        return (
            f"dqn {cnn}mlp({self.width + self.cnn_out()} -> {self.hidden}x{self.layers} -> "
            f"{self.n_actions}) over {encoder}"
        )

    def layout(self) -> list[tuple[str, tuple[int, ...], int]]:
        """Every parameter: its name, its shape in one network, and its fan-in."""
        out: list[tuple[str, tuple[int, ...], int]] = []
        if self.image is not None:
            c_in = self.image[0]
            for i, c in enumerate(CONV_CHANNELS):
                out.append((f"conv{i}.weight", (c, c_in, 2, 2), c_in * 4))
                out.append((f"conv{i}.bias", (c,), c_in * 4))
                c_in = c
        n_in = self.width + self.cnn_out()
        for i in range(self.layers + 1):
            n_out = self.n_actions if i == self.layers else self.hidden
            out.append((f"fc{i}.weight", (n_in, n_out), n_in))
            out.append((f"fc{i}.bias", (1, n_out), n_in))
            n_in = n_out
        return out

    def head(self) -> tuple[str, str]:
        """The last layer's parameter names (a shared torso's heads)."""
        return (f"fc{self.layers}.weight", f"fc{self.layers}.bias")


class StackedQ:
    """K Q-networks of one :class:`NetShape` as stacked tensors, with one forward for all.

    ``params`` holds one leaf tensor per layer's weight or bias, with a leading axis of K
    (each module's own) or 1 (a shared torso's).
    """

    def __init__(
        self,
        shape: NetShape,
        n_modules: int,
        *,
        shared_torso: bool,
        rng: np.random.Generator,
        device: torch.device,
    ) -> None:
        self.shape = shape
        self.n_modules = n_modules
        self.shared = shared_torso
        self.device = device
        heads = set(shape.head())
        spans: dict[str, tuple[bool, int, int, tuple[int, ...]]] = {}
        drawn: dict[str, np.ndarray] = {}
        ends = {True: 0, False: 0}
        for name, size, fan_in in shape.layout():  # in layout order: one draw per parameter
            own = name in heads or not shared_torso
            lead = n_modules if own else 1
            bound = 1.0 / math.sqrt(fan_in)
            drawn[name] = rng.uniform(-bound, bound, size=(lead, *size)).astype(np.float32)
            start = ends[own]
            ends[own] = start + math.prod(size)
            spans[name] = (own, start, ends[own], size)
        self.spans = spans
        """Each parameter's place: its group (True: one slice per module), its columns there
        and its shape in one network."""
        self.data: dict[bool, torch.Tensor] = {}
        """The parameters, one contiguous tensor per group (modules × the group's columns);
        every parameter of :attr:`flat` is a view into it."""
        for own, width in ends.items():
            if width:
                lead = n_modules if own else 1
                block = np.zeros((lead, width), dtype=np.float32)
                for name, (group, a, b, _size) in spans.items():
                    if group is own:
                        block[:, a:b] = drawn[name].reshape(lead, -1)
                self.data[own] = torch.tensor(block, device=device)
        self.grad: dict[bool, torch.Tensor] = {}
        """The gradients, laid out as :attr:`data` (each parameter's ``.grad`` a view)."""
        self.flat: dict[str, torch.Tensor] = {}
        self._bind(requires_grad=True)
        self._slices: dict[int, dict[str, torch.Tensor]] = {}

    def _bind(self, *, requires_grad: bool) -> None:
        """The parameters (and their gradients) as views into the groups' tensors, so an
        update runs once per group, not once per layer."""
        self.grad = {g: torch.zeros_like(t) for g, t in self.data.items()} if requires_grad else {}
        self.flat = self.views(self.data)
        for name, leaf in self.flat.items():
            if requires_grad:
                group, a, b, size = self.spans[name]
                leaf.requires_grad_(True)
                leaf.grad = self.grad[group][:, a:b].view(leaf.shape[0], *size)

    def views(self, data: Mapping[bool, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Every parameter as a view into ``data``, tensors laid out as :attr:`data` (a
        gathered subset of the modules, say)."""
        out = {}
        for name, (group, a, b, size) in self.spans.items():
            block = data[group]
            out[name] = block[:, a:b].view(block.shape[0], *size)
        return out

    @property
    def params(self) -> dict[str, torch.Tensor]:
        """Every layer's parameters (a leading axis of K, or 1 for a shared torso's)."""
        return self.flat

    def parameters(self) -> list[torch.Tensor]:
        """The leaf tensors, in layout order (what the optimiser updates)."""
        return list(self.flat.values())

    def stacked(self, name: str) -> bool:
        """Whether a parameter has one slice per module (else one shared by all)."""
        return not self.shared or name in self.shape.head()

    # -- forward ----------------------------------------------------------------------------

    def forward(
        self,
        vec: torch.Tensor,
        img: torch.Tensor | None,
        flat: Mapping[str, torch.Tensor] | None = None,
        img_rows: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Q-values, ``(K, B, actions)``, of ``vec`` (K × B × width) and ``img`` (K × B × C × H
        × W, uint8); ``flat``: another set of flat tensors (the target's, a slice).

        ``img_rows`` (a shared torso's, lifted modules): ``img`` holds T versions of one
        minibatch (T × B × …), the torso runs on each once, and head ``k`` reads version
        ``img_rows[k]``."""
        p = self.flat if flat is None else flat
        x = vec
        if self.shape.image is not None:
            assert img is not None
            features = self._cnn(img, p)
            if vec.shape[0] != features.shape[0]:
                vec = vec.expand(features.shape[0], -1, -1)
            x = torch.cat([features, vec], dim=2)
        last = self.shape.layers
        for i in range(last + 1):
            if i == last and img_rows is not None:
                x = x.index_select(0, img_rows)
            x = torch.matmul(x, p[f"fc{i}.weight"]) + p[f"fc{i}.bias"]
            if i < last:
                x = F.relu(x)
        return x

    def _cnn(self, img: torch.Tensor, p: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """The CNN's features, ``(K, B, F)``: grouped convolutions, one group per module."""
        k_mod, batch = img.shape[0], img.shape[1]
        x = img.to(torch.float32) / self.shape.image_high
        groups = p["conv0.weight"].shape[0]  # K, or 1: a shared torso (or one module)
        if groups == 1:
            x = x.reshape(k_mod * batch, *img.shape[2:])
        else:
            x = x.transpose(0, 1).reshape(batch, k_mod * img.shape[2], *img.shape[3:])
        for i in range(len(CONV_CHANNELS)):
            w, b = p[f"conv{i}.weight"], p[f"conv{i}.bias"]
            x = F.conv2d(x, w.reshape(-1, *w.shape[2:]), b.reshape(-1), groups=groups)
            x = F.relu(x)
            if i == 0:
                x = F.max_pool2d(x, 2)
        if groups == 1:
            return x.reshape(k_mod, batch, -1)
        return x.reshape(batch, k_mod, -1).transpose(0, 1)

    def slice_flat(self, k: int) -> dict[str, torch.Tensor]:
        """Module ``k``'s parameters with a leading axis of 1 (a forward for it alone): views,
        made once, that follow the in-place updates."""
        found = self._slices.get(k)
        if found is None:
            with torch.no_grad():
                found = {n: (t[k : k + 1] if self.stacked(n) else t.detach())
                         for n, t in self.flat.items()}  # fmt: skip
            self._slices[k] = found
        return found

    def add_modules(self, rows: dict[str, torch.Tensor]) -> None:
        """More modules: each stacked parameter grown by ``rows`` (new modules × its shape;
        a shared torso stays as it is)."""
        added = len(next(iter(rows.values())))
        with torch.no_grad():
            block = torch.zeros((added, self.data[True].shape[1]), device=self.device)
            for name, (group, a, b, _size) in self.spans.items():
                if group:
                    block[:, a:b] = rows[name].reshape(added, -1)
            self.data[True] = torch.cat([self.data[True], block])
        self._bind(requires_grad=bool(self.grad))
        self.n_modules += added
        self._slices.clear()  # views of the old tensors

    # -- one module's arrays ----------------------------------------------------------------

    def module_arrays(self, k: int) -> dict[str, np.ndarray]:
        """Module ``k``'s whole network as numpy arrays (a shared torso: a copy of it)."""
        out = {}
        for name, t in self.params.items():
            piece = t[k] if self.stacked(name) else t[0]
            out[name] = piece.detach().to("cpu").numpy().copy()
        return out

    def load_module(self, k: int, arrays: Mapping[str, np.ndarray]) -> None:
        """Put a whole network into module ``k``'s slice (a shared torso: into the torso)."""
        with torch.no_grad():
            for name, t in self.params.items():
                value = torch.as_tensor(np.asarray(arrays[name]), device=self.device)
                t[k if self.stacked(name) else 0].copy_(value)

    def copy_from(self, other: StackedQ, tau: float = 1.0) -> None:
        """``self += tau (other − self)``: a target network's update (1: a copy)."""
        with torch.no_grad():
            for g, t in self.data.items():
                if tau >= 1.0:
                    t.copy_(other.data[g])
                else:
                    t.lerp_(other.data[g], tau)

    def clone(self) -> StackedQ:
        """An independent copy (the target network), without gradients."""
        twin = object.__new__(StackedQ)
        twin.shape, twin.n_modules, twin.shared = self.shape, self.n_modules, self.shared
        twin.device, twin.spans = self.device, self.spans
        twin.data = {g: t.detach().clone() for g, t in self.data.items()}
        twin._bind(requires_grad=False)
        twin._slices = {}
        return twin
