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


@pytest.fixture(scope="module")
def speed(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """The benchmarks' harness, rendering and controller section, imported as
    benchmarks/run.py does (its folder on sys.path), as one namespace."""
    import sys
    import types

    folder = Path(__file__).resolve().parents[1] / "benchmarks"
    sys.path[:0] = [str(folder), str(folder / "speed")]
    try:
        import docs_blocks
        import harness
        import sec_controllers
    finally:
        sys.path.remove(str(folder))
        sys.path.remove(str(folder / "speed"))
    return types.SimpleNamespace(**{**vars(harness), **vars(docs_blocks),
                                    **vars(sec_controllers)})


def test_a_section_reports_each_repetitions_ratio(speed) -> None:  # type: ignore[no-untyped-def]
    """Fake clocks with known times: the speed-up is the baseline's median over the case's,
    repetition by repetition; the median and range of those are what the file reports, and
    --against agrees within the earlier run's spread and differs beyond it."""
    base = iter([[100.0, 110.0, 90.0], [200.0, 200.0, 200.0], [100.0, 100.0, 100.0]])
    case = iter([[50.0, 50.0, 60.0], [50.0, 50.0, 50.0], [25.0, 25.0, 25.0]])
    timed = speed.Section("t", "us", {"case": lambda: next(case), "base": lambda: next(base)},
                          "base", scale=1.0)
    for _ in range(3):
        timed.repetition()
    sec = timed.result()
    row = next(r for r in sec["rows"] if r["case"] == "case")
    assert [row["speedup_lo"], row["speedup"], row["speedup_hi"]] == [2.0, 4.0, 4.0]
    assert row["median"] == 50.0 and row["samples"] == 9
    assert next(r for r in sec["rows"] if r["case"] == "base")["speedup"] == 1.0
    results = {"sections": [sec]}
    def shifted(by: float) -> dict[str, object]:
        return {"sections": [{**sec, "rows": [dict(row, speedup=row["speedup"] + by),
                                              sec["rows"][1]]}]}

    moved, far = shifted(1.9), shifted(2.1)
    assert speed.agreement(results, moved)[1] is True   # 1.9 <= spread 2.0
    assert speed.agreement(results, far)[1] is False    # 2.1 > 2.0: "DIFFERS"
    assert "| case | 50 |" in speed.render({"machine": {}, "repeat": 3, "duration_s": 1.0,
                                            "quick": True, "sections": [sec]})


def test_the_qp_baselines_solve_the_constrained_mpcs_own_qp(speed) -> None:  # type: ignore[no-untyped-def]
    """The benchmark's DAQP-every-step and OSQP-every-step baselines are the constrained MPC's
    QP and nothing else: on closed-loop inputs where its bounds are active, DAQP on every
    step gives the controller's commands to 1e-9 V (the same solver at the same optimum;
    where no bound is active the QP's optimum is the unconstrained one the controller
    takes), OSQP to 1e-5 V (its eps 1e-10 on a Hessian of norm ~1e6)."""
    import twostage as ts
    from twostage.control.catalog import FAST_LAM
    from twostage.control.predictive import PredictiveMPC

    rig = ts.RigParams()
    inputs = speed.constrained_inputs(rig, True)
    law = PredictiveMPC.from_rig(rig, lam=FAST_LAM).law
    ctl = PredictiveMPC(law)
    ref = speed.replay(ctl, inputs)
    assert ctl.qp_solves > 10  # the bounds are active on some steps
    daqp_every = speed.replay(speed.daqp_every_step(law), inputs)
    assert max(abs(a - b) for a, b in zip(daqp_every, ref)) <= 1e-9
    pytest.importorskip("osqp")
    osqp_every = speed.replay(speed.OsqpEveryStep(law), inputs)
    assert max(abs(a - b) for a, b in zip(osqp_every, ref)) <= 1e-5
