"""``rltops run --video`` on every world but the hexapod: the greedy path filmed beside its TR-tree.

:func:`filmed_environment` checks the target and builds the world so that it
can draw itself (a factory that takes a ``render_mode`` run-time option, as
Gymnasium's does, is asked for ``"rgb_array"``); :func:`film_path` replays the
greedy path state by state through a :class:`~rltops.render.frames.Film`
before anything is printed, so a world that cannot be filmed stops the run
with one line; the caller writes the video last (:meth:`PendingVideo.write`).
The hexapod films its own simulator frames (:mod:`rltops.cli.hexapod_run`).
"""

from __future__ import annotations

import inspect
import os
import sys
from pathlib import Path
from typing import Any

from rltops.envs import Env, make_environment, settable
from rltops.envs.registry import environment_factory
from rltops.errors import UsageError
from rltops.exec.contract import Executor, GreedyPath
from rltops.exec.executor import PlanExecutor
from rltops.model import Domain
from rltops.render.frames import FPS, HOLD, Film, world_frames
from rltops.render.video import video_target

__all__ = [
    "PendingVideo",
    "executor_film",
    "film_path",
    "filmed_environment",
    "note_text_tree",
]


def filmed_environment(domain: Domain, target: str | Path) -> Env[Any]:
    """The domain's world, made to be filmed into ``target`` (checked first: suffix, ffmpeg,
    Pillow); a factory that takes ``render_mode`` is asked for ``"rgb_array"`` frames."""
    video_target(target)
    # pygame (which draws Gymnasium's toy-text frames) opens a sound device when it starts and
    # complains on stderr where there is no sound server: a film is silent anyway
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    binding = domain.environment
    factory = environment_factory(binding.name) if binding is not None else None
    takes = factory is not None and "render_mode" in _parameters(factory)
    return make_environment(domain, render_mode="rgb_array") if takes else make_environment(domain)


def _parameters(factory: Any) -> tuple[str, ...]:
    try:
        return tuple(inspect.signature(factory).parameters)
    except (TypeError, ValueError):
        return ()


class PendingVideo:
    """A filmed run waiting to be written once the path has been printed."""

    def __init__(self, film: Film, target: str | Path) -> None:
        self.film = film
        self.target = Path(target)

    def write(self) -> Path:
        """Write the GIF or MP4 and say so on stdout."""
        path = self.film.save(self.target, fps=FPS, hold=HOLD)
        frames = self.film.frames
        height, width = frames.shape[:2]
        print(f"wrote {path} ({len(frames)} frames of {width}x{height})")
        return path


def film_path(
    target: str | Path, domain: Domain, env: Env[Any], executor: PlanExecutor, path: GreedyPath
) -> PendingVideo:
    """Film ``path`` (a tabular greedy path) by putting the world in each of its states in
    turn: one frame per state, the last one held; a note on stderr if the tree is drawn as text."""
    if not settable(env):
        raise UsageError(f"--video: {env!r} cannot be put in the path's states (no set_state)")
    film = executor_film(domain, env, executor)
    for i, state in enumerate(path.states):
        observation = env.set_state(state)
        if i < len(path.tops):
            film.on_step(i, path.tops[i], observation)
        else:
            film.end(i, observation, reached=path.reached)
    note_text_tree(film)
    return PendingVideo(film, target)


def executor_film(domain: Domain, env: Any, executor: Executor) -> Film:
    """A film of ``executor``'s run in ``env``: the world's pictures beside its tree."""
    return Film(
        world_frames(env, goal=executor.goal.condition),
        executor.tree,
        env.atoms,
        tops=[t.name for t in executor.tops],
        title=f"{domain.name}: {executor.goal.name}",
    )


def note_text_tree(film: Film) -> None:
    """Once the frames are drawn: a note on stderr if the tree had to be drawn as text."""
    if film.panel is not None and film.panel.kind == "text":
        print(
            f"note: --video draws the TR-tree as text ({film.panel.why_text}); "
            "install Graphviz for the drawn tree",
            file=sys.stderr,
        )
