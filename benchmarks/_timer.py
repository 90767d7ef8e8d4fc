"""The benchmarks' one way of timing a call: the clock's own cost measured and removed.

A timing ``t0 = clock(); call(); t1 = clock()`` measures the call plus the cost of one
clock read (tens of ns with ``time.perf_counter_ns``). :func:`overhead` measures that cost
the same way, back to back -- later read minus earlier, so it is positive -- and takes the
median, which one descheduled sample cannot move; :func:`call_times` subtracts it. A
no-op timed this way reports about 0 (``tests/test_benchmarks.py``); the earlier
``min(clock() - clock())`` was negative (earlier minus later) and so *added* the largest gap.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Iterable
from typing import Any

Clock = Callable[[], int]


def overhead(clock: Clock = time.perf_counter_ns, samples: int = 2001) -> float:
    """The median cost of one timing of nothing, ``t1 - t0`` of two back-to-back reads [ns]."""
    gaps = []
    for _ in range(samples):
        t0 = clock()
        t1 = clock()
        gaps.append(t1 - t0)
    return float(statistics.median(gaps))


def call_times(call: Callable[..., Any], args: Iterable[tuple[Any, ...]],
               clock: Clock = time.perf_counter_ns, cost: float | None = None) -> list[float]:
    """The time of each ``call(*a)`` for ``a`` in ``args`` [ns], the clock's cost removed
    (not clipped: a distribution centred on the truth, so its median is unbiased)."""
    c = overhead(clock) if cost is None else cost
    out = []
    for a in args:
        t0 = clock()
        call(*a)
        t1 = clock()
        out.append(t1 - t0 - c)
    return out
