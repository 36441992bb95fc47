"""rl-baselines3-zoo hyper-parameters the benchmarks share (read at commit 22e3ff2; values
only, none of the zoo's code).

Imported by the benchmark scripts as ``benchmarks.zoo``; not part of the ``rltops`` package.
"""

from __future__ import annotations

from typing import Any

ZOO_DQN: dict[str, Any] = {
    "learning_rate": 4e-3,
    "batch_size": 128,
    "buffer_size": 10_000,
    "learning_starts": 1000,
    "gamma": 0.98,
    "target_update_interval": 600,
    "train_freq": 16,
    "gradient_steps": 8,
    "exploration_fraction": 0.2,
    "exploration_final_eps": 0.07,
    "policy_kwargs": {"net_arch": [256, 256]},
}
"""hyperparams/dqn.yml, ``MountainCar-v0`` (tuned; n_timesteps 1.2e5): dqn.yml has no MiniGrid
entry, and this is its tuned discrete task whose only signal is reaching a goal."""

ZOO_PPO_MINIGRID: dict[str, Any] = {
    "n_steps": 128,
    "batch_size": 64,
    "gae_lambda": 0.95,
    "gamma": 0.99,
    "n_epochs": 10,
    "ent_coef": 0.0,
    "learning_rate": 2.5e-4,
    "clip_range": 0.2,
}
"""hyperparams/ppo.yml, ``minigrid-defaults`` (``MiniGrid-DoorKey-5x5-v0``,
``MiniGrid-Unlock-v0``, ``MiniGrid-KeyCorridorS3R1-v0``; n_envs 8, normalize true); the
FourRooms entry is the same with ``n_steps`` 512."""
