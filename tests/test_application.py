"""The actuator in its application: ABS on a quarter car, a clutch launch.

Independent references: the tyre curves' maxima by brute force over the slip; a locked
wheel's stop in closed form; a constant brake torque's stop by scipy's stiff integrator on
the same equations; the launch's energy balance; its friction energy integrated again from
the CSV; the issue's published coefficients and distances.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import twostage as ts
from twostage.cli import main
from twostage.presets import rig_from_preset
from twostage.vehicle.abs import V_EPS, G, QuarterCar, Road, needed_force, simulate_abs
from twostage.vehicle.launch import simulate_launch
from twostage.vehicle.tyre import BURCKHARDT, PACEJKA, SURFACES, peak, tyre

BRAKE = rig_from_preset("brake")


def _csv(path: Path) -> dict[str, list[str]]:
    rows = list(csv.reader(io.StringIO(path.read_text())))
    return {k: [r[i] for r in rows[1:]] for i, k in enumerate(rows[0])}


def test_the_published_burckhardt_coefficients() -> None:
    assert BURCKHARDT == {"dry": (1.2801, 23.99, 0.52), "wet": (0.857, 33.822, 0.347),
                          "snow": (0.1946, 94.129, 0.0646), "ice": (0.05, 306.39, 0.0)}


@pytest.mark.parametrize("surface", SURFACES)
@pytest.mark.parametrize("model", ["burckhardt", "pacejka"])
def test_optimal_slip_is_the_curves_maximum_by_brute_force(surface: str, model: str) -> None:
    """The optimum (closed form for Burckhardt, a bounded search for the magic formula)
    against the best of 10^6 + 1 slips on [0, 1]: within the grid's 1e-6 and the search's
    tolerance (1e-5 in slip), and no slip of the grid with more friction (1e-12)."""
    curve = tyre(surface, model)
    s = np.linspace(0.0, 1.0, 1_000_001)
    c = curve.__dict__
    if model == "burckhardt":
        mu = c["c1"] * (1.0 - np.exp(-c["c2"] * s)) - c["c3"] * s
    else:
        bs = c["B"] * s
        mu = c["D"] * np.sin(c["C"] * np.arctan(bs - c["E"] * (bs - np.arctan(bs))))
    best = float(s[np.argmax(mu)])
    assert peak(curve) >= float(mu.max()) - 1e-12
    if surface == "ice" and model == "burckhardt":
        # c3 = 0: mu rises to the locked wheel (flat in double precision beyond s ~ 0.12,
        # where exp(-306 s) < 1e-16, so the grid's first maximum says nothing)
        assert curve.optimal_slip == 1.0 and np.all(np.diff(mu) >= 0.0)
    else:
        assert curve.optimal_slip == pytest.approx(best, abs=1e-5)
    assert PACEJKA[surface][2] == pytest.approx(peak(tyre(surface, "pacejka")), abs=1e-3) \
        or model == "burckhardt"


def _car(rig: ts.RigParams, road: str, v0: float, torque: float) -> QuarterCar:
    car = QuarterCar(rig, Road(name=road, rolling=rig.vehicle.rolling_resistance), v0)
    t, h = 0.0, 5e-5
    while car.v > 0.0:
        car.advance(t, h, 20, torque)
        t += 20 * h
    return car


def test_a_locked_wheel_stops_in_v2_over_2_g_mu1() -> None:
    """A brake torque far above the tyre's: the wheel locks within the first milliseconds
    and the car slides at mu(1) g: d = v^2 / (2 g mu(1)) (no rolling resistance). 0.2 %:
    the few milliseconds before the lock, at up to mu_peak."""
    rig = ts.RigParams().replace_dotted({"vehicle.rolling_resistance": 0.0})
    v0 = 100 / 3.6
    for road in ("dry", "wet", "snow"):
        car = _car(rig, road, v0, 1e5)
        mu1 = tyre(road).mu(1.0)
        assert car.x == pytest.approx(v0**2 / (2 * G * mu1), rel=2e-3)
        assert Road(name=road).locked_distance(v0) == pytest.approx(v0**2 / (2 * G * mu1))


def test_a_constant_brake_torque_matches_an_independent_integrator() -> None:
    """A constant torque below the tyre's peak (the wheel keeps turning at a small slip):
    the fixed-step quarter car against scipy's Radau (rtol 1e-9) on the same equations,
    the distance to rest within 0.1 % (the explicit 50 us step's error)."""
    rig = ts.RigParams()
    vp = rig.vehicle
    m, J, r, crr = vp.mass, vp.wheel_inertia, vp.wheel_radius, vp.rolling_resistance
    curve = tyre("dry")
    v0, torque = 20.0, 0.6 * peak(curve) * m * G * r

    def rhs(t: float, y: list[float]) -> list[float]:
        v, w, x = y
        s = 1.0 if w <= 0.0 < v else max(-1.0, min(1.0, (v - w * r) / max(v, V_EPS)))
        mu = math.copysign(curve.mu(abs(s)), s)
        return [-G * (mu + crr), (mu * m * G * r - torque) / J, v]

    def stopped(t: float, y: list[float]) -> float:
        return y[0] - 1e-6
    stopped.terminal = True  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, 60.0), [v0, v0 / r, 0.0], method="Radau", rtol=1e-9,
                    atol=1e-9, events=stopped)
    car = _car(rig, "dry", v0, torque)
    assert car.x == pytest.approx(sol.y[2, -1], rel=1e-3)


def test_mu_jump_and_split_ideal_distances_by_hand() -> None:
    """mu-jump: the dry peak for the jump time, then the ice peak; mu-split-free: the mean of
    the sides' peaks (no rolling resistance here)."""
    v0 = 100 / 3.6
    a = G * peak(tyre("dry"))
    v1 = v0 - a * 1.0
    hand = v0 - 0.5 * a + v1**2 / (2 * G * peak(tyre("ice")))
    assert Road(name="mu-jump", jump_time=1.0).ideal_distance(v0) == pytest.approx(hand)
    mean = 0.5 * (peak(tyre("dry")) + peak(tyre("ice")))
    assert Road(name="mu-split-free").ideal_distance(v0) == pytest.approx(v0**2 / (2 * G * mean))


def test_done_when_dry_stop_between_ideal_and_locked(tmp_path: Path) -> None:
    """On dry asphalt from 100 km/h with the brake preset: no shorter than the ideal stop,
    shorter than the locked wheel's; the ratio is printed in the JSON; the CSV has the
    issue's columns and its brake torque is 2 mu_pad F r_eff of its clamp force."""
    out = tmp_path / "abs"
    assert main(["simulate", "--scenario", "abs", "--preset", "brake", "--speed-kmh", "100",
                 "--road", "dry", "--out", str(out)]) == 0
    data = json.loads((out / "run.json").read_text())
    m = data["metrics"]
    assert m["ideal_stopping_distance_m"] <= m["stopping_distance_m"] \
        < m["locked_wheel_distance_m"]
    assert m["stop_ratio_to_ideal"] == pytest.approx(
        m["stopping_distance_m"] / m["ideal_stopping_distance_m"])
    assert m["fault"] is None and not m["actuator_limited"] and m["actuator_cycles"] == 1
    assert data["scenario"] == {"name": "abs", "controller": "mpc", "speed_kmh": 100.0,
                                "road": "dry", "tyre": "burckhardt"}
    cols = _csv(out / "run.csv")
    for key in ("t_s", "vehicle_speed_mps", "wheel_speed_rad_s", "slip", "brake_torque_Nm",
                "clamp_force_kN", "clamp_force_reference_kN", "phase"):
        assert key in cols, key
    force = np.array(cols["clamp_force_kN"], dtype=float) * 1e3
    torque = np.array(cols["brake_torque_Nm"], dtype=float)
    # the row's force, held over its sample (1e-8: the CSV's ten significant digits)
    np.testing.assert_allclose(torque, 2 * 0.4 * np.maximum(force, 0) * 0.13, rtol=1e-8,
                               atol=1e-6)
    assert (out / "run.png").stat().st_size > 1000
    # docs/application.md quotes this stop: its row must be what the command gives
    row = (f"| dry | {m['stopping_distance_m']:.2f} m | {m['ideal_stopping_distance_m']:.2f} m "
           f"| {m['locked_wheel_distance_m']:.2f} m | {m['stop_ratio_to_ideal']:.3f} | "
           f"{m['braking_distance_m']:.2f} m | {m['actuator_cycles']} |")
    docs = Path(__file__).resolve().parents[1] / "docs" / "application.md"
    assert row in docs.read_text(), row


def test_the_actuator_as_the_limit_is_said() -> None:
    """The clutch cannot clamp what dry asphalt needs (its 4.39 kN against 11.6 kN, by hand:
    m g mu_peak r / (2 mu_pad r_eff)); the brake's 6 kN preload cannot go as low as snow
    needs. Both say so, and what would do."""
    need = 350 * G * peak(tyre("dry")) * 0.30 / (2 * 0.4 * 0.13)
    assert needed_force(ts.RigParams(), peak(tyre("dry"))) == pytest.approx(need)
    res = simulate_abs(ts.RigParams(), road="dry", speed=60 / 3.6)
    m = res.metrics()
    assert m["actuator_limited"] and "the actuator, not the ABS, limits the stop" in \
        m["actuator_notes"][0] and "twostage size --clamp-kN 11.6" in m["actuator_notes"][0]
    assert m["stopping_distance_m"] > m["ideal_stopping_distance_m"]
    snow = simulate_abs(BRAKE, road="snow", speed=30 / 3.6).metrics()
    assert snow["actuator_limited_predicted"] and \
        "a preload of 0.2 kN" in snow["actuator_notes"][0]


def test_launch_energy_balance_and_friction_energy_from_the_csv(tmp_path: Path) -> None:
    """The launch on the clutch: engine work = kinetic energies + friction + road losses
    (1e-4 of the engine work: the Euler substeps' O(h) error), and the done-when:
    friction_energy_J equals the trapezoid integral of clutch_torque_Nm x (engine - clutch
    speed) over the CSV to 1 %; the engine does not stall; the lock-up is reached."""
    out = tmp_path / "launch"
    assert main(["simulate", "--scenario", "clutch-launch", "--out", str(out)]) == 0
    m = json.loads((out / "run.json").read_text())["metrics"]
    assert abs(m["energy_balance_J"]) < 1e-4 * m["engine_work_J"]
    assert not m["engine_stalled"] and m["engagement_time_s"] is not None
    cols = _csv(out / "run.csv")
    for key in ("t_s", "engine_speed_rad_s", "clutch_speed_rad_s", "clutch_torque_Nm",
                "vehicle_speed_mps", "clamp_force_kN", "phase"):
        assert key in cols, key
    t = np.array(cols["t_s"], dtype=float)
    power = np.array(cols["clutch_torque_Nm"], dtype=float) * (
        np.array(cols["engine_speed_rad_s"], dtype=float)
        - np.array(cols["clutch_speed_rad_s"], dtype=float))
    assert float(np.trapezoid(power, t)) == pytest.approx(m["friction_energy_J"], rel=0.01)


def test_a_launch_that_asks_too_much_stalls_and_says_so() -> None:
    """A clutch made to close its slip in 50 ms with a weak engine: the governor cannot hold
    the engine; it stalls and the launch reports it."""
    rig = ts.RigParams().replace_dotted({"launch.launch_time": 0.05, "launch.max_torque": 60.0,
                                         "launch.slip_gain": 20.0})
    m = simulate_launch(rig).metrics()
    assert m["engine_stalled"] and m["min_engine_speed_rad_s"] < rig.launch.stall_speed


def test_sweeps_and_studies_run_the_application_kinds(tmp_path: Path) -> None:
    from twostage.robust.uncertainty import parse_set
    from twostage.sweep.spec import parse_spec

    spec = parse_spec({"sweep": {"name": "a", "sampling": "grid", "engine": "single"},
                       "rig": {"preset": "brake"},
                       "parameters": {"vehicle.pad_friction": {"values": [0.35, 0.45]}},
                       "scenario": {"kind": "abs", "road": "wet", "speed_kmh": 50.0}})
    from twostage.sweep.run import run_scenario
    from twostage.sweep.spec import iter_scenarios

    rows = [run_scenario(spec, sc) for sc in iter_scenarios(spec, range(spec.size))]
    assert [r["fault"] for r in rows] == [None, None]
    # more pad friction: the same slip with less force, the same stop within the slip loop's
    # precision; both between the ideal and the locked stops
    for r in rows:
        assert r["ideal_stopping_distance_m"] <= r["stopping_distance_m"]
    with pytest.raises(ts.ParameterError, match="road = 'gravel'"):
        parse_spec({"sweep": {"name": "a", "sampling": "grid"},
                    "parameters": {"vehicle.mass": {"values": [300.0]}},
                    "scenario": {"kind": "abs", "road": "gravel"}})
    uset = parse_set({"set": {"samples": 1, "scenarios": ["stop", "go"]},
                      "parameters": {"piezo.wn": {"dist": "uniform", "relative": 0.1}},
                      "scenarios": {"stop": {"kind": "abs", "road": "snow"},
                                    "go": {"kind": "clutch-launch"}}})
    assert uset.scenarios["stop"] == {"kind": "abs", "road": "snow", "speed_kmh": 100.0}


class _Relatch:
    """An application that asks the engaged brake for a 2 kN preload, then holds 3 kN."""

    def __init__(self) -> None:
        self.asked, self.since = False, None

    def sample(self, t: float, sup: object, plant: object, f: float) -> bool:
        if sup.phase.value == "HOLD" and not self.asked:  # type: ignore[attr-defined]
            sup.relatch(2000.0, 3000.0)  # type: ignore[attr-defined]
            self.asked = True
        if self.asked and sup.phase.value == "HOLD" and sup.preload < 5000:  # type: ignore
            self.since = t if self.since is None else self.since
            return t > self.since + 0.1
        return False


@pytest.mark.parametrize("gap", [2e-3, 3e-3])
def test_a_relatch_latches_the_new_preload_without_going_home(gap: float) -> None:
    """Supervisor.relatch from HOLD: the stack to rest, 0.3 mm back, a 3 V approach, the new
    trip current, the new preload within the issue's +-10 %, then 3 kN held; no fault."""
    from twostage.sim.engage import simulate_engagement

    res = simulate_engagement(BRAKE, 10e3, plant_rig=BRAKE.replace_dotted({"load.gap": gap}),
                              hold_time=1e9, release=False, application=_Relatch(),
                              max_duration=2.0)
    assert res.fault is None
    causes = [tr.cause for tr in res.transitions]
    assert any(c.startswith("relatch to a 2 kN preload") for c in causes)
    assert any(c.startswith("relatch: backed off 0.3 mm") for c in causes)
    assert not any(tr.target == "RELEASED" for tr in res.transitions[1:])  # never home
    latched = [tr for tr in res.transitions if tr.target == "FORCE"][-1]
    measured = float(latched.cause.split("preload ")[1].split(" kN")[0]) * 1e3
    assert abs(measured - 2000.0) <= 200.0
    assert abs(res.force[-1] - 3000.0) <= 0.02 * 3000.0


@pytest.mark.heavy
def test_abs_relatches_a_lower_preload_on_snow() -> None:
    """On snow the brake's 6 kN preload puts the stack's floor above what the road takes;
    the ABS latches a lower one (one more actuator cycle) and the stop comes within 10 % of
    the ideal instead of the locked wheel's distance; with the relatch off it locks."""
    on = simulate_abs(BRAKE, road="snow", speed=60 / 3.6).metrics()
    off = simulate_abs(BRAKE.replace_dotted({"vehicle.relatch": False}), road="snow",
                       speed=60 / 3.6).metrics()
    assert on["actuator_cycles"] == 2 and off["actuator_cycles"] == 1
    assert on["stopping_distance_m"] < 1.1 * on["ideal_stopping_distance_m"]
    assert off["stopping_distance_m"] > 0.99 * off["locked_wheel_distance_m"]
    assert on["fault"] is None and on["final_phase"] == "RELEASED"


def test_the_launch_controller_knows_only_the_nominal_road_load() -> None:
    """A heavier, draggier true car at the same engine and clutch speeds: the launch
    controller's clamp-force reference is the one it computes for the nominal car (it
    measures the speeds, and knows the inertia and the road load only nominally); the true
    car then takes longer to lock up."""
    from twostage.vehicle.launch import Driveline, LaunchController

    rig = ts.RigParams()
    heavy = rig.replace_dotted({"launch.vehicle_mass": 1800.0, "launch.drag_area": 1.0})
    refs = []
    for car in (rig, heavy):
        line = Driveline(car)
        line.w_e, line.w_c = 160.0, 40.0
        ctl = LaunchController(rig=rig, model=Driveline(rig))
        ctl.force(0.0, line)  # the hand-over: the plan starts
        refs.append(ctl.force(0.3, line))
    assert refs[1] == refs[0]
    nominal = simulate_launch(rig).metrics()
    truth = simulate_launch(rig, plant_rig=heavy).metrics()
    assert truth["engagement_time_s"] > nominal["engagement_time_s"]


def test_docs_quote_the_wet_stop() -> None:
    """docs/application.md's wet row (the dry one is checked by the done-when test) is what
    the brake preset's stop gives."""
    m = simulate_abs(BRAKE, road="wet").metrics()
    row = (f"| wet | {m['stopping_distance_m']:.2f} m | {m['ideal_stopping_distance_m']:.2f} m "
           f"| {m['locked_wheel_distance_m']:.2f} m | {m['stop_ratio_to_ideal']:.3f} | "
           f"{m['braking_distance_m']:.2f} m | {m['actuator_cycles']} |")
    docs = Path(__file__).resolve().parents[1] / "docs" / "application.md"
    assert row in docs.read_text(), row


@pytest.mark.heavy
def test_application_parts_merge_into_one_run() -> None:
    """reproduce --workers runs the application one controller a job and merges the parts:
    the merge equals one run_applications call on the same controllers in the same order
    (rows, the kept runs, the last controller's notes), number for number."""
    from twostage.experiments.application import ApplicationRuns, run_applications

    names = ("pid", "mpsmc")
    whole = run_applications(names=names)
    merged = ApplicationRuns.merge([run_applications(names=(n,)) for n in names])
    assert json.dumps(merged.summary(), default=str) == json.dumps(whole.summary(), default=str)
    assert list(merged.abs_kept) == list(whole.abs_kept)
    assert list(merged.launch_kept) == list(whole.launch_kept)
    for label in whole.abs_kept:
        for key, column in whole.abs_kept[label].series.items():
            np.testing.assert_array_equal(merged.abs_kept[label].series[key], column)


@pytest.fixture(scope="module")
def three_parts() -> tuple[Any, dict[str, bytes]]:
    """The paper's figures, the engagement and the classes, run and drawn in this process
    (reproduce without the comparison and the application): what the pooled paths must
    give byte for byte. Shared by the tests below (their xdist group keeps them on one
    worker)."""
    from twostage.pipelines.reproduce import reproduce
    from twostage.report import render_report

    rep = reproduce(ts.RigParams(), comparison=False, application=False, realistic=False)
    return rep, render_report(rep)


@pytest.mark.heavy
@pytest.mark.xdist_group("three-parts")
def test_the_report_drawn_in_a_pool_is_the_same_bytes(
        three_parts: tuple[Any, dict[str, bytes]]) -> None:
    """render_report with a process pool (reproduce --workers) gives every file, figure
    PNGs included, byte for byte as drawn here, in the same order."""
    from twostage.report import render_report
    from twostage.runner import worker_pool

    rep, here = three_parts
    with worker_pool(2) as pool:
        pooled = render_report(rep, executor=pool)
    assert list(pooled) == list(here)
    assert all(pooled[k] == here[k] for k in here)


@pytest.mark.heavy
@pytest.mark.xdist_group("three-parts")
def test_parts_run_and_drawn_in_workers_give_the_same_report(
        three_parts: tuple[Any, dict[str, bytes]]) -> None:
    """reproduce --workers (reproduce_drawn: every part a job in a forked pool, drawn in the
    worker that ran it) writes the files of the one-process path, byte for byte, in the
    same order."""
    from twostage.pipelines.reproduce import reproduce_drawn
    from twostage.report import render_report
    from twostage.runner import worker_pool

    _, here = three_parts
    with worker_pool(2, fork=True) as pool:
        rep, drawn = reproduce_drawn(ts.RigParams(), executor=pool, comparison=False,
                                     application=False, realistic=False)
    assert sorted(drawn) == ["classes", "engagement", "paper"]
    pooled = render_report(rep, drawn=drawn)
    assert list(pooled) == list(here)
    assert all(pooled[k] == here[k] for k in here)


def _broken_part(rig: ts.RigParams, progress: object = None, **kw: object) -> None:
    """A part that fails (module level: a job pickles it by name)."""
    from twostage.errors import ScenarioError

    raise ScenarioError("the engagement part failed on purpose")


@pytest.mark.heavy
def test_a_part_that_fails_in_a_worker_raises_its_error_here(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A part's error reaches the caller as itself (type and message), not as a broken
    pool (the forked worker carries the patch)."""
    import twostage.pipelines.reproduce as rp
    from twostage.errors import ScenarioError
    from twostage.sweep.run import worker_pool

    monkeypatch.setattr(rp, "run_engagements", _broken_part)
    with worker_pool(1, fork=True) as pool:
        with pytest.raises(ScenarioError, match="failed on purpose"):
            rp.reproduce_drawn(ts.RigParams(), executor=pool, comparison=False,
                               application=False, realistic=False)


def test_reproduce_refuses_no_workers(capsys: pytest.CaptureFixture[str],
                                      tmp_path: Path) -> None:
    assert main(["reproduce", "--workers", "0", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "--workers = 0: expected an integer >= 1" in err and err.count("\n") == 1
    assert not (tmp_path / "r").exists()
