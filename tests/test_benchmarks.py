"""The benchmarks' timer (benchmarks/_timer.py): its overhead is positive and a no-op timed
with it reports about 0 -- the check the issue asked for after ``min(clock() - clock())``,
which is negative, had added the largest gap instead of subtracting the clock's cost.

These tests compare timings with one another, in the same run; none asserts a speed."""

from __future__ import annotations

import importlib.util
import statistics
import time
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location(
    "timer", Path(__file__).resolve().parents[1] / "benchmarks" / "_timer.py")
assert _SPEC is not None and _SPEC.loader is not None
timer = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(timer)


def test_the_overhead_is_the_later_read_minus_the_earlier() -> None:
    ticks = iter(range(0, 10**6, 7))  # a clock that advances 7 ns per read
    assert timer.overhead(lambda: next(ticks), samples=11) == 7.0
    assert timer.overhead() > 0.0  # the real clock: later minus earlier, never negative


def test_a_no_op_times_to_about_zero() -> None:
    def noop() -> None:
        return None

    cost = timer.overhead()
    times = timer.call_times(noop, [()] * 20001, cost=cost)
    # A no-op call costs a Python call (~30-100 ns), not nothing: bound it by the raw
    # timing of the same call, which the correction must shrink by the clock's cost.
    raw = [t + cost for t in times]
    med, med_raw = statistics.median(times), statistics.median(raw)
    assert med == pytest.approx(med_raw - cost)
    assert med < med_raw  # the correction subtracts (the old one added)
    # and against an independent estimate of the call alone: many calls timed as one block,
    # where the clock's cost is spread over 20001 calls (the least of 7 blocks: a block a
    # preemption slowed is not the least)
    blocks, empties = [], []
    for _ in range(7):
        t0 = time.perf_counter_ns()
        for _ in range(20001):
            noop()
        blocks.append(time.perf_counter_ns() - t0)
        t0 = time.perf_counter_ns()
        for _ in range(20001):
            pass
        empties.append(time.perf_counter_ns() - t0)
    block = max(0.0, (min(blocks) - min(empties)) / 20001)
    # the per-call estimate and the block estimate agree within the clock's cost (a loose
    # bound: timings on a shared machine); the old correction was off by more than it
    assert abs(med - block) <= max(cost, 50.0)
