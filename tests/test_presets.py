"""The rig presets (``--preset clutch|brake``): the brake checked by hand, the done-when runs.

Independent references: the screw's lead and friction angles and the trip current are
derived here from the thread geometry by hand; the force per volt from the series law of
eq. (3); the brake's force phase against the clutch's through the exact scaling the preset
is built on (every force x 2, the same voltages); the issue's engagement bounds.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage.cli import main
from twostage.cli.parser import build_parser
from twostage.control import MPC
from twostage.control.catalog import NAMES, make_controller
from twostage.control.supervisor import Supervisor
from twostage.experiments.compare import SCENARIOS, scenarios_for
from twostage.plant.stroke import ScrewModel
from twostage.presets import RIG_PRESETS, rig_from_preset
from twostage.sim import simulate
from twostage.sim.references import Sine

BRAKE = rig_from_preset("brake")
DOCS = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"


def test_clutch_preset_is_the_default_rig() -> None:
    assert rig_from_preset("clutch") == ts.RigParams() == rig_from_preset(None)


def test_unknown_preset_names_the_accepted_ones() -> None:
    with pytest.raises(ts.ParameterError, match="preset 'disc': accepted clutch, brake"):
        rig_from_preset("disc")


def test_brake_screw_self_locks_by_hand() -> None:
    """Tr20x4: lead angle atan(4 / (pi 18)) = 4.046 deg below the friction angle
    atan(0.15 / cos 15 deg) = 8.827 deg; self-locking down to mu = tan(4.046 deg) cos 15 deg
    = 0.0683, below the envelope's lowest thread friction 0.08 (hand values, 1e-3 deg: the
    rounding of the figures quoted)."""
    screw = ScrewModel.from_rig(BRAKE)
    assert math.degrees(screw.lead_angle) == pytest.approx(4.046, abs=1e-3)
    assert math.degrees(screw.friction_angle) == pytest.approx(8.827, abs=1e-3)
    assert screw.self_locking
    mu_limit = math.tan(math.atan(4.0 / (math.pi * 18.0))) * math.cos(math.radians(15.0))
    assert mu_limit == pytest.approx(0.0683, abs=1e-4) and mu_limit < 0.08
    low = ScrewModel.from_rig(BRAKE.replace_dotted({"screw.friction_coefficient": 0.08}))
    assert low.self_locking


def test_brake_reaches_10_kN_with_margin_by_hand() -> None:
    """Series law: K_F = (F_blocked / u_max) K_b / (K_b + K_p), K_p = F_blocked / stroke:
    25 N/V x 8e7 / (8e7 + 2.381e8) = 6.287 N/V; 6 kN + 1000 V x K_F = 12.29 kN > 10 kN."""
    kp = 25e3 / 105e-6
    kv = 25.0 * 8e7 / (8e7 + kp)
    assert BRAKE.force_per_volt == pytest.approx(kv, rel=1e-12)
    assert kv == pytest.approx(6.287, abs=1e-3)
    assert BRAKE.load.preload + 1000.0 * kv > 1.2e4


def test_brake_trip_current_and_squeeze_fit_the_48_V_supply_by_hand() -> None:
    """I_lim = F lead / (2 pi eta_s eta_g n K) with eta_s = tan(lambda) / tan(lambda + phi),
    F = preload + return spring at the gap, for the Tr20x4, 14:1 and K = 0.0431 N m/A; the
    squeeze voltage 1.05 R I_lim < 48 V and the trip current below the driver's 60 A limit;
    the backstop 1.6 I_lim; the largest preload a relatch can squeeze, 0.9 x the least of
    57 A (95 % of the 60 A current sensor), 56.7 A (0.7 x 48 V / 0.5925 Ohm: a hot winding's
    stall current) and the 60 A driver, x the force per ampere, less the return spring."""
    lam = math.atan(4e-3 / (math.pi * 18e-3))
    phi = math.atan(0.15 / math.cos(math.radians(15.0)))
    eta_s = math.tan(lam) / math.tan(lam + phi)
    force = 6000.0 + 50.0 + 2e3 * 0.2e-3  # the return spring at the 0.2 mm clearance
    i_lim = force * 4e-3 / (2 * math.pi * eta_s * 0.81 * 14.0 * 0.0431)
    sup = Supervisor(BRAKE)
    assert sup.trip_current == pytest.approx(i_lim, rel=1e-12)
    assert 1.05 * 0.5925 * i_lim == pytest.approx(sup.squeeze_voltage, rel=1e-12)
    assert sup.squeeze_voltage < 48.0 and i_lim < 60.0
    assert sup.backstop_current == pytest.approx(min(1.6 * i_lim, 57.0), rel=1e-12)
    amps = min(57.0, 0.7 * 48.0 / 0.5925, 60.0)
    assert sup.max_preload == pytest.approx(0.9 * amps * force / i_lim - 50.4, rel=1e-12)


def test_the_clutch_cannot_clamp_10_kN_the_brake_can() -> None:
    """The issue's starting point: on the clutch 10 kN is unreachable (its message names the
    preload needed); on the brake it is within the stack's range."""
    assert not Supervisor(ts.RigParams()).force_range(1250.0)[1] >= 1e4
    lo, hi = Supervisor(BRAKE).reachable_range
    assert lo < 1e4 < hi


@pytest.mark.parametrize("preset, target, preload", [("brake", 10.0, 6.0),
                                                     ("brake-front", 25.0, 20.9)])
@pytest.mark.parametrize("gap", ["0.1", "0.2", "0.3"])
def test_done_when_brakes_engage_at_their_running_clearance(
        preset: str, target: float, preload: float, gap: str, tmp_path: Path) -> None:
    """Issue 32's done-when: ``twostage simulate --scenario engage --preset P --gap-mm G``
    at a disc brake's running clearance, the preset's own target (brake 10 kN, brake-front
    25 kN): the target +-2 % reached and held with no fault, RELEASED at the end, the
    preload within +-5 %, and no impact: the stroke phase's largest force at most 1.1 x the
    preload (the first engagement after a reset: nothing learned, the clearance approached
    slowly). The apply times are docs/parameters.md's table (checked against it)."""
    out = tmp_path / "run.json"
    assert main(["simulate", "--scenario", "engage", "--preset", preset, "--gap-mm", gap,
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    m = data["metrics"]
    assert m["target_kN"] == target
    assert m["fault"] is None and m["final_phase"] == "RELEASED"
    assert m["apply_time_s"] is not None and m["apply_time_s"] <= 0.15
    assert abs(m["preload_kN"] - preload) <= 0.05 * preload
    assert m["stroke_peak_kN"] <= 1.1 * m["preload_kN"]
    assert m["force_overshoot_pct"] <= 2.0
    assert data["scenario"]["release"] is True and data["rig"]["motor"]["supply_voltage"] == 48
    # docs/parameters.md quotes these runs: its table must be what the command gives.
    row = (f"| {preset} | {gap} mm | {m['apply_time_s']:.3f} s | {m['preload_kN']:.3f} kN "
           f"({m['preload_error_pct']:+.2f} %) | {m['stroke_peak_kN'] / m['preload_kN']:.3f} | "
           f"{1e3 * m['detection_delay_s']:.1f} ms | {m['release_time_s']:.3f} s |")
    assert row in DOCS.read_text(), row


def test_no_release_ends_clamped(tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    assert main(["simulate", "--scenario", "engage", "--preset", "brake",
                 "--target-force-kN", "10", "--no-release", "--json", str(out)]) == 0
    m = json.loads(out.read_text())["metrics"]
    assert m["final_phase"] == "HOLD" and m["release_time_s"] is None


def test_no_release_is_refused_off_the_engage_scenario(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--no-release"]) == 2
    assert "--no-release applies to --scenario engage only" in capsys.readouterr().err


def test_brake_force_phase_is_the_clutch_scaled_by_two() -> None:
    """The preset's design rule, checked by simulation: twice the stack area, pad stiffness
    and load-cell noise, lambda x 4 and references mapped by F -> 3.5 kN + 2 F give the same
    voltages, so F_brake = 3.5 kN + 2 F_clutch sample by sample (1e-9 relative: rounding of
    the two computations)."""
    clutch = ts.RigParams()
    runs = {}
    for name, rig in (("clutch", clutch), ("brake", BRAKE)):
        ex = rig.experiments
        ref = Sine(mean=ex.force(3000.0), amplitude=ex.span(1000.0), freq=10.0)
        runs[name] = simulate(rig, MPC.from_rig(rig), ref, duration=0.3)
    np.testing.assert_allclose(runs["brake"].voltage, runs["clutch"].voltage, rtol=1e-9,
                               atol=1e-9)
    np.testing.assert_allclose(runs["brake"].force - 3500.0, 2.0 * (runs["clutch"].force),
                               rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("name", [n for n in NAMES if n != "mpc-inverse-pi"])
def test_every_tuned_controller_carries_over_to_the_brake_in_volts(name: str) -> None:
    """The lambdas and PID gains tuned on the clutch are scaled by the force scale (lambda x
    s^2, Kp / s), so each controller drives the brake with the clutch's voltages (1e-9 V:
    rounding; mpc-inverse-pi identifies its own model from open-loop data instead)."""
    volts = []
    for rig in (ts.RigParams(), BRAKE):
        ex = rig.experiments
        ref = Sine(mean=ex.force(3000.0), amplitude=ex.span(1000.0), freq=10.0)
        volts.append(simulate(rig, make_controller(name, rig), ref, duration=0.2).voltage)
    np.testing.assert_allclose(volts[1], volts[0], rtol=0, atol=1e-9)


def test_experiment_levels_map_the_paper_levels() -> None:
    """Identity on the clutch (the paper's 1.25 -> 3.5 kN step and 3 +- 1 kN sines); on the
    brake 3.5 kN + 2 F: the step 6 -> 10.5 kN, the sines 9.5 +- 2 kN."""
    assert SCENARIOS == scenarios_for(ts.RigParams())
    ref = {sc.key: sc.reference for sc in SCENARIOS}
    assert (ref["step"].initial, ref["step"].final) == (1250.0, 3500.0)  # type: ignore[attr-defined]
    brake = {sc.key: sc.reference for sc in scenarios_for(BRAKE)}
    assert (brake["step"].initial, brake["step"].final) == (6000.0, 10500.0)  # type: ignore[attr-defined]
    assert (brake["sine10"].mean, brake["sine10"].amplitude) == (9500.0, 2000.0)  # type: ignore[attr-defined]


def test_preset_first_then_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "rig.toml"
    cfg.write_text("[load]\npreload = \"5 kN\"\n")
    assert main(["params", "--preset", "brake", "--config", str(cfg)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("# preset: brake")
    rig = ts.loads_toml(text)
    assert rig.load.preload == 5000.0 and rig.piezo.blocked_force == 25e3
    assert main(["params", "--config", str(cfg)]) == 0  # no preset: the clutch under it
    assert ts.loads_toml(capsys.readouterr().out).piezo.blocked_force == 12.5e3


def test_params_preset_prints_the_whole_commented_set(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["params", "--preset", "brake"]) == 0
    text = capsys.readouterr().out
    assert ts.loads_toml(text) == BRAKE
    for line in text.splitlines():
        if "=" in line and not line.startswith("#"):
            assert "# " in line and "accepted" in line  # every key commented


def test_every_command_with_config_takes_preset() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    with_config = [name for name, p in sub.choices.items()
                   if any("--config" in a.option_strings for a in p._actions)]
    assert {"params", "simulate", "compare", "tune", "export-c", "identify", "reproduce",
            "size"} <= set(with_config)
    for name in with_config:
        flags = {s for a in sub.choices[name]._actions for s in a.option_strings}
        assert "--preset" in flags, name
    assert set(RIG_PRESETS) == {"clutch", "brake", "brake-front"}


def test_a_whole_params_file_as_config_warns_of_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Keys at the value they have anyway change nothing, so they get no inert-key warning;
    a changed inert key still does."""
    assert main(["params"]) == 0
    full = tmp_path / "full.toml"
    full.write_text(capsys.readouterr().out)
    assert main(["params", "--config", str(full)]) == 0
    assert "warning" not in capsys.readouterr().err
    part = tmp_path / "part.toml"
    part.write_text("[sensor]\nadc_range = 30000.0\n")
    assert main(["params", "--config", str(part)]) == 0
    assert "sensor.adc_range has no effect" in capsys.readouterr().err


def test_sweeps_and_studies_take_a_preset_in_their_rig_table() -> None:
    """``[rig] preset = "brake"`` expands to the preset's overrides, then the table's own;
    the built-in study scenarios and a sweep's default levels follow the preset's map."""
    from twostage.robust.uncertainty import parse_set
    from twostage.sweep.run import scenario_reference
    from twostage.sweep.spec import parse_spec

    uset = parse_set({"set": {"samples": 2, "scenarios": ["sine10", "engage"]},
                      "rig": {"preset": "brake", "load.preload": 5500.0},
                      "parameters": {"piezo.wn": {"dist": "uniform", "relative": 0.1}}})
    assert uset.nominal() == BRAKE.replace_dotted({"load.preload": 5500.0})
    scen = uset.scenarios
    assert (scen["sine10"]["mean_kN"], scen["sine10"]["amplitude_kN"]) == (9.5, 2.0)
    assert scen["engage"]["target_kN"] == 10.0
    spec = parse_spec({"sweep": {"name": "b", "sampling": "grid", "engine": "single"},
                       "rig": {"preset": "brake"},
                       "parameters": {"piezo.wn": {"values": [1000.0, 1100.0]}},
                       "scenario": {"kind": "sine", "freq": 10.0, "duration": 0.1}})
    ref = scenario_reference(spec.scenario, BRAKE)
    assert (ref.mean, ref.amplitude) == (9500.0, 2000.0)  # type: ignore[attr-defined]
    with pytest.raises(ts.ParameterError, match=r"\[rig\] preset = 'disc': accepted clutch"):
        parse_set({"set": {}, "rig": {"preset": "disc"},
                   "parameters": {"piezo.wn": {"dist": "uniform", "relative": 0.1}}})


@pytest.mark.heavy
def test_export_compare_and_identify_take_the_brake(tmp_path: Path) -> None:
    """The other commands on the brake: export-c writes the brake's MPC (its lambda, its
    force per volt in the model), compare runs at the brake's levels, identify recovers the
    brake's preload from a brake step log (the 10 N noise on a 4.5 kN step: within 1 %)."""
    assert main(["export-c", "--preset", "brake", "--out", str(tmp_path / "c")]) == 0
    exp = json.loads((tmp_path / "c" / "export.json").read_text())
    assert exp["lam"] == 2e-3 and exp["rig"]["piezo"]["blocked_force"] == 25e3
    assert main(["compare", "--preset", "brake", "--controller", "mpc", "pid", "--scenario",
                 "sine10", "--no-tune", "--out", str(tmp_path / "cmp")]) == 0
    doc = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert {r["controller"] for r in doc["rows"]} == {"paper MPC", "PID"}
    step = tmp_path / "step.csv"
    assert main(["simulate", "--preset", "brake", "--scenario", "step", "--controller",
                 "open-loop", "--duration-s", "0.3", "--csv", str(step)]) == 0
    assert main(["identify", "--preset", "brake", "--step", str(step), "--out",
                 str(tmp_path / "id")]) == 0
    fitted = ts.load_toml(tmp_path / "id" / "rig.toml")
    assert fitted.load.preload == pytest.approx(6000.0, rel=0.01)
    assert fitted.piezo.blocked_force == 25e3  # from the preset: the log does not set it


def test_the_paper_runs_on_the_brake_are_the_clutchs_in_volts() -> None:
    """reproduce --preset brake: each paper run at the brake's levels with the paper's
    lambda x force_scale^2 is the clutch's run in volts (1e-9 V), so every claim is judged
    on the same loops; the open-loop square (relative to the preload, in volts) too."""
    from twostage.experiments.paper import paper_runs, run_one

    keys = ("fig08_openloop_square", "step_lam0.0005", "sine10hz_lam0.00025")
    clutch = {r.key: r for r in paper_runs(ts.RigParams())}
    brake = {r.key: r for r in paper_runs(BRAKE)}
    for key in keys:
        vc = run_one(ts.RigParams(), clutch[key]).voltage
        vb = run_one(BRAKE, brake[key]).voltage
        np.testing.assert_allclose(vb, vc, rtol=0, atol=1e-9, err_msg=key)


@pytest.mark.parametrize("preset", ["brake", "brake-front"])
def test_the_tools_own_files_read_back_without_a_warning(
        preset: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 33: ``params --preset brake`` output, read back as --config, warned that the
    preset's thermal keys cannot act while thermal.model is false. A whole set the tool wrote
    now reads back silently and gives the preset's rig; a file of the user's that sets such
    a key still warns."""
    assert main(["params", "--preset", preset]) == 0
    cfg = tmp_path / "rig.toml"
    cfg.write_text(capsys.readouterr().out)
    out = tmp_path / "run.json"
    assert main(["simulate", "--config", str(cfg), "--duration-s", "0.1", "--json", str(out),
                 "-q"]) == 0
    assert capsys.readouterr().err == ""
    assert json.loads(out.read_text())["rig"] == ts.params.to_dict(rig_from_preset(preset))
    mine = tmp_path / "mine.toml"
    mine.write_text("[thermal]\nthermal_resistance = 5.0\n")
    assert main(["simulate", "--config", str(mine), "--duration-s", "0.1", "-q",
                 "--json", str(out)]) == 0
    assert "thermal.thermal_resistance has no effect" in capsys.readouterr().err


def test_quiet_silences_notes_not_errors(capsys: pytest.CaptureFixture[str]) -> None:
    """``-q`` silences the ABS's notes (the actuator as the limit), never an error."""
    assert main(["simulate", "--scenario", "abs", "--speed-kmh", "20", "-q"]) == 0
    assert "twostage: note:" not in capsys.readouterr().err
    assert main(["simulate", "--scenario", "abs", "--speed-kmh", "20"]) == 0
    assert "twostage: note:" in capsys.readouterr().err
    assert main(["simulate", "--scenario", "abs", "--speed-kmh", "-1", "-q"]) == 2
    assert "twostage: error:" in capsys.readouterr().err
