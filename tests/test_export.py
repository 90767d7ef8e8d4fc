"""The exported C controller: deterministic, strict-clean, and equal to Python in lockstep."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage.control.mpc import NonFiniteInput
from twostage.control.predictive import PredictiveMPC
from twostage.export import export_c
from twostage.export.harness import CController, build_shared, compile_c, find_compiler
from twostage.sim.references import Sine, Step

needs_cc = pytest.mark.skipif(find_compiler() is None,
                              reason="no C compiler on this machine (cc, gcc or clang)")
FAST_LAM = 3e-5
RUNS = [(Step(initial=1250.0, final=3500.0, t_step=0.05), 0.5),
        (Sine(mean=3000.0, amplitude=1000.0, freq=10.0), 1.0),
        (Step(initial=1250.0, final=9000.0, t_step=0.05), 0.4)]  # saturated: 9 kN unreachable


def _export(tmp: Path, *, constrained: bool = False, float32: bool = False) -> Path:
    rig = ts.RigParams()
    files = export_c(rig, lam=FAST_LAM if constrained else None, constrained=constrained,
                     float32=float32)
    tmp.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (tmp / name).write_text(text)
    return tmp


def _python(constrained: bool):  # type: ignore[no-untyped-def]
    rig = ts.RigParams()
    return PredictiveMPC.from_rig(rig, lam=FAST_LAM) if constrained else ts.MPC.from_rig(rig)


class _Lockstep:
    """The Python controller drives the loop; the C one gets the same inputs each step."""

    def __init__(self, py, c) -> None:  # type: ignore[no-untyped-def]
        self.py, self.c, self.horizon = py, c, py.horizon
        self.worst, self.steps = 0.0, 0

    @property
    def disturbance(self):  # type: ignore[no-untyped-def]
        return None

    def reset(self) -> None:
        self.py.reset()
        self.c.reset()

    def step(self, x, r):  # type: ignore[no-untyped-def]
        u = self.py.step(x, r)
        uc = self.c.step(x, r)
        assert self.c.status in (0, 2)
        self.worst = max(self.worst, abs(u - uc))
        self.steps += 1
        return u


def test_export_is_deterministic_and_documents_its_api(tmp_path: Path) -> None:
    rig = ts.RigParams()
    for constrained in (False, True):
        a = export_c(rig, constrained=constrained)
        b = export_c(rig, constrained=constrained)
        assert a == b
        header = a["twostage_mpc.h"]
        for name in ("TSMPC_HORIZON 10", "TSMPC_NY 2", "TSMPC_SAMPLE_TIME_S 0.001"):
            assert f"#define {name}" in header
        assert "void tsmpc_init(tsmpc_state *s, double u_initial_V);" in header
        assert ("int tsmpc_step(tsmpc_state *s, const double *y_meas, const double *r_preview, "
                "double *u_out);") in header
        source = a["twostage_mpc.c"]
        assert re.findall(r"#include <([^>]+)>", source) == ["math.h"]  # nothing else
        assert "malloc" not in source
        # no mutable static data (the module is reentrant per state): only const tables
        assert not re.search(r"^static (?!const)[^()]*[;=]", source, re.M)
        assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", header + source)


@needs_cc
@pytest.mark.parametrize("constrained", [False, True])
def test_exported_code_matches_python_in_lockstep(tmp_path: Path, constrained: bool) -> None:
    lib = build_shared(_export(tmp_path, constrained=constrained))  # strict flags, -Werror
    rig = ts.RigParams()
    for ref, duration in RUNS:
        py = _python(constrained)
        lock = _Lockstep(py, CController(lib, rig.controller.horizon))
        ts.simulate(rig, lock, ref, duration=duration)
        # measured: at most 4e-11 V (the order of the sums differs); required: 1e-9 V
        assert lock.worst <= 1e-9, (ref.kind, lock.worst)
    if constrained:
        assert py.qp_solves > 100  # the saturated run kept the QP busy


@needs_cc
@pytest.mark.parametrize("constrained", [False, True])
def test_non_finite_input_keeps_the_last_voltage_and_the_state(tmp_path: Path,
                                                               constrained: bool) -> None:
    lib = build_shared(_export(tmp_path, constrained=constrained))
    c, py = CController(lib, 10), _python(constrained)
    r = [3000.0] * 10
    xs = [(1e-5 * k, 1e-3) for k in range(1, 6)]
    for x in xs[:3]:
        assert abs(c.step(x, r) - py.step(x, r)) < 1e-9
    last = c.step(xs[2], r)
    py.step(xs[2], r)
    for bad in ((math.nan, 0.0), (0.0, math.inf)):
        u = c.step(bad, r)
        assert c.status == 1 and u == last
        with pytest.raises(NonFiniteInput):
            py.step(bad, r)
    for x in xs[3:]:  # both carry on from the same memory
        assert abs(c.step(x, r) - py.step(x, r)) < 1e-9


@needs_cc
def test_float32_export_stays_within_its_documented_bound(tmp_path: Path) -> None:
    # float has 24-bit mantissas: measured at most 5.7e-3 V over the runs below, against
    # double Python; the documented bound (docs/export.md) is 0.02 V.
    lib = build_shared(_export(tmp_path, float32=True))
    rig = ts.RigParams()
    for ref, duration in RUNS:
        lock = _Lockstep(ts.MPC.from_rig(rig), CController(lib, 10))
        ts.simulate(rig, lock, ref, duration=duration)
        assert lock.worst <= 0.02, (ref.kind, lock.worst)
    with pytest.raises(ts.ParameterError, match="the embedded QP needs double"):
        export_c(rig, constrained=True, float32=True)


@needs_cc
@pytest.mark.parametrize("constrained", [False, True])
def test_replay_example_under_sanitizers(tmp_path: Path, constrained: bool) -> None:
    # The example main.c, built with -fsanitize=address,undefined, replays the inputs of a
    # closed-loop run (a saturated step); its voltages equal Python's to 1e-9 V and the
    # sanitizers report nothing.
    folder = _export(tmp_path, constrained=constrained)
    exe = compile_c([folder / "main.c", folder / "twostage_mpc.c"], folder / "replay",
                    flags=("-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"))
    rig = ts.RigParams()
    py = _python(constrained)
    inputs: list[tuple[tuple[float, float], list[float]]] = []

    class Record:
        horizon, disturbance = py.horizon, None

        def reset(self) -> None:
            py.reset()

        def step(self, x, r):  # type: ignore[no-untyped-def]
            inputs.append((tuple(x), list(r)))
            return py.step(x, r)

    res = ts.simulate(rig, Record(), Step(initial=1250.0, final=9000.0, t_step=0.05),
                      duration=0.3)
    rows = ["x_m,xdot_m_per_s," + ",".join(f"r{i + 1}_kN" for i in range(10))]
    rows += [",".join(f"{v:.17g}" for v in (*x, *(ri / 1e3 for ri in r))) for x, r in inputs]
    (folder / "inputs.csv").write_text("\n".join(rows) + "\n")
    proc = subprocess.run([str(exe), str(folder / "inputs.csv")], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    out = np.array([float(line.split(",")[0]) for line in proc.stdout.splitlines()[1:]])
    assert len(out) == len(res.voltage)
    assert np.max(np.abs(out - res.voltage)) <= 1e-9


def test_cli_export_c(tmp_path: Path) -> None:
    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "twostage.cli", "export-c", *args],
                              capture_output=True, text=True, timeout=120)

    proc = run("--out", str(tmp_path / "c"), "--lam", "0.0005", "--horizon", "12")
    assert proc.returncode == 0, proc.stderr
    header = (tmp_path / "c" / "twostage_mpc.h").read_text()
    assert "#define TSMPC_HORIZON 12" in header
    assert (tmp_path / "c" / "export.json").exists()
    bad = run("--out", str(tmp_path / "d"), "--constrained", "--float32")
    assert bad.returncode == 2 and "the embedded QP needs double" in bad.stderr
