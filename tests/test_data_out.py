"""Data out and in: DataFrames, the notebook summary, MAT files from ``simulate --mat``, and
bench logs read from MAT and MDF4 (asammdf) as from CSV."""

from __future__ import annotations

import json
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage import io
from twostage.cli import main
from twostage.errors import DataError
from twostage.sim.references import Sine, Step


@pytest.fixture(scope="module")
def run() -> ts.SimResult:
    rig = ts.RigParams()
    return ts.simulate(rig, ts.MPC.from_rig(rig), Sine(mean=3000.0, amplitude=1000.0,
                                                       freq=10.0), duration=0.3)


@pytest.fixture(scope="module")
def engagement() -> ts.EngagementResult:
    return ts.simulate_engagement(ts.RigParams(), 3000.0, hold_time=0.05)


def test_dataframes_hold_the_csv_columns_exactly(run: ts.SimResult,
                                                 engagement: ts.EngagementResult) -> None:
    pytest.importorskip("pandas")
    for result in (run, engagement):
        cols = result.columns()
        df = result.to_dataframe()
        assert df.index.name == "t_s" and list(df.columns) == list(cols)[1:]
        assert np.array_equal(df.index.to_numpy(), cols["t_s"])
        for name in df.columns:
            assert np.array_equal(df[name].to_numpy(), np.asarray(cols[name])), name
        assert df.attrs["metrics"] == result.metrics()
    assert run.to_dataframe().attrs["controller"] == "MPC"
    assert engagement.to_dataframe().attrs["transitions"] == engagement.transition_log()


def test_without_pandas_the_error_names_the_extra(run: ts.SimResult,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now fails
    with pytest.raises(ModuleNotFoundError, match=r"pip install 'twostage-actuator\[pandas\]'"):
        run.to_dataframe()


class _Cells(HTMLParser):
    """The text of every table cell, and whether every tag closed."""

    def __init__(self) -> None:
        super().__init__()
        self.cells: list[str] = []
        self.open: list[str] = []

    def handle_starttag(self, tag: str, attrs: object) -> None:
        self.open.append(tag)

    def handle_endtag(self, tag: str) -> None:
        assert self.open.pop() == tag

    def handle_data(self, data: str) -> None:
        if self.open and self.open[-1] in ("td", "th"):
            self.cells.append(data)


def test_the_notebook_summary_is_a_well_formed_table_of_the_metrics(
        run: ts.SimResult, engagement: ts.EngagementResult) -> None:
    for result, first in ((run, "controller"), (engagement, "target [kN]")):
        parser = _Cells()
        parser.feed(result._repr_html_())
        assert parser.open == []
        cells = dict(zip(parser.cells[::2], parser.cells[1::2]))
        assert next(iter(cells)) == first
        for key, value in result.metrics().items():
            if key in cells and isinstance(value, float):
                assert float(cells[key]) == pytest.approx(value, rel=5e-4)  # 4 digits shown
    cells = _Cells()
    cells.feed(run._repr_html_())
    assert "rms_error_pct" in cells.cells and "MPC" in cells.cells


def test_simulate_mat_names_its_variables_as_the_csv_columns(tmp_path: Path) -> None:
    from scipy.io import loadmat

    mat, csv = tmp_path / "run.mat", tmp_path / "run.csv"
    assert main(["simulate", "--scenario", "sine", "--duration-s", "0.2", "--mat", str(mat),
                 "--csv", str(csv)]) == 0
    header = csv.read_text().splitlines()[0].split(",")
    data = loadmat(mat)
    assert sorted(k for k in data if not k.startswith("__")) == sorted(header)
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    for j, name in enumerate(header):
        # the CSV keeps 10 significant digits; the MAT file the doubles themselves
        assert data[name].shape == (len(table), 1)
        assert np.allclose(data[name][:, 0], table[:, j], rtol=1e-9, atol=1e-15), name
    eng = tmp_path / "eng.mat"
    assert main(["simulate", "--scenario", "engage", "--target-force-kN", "3", "--mat",
                 str(eng)]) == 0
    phases = loadmat(eng)["phase"]
    assert [p.strip() for p in phases[:1]] == ["RELEASED"]


def _bench_result() -> ts.SimResult:
    rig = ts.RigParams()
    return ts.simulate(rig, ts.OpenLoop.from_rig(rig),
                       Step(initial=1250.0, final=3500.0, t_step=0.05), duration=0.3, seed=3)


def _write_mdf(path: Path, res: ts.SimResult) -> None:
    """The log as a bench logger writes it: channels without unit suffixes, units in the
    channels (force in kN)."""
    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    mdf.append([Signal(samples=res.voltage_applied, timestamps=res.t, name="voltage_applied",
                       unit="V"),
                Signal(samples=res.force_measured / 1e3, timestamps=res.t,
                       name="force_measured", unit="kN"),
                Signal(samples=res.displacement, timestamps=res.t, name="displacement",
                       unit="m")])
    mdf.save(str(path), overwrite=True)
    mdf.close()


@pytest.mark.heavy
def test_identify_reads_mat_and_mdf4_logs_as_it_reads_csv(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    res = _bench_result()
    from scipy.io import savemat

    from twostage.sim.tables import mat_bytes

    (tmp_path / "step.mat").write_bytes(mat_bytes(res.columns()))
    (tmp_path / "step.csv").write_text(io.csv_text(res.columns()))
    savemat(tmp_path / "rows.mat", {"t_s": res.t, "voltage_V": res.voltage_applied,
                                    "force_N": res.force_measured})  # 1-D, row vectors
    logs = {"csv": io.read_log(tmp_path / "step.csv"), "mat": io.read_log(tmp_path / "step.mat"),
            "rows": io.read_log(tmp_path / "rows.mat")}
    if pytest.importorskip("asammdf"):
        _write_mdf(tmp_path / "step.mf4", res)
        logs["mdf"] = io.read_log(tmp_path / "step.mf4")
    for kind, log in logs.items():
        # the bench's measured stack voltage and load cell; MAT and MDF keep the doubles
        # (force in kN in MDF: x 1e3 back, to rounding), the CSV 10 significant digits
        tol = 1e-9 if kind == "csv" else 1e-12
        assert np.allclose(log.t, res.t, rtol=tol, atol=1e-15), kind
        assert np.allclose(log.voltage, res.voltage_applied, rtol=tol, atol=1e-12), kind
        assert np.allclose(log.force, res.force_measured, rtol=tol, atol=1e-9), kind
    fitted = {}
    for name in ("step.csv", "step.mat", "step.mf4"):
        out = tmp_path / f"idn-{name}"
        assert main(["identify", "--step", str(tmp_path / name), "--out", str(out),
                     "--quiet"]) == 0
        fitted[name] = ts.load_toml(out / "rig.toml")
    # The same doubles give the same model: MAT and MDF4 to 1e-9. The CSV keeps 10 digits,
    # which moves the fit within its optimiser's stopping tolerance (2e-4 seen): 1e-3.
    for name, rel in (("step.mf4", 1e-9), ("step.csv", 1e-3)):
        for key in ("wn", "zeta", "beta"):
            assert getattr(fitted[name].piezo, key) == pytest.approx(
                getattr(fitted["step.mat"].piezo, key), rel=rel), (name, key)
        assert fitted[name].load.preload == pytest.approx(fitted["step.mat"].load.preload,
                                                          rel=rel)
    capsys.readouterr()


def test_bad_mat_and_mdf_files_are_named(tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    bad = tmp_path / "bad.mat"
    bad.write_text("not a MAT file at all, but long enough to be read as a header " * 4)
    with pytest.raises(DataError, match="bad.mat'.*not a readable MAT file"):
        io.read_log(bad)
    from scipy.io import savemat

    savemat(tmp_path / "nf.mat", {"t_s": np.arange(60.0), "voltage_V": np.zeros(60)})
    with pytest.raises(DataError, match="no force column"):
        io.read_log(tmp_path / "nf.mat")
    savemat(tmp_path / "m.mat", {"t_s": np.arange(60.0), "voltage_V": np.zeros((60, 2)),
                                 "force_N": np.zeros(60)})
    with pytest.raises(DataError, match=r"'voltage_V' is a float64 array of shape \(60, 2\)"):
        io.read_log(tmp_path / "m.mat")
    with pytest.raises(DataError, match="no such file"):
        io.read_log(tmp_path / "missing.mf4")
    monkeypatch.setitem(sys.modules, "asammdf", None)
    (tmp_path / "x.mf4").write_bytes(b"MDF     4.10    ")
    with pytest.raises(DataError, match=r"needs asammdf: pip install 'twostage-actuator\[mdf\]'"):
        io.read_log(tmp_path / "x.mf4")


def test_json_and_csv_to_standard_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--duration-s", "0.1", "--json", "-"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out)["scenario"]["duration_s"] == 0.1
    assert main(["simulate", "--duration-s", "0.1", "--csv", "-"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("t_s,") and len(lines) == 101
    assert not Path("-").exists()
