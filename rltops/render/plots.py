"""Learning curves: cumulative trial length against trial, mean over runs with a 95 % band.

Plain arrays in (``runs × trials`` cumulative primitive steps), pictures out,
written atomically.  matplotlib is imported only when a picture is drawn; without
it the functions draw nothing and return no path.
"""

from __future__ import annotations

import io
import math
import multiprocessing
import os
import signal
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rltops.fileio import atomic_write_bytes

__all__ = ["Painter", "plot_curve", "plot_graph", "plot_steps", "plot_sweep"]

_STYLES: list[Any] = ["-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1))]
_GREYS = ["0.0", "0.25", "0.45", "0.6", "0.3", "0.5"]


def _figure_class() -> Any:
    """matplotlib's ``Figure`` (no pyplot: its import costs more than the drawing), or None."""
    try:
        from matplotlib.figure import Figure
    except ImportError:
        return None
    return Figure


def _mean_band(cumulative: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Trial numbers, the mean over runs, and the 95 % half-width (``None`` for one run)."""
    mean = cumulative.mean(axis=0)
    x = np.arange(1, cumulative.shape[1] + 1)
    half = None
    if cumulative.shape[0] > 1:
        half = 1.96 * cumulative.std(axis=0, ddof=1) / math.sqrt(cumulative.shape[0])
    return x, mean, half


def _figure_bytes(fig: Any, fmt: str) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt)
    return buf.getvalue()


def _write_png_svg(fig: Any, stem: Path) -> list[Path]:
    """Write ``fig`` as ``stem``.png and ``stem``.svg, each atomically: a raster and a vector copy."""
    paths = []
    for fmt in ("png", "svg"):
        path = stem.with_suffix(f".{fmt}")
        atomic_write_bytes(path, _figure_bytes(fig, fmt))
        paths.append(path)
    return paths


def plot_curve(cumulative: np.ndarray, label: str, title: str, path: Path) -> Path | None:
    """One curve (black, grey band) as a PNG at ``path``; ``None`` without matplotlib."""
    figure = _figure_class()
    if figure is None:
        return None
    x, mean, half = _mean_band(cumulative)
    fig = figure(figsize=(6.4, 4.2), dpi=120)
    ax = fig.subplots()
    ax.plot(x, mean, color="black", lw=1.4, label=label)
    if half is not None:
        ax.fill_between(
            x, mean - half, mean + half, color="0.75", alpha=0.6, lw=0, label="95 % band"
        )
    ax.set_xlabel("trial")
    ax.set_ylabel("cumulative primitive steps")
    ax.set_title(title)
    ax.grid(True, color="0.9")
    ax.legend(frameon=False)
    fig.subplots_adjust(left=0.13, right=0.97, top=0.92, bottom=0.12)  # no tight_layout: a draw
    atomic_write_bytes(path, _figure_bytes(fig, "png"))
    return path


def plot_graph(
    cumulatives: Sequence[np.ndarray], labels: Sequence[str], title: str, stem: Path
) -> list[Path]:
    """Several curves in greys and line styles, as ``stem.png`` and ``stem.svg`` (Graph 1's form).

    An empty array (no finished runs) keeps its place in the styles but draws nothing.
    """
    figure = _figure_class()
    if figure is None:
        return []
    fig = figure(figsize=(7.0, 4.6), dpi=130)
    ax = fig.subplots()
    for i, (cum, label) in enumerate(zip(cumulatives, labels, strict=True)):
        if cum.size == 0:
            continue
        x, mean, half = _mean_band(cum)
        grey = _GREYS[i % len(_GREYS)]
        ax.plot(x, mean, color=grey, ls=_STYLES[i % len(_STYLES)], lw=1.5, label=label)
        if half is not None:
            ax.fill_between(x, mean - half, mean + half, color=grey, alpha=0.15, lw=0)
    ax.set_xlabel("trial")
    ax.set_ylabel("cumulative trial length (primitive steps)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, color="0.92")
    ax.legend(frameon=False, loc="upper left")
    fig.subplots_adjust(left=0.12, right=0.97, top=0.88, bottom=0.11)  # no tight_layout: a draw
    return _write_png_svg(fig, stem)


def plot_steps(
    steps: Sequence[np.ndarray], labels: Sequence[str], title: str, stem: Path
) -> list[Path]:
    """Steps per trial on a log scale, as ``stem.png`` and ``stem.svg``: the form of Sutton &
    Barto's Mountain Car curves.  The line is the geometric mean over runs and the band its
    95 % interval (a mean and interval of log steps): a few capped runs would otherwise
    stretch an arithmetic band below zero, where a log axis cannot show it."""
    figure = _figure_class()
    if figure is None:
        return []
    fig = figure(figsize=(7.0, 4.6), dpi=130)
    ax = fig.subplots()
    for i, (runs, label) in enumerate(zip(steps, labels, strict=True)):
        if runs.size == 0:
            continue
        x, mean, half = _mean_band(np.log10(np.maximum(np.asarray(runs, dtype=np.float64), 1.0)))
        grey = _GREYS[i % len(_GREYS)]
        ax.plot(x, 10**mean, color=grey, ls=_STYLES[i % len(_STYLES)], lw=1.3, label=label)
        if half is not None:
            ax.fill_between(
                x, 10 ** (mean - half), 10 ** (mean + half), color=grey, alpha=0.15, lw=0
            )
    ax.set_yscale("log")
    ax.set_xlabel("trial (episode)")
    ax.set_ylabel("steps per trial (geometric mean over runs)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, color="0.92", which="both")
    ax.legend(frameon=False, loc="upper right", fontsize=8)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.88, bottom=0.11)  # no tight_layout: a draw
    return _write_png_svg(fig, stem)


def plot_sweep(
    curves: Sequence[tuple[str, Sequence[Any], Sequence[float], Sequence[float]]],
    xlabel: str,
    ylabel: str,
    title: str,
    stem: Path,
    *,
    log_x: bool = False,
) -> list[Path]:
    """A metric against a setting: per curve ``(label, xs, means, 95 % half-widths)``, with bands,
    as ``stem.png`` and ``stem.svg``.  Non-numeric settings are spaced evenly in first-seen order.
    """
    figure = _figure_class()
    if figure is None or not curves:
        return []
    numeric = all(
        isinstance(v, int | float) and not isinstance(v, bool) for _, xs, _, _ in curves for v in xs
    )
    ticks: list[Any] = []
    if not numeric:
        ticks = list(dict.fromkeys(str(v) for _, xs, _, _ in curves for v in xs))
    fig = figure(figsize=(7.0, 4.6), dpi=130)
    ax = fig.subplots()
    for i, (label, xs, means, halves) in enumerate(curves):
        pos = [float(v) for v in xs] if numeric else [float(ticks.index(str(v))) for v in xs]
        order = np.argsort(pos, kind="stable")
        x = np.asarray(pos)[order]
        mean = np.asarray(means, dtype=float)[order]
        half = np.asarray(halves, dtype=float)[order]
        grey = _GREYS[i % len(_GREYS)]
        ax.plot(
            x, mean, color=grey, ls=_STYLES[i % len(_STYLES)], lw=1.5, marker="o", ms=3, label=label
        )
        ax.fill_between(x, mean - half, mean + half, color=grey, alpha=0.15, lw=0)
    if numeric and log_x:
        ax.set_xscale("log")
        values = sorted({float(v) for _, xs, _, _ in curves for v in xs})
        ax.set_xticks(values, [f"{v:g}" for v in values])
        ax.minorticks_off()
    if not numeric:
        ax.set_xticks(range(len(ticks)), ticks)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, color="0.92")
    ax.legend(frameon=False)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.88, bottom=0.11)  # no tight_layout: a draw
    return _write_png_svg(fig, stem)


class Painter:
    """Draws Graph 1 in a forked child that imports matplotlib while the job runs.

    Importing matplotlib takes longer than drawing (about 0.5 s against 0.4 s
    here), so a job that will plot starts a painter before its runs: the child
    imports in the meantime and draws when :meth:`plot_graph` sends it the
    curves.  The child ignores Ctrl-C (the parent decides), ends when its
    parent does, and where it cannot start or fails the drawing happens here.
    """

    def __init__(self) -> None:
        self._conn: Any = None
        self._proc: Any = None
        if "fork" not in multiprocessing.get_all_start_methods():
            return
        ctx = multiprocessing.get_context("fork")
        parent, child = ctx.Pipe()
        try:
            proc = ctx.Process(target=_paint, args=(child, os.getpid()), daemon=True)
            proc.start()
        except OSError:
            return
        child.close()
        self._conn, self._proc = parent, proc

    def plot_graph(
        self, cumulatives: Sequence[np.ndarray], labels: Sequence[str], title: str, stem: Path
    ) -> list[Path]:
        """:func:`plot_graph`, drawn by the child when it is there."""
        if self._conn is not None:
            try:
                self._conn.send((list(cumulatives), list(labels), title, str(stem)))
                paths = self._conn.recv()
                if paths is not None:
                    return [Path(p) for p in paths]
            except (OSError, EOFError):
                pass
            finally:
                self.close()
        return plot_graph(cumulatives, labels, title, stem)

    def close(self) -> None:
        """End the child (idempotent)."""
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._proc is not None:
            self._proc.join(timeout=5)
            if self._proc.is_alive():
                self._proc.terminate()
                self._proc.join(timeout=2)
            if self._proc.is_alive():  # forked before its handlers were reset: deaf to SIGTERM
                self._proc.kill()
                self._proc.join()
            self._proc = None


def _paint(conn: Any, parent: int) -> None:
    """The painter's child: import matplotlib, then draw the one request it gets."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _figure_class()
    try:
        while not conn.poll(0.5):
            if os.getppid() != parent:  # the parent is gone: nobody will ask
                return
        cumulatives, labels, title, stem = conn.recv()
        try:
            paths: list[str] | None = [
                str(p) for p in plot_graph(cumulatives, labels, title, Path(stem))
            ]
        except Exception:  # the parent draws it itself and reports what fails
            paths = None
        conn.send(paths)
    except (EOFError, OSError):
        return
    finally:
        conn.close()
