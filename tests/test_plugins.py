"""Bring your own controller: the public protocol, loading by ``module:ClassOrFactory`` and by
entry point, the example controller in compare / sweep / robustness, the simulator's
refusal of a non-finite command, and pickling (multiprocessing, Dask)."""

from __future__ import annotations

import csv
import json
import math
import multiprocessing
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

import twostage as ts
from twostage.cli import main
from twostage.control.catalog import NAMES, entry, make_controller
from twostage.control.plugin import plugin_entry
from twostage.errors import ParameterError, ScenarioError
from twostage.sim.references import Sine, Step

ROOT = Path(__file__).resolve().parents[1]
MINE = "examples.my_controller:MyController"
LABEL = "my PI + feedforward"


@pytest.fixture
def in_repo(monkeypatch: pytest.MonkeyPatch) -> Path:
    """Run from the repository's root, as a user with examples/ under the current folder."""
    monkeypatch.chdir(ROOT)
    return ROOT


def _mine() -> Any:
    from examples.my_controller import MyController

    return MyController


class Recording:
    """A controller of the user's that records what it is handed (force in)."""

    horizon = 3

    def __init__(self, rig: ts.RigParams) -> None:
        self.inner = ts.MPC.from_rig(rig)
        self.estimate = ts.StateEstimate.from_rig(rig)
        self.forces: list[float] = []
        self.previews: list[list[float]] = []

    def reset(self) -> None:
        self.inner.reset()
        self.estimate.reset()

    def step(self, force: float, preview: Any) -> float:
        self.forces.append(force)
        self.previews.append(list(preview))
        return self.inner.step(self.estimate.update(force), preview)


def test_the_example_is_a_controller_and_a_plain_one_gets_the_load_cell_force(
        rig: ts.RigParams) -> None:
    assert isinstance(_mine()(rig), ts.Controller)
    assert not isinstance(object(), ts.Controller)
    ref = Sine(mean=3000.0, amplitude=1000.0, freq=10.0)
    mine = Recording(rig.replace_dotted({"controller.horizon": 3}))
    res = ts.simulate(rig.replace_dotted({"controller.horizon": 3}), mine, ref, duration=0.2)
    # The force handed over is the load cell's reading: F = preload + K_F x, x = (F -
    # preload) / K_F -- equal to rounding (4e3 N x a few ulp = 1e-12 N; 1e-9 N allowed).
    assert np.max(np.abs(np.array(mine.forces) - res.force_measured)) < 1e-9
    assert mine.previews[0] == pytest.approx(list(ref(np.arange(1, 4) * 1e-3)), abs=1e-9)
    # The StateEstimate helper is the built-in measurement: the paper's MPC driven through it
    # gives the built-in MPC's run, to the same rounding (1e-9 V).
    direct = ts.simulate(rig.replace_dotted({"controller.horizon": 3}),
                         ts.MPC.from_rig(rig.replace_dotted({"controller.horizon": 3})), ref,
                         duration=0.2)
    assert np.max(np.abs(res.voltage - direct.voltage)) < 1e-9


def test_names_load_by_module_and_refuse_clearly(in_repo: Path, rig: ts.RigParams,
                                                 tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    e = entry(MINE)
    assert (e.label, e.uses_lam, e.uses_horizon) == (LABEL, False, False)
    assert isinstance(make_controller(MINE, rig), _mine())
    (tmp_path / "bad_ctl.py").write_text(
        "class Bad:\n    horizon = 0\n    def __init__(self, rig):\n        pass\n"
        "    def reset(self):\n        pass\n    def step(self, f, r):\n        return 0.0\n"
        "def no_step(rig):\n    return object()\n"
        "NUMBER = 3\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name, message in (
            ("nosuch_module_x:C", "cannot import module 'nosuch_module_x'"),
            ("examples.my_controller:Nope", "module 'examples.my_controller' has no 'Nope'"),
            ("examples.my_controller:", "expected module:ClassOrFactory"),
            ("no-such-plugin", "accepted mpc, mpc-no-preview"),
            ("bad_ctl:no_step", "object has no reset()"),
            ("bad_ctl:NUMBER", "int is not a class or a factory"),
            ("bad_ctl:Bad", "horizon = 0: expected an integer in [1, 500]"),
            ("examples.my_controller:RigParams", "RigParams(rig) failed")):
        with pytest.raises(ParameterError) as info:
            make_controller(name, rig)
        assert message in str(info.value), (name, str(info.value))
    with pytest.raises(ParameterError, match="lam = 0.001 does not apply"):
        make_controller(MINE, rig, lam=1e-3)


class _Returns:
    """Returns ``value`` from sample ``at`` on, 0 V before."""

    horizon = 1

    def __init__(self, value: Any, at: int) -> None:
        self.value, self.at, self.k = value, at, 0

    def reset(self, u_prev: float | None = None) -> None:
        self.k = 0

    def step(self, force: float, preview: Any) -> Any:
        self.k += 1
        return self.value if self.k > self.at else 0.0


@pytest.mark.parametrize("value", [math.nan, math.inf, "3 V", np.array([1.0, 2.0])])
def test_a_non_finite_command_stops_the_run_naming_the_controller_and_sample(
        rig: ts.RigParams, value: Any) -> None:
    with pytest.raises(ScenarioError, match=r"controller 'bad one' returned U = .* at sample "
                                            r"k = 7 \(t = 0\.007 s\)"):
        ts.simulate(rig, _Returns(value, 7), Step(initial=1250.0, final=3000.0, t_step=0.01),
                    duration=0.05, name="bad one")
    # a numpy float is a number: accepted, as the float it is
    res = ts.simulate(rig, _Returns(np.float64(5.0), 2), Step(initial=1250.0, final=3000.0),
                      duration=0.01)
    assert res.voltage[3] == 5.0 and type(res.voltage[3]) is np.float64


def test_the_supervisor_refuses_a_non_finite_force_phase_command(rig: ts.RigParams) -> None:
    with pytest.raises(ScenarioError, match=r"controller '_Returns' returned U = nan at sample"):
        ts.simulate_engagement(rig, 3000.0, controller_factory=lambda r: _Returns(math.nan, 5),
                               hold_time=0.05, release=False)


def _inputs(rig: ts.RigParams, n: int = 200) -> list[tuple[tuple[float, float], list[float]]]:
    """The (X_k, preview) a closed-loop run hands the paper's MPC."""
    seen: list[tuple[tuple[float, float], list[float]]] = []
    inner = ts.MPC.from_rig(rig)

    class Tap:
        measurement = "state"
        horizon = inner.horizon
        disturbance = None

        def reset(self) -> None:
            inner.reset()

        def step(self, x: Any, r: Any) -> float:
            seen.append((tuple(x), list(r)))
            return inner.step(x, r)

    ts.simulate(rig, Tap(), Sine(mean=3000.0, amplitude=1000.0, freq=25.0), duration=n * 1e-3)
    return seen


@pytest.mark.parametrize("name", [*NAMES, MINE])
def test_every_controller_pickles_mid_run_and_the_copy_continues_identically(
        in_repo: Path, rig: ts.RigParams, name: str) -> None:
    seen = _inputs(rig)
    ctl = make_controller(name, rig)
    if name == MINE:  # the user's takes the force: hand it the force of X_k
        seen = [((rig.load.preload + rig.force_per_displacement * x[0]), r)  # type: ignore[misc]
                for x, r in seen]
    ctl.reset()
    for x, r in seen[:100]:
        ctl.step(x, r[:ctl.horizon])
    copy = pickle.loads(pickle.dumps(ctl))
    a = [ctl.step(x, r[:ctl.horizon]) for x, r in seen[100:]]
    b = [copy.step(x, r[:copy.horizon]) for x, r in seen[100:]]
    # the same arithmetic on the same state: bit-equal, except the QP's warm start (DAQP
    # restarts cold in the copy; its optimum is unique, so equal to 1e-9 V)
    assert np.max(np.abs(np.subtract(a, b))) <= (1e-9 if "constrained" in name else 0.0)
    if hasattr(ctl, "disturbance") and ctl.disturbance is not None:
        assert np.allclose(ctl.disturbance, copy.disturbance, rtol=0, atol=1e-12)


def _run(controller: Any) -> np.ndarray:
    rig = ts.RigParams()
    return ts.simulate(rig, controller, Sine(mean=3000.0, amplitude=1000.0, freq=10.0),
                       duration=0.1, seed=5).voltage


@pytest.mark.heavy
def test_controllers_cross_process_boundaries_with_multiprocessing_and_dask(
        in_repo: Path) -> None:
    rig = ts.RigParams()
    controllers = [make_controller(n, rig) for n in ("mpc", "constrained-mpc", MINE)]
    here = [_run(c) for c in controllers]
    with multiprocessing.get_context("spawn").Pool(2) as pool:  # fresh interpreters
        there = pool.map(_run, controllers)
    for a, b in zip(here, there):
        assert np.array_equal(a, b)  # the same arithmetic: bit-equal
    distributed = pytest.importorskip("distributed")
    with distributed.Client(n_workers=1, threads_per_worker=1, processes=True,
                            dashboard_address=":0") as client:
        remote = client.gather(client.map(_run, controllers, pure=False))
    for a, b in zip(here, remote):
        assert np.array_equal(a, b)


def test_an_installed_plug_in_is_found_by_its_entry_point(
        in_repo: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    info = tmp_path / "my_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[twostage.controllers]\nmy-pi = {MINE}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    plugin_entry.cache_clear()
    assert entry("my-pi").label == LABEL
    out = tmp_path / "run.json"
    assert main(["simulate", "--controller", "my-pi", "--duration-s", "0.1", "--json",
                 str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["scenario"]["controller"] == "my-pi"


def _figure_texts(monkeypatch: pytest.MonkeyPatch) -> list[set[str]]:
    """Every figure the reports render, as the set of its texts (legends, ticks, titles)."""
    import twostage.plotting as plotting

    texts: list[set[str]] = []
    real = plotting.to_png

    def record(fig: Any, dpi: int = 110) -> bytes:
        found = set()
        for ax in fig.axes:
            legend = ax.get_legend()
            if legend is not None:
                found.update(t.get_text() for t in legend.get_texts())
            found.update(t.get_text() for t in ax.get_xticklabels() + ax.get_yticklabels())
        texts.append(found)
        return real(fig, dpi)

    monkeypatch.setattr(plotting, "to_png", record)
    return texts


@pytest.mark.heavy
def test_compare_puts_the_example_in_every_table_and_plot(
        in_repo: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    figures = _figure_texts(monkeypatch)
    out = tmp_path / "cmp"
    assert main(["compare", "--controller", "mpc", MINE, "--scenario", "step", "sine10",
                 "--no-tune", "--out", str(out)]) == 0
    with open(out / "compare.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    # 2 scenarios x 2 noise conditions, each as the paper's MPC's rows
    assert sum(r["controller"] == LABEL for r in rows) == 4
    summary = json.loads((out / "compare.json").read_text())
    text = json.dumps(summary)
    for block in ("training_vs_held_out", "application"):
        assert block in summary and LABEL in json.dumps(summary[block]), block
    html = (out / "compare.html").read_text()
    tables = html.split("<table")[1:]
    assert tables and all(LABEL in t for t in tables if "paper MPC" in t)
    drawn = [t for t in figures if "paper MPC" in t]
    assert drawn and all(LABEL in t for t in drawn), figures
    assert LABEL in text


@pytest.mark.heavy
def test_sweep_runs_the_example_on_every_scenario_and_workers(
        in_repo: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text("""
[sweep]
sampling = "grid"
[parameters]
"piezo.wn" = { values = [1000.0, 1200.0] }
[scenario]
kind = "sine"
freq = 10.0
duration = 0.2
""")
    out = tmp_path / "o"
    assert main(["sweep", str(spec), "--controller", MINE, "--out", str(out),
                 "--workers", "2"]) == 0  # spawned workers import it too
    table = pq.read_table(out / "results.parquet").to_pylist()
    from twostage.sweep.run import rigs
    from twostage.sweep.spec import load_spec, scenarios, with_controller

    s = with_controller(load_spec(spec), MINE)
    assert s.controller == MINE and len(table) == 2
    for row, sc in zip(table, scenarios(s)):
        nominal, true = rigs(s, sc)
        res = ts.simulate(nominal, _mine()(nominal),
                          Sine(mean=3000.0, amplitude=1000.0, freq=10.0), duration=0.2,
                          true_rig=true, seed=sc.seed)
        # the row is that single run's metric (the same run: to 1e-12 %)
        assert row["rms_error_pct"] == pytest.approx(res.metrics()["rms_error_pct"],
                                                     abs=1e-12)
    # the controller is part of the sweep's identity: resuming with another is refused
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 2
    assert "controller" in capsys.readouterr().err


@pytest.mark.heavy
def test_robustness_scores_the_example_beside_the_paper_mpc(in_repo: Path,
                                                            tmp_path: Path) -> None:
    path = tmp_path / "set.toml"
    path.write_text("""
[set]
name = "mine"
samples = 2
seed = 1
controllers = ["mpc"]
scenarios = ["step", "engage"]

[parameters]
"piezo.wn" = { dist = "uniform", relative = 0.1 }

[scenarios.step]
kind = "step"
initial_kN = 1.25
final_kN = 3.5
duration = 0.2
""")
    out = tmp_path / "r"
    assert main(["robustness", "--set", str(path), "--controller", "mpc", MINE, "--out",
                 str(out), "--workers", "1", "--no-worst-case"]) == 0
    rows = pq.read_table(out / "robustness.parquet").to_pylist()
    mine = [r for r in rows if r["controller"] == MINE]
    assert len(mine) == 4  # 2 scenarios x 2 samples
    from twostage.robust.study import run_row
    from twostage.robust.uncertainty import load_set

    uset = load_set(path)
    keys = uset.keys
    for r in mine:
        again = run_row(uset, MINE, r["scenario"], {k: r[k] for k in keys}, r["seed"])
        for key, value in again.items():
            if isinstance(value, float) and not math.isnan(value):
                assert r[key] == pytest.approx(value, abs=1e-12), key
    assert LABEL in (out / "report.html").read_text()
