"""The same scenario, controller, rigs and seed give the same row under every command.

``twostage simulate``, ``compare``, ``sweep`` and ``robustness`` each reach a row through
their own front end -- options, a comparison's cells, a sweep specification and its
engine choice, an uncertainty set and its study job (batched for the paper's MPC) -- and
must all land on the one row runner (``twostage.rows``). These tests run every catalog
controller on every scenario kind through each front end and compare the rows to 1e-9
(relative; the batch engine agrees with the single-run loop to rounding, ~1e-12 here).
The independent check is the agreement itself: before the row runner, the sweep and the
study gave 12.33 % and 9.25 % RMS for ``mpc-inverse-pi`` on the same rig and seed.

The truth differs from the nominal rig in the stack's natural frequency (+10 %) and in
the load cell's noise (3 N against the nominal 5 N), so a front end that took either from
the wrong rig shows up as a different row.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from twostage.control.catalog import CATALOG, NAMES
from twostage.params import RigParams
from twostage.sim import scenario as scn

NOMINAL = RigParams()
TRUE_VALUES = {"piezo.wn": NOMINAL.piezo.wn * 1.1, "sensor.noise_std": 3.0}
#: One table per kind; the force-phase ones are compare's built-ins (its own cells).
TABLES: dict[str, dict[str, Any]] = {
    "step": dict(scn.BUILTIN["step"]),
    "sine": dict(scn.BUILTIN["sine10"]),
    "square": dict(scn.BUILTIN["square5"]),
    "engage": {"kind": "engage", "target_kN": 4.0, "hold_s": 0.1},
    "abs": {"kind": "abs", "road": "dry", "speed_kmh": 30.0},
    "clutch-launch": {"kind": "clutch-launch"},
}
COMPARE_KEY = {"step": "step", "sine": "sine10", "square": "square5"}
#: The fast tier's cells: each capability once (batched, constrained, bench model, PID).
FAST = {("mpc", "step"), ("constrained-mpc", "step"), ("mpc-inverse-pi", "step"),
        ("pid", "sine"), ("mpc", "engage")}


def _cases() -> list[Any]:
    out = []
    for name in NAMES:
        for kind in TABLES:
            if kind in scn.ACTUATOR_KINDS and not CATALOG[name].hands_over:
                continue
            marks = () if (name, kind) in FAST else (pytest.mark.heavy,)
            out.append(pytest.param(name, kind, marks=marks, id=f"{name}-{kind}"))
    return out


def _sweep_row(name: str, table: dict[str, Any]) -> tuple[dict[str, Any], int]:
    """The row under ``twostage sweep`` (its engine choice), and the scenario's seed."""
    from twostage.sweep.run import batchable, run_chunk
    from twostage.sweep.spec import parse_spec, scenarios

    spec = parse_spec({"sweep": {"name": "rows", "sampling": "grid", "seed": 3},
                       "parameters": {k: {"values": [v]} for k, v in TRUE_VALUES.items()},
                       "scenario": {**table, "controller": name}})
    (sc,) = scenarios(spec)
    return run_chunk(spec, [sc], "batch" if batchable(spec) else "single")[0], sc.seed


def _robustness_row(name: str, table: dict[str, Any], seed: int) -> dict[str, Any]:
    """The row under ``twostage robustness`` (its study job: batched for the paper's MPC)."""
    from twostage.robust.study import Item, StudyJob
    from twostage.robust.uncertainty import UncertaintySet

    uset = UncertaintySet(name="rows", samples=1, sampling="random", seed=0,
                          controllers=(name,), scenarios={"s": table}, parameters=())
    job = StudyJob(uset, (dict(TRUE_VALUES),))
    item = Item(id=0, controller=name, scenario="s", sample=0, seed=seed,
                values=dict(TRUE_VALUES))
    return job.run([item])[0]


def _simulate_metrics(name: str, table: dict[str, Any], seed: int, tmp: Path
                      ) -> dict[str, Any]:
    """The metrics under ``twostage simulate`` (its options, in process)."""
    from twostage.cli import main

    truth = tmp / "truth.toml"
    wn, noise = TRUE_VALUES["piezo.wn"], TRUE_VALUES["sensor.noise_std"]
    truth.write_text(f"[piezo]\nwn = {wn!r}\n[sensor]\nnoise_std = {noise!r}\n")
    argv = ["simulate", *scn.simulate_args(table), "--controller", name, "--seed", str(seed),
            "--true-config", str(truth), "--json", str(tmp / "run.json"), "-q"]
    code = main(argv)
    assert code in (0, 3)  # 3: the run ended in a fault (its row says which)
    data: dict[str, Any] = json.loads((tmp / "run.json").read_text())["metrics"]
    return data


def _compare_row(name: str, kind: str, seed: int) -> dict[str, Any]:
    """The row of ``twostage compare`` (its "noise" cell), at the same seed."""
    from twostage.experiments.compare import run_comparison

    nominal = NOMINAL.replace_dotted({"simulation.seed": seed})
    truth = nominal.replace_dotted(TRUE_VALUES)
    rows, _ = run_comparison(nominal, names=[name], scenarios=[COMPARE_KEY[kind]],
                             true_rig=truth)
    (row,) = [r for r in rows if r["noise"] == "noise"]
    return row


def _same(a: Any, b: Any, where: str) -> None:
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) and math.isnan(b):
            return
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12), where
    else:
        assert a == b, where


@pytest.mark.parametrize(("name", "kind"), _cases())
def test_every_command_gives_the_same_row(name: str, kind: str, tmp_path: Path) -> None:
    """simulate, compare, sweep and robustness: one row for one scenario, controller,
    nominal rig, truth and seed."""
    from twostage.rows import row

    table = TABLES[kind]
    swept, seed = _sweep_row(name, table)
    studied = _robustness_row(name, table, seed)
    direct = row(table, name, NOMINAL, NOMINAL.replace_dotted(
        {**TRUE_VALUES, "simulation.seed": seed}), seed)
    simulated = _simulate_metrics(name, table, seed, tmp_path)
    keys = scn.keys_of(kind)
    assert not (direct["fault"] or "").startswith("error"), direct["fault"]
    for key in (*keys, "fault", "stable"):
        _same(swept[key], direct[key], f"sweep {key}")
        _same(studied[key], direct[key], f"robustness {key}")
    for key in keys:
        _same(simulated[key], direct[key], f"simulate {key}")
    _same(simulated.get("fault"), direct["fault"], "simulate fault")  # None: no fault
    if kind in COMPARE_KEY:
        compared = _compare_row(name, kind, seed)
        for key in keys:
            _same(compared[key], direct[key], f"compare {key}")


@pytest.mark.parametrize("name", [n for n in NAMES if not CATALOG[n].hands_over])
def test_every_command_refuses_a_controller_that_cannot_hand_over(name: str) -> None:
    """The capability decides, the same way in sweep, simulate and robustness."""
    from twostage.cli import main
    from twostage.errors import ParameterError
    from twostage.sweep.spec import parse_spec

    with pytest.raises(ParameterError, match="take over from the stroke phase"):
        parse_spec({"sweep": {"name": "x", "sampling": "grid"},
                    "parameters": {"piezo.wn": {"values": [1000.0]}},
                    "scenario": {"kind": "engage", "controller": name}})
    assert main(["simulate", "--scenario", "engage", "--controller", name,
                 "--target-force-kN", "4", "-q"]) == 2


def test_the_sweep_identifies_the_bench_model_on_the_truth() -> None:
    """Issue 30's first finding: the sweep identified mpc-inverse-pi's model on the nominal
    rig (12.33 % RMS against 9.25 % under robustness). Now the model comes from the truth:
    identified on the nominal rig instead, the row differs."""
    from twostage.control.catalog import make_controller
    from twostage.control.compensation import identification_run, identify_pi
    from twostage.rows import force_row
    from twostage.sim import simulate

    table = TABLES["step"]
    swept, seed = _sweep_row("mpc-inverse-pi", table)
    truth = NOMINAL.replace_dotted({**TRUE_VALUES, "simulation.seed": seed})
    data = identification_run(NOMINAL)  # the old, wrong bench
    wrong = identify_pi(data["voltage"], data["force"], preload=None,
                        force_per_volt=NOMINAL.force_per_volt)
    ctl = make_controller("mpc-inverse-pi", NOMINAL, pi_model=wrong)
    old = force_row(simulate(NOMINAL, ctl, scn.reference(table, NOMINAL),
                             duration=table["duration"], true_rig=truth, seed=seed))
    assert swept["rms_error_pct"] != pytest.approx(old["rms_error_pct"], rel=1e-6)


def test_compare_designs_the_kalman_filter_from_the_nominal_noise() -> None:
    """Issue 30's third finding: compare's "no noise" cells zeroed the nominal rig's noise
    too, so the Kalman MPC was designed for a noise-free cell (about ten times too
    aggressive). Now only the truth's noise is zeroed: the cell is the row runner's with
    the nominal rig as it is."""
    from twostage.experiments.compare import run_comparison
    from twostage.rows import row

    name, table = "constrained-mpc-kalman", TABLES["step"]
    truth = NOMINAL.replace_dotted(TRUE_VALUES)
    rows, _ = run_comparison(NOMINAL, names=[name], scenarios=["step"], true_rig=truth)
    (quiet,) = [r for r in rows if r["noise"] == "no noise"]
    seed = NOMINAL.simulation.seed
    expected = row(table, name, NOMINAL, truth.replace_dotted({"sensor.noise_std": 0.0}), seed)
    designed_quiet = row(table, name, NOMINAL.replace_dotted({"sensor.noise_std": 0.0}),
                         truth.replace_dotted({"sensor.noise_std": 0.0}), seed)
    for key in scn.METRIC_KEYS:
        _same(quiet[key], expected[key], key)
    assert quiet["rms_error_pct"] != pytest.approx(designed_quiet["rms_error_pct"], rel=1e-6)


@pytest.mark.heavy
@pytest.mark.parametrize("name", [n for n in NAMES if CATALOG[n].hands_over])
def test_compare_applications_are_the_row_runners(name: str) -> None:
    """compare's ABS stop (brake preset, dry; from 40 km/h here, 100 km/h in the report) and
    clutch launch (clutch preset): the row runner's rows for the same tables, rigs and
    seeds."""
    from twostage.experiments.application import run_applications
    from twostage.experiments.compare import paper_lam
    from twostage.presets import rig_from_preset
    from twostage.rows import row

    runs = run_applications(names=[name], roads=("dry",), speed_kmh=40.0)
    brake, clutch = rig_from_preset("brake"), rig_from_preset("clutch")
    stop = row({"kind": "abs", "road": "dry", "speed_kmh": 40.0}, name, brake, brake,
               brake.simulation.seed,
               lam=paper_lam(name, brake))
    launch = row({"kind": "clutch-launch"}, name, clutch, clutch, clutch.simulation.seed,
                 lam=paper_lam(name, clutch))
    (compared_stop,) = runs.abs_rows
    (compared_launch,) = runs.launch_rows
    for key in scn.ABS_KEYS:
        _same(compared_stop[key], stop[key], f"abs {key}")
    for key in scn.LAUNCH_KEYS:
        _same(compared_launch[key], launch[key], f"launch {key}")
