"""Robustness studies: sets, distributions, claims and their intervals, the study's rows
against single runs, determinism, kill-and-resume, replay through `twostage simulate`, and
the worst-case search."""

from __future__ import annotations

import json
import math
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from twostage.cli import main
from twostage.errors import ParameterError
from twostage.robust.claims import _judge, percentiles, wilson
from twostage.robust.study import StudyJob, run_row
from twostage.robust.uncertainty import draw, load_set, parse_set

SET = """
[set]
name = "t"
samples = 4
seed = 3
controllers = ["mpc", "pid"]
scenarios = ["step", "sine1", "sine10", "engage"]

[parameters]
"piezo.wn" = { dist = "uniform", relative = 0.2 }
"timing.io_delay" = { dist = "uniform", low = 0.0, high = 1.0 }
"sensor.bandwidth" = { dist = "log-uniform", low = 150.0, high = 1000.0 }
"hysteresis.creep.gamma" = { dist = "choice", values = [0.0, 0.015] }
"load.preload" = { dist = "normal", relative_std = 0.05, relative = 0.1 }
"load.gap" = { dist = "uniform", low = 2.0e-3, high = 3.0e-3 }

[scenarios.step]
kind = "step"
initial_kN = 1.25
final_kN = 3.5
duration = 0.3

[scenarios.sine10]
kind = "sine"
freq = 10.0
duration = 0.5
"""


def _same(stored: object, value: object, rel: float = 0.0, abs_: float = 1e-9) -> bool:
    """A Parquet value against a metric: NaN stands for a metric that does not apply
    (None), otherwise equal within the tolerance."""
    if stored is None or (isinstance(stored, float) and math.isnan(stored)):
        return value is None
    return value is not None and value == pytest.approx(stored, rel=rel, abs=abs_)


def _set(tmp_path: Path, text: str = SET, name: str = "set.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The test set's study, run once by the command (no worst-case search)."""
    folder = tmp_path_factory.mktemp("study")
    path = _set(folder)
    assert main(["robustness", "--set", str(path), "--out", str(folder / "out"), "--workers",
                 "1", "--no-worst-case"]) == 0
    return folder


def test_wilson_interval_equals_scipys() -> None:
    # scipy's binomtest(...).proportion_ci(method="wilson"): an independent implementation.
    from scipy.stats import binomtest

    for k, n in [(0, 10), (3, 10), (10, 10), (57, 100), (1, 1), (499, 2000)]:
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        lo, hi = wilson(k, n)
        assert lo == pytest.approx(ci.low, abs=1e-12) and hi == pytest.approx(ci.high, abs=1e-12)
    # By hand for k = n = 10: the upper bound is 1, the lower n / (n + z^2).
    assert wilson(10, 10)[0] == pytest.approx(10 / (10 + 1.959963984540054**2), abs=1e-12)


def test_percentiles_by_hand() -> None:
    # 1..21: linear interpolation puts p5 at index 0.05 * 20 = 1 (value 2), p50 at 11,
    # p95 at 20; the worst is the largest; a missing value is counted, not used.
    p = percentiles([*range(1, 22), None], "rms_error_pct")
    assert (p["p5"], p["p50"], p["p95"], p["worst"], p["n"], p["missing"]) == \
        (2.0, 11.0, 20.0, 21.0, 21, 1)
    # A signed error's worst is the largest magnitude, with its sign.
    assert percentiles([0.1, -0.5, 0.3], "steady_state_error_kN")["worst"] == -0.5
    # The preload's worst is the furthest from the nominal.
    assert percentiles([1.0, 1.3, 1.2], "preload_kN", nominal=1.25)["worst"] == 1.0


def test_distributions_have_their_closed_form_statistics() -> None:
    # 4000 Latin-hypercube samples: uniform mean (lo + hi) / 2, log-uniform median
    # sqrt(lo hi), a symmetric truncated normal's mean at the nominal, a choice's shares.
    # Tolerances: 4 standard errors of each statistic at n = 4000 (LHS is tighter still).
    uset = parse_set({"set": {"samples": 4000, "seed": 1}, "parameters": {
        "piezo.wn": {"dist": "uniform", "relative": 0.2},
        "sensor.bandwidth": {"dist": "log-uniform", "low": 150.0, "high": 1000.0},
        "load.preload": {"dist": "normal", "relative_std": 0.05, "relative": 0.1},
        "hysteresis.creep.gamma": {"dist": "choice", "values": [0.0, 0.015],
                                   "weights": [3.0, 1.0]}}})
    s = draw(uset)
    wn = np.array([x["piezo.wn"] for x in s])
    bw = np.array([x["sensor.bandwidth"] for x in s])
    pre = np.array([x["load.preload"] for x in s])
    creep = np.array([x["hysteresis.creep.gamma"] for x in s])
    assert wn.min() >= 1113.0 * 0.8 and wn.max() <= 1113.0 * 1.2
    assert abs(wn.mean() - 1113.0) < 4 * (0.4 * 1113.0 / math.sqrt(12)) / math.sqrt(4000)
    assert abs(np.median(bw) - math.sqrt(150.0 * 1000.0)) < 0.03 * math.sqrt(150.0 * 1000.0)
    assert pre.min() >= 1125.0 - 1e-9 and pre.max() <= 1375.0 + 1e-9
    assert abs(pre.mean() - 1250.0) < 4 * 62.5 / math.sqrt(4000)
    assert abs(np.mean(creep > 0) - 0.25) < 4 * math.sqrt(0.25 * 0.75 / 4000)
    assert s == draw(uset)  # deterministic in the seed


@pytest.mark.parametrize("change, message", [
    ({"parameters": {"piezo.wn": {"dist": "beta"}}}, "dist = 'beta': accepted uniform"),
    ({"parameters": {"piezo.wn": {"relative": 1.5}}}, "relative = 1.5 is out of range"),
    ({"parameters": {"timing.io_delay": {"low": 0.0, "high": 5.0}}},
     "timing.io_delay = 5.0 is out of range: accepted [0, 2]"),
    ({"parameters": {"piezo.beta": {"relative": 0.1}}}, "varying it changes no output"),
    ({"parameters": {"piezo.wn": {"dist": "normal", "relative": 0.1}}}, "needs std"),
    ({"parameters": {"piezo.nope": {"relative": 0.1}}}, "the rig has no such parameter"),
    ({"set": {"scenarios": ["sine3"]}}, "'sine3': accepted step, sine1"),
    ({"set": {"controllers": ["lqr"]}}, "controller = 'lqr': accepted"),
    ({"specs": {"rms_10hz_pct": -1.0}}, "rms_10hz_pct = -1.0 is out of range"),
    ({"parameters": {"hysteresis.creep.tau_min": {"low": 0.01, "high": 0.1}}},
     "no effect while hysteresis.creep.gamma = 0"),
])
def test_bad_sets_name_the_key(change: dict, message: str) -> None:  # type: ignore[type-arg]
    data: dict = {"parameters": {"piezo.wn": {"relative": 0.1}}}  # type: ignore[type-arg]
    for section, value in change.items():
        data[section] = value
    with pytest.raises(ParameterError, match=None) as info:
        parse_set(data)
    assert message in str(info.value)


def test_the_shipped_set_covers_the_issue_ranges() -> None:
    # The ranges asked for (issue 14), read back from the shipped file.
    uset = load_set()
    b = {p.key: p.bounds for p in uset.parameters}
    nom = uset.nominal()
    for key, base in (("piezo.wn", nom.piezo.wn), ("piezo.zeta", nom.piezo.zeta)):
        assert b[key] == pytest.approx((0.8 * base, 1.2 * base), rel=1e-12)
    # the production envelope (issue 28): pad stiffness +-30 %, K +-5 %, R +-7 %, gear +-5 %
    for key, base, r in (("load.pad_stiffness", nom.load.pad_stiffness, 0.3),
                         ("load.contact_k1", nom.load.contact_k1, 0.3),
                         ("motor.torque_constant", nom.motor.torque_constant, 0.05),
                         ("motor.resistance", nom.motor.resistance, 0.07),
                         ("screw.gear_efficiency", nom.screw.gear_efficiency, 0.05)):
        assert b[key] == pytest.approx(((1 - r) * base, (1 + r) * base), rel=1e-12)
    assert b["screw.friction_coefficient"] == (0.08, 0.20)
    assert b["motor.supply_voltage"] == pytest.approx((18.0, 25.92))  # 0.75-1.08 of 24 V
    assert b["sensor.offset"] == (-100.0, 100.0) and b["piezo.temperature"] == (-40.0, 85.0)
    assert uset.specs["preload_tolerance_pct"] == 5.0
    assert b["load.preload"] == pytest.approx((0.9 * nom.load.preload, 1.1 * nom.load.preload))
    slews = [nom.replace_dotted({"amplifier.current_limit": i}).slew_rate
             for i in b["amplifier.current_limit"]]
    assert slews == pytest.approx([2e4, 6e4], rel=1e-9)
    assert b["timing.io_delay"] == (0.0, 1.0) and b["sensor.bandwidth"] == (150.0, 1000.0)
    assert b["hysteresis.creep.gamma"] == (0.0, 0.015)
    assert b["thermal.winding_temperature"] == (-40.0, 125.0)
    assert b["load.gap"] == (2e-3, 3e-3) and "load.wear" in b
    n = uset.samples * len(uset.scenarios) * len(uset.controllers)
    assert n >= 2000


def test_claims_by_hand() -> None:
    specs = {"settling_time_s": 0.2, "offset_free_kN": 0.01, "rms_10hz_pct": 5.0,
             "preload_tolerance_pct": 10.0, "engagement_time_s": 0.5}
    ok = {"fault": "", "stable": True}
    by = {"step": {**ok, "settling_time_s": 0.15, "steady_state_error_kN": -0.002},
          "sine1": {**ok, "rms_error_pct": 1.0, "hysteresis_width_pct": 1.0},
          "sine10": {**ok, "rms_error_pct": 6.0, "hysteresis_width_pct": 5.0},
          "engage": {**ok, "preload_error_pct": -9.0, "engagement_time_s": 0.6}}
    ref = {**ok, "hysteresis_width_pct": 12.0}
    got = {c: _judge(c, by, ref, specs) for c in ("settling", "offset_free",
                                                  "fig13_deteriorates", "fig16_linearises",
                                                  "rms_10hz", "preload", "engaged",
                                                  "no_fault")}
    assert got == {"settling": True, "offset_free": True, "fig13_deteriorates": True,
                   "fig16_linearises": True, "rms_10hz": False, "preload": True,
                   "engaged": False, "no_fault": True}
    by["step"]["settling_time_s"] = None  # never settles
    by["engage"] = {"fault": "stall", "stable": True, "preload_error_pct": None}
    assert _judge("settling", by, ref, specs) is False
    assert _judge("preload", by, ref, specs) is False and _judge("no_fault", by, ref,
                                                                  specs) is False
    assert _judge("fig13_deteriorates", {"sine10": by["sine10"]}, ref, specs) is None


def test_the_row_layout_is_controller_then_scenario_then_sample() -> None:
    uset = parse_set({"set": {"samples": 3, "controllers": ["mpc", "pid"],
                              "scenarios": ["step", "sine10"]},
                      "parameters": {"piezo.wn": {"relative": 0.1}}})
    job = StudyJob.from_set(uset)
    assert job.size == 2 * 2 * 3 + 3  # and one open-loop reference per sample (Fig. 16)
    it = job.item(1 * 2 * 3 + 1 * 3 + 2)  # pid, sine10, sample 2
    assert (it.controller, it.scenario, it.sample, it.role) == ("pid", "sine10", 2, "scored")
    ref = job.item(12)
    assert (ref.controller, ref.scenario, ref.sample, ref.role) == ("open-loop", "sine1", 0,
                                                                    "reference")


@pytest.mark.heavy
@pytest.mark.xdist_group("study")  # one study fixture: on one worker
def test_study_rows_equal_single_runs_and_the_summary_is_deterministic(tmp_path: Path,
                                                                       study: Path) -> None:
    from twostage.robust.report import run_study

    uset = load_set(_set(tmp_path))
    b = run_study(uset, tmp_path / "b", worst=False, progress=False)
    assert b is not None
    assert (study / "out" / "summary.json").read_bytes() == \
        (tmp_path / "b" / "summary.json").read_bytes()
    assert (study / "out" / "report.html").exists()
    a = json.loads((study / "out" / "summary.json").read_text())
    rows = pq.read_table(study / "out" / "robustness.parquet").to_pylist()
    assert len(rows) == 2 * 4 * 4 + 4
    # The paper MPC's force-phase rows ran on the batch engine: each against the single run
    # of its sample (1e-9: rounding).
    for r in rows:
        if r["controller"] == "mpc" and r["scenario"] in ("step", "sine10"):
            one = run_row(uset, "mpc", r["scenario"], {k: r[k] for k in uset.keys}, r["seed"])
            for key in ("rms_error_pct", "overshoot_pct", "max_error_kN", "settling_time_s"):
                assert _same(r[key], one[key]), (key, r[key], one[key])
    # Percentiles in the summary are those of the rows (recomputed here with np.percentile).
    v = [r["rms_error_pct"] for r in rows if r["controller"] == "pid"
         and r["scenario"] == "sine10"]
    assert a["metrics"]["pid"]["sine10"]["rms_error_pct"]["p50"] == \
        pytest.approx(float(np.percentile(v, 50)), abs=1e-12)
    claim = a["claims"]["mpc"]["no_fault"]
    assert claim["of"] == 4 and claim["wilson95"] == list(wilson(claim["holds"], 4))


@pytest.mark.heavy
@pytest.mark.xdist_group("study")  # one study fixture: on one worker
def test_a_killed_study_resumes_to_the_same_rows(tmp_path: Path, study: Path) -> None:
    path = _set(tmp_path)
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "twostage.cli", "robustness", "--set",
                             str(path), "--out", str(out), "--workers", "1",
                             "--no-worst-case"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "parts").glob("part-*.parquet"))) < 1:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)  # mid-way, possibly inside a write
    proc.wait()
    assert not (out / "robustness.parquet").exists()
    assert main(["robustness", "--set", str(path), "--out", str(out), "--workers", "1",
                 "--no-worst-case"]) == 0

    def rows(folder: Path) -> list[dict]:  # type: ignore[type-arg]
        table = pq.read_table(folder / "robustness.parquet").drop(["wall_time_s"])
        return table.to_pylist()  # type: ignore[no-any-return]

    got, want = rows(out), rows(study / "out")
    assert len(got) == len(want) == 36
    assert json.dumps(got, default=str) == json.dumps(want, default=str)


@pytest.mark.heavy
@pytest.mark.xdist_group("study")  # one study fixture: on one worker
@pytest.mark.parametrize("pick", [("mpc", "sine10"), ("pid", "engage"), ("pid", "step")])
def test_a_replayed_row_through_twostage_simulate_gives_its_metrics(
        study: Path, pick: tuple[str, str], capsys: pytest.CaptureFixture[str]) -> None:
    path, out = study / "set.toml", study / "out"
    rows = pq.read_table(out / "robustness.parquet").to_pylist()
    row = next(r for r in rows if (r["controller"], r["scenario"]) == pick
               and r["sample"] == 1)
    capsys.readouterr()
    assert main(["robustness", "--set", str(path), "--out", str(out), "--replay",
                 str(row["id"])]) == 0
    command = capsys.readouterr().out.strip()
    argv = shlex.split(command)[1:]
    assert main(argv) in (0, 3)  # 3: the engagement ended in a fault (the row says which)
    metrics = json.loads((out / f"replay-{row['id']}" / "run.json").read_text())["metrics"]
    keys = ("preload_kN", "engagement_time_s", "contact_time_s") if pick[1] == "engage" \
        else ("rms_error_pct", "overshoot_pct", "settling_time_s", "max_error_kN")
    for key in keys:
        assert _same(row[key], metrics[key], rel=1e-9, abs_=1e-12), (key, row[key], metrics[key])
    if pick[1] == "engage":
        assert metrics["fault"] == row["fault"]  # None (missing) when none, as in the JSON


def test_the_worst_case_search_is_checked_by_simulating_it_again(tmp_path: Path) -> None:
    from twostage.robust.worst import worst_case

    uset = load_set(_set(tmp_path))
    w = worst_case(uset, "mpc", "step", "overshoot_pct", popsize=2, maxiter=1)
    assert w["agrees"] and w["found"] == pytest.approx(w["resimulated"], abs=1e-9)
    assert set(w["searched"]) == {"piezo.wn", "timing.io_delay", "sensor.bandwidth",
                                  "hysteresis.creep.gamma", "load.preload"}  # not load.gap
    dist = {p.key: p for p in uset.parameters}
    for key in w["searched"]:
        lo, hi = dist[key].bounds
        assert lo <= w["values"][key] <= hi
    # The search keeps the worst it evaluated: at least the nominal rig's overshoot.
    nominal = {k: w["values"][k] for k in uset.keys}
    nominal.update({"piezo.wn": 1113.0, "timing.io_delay": 0.0, "sensor.bandwidth": 1000.0,
                    "hysteresis.creep.gamma": 0.0, "load.preload": 1250.0})
    base = run_row(uset, "mpc", "step", nominal, w["seed"])["overshoot_pct"] or 0.0
    assert w["found"] >= base


def test_cli_refuses_a_controller_that_cannot_engage(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robustness", "--set", str(_set(tmp_path)), "--controller", "open-loop",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "'open-loop' cannot run the engage scenario" in err and err.count("\n") == 1


def test_print_set_prints_the_shipped_set(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robustness", "--print-set"]) == 0
    text = capsys.readouterr().out
    from twostage.textfiles import parse_toml

    assert parse_set(parse_toml(text, "out", ParameterError)).keys == load_set().keys


@pytest.mark.parametrize("args, message", [
    (["--samples", "0"], "--samples = 0: expected an integer in [1, 1000000]"),
    (["--seed", "-1"], "--seed = -1: expected an integer >= 0"),
    (["--workers", "0"], "--workers = 0: expected an integer >= 1"),
    (["--replay", "99999"], "does not exist"),
])
def test_bad_command_lines_are_one_line(tmp_path: Path, args: list[str], message: str,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robustness", "--set", str(_set(tmp_path)), "--out", str(tmp_path / "o"),
                 *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


@pytest.mark.heavy
@pytest.mark.xdist_group("study")  # one study fixture: on one worker
def test_a_dask_study_gives_the_local_rows(tmp_path: Path, study: Path) -> None:
    # The same rows through a Dask local cluster of 2 workers (the sweep engine's backend),
    # chunked differently from the one-process run. With numba: bit for bit (the compiled
    # batch loop is per scenario; the other rows are single runs). Without it the numpy
    # loop's batch-wide branches depend on the chunk: equal to 1e-9 relative (rounding).
    from twostage.robust.report import run_study
    from twostage.sim import kernel

    uset = load_set(study / "set.toml")
    assert run_study(uset, tmp_path / "dask", backend="dask", workers=2, worst=False,
                     progress=False) is not None
    a = pq.read_table(tmp_path / "dask" / "robustness.parquet").drop(["wall_time_s"])
    b = pq.read_table(study / "out" / "robustness.parquet").drop(["wall_time_s"])
    if kernel.available():
        assert json.dumps(a.to_pylist(), default=str) == json.dumps(b.to_pylist(),
                                                                    default=str)
        return
    rows_a, rows_b = a.to_pylist(), b.to_pylist()
    assert len(rows_a) == len(rows_b)
    for ra, rb in zip(rows_a, rows_b):
        for key, va in ra.items():
            if isinstance(va, float):
                assert _same(va, None if math.isnan(rb[key]) else rb[key], rel=1e-9,
                             abs_=1e-12), key
            else:
                assert va == rb[key], key
