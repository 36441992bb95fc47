"""The compiled engine: numba's compilation of the one trial loop (the package's numba door).

Nothing here is an algorithm.  Importing this module registers the learners'
rules (:mod:`rltops.learning.rules`) and the loop (:mod:`rltops.exec.kernel`)
with numba and defines :func:`_entry`, the one signature the engine calls.

:func:`jit_entry` compiles ``_entry`` just in time, cached on disk by numba in
:func:`rltops.exec.native.cache_dir` (a folder per version of the kernel's
sources), so a process after the first loads the machine code instead of
compiling it.  It is compiled without numba's reference counting (``_nrt=False``:
the kernel allocates nothing).  numba inlines only the small helpers
:data:`rltops.exec.kernel.INLINE` run every step (passing arrays to a call it
does not inline costs seven words an array); the rest, the learners' rules
too, is left to LLVM: numba's own inlining of the rules as well doubled the
cold compile time and bought nothing measurable per step (``docs/execution.md``,
"The compiled engine").
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numba import njit
from numba.core.errors import NumbaWarning
from numba.extending import register_jitable

from rltops.exec import kernel as loop
from rltops.learning import exploration, rules

__all__ = ["jit_entry"]


for _fn in (*rules.JITTABLE, *exploration.JITTABLE, *loop.JITTABLE):
    register_jitable(inline="always" if _fn in loop.INLINE else "never")(_fn)


_run_batch = loop.run_batch
_Batch, _Control, _World, _Plan = loop.Batch, loop.Control, loop.World, loop.Plan
_Modules, _Scratch = loop.Modules, loop.Scratch


def _entry(
    n: int,
    batch: Any,
    ctl: Any,
    world: Any,
    plan: Any,
    mods: Any,
    scratch: Any,
    uniforms: Any,
) -> int:
    """:func:`rltops.exec.kernel.run_batch` over its groups handed in as plain tuples: numba's
    dispatcher types a plain tuple of arrays at the cost of its arrays, a named tuple at four
    times that, and the engine calls once per trial where a user's loop calls ``trial()``."""
    return _run_batch(
        n,
        _Batch(*batch),
        _Control(*ctl),
        _World(*world),
        _Plan(*plan),
        _Modules(*mods),
        _Scratch(*scratch),
        uniforms,
    )


_I8, _I1, _F8 = np.int64, np.int8, np.float64
_DTYPES = (
    (_I8, _I8),  # Batch: starts, out
    (_I8, _I8, _F8),  # Control: st, cf, fs
    (_I8, _I1, _I1, _I1),  # World: table, goal, pre, rew
    (_I8, _I8, _F8),  # Plan: active, choices, pv
    (_F8, _I8, _F8, _I8, _I8, _I8, _I1, _I1),  # Modules: fb, ib, gf, gi, proj, policy, frozen, made
    (_I8, _I8, _I8, _I8, _I8, _I8),  # Scratch: used, used_mark, visited, path_states, path_tops,
    # segments
)
"""Each group's arrays' dtypes, in the order of its fields (the buffers :mod:`rltops.exec.core`
allocates): the one signature ``_entry`` is compiled for."""


def _dummy_groups() -> tuple[tuple[np.ndarray, ...], ...]:
    # zeros as long as the loop's state (st[ST_INDEX] reads 0: the call runs no trial)
    size = max(loop.ST_SIZE, loop.CF_SIZE)
    return tuple(tuple(np.zeros(size, dtype=d) for d in group) for group in _DTYPES)


_JITTED: list[Callable[..., int]] = []


def jit_entry() -> Callable[..., int]:
    """``_entry`` compiled just in time, or loaded from numba's cache in
    :func:`rltops.exec.native.cache_dir` where an earlier process compiled it (once per process)."""
    if _JITTED:
        return _JITTED[0]
    from rltops.exec.native import cache_dir

    saved = numba.config.CACHE_DIR
    try:
        numba.config.CACHE_DIR = str(cache_dir())
        compiled: Callable[..., int] = njit(cache=True, nogil=True, _nrt=False)(_entry)
    except RuntimeError:  # no writable cache folder anywhere: compile in memory
        compiled = njit(nogil=True, _nrt=False)(_entry)
    finally:
        numba.config.CACHE_DIR = saved
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaWarning)
        # the one signature the engine calls with; no trials, so the call returns at once
        compiled(0, *_dummy_groups(), np.zeros(1, dtype=_F8))
    _JITTED.append(compiled)
    return compiled


# -- the continuous loop (tile-coded linear modules) -------------------------------------------

_LINEAR_CACHE: dict[str, Any] = {}


def jit_linear_trial() -> Callable[..., int]:
    """:func:`rltops.exec.linear_loop.run_trial` compiled just in time, with the tile coding and
    the linear rules compiled into it.

    Not cached on disk: numba cannot re-use a cached function whose arguments are
    functions (the world's step), so a cache would only grow by a file per process.
    """
    found = _LINEAR_CACHE.get("trial")
    if found is not None:
        return found  # type: ignore[no-any-return]
    from rltops.exec import linear_loop
    from rltops.learning import linear, tiles

    for fn in (*tiles.JITTABLE, *linear.JITTABLE, *linear_loop.JITTABLE):
        register_jitable(inline="never")(fn)
    compiled: Callable[..., int] = njit(nogil=True)(linear_loop.run_trial)
    _LINEAR_CACHE["trial"] = compiled
    return compiled


def jit_world(
    *functions: Callable[..., Any], helpers: tuple[Callable[..., Any], ...] = ()
) -> tuple[Any, ...]:
    """A world's own step, label and feature functions compiled (once per function), with the
    plain functions they call."""
    for fn in helpers:
        key = f"helper:{fn.__module__}.{fn.__qualname__}"
        if key not in _LINEAR_CACHE:
            register_jitable(inline="never")(fn)
            _LINEAR_CACHE[key] = fn
    out = []
    for fn in functions:
        key = f"{fn.__module__}.{fn.__qualname__}"
        found = _LINEAR_CACHE.get(key)
        if found is None:
            found = _LINEAR_CACHE[key] = njit(nogil=True)(fn)
        out.append(found)
    return tuple(out)
