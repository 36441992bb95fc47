"""Where the compiled kernel is cached on disk, one folder per version of its sources.

The compiled engine is :func:`rltops.exec.kernel.run_batch` compiled just in
time by numba (:mod:`rltops.exec.compiled`), with numba's on-disk cache in the
folder :func:`cache_dir` names: the first process on a machine compiles it,
later ones load the machine code numba saved there.

numba checks a cached function against its own source file only, not the
files of the functions it calls; the folder is therefore named by a digest of
the kernel's source files, numba's version and the Python ABI, so an
edited kernel or rule is never served from an old build:
``$NUMBA_CACHE_DIR/rltops-kernel-<digest>``, or
``~/.cache/rltops/kernel-<digest>`` (``$XDG_CACHE_HOME`` honoured).  This module
does not import numba.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import sys
import sysconfig
from pathlib import Path

__all__ = ["cache_dir"]

_SOURCES = (
    "rltops/learning/rules.py",
    "rltops/learning/exploration.py",
    "rltops/exec/kernel.py",
    "rltops/exec/compiled.py",
)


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
