"""The neural engine: a TOP's behaviour learnt by a network, concurrently, from relabelled replay.

``--learner dqn`` (:func:`rltops.exec.factory.make_executor`) runs
:class:`~rltops.exec.neural.executor.NeuralExecutor`: one double-DQN network per TOP (or one
shared torso with a head per TOP), all K updated in one batched forward and backward pass
from one replay whose transitions carry their labelled atoms, so every TOP whose pre-image
held learns from every step (docs/deep.md).

Only this package imports torch, and lazily: importing it (or :mod:`.spaces`, the numpy
description of observation spaces, or :mod:`.replay`) loads no torch; the executor, the
networks and the learner do.  ``pip install 'rltops[deep]'``.
"""

from __future__ import annotations

__all__: list[str] = []
