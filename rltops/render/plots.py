"""Learning curves: cumulative trial length against trial, mean over runs with a 95 % band.

Plain arrays in (``runs × trials`` cumulative primitive steps), pictures out,
written atomically.  matplotlib is imported only when a picture is drawn; without
it the functions draw nothing and return no path.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rltops.fileio import atomic_write_bytes

__all__ = ["plot_curve", "plot_graph"]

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
    fig.tight_layout()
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
    fig.tight_layout()
    paths = []
    for fmt in ("png", "svg"):
        path = stem.with_suffix(f".{fmt}")
        atomic_write_bytes(path, _figure_bytes(fig, fmt))
        paths.append(path)
    return paths
