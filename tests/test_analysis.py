"""The MPC as a linear controller (issue 17, part 2).

Independent references: the MPC's own step (a different code path, generated Python);
the simulator's closed loop on the linear plant and on the hysteretic plant without
hysteresis; python-control's ``margin``, ``stability_margins`` and ``feedback``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage.analysis import analyze, response
from twostage.control import MPC
from twostage.linear import ForceModel
from twostage.sim import simulate
from twostage.sim.references import Step

PURE = {"sensor.noise_std": 0.0, "amplifier.enabled": False, "hysteresis.model": "none"}


def test_the_linear_law_steps_as_the_mpc() -> None:
    """From rest, random states and previews that never saturate: the state-space law and
    MPC.step give the same voltage (1e-9 V: rounding of two computations)."""
    rig = ts.RigParams()
    mpc = MPC.from_rig(rig)
    mpc.reset()
    law = mpc.linear_law("state")
    rng = np.random.default_rng(5)
    xi = np.zeros(3)
    pre = rig.load.preload
    for k in range(200):  # from rest: the first state is zero (the MPC's first step has
        # no X_(k-1) and takes d = 0, which agrees with the law's zero state only there)
        x = rng.normal(0.0, 2e-6, 2) * [1.0, 300.0] if k else np.zeros(2)
        r = pre + rng.uniform(-50.0, 50.0, mpc.horizon)
        u = mpc.step(tuple(x), list(r))
        inp = np.concatenate([x, r - pre])
        v = float((law.C @ xi + law.D @ inp)[0])
        xi = law.A @ xi + law.B @ inp
        assert -200.0 < u < 1000.0
        assert v == pytest.approx(u, abs=1e-9)


@pytest.mark.parametrize(("plant", "measurement"), [("linear", "state"),
                                                    ("hysteretic", "force")])
def test_the_lti_closed_loop_equals_the_simulated_run(plant: str, measurement: str) -> None:
    """The done-when: the plant of eq. (9)-(10) closed by linear_law() equals
    ``twostage.simulate`` to 1e-9 V -- on the exact linear plant (whose simulator measures
    the true state) and on the hysteretic plant without hysteresis, slew limit and noise
    (whose simulator estimates the state from the load cell by the backward difference)."""
    rig = ts.RigParams().replace_dotted({"simulation.plant": plant, **PURE})
    pre = rig.load.preload
    ref = Step(initial=pre, final=pre + 300.0, t_step=0.02)
    res = simulate(rig, MPC.from_rig(rig), ref, duration=0.1)
    law = MPC.from_rig(rig).linear_law(measurement)
    m = ForceModel.from_rig(rig)
    N, dt, n = rig.controller.horizon, rig.controller.dt, len(res.t)
    r = ref(np.arange(n + N) * dt) - pre
    x, xi, volts = np.zeros(2), np.zeros(3), []
    for k in range(n):
        meas = [float(m.C @ x) * 1e3] if measurement == "force" else list(x)
        inp = np.concatenate([meas, r[k + 1:k + 1 + N]])
        u = float((law.C @ xi + law.D @ inp)[0])
        xi = law.A @ xi + law.B @ inp
        volts.append(u)
        x = m.A @ x + m.B * u
    np.testing.assert_allclose(volts, res.voltage, rtol=0, atol=1e-9)


def test_margins_poles_and_peaks_against_python_control() -> None:
    """The done-when: the margins equal python-control's on the loop built from
    linear_law(). The gain margin and its crossover to 1e-6; the phase margin to 0.05 deg
    and its crossover to 0.5 %: python-control's discrete root finding lands where |L| =
    1.002 by its own evaluation, ours where |L| = 1 to 1e-9 (checked with its evaluation
    too). The closed-loop poles equal control.feedback's to 1e-9, the sensitivity peak its
    stability margin's inverse to 1e-3 (our grid's resolution)."""
    control = pytest.importorskip("control")
    a = analyze(ts.RigParams())
    P = control.ss(*a.plant, a.dt)
    K = control.ss(*a.controller, a.dt)
    L = -K * P
    gm, pm, wcg, wcp = control.margin(L)
    assert a.gain_margin == pytest.approx(gm, rel=1e-6)
    assert a.phase_crossover_rad_s == pytest.approx(wcg, rel=1e-6)
    assert a.phase_margin_deg == pytest.approx(pm, abs=0.05)
    assert a.gain_crossover_rad_s == pytest.approx(wcp, rel=5e-3)
    assert abs(L(np.exp(1j * a.gain_crossover_rad_s * a.dt))) == pytest.approx(1.0, abs=1e-9)
    poles = control.poles(control.feedback(P, -K))
    key = lambda p: (round(abs(p), 9), round(np.angle(p), 9))  # noqa: E731
    np.testing.assert_allclose(sorted(a.closed_loop_poles, key=key), sorted(poles, key=key),
                               atol=1e-9)
    sm = control.stability_margins(L)[2]
    assert a.sensitivity_peak == pytest.approx(1.0 / sm, rel=1e-3)
    assert a.stable and a.gain_margin > 1.0 and a.phase_margin_deg > 0.0
    # the frequency response agrees with python-control's evaluation at a few frequencies
    for w in (1.0, 100.0, 2000.0):
        ours = -response(*a.controller, [w], a.dt)[0] * response(*a.plant, [w], a.dt)[0]
        assert ours == pytest.approx(complex(L(np.exp(1j * w * a.dt))), rel=1e-12)


def test_a_smaller_lambda_is_faster_with_less_margin() -> None:
    """lambda 2.5e-4 against 1e-3 (Fig. 10's): the higher crossover and the smaller phase
    margin with the smaller lambda -- the trade the paper describes."""
    fast, slow = analyze(ts.RigParams(), lam=2.5e-4), analyze(ts.RigParams(), lam=1e-3)
    assert fast.gain_crossover_rad_s > slow.gain_crossover_rad_s
    assert fast.gain_margin < slow.gain_margin


def test_bad_measurement_name() -> None:
    with pytest.raises(ts.ParameterError, match="measurement = 'voltage'"):
        MPC.from_rig(ts.RigParams()).linear_law("voltage")


@pytest.mark.heavy
def test_analyze_command_writes_its_files(tmp_path: Path) -> None:
    """The command's subprocess smoke test: analysis.json (the margins), analysis.csv,
    bode.png and nyquist.png."""
    out = tmp_path / "an"
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "analyze", "--lam", "5e-4",
                           "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((out / "analysis.json").read_text())
    assert data["stable"] and data["gain_margin"] > 1 and data["lam"] == 5e-4
    assert (out / "analysis.csv").read_text().startswith("freq_rad_s,freq_hz,loop_mag")
    for name in ("bode.png", "nyquist.png"):
        assert (out / name).stat().st_size > 1000


@pytest.mark.parametrize("preset", [None, pytest.param("brake", marks=pytest.mark.heavy)])
def test_the_naive_python_control_margin_is_the_margin_analyze_prints(
        preset: str | None, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 33's done-when, doing exactly what a python-control user does: P from
    ``to_control()``, K from ``linear_law()`` (its feedback part, in python-control's form,
    or converted from scipy's by its matrices), then ``control.margin(-K * P)``. Both carry
    the force in N, so the margins are those ``twostage analyze`` prints (its JSON on
    stdout): gain margin and its crossover to 1e-6, the phase margin to 0.05 deg (the
    root-finding difference the test above states). Before, ``to_control()`` gave kN and the
    naive gain margin was 18095 instead of 18.1."""
    control = pytest.importorskip("control")
    from twostage.cli import main
    from twostage.presets import rig_from_preset

    rig = rig_from_preset(preset)
    P = ts.ForceModel.from_rig(rig).to_control()
    mpc = MPC.from_rig(rig)
    K = mpc.linear_law(preview=False, library="control")
    scipy_law = mpc.linear_law(preview=False)
    K2 = control.ss(scipy_law.A, scipy_law.B, scipy_law.C, scipy_law.D, scipy_law.dt)
    assert P.output_labels == ["force_N"] and K.input_labels == ["force_N"]
    assert K.output_labels == ["voltage_V"] and P.input_labels == ["voltage_V"]
    args = ["analyze", "--out", str(tmp_path)] + ([] if preset is None else ["--preset", preset])
    assert main(args) == 0
    printed = json.loads(capsys.readouterr().out)["metrics"]
    for k in (K, K2):
        gm, pm, wcg, wcp = control.margin(-k * P)
        assert gm == pytest.approx(printed["gain_margin"], rel=1e-6)
        assert wcg == pytest.approx(printed["phase_crossover_rad_s"], rel=1e-6)
        assert pm == pytest.approx(printed["phase_margin_deg"], abs=0.05)
    # the preview's inputs are named with their unit too
    full = mpc.linear_law(library="control")
    assert full.input_labels == ["force_N"] + [f"r{i}_N" for i in range(1, mpc.horizon + 1)]


def test_the_docs_python_control_snippet_runs_as_written(
        capsys: pytest.CaptureFixture[str]) -> None:
    """docs/analysis.md's snippet, as a user copies it: it prints python-control's margin
    tuple, whose gain and phase margins are the ones its comment quotes (18.1, 86.8 deg)
    and analyze's."""
    import re

    pytest.importorskip("control")
    text = (Path(__file__).resolve().parents[1] / "docs" / "analysis.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S)
    assert code is not None
    exec(compile(code.group(1), "docs/analysis.md", "exec"), {})  # noqa: S102
    printed = re.findall(r"float64\(([^)]+)\)|([-+]?\d[\d.e+-]*)", capsys.readouterr().out)
    gm, pm = (float(a or b) for a, b in printed[:2])
    a = analyze(ts.RigParams())
    assert gm == pytest.approx(a.gain_margin, rel=1e-6) and round(gm, 1) == 18.1
    assert pm == pytest.approx(a.phase_margin_deg, abs=0.05) and round(pm, 1) == 86.8
