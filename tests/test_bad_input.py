"""Bad input, item by item (the bad-input issue's list): each a clear error naming what is
wrong, never a traceback, never a silently wrong result."""

from __future__ import annotations

import contextlib
import html
import math
from pathlib import Path

import pytest

import twostage as ts
from twostage.cli import main


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    code = main(list(args))
    err = capsys.readouterr().err
    return code, err


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twostage: error: "), err
    return lines[0]


# --- 8. in-range values that crashed ---------------------------------------------------
@pytest.mark.parametrize("section, key, value, text", [
    ("piezo", "wn", "1e-300", "piezo.wn = 1e-300 is out of range: accepted [1, 1e+06] rad/s"),
    ("piezo", "u_max", "1e-300", "piezo.u_max = 1e-300 is out of range: accepted [1, 10000] V"),
])
def test_no_accepted_range_includes_a_value_that_cannot_work(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], section: str, key: str, value: str,
        text: str) -> None:
    cfg = tmp_path / "rig.toml"
    cfg.write_text(f"[{section}]\n{key} = {value}\n")
    for command in (["simulate"], ["simulate", "--scenario", "engage", "--target-force-kN", "3"],
                    ["export-c", "--out", str(tmp_path / "c")]):
        code, err = _cli(capsys, *command, "--config", str(cfg))
        assert code == 2 and text in _one_line(err)


def test_design_refuses_infinite_limits_and_a_degenerate_model() -> None:
    from twostage.control.law import design_mpc
    from twostage.linear import ForceModel

    model = ForceModel.from_rig(ts.RigParams())
    with pytest.raises(ts.ParameterError, match="u_min = -inf is out of range"):
        design_mpc(model, horizon=10, lam=5e-4, u_min=-math.inf, u_max=math.inf)
    import dataclasses

    import numpy as np

    broken = dataclasses.replace(model, B=np.array([np.inf, 0.0]))
    with np.errstate(invalid="ignore"), \
            pytest.raises(ts.ParameterError, match="the MPC design is degenerate"):
        design_mpc(broken, horizon=10, lam=5e-4, u_min=-200.0, u_max=1000.0)


def test_an_engagement_shorter_than_two_samples_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "rig.toml"
    cfg.write_text("[controller]\ndt = 1.0\n")
    code, err = _cli(capsys, "simulate", "--scenario", "engage", "--target-force-kN", "3",
                     "--duration", "0.05", "--config", str(cfg))
    assert code == 2 and "--duration = 0.05 is out of range: accepted [2, 2e+06] s" in err


# --- 7. bytes and numbers that broke the readers ----------------------------------------
NOT_UTF8 = b"[controller]\nlam = 0.001\n# caf\xe9\n"


@pytest.mark.parametrize("name, content, command, text", [
    ("rig.toml", NOT_UTF8, ["simulate", "--config", "{f}"], "line 3: not UTF-8 text (byte 0xe9"),
    ("rig.toml", b"[piezo]\nwn = " + b"9" * 400 + b"\n", ["simulate", "--config", "{f}"],
     "piezo.wn = a 400-digit integer is out of range"),
    ("rig.toml", b"x = " + b"[" * 3000 + b"]" * 3000 + b"\n", ["params", "--config", "{f}"],
     "nested too deeply"),
    ("spec.toml", b"[parameters]\n\"piezo.wn\" = { values = [" + b"9" * 400 + b"] }\n",
     ["sweep", "{f}", "--out", "{d}/o"], "expected a finite number"),
    ("spec.toml", b"[sweep]\nname = \"caf\xe9\"\n", ["sweep", "{f}", "--out", "{d}/o"],
     "line 2: not UTF-8 text"),
    ("spec.toml", b"a = " + b"{b = " * 2000 + b"1" + b"}" * 2000 + b"\n",
     ["sweep", "{f}", "--out", "{d}/o"], "nested too deeply"),
    ("log.csv", b"t_s,voltage_V,force_N\n0,0,1250\n0.001,\xff,1250\n",
     ["identify", "--step", "{f}", "--out", "{d}/o"], "not UTF-8 text"),
    ("ref.csv", b"t_s,reference_kN\n0,1.25\n1,\xff\n",
     ["simulate", "--scenario", "csv", "--reference", "{f}"], "not UTF-8 text"),
    ("ref.csv", b"t_s,reference_kN\n0,1.25\n1," + b"9" * 400 + b"\n",
     ["simulate", "--scenario", "csv", "--reference", "{f}"], "NaN or infinite value"),
])
def test_files_that_broke_the_readers_give_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, content: bytes,
        command: list[str], text: str) -> None:
    f = tmp_path / name
    f.write_bytes(content)
    args = [a.format(f=f, d=tmp_path) for a in command]
    code, err = _cli(capsys, *args)
    assert code == 2 and text in _one_line(err), err


def test_a_log_longer_than_the_limit_is_refused_while_streaming(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    from twostage import textfiles

    monkeypatch.setattr(textfiles, "MAX_CSV_ROWS", 100)  # the limit, scaled down
    f = tmp_path / "ref.csv"
    f.write_text("t_s,reference_kN\n" + "".join(f"{k * 1e-3},2\n" for k in range(150)))
    code, err = _cli(capsys, "simulate", "--scenario", "csv", "--reference", str(f))
    assert code == 2 and "more than 100 rows: accepted up to 100" in _one_line(err)


# --- 6. sizes that cannot fit; 10. silently accepted nonsense ---------------------------
@pytest.mark.parametrize("args, text", [
    (["--duration", "1e6"], "--duration = 1000000.0 is out of range: accepted [0.002, 2000] s "
                            "(1e+09 samples at dt = 0.001 s, about 250 GB"),
    (["--scenario", "square", "--freq", "1e9"], "--freq = 1000000000.0 is out of range: "
                                               "accepted (0, 500] Hz (the Nyquist frequency"),
    (["--scenario", "sine", "--freq", "1e-9"], "its default duration (a few periods) is 3e+09 s"),
    (["--scenario", "sine", "--freq", "600"], "accepted (0, 500] Hz (the Nyquist frequency"),
    (["--scenario", "square", "--low-kN", "4", "--high-kN", "2"],
     "square low = 4000 N is not below high = 2000 N"),
    (["--final-kN", "-1"], "the reference is -1000 N at t = 0.05 s: a clamp force is in "
                           "[0, 1e+06] N"),
    (["--final-kN", "1e300"], "the reference is 1e+303 N"),
    (["--t-step", "0.6"], "--t-step = 0.6 is out of range: accepted [0, 0.5) s (the run is "
                          "0.5 s long: the step would never happen)"),
    (["--scenario", "ramp", "--t-step", "1", "--duration", "0.5"], "the ramp would never happen"),
    (["--duration", "0.05"], "--t-step-s = 0.05 (its default) is out of range: accepted "
                             "[0, 0.05) s"),  # the option the user did not give, named
    (["--horizon", "100000"], "--horizon = 100000 is out of range: accepted [1, 500] "
                              "(controller.horizon)"),
])
def test_requests_that_cannot_fit_or_mean_nothing_are_refused(
        capsys: pytest.CaptureFixture[str], args: list[str], text: str) -> None:
    code, err = _cli(capsys, "simulate", *args)
    assert code == 2 and text in _one_line(err), err


def test_the_library_refuses_too_long_runs_and_too_long_horizons() -> None:
    rig = ts.RigParams()
    with pytest.raises(ts.ParameterError, match=r"horizon = 1000000 is out of range"):
        ts.MPC.from_rig(rig, horizon=10**6)
    with pytest.raises(ts.ScenarioError, match=r"duration = 10000000.0 is out of range.*about"):
        ts.simulate(rig, ts.MPC.from_rig(rig), ts.references.Sine(mean=3e3, amplitude=1e3,
                                                                  freq=1.0), duration=1e7)
    with pytest.raises(ts.ScenarioError, match=r"max_duration = 10000000.0 is out of range"):
        ts.simulate_engagement(rig, 4000.0, max_duration=1e7)


def test_a_tuner_horizon_beyond_the_limit_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _cli(capsys, "tune", "--settling-ms", "30", "--overshoot-pct", "2",
                     "--horizons", "100000")
    assert code == 2 and "--horizons = 100000 is out of range: accepted integers in [1, 500]" \
        in _one_line(err)


def test_summaries_are_valid_json(capsys: pytest.CaptureFixture[str]) -> None:
    """A metric that is infinite or NaN prints as null, never as Infinity."""
    import json

    assert main(["simulate", "--controller", "open-loop", "--duration", "0.1", "--t-step",
                 "0.01", "--final-kN", "1.25"]) == 0  # a zero-size step: overshoot undefined
    json.loads(capsys.readouterr().out)


# --- 9. sweep validation; 6. sweep sizes; 14. distributed ------------------------------
def _spec(parameters: dict, **sections: dict) -> dict:  # type: ignore[type-arg]
    spec = {"sweep": {"name": "v", "sampling": "grid", "engine": "single"},
            "parameters": parameters, "scenario": {"kind": "step", "duration": 0.08}}
    spec.update(sections)
    return spec


@pytest.mark.heavy
def test_invalid_combinations_are_fault_rows_and_the_sweep_finishes(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    from twostage.sweep.run import run_sweep
    from twostage.sweep.spec import parse_spec

    spec = parse_spec(_spec({"supervisor.force_min": {"values": [-1000.0, 20000.0]},
                             "supervisor.force_max": {"values": [15000.0, 30000.0]}}))
    table = pq.read_table(run_sweep(spec, tmp_path, progress=False)).to_pylist()
    bad = [r for r in table if r["fault"]]
    assert len(table) == 4 and len(bad) == 1  # (20000, 15000): force_min above force_max
    assert "force_min = 20000.0 must be below" in bad[0]["fault"]
    assert bad[0]["stable"] is False and bad[0]["meets_spec"] is False
    assert run_sweep(spec, tmp_path, progress=False).exists()  # a resume: nothing to redo


def test_axes_are_checked_together_not_against_each_others_default() -> None:
    from twostage.sweep.spec import parse_spec

    # each force_min is valid with some force_max, though not with the default 15 kN
    parse_spec(_spec({"supervisor.force_min": {"values": [-1000.0, 20000.0]},
                      "supervisor.force_max": {"values": [30000.0, 40000.0]}}))
    with pytest.raises(ts.ParameterError, match="no combination of the swept values is a "
                                                 "valid rig"):
        parse_spec(_spec({"supervisor.force_min": {"values": [20000.0, 25000.0]},
                          "supervisor.force_max": {"values": [15000.0, 18000.0]}}))


@pytest.mark.parametrize("parameters, sweep, text", [
    ({"controller.horizon": {"values": [1.5, 2.5]}}, {}, "controller.horizon takes integers"),
    ({"controller.horizon": {"low": 2.5, "high": 8.0}}, {"sampling": "random"},
     "controller.horizon takes integers"),
    ({"simulation.seed": {"values": [1.0, 2.0]}}, {}, "the noise seed is set per scenario"),
    ({"piezo.wn": {"low": 900.0, "high": 1000.0}}, {"sampling": "random",
                                                   "samples": 1_000_000_000},
     "samples = 1000000000: expected an integer in [1, 1000000]"),
    ({"piezo.wn": {"low": 900.0, "high": 1000.0, "points": 10**10},
      "piezo.zeta": {"low": 0.5, "high": 0.9, "points": 10**10}}, {}, "'piezo.wn'.points = "
                                                                       "10000000000"),
    ({"piezo.wn": {"low": 900.0, "high": 1000.0, "points": 1000},
      "piezo.zeta": {"low": 0.5, "high": 0.9, "points": 1001}}, {},
     "the sweep has 1e+06 scenarios"),
])
def test_sweep_specifications_that_cannot_mean_what_they_say_are_refused(
        parameters: dict, sweep: dict, text: str) -> None:  # type: ignore[type-arg]
    import time

    from twostage.sweep.spec import parse_spec

    spec = _spec(parameters, sweep={"name": "v", "sampling": "grid", **sweep})
    t0 = time.perf_counter()
    with pytest.raises(ts.ParameterError, match=re_escape(text)):
        parse_spec(spec)
    assert time.perf_counter() - t0 < 5.0  # refused before anything is made


def re_escape(text: str) -> str:
    import re

    return re.escape(text)


def test_integer_parameters_are_recorded_as_run() -> None:
    from twostage.sweep.run import rigs
    from twostage.sweep.spec import parse_spec, scenarios

    spec = parse_spec(_spec({"controller.horizon": {"low": 2.0, "high": 9.0}},
                            sweep={"name": "v", "sampling": "random", "samples": 20}))
    for sc in scenarios(spec):
        assert float(sc.values["controller.horizon"]).is_integer()
        assert rigs(spec, sc)[0].controller.horizon == sc.values["controller.horizon"]


def test_a_sweep_above_the_nyquist_frequency_is_refused() -> None:
    from twostage.sweep.spec import parse_spec

    with pytest.raises(ts.ParameterError, match=r"\[scenario\]: freq = 600.0 is out of range"):
        parse_spec(_spec({"piezo.wn": {"values": [1000.0]}},
                         scenario={"kind": "sine", "freq": 600.0, "duration": 0.1}))


def test_a_scheduler_that_is_no_address_or_does_not_answer(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    from twostage.runner import engine as run

    monkeypatch.setattr(run, "SCHEDULER_TIMEOUT", 1.0)
    spec = tmp_path / "s.toml"
    spec.write_text('[parameters]\n"piezo.wn" = { values = [1000.0] }\n'
                    '[scenario]\nkind = "step"\nduration = 0.08\n')
    for address, text in (("not-an-address", "not a scheduler address"),
                          ("tcp://127.0.0.1:9", "no Dask scheduler answered within 1 s")):
        code, err = _cli(capsys, "sweep", str(spec), "--out", str(tmp_path / "o"),
                         "--scheduler", address)
        assert code == 2 and text in _one_line(err), err


def test_a_server_that_is_not_a_dask_scheduler(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """Something that answers in another protocol (here: a server that sends 8 bytes of 0xff,
    which Dask reads as a frame length of 1.8e19 bytes, a MemoryError deep in Dask)."""
    import socket
    import threading

    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]

    def answer() -> None:
        with contextlib.suppress(OSError):
            while True:
                conn, _ = server.accept()
                conn.sendall(b"\xff" * 64)
                conn.close()

    threading.Thread(target=answer, daemon=True).start()
    spec = tmp_path / "s.toml"
    spec.write_text('[parameters]\n"piezo.wn" = { values = [1000.0] }\n'
                    '[scenario]\nkind = "step"\nduration = 0.08\n')
    try:
        code, err = _cli(capsys, "sweep", str(spec), "--out", str(tmp_path / "o"),
                         "--scheduler", f"tcp://127.0.0.1:{port}")
    finally:
        server.close()
    assert code == 2 and "is not a Dask scheduler" in _one_line(err), err


# --- 11. controllers and the API --------------------------------------------------------
def _controllers() -> list[str]:
    from twostage.control.catalog import NAMES

    return [n for n in NAMES if n != "mpc-inverse-pi"] + ["mpc-inverse-pi"]


@pytest.fixture(scope="module")
def pi_model():  # type: ignore[no-untyped-def]
    from twostage.experiments.compare import pi_model_from_bench

    return pi_model_from_bench(ts.RigParams())


@pytest.mark.parametrize("name", _controllers())
def test_every_controller_refuses_malformed_steps_with_its_own_errors(name: str,
                                                                      pi_model) -> None:  # type: ignore[no-untyped-def]
    import numpy as np

    from twostage.control.catalog import make_controller
    from twostage.control.inputs import NonFiniteInput

    rig = ts.RigParams()
    ctl = make_controller(name, rig, pi_model=pi_model)
    n = ctl.horizon
    good = [2000.0] * n
    bad_states = [None, "ab", (1.0,), (1.0, 2.0, 3.0), np.ones((2, 1)), ["a", "b"], 3.0]
    bad_previews = [None, "x" * n, [2000.0] * (n + 1), [[2000.0]] * n, [None] * n]
    for x in bad_states:
        with pytest.raises(ts.ParameterError):
            ctl.step(x, good)
    for r in bad_previews:
        with pytest.raises(ts.ParameterError):
            ctl.step((0.0, 0.0), r)
    # a rejected non-finite step leaves the memory as it was: the next steps equal a fresh
    # controller's on the same valid inputs
    fresh = make_controller(name, rig, pi_model=pi_model)
    xs = [(1e-5 * k, 1e-3) for k in range(1, 6)]
    ctl.reset()
    for k, x in enumerate(xs):
        if k == 2:
            # NaN, infinity, and finite values so large that the law's sums overflow (1e308
            # left a NaN in the memory of the predictive MPCs, MPSMC and PID)
            for bad in ((math.nan, 0.0), (0.0, math.inf), (1e308, -1e308), (1e13, 0.0)):
                with pytest.raises(NonFiniteInput):
                    ctl.step(bad, good)
            for preview in ([math.nan] * n, [1e308] * n, [1e300, -1e300] + good[2:]):
                with pytest.raises(NonFiniteInput):
                    ctl.step(x, preview[:n])
        assert ctl.step(x, good) == pytest.approx(fresh.step(x, good), abs=1e-12)


@pytest.mark.parametrize("call, text", [
    (lambda: ts.simulate(ts.RigParams(), ts.MPC.from_rig(ts.RigParams()),
                         ts.references.Step(initial=1250.0, final=3000.0, t_step=0.01),
                         duration=0.05, seed=-1), "seed = -1 is out of range"),
    (lambda: _pid(dt=0.0), "dt = 0.0 is out of range: accepted (0, inf) s"),
    (lambda: _pid(u_min=100.0, u_max=-100.0), "u_min = 100.0 must be below u_max = -100.0"),
    (lambda: ts.OpenLoop(force_per_volt=0.0, preload=1250.0, u_min=-200.0, u_max=1000.0),
     "force_per_volt = 0.0 is out of range"),
    (lambda: ts.RigParams(piezo=None), "RigParams(piezo=None): expected a PiezoParams"),
])
def test_api_arguments_get_the_packages_errors_naming_them(call, text: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ts.TwostageError, match=re_escape(text)):
        call()


def _pid(**changes: float):  # type: ignore[no-untyped-def]
    from twostage.control.pid import PID

    args = dict(kp=0.7, ti=0.032, td=0.0, tf=0.001, dt=0.001, force_per_volt=3.1,
                preload=1250.0, force_per_displacement=2.9e7, u_min=-200.0, u_max=1000.0)
    args.update(changes)
    return PID(**args)


# --- 5. identify: logs it cannot fit ------------------------------------------------------
def _logs(tmp_path: Path) -> dict[str, Path]:
    import numpy as np

    from twostage.io import csv_text

    rig = ts.RigParams()
    rng = np.random.default_rng(0)

    def sim(ref, duration, r=rig):  # type: ignore[no-untyped-def]
        res = ts.simulate(r, ts.OpenLoop.from_rig(r), ref, duration=duration)
        return res.t, res.voltage_applied, res.force_measured

    t, v, f = sim(ts.references.Step(initial=1250.0, final=3500.0, t_step=0.05), 0.3)
    logs = {"step": (t, v, f), "noise": (t, v, 1250.0 + 5.0 * rng.standard_normal(len(t)))}
    y, first = 0.0, np.empty(len(t))  # a first-order system with a 5-sample dead time
    for k in range(len(t)):
        y += 0.1 * (3.144 * v[max(k - 5, 0)] - y)
        first[k] = 1250.0 + y + 5.0 * rng.standard_normal()
    logs["first_order"] = (t, v, first)
    logs["sine"] = sim(ts.references.Sine(mean=3000.0, amplitude=1000.0, freq=1.0), 2.0)
    ideal = rig.replace_dotted({"amplifier.enabled": False, "hysteresis.model": "none"})
    logs["ideal"] = sim(ts.references.Step(initial=1250.0, final=3500.0, t_step=0.05), 0.3,
                        ideal)
    paths = {}
    for name, (tt, vv, ff) in logs.items():
        paths[name] = tmp_path / f"{name}.csv"
        paths[name].write_text(csv_text({"t_s": tt, "voltage_V": vv, "force_N": ff}))
    return paths


@pytest.mark.parametrize("step, sine, code_wanted, text", [
    ("noise", None, 2, "the force does not follow the voltage"),
    ("sine", None, 2, "eq. (8) does not describe this log: 89"),
    # a first order with five samples of dead time: refused (issue 29; it was a warning)
    ("first_order", None, 2, "eq. (8) does not describe this log: the residual RMS"),
    ("step", None, 0, "With a step alone, hysteresis along the amplifier's slew ramp"),
])
def test_identify_refuses_logs_it_cannot_fit_and_warns_of_what_it_may_miss(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], step: str, sine: str | None,
        code_wanted: int, text: str) -> None:
    logs = _logs(tmp_path)
    out = tmp_path / "idn"
    args = ["identify", "--step", str(logs[step]), "--out", str(out)]
    code, err = _cli(capsys, *args, *(["--sine", str(logs[sine])] if sine else []))
    assert code == code_wanted and text in err, err
    assert (out / "rig.toml").exists() == (code == 0)  # a refused log writes no config
    if code == 0:
        assert text in html.unescape((out / "identify.html").read_text())  # an escaped page


def test_a_step_through_an_ideal_amplifier_identifies_wn_exactly(tmp_path: Path) -> None:
    """The input path of an amplifier that jumps is a jump (it was a one-sample ramp, which
    biased wn 2.6x): wn and zeta within 0.5 % (a few standard errors of the 5 N noise), and
    no slew limit in the identified rig."""
    from twostage import io
    from twostage.ident import identify

    idn = identify(io.read_log(_logs(tmp_path)["ideal"]), base=ts.RigParams())
    assert idn.linear.wn == pytest.approx(1113.0, rel=5e-3)
    assert idn.linear.zeta == pytest.approx(0.75, rel=5e-3)
    assert idn.rig.amplifier.enabled is False and not idn.warnings
