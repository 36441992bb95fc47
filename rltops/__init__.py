"""rltops: the RL-TOPs architecture (Ryan & Pendrith, ICML 1998) as a toolkit.

Library entry points: :func:`load` and :func:`loads` read ``.tops`` domains
into a :class:`~rltops.model.Domain`; ``rltops.build_tree`` plans a TR-tree;
``rltops.learn`` learns a goal's behaviours; ``rltops.QLibrary`` holds and
saves the learnt Q-modules; ``rltops.plan`` plans a TR-tree priced by what the behaviours
were seen to do (``rltops.load_statistics``, ``rltops.learnt_costs``: docs/models.md).

Every name is imported when first used (module ``__getattr__``), so ``import rltops`` and
``rltops --version`` load none of the package's modules, nor Lark or numpy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the names' types for mypy (``learn``, ``plan`` are above this layer: Any)
    from rltops.errors import RltopsError, SourceError, UsageError
    from rltops.lang import load, loads
    from rltops.learning.costs import learnt_costs
    from rltops.learning.library import QLibrary
    from rltops.learning.top_stats import load_statistics
    from rltops.model import Domain
    from rltops.planning import build_tree as build_tree

__version__ = "0.1.0"

__all__ = [
    "Domain",
    "QLibrary",
    "RltopsError",
    "SourceError",
    "UsageError",
    "__version__",
    "build_tree",
    "learn",
    "learnt_costs",
    "load",
    "load_statistics",
    "loads",
    "plan",
]

_LAZY = {
    "Domain": "rltops.model",
    "QLibrary": "rltops.learning.library",
    "RltopsError": "rltops.errors",
    "SourceError": "rltops.errors",
    "UsageError": "rltops.errors",
    "build_tree": "rltops.planning",
    "learn": "rltops.studies.learn",
    "learnt_costs": "rltops.learning.costs",
    "load": "rltops.lang",
    "load_statistics": "rltops.learning.top_stats",
    "loads": "rltops.lang",
    "plan": "rltops.studies.plans",
}
"""Each public name → the module that defines it, imported on first use."""


def __getattr__(name: str) -> Any:
    """``rltops.load``, ``rltops.learn``, … from their modules, imported on first use (and kept
    in the package's namespace, so the lookup runs once per name)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'rltops' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the lazy ones included (what ``dir(rltops)`` and completion show)."""
    return sorted({*globals(), *_LAZY})
