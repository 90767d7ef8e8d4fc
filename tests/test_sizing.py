"""``twostage size``: its rules against hand derivations, its designs against simulation.

Independent references: the Pareto filter against a brute-force definition on random
points; the self-locking and screw-stress rules against hand geometry; the apply-time
estimate against the simulated engagement; every reported design against a fresh
``twostage simulate --config design-<k>.toml`` engagement; an impossible target against
the catalogue's own extremes.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage.cli import main
from twostage.presets import rig_from_preset
from twostage.sim.engage import simulate_engagement
from twostage.sizing.catalogue import MOTORS, SCREWS, STACKS, Motor
from twostage.sizing.search import (
    CORNERS,
    MU_MIN,
    SCREW_STRESS_MAX,
    SizingSpec,
    apply_time_estimate,
    candidates,
    pareto,
)

SPEC = SizingSpec(clamp=10e3, apply_time=0.2, gaps=(2e-3, 3e-3), supply=48.0)


def test_pareto_matches_brute_force_definition() -> None:
    rng = np.random.default_rng(4)
    pts = [tuple(map(float, p)) for p in rng.integers(0, 6, size=(60, 3))]
    front = set(pareto(pts))
    for i, p in enumerate(pts):
        beaten = any(all(q[k] <= p[k] for k in range(3)) and any(q[k] < p[k] for k in range(3))
                     for q in pts)
        assert (i in front) == (not beaten)


@pytest.mark.parametrize(("kwargs", "text"), [
    ({"clamp": -1.0}, "--clamp-kN"), ({"apply_time": 0.0}, "--apply-time-s"),
    ({"gaps": (3e-3, 2e-3)}, "the smallest gap must come first"),
    ({"supply": 0.0}, "--supply-V")])
def test_bad_requests_are_refused_with_their_option(kwargs: dict[str, object],
                                                     text: str) -> None:
    args = {"clamp": 10e3, "apply_time": 0.2, "gaps": (2e-3, 3e-3), "supply": 48.0, **kwargs}
    with pytest.raises(ts.ParameterError, match=text):
        SizingSpec(**args)  # type: ignore[arg-type]


def test_catalogue_motor_friction_from_the_no_load_point_by_hand() -> None:
    """f_r = K i0 / omega0 with omega0 = (U - R i0) / K: RE 40 48 V class."""
    m = next(m for m in MOTORS if m.name == "re40-48v")
    omega0 = (48.0 - 1.16 * 0.069) / 0.0603
    assert m.friction == pytest.approx(0.0603 * 0.069 / omega0, rel=1e-12)
    assert isinstance(m, Motor)


@pytest.mark.heavy
def test_static_rules_against_hand_geometry() -> None:
    """Self-locking at the envelope's lowest friction, mu = 0.08: lead angle
    atan(lead / (pi d2)) below atan(0.08 / cos 15 deg) = 4.735 deg -- true for Tr10x2
    (4.05 deg), Tr14x3 (4.37), Tr20x4 (4.05) and Tr24x5 (4.23); false for Tr12x3 and Tr16x4
    (5.20) and the two-start ones (10.3). Screw stress: the largest clamp over the core
    area pi d3^2 / 4."""
    phi = math.degrees(math.atan(MU_MIN / math.cos(math.radians(15.0))))
    assert phi == pytest.approx(4.735, abs=1e-3)
    locking = {s.name: math.degrees(math.atan(s.lead / (math.pi * s.mean_diameter))) < phi
               for s in SCREWS}
    assert locking == {"Tr10x2": True, "Tr12x3": False, "Tr14x3": True, "Tr16x4": False,
                       "Tr20x4": True, "Tr24x5": True, "Tr12x6(P3)": False,
                       "Tr16x8(P4)": False}
    designs = candidates(rig_from_preset("brake"), SPEC)
    assert len(designs) > 1000
    for d in designs[::97]:
        assert ("self_locking" in d.failed) == (not locking[d.screw.name])
        f_max = d.rig.load.preload + d.rig.force_per_volt * d.rig.piezo.u_max
        stress = f_max / (math.pi * d.screw.core_diameter**2 / 4.0)
        assert d.statics["screw_stress"] == pytest.approx(stress, rel=1e-12)
        assert ("screw_stress" in d.failed) == (stress > SCREW_STRESS_MAX)
    assert len(STACKS) == 10


@pytest.mark.heavy
def test_the_supply_rule_is_the_hot_corners_stall_voltage_by_hand() -> None:
    """The squeeze's stall voltage at the hot corner: R (1 + 0.00393 x 100) times
    I_lim = F lead / (2 pi eta_s(mu 0.20) eta_g n K (1 - 0.001 x 100)), at most 0.75 x the
    supply."""
    d = next(d for d in candidates(rig_from_preset("brake"), SPEC) if not d.failed)
    rig = d.rig
    lam = math.atan(rig.screw.lead / (math.pi * rig.screw.mean_diameter))
    phi = math.atan(0.20 / math.cos(math.radians(15.0)))
    eta_s = math.tan(lam) / math.tan(lam + phi)
    force = rig.load.preload + rig.load.return_spring_force + rig.load.return_spring_rate \
        * rig.load.gap
    k_hot = rig.motor.torque_constant * (1.0 - 0.001 * 100.0)
    i_lim = force * rig.screw.lead / (2 * math.pi * eta_s * rig.screw.gear_efficiency
                                      * rig.screw.gear_ratio * k_hot)
    volts = rig.motor.resistance * (1.0 + 0.00393 * 100.0) * i_lim
    assert d.statics["supply_voltage"] == pytest.approx(volts, rel=1e-9)
    assert volts <= 0.75 * rig.motor.supply_voltage
    assert d.statics["peak_current"] == pytest.approx(i_lim, rel=1e-9)


def test_apply_time_estimate_against_the_simulated_engagement() -> None:
    """The estimate (phases summed at no-load speeds) against a full engagement of the brake
    preset at the 3 mm gap: within 15 % (it ignores the slow approach's acceleration and the
    MPC's settling detail), and below the simulation (it is meant as a lower bound to prune
    with) by at most that."""
    rig = rig_from_preset("brake")
    est = apply_time_estimate(rig, SPEC)
    sim = simulate_engagement(rig, 10e3, plant_rig=rig.replace_dotted({"load.gap": 3e-3}),
                              hold_time=0.05).metrics()["apply_time_s"]
    assert abs(est - sim) / sim < 0.15 and est <= sim * 1.02


@pytest.mark.heavy
def test_size_returns_designs_that_engage_through_simulate_config(tmp_path: Path) -> None:
    """The done-when: ``size --clamp-kN 10 --apply-time-s 0.2`` returns designs; each
    design-<k>.toml engages to 10 kN through ``simulate --config`` with no fault within the
    apply time at both ends of the gap range; the folder holds exactly the designs listed
    (a stale design file of an earlier run is removed); docs/sizing.md quotes this run."""
    out = tmp_path / "size"
    out.mkdir()
    (out / "design-99.toml").write_text("# stale\n")
    assert main(["size", "--clamp-kN", "10", "--apply-time-s", "0.2", "--out", str(out)]) == 0
    doc = json.loads((out / "designs.json").read_text())
    assert doc["feasible"] and doc["designs"] and not doc["binding"]
    # docs/sizing.md quotes this run ("What it finds"): it must be what the command gives.
    d = doc["designs"]
    text = " ".join((Path(__file__).resolve().parents[1] / "docs" / "sizing.md")
                    .read_text().split())
    assert (f"{doc['searched']} combinations, {doc['passes']['verified']} of "
            f"{len(doc['verified'])} simulated pass, {len(d)} Pareto designs from "
            f"{d[0]['apply_time_s']:.3f} s") in text
    assert f"to {d[-1]['apply_time_s']:.3f} s" in text
    assert sorted(p.name for p in out.glob("design-*.toml")) == sorted(
        r["config"] for r in doc["designs"])
    html = (out / "report.html").read_text()
    assert html.count("<img") == 1
    # the template (size.html.j2) lists every design, its config and its per-gap times
    for r in doc["designs"]:
        assert f"<code>{r['config']}</code>" in html
        assert ", ".join(f"{x['apply_time_s']:.3g}" for x in r["runs"]) in html
    corners = {c["name"] for c in doc["corners"]}
    for r in doc["designs"]:  # three gaps at 25 degC and every corner of the envelope
        assert r["apply_time_s"] <= 0.2 and len(r["runs"]) == 3 + len(corners)
        assert {run["corner"] for run in r["runs"]} == corners | {"25 degC"}
        assert all(run["fault"] is None for run in r["runs"])
        assert all(abs(run["preload_error_pct"]) <= 5.0 for run in r["runs"])
    for v in doc["verified"]:  # a rejected design names the corner that rejects it
        assert v["ok"] == (v["rejected_by"] is None)
        assert v["ok"] or v["rejected_by"].split(",")[0] in corners | {"25 degC"}
    for gap in ("2.0", "3.0"):
        run = tmp_path / f"run{gap}.json"
        assert main(["simulate", "--config", str(out / "design-1.toml"), "--scenario",
                     "engage", "--target-force-kN", "10", "--gap-mm", gap,
                     "--json", str(run)]) == 0
        m = json.loads(run.read_text())["metrics"]
        assert m["fault"] is None and m["final_phase"] == "RELEASED"
        assert m["apply_time_s"] <= 0.2 and abs(m["preload_error_pct"]) <= 5.0


@pytest.mark.heavy
def test_impossible_target_names_its_binding_constraints(tmp_path: Path) -> None:
    """The command's subprocess smoke test: 200 kN in 10 ms exits 3, writes designs.json
    (feasible false) and names the constraints no part meets -- the apply time (the
    fastest estimate of the catalogue is above 10 ms) and the screw stress (200 kN on the
    largest core, 18.5 mm: 744 MPa > 150 MPa)."""
    out = tmp_path / "size"
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "size", "--clamp-kN", "200",
                           "--apply-time-s", "0.01", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    assert "impossible" in proc.stderr and "apply_time" in proc.stderr
    doc = json.loads((out / "designs.json").read_text())
    assert not doc["feasible"] and doc["designs"] == []
    assert {"apply_time", "screw_stress"} <= set(doc["binding"])
    assert doc["passes"]["apply_time"] == 0 and doc["passes"]["screw_stress"] == 0
    assert 200e3 / (math.pi * 18.5e-3**2 / 4) > SCREW_STRESS_MAX
    assert not list(out.glob("design-*.toml"))


@pytest.mark.heavy
def test_done_when_25_kN_at_a_running_clearance(tmp_path: Path) -> None:
    """Issue 32's done-when: ``twostage size --clamp-kN 25 --apply-time-s 0.15 --gap-mm 0.1
    0.3 --out DIR`` returns verified designs: each one's runs -- the three gaps at 25 degC
    and the envelope's corners -- without a fault, within 0.15 s, the preload within +-5 %;
    and a listed design engages through ``simulate --config`` at 0.1 mm as verified."""
    out = tmp_path / "front"
    assert main(["size", "--clamp-kN", "25", "--apply-time-s", "0.15", "--gap-mm", "0.1",
                 "0.3", "--out", str(out), "-q"]) == 0
    doc = json.loads((out / "designs.json").read_text())
    assert doc["feasible"] and doc["designs"]
    corners = {c[0] for c in CORNERS} | {"25 degC"}
    for d in doc["designs"]:
        runs = d["runs"]
        assert {r["corner"] for r in runs} == corners
        assert sorted({round(r["gap_mm"], 6) for r in runs}) == [0.1, 0.2, 0.3]
        assert all(r["fault"] is None and r["final_phase"] == "RELEASED" for r in runs)
        assert all(r["apply_time_s"] <= 0.15 and abs(r["preload_error_pct"]) <= 5.0
                   for r in runs)
    from twostage.config.rig import load_toml

    rig = load_toml(out / "design-1.toml")
    m = simulate_engagement(rig, 25e3, truth=rig.replace_dotted({"load.gap": 0.1e-3}),
                            hold_time=0.1).metrics()
    assert m["fault"] is None and m["apply_time_s"] <= 0.15
