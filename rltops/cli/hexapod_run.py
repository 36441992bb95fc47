"""``rltops run`` on the hexapod: a greedy episode in DIRECT mode or a GUI, maybe filmed."""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from rltops.envs import make_environment
from rltops.envs.hexapod.env import HexapodWorld
from rltops.exec.contract import ExecutorConfig
from rltops.exec.core import Engine
from rltops.exec.evaluate import greedy_episode, walk_distance
from rltops.exec.factory import make_executor
from rltops.learning import QLibrary
from rltops.model import Domain
from rltops.render.frames import TreePanel, active_node
from rltops.render.video import Recorder

__all__ = ["run_greedy"]


def run_greedy(args: argparse.Namespace, domain: Domain, goal: str, library: QLibrary) -> int:
    """Follow the TR-tree and each TOP's greedy action from a seeded start; print every step."""
    video = getattr(args, "video", None)
    gui = bool(getattr(args, "gui", False))
    made = make_environment(domain, gui=gui, markers=video is not None)  # the registry's road
    assert isinstance(made, HexapodWorld)
    env: HexapodWorld = made
    try:
        executor = make_executor(
            domain,
            goal,
            env,
            ExecutorConfig(epsilon=0.0, engine=Engine.PYTHON),
            library=library,
            rng=args.seed,
        )
        recorder = Recorder(env, video) if video is not None else None
        if recorder is not None and executor.tree is not None:  # the tree beside, its node lit
            recorder.panel = TreePanel(executor.tree, recorder.height)

        def hook() -> None:
            if recorder is not None:
                recorder()
            if gui:
                env.sim.follow()
                time.sleep(env.gait.control_dt)

        if recorder is not None or gui:
            env.on_control(hook)

        def show(step: int, top: str, obs: object) -> None:
            if recorder is not None:
                recorder.caption = f"{domain.name}: {top}  (step {step})"
                if executor.tree is not None:  # the tree beside the frames: this node lit
                    atoms = env.atoms(obs)  # type: ignore[arg-type]
                    recorder.node = active_node(executor.tree, atoms, top)
            pose = obs.pose  # type: ignore[attr-defined]
            feats = "  ".join(
                f"{name} {d:.2f} m {math.degrees(b):+5.0f}°"
                for name, (d, b) in zip(env.task.beacons, obs.features, strict=True)  # type: ignore[attr-defined]
            )
            print(
                f"{step:4d}  x {pose.x:+.2f} y {pose.y:+.2f} heading "
                f"{math.degrees(pose.yaw):+5.0f}°  {feats}  {top}"
            )

        if env.mode == "legs":
            seconds = args.max_steps * env.gait.move_time
            dist = walk_distance(executor, seconds=seconds, on_step=show)
            print(f"walked {dist:+.3f} m along the start heading in {seconds:.1f} simulated s")
            code = 0 if dist > 0 else 1
        else:
            obs = env.reset(np.random.default_rng(args.seed), avoid=executor.goal.condition)
            print(
                "beacons: "
                + ", ".join(
                    f"{n} at ({x:+.2f}, {y:+.2f})"
                    for n, (x, y) in zip(env.task.beacons, env.beacons, strict=True)
                )
            )
            ep = greedy_episode(executor, obs, max_steps=args.max_steps, on_step=show)
            status = "reached the goal" if ep.reached else "did NOT reach the goal"
            print(f"{ep.length} primitives: {status} {goal}")
            code = 0 if ep.reached else 1
            if recorder is not None and ep.reached and executor.tree is not None:
                recorder.node = executor.tree.root
        if recorder is not None:
            recorder.caption = f"{domain.name}: done"
            for _ in range(recorder.fps // 2):
                recorder()
            print(f"wrote {recorder.save()} ({len(recorder.frames)} frames)")
        return code
    finally:
        env.close()
