"""TR-trees as Graphviz pictures: DOT text always, SVG/PNG/PDF through the ``dot`` program.

The DOT text is built here as plain strings, so ``--format dot`` works on a
machine without Graphviz.  Edges run ``child -> parent`` (the direction in
which a TOP's execution moves the world) and ``rankdir=BT`` draws them upward,
so the goal is on top as in Figures 3 and 4 of Ryan & Pendrith (1998).  Nodes
show their conditions, one literal per line; edges show TOP names.

Binary formats need the ``graphviz`` Python package (the ``render`` extra) and
the ``dot`` program, which rltops runs itself so that a timeout, Ctrl-C or
SIGTERM ends it (``pipe`` of the package has no timeout); either one missing
becomes a one-line :class:`~rltops.errors.RltopsError` saying what to install,
and a tree of more than :data:`MAX_DRAWN_NODES` nodes is refused before
``dot`` starts.  This is the package's one DOT writer: the planner sits below the
renderers, so a tree shows itself in Jupyter through :class:`Picture`.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import shutil
import signal
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

from rltops.errors import RltopsError, UsageError
from rltops.fileio import atomic_write_bytes, atomic_write_text
from rltops.planning.trtree import TRTree
from rltops.render.stats import Statistics, penwidth, stats_text, success_color

__all__ = ["FORMATS", "MAX_DRAWN_NODES", "Picture", "render_bytes", "save", "to_dot"]

FORMATS = ("dot", "svg", "png", "pdf")

ACTIVE_FILL = "#ffe08a"
"""The active node's fill (public: the video's tree panel paints it the same)."""
PATH_COLOR = "#c0392b"
"""The colour of the path to the active node (public: the video's tree panel too)."""


def _quote(text: str) -> str:
    """A DOT double-quoted string; newlines become DOT's centred line breaks."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


def _attrs(pairs: list[tuple[str, str]]) -> str:
    return "[" + ", ".join(f"{k}={v}" for k, v in pairs) + "]"


def to_dot(
    tree: TRTree,
    *,
    highlight: int | None = None,
    title: str | None = None,
    stats: Statistics | None = None,
) -> str:
    """DOT source for ``tree``; ``highlight`` fills that node and draws its path to the root in red.

    Node names are ``n<id>`` with the graph schema's stable ids, and nodes and
    edges are written in id order, so the text is deterministic.  ``stats`` (execution
    statistics by TOP name) labels each edge with its TOP's success rate and mean duration,
    its line as wide and as green as the TOP is successful (grey, dashed: never seen); a
    tree planned with learnt costs shows each node's cost-to-go.
    """
    if highlight is not None and highlight not in tree:
        raise UsageError(f"cannot highlight node {highlight}: it is not in the tree")
    path = set(tree.path_to_root(highlight)) if highlight is not None else set()
    name = f"{tree.domain.name}: {tree.goal_name}"
    lines = [
        f"digraph {_quote(name)} {{",
        "  // edges run child -> parent; rankdir=BT puts the goal (root) on top",
        "  graph [rankdir=BT, nodesep=0.3, ranksep=0.45"
        + (f", label={_quote(title)}, labelloc=t" if title else "")
        + "];",
        '  node [shape=box, style="rounded", fontname="Helvetica", fontsize=12];',
        '  edge [fontname="Helvetica", fontsize=10];',
    ]
    for n in tree.nodes():
        label = "\n".join(str(lit) for lit in sorted(tree.condition(n))) or "true"
        if tree.costs is not None:
            label += f"\ncost {tree.cost(n):.3g}"
        attrs = [("label", _quote(label))]
        if n == tree.root:
            attrs.append(("peripheries", "2"))
        if n == highlight:
            attrs.append(("style", '"rounded,filled,bold"'))
            attrs.append(("fillcolor", _quote(ACTIVE_FILL)))
        if n in path:
            attrs.append(("color", _quote(PATH_COLOR)))
            if n != highlight:
                attrs.append(("style", '"rounded,bold"'))
        lines.append(f"  n{n} {_attrs(attrs)};")
    for n in tree.nodes():
        top = tree.top(n)
        parent = tree.parent(n)
        if top is None or parent is None:
            continue
        if stats is None:
            attrs = [("label", _quote(top.name))]
            if n in path:
                attrs += [("color", _quote(PATH_COLOR)), ("fontcolor", _quote(PATH_COLOR))]
                attrs.append(("penwidth", "2"))
        else:
            seen = stats.get(top.name)
            rate = None if seen is None else seen.success_rate
            attrs = [("label", _quote(f"{top.name}\n{stats_text(seen)}"))]
            attrs.append(("color", _quote(PATH_COLOR if n in path else success_color(rate))))
            attrs.append(("penwidth", f"{penwidth(rate):.2f}"))
            if n in path:
                attrs.append(("fontcolor", _quote(PATH_COLOR)))
            if seen is None or seen.attempts == 0:
                attrs.append(("style", "dashed"))
        lines.append(f"  n{n} -> n{parent} {_attrs(attrs)};")
    lines.append("}")
    return "\n".join(lines) + "\n"


def render_bytes(dot_source: str, fmt: str, *, timeout: float | None = None) -> bytes:
    """Run ``dot -T<fmt>`` on DOT text (``fmt``: svg, png or pdf), stopped (an error, and the
    ``dot`` process ended) after ``timeout`` seconds."""
    if fmt == "dot":
        return dot_source.encode("utf-8")
    if fmt not in FORMATS:
        raise UsageError(f"cannot render {fmt!r}: formats are {', '.join(FORMATS)}")
    what = fmt.upper()
    if importlib.util.find_spec("graphviz") is None:  # the `render` extra, as documented
        raise RltopsError(
            f"rendering {what} needs the graphviz Python package: pip install graphviz"
        )
    program = shutil.which("dot")
    if program is None:
        raise RltopsError(
            f"rendering {what} needs the Graphviz 'dot' program, not found on PATH: "
            "apt-get install graphviz"
        )
    return _run_dot(program, dot_source, fmt, timeout)


def _run_dot(program: str, dot_source: str, fmt: str, timeout: float | None) -> bytes:
    """``dot -T<fmt>`` on the text, within ``timeout`` seconds: on a timeout, Ctrl-C, SIGTERM
    or any other exception the ``dot`` process is ended before this returns, never left behind
    (the graphviz package's ``pipe`` has no timeout, so rltops runs the program itself)."""
    what = fmt.upper()
    proc = subprocess.Popen(
        [program, f"-T{fmt}"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        with _sigterm_interrupts():
            data, err = proc.communicate(dot_source.encode("utf-8"), timeout=timeout)
    except subprocess.TimeoutExpired:
        _end(proc)
        raise RltopsError(
            f"Graphviz 'dot' was stopped after the --timeout of {timeout:g} s drawing {what}: "
            "draw a smaller tree (--max-nodes), raise --timeout, or write a .dot file"
        ) from None
    except BaseException:  # Ctrl-C, SIGTERM (as KeyboardInterrupt), anything: dot ends too
        _end(proc)
        raise
    if proc.returncode != 0:
        detail = err.decode("utf-8", "replace").strip().splitlines()
        raise RltopsError(
            f"Graphviz 'dot' failed to render {what}: "
            f"{detail[0] if detail else f'exit status {proc.returncode}'}"
        )
    return data


def _end(proc: subprocess.Popen[bytes]) -> None:
    """Kill ``dot`` and reap it, so no process outlives the rendering."""
    with contextlib.suppress(OSError):
        proc.kill()
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10)


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """While ``dot`` runs, SIGTERM raises :class:`KeyboardInterrupt` where nothing else handles
    it (the main thread, default handler), so the ``finally`` that ends ``dot`` runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield  # the CLI's (or the caller's) handler already turns it into an exception
        return

    def interrupt(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


MAX_DRAWN_NODES = 2_000
"""Nodes a tree may have for ``dot`` to draw it (SVG, PNG, PDF) by default: its layout time
grows faster than the nodes (1,000 in about 2 s, 3,000 in about 16 s); DOT text has no limit."""


def save(
    tree: TRTree,
    path: str | os.PathLike[str],
    *,
    highlight: int | None = None,
    title: str | None = None,
    timeout: float | None = None,
    max_nodes: int = MAX_DRAWN_NODES,
    stats: Statistics | None = None,
) -> None:
    """Write the tree to ``path`` atomically; the suffix (.dot/.svg/.png/.pdf) picks the format.

    A drawn format is refused for a tree of more than ``max_nodes`` nodes before ``dot``
    starts, and ``dot`` is stopped after ``timeout`` seconds (see :func:`render_bytes`);
    ``stats`` annotates the edges as :func:`to_dot` says."""
    target = Path(path)
    fmt = target.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise UsageError(f"cannot render to {target}: use a .dot, .svg, .png or .pdf file name")
    if fmt != "dot" and len(tree) > max_nodes:
        raise UsageError(
            f"cannot draw {target}: the tree has {len(tree):,} nodes, more than the "
            f"{max_nodes:,} Graphviz is given to lay out (--render-max-nodes N to raise it, "
            "or write a .dot file)"
        )
    source = to_dot(tree, highlight=highlight, title=title, stats=stats)
    if fmt == "dot":
        atomic_write_text(target, source)
    else:
        atomic_write_bytes(target, render_bytes(source, fmt, timeout=timeout))


class Picture:
    """A tree Jupyter shows as SVG: ``Picture(tree)`` as a cell's last expression.

    The planner may not import the renderers (they build on it), so the tree itself has no
    ``_repr_svg_``; this wrapper draws :func:`to_dot` through Graphviz, and falls back to the
    tree's text ``repr`` when Graphviz (the package or the ``dot`` program) is missing.
    """

    def __init__(
        self, tree: TRTree, *, highlight: int | None = None, title: str | None = None
    ) -> None:
        self.tree = tree
        self.highlight = highlight
        self.title = title

    def _repr_svg_(self) -> str | None:
        """SVG for Jupyter; ``None`` (Jupyter shows the text ``repr``) without Graphviz."""
        source = to_dot(self.tree, highlight=self.highlight, title=self.title)
        try:
            return render_bytes(source, "svg").decode("utf-8")
        except RltopsError:
            return None

    def __repr__(self) -> str:
        return repr(self.tree)
