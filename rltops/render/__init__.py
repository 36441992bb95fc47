"""Pictures of TR-trees: Unicode text (:mod:`.text`) and Graphviz (:mod:`.dot`).

Built on :mod:`rltops.planning`; Graphviz's ``dot`` runs only when a binary
format is asked for (bounded: :data:`MAX_DRAWN_NODES`, a timeout).
"""

from __future__ import annotations

from rltops.render.dot import FORMATS, MAX_DRAWN_NODES, Picture, render_bytes, save, to_dot
from rltops.render.text import render_text

__all__ = ["FORMATS", "MAX_DRAWN_NODES", "Picture", "render_bytes", "render_text", "save", "to_dot"]
