"""The engagement across the production envelope (issue 28): the force squeeze's parts
against closed forms, the engagement from a cold start to a hot winding and over the
screw's friction on both presets, the real faults and their safe states, supply sag, and
the robustness report's attribution of a failing claim to the parameter that decides it."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

import twostage as ts
from twostage.control.monitors import ForceTrip, ResistanceMeter, StartBlanking
from twostage.control.supervisor import PAPER_STRATEGY
from twostage.presets import rig_from_preset
from twostage.robust.attribution import attribute
from twostage.robust.uncertainty import draw, parse_set
from twostage.sim.engage import SensorFault

PRESETS = ("clutch", "brake")


def _engage(preset: str, truth: dict, nominal: dict | None = None,  # type: ignore[type-arg]
            **kw: object) -> ts.sim.engage.EngagementResult:
    nom = rig_from_preset(preset).replace_dotted(nominal or {})
    return ts.simulate_engagement(nom, nom.experiments.engage_target,
                                  plant_rig=nom.replace_dotted(truth), hold_time=0.2, **kw)


# --- the parts, against closed forms ---------------------------------------------------
def test_force_trip_slope_is_the_ramps_and_it_trips_one_latency_early() -> None:
    # A noise-free ramp F = 100 + 20e3 t [N]: the least-squares slope is the ramp's to
    # rounding, and the trip fires at the first sample whose prediction reaches 1000 N.
    dt, latency = 1e-3, 2e-3
    trip = ForceTrip(target=1000.0, latency=latency, samples=1, dt=dt)
    k = 0
    while not trip.update(100.0 + 20e3 * k * dt):
        k += 1
    assert trip.slope == pytest.approx(20e3, rel=1e-9)
    # closed form: 100 + 20e3 (k dt + latency) >= 1000 first at k = 43
    assert k == math.ceil((900.0 / 20e3 - latency) / dt - 1e-9)


def test_resistance_meter_drops_the_transient() -> None:
    meter = ResistanceMeter(drop=2)
    for u, i in ((9.0, 0.0), (5.0, 1.0), (2.4, 2.0), (2.4, 2.0), (2.4, 2.0)):
        meter.update(u, i)
    assert meter.value == pytest.approx(1.2, rel=1e-12) and meter.samples == 3


def test_blanking_ends_when_an_exponential_inrush_settles() -> None:
    # i = 20 exp(-t / tau): its change over a sample falls below rate dt when
    # 20 (1 - exp(-dt / tau)) exp(-t / tau) < rate dt, t > tau ln(20 (1 - e^-dt/tau) / (rate dt))
    dt, rate, tau = 1e-3, 100.0, 7e-3
    blank = StartBlanking(rate=rate, samples=3, longest=0.1, dt=dt)
    blank.start(0.0)
    k = 0
    while blank.update(k * dt, 20.0 * math.exp(-k * dt / tau)):
        k += 1
    t_settle = tau * math.log(20.0 * (1.0 - math.exp(-dt / tau)) / (rate * dt))
    # the difference ending at sample k starts at (k - 1) dt: settled first at
    # k = floor(t_settle / dt) + 2; the third in a row ends the blanking
    assert k == math.floor(t_settle / dt) + 2 + 2
    # longer for a hot winding's slower decay, as a fixed time cannot be
    hot = StartBlanking(rate=rate, samples=3, longest=0.1, dt=dt)
    hot.start(0.0)
    j = 0
    while hot.update(j * dt, 14.0 * math.exp(-j * dt / 12e-3)):
        j += 1
    assert j > k


# --- the engagement across the envelope --------------------------------------------------
ENVELOPE = [{"thermal.winding_temperature": t} for t in (-40.0, 25.0, 80.0, 125.0)] + \
    [{"screw.friction_coefficient": mu} for mu in (0.08, 0.20)]


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("truth", ENVELOPE, ids=lambda d: "-".join(f"{v:g}" for v in d.values()))
def test_no_fault_and_the_preload_within_5_percent_across_the_envelope(
        preset: str, truth: dict) -> None:  # type: ignore[type-arg]
    m = _engage(preset, truth).metrics()
    assert m["fault"] is None, m["fault_message"]
    assert abs(m["preload_error_pct"]) <= 5.0  # the issue's +-5 %
    assert m["apply_time_s"] is not None and m["apply_time_s"] <= 0.5


#: The 0.11 brake's clearance and fast travel: the paper's strategy's own conditions (at the
#: brake's 0.2 mm running clearance it cannot engage at all, below).
OLD_BRAKE_GAP = {"load.gap": 2.5e-3, "supervisor.fast_travel": 1.4e-3,
                 "supervisor.home_gap": 2.5e-3}


@pytest.mark.parametrize("preset", PRESETS)
def test_the_apply_time_at_25_c_is_within_10_percent_of_the_paper_strategy(preset: str) -> None:
    gap = OLD_BRAKE_GAP if preset == "brake" else {}
    new = _engage(preset, {}, gap).metrics()["apply_time_s"]
    paper = _engage(preset, {}, {**gap, **PAPER_STRATEGY}).metrics()["apply_time_s"]
    assert new <= 1.1 * paper


def test_the_paper_strategy_over_clamps_a_running_clearance() -> None:
    """Issue 32's finding: at the brake's 0.2 mm the paper's strategy (no back-off, the
    voltage squeeze, a fixed 30 ms blanking) latches twice the preload and cannot reach the
    target; the learned approach with the force squeeze latches it within +-5 %."""
    m = _engage("brake", {}, PAPER_STRATEGY).metrics()
    assert m["fault"] == "unreachable_reference" and m["preload_kN"] > 1.5 * 6.0
    ours = _engage("brake", {}).metrics()
    assert ours["fault"] is None and abs(ours["preload_error_pct"]) <= 5.0


@pytest.mark.parametrize("preset", PRESETS)
def test_the_paper_strategy_fails_where_the_force_squeeze_holds(preset: str) -> None:
    # The baseline's defect, measured in the same run: a hot winding stalls the voltage
    # squeeze (its stall current cannot reach the nominal trip current).
    hot = {"thermal.winding_temperature": 80.0}
    assert _engage(preset, hot, PAPER_STRATEGY).metrics()["fault"] == "stall"
    assert _engage(preset, hot).metrics()["fault"] is None


@pytest.mark.parametrize("temperature", [-40.0, 25.0, 125.0])
def test_the_winding_temperature_is_measured_with_the_rotor_held(temperature: float) -> None:
    eng = _engage("clutch", {"thermal.winding_temperature": temperature})
    # copper's coefficient turns 1 % of R into 2.5 K; 5 K is a 2 % resistance error
    assert eng.supervisor["winding_temperature"] == pytest.approx(temperature, abs=5.0)


def test_a_load_cell_offset_is_tared() -> None:
    eng = _engage("clutch", {"sensor.offset": 100.0})
    assert eng.supervisor["tare"] == pytest.approx(100.0, abs=5.0)  # 10 samples of 5 N noise
    assert abs(eng.metrics()["preload_error_pct"]) <= 5.0


# --- supply --------------------------------------------------------------------------------
def test_a_sag_during_the_squeeze_waits_and_the_preload_still_holds() -> None:
    base = _engage("clutch", {})
    squeeze = [tr.time for tr in base.transitions if tr.target == "STROKE/squeeze"][0]
    sag = {"motor.sag_voltage": 6.0, "motor.sag_start": squeeze + 0.01,
           "motor.sag_duration": 0.03}
    eng = _engage("clutch", sag)
    m = eng.metrics()
    assert m["fault"] is None and abs(m["preload_error_pct"]) <= 5.0
    assert eng.supervisor["supply_limited_time"] > 0.0
    assert any("supply limit" in tr.cause for tr in eng.transitions)


def test_a_dead_supply_is_the_supply_fault() -> None:
    eng = _engage("clutch", {"motor.supply_voltage": 10.0})
    assert eng.metrics()["fault"] == "supply" and eng.safe_state()


# --- the real faults reach their safe states -------------------------------------------------
@pytest.mark.parametrize(("truth", "faults", "name"), [
    ({"motor.resistance": 1000.0}, (), "open_winding"),
    ({"screw.seized": True}, (), "stall"),
    ({"load.gap": 20e-3}, (), "no_contact"),
    ({"thermal.winding_temperature": 175.0}, (), "overtemperature"),
    ({}, (SensorFault(sensor="force", phase="STROKE", delay=0.12, value=0.0),),
     "force_sensor"),
    ({}, (SensorFault(sensor="force", phase="HOLD", delay=0.05),), "force_sensor"),
], ids=["open-winding", "seized-screw", "pad-missing", "beyond-class-F", "load-cell-dead",
        "load-cell-nan"])
def test_the_faults_reach_their_safe_states(truth: dict, faults: tuple, name: str) -> None:  # type: ignore[type-arg]
    eng = _engage("clutch", truth, faults=faults)
    assert eng.metrics()["fault"] == name, eng.metrics()["fault_message"]
    assert eng.safe_state()


# --- the robustness report explains its failures ----------------------------------------------
SET = """
[set]
name = "attr"
samples = 40
seed = 1
controllers = ["mpc"]
scenarios = ["engage"]

[parameters]
"thermal.winding_temperature" = { dist = "uniform", low = -40.0, high = 125.0 }
"load.gap" = { dist = "uniform", low = 2.0e-3, high = 3.0e-3 }
"timing.io_delay" = { dist = "uniform", low = 0.0, high = 1.0 }
"""


def test_attribution_names_the_one_parameter_that_decides_a_claim() -> None:
    # Rows built by hand: the preload fails exactly where the winding is above 60 C; the
    # other parameters are drawn but decide nothing.
    uset = parse_set(tomllib.loads(SET))
    samples = draw(uset)
    rows = []
    for k, s in enumerate(samples):
        hot = s["thermal.winding_temperature"] > 60.0
        rows.append({"id": k, "controller": "mpc", "scenario": "engage", "sample": k,
                     "role": "scored", "fault": "", "stable": True,
                     "preload_error_pct": 12.0 if hot else 1.0, "engagement_time_s": 0.3})
    a = attribute(uset, rows, samples, "OUT")["mpc"]["preload"]
    assert a["drivers"][0]["parameter"] == "thermal.winding_temperature"
    assert a["drivers"][0]["rho"] > 0.7
    assert a["threshold"]["side"] == "above" and a["threshold"]["explains"] == 1.0
    temps = sorted(s["thermal.winding_temperature"] for s in samples)
    below = max(t for t in temps if t <= 60.0)
    above = min(t for t in temps if t > 60.0)
    assert below < a["threshold"]["value"] < above
    assert a["worst"]["replay"] == f"twostage robustness --out OUT --replay {a['worst']['row']}"
    assert a["line"].startswith("preload: thermal.winding_temperature, rho = ")
    assert "no_fault" not in attribute(uset, rows, samples)["mpc"]  # it holds everywhere
    hot_ids = [r["id"] for r in rows if r["preload_error_pct"] > 5]
    assert a["worst"]["row"] in hot_ids and a["fails"] == len(hot_ids)
    assert np.isfinite(a["drivers"][0]["p"])


@pytest.mark.heavy
def test_the_docs_envelope_block_is_what_the_script_prints() -> None:
    # docs/engagement.md quotes scripts/envelope.py: regenerated, never hand-copied.
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "envelope.py"
    spec = importlib.util.spec_from_file_location("envelope_script", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    doc = mod.DOC.read_text(encoding="utf-8")
    block = doc[doc.index(mod.BEGIN) + len(mod.BEGIN):doc.index(mod.END)]
    assert block == "\n" + mod.tables()


def _cycles(sup: object, plant: object, n: int, target: float) -> list[float]:
    """``n`` engage-hold-release cycles of one supervisor on one plant (ideal sensors):
    the learned force per ampere after each."""
    from twostage.control.monitors import Phase

    learned, t, dt = [], 0.0, 1e-3
    for _ in range(n):
        sup.engage(target)  # type: ignore[attr-defined]
        held = None
        for _k in range(3000):
            u_m, u_p = sup.step(t, plant.current, plant.force,  # type: ignore[attr-defined]
                                bus_voltage=plant.bus_voltage,  # type: ignore[attr-defined]
                                applied_voltage=plant.applied_voltage)  # type: ignore[attr-defined]
            plant.advance(u_m, u_p,  # type: ignore[attr-defined]
                          current_mode=sup.motor_mode == "current")  # type: ignore[attr-defined]
            t = round(t + dt, 12)
            if sup.phase is Phase.HOLD and held is None:  # type: ignore[attr-defined]
                held = t
                sup.release()  # type: ignore[attr-defined]
            if held is not None and sup.phase is Phase.RELEASED:  # type: ignore[attr-defined]
                for _j in range(100):  # 0.1 s at rest: the rotor coasts to a stop
                    sup.step(t, plant.current, plant.force)  # type: ignore[attr-defined]
                    plant.advance(0.0, 0.0)  # type: ignore[attr-defined]
                    t = round(t + dt, 12)
                break
        assert sup.fault is None  # type: ignore[attr-defined]
        learned.append(sup.force_per_amp)  # type: ignore[attr-defined]
    return learned


def test_the_force_per_ampere_is_learned_engagement_by_engagement_and_reset() -> None:
    # A stiff screw (mu 0.20) on the nominal clutch: the learned force per ampere moves from
    # the nominal rig's 2 pi eta_s(0.15) eta_g n K / lead (160 N/A) to the true one, the
    # closed form at mu 0.20 (130 N/A), within 10 %: the latched force also holds what the
    # trip's latency and the rotor's coast add after the peak current (a bias upwards of a
    # few %); reset() returns it to the nominal rig's.
    from twostage.control.supervisor import Supervisor
    from twostage.plant.actuator import TwoStagePlant
    from twostage.plant.stroke import ScrewModel

    nominal = ts.RigParams()
    true = nominal.replace_dotted({"screw.friction_coefficient": 0.20})
    k_true = 1.0 / ScrewModel.from_rig(true).trip_current(1.0, true.motor.torque_constant)
    sup = Supervisor(nominal)
    k_nominal = sup.nominal_force_per_amp
    assert k_true < 0.85 * k_nominal  # the screw is far from the nominal one
    learned = _cycles(sup, TwoStagePlant(true), 2, 4000.0)
    for k in learned:
        assert k == pytest.approx(k_true, rel=0.10)
        assert abs(k - k_true) < 0.5 * abs(k_nominal - k_true)  # most of the way there
    spring = 50.0 + 2e3 * 2.5e-3
    assert sup.trip_current == pytest.approx((1250.0 + spring) / learned[1], rel=1e-12)
    sup.reset()
    assert sup.force_per_amp == k_nominal
    assert sup.trip_current == pytest.approx((1250.0 + spring) / k_nominal, rel=1e-12)


def test_with_the_thermal_model_on_the_measured_temperature_is_carried_on() -> None:
    # A winding at 100 degC cooling towards the 25 degC ambient (40 s time constant) and
    # heated by the engagement: the supervisor's temperature, measured at the squeeze and
    # carried on by the rig's one-node model on the measured current, ends within 1 K of
    # the simulated winding's (the model's own sample-end current against the plant's
    # substep integral, and the 2 % resistance measurement: about 0.3 K here).
    nominal = ts.RigParams().replace_dotted({"thermal.model": True})
    true = nominal.replace_dotted({"thermal.winding_temperature": 100.0})
    eng = ts.simulate_engagement(nominal, 4000.0, plant_rig=true, hold_time=0.3)
    assert eng.fault is None
    assert eng.supervisor["winding_temperature"] == pytest.approx(
        eng.truth["winding_temperature"], abs=1.0)
    # without the model the supervisor keeps its last measurement
    fixed = ts.simulate_engagement(ts.RigParams(), 4000.0, plant_rig=true.replace_dotted(
        {"thermal.model": False}), hold_time=0.3)
    assert fixed.supervisor["winding_temperature"] == pytest.approx(100.0, abs=5.0)
