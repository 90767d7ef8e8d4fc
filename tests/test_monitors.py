"""The supervisor's parts, each against a hand derivation or a closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twostage as ts
from twostage.control.monitors import (
    Consecutive,
    ContactDetector,
    CurrentFilter,
    Phase,
    PreloadTrip,
    StallMonitor,
    TravelEstimator,
    current_out_of_range,
    force_out_of_range,
)
from twostage.control.supervisor import PAPER_STRATEGY, PHASES, Supervisor
from twostage.plant.stroke import MotorModel, ScrewModel

DT = 1e-3


def test_phases_are_their_names() -> None:
    assert PHASES == ("RELEASED", "STROKE", "FORCE", "HOLD", "RELEASE", "FAULT")
    assert Phase.HOLD == "HOLD" and f"{Phase.FORCE}/x" == "FORCE/x"


def test_consecutive_fires_on_the_nth_sample_in_a_row_and_restarts() -> None:
    c = Consecutive(3)
    got = [c.update(v) for v in (True, True, False, True, True, True, True, False, True)]
    assert got == [False, False, False, False, False, True, True, False, False]
    c.reset()
    assert [c.update(True) for _ in range(3)] == [False, False, True]


def test_current_filter_step_response_is_the_sampled_first_order_lag() -> None:
    # A unit step through i_f += alpha (i - i_f), alpha = 1 - exp(-2 pi f dt): after k
    # samples i_f = 1 - (1 - alpha)^k = 1 - exp(-2 pi f k dt), a first-order lag sampled.
    f = CurrentFilter(500.0, DT)
    for k in range(1, 8):
        assert f.update(1.0) == pytest.approx(1.0 - math.exp(-2 * math.pi * 500.0 * k * DT),
                                              rel=1e-12)
    f.reset()
    assert f.value == 0.0


def test_travel_estimate_from_a_steady_current_is_eq_2_by_hand() -> None:
    rig = ts.RigParams()
    motor, screw = MotorModel.from_rig(rig), ScrewModel.from_rig(rig)
    est = TravelEstimator(motor, screw.travel_per_rad, DT)
    u, i = 9.0, 0.5  # a steady state: di/dt = 0, so K omega = U - R i (eq. 2)
    assert est.update(i, u) == 0.0  # no previous reading: nothing to integrate
    for _ in range(10):
        est.update(i, u)
    omega = (u - rig.motor.resistance * i) / rig.motor.torque_constant
    assert est.speed == pytest.approx(omega, rel=1e-12)
    assert est.travel == pytest.approx(10 * omega * DT * screw.travel_per_rad, rel=1e-12)


def _detector(**kw: float) -> ContactDetector:
    args = dict(contact_current=2.0, contact_rise=0.1, running_current=0.5, trip_samples=2,
                baseline_time=0.02, baseline_freeze=0.5, dt=DT)
    args.update(kw)
    return ContactDetector(**args)  # type: ignore[arg-type]


def test_contact_trips_on_a_rise_above_the_running_current_after_n_samples() -> None:
    det = _detector()
    det.start(slow=True)
    assert not any(det.update(0.5) for _ in range(50))        # running free
    assert det.update(0.5 + 0.1 + 1e-6) is False              # first sample above
    assert det.update(0.5 + 0.1 + 1e-6) is True               # the second: contact
    det.start(slow=True)
    assert not any(det.update(v) for v in [0.5] * 20 + [0.5 + 0.1 - 1e-6] * 50)  # just below


def test_the_start_up_transient_from_below_cannot_trip_the_approach() -> None:
    # The current rises from 0 to its running value: the learned level only raises the
    # threshold, and the rise is measured from max(model, learned) >= the current.
    det = _detector()
    det.start(slow=True)
    rising = 0.5 * (1.0 - np.exp(-np.arange(100) / 5.0))
    assert not any(det.update(float(v)) for v in rising)


def test_the_learned_running_current_raises_the_threshold_and_freezes_at_contact() -> None:
    # A motor with more friction than the model runs at 0.8 A: learned, so 0.84 A (0.34 A
    # above the model's 0.5 A, only 0.04 A above what it runs at) is no contact; while the
    # current is more than 0.05 A (half the rise) above the learned level, it stops learning.
    det = _detector()
    det.start(slow=True)
    assert not any(det.update(0.8) for _ in range(100))
    assert det.level == pytest.approx(0.8)
    assert not any(det.update(0.84) for _ in range(100))  # 0.04 A above: learned
    assert det.level == pytest.approx(0.84, abs=1e-3)
    frozen = det.level
    assert frozen is not None
    spike = frozen + 0.1 + 1e-6  # above the learned level by the rise: not learned
    assert det.update(spike) is False and det.level == frozen
    assert det.update(spike) is True


def test_the_fast_approach_trips_only_on_the_backstop() -> None:
    det = _detector()
    det.start(slow=False)
    assert not any(det.update(1.9) for _ in range(20)) and det.level is None
    assert [det.update(2.01) for _ in range(2)] == [False, True]


def test_preload_trip_needs_n_samples_strictly_above_the_trip_current() -> None:
    trip = PreloadTrip(8.0, 2)
    assert [trip.update(v) for v in (8.0, 8.0, 8.1, 7.9, 8.1, 8.1)] == [
        False, False, False, False, False, True]


def test_stall_monitor_faults_after_the_stall_time_and_forgets_interruptions() -> None:
    stall = StallMonitor(level=4.0, stall_time=0.1)
    t = np.round(np.arange(0, 0.2, DT), 12)
    hits = [stall.update(float(tk), driven=True, current=5.0, voltage=9.0) for tk in t]
    assert hits.index(True) == 100  # t = 0.100 s after the first loaded sample
    stall.reset()
    assert not stall.update(0.0, driven=True, current=5.0, voltage=9.0)
    assert not stall.update(0.05, driven=True, current=3.0, voltage=9.0)  # released
    assert not stall.update(0.12, driven=True, current=5.0, voltage=9.0)  # restarts at 0.12
    assert not stall.update(0.21, driven=True, current=5.0, voltage=9.0)
    assert stall.update(0.22, driven=True, current=5.0, voltage=9.0)
    # Backing off: the current flows the other way, and counts in the driving direction.
    stall.reset()
    assert not stall.update(0.0, driven=True, current=-5.0, voltage=-24.0)
    assert stall.update(0.1, driven=True, current=-5.0, voltage=-24.0)
    assert not stall.update(0.2, driven=False, current=-5.0, voltage=-24.0)


def test_sensor_checks() -> None:
    assert current_out_of_range(29.9, 30.0) is None
    for bad in (math.nan, math.inf, 30.1, -31.0):
        assert "outside the sensor range [-30, 30] A" in str(current_out_of_range(bad, 30.0))
    assert force_out_of_range(0.0, -1000.0, 15000.0) is None
    for bad in (math.nan, -1001.0, 15001.0):
        assert "outside [-1000, 15000] N" in str(force_out_of_range(bad, -1000.0, 15000.0))


def test_the_supervisor_records_the_end_of_the_stroke_it_makes() -> None:
    res = ts.simulate_engagement(ts.RigParams(), 4000.0, hold_time=0.0, release=False)
    into_force = [tr.time for tr in res.transitions if tr.target == "FORCE"]
    assert res.supervisor["stroke_end_time"] == into_force[0]
    k = int(np.searchsorted(res.t, into_force[0]))
    assert res.metrics()["preload_kN"] == pytest.approx(res.force[k] / 1e3)
    # A preload the stack cannot work from ends the stroke too: measured, then refused.
    rig = ts.RigParams().replace_dotted({"supervisor.fast_travel": 3.4e-3, **PAPER_STRATEGY})
    res = ts.simulate_engagement(rig, 4000.0, hold_time=0.0, release=False)
    assert res.fault is not None and res.fault.name == "unreachable_reference"
    assert res.supervisor["stroke_end_time"] == res.fault.time
    sup = Supervisor(ts.RigParams())
    assert sup.phase is Phase.RELEASED and sup.stroke_end_time is None
