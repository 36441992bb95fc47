"""rltops: the RL-TOPs architecture (Ryan & Pendrith, ICML 1998) as a toolkit.

Library entry points: :func:`load` and :func:`loads` read ``.tops`` domains
into a :class:`~rltops.model.Domain`; ``rltops.build_tree`` plans a TR-tree;
``rltops.learn`` learns a goal's behaviours; ``rltops.QLibrary`` holds and
saves the learnt Q-modules.
"""

from __future__ import annotations

import os

from rltops.errors import RltopsError, SourceError, UsageError
from rltops.model import Domain
from rltops.strips.grounding import MAX_GROUND_TOPS

__version__ = "0.1.0"

__all__ = [
    "Domain",
    "QLibrary",
    "RltopsError",
    "SourceError",
    "UsageError",
    "__version__",
    "learn",
    "load",
    "loads",
]

_LAZY = {
    "learn": ("rltops.studies.learn", "learn"),
    "QLibrary": ("rltops.learning.library", "QLibrary"),
    "build_tree": ("rltops.planning", "build_tree"),
}


def __getattr__(name: str) -> object:
    """``rltops.learn`` and ``rltops.QLibrary`` without importing numpy for ``import rltops``."""
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'rltops' has no attribute {name!r}")


def load(
    path: str | os.PathLike[str],
    *,
    max_ground_tops: int = MAX_GROUND_TOPS,
    timeout: float | None = None,
) -> Domain:
    """Parse, resolve and ground the ``.tops`` file at ``path`` (grounding stops, with an error
    at the TOP, past ``max_ground_tops`` ground TOPs or ``timeout`` seconds)."""
    from rltops.lang import load as _load

    return _load(path, max_ground_tops=max_ground_tops, timeout=timeout)


def loads(
    text: str,
    name: str = "<string>",
    *,
    max_ground_tops: int = MAX_GROUND_TOPS,
    timeout: float | None = None,
) -> Domain:
    """Parse, resolve and ground ``.tops`` source text; ``name`` is used in diagnostics."""
    from rltops.lang import loads as _loads

    return _loads(text, name, max_ground_tops=max_ground_tops, timeout=timeout)
