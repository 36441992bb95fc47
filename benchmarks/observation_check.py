"""What the NaN/±inf check of every observation costs (issue 30): side by side in one run.

Gymnasium's MountainCar-v0 wrapped as rltops wraps it (``ContinuousGymnasiumEnv``, the
labeller left out), stepped in blocks of ``--steps`` with the check on and off, the blocks
alternating ``--repeat`` times (best block of each, the cyclic collector paused: on a
loaded machine only many short alternating blocks compare), and the check alone on a
2-value observation.  The check is one Python sum of the observation's values per step
(``GymnasiumEnv._check_finite``); the same sum guards a bins grid's ``cell`` and the
continuous executor's feature values.

Run: ``.venv/bin/python benchmarks/observation_check.py [--steps N] [--repeat R]``
"""

from __future__ import annotations

import argparse
import gc
import time

import gymnasium
import numpy as np

from rltops.envs.features import RealFeature
from rltops.gym.environment import ContinuousGymnasiumEnv


def _no_atoms(_observation: object) -> list[str]:
    """A labeller that reports nothing: the step alone is timed."""
    return []


def _steps(env: ContinuousGymnasiumEnv, n: int) -> float:
    """Microseconds per step over ``n`` steps (resets when an episode ends, untimed apart)."""
    env.reset(0)
    gc.disable()
    try:
        start = time.perf_counter()
        for i in range(n):
            if env.episode_over:
                env.reset()
            env.step(i % 3)
        return (time.perf_counter() - start) / n * 1e6
    finally:
        gc.enable()


def main() -> None:
    """Print the markdown table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5_000)
    parser.add_argument("--repeat", type=int, default=40)
    args = parser.parse_args()
    features = [RealFeature("position", -1.2, 0.6), RealFeature("velocity", -0.07, 0.07)]
    env = ContinuousGymnasiumEnv(
        gymnasium.make("MountainCar-v0"), _no_atoms, features=features, predicates=["p"]
    )
    on: list[float] = []
    off: list[float] = []
    for _ in range(args.repeat):
        env._box = True
        on.append(_steps(env, args.steps))
        env._box = False
        off.append(_steps(env, args.steps))
    x = np.array([-0.5, 0.01], dtype=np.float32)
    n = 200_000
    start = time.perf_counter()
    for _ in range(n):
        env._check_finite(x)
    alone = (time.perf_counter() - start) / n * 1e6
    print(f"| MountainCar-v0 step | µs per step (best of {args.repeat}) |")
    print("| --- | --- |")
    print(f"| with the check | {min(on):.2f} |")
    print(f"| without it | {min(off):.2f} |")
    print(f"| the check alone | {alone:.2f} |")
    print(f"\ncost: {100 * (min(on) - min(off)) / min(off):+.1f} % of a step")


if __name__ == "__main__":
    main()
