"""The whole engagement: supervisor phases, contact detection over a grid, every fault."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage.cli import main
from twostage.control.supervisor import FAULTS, PAPER_STRATEGY, Supervisor
from twostage.experiments import engage
from twostage.sim.engage import SensorFault, simulate_engagement

PHASE_ORDER = ["RELEASED", "STROKE", "FORCE", "HOLD", "RELEASE", "RELEASED"]


def _phase_sequence(res: ts.sim.engage.EngagementResult) -> list[str]:
    seq = [str(res.phase[0])]
    for p in res.phase[1:]:
        if p != seq[-1]:
            seq.append(str(p))
    return seq


@pytest.fixture(scope="module")
def full() -> ts.sim.engage.EngagementResult:
    return simulate_engagement(ts.RigParams(), 4000.0, hold_time=0.3, release=True)


def test_full_engagement_runs_released_to_released(full) -> None:  # type: ignore[no-untyped-def]
    assert _phase_sequence(full) == PHASE_ORDER
    m = full.metrics()
    assert m["fault"] is None
    # The total force (preload + piezo) tracks the target: within 2 % over the whole hold.
    hold = full.phase == "HOLD"
    assert np.max(np.abs(full.force[hold] - 4000.0)) <= 0.02 * 4000.0
    assert m["engagement_time_s"] is not None and m["engagement_time_s"] < 0.5
    # Released: the stack at rest, the motor off, the pad clear of the rotor by about the
    # home gap (2.5 mm; the contact point is estimated from the current, +-0.15 mm).
    assert full.voltage_applied[-1] == pytest.approx(0.0, abs=1.0)
    assert full.motor_voltage[-1] == 0.0
    assert full.gap[-1] == pytest.approx(2.5e-3, abs=0.15e-3)
    assert m["release_time_s"] is not None and m["release_time_s"] < 0.3


@pytest.mark.parametrize("overrides", [  # 1.27, 1.96 kN: the voltage squeeze's preloads
    PAPER_STRATEGY, {**PAPER_STRATEGY, "supervisor.fast_voltage": 12.0,
                     "supervisor.fast_travel": 3.4e-3}])
def test_the_measured_preload_is_the_force_phase_operating_point(overrides) -> None:  # type: ignore[no-untyped-def]
    # The MPC's output map F = preload + K_F x must use the measured preload: with the
    # nominal one instead, the force would settle off target by (measured - nominal).
    # Over the second half of the hold the mean true force is within 10 N of the target
    # (the load cell's noise is 5 N per sample; the measured residual is about 2 N).
    rig = ts.RigParams().replace_dotted(overrides)
    res = simulate_engagement(rig, 4000.0, hold_time=0.3, release=False)
    hold = np.flatnonzero(res.phase == "HOLD")
    tail = res.force[hold[len(hold) // 2:]]
    assert abs(tail.mean() - 4000.0) < 10.0
    preload = res.metrics()["preload_measured_kN"] * 1e3
    assert abs(preload - rig.load.preload) > 10.0  # so the test sees a wrong map


def test_every_transition_is_logged_with_time_and_cause(full) -> None:  # type: ignore[no-untyped-def]
    phases_logged = [tr.target.split("/")[0] for tr in full.transitions]
    steps = [tr.target for tr in full.transitions]
    assert steps[:5] == ["STROKE/fast", "STROKE/approach", "STROKE/brake", "STROKE/squeeze",
                         "STROKE/settle"]
    assert phases_logged[-1] == "RELEASED"
    times = [tr.time for tr in full.transitions]
    assert times == sorted(times)
    assert all(tr.cause for tr in full.transitions)
    # The logged phase changes are exactly where the logged time series changes phase.
    changes = [float(full.t[k]) for k in range(1, len(full.t))
               if full.phase[k] != full.phase[k - 1]]
    logged = [tr.time for tr in full.transitions
              if tr.source.split("/")[0] != tr.target.split("/")[0]]
    assert changes == pytest.approx(logged)


def test_the_motor_is_off_and_the_screw_holds_in_the_force_phase(full) -> None:  # type: ignore[no-untyped-def]
    force_phase = (full.phase == "FORCE") | (full.phase == "HOLD")
    assert np.all(full.motor_voltage[force_phase] == 0.0)
    positions = full.position[force_phase]
    assert np.ptp(positions) == 0.0  # self-locking: the nut does not move at all


def test_trip_current_follows_from_the_preload() -> None:
    rig = ts.RigParams()
    sup = Supervisor(rig)
    # I_lim = (F_pre + F_spring) lead / (2 pi eta_s eta_g n K), by hand with RIG.md's values.
    lam = math.atan(2e-3 / (math.pi * 9e-3))
    phi = math.atan(0.15 / math.cos(math.radians(15)))
    eta_s = math.tan(lam) / math.tan(lam + phi)
    spring = 50.0 + 2e3 * 2.5e-3
    expected = (1250.0 + spring) * 2e-3 / (2 * math.pi * eta_s * 0.85 * 5 * 0.0389)
    assert sup.trip_current == pytest.approx(expected, rel=1e-12)
    doubled = Supervisor(rig.replace_dotted({"load.preload": 2500.0}))
    assert doubled.trip_current == pytest.approx(
        (2500.0 + spring) / (1250.0 + spring) * expected, rel=1e-12)


GRID = list(itertools.product(engage.GAPS, engage.STIFFNESS, (0, 1)))


@pytest.mark.parametrize("gap, scale, seed", GRID)
def test_contact_detected_quickly_and_preload_on_target(gap: float, scale: float,
                                                         seed: int) -> None:
    # The bounds: detection within 5 ms of the true (simulated) first touch, and a
    # preload within +-10 % of 1.25 kN, whatever the true gap and contact stiffness; the
    # supervisor knows neither (it is built from the nominal rig).
    rig = ts.RigParams()
    true = rig.replace_dotted({"load.gap": gap, "load.contact_k1": 5e6 * scale,
                               "load.contact_k3": 5e14 * scale})
    res = simulate_engagement(rig, 4000.0, plant_rig=true, hold_time=0.05, release=False,
                              seed=seed)
    m = res.metrics()
    assert m["fault"] is None
    assert 0.0 < m["detection_delay_s"] <= 5e-3
    assert abs(m["preload_kN"] - 1.25) <= 0.10 * 1.25
    # The measured preload handed to the MPC is the load cell's (5 N noise, mean of 5).
    assert m["preload_measured_kN"] == pytest.approx(m["preload_kN"], abs=0.01)
    assert m["engagement_time_s"] is not None


def test_fast_approach_alone_would_let_kinetic_energy_decide_the_preload() -> None:
    # The pitfall the slow approach and the squeeze avoid: at 24 V all the way (no slow
    # approach), the preload is set by the rotor's kinetic energy, not by the trip current.
    # The load cell's contact (the force squeeze) brakes earlier, yet the impact still
    # clamps far above the preload; the force squeeze sees it on the load cell, backs the
    # nut off and approaches again slowly: the latched preload is then within its +-5 %.
    rig = ts.RigParams().replace_dotted({"supervisor.fast_travel": 3.4e-3})
    res = simulate_engagement(rig, 4000.0, hold_time=0.05, release=False)
    m = res.metrics()
    assert m["stroke_peak_kN"] > 1.5 * 1.25 and abs(m["preload_error_pct"]) <= 5.0
    assert [tr.target for tr in res.transitions].count("STROKE/back_off") == 1
    # With the paper's voltage squeeze the current alone finds the pad, later: so high that
    # the stack cannot come down to 4 kN, and the supervisor says so.
    res = simulate_engagement(rig.replace_dotted(PAPER_STRATEGY), 4000.0, hold_time=0.05,
                              release=False)
    assert res.metrics()["preload_kN"] > 2.0 * 1.25
    assert res.fault is not None and res.fault.name == "unreachable_reference"


def _ends_safe(res: ts.sim.engage.EngagementResult, name: str) -> None:
    assert res.fault is not None and res.fault.name == name
    assert res.safe_state()
    k = int(np.searchsorted(res.t, res.fault.time))
    assert np.all(res.motor_voltage[k:] == 0.0)
    assert np.all(res.voltage[k:] == 0.0)  # the stack is commanded to rest at once
    assert np.all(res.phase[k:] == "FAULT")


@pytest.mark.parametrize("name", list(engage.FAULT_CASES))
def test_every_fault_reaches_its_safe_state(name: str) -> None:
    injection, target = engage.FAULT_CASES[name]
    rig = ts.RigParams()
    plant_rig, faults = ts.sim.engage.inject(injection, rig) if injection else (rig, ())
    res = simulate_engagement(rig, target, plant_rig=plant_rig, faults=faults)
    _ends_safe(res, name)
    assert res.fault is not None and len(res.fault.message) > 20
    assert "\n" not in res.fault.message


def test_fault_cases_cover_every_fault_name() -> None:
    assert set(engage.FAULT_CASES) == set(FAULTS)


def test_unreachable_reference_names_the_preload_needed() -> None:
    rig = ts.RigParams()
    res = simulate_engagement(rig, 5000.0)
    assert res.fault is not None
    # By hand: the stack adds 12.5 kN / 1000 V * K_b / (K_b + K_p) = 3.144 N/V up to 1000 V,
    # so 5 kN needs a preload of at least 5 - 3.144 = 1.856 kN.
    kb, kp = 4e7, 12.5e3 / 105e-6
    needed = 5.0 - 12.5 * kb / (kb + kp)
    assert f"{needed:.4g} kN" in res.fault.message
    assert res.fault.time == pytest.approx(0.01)  # refused at the command, before moving
    assert np.all(res.position == 0.0)


def test_force_sensor_failure_before_hold_is_caught_in_the_force_phase() -> None:
    res = simulate_engagement(ts.RigParams(), 4000.0,
                              faults=(SensorFault(sensor="force", phase="FORCE", delay=0.005,
                                                  value=25e3),))
    _ends_safe(res, "force_sensor")
    assert "25000" in res.fault.message  # type: ignore[union-attr]


def test_a_false_contact_in_the_squeeze_returns_to_the_approach() -> None:
    # Contact threshold below the running current: the approach "detects" contact at once.
    # The squeeze then finds the motor running free, and the supervisor resumes the approach.
    rig = ts.RigParams().replace_dotted({"supervisor.contact_current": 0.2})
    res = simulate_engagement(rig, 4000.0, hold_time=0.05, release=False)
    causes = [tr.cause for tr in res.transitions]
    assert any(c.startswith("false contact") for c in causes)


def test_supervisor_rejects_voltages_above_the_supply() -> None:
    with pytest.raises(ts.ScenarioError, match=r"supervisor.fast_voltage = 30 V .* \(0, 24\] V"):
        Supervisor(ts.RigParams().replace_dotted({"supervisor.fast_voltage": 30.0}))
    with pytest.raises(ts.ScenarioError, match="load.preload = 5000 N needs a trip current"):
        Supervisor(ts.RigParams().replace_dotted({"load.preload": 5000.0}))


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    """``twostage ARGS`` in this process: (exit status, stderr)."""
    code = main(list(args))
    return code, capsys.readouterr().err


def test_cli_engage_contract(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv_path, json_path = tmp_path / "e.csv", tmp_path / "e.json"
    code, err = _cli(capsys, "simulate", "--scenario", "engage", "--target-force-kN", "4",
                     "--gap-mm", "2.8", "--hold-s", "0.1", "--release", "--csv", str(csv_path),
                     "--json", str(json_path))
    assert code == 0, err
    header = csv_path.read_text().splitlines()[0].split(",")
    for column in ("t_s", "phase", "motor_voltage_V", "motor_current_A", "gap_mm", "force_kN",
                   "reference_kN", "voltage_V"):
        assert column in header
    data = json.loads(json_path.read_text())
    metrics = data["metrics"]
    for key in ("contact_time_s", "detection_delay_s", "preload_kN", "engagement_time_s",
                "release_time_s", "fault"):
        assert key in metrics
    assert metrics["fault"] is None
    assert data["scenario"]["true_gap_mm"] == pytest.approx(2.8)
    assert data["rig"]["load"]["gap"] == pytest.approx(2.5e-3)  # the supervisor's belief
    # The first touch is where the nut has travelled the true gap: gap_mm crosses 0 there.
    rows = [line.split(",") for line in csv_path.read_text().splitlines()[1:]]
    t = np.array([float(r[header.index("t_s")]) for r in rows])
    gap = np.array([float(r[header.index("gap_mm")]) for r in rows])
    k = int(np.argmax(gap <= 0.0))
    assert t[k - 1] < metrics["contact_time_s"] <= t[k]
    phases = [r[header.index("phase")] for r in rows]
    assert phases[0] == "RELEASED" and phases[-1] == "RELEASED"


@pytest.mark.parametrize("inject, fault", [("pad-missing", "no_contact"),
                                           ("hot-winding", "overtemperature"),
                                           ("seized-screw", "stall"),
                                           ("open-winding", "open_winding"),
                                           ("supply-low", "supply"),
                                           ("current-sensor", "current_sensor"),
                                           ("force-sensor", "force_sensor")])
def test_cli_fault_exits_nonzero_with_one_line(inject: str, fault: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _cli(capsys, "simulate", "--scenario", "engage", "--target-force-kN", "4",
                     "--inject", inject)
    assert code == 3
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"twostage: fault: {fault}: ")


def test_cli_fault_smoke() -> None:
    """The one real subprocess run of ``simulate``: a fault exits 3 with one line."""
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "simulate", "--scenario",
                           "engage", "--target-force-kN", "4", "--inject", "pad-missing"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twostage: fault: no_contact: ")
    assert json.loads(proc.stdout)["metrics"]["fault"] == "no_contact"


@pytest.mark.parametrize("args, text", [
    (["--target-force-kN", "-1"], "--target-force-kN = -1.0 is out of range: accepted (0, inf) "
                                  "kN"),
    (["--target-force-kN", "4", "--gap-mm", "200"], "--gap-mm = 200.0 is out of range"),
    (["--target-force-kN", "4", "--hold-s", "nan"], "--hold-s = nan is out of range"),
    (["--target-force-kN", "4", "--stiffness-scale", "0"], "--stiffness-scale = 0.0"),
    (["--target-force-kN", "4", "--duration", "0.001"],
     "--duration = 0.001 is out of range: accepted [0.01, 2000] s"),
])
def test_cli_engage_bad_input(args: list[str], text: str,
                              capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _cli(capsys, "simulate", "--scenario", "engage", *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and text in lines[0], err


def test_cli_engage_defaults_to_the_rigs_engagement_target(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Without --target-force-kN the engagement aims at the rig's experiments.engage_target
    (the clutch's 4 kN: Table-free, the paper's "about 4 kN for a typical clutch")."""
    out = tmp_path / "run.json"
    code, _ = _cli(capsys, "simulate", "--scenario", "engage", "--hold-s", "0.02",
                   "--json", str(out))
    assert code == 0
    data = json.loads(out.read_text())
    assert data["scenario"]["target_force_kN"] == 4.0 == data["metrics"]["target_kN"]


def test_cli_engage_options_need_the_engage_scenario(
        capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _cli(capsys, "simulate", "--scenario", "step", "--target-force-kN", "4")
    assert code == 2
    assert "--target-force-kN applies to --scenario engage only" in err


def test_cli_rejects_a_supervisor_voltage_above_the_supply(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "rig.toml"
    cfg.write_text("[supervisor]\napproach_voltage = 30.0\n")
    code, err = _cli(capsys, "simulate", "--scenario", "engage", "--target-force-kN", "4",
                     "--config", str(cfg))
    assert code == 2
    assert err.strip() == ("twostage: error: supervisor.approach_voltage = 30 V is out "
                           "of range: accepted (0, 24] V (motor.supply_voltage)")


def test_the_engagement_reads_the_true_rig_s_sensor_noise() -> None:
    # Issue 30's finding: the load cell's and the current sensor's noise came from the
    # nominal rig. The truth's: none on the true rig -> the readings are the plant's exactly;
    # 5 N on the true rig, none believed -> a spread of 5 N (10 %: the standard deviation of
    # a few hundred samples).
    import numpy as np

    quiet = {"sensor.noise_std": 0.0, "sensor.current_noise_std": 0.0}
    nominal = ts.RigParams()
    res = ts.simulate_engagement(nominal, 3000.0, plant_rig=nominal.replace_dotted(quiet),
                                 hold_time=0.1)
    assert np.array_equal(res.force_measured, res.force)
    noisy = ts.simulate_engagement(nominal.replace_dotted(quiet), 3000.0,
                                   plant_rig=nominal, hold_time=0.1, release=False)
    spread = float(np.std(noisy.force_measured - noisy.force))
    assert spread == pytest.approx(5.0, rel=0.10)
