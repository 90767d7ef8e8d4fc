"""Identification: simulated bench tests with known parameters, fitted back; bad logs."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage import io
from twostage.cli import main
from twostage.errors import DataError
from twostage.ident import ResampleWarning, identify, prepare_log
from twostage.ident.fit import fit_linear
from twostage.io import csv_text
from twostage.plant import HystereticPlant
from twostage.sim.references import Sine, Step

SEED = 3  # not the rig's default seed: the fit is not tuned to one noise draw


def _bench(rig: ts.RigParams, *, displacement: bool = True) -> tuple[object, object]:
    """A step test and a 1 Hz sine test on ``rig``, open loop, 5 N load-cell noise and a
    2 nm RMS displacement sensor."""
    rng = np.random.default_rng(SEED)

    def log(res):  # type: ignore[no-untyped-def]
        cols = {"t": res.t, "voltage": res.voltage_applied, "force": res.force_measured}
        if displacement:
            cols["displacement"] = res.displacement + 2e-9 * rng.standard_normal(len(res.t))
        return prepare_log(cols, source="simulated")

    step = ts.simulate(rig, ts.OpenLoop.from_rig(rig), Step(initial=1250.0, final=3500.0,
                                                              t_step=0.05), duration=0.3,
                       seed=SEED)
    sine = ts.simulate(rig, ts.OpenLoop.from_rig(rig), Sine(mean=3000.0, amplitude=1000.0,
                                                              freq=1.0), duration=2.0, seed=SEED)
    return log(step), log(sine)


@pytest.fixture(scope="module")
def identified() -> tuple[ts.RigParams, object]:
    rig = ts.RigParams()
    step, sine = _bench(rig)
    return rig, identify(step, [sine])  # type: ignore[arg-type]


def _loop_width(rig: ts.RigParams) -> float:
    res = ts.simulate(rig, ts.OpenLoop.from_rig(rig), Sine(mean=3000.0, amplitude=1000.0,
                                                             freq=1.0), duration=2.0)
    return float(res.metrics()["hysteresis_width_pct"])


@pytest.mark.heavy
def test_parameters_are_recovered_within_the_issue_bounds(identified) -> None:  # type: ignore[no-untyped-def]
    true, idn = identified
    got = idn.rig
    for key in ("wn", "zeta", "beta"):
        assert getattr(got.piezo, key) == pytest.approx(getattr(true.piezo, key), rel=0.02)
    # Measured here: within 0.05 %; and the truth lies within 4 standard errors.
    for key, name in (("wn", "wn"), ("zeta", "zeta"), ("beta", "beta")):
        err = abs(getattr(got.piezo, key) - getattr(true.piezo, key))
        assert err <= 4 * idn.linear.stderr[name] + 1e-4 * getattr(true.piezo, key)
    assert idn.model == "bouc-wen"  # the simulated rig's own kind wins the comparison
    assert got.force_per_volt == pytest.approx(true.force_per_volt, rel=0.01)
    assert got.load.preload == pytest.approx(1250.0, abs=5.0)
    assert got.slew_rate == pytest.approx(true.slew_rate, rel=1e-9)  # the 40 V ramps
    assert got.sensor.noise_std == pytest.approx(5.0, rel=0.15)
    # Hysteresis: the Fig. 9 loop width of the identified rig within 1 percentage point.
    assert abs(_loop_width(got) - _loop_width(true)) < 1.0


def test_without_displacement_beta_comes_from_the_configuration() -> None:
    # From the force alone (5 N noise on a 2.25 kN step) wn and zeta are less certain:
    # measured over seeds 3-6, wn within 2.5 %, with standard errors of about 3.5 %. The
    # test asks for the truth within 4 standard errors and 5 %.
    rig = ts.RigParams().replace_dotted({"hysteresis.model": "none"})
    step, _ = _bench(rig, displacement=False)
    fit = fit_linear(step, static_gain=rig.static_gain, slew=40.0)  # type: ignore[arg-type]
    assert fit.beta_from == "configuration"
    for value, true, name in ((fit.wn, 1113.0, "wn"), (fit.zeta, 0.75, "zeta")):
        assert np.isfinite(fit.stderr[name])
        assert abs(value - true) <= 4 * fit.stderr[name]
        assert value == pytest.approx(true, rel=0.05)
    assert fit.force_per_volt == pytest.approx(rig.force_per_volt, rel=0.01)
    assert fit.beta == pytest.approx(rig.static_gain * fit.wn ** 2, rel=1e-12)


@pytest.mark.heavy
def test_round_trip_identify_design_simulate_on_the_true_plant(identified) -> None:  # type: ignore[no-untyped-def]
    # The MPC designed from the identified config, run on the true rig (its plant, the
    # identified rig's measurement conversion), tracks as well as the MPC designed with the
    # true parameters: RMS error at 1 Hz and 10 Hz, and step settling, within 5 %.
    true, idn = identified
    for ref, duration, metric in ((Sine(mean=3000.0, amplitude=1000.0, freq=1.0), 2.0,
                                   "rms_error_pct"),
                                  (Sine(mean=3000.0, amplitude=1000.0, freq=10.0), 1.0,
                                   "rms_error_pct"),
                                  (Step(initial=1250.0, final=3500.0, t_step=0.05), 0.5,
                                   "settling_time_s")):
        ideal = ts.simulate(true, ts.MPC.from_rig(true), ref, duration=duration).metrics()
        ours = ts.simulate(idn.rig, ts.MPC.from_rig(idn.rig), ref, duration=duration,
                           plant=HystereticPlant(true), seed=true.simulation.seed).metrics()
        assert ours[metric] == pytest.approx(ideal[metric], rel=0.05), metric


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _good_rows(n: int = 80) -> list[str]:
    return [f"{k * 1e-3:.6f},{min(k, 40) * 10.0:.3f},{1.25 + min(k, 40) * 0.0314:.6f}"
            for k in range(n)]


@pytest.mark.parametrize("header, rows, message", [
    ("t_s,voltage_V", None, "no force column"),
    ("t_s,voltage_V,force_kN", ["0.0,1.0,abc"] + _good_rows()[1:],
     "row 2, column 'force_kN': not a number: 'abc'"),
    ("t_s,voltage_V,force_kN", _good_rows()[:30] + ["0.030,nan,1.3"] + _good_rows()[31:],
     "column 'voltage' is NaN or infinite at data row 31"),
    ("t_s,voltage_V,force_kN", _good_rows()[:20] + ["0.005,200,1.9"] + _good_rows()[21:],
     "time is not strictly increasing at data row 21"),
    ("t_s,voltage_V,force_kN", _good_rows(20), "20 samples; a fit needs at least 50"),
    ("time,voltage_V,force_kN", None, "column 'time' has no unit"),
    ("t_s,voltage_V,force_lbs", None, "no force column"),
])
def test_bad_logs_give_clear_errors(tmp_path: Path, header: str, rows, message: str) -> None:  # type: ignore[no-untyped-def]
    text = header + "\n" + "\n".join(rows if rows is not None else _good_rows()) + "\n"
    with pytest.raises(DataError, match=message.replace("(", r"\(").replace(")", r"\)")):
        io.read_log(_write(tmp_path / "log.csv", text))


def test_units_from_the_command_line_and_header(tmp_path: Path) -> None:
    text = "time,voltage,force\n" + "\n".join(
        f"{k:.1f},{k * 0.01:.4f},{1250 + k:.1f}" for k in range(60)) + "\n"
    log = io.read_log(_write(tmp_path / "log.csv", text),
                      {"t": "ms", "voltage": "kV", "force": "N"})
    assert log.dt == pytest.approx(1e-3)
    assert log.voltage[10] == pytest.approx(100.0)  # 0.1 kV
    with pytest.raises(DataError, match="--units force=lb: unknown unit; accepted N, kN"):
        io.read_log(tmp_path / "log.csv", {"t": "ms", "voltage": "kV", "force": "lb"})


def test_jittered_sampling_is_resampled_with_a_warning() -> None:
    rng = np.random.default_rng(0)
    t = np.cumsum(1e-3 * (1.0 + 0.2 * rng.uniform(-1, 1, 200)))
    v = np.sin(2 * np.pi * 5 * t)
    with pytest.warns(ResampleWarning, match="resampled onto a uniform"):
        log = prepare_log({"t": t, "voltage": v, "force": 2 * v})
    assert log.resampled
    assert np.allclose(np.diff(log.t), np.median(np.diff(t)))
    assert np.allclose(log.voltage, np.interp(log.t, t, v))  # linear interpolation
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        prepare_log({"t": np.arange(100) * 1e-3, "voltage": np.zeros(100),
                     "force": np.zeros(100)})  # uniform: no warning


@pytest.mark.heavy
def test_cli_identify_writes_a_config_every_command_accepts(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--scenario", "step", "--controller", "open-loop", "--duration",
                 "0.3", "--csv", "step.csv"]) == 0
    assert main(["simulate", "--scenario", "sine", "--freq", "1", "--controller", "open-loop",
                 "--duration", "2", "--csv", "sine.csv"]) == 0
    # --out DIR: the config and the report in one folder
    assert main(["identify", "--step", "step.csv", "--sine", "sine.csv", "--out", "idn"]) == 0
    rig = ts.load_toml(tmp_path / "idn" / "rig.toml")
    assert rig.piezo.wn == pytest.approx(1113.0, rel=0.02)
    assert (tmp_path / "idn" / "identify.html").stat().st_size > 1000
    assert (tmp_path / "idn" / "figures" / "step_fit.png").stat().st_size > 1000
    # the earlier form: --out names the config file, --report the folder (the step alone:
    # only where the files go is checked here)
    assert main(["identify", "--step", "step.csv", "--out", "rig.toml", "--report",
                 "rep"]) == 0
    assert isinstance(ts.load_toml(tmp_path / "rig.toml"), ts.RigParams)
    assert (tmp_path / "rep" / "identify.html").stat().st_size > 1000
    capsys.readouterr()
    cfg = str(tmp_path / "idn" / "rig.toml")
    assert main(["simulate", "--config", cfg, "--scenario", "sine", "--freq", "10"]) == 0
    assert main(["export-c", "--config", cfg, "--out", "c"]) == 0
    capsys.readouterr()
    assert main(["params", "--config", cfg]) == 0
    assert ts.loads_toml(capsys.readouterr().out) == rig
    # (reproduce and compare read a config as simulate does; their runs are tested apart)
    assert main(["identify", "--step", "missing.csv", "--out", "x.toml"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing.csv" in err and "cannot read" in err


def test_cli_identify_smoke(tmp_path: Path) -> None:
    """The one real subprocess run of ``identify``."""
    log = tmp_path / "step.csv"
    res = ts.simulate(ts.RigParams(), ts.OpenLoop.from_rig(ts.RigParams()),
                      ts.references.Step(initial=1250.0, final=3500.0, t_step=0.05),
                      duration=0.3)
    log.write_text(csv_text(res.columns()))
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "identify", "--step", str(log),
                           "--out", str(tmp_path / "idn")], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert isinstance(ts.load_toml(tmp_path / "idn" / "rig.toml"), ts.RigParams)
    assert (tmp_path / "idn" / "identify.html").stat().st_size > 1000


def test_identify_keeps_the_users_config_and_its_comments(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 33, point 10: identify over a user's ``--config`` writes that file back with
    the identified keys updated in place -- the user's comments, their order and a value
    written with a unit (``"2.5 mm"``, a key identify does not touch) kept -- and it reads
    back as the rig :func:`twostage.ident.identify` returns on the same log and base (the
    API, not the writer, is the reference)."""
    from twostage.ident import identify

    monkeypatch.chdir(tmp_path)
    mine = ("# my bench, rig 7 (calibrated 2026-11-02)\n"
            "[sensor]\n"
            "noise_std = 5.0  # the load cell's datasheet\n"
            "\n"
            "[piezo]\n"
            "# from the stack's datasheet, before identification\n"
            "wn = 1000.0\n"
            "[load]\n"
            "gap = \"2.5 mm\"  # measured with feeler gauges\n")
    (tmp_path / "mine.toml").write_text(mine)
    base = ts.load_toml(tmp_path / "mine.toml")
    res = ts.simulate(ts.RigParams(), ts.OpenLoop.from_rig(ts.RigParams()),
                      Step(initial=1250.0, final=3500.0, t_step=0.05), duration=0.3)
    io.write_csv(tmp_path / "step.csv", res.columns())
    assert main(["identify", "-q", "--config", "mine.toml", "--step", "step.csv",
                 "--out", "idn"]) == 0
    text = (tmp_path / "idn" / "rig.toml").read_text()
    for line in ("# my bench, rig 7 (calibrated 2026-11-02)",
                 "# the load cell's datasheet",
                 "# from the stack's datasheet, before identification",
                 "gap = \"2.5 mm\"  # measured with feeler gauges"):
        assert line in text, line
    assert text.index("[sensor]") < text.index("[piezo]") < text.index("[load]")
    rig = ts.loads_toml(text)
    expected = identify(io.read_log("step.csv", {}), [], base=base).rig
    assert rig == expected and rig.piezo.wn != base.piezo.wn
    assert "twostage rig parameters." not in text  # the user's file, not the whole set
