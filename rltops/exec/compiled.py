"""The compiled engine: numba's compilation of the one trial loop (the package's numba door).

Nothing here is an algorithm.  Importing this module registers the learners'
rules (:mod:`rltops.learning.rules`) and the loop (:mod:`rltops.exec.kernel`)
with numba and defines :func:`_entry`, the one signature the engine calls.

:func:`build` compiles ``_entry`` ahead of time (numba's ``pycc``) into an
extension module in :func:`rltops.exec.native.cache_dir`, which later
processes load without importing numba.  The module is built without numba's
reference counting (``use_nrt = False``: the kernel allocates nothing).
Counting references to every array each helper call passes, a few calls per
step, cost more than the learning itself (measured on the bare rules: 31 → 11
ns per Q-learning step, 81 → 19 per C-Trace step); the learners' state is in
two flat buffers for the same reason.  Where that cannot be done (no C
compiler to link it), :func:`jit_entry` compiles it just in time instead,
cached by numba in the same folder.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba import njit
from numba.core.errors import NumbaWarning
from numba.extending import register_jitable

from rltops.exec import kernel as loop
from rltops.learning import rules

__all__ = ["build", "jit_entry"]


for _fn in (*rules.JITTABLE, *loop.JITTABLE):
    # inlining the small hot helpers pays; inlining the big ones multiplies compile time
    _small = _fn in rules.INLINE or _fn in loop.INLINE
    register_jitable(inline="always" if _small else "never")(_fn)


_run_batch = loop.run_batch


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
    proj: Any,
    gf: Any,
    gi: Any,
    pv: Any,
    choices: Any,
) -> int:
    """:func:`rltops.exec.kernel.run_batch`, the one signature the engine calls with."""
    return _run_batch(
        n, starts, out, st, cf, fs, table, goal, active, pre, rew, policy, frozen, made, used,
        used_mark, visited, path_states, path_tops, uniforms, fb, ib, proj, gf, gi, pv, choices,
    )  # fmt: skip


_KINDS = [
    "i8",
    "i8",
    "i8",
    "i8",
    "f8",
    "i8",
    "i1",
    "i8",
    "i1",
    "i1",
    "i8",
    "i1",
    "i1",
    "i8",
    "i8",
    "i8",
    "i8",
    "i8",
    "f8",
    "f8",
    "i8",
    "i8",
    "f8",
    "i8",
    "f8",
    "i8",
]
_SIGNATURE = "i8(i8, " + ", ".join(f"{kind}[::1]" for kind in _KINDS) + ")"
"""``_entry``'s one signature: the number of trials, then the arrays as ``run_batch`` takes them."""


def build() -> Path:
    """Compile the kernel ahead of time into :func:`rltops.exec.native.module_path`.

    Built in a temporary folder and renamed into place, so processes building
    at once (test workers) never load a half-written module.
    """
    import tempfile

    from rltops.exec.native import MODULE, module_path

    target = module_path()
    target.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's pending deprecation, numba's IR notes
        from numba.pycc import CC

        with tempfile.TemporaryDirectory(dir=target.parent, prefix=".build-") as tmp:
            cc = CC(MODULE)
            cc.output_dir = tmp
            cc.verbose = False
            cc.use_nrt = False  # the kernel allocates nothing: no reference counting at all
            cc.export("entry", _SIGNATURE)(_entry)
            cc.compile()
            built = [p for p in Path(tmp).iterdir() if p.name.startswith(MODULE + ".")]
            if not built:
                raise RuntimeError("numba's pycc wrote no module")
            os.replace(built[0], target)
    return target


def jit_entry() -> Callable[..., int]:
    """``_entry`` compiled just in time (cached by numba), where no module can be built."""
    from rltops.exec.native import cache_dir

    saved = numba.config.CACHE_DIR
    try:
        numba.config.CACHE_DIR = str(cache_dir())
        compiled: Callable[..., int] = njit(cache=True, nogil=True)(_entry)
    except RuntimeError:  # no writable cache folder anywhere: compile in memory
        compiled = njit(nogil=True)(_entry)
    finally:
        numba.config.CACHE_DIR = saved
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaWarning)
        dtypes = {"i8": np.int64, "i1": np.int8, "f8": np.float64}
        # the signature the engine calls with (_KINDS); no trials, so the call returns at once
        compiled(0, *(np.zeros(32, dtype=dtypes[kind]) for kind in _KINDS))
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
