"""The compiled engine: numba's compilation of the one trial loop (the package's numba door).

Nothing here is an algorithm.  Importing this module registers the learners'
rules (:mod:`rltops.learning.rules`) and the loop (:mod:`rltops.exec.kernel`)
with numba and defines :func:`entry`, which views every argument as a raw
array and calls :func:`rltops.exec.kernel.run_batch`.  Raw views carry no
reference count: numba would otherwise count references to every array each
helper call passes, at a few calls per step, which costs more than the
learning itself (measured: 31 → 11 ns per Q-learning step, 81 → 19 for C-Trace).

The machine code is cached on disk (numba's ``cache=True``) in a folder named
by a digest of the three source files, because numba only notices edits to
the file of the function it compiles: ``$NUMBA_CACHE_DIR/rltops-kernel-<digest>``,
or ``~/.cache/rltops/kernel-<digest>`` (``$XDG_CACHE_HOME`` honoured) when that
variable is unset.  A second process loads the code instead of compiling it.
"""

from __future__ import annotations

import hashlib
import os
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba import carray, njit
from numba.core import cgutils, types
from numba.core.errors import NumbaWarning
from numba.extending import intrinsic, register_jitable

from rltops.exec import kernel as loop
from rltops.learning import rules

__all__ = ["cache_dir", "compile_kernel", "entry"]


def cache_dir() -> Path:
    """Where the compiled kernel is cached: one folder per version of its sources."""
    digest = hashlib.sha256()
    for module in (rules, loop):
        digest.update(Path(str(module.__file__)).read_bytes())
    digest.update(Path(__file__).read_bytes())
    digest.update(numba.__version__.encode())
    name = f"kernel-{digest.hexdigest()[:16]}"
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return Path(user) / f"rltops-{name}"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rltops" / name


for _fn in (*rules.JITTABLE, *loop.JITTABLE):
    # inlining the small hot helpers pays; inlining the big ones multiplies compile time
    _small = _fn in rules.INLINE or _fn in loop.INLINE
    register_jitable(inline="always" if _small else "never")(_fn)


_run_batch = loop.run_batch


@intrinsic  # type: ignore[untyped-decorator]
def _voidptr(typingctx: Any, address: Any) -> Any:
    """An address (an integer) as a ``void*``, for :func:`numba.carray`."""
    sig = types.voidptr(address)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


@register_jitable(inline="always")  # type: ignore[untyped-decorator]
def _f8(a: Any) -> Any:
    return carray(_voidptr(a.ctypes.data), a.shape, np.float64)


@register_jitable(inline="always")  # type: ignore[untyped-decorator]
def _i8(a: Any) -> Any:
    return carray(_voidptr(a.ctypes.data), a.shape, np.int64)


@register_jitable(inline="always")  # type: ignore[untyped-decorator]
def _b1(a: Any) -> Any:
    return carray(_voidptr(a.ctypes.data), a.shape, np.int8)


def _entry(
    n: int,
    starts: Any,
    out: Any,
    st: Any,
    cf: Any,
    fs: Any,
    table: Any,
    goal: Any,
    active: Any,
    pre: Any,
    rew: Any,
    policy: Any,
    frozen: Any,
    made: Any,
    used: Any,
    used_mark: Any,
    visited: Any,
    path_states: Any,
    path_tops: Any,
    uniforms: Any,
    fb: Any,
    ib: Any,
) -> int:
    """:func:`rltops.exec.kernel.run_batch` on raw views of its arrays."""
    return _run_batch(
        n, _i8(starts), _i8(out), _i8(st), _i8(cf), _f8(fs), _i8(table), _b1(goal), _i8(active),
        _b1(pre), _b1(rew), _i8(policy), _b1(frozen), _b1(made), _i8(used), _i8(used_mark),
        _i8(visited), _i8(path_states), _i8(path_tops), _f8(uniforms), _f8(fb), _i8(ib),
    )  # fmt: skip


def _compile() -> Callable[..., int]:
    saved = numba.config.CACHE_DIR
    try:
        numba.config.CACHE_DIR = str(cache_dir())
        compiled: Callable[..., int] = njit(cache=True, nogil=True)(_entry)
    except RuntimeError:  # no writable cache folder anywhere: compile in memory
        compiled = njit(nogil=True)(_entry)
    finally:
        numba.config.CACHE_DIR = saved
    return compiled


entry: Callable[..., int] = _compile()
"""The compiled entry point the engine calls (arguments as for ``run_batch``)."""


def compile_kernel() -> float:
    """Compile (or load from the cache) the kernel for the array types the engine uses; seconds."""
    start = time.perf_counter()
    i64 = np.zeros(32, dtype=np.int64)
    i8 = np.zeros(4, dtype=np.int8)
    f64 = np.zeros(4, dtype=np.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaWarning)
        # the signature the engine calls with; no trials, so the call returns at once
        entry(
            0, i64, i64, i64, i64, f64, i64, i8, i64, i8, i8, i64, i8, i8, i64, i64, i64, i64,
            i64, f64, f64, i64,
        )  # fmt: skip
    return time.perf_counter() - start
