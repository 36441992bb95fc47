"""Means over seeds with t-based 95 % intervals: what every benchmark's tables print.

Imported by the benchmark scripts as ``benchmarks.intervals`` (each puts the checkout's root on
``sys.path``); not part of the ``rltops`` package.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228)
"""Student's t, 97.5 % quantile, for 1..10 degrees of freedom (1.96 beyond)."""


def interval(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its t-based 95 % interval (0 for one value, NaN for none)."""
    a = np.asarray(values, dtype=np.float64)
    if a.size < 2:
        return float(a.mean()) if a.size else math.nan, 0.0
    t = T975[a.size - 2] if a.size - 1 <= len(T975) else 1.96
    return float(a.mean()), t * float(a.std(ddof=1)) / math.sqrt(a.size)


def shown(values: Sequence[float], digits: int = 0) -> str:
    """``mean ± half-width [min, max]`` over seeds, the value alone for one seed, — for none."""
    if not values:
        return "—"
    if len(values) == 1:
        return f"{values[0]:,.{digits}f}"
    m, h = interval(values)
    lo, hi = min(values), max(values)
    return f"{m:,.{digits}f} ± {h:,.{digits}f} [{lo:,.{digits}f}, {hi:,.{digits}f}]"
