"""Double DQN for K stacked modules: one batched loss, per-module Adam and gradient clipping.

One update of every module at once, each from its own minibatch (K × B rows):

* target ``y = Σ γ^j r_j + γ^m · Q_target(s_m, argmax_a Q_online(s_m, a))`` (double DQN,
  van Hasselt et al. 2016; ``γ^m`` is 0 where the TOP's episode ended within the n steps);
* Huber loss (δ = 1) of ``Q_online(s, a)`` against ``y``, averaged over each module's rows and
  summed over the modules, so one backward pass gives every module its own gradient;
* each module's gradient clipped to norm ``dqn_grad_clip`` on its own, and Adam (Kingma & Ba)
  run elementwise with a step count per module: a module that had nothing to learn from is
  left exactly as it was, so the K stacked modules move exactly as K separate ones would
  (a shared torso is one parameter: clipped and counted as one).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from rltops.exec.neural.networks import StackedQ

__all__ = ["ADAM_BETAS", "ADAM_EPS", "Batch", "DoubleDQN"]

ADAM_BETAS = (0.9, 0.999)
"""Adam's moment decays (torch's and SB3's defaults)."""
ADAM_EPS = 1e-8
"""Adam's ε (torch's default)."""
_LAYOUT_WARNING = "grad and param do not obey the gradient layout contract"
"""torch's note that a gradient is not laid out as a lone tensor would be (ours are views into
one tensor per group, :attr:`StackedQ.grad`): the gradients are the same."""


@dataclass(frozen=True, eq=False)
class Batch:
    """One update's tensors, K × B each (images K × B × C × H × W or None)."""

    vec: torch.Tensor
    img: torch.Tensor | None
    action: torch.Tensor
    returns: torch.Tensor
    discount: torch.Tensor
    next_vec: torch.Tensor
    next_img: torch.Tensor | None
    active: torch.Tensor
    """K floats: 1 for a module that learns from this batch, 0 for padding."""
    weight: torch.Tensor | None = None
    """K × B: which rows each module learns from (one minibatch shared by every module, a
    shared torso's); None: every row of its own minibatch."""
    img_rows: torch.Tensor | None = None
    """With a shared torso and lifted modules: the images are T relabelled versions of the
    one minibatch, and module ``k`` reads version ``img_rows[k]`` (K); else None."""
    next_img_rows: torch.Tensor | None = None
    """The same for the next images (None where they are each module's own, K × B)."""


class DoubleDQN:
    """The online and target networks of K modules and their one update."""

    def __init__(self, online: StackedQ, *, lr: float, grad_clip: float, tau: float) -> None:
        self.online = online
        self.target = online.clone()
        self.lr = lr
        self.grad_clip = grad_clip
        self.tau = tau
        self._m = {g: torch.zeros_like(t) for g, t in online.data.items()}
        self._v = {g: torch.zeros_like(t) for g, t in online.data.items()}
        """Adam's moments, laid out as the parameters' groups (:attr:`StackedQ.data`)."""
        self.steps = np.zeros(online.n_modules, dtype=np.int64)
        """Adam's step count per module."""
        self.torso_steps = 0
        """A shared torso's step count (updates in which any module learnt)."""
        self.updates = 0
        self.target_updates = 0
        self._decays: dict[bytes, tuple[torch.Tensor, ...]] = {}
        """Adam's per-module decays (K × 1 columns), per set of learning modules."""
        self.tie: torch.Tensor | None = None
        """Each module's group where modules are tied (lifted: one network per group), else
        None; tied modules' gradients are summed and they take one Adam step together."""
        self._n_groups = 0

    def reset_module(self, k: int) -> None:
        """Forget module ``k``'s optimiser state (its slice was replaced)."""
        with torch.no_grad():
            self._m[True][k].zero_()
            self._v[True][k].zero_()
        self.steps[k] = 0

    def tie_modules(self, groups: np.ndarray | None) -> None:
        """Tie modules by group (``groups[k]``: module k's; None: none tied).  Tied modules
        must hold equal parameters and optimiser state (:meth:`copy_module`); summed
        gradients and one step keep them equal, bit for bit."""
        if groups is None or len(set(groups.tolist())) == len(groups):
            self.tie, self._n_groups = None, 0
            return
        if len(groups) != self.online.n_modules:
            raise ValueError(f"{len(groups)} groups for {self.online.n_modules} modules")
        self.tie = torch.as_tensor(np.asarray(groups, dtype=np.int64), device=self.online.device)
        self._n_groups = int(groups.max()) + 1

    def copy_module(self, src: int, dst: int) -> None:
        """Module ``dst`` made a copy of module ``src``: its own parameters in the online and
        target networks, Adam's moments and step count (a tied group's new member)."""
        with torch.no_grad():
            for holder in (self.online.data, self.target.data, self._m, self._v):
                holder[True][dst].copy_(holder[True][src])
        self.steps[dst] = self.steps[src]

    def _tied(self, active: torch.Tensor) -> torch.Tensor:
        """Every tied group's gradients summed into each member, and the members of a group
        any of which learnt all marked active (so all take the one step)."""
        tie = self.tie
        assert tie is not None
        grad = self.online.grad[True]
        summed = grad.new_zeros((self._n_groups, grad.shape[1])).index_add_(0, tie, grad)
        grad.copy_(summed.index_select(0, tie))
        on = active.new_zeros(self._n_groups).index_add_(0, tie, active) > 0
        return on.index_select(0, tie).to(active.dtype)

    def add_modules(self, rows: dict[str, torch.Tensor]) -> None:
        """More modules (their stacked parameters ``rows``, new modules × shape) in the online
        and target networks, with Adam's moments and steps at zero."""
        self.online.add_modules(rows)
        self.target.add_modules(rows)
        added = len(next(iter(rows.values())))
        for moments in (self._m, self._v):
            old = moments[True]
            moments[True] = torch.cat([old, old.new_zeros((added, old.shape[1]))])
        self.steps = np.concatenate([self.steps, np.zeros(added, dtype=np.int64)])
        self._decays.clear()

    def losses(self, batch: Batch) -> torch.Tensor:
        """Each module's Huber loss over its rows (K), with gradients to the online network.

        A module with nothing to learn from (a TOP whose pre-image held for no stored
        transition) gets a gradient of 0.  Without a CNN it is computed with the rest and its
        loss weighted by 0 — the batched matrix products give every module's rows the same
        values whoever else is in the batch, so this is what gathering it out gives, without
        the gathers — unless most modules rest; with a CNN (grouped convolutions, whose values
        depend on the groups) the learning modules' slices are always gathered out.  The
        online network's forward over s carries gradients, its forward over s' (the
        double-DQN argmax) and the target's do not, so the backward pass runs over the B rows
        of s alone."""
        net = self.online
        k_mod = net.n_modules
        on = batch.active.to("cpu").numpy() > 0
        gather = not (on.all() or net.shared) and (
            net.shape.image is not None or 2 * int(on.sum()) <= k_mod
        )
        pick = torch.from_numpy(np.flatnonzero(on)).to(net.device) if gather else None
        online, target = net.flat, self.target.flat
        vec, img, nvec, nimg = batch.vec, batch.img, batch.next_vec, batch.next_img
        action, returns, discount = batch.action, batch.returns, batch.discount
        weight = batch.weight
        if pick is not None:  # the learning modules' slices, and their rows

            def rows(t: torch.Tensor) -> torch.Tensor:
                return t if t.shape[0] == 1 else t.index_select(0, pick)

            online = {n: t.index_select(0, pick) for n, t in online.items()}
            target = self.target.views({g: rows(t) for g, t in self.target.data.items()})
            vec, nvec, action = rows(vec), rows(nvec), rows(action)
            returns, discount = rows(returns), rows(discount)
            img = None if img is None else rows(img)
            nimg = None if nimg is None else rows(nimg)
            weight = None if weight is None else rows(weight)
        rows_of = batch.img_rows  # a shared torso's: never gathered (pick is None)
        q = net.forward(vec, img, online, rows_of)  # K' × B × actions (heads broadcast)
        lead = q.shape[0]
        taken = q.gather(2, action.expand(lead, -1).unsqueeze(2)).squeeze(2)
        with torch.no_grad():
            detached = {n: t.detach() for n, t in online.items()}
            next_of = batch.next_img_rows
            best = net.forward(nvec, nimg, detached, next_of).argmax(dim=2, keepdim=True)
            value = net.forward(nvec, nimg, target, next_of)
            if value.shape[0] != lead:
                value = value.expand(lead, -1, -1)
            if best.shape[0] != lead:
                best = best.expand(lead, -1, -1)
            y = returns + discount * value.gather(2, best).squeeze(2)
        huber = F.smooth_l1_loss(taken, y.expand_as(taken), reduction="none")
        if weight is None:
            loss = huber.mean(dim=1)
        else:
            loss = (huber * weight).sum(dim=1) / weight.sum(dim=1).clamp(min=1.0)
        if pick is not None:
            return torch.zeros(k_mod, dtype=loss.dtype, device=loss.device).index_put((pick,), loss)
        return loss * batch.active

    def update(self, batch: Batch) -> torch.Tensor:
        """One gradient step of every active module; returns the K losses (detached)."""
        net = self.online
        for grad in net.grad.values():
            grad.zero_()
        losses = self.losses(batch)
        with warnings.catch_warnings():  # each .grad is a view into its group's tensor
            warnings.filterwarnings("ignore", message=_LAYOUT_WARNING, category=UserWarning)
            losses.sum().backward()  # type: ignore[no-untyped-call]
        active = batch.active.detach()
        if self.tie is not None:
            active = self._tied(active)
        self._adam(active, self._clip_scale())
        self.updates += 1
        return losses.detach()

    def _clip_scale(self) -> torch.Tensor:
        """Per-module factors bringing each gradient's norm to at most ``grad_clip`` (K); a
        shared torso: one norm over everything, as one network would be clipped."""
        net = self.online
        k_mod = net.n_modules
        if self.grad_clip <= 0:
            return torch.ones(k_mod, dtype=torch.float32, device=net.device)
        own = torch.zeros(k_mod, dtype=torch.float32, device=net.device)
        shared = torch.zeros((), dtype=torch.float32, device=net.device)
        squares = {g: grad.pow(2) for g, grad in net.grad.items()}
        for group, a, b, _size in net.spans.values():  # layer by layer, as one network's norm
            g2 = squares[group][:, a:b].sum(dim=1)
            if group:
                own += g2
            else:
                shared += g2.sum()
        if net.shared:
            total = (own.sum() + shared).sqrt()
            return torch.clamp(self.grad_clip / (total + 1e-6), max=1.0).expand(k_mod)
        return torch.clamp(self.grad_clip / (own.sqrt() + 1e-6), max=1.0)

    def _adam(self, active: torch.Tensor, scale: torch.Tensor) -> None:
        """Adam with a step count per module, in place.  An inactive module's gradient is 0
        and its decays and step are 1 and 0, so its moments and weights stay exactly as they
        were.  (``v + 1e-30`` under the root: the same values, and no slow √0.)"""
        net = self.online
        b1, b2 = ADAM_BETAS
        on = active.to("cpu").numpy() > 0
        if not on.any():
            return
        self.steps[on] += 1
        self.torso_steps += 1
        t = np.maximum(self.steps, 1).astype(np.float64)
        dev = net.device

        key = on.tobytes()
        decays = self._decays.get(key)
        if decays is None:  # per set of learning modules: their decays (1 and 0 at rest)
            table = np.stack([np.where(on, b1, 1.0), np.where(on, 1.0 - b1, 0.0),
                              np.where(on, b2, 1.0), np.where(on, 1.0 - b2, 0.0)])  # fmt: skip
            decays = torch.from_numpy(table.astype(np.float32)).to(dev).unsqueeze(2).unbind(0)
            if len(self._decays) < 64:
                self._decays[key] = decays
        d1, s1, d2, s2 = decays
        now = np.stack([np.sqrt(1.0 - b2**t), np.where(on, -self.lr / (1.0 - b1**t), 0.0)])
        root, step = torch.from_numpy(now.astype(np.float32)).to(dev).unsqueeze(2).unbind(0)
        ts = float(self.torso_steps)
        clipped = bool((scale < 1.0).any())  # else g × 1 is g: a pass over everything saved
        with torch.no_grad():
            for group, p in net.data.items():
                g, m, v = net.grad[group], self._m[group], self._v[group]
                if group:  # one slice per module: its own decays and step
                    if clipped:
                        g.mul_(scale.reshape(-1, 1))
                    m.mul_(d1).add_(g * s1)
                    v.mul_(d2).add_(g * g * s2)
                    denom = v.add(1e-30).sqrt_().div_(root).add_(ADAM_EPS)
                    p.addcdiv_(m * step, denom)
                else:  # a shared torso: one network's Adam
                    if clipped:
                        g.mul_(scale[0])
                    m.mul_(b1).add_(g, alpha=1.0 - b1)
                    v.mul_(b2).addcmul_(g, g, value=1.0 - b2)
                    denom = v.add(1e-30).sqrt_().div_(math.sqrt(1.0 - b2**ts)).add_(ADAM_EPS)
                    p.addcdiv_(m, denom, value=-self.lr / (1.0 - b1**ts))

    def update_target(self) -> None:
        """``target += τ (online − target)`` (τ = 1: a copy)."""
        self.target.copy_from(self.online, self.tau)
        self.target_updates += 1
