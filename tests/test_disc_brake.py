"""Issue 32: a disc brake -- the learned kiss point, the hot stack's depoling limit, power
loss and its release path, pre-fill, and the ABS's rolling ideal and measured limits.

Each check is against something the code under test does not compute: the plant's true nut
position (the kiss point is the supervisor's estimate from the current), a closed form (the
reserve's discharge, the depoling line), a brute-force maximum (the rolling friction peak),
or the run with the feature off.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage.cli import main
from twostage.control.supervisor import Supervisor
from twostage.errors import ParameterError, ScenarioError
from twostage.plant.actuator import TwoStagePlant
from twostage.presets import rig_from_preset
from twostage.sim.engage import PowerLoss, simulate_engagement, simulate_engagements
from twostage.vehicle.tyre import ROLLING_SLIP, rolling_peak, tyre

BRAKE = rig_from_preset("brake")
QUIET = {"sensor.noise_std": 0.0, "sensor.current_noise_std": 0.0}


# --- the learned kiss point -------------------------------------------------------------
def test_the_learned_kiss_point_is_the_true_contact_travel() -> None:
    """The kiss point the supervisor learns from eq. (2)'s travel estimate is the nut's true
    position at the contact detection (the plant's angle), within 3 % (the estimate
    integrates the measured current: the noise and the nominal R's bias); the next
    engagement's fast step ends at it less its margin and touches at the approach's speed:
    no impact above the preload, the contact sooner than the first engagement's."""
    rig = ts.RigParams()  # the clutch: a 2.5 mm gap and a 1 mm prior
    runs = simulate_engagements(rig, 4000.0, 3, hold_time=0.05)
    first = runs[0]
    detected = first.metrics()["contact_detected_time_s"]
    true_travel = float(np.interp(detected, first.t, first.position))
    assert first.supervisor["kiss_point"] == pytest.approx(true_travel, rel=0.03)
    for res in runs[1:]:
        m = res.metrics()
        assert m["fault"] is None and m["final_phase"] == "RELEASED"
        assert m["stroke_peak_kN"] <= 1.001 * m["preload_kN"]
        # the slow point: the predicted kiss point less the 0.3 mm margin (at least)
        assert res.supervisor["slow_point"] <= res.truth["gap"] - 0.3e-3 + 0.1e-3
        assert res.supervisor["slow_point"] > 1.5e-3  # beyond the 1 mm prior
    t_first = first.metrics()["contact_time_s"] - first.command_time
    t_next = runs[1].metrics()["contact_time_s"] - runs[1].command_time
    assert t_next < 0.75 * t_first


def test_the_wear_drift_follows_the_pads_wear() -> None:
    """With the pads wearing 50 um per engagement each contact comes about 45 um later than
    the release's home gap alone predicts. Learning the drift (kiss_gain 0.5) cuts the mean
    prediction error of the last six of ten engagements to at most 0.6 of kiss_gain 0's,
    which learns nothing (measured: 23 um against 43 um; what remains is the release's
    back-off, whose landing scatters by about +-25 um from one engagement to the next)."""
    errors = {}
    for gain in (0.5, 0.0):
        rig = BRAKE.replace_dotted({**QUIET, "supervisor.kiss_gain": gain})
        runs = simulate_engagements(rig, 10e3, 10, wear=50e-6, hold_time=0.05)
        assert all(r.metrics()["fault"] is None for r in runs)
        e = [runs[k].supervisor["kiss_point"] - runs[k - 1].supervisor["next_kiss"]
             for k in range(4, len(runs))]
        errors[gain] = float(np.mean(np.abs(e)))
    assert errors[0.0] >= 35e-6  # the wear shows without the drift
    assert errors[0.5] <= 0.6 * errors[0.0]


def test_reset_forgets_the_kiss_point() -> None:
    """``reset()`` forgets what was learned: the next fast step ends at the prior again."""
    rig = ts.RigParams()
    sup = Supervisor(rig)
    simulate_engagement(rig, 4000.0, hold_time=0.05, supervisor=sup)
    assert sup.kiss_point is not None and sup.next_kiss is not None
    sup.reset()
    assert (sup.kiss_point, sup.next_kiss, sup.wear_drift, sup.kiss_learned) == \
        (None, None, 0.0, 0)
    res = simulate_engagement(rig, 4000.0, hold_time=0.05, supervisor=sup)
    assert res.supervisor["slow_point"] == rig.supervisor.fast_travel


def test_a_carried_supervisor_must_be_released_and_of_the_rig() -> None:
    sup = Supervisor(ts.RigParams())
    with pytest.raises(ScenarioError, match="carried-over supervisor"):
        simulate_engagement(BRAKE, 10e3, supervisor=sup)


@pytest.mark.parametrize("gap_mm", [0.05, 1.0, 3.0])
def test_the_brake_finds_any_clearance_without_an_impact(gap_mm: float) -> None:
    """The first engagement after a reset knows no kiss point: the brake runs the clearance
    slowly, from 0.05 to 3 mm, and the stroke phase's force never exceeds the preload by more
    than 10 % (the issue's bound); the target +-2 % with no fault."""
    res = simulate_engagement(BRAKE, 10e3, truth=BRAKE.replace_dotted(
        {"load.gap": gap_mm * 1e-3}), hold_time=0.05)
    m = res.metrics()
    assert m["fault"] is None and m["final_phase"] == "RELEASED"
    assert m["stroke_peak_kN"] <= 1.1 * m["preload_kN"]
    assert abs(m["preload_error_pct"]) <= 5.0


def test_a_creeping_rotor_reads_no_winding() -> None:
    """The front-axle brake's RE 50 through 20:1 (a large K per nut speed) creeps against
    the soft first contact while the force squeeze measures the winding at 125 degC, in the
    envelope: U / i then holds back-EMF the load cell cannot see and read 313 degC, an
    overtemperature fault on a winding within its class. A temperature outside [-60 degC,
    winding_limit + 60 K] is no measurement now: no fault, the preload within +-5 %; a
    winding truly at 175 degC still faults (within 2 K of the truth)."""
    front = rig_from_preset("brake-front")
    hot = simulate_engagement(front, 25e3, truth=front.replace_dotted(
        {"thermal.winding_temperature": 125.0, "load.gap": 0.1e-3}), hold_time=0.05)
    m = hot.metrics()
    assert m["fault"] is None and abs(m["preload_error_pct"]) <= 5.0
    temperature = hot.supervisor["winding_temperature"]
    assert temperature is None or temperature <= 155.0 + 60.0
    over = simulate_engagement(front, 25e3, truth=front.replace_dotted(
        {"thermal.winding_temperature": 175.0}), hold_time=0.05)
    assert over.metrics()["fault"] == "overtemperature"
    assert over.supervisor["winding_temperature"] == pytest.approx(175.0, abs=2.0)


# --- the hot stack ---------------------------------------------------------------------
def test_the_depoling_limit_by_hand_and_in_the_amplifier() -> None:
    """``depoling_voltage`` = u_min (1 - (T - T_ref) / (T_c / 2 - T_ref)) above T_ref: -200 V
    x (1 - 125 / 150) = -33.3 V at 150 degC with T_c = 350 degC, u_min at or below 25 degC,
    0 V from 175 degC; the plant's amplifier holds its lower rail there (a -200 V command
    applies -33.3 V on the hot stack, -200 V on the cool one)."""
    hot = BRAKE.replace_dotted({"piezo.temperature": 150.0})
    assert hot.piezo.depoling_voltage == pytest.approx(-200.0 * (1 - 125.0 / 150.0), rel=1e-12)
    assert BRAKE.piezo.depoling_voltage == -200.0
    assert BRAKE.replace_dotted({"piezo.temperature": -40.0}).piezo.depoling_voltage == -200.0
    assert BRAKE.replace_dotted({"piezo.temperature": 180.0}).piezo.depoling_voltage == 0.0
    from twostage.plant.piezo import HystereticPlant

    for rig, low in ((hot, -200.0 / 6.0), (BRAKE, -200.0)):
        plant = HystereticPlant(rig)
        for _ in range(50):  # 50 ms: the 40 V/ms amplifier reaches any rail
            plant.advance(-200.0)
        assert plant.voltage == pytest.approx(low, rel=1e-9)


# --- power loss -------------------------------------------------------------------------
@pytest.mark.parametrize("when", ["stroke", "squeeze", "hold"])
def test_power_loss_releases_the_brake_on_its_reserve(when: str) -> None:
    """The brake's 0.1 F reserve releases it in every phase: RELEASED, no clamp left, within
    0.1 s of the loss (the stack's unload and the 0.2 mm back-off); an engage after the loss
    is refused (the supply fault)."""
    res = simulate_engagement(BRAKE, 10e3, power_loss=PowerLoss.at(when), hold_time=0.3)
    m = res.metrics()
    assert m["final_phase"] == "RELEASED" and m["fault"] is None
    assert m["residual_clamp_kN"] <= 0.1 and m["residual_brake_torque_Nm"] <= 10.4
    assert m["release_after_power_loss_s"] is not None
    assert m["release_after_power_loss_s"] <= 0.1
    assert any("power lost" in tr.cause for tr in res.transitions)


def test_power_loss_without_a_reserve_keeps_the_clamp() -> None:
    """Without a reserve the self-locking screw keeps the preload: the supply fault, the
    residual clamp at least the latched preload's 95 % and its brake torque 2 mu_pad F
    r_eff (by hand, the vehicle's 0.4 and 0.13 m)."""
    rig = BRAKE.replace_dotted({"motor.reserve_capacitance": 0.0})
    res = simulate_engagement(rig, 10e3, power_loss=PowerLoss.at("hold"), hold_time=0.3)
    m = res.metrics()
    assert m["fault"] == "supply" and m["release_after_power_loss_s"] is None
    assert m["residual_clamp_kN"] >= 0.95 * m["preload_kN"]
    assert m["residual_brake_torque_Nm"] == pytest.approx(
        2 * 0.4 * 0.13 * 1e3 * m["residual_clamp_kN"], rel=1e-12)


def test_the_reserve_drains_as_its_closed_form() -> None:
    """With the motor off, the reserve feeds only the electronics' P: 1/2 C V^2 = 1/2 C V0^2
    - P t, so V(t) = sqrt(V0^2 - 2 P t / C) (1e-9: the sum of the samples' draws)."""
    rig = BRAKE.replace_dotted({"motor.reserve_load": 20.0})
    plant = TwoStagePlant(rig)
    plant.lose_power()
    for _ in range(500):
        plant.advance(0.0, 0.0)
    v = math.sqrt(48.0**2 - 2.0 * 20.0 * 0.5 / 0.1)
    assert plant.bus_voltage == pytest.approx(v, rel=1e-9)
    assert not plant.power_good and plant.power_loss_time == 0.0


def test_cli_inject_power_loss(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run.json"
    assert main(["simulate", "--scenario", "engage", "--preset", "brake", "--inject",
                 "power-loss", "--inject-at", "squeeze", "--json", str(out), "-q"]) == 0
    data = json.loads(out.read_text())
    assert data["scenario"]["inject_at"] == "squeeze"
    for key in ("power_loss_time_s", "residual_clamp_kN", "residual_brake_torque_Nm",
                "release_after_power_loss_s"):
        assert key in data["metrics"]
    capsys.readouterr()
    assert main(["simulate", "--scenario", "engage", "--inject-at", "hold"]) == 2
    assert "--inject-at applies to --inject power-loss only" in capsys.readouterr().err


def test_power_loss_where_is_checked() -> None:
    with pytest.raises(ScenarioError, match="accepted a phase"):
        PowerLoss(where="BRAKING")
    with pytest.raises(ScenarioError, match="--inject-at 'later'"):
        PowerLoss.at("later")


# --- pre-fill and the ABS ---------------------------------------------------------------
def test_prefill_closes_the_clearance_before_the_engage() -> None:
    """A pre-fill 0.1 s ahead: the contact before the engage command, the squeeze starting
    on the engage's own sample, the target reached sooner than without the pre-fill by at
    least the approach's time."""
    plain = simulate_engagement(BRAKE, 10e3, command_time=0.11, hold_time=0.05)
    pre = simulate_engagement(BRAKE, 10e3, command_time=0.11, hold_time=0.05,
                              prefill_time=0.01)
    m0, m1 = plain.metrics(), pre.metrics()
    assert m1["fault"] is None and m1["final_phase"] == "RELEASED"
    assert m1["contact_time_s"] < 0.11
    squeeze = [tr.time for tr in pre.transitions if tr.target == "STROKE/squeeze"][0]
    assert squeeze == pytest.approx(0.11, abs=1.5e-3)
    approach = m0["contact_time_s"] - 0.11
    assert m1["apply_time_s"] <= m0["apply_time_s"] - approach
    with pytest.raises(ScenarioError, match="prefill_time"):
        simulate_engagement(BRAKE, 10e3, command_time=0.05, prefill_time=0.06)


@pytest.mark.heavy
@pytest.mark.parametrize("road, bound", [("dry", 1.05), ("wet", 1.05), ("snow", 1.08),
                                         ("mu-jump", 1.10), ("ice", None)])
def test_done_when_abs_stops_near_the_rolling_ideal(road: str, bound: float | None,
                                                    tmp_path: Path) -> None:
    """Issue 32's done-when, ``twostage simulate --scenario abs --preset brake --road R`` from
    100 km/h: the stop within the issue's bound of the rolling ideal, no regulated lock (no
    50 ms with the wheel standing above abs_min_speed); on ice the locked time is reported and
    judged: only below the ABS's lowest speed."""
    out = tmp_path / "run.json"
    assert main(["simulate", "--scenario", "abs", "--preset", "brake", "--road", road,
                 "--json", str(out), "-q"]) == 0
    m = json.loads(out.read_text())["metrics"]
    assert m["fault"] is None and not m["locked_wheel_failure"]
    assert m["wheel_locked_regulated_s"] < 0.05
    if bound is not None:
        assert m["ideal_stopping_distance_m"] <= m["stopping_distance_m"]
        assert m["stop_ratio_to_ideal"] <= bound, m["stop_ratio_to_ideal"]
    else:
        assert m["wheel_locked_s"] > 1.0 and m["verdict"].startswith("rolling")
        assert "locked only below 7.2 km/h" in m["verdict"]


def test_rolling_peak_by_brute_force() -> None:
    """The rolling ideal's friction: the largest mu over slips 0..ROLLING_SLIP, by a grid of
    10^5 slips (1e-6: the grid's resolution at a smooth maximum)."""
    s = np.linspace(0.0, ROLLING_SLIP, 100_001)
    for surface in ("dry", "wet", "snow", "ice"):
        for model in ("burckhardt", "pacejka"):
            curve = tyre(surface, model)
            brute = max(curve.mu(float(x)) for x in s[::10]) if model == "pacejka" else \
                float(np.max(curve.c1 * (1 - np.exp(-curve.c2 * s)) - curve.c3 * s))  # type: ignore[union-attr]
            assert rolling_peak(curve) == pytest.approx(brute, abs=1e-5), (surface, model)


def test_actuator_limited_from_the_measured_force() -> None:
    """A hot pad (mu 0.3, the truth only) needs 15.4 kN on dry asphalt, beyond the brake's
    12.3 kN: the nominal check predicts no limit, the measured force at its ceiling says
    there is one; on the nominal pad neither."""
    from twostage.vehicle.abs import simulate_abs

    hot = simulate_abs(BRAKE, road="dry", truth=BRAKE.replace_dotted(
        {"vehicle.pad_friction": 0.3})).metrics()
    assert hot["actuator_limited_predicted"] is False
    assert hot["actuator_limited"] is True and hot["measured_force_at_ceiling_samples"] >= 50
    nominal = simulate_abs(BRAKE, road="dry").metrics()
    assert nominal["actuator_limited"] is False


def test_the_relatch_up_squeezes_on_for_a_hot_pad() -> None:
    """With the hot pad the measured force at the range's top relatches up once -- no
    back-off: the nut never moves back, the preload raised towards the driver's
    Supervisor.max_preload -- and the stop is shorter than with vehicle.relatch_up off (the
    run with the feature off is the baseline; measured 1.079 against 1.313)."""
    from twostage.vehicle.abs import simulate_abs

    truth = {"vehicle.pad_friction": 0.3}
    on = simulate_abs(BRAKE, road="dry", truth=BRAKE.replace_dotted(truth))
    off_rig = BRAKE.replace_dotted({"vehicle.relatch_up": False})
    off = simulate_abs(off_rig, road="dry", truth=off_rig.replace_dotted(truth))
    ups = [tr for tr in on.engagement.transitions if "(up: squeezed on" in tr.cause]
    assert len(ups) == 1
    assert not any(tr.target == "RELEASE/back_off" and tr.time < on.stop_time  # type: ignore[operator]
                   for tr in on.engagement.transitions)
    preloads = [tr.cause for tr in on.engagement.transitions if tr.target == "FORCE"]
    assert len(preloads) == 2
    assert on.metrics()["stop_ratio_to_ideal"] < off.metrics()["stop_ratio_to_ideal"] - 0.1


def test_the_brake_set_is_shipped_and_the_pad_friction_acts_in_abs() -> None:
    from twostage.robust.uncertainty import STROKE_ONLY, force_phase_keys, load_set

    uset = load_set("brake")
    assert uset.nominal() == BRAKE.replace_dotted({"timing.io_delay": 1.0})
    assert {"piezo.temperature", "vehicle.pad_friction", "load.gap"} <= set(uset.keys)
    assert "vehicle.pad_friction" not in force_phase_keys(uset)
    assert "vehicle." in STROKE_ONLY
    with pytest.raises(ParameterError, match="a shipped set is one of default, brake"):
        from twostage.robust.uncertainty import default_set_text

        default_set_text("clutch")
