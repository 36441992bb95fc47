"""Short videos of a run, as GIF or MP4: the shared writer, and the hexapod's :class:`Recorder`.

:func:`write_video` writes any sequence of equal-sized RGB frames: a GIF with
Pillow (installed with matplotlib, the ``plot`` extra), written whole by
:func:`~rltops.fileio.atomic_write_bytes`; an MP4 by piping the raw frames to
an ``ffmpeg`` program on the PATH, into a temporary beside the target that is
renamed over it once complete.  :class:`Recorder` films the hexapod's
TinyRenderer frames (headless) with a caption; every other world is filmed by
:class:`rltops.render.frames.Film`, its picture beside the TR-tree.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rltops.errors import CommandLineError, RltopsError, UsageError
from rltops.fileio import atomic_write_bytes, file_mode, writable_file

__all__ = ["Recorder", "side_by_side", "video_target", "write_video"]


def video_target(path: str | Path) -> Path:
    """``path`` checked before any work: a .gif or an .mp4, ffmpeg for an MP4, Pillow for both."""
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise CommandLineError(f"--video: write a .gif or an .mp4, not {target.name!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise UsageError("--video: an .mp4 needs ffmpeg on the PATH; write a .gif instead")
    try:
        import PIL.Image  # noqa: F401
    except ImportError:
        raise UsageError("--video needs Pillow: pip install 'rltops[plot]'") from None
    return writable_file(target, "--video")  # not a folder, its folder writable: before the run


def write_video(
    path: str | Path, frames: Sequence[np.ndarray], *, fps: int, hold: float = 0.0
) -> Path:
    """Write equal-sized H×W×3 uint8 ``frames`` at ``fps`` as a GIF or an MP4 (by the suffix),
    the last one shown ``hold`` seconds longer; returns the path."""
    target = video_target(path)
    if not len(frames):
        raise UsageError("--video: no frames were recorded")
    target.parent.mkdir(parents=True, exist_ok=True)
    extra = max(0, round(hold * fps))
    if target.suffix.lower() == ".gif":
        from PIL import Image

        step = 10 * max(1, round(100 / fps))  # a GIF counts in hundredths of a second
        durations = [step] * len(frames)
        durations[-1] += 10 * round(hold * 100)
        # each frame's own palette by the fast octree (Pillow's default median cut is 6x slower)
        octree = Image.Quantize.FASTOCTREE
        images = (Image.fromarray(f[..., :3]).quantize(256, method=octree) for f in frames)
        first = next(images)
        gif = io.BytesIO()
        first.save(
            gif,
            format="GIF",
            save_all=True,
            append_images=images,
            duration=durations if len(frames) > 1 else durations[0],
            loop=0,
        )
        atomic_write_bytes(target, gif.getvalue())
    else:
        _write_mp4(target, frames, fps=fps, extra=extra)
    return target


def _write_mp4(target: Path, frames: Sequence[np.ndarray], *, fps: int, extra: int) -> None:
    """Pipe the raw frames to ffmpeg (H.264, yuv420p, padded to even sizes) into a temporary
    beside ``target``, renamed over it once ffmpeg has finished."""
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise UsageError("--video: an .mp4 needs ffmpeg on the PATH; write a .gif instead")
    height, width = frames[0].shape[:2]
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=target.parent)
    os.close(fd)
    command = [
        ffmpeg, "-y", "-loglevel", "error",
        "-f", "rawvideo", "-vcodec", "rawvideo", "-s", f"{width}x{height}",
        "-pix_fmt", "rgb24", "-framerate", str(fps), "-i", "pipe:",
        "-vf", "pad=width=ceil(iw/2)*2:height=ceil(ih/2)*2",
        "-vcodec", "h264", "-pix_fmt", "yuv420p", tmp,
    ]  # fmt: skip
    try:
        with tempfile.TemporaryFile() as errors:
            proc = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=errors)
            assert proc.stdin is not None
            try:
                for i in range(len(frames) + extra):
                    frame = np.ascontiguousarray(frames[min(i, len(frames) - 1)][..., :3])
                    if frame.shape[:2] != (height, width):
                        raise RltopsError(
                            f"--video: frame {i} is {frame.shape[1]}x{frame.shape[0]}, "
                            f"not {width}x{height}"
                        )
                    proc.stdin.write(frame.astype(np.uint8, copy=False).tobytes())
            except BrokenPipeError:
                pass  # ffmpeg stopped early: its exit code and message say why
            except BaseException:
                proc.kill()  # no partial film encoded after an error or an interrupt
                raise
            finally:
                with contextlib.suppress(BrokenPipeError):
                    proc.stdin.close()
                code = proc.wait()
            if code != 0:
                errors.seek(0)
                lines = errors.read().decode("utf-8", "replace").strip().splitlines()
                raise RltopsError(
                    f"ffmpeg failed to write {target.name}: {lines[-1] if lines else f'exit {code}'}"
                )
        os.chmod(tmp, file_mode(target))  # the target's mode, or a new file's 0o666 & ~umask
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)  # on disk before it takes the target's name
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def side_by_side(left: Any, right: Any | None) -> Any:
    """The PIL image ``left`` with ``right`` (as high) pasted to its right, a 2-pixel grey line
    between; ``left`` itself when ``right`` is None."""
    from PIL import Image

    if right is None:
        return left
    w, h = left.size
    image = Image.new("RGB", (w + 2 + right.size[0], h), (200, 200, 200))
    image.paste(left, (0, 0))
    image.paste(right, (w + 2, 0))
    return image


class Recorder:
    """Collects captioned frames from an environment's simulator at ``fps`` frames per second.

    With a ``panel`` (a :class:`rltops.render.frames.TreePanel` as high as the
    frames), each frame has the TR-tree beside it, :attr:`node` highlighted.
    """

    def __init__(
        self,
        env: Any,
        path: str | Path,
        *,
        fps: int = 15,
        width: int = 320,
        height: int = 240,
        panel: Any = None,
    ) -> None:
        self.path = video_target(path)
        self.env = env
        self.fps = fps
        self.width, self.height = width, height
        self.caption = ""
        self.node: int | None = None
        """The tree node to highlight in the next frames (the caller sets it every step)."""
        self.panel = panel
        self.frames: list[np.ndarray] = []
        every = round(1.0 / (fps * env.gait.control_dt))
        self._every = max(1, every)
        self._tick = 0

    def __call__(self) -> None:
        """The simulator's per-control-step hook: keep every ``k``-th frame."""
        if self._tick % self._every == 0:
            self.frames.append(self._captioned(self.env.sim.frame(self.width, self.height)))
        self._tick += 1

    def _captioned(self, rgb: np.ndarray) -> np.ndarray:
        from PIL import Image, ImageDraw

        image = Image.fromarray(rgb)
        draw = ImageDraw.Draw(image)
        draw.rectangle([0, 0, self.width, 16], fill=(0, 0, 0))
        draw.text((4, 2), self.caption, fill=(255, 255, 255))
        if self.panel is not None:
            image = side_by_side(image, self.panel.image(self.node))
        return np.asarray(image)

    def save(self) -> Path:
        """Write the frames as a GIF (Pillow) or an MP4 (ffmpeg); returns the path."""
        return write_video(self.path, self.frames, fps=self.fps)
