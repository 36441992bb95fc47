"""Where the compiled kernel lives on disk, and loading it without importing numba.

The compiled engine is :func:`rltops.exec.kernel.run_batch` compiled ahead of
time by numba into a small extension module, built once per machine and per
version of the kernel's sources (:mod:`rltops.exec.compiled` builds it).
Loading a built module takes milliseconds and does not import numba, whose
own import costs more than half a second: that is what lets a whole
``rltops experiment paper`` process start warm.

The cache folder is named by a digest of the kernel's three source files,
numba's version and the Python ABI, so an edited kernel is never served from
an old build: ``$NUMBA_CACHE_DIR/rltops-kernel-<digest>``, or
``~/.cache/rltops/kernel-<digest>`` (``$XDG_CACHE_HOME`` honoured).
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.metadata
import importlib.util
import os
import sys
import sysconfig
from collections.abc import Callable
from pathlib import Path

__all__ = ["MODULE", "cache_dir", "load_built", "module_path"]

MODULE = "rltops_kernel"
"""The extension module's name (its ``PyInit_`` symbol)."""

_SOURCES = ("rltops/learning/rules.py", "rltops/exec/kernel.py", "rltops/exec/compiled.py")


def _package_root() -> Path:
    return Path(__file__).resolve().parents[2]


def cache_dir() -> Path:
    """Where the compiled kernel is cached: one folder per version of its sources."""
    digest = hashlib.sha256()
    root = _package_root()
    for source in _SOURCES:
        digest.update((root / source).read_bytes())
    try:
        digest.update(importlib.metadata.version("numba").encode())
    except importlib.metadata.PackageNotFoundError:
        digest.update(b"no numba")
    digest.update(sys.implementation.cache_tag.encode())
    digest.update(str(sysconfig.get_platform()).encode())
    name = f"kernel-{digest.hexdigest()[:16]}"
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return Path(user) / f"rltops-{name}"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rltops" / name


def module_path() -> Path:
    """The built extension module's path in :func:`cache_dir`."""
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    return cache_dir() / f"{MODULE}{suffix}"


def load_built() -> Callable[..., int] | None:
    """The built kernel's entry point, or None when it has not been built here yet."""
    path = module_path()
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location(MODULE, path)
    if spec is None or spec.loader is None:
        return None
    try:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except ImportError:  # damaged or built for something else: build again
        return None
    entry: Callable[..., int] = module.entry
    return entry
