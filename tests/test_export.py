"""The exported C controller: real C files plus a generated data header, strict-clean,
sanitizer-clean and equal to Python in lockstep at every horizon it accepts."""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage.cli import main
from twostage.control.law import ControlLaw
from twostage.control.mpc import NonFiniteInput
from twostage.control.predictive import PredictiveMPC
from twostage.export import export_c
from twostage.export.c import DATA_FILE, MAX_CONSTRAINED_HORIZON, STATIC_FILES, static_source
from twostage.export.harness import CController, build_shared, compile_c, find_compiler
from twostage.params import ControllerParams
from twostage.sim.references import Reference, Sine, Step

needs_cc = pytest.mark.skipif(find_compiler() is None,
                              reason="no C compiler on this machine (cc, gcc or clang)")
FAST_LAM = 3e-5
#: The required agreement of C and Python [V] (the export issue); measured: at most 6e-11.
LOCKSTEP_V = 1e-9
#: The largest horizon the configuration accepts, read from its own metadata.
MAX_CONFIG_HORIZON = int(next(f for f in dataclasses.fields(ControllerParams)
                              if f.name == "horizon").metadata["hi"])
HORIZONS = {False: (1, 2, 10, 40, 100, MAX_CONFIG_HORIZON),
            True: (1, 2, 10, 40, 100, MAX_CONSTRAINED_HORIZON)}
CASES = sorted({(c, n) for c, ns in HORIZONS.items() for n in ns})
SATURATED = Step(initial=1250.0, final=9000.0, t_step=0.05)  # 9 kN is unreachable
RUNS = [(Step(initial=1250.0, final=3500.0, t_step=0.05), 0.5),
        (Sine(mean=3000.0, amplitude=1000.0, freq=10.0), 1.0),
        (SATURATED, 0.4)]
#: Shorter runs for the horizon matrix: saturation is active in the first, so the QP runs.
SHORT_RUNS = [(SATURATED, 0.2), (Sine(mean=3000.0, amplitude=1000.0, freq=10.0), 0.15)]
SANITIZE = ("-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all")


def _rig(horizon: int = 10) -> ts.RigParams:
    return ts.RigParams().replace_dotted({"controller.horizon": horizon})


def _export(tmp: Path, *, constrained: bool = False, float32: bool = False,
            horizon: int = 10) -> Path:
    files = export_c(_rig(horizon), lam=FAST_LAM if constrained else None,
                     constrained=constrained, float32=float32)
    tmp.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (tmp / name).write_text(text)
    return tmp


def _python(constrained: bool, horizon: int = 10):  # type: ignore[no-untyped-def]
    rig = _rig(horizon)
    return PredictiveMPC.from_rig(rig, lam=FAST_LAM) if constrained else ts.MPC.from_rig(rig)


class _Lockstep:
    """The Python controller drives the loop; the C one gets the same inputs each step."""

    measurement = "state"  # the built-in interface: X_k in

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


def _record(py, ref: Reference, duration: float, horizon: int  # type: ignore[no-untyped-def]
            ) -> tuple[list[tuple[tuple[float, float], list[float]]], np.ndarray]:
    """The inputs a closed-loop run on the rig gives ``py``, and its voltages."""
    inputs: list[tuple[tuple[float, float], list[float]]] = []

    class Record:
        disturbance = None
        measurement = "state"  # the built-in interface: X_k in

        def __init__(self) -> None:
            self.horizon = horizon

        def reset(self) -> None:
            py.reset()

        def step(self, x, r):  # type: ignore[no-untyped-def]
            inputs.append((tuple(x), list(r)))
            return py.step(x, r)

    res = ts.simulate(_rig(horizon), Record(), ref, duration=duration)
    return inputs, res.voltage


def _replay(exe: Path, folder: Path, inputs: list[tuple[tuple[float, float], list[float]]],
            horizon: int) -> np.ndarray:
    """Run the example ``main.c`` over ``inputs`` (references in kN); its voltages."""
    rows = ["x_m,xdot_m_per_s," + ",".join(f"r{i + 1}_kN" for i in range(horizon))]
    rows += [",".join(f"{v:.17g}" for v in (*x, *(ri / 1e3 for ri in r))) for x, r in inputs]
    (folder / "inputs.csv").write_text("\n".join(rows) + "\n")
    proc = subprocess.run([str(exe), str(folder / "inputs.csv")], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    return np.array([float(line.split(",")[0]) for line in proc.stdout.splitlines()[1:]])


def _table(header: str, name: str) -> np.ndarray:
    """The numbers of one ``static const`` table (or scalar) of the data header."""
    match = re.search(rf"static const tsmpc_real {name}(?:\[[^=]*\])? = ([^;]*);", header)
    assert match, name
    return np.array([float(v) for v in re.findall(r"[-+0-9.eE]+(?:inf)?", match.group(1))])


def test_export_is_deterministic_and_documents_its_api() -> None:
    rig = ts.RigParams()
    for constrained in (False, True):
        a = export_c(rig, constrained=constrained)
        b = export_c(rig, constrained=constrained)
        assert a == b
        assert set(a) == {*STATIC_FILES, DATA_FILE}
        data, header, source = a[DATA_FILE], a["twostage_mpc.h"], a["twostage_mpc.c"]
        for name in ("TSMPC_HORIZON 10", "TSMPC_NY 2", "TSMPC_SAMPLE_TIME_S 0.001",
                     f"TSMPC_CONSTRAINED {int(constrained)}"):
            assert f"#define {name} " in data
        flat = " ".join(header.split())
        assert "void tsmpc_init(tsmpc_state *s, double u_initial_V);" in flat
        # the export issue's API, the reference's unit now named in the parameter
        assert ("int tsmpc_step(tsmpc_state *s, const double *y_meas, const double "
                "*r_preview_kN, double *u_out);") in flat
        assert "unsigned long tsmpc_state_size(void);" in flat
        assert "#define TSMPC_STATE_SIZE (sizeof(tsmpc_state))" in flat
        assert re.findall(r"#include <([^>]+)>", source) == ["math.h"]  # nothing else
        for text in (data, header, source):
            assert "malloc" not in text
            # no mutable static data (the module is reentrant per state): only const tables
            assert not re.search(r"^static (?!const)[^()]*[;=]", text, re.M)
            assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", text)


def test_only_the_data_header_is_generated_and_it_holds_the_laws_numbers() -> None:
    """The C files are the package's own, whatever the design; the data header's tables are
    the ControlLaw's attributes, digit for digit (17 significant digits round-trip)."""
    for constrained, horizon, lam in ((False, 10, None), (False, 3, 1e-3), (True, 7, 2e-5)):
        rig = _rig(horizon)
        files = export_c(rig, lam=lam, constrained=constrained)
        for name in STATIC_FILES:
            assert files[name] == static_source(name)
        law = ControlLaw.from_rig(rig, lam=lam, slew=constrained)
        data = files[DATA_FILE]
        if constrained:
            expected = {"TSMPC_MOVES": law.moves, "TSMPC_HESSIAN": law.hessian,
                        "TSMPC_A": law.model.A, "TSMPC_B": law.model.B,
                        "TSMPC_SLEW_STEP": law.du_max}
        else:
            expected = {"TSMPC_GAIN": law.gain, "TSMPC_OFFSET": law.offset,
                        "TSMPC_K_Z": law.k_z, "TSMPC_K_X": law.k_x, "TSMPC_K_U": law.k_u,
                        "TSMPC_K_PREV": law.k_prev}
        for name, values in expected.items():
            assert np.array_equal(_table(data, name), np.ravel(values)), name
    assert export_c(ts.RigParams())[DATA_FILE] != export_c(ts.RigParams(),
                                                            lam=1e-3)[DATA_FILE]


def test_a_constrained_export_beyond_its_horizon_is_refused() -> None:
    with pytest.raises(ts.ParameterError, match=rf"horizon = {MAX_CONSTRAINED_HORIZON + 1} is "
                       rf"out of range for a constrained export: accepted \[1, "
                       rf"{MAX_CONSTRAINED_HORIZON}\]"):
        export_c(_rig(MAX_CONSTRAINED_HORIZON + 1), constrained=True)


@needs_cc
@pytest.mark.parametrize("constrained, horizon", CASES)
@pytest.mark.heavy
def test_every_accepted_horizon_compiles_strict_and_sanitized_and_matches_python(
        tmp_path: Path, constrained: bool, horizon: int) -> None:
    """At horizons 1, 2, 10, 40, 100 and the largest each variant accepts: the library
    built with -Wall -Wextra -Werror -pedantic runs in lockstep with Python, and the example
    built with ASan/UBSan replays the same inputs; both to 1e-9 V."""
    folder = _export(tmp_path, constrained=constrained, horizon=horizon)
    c = CController(build_shared(folder), horizon)  # strict flags, -Werror
    exe = compile_c([folder / "main.c", folder / "twostage_mpc.c"], folder / "replay",
                    flags=SANITIZE)
    for ref, duration in SHORT_RUNS:
        py = _python(constrained, horizon)
        lock = _Lockstep(py, c)
        ts.simulate(_rig(horizon), lock, ref, duration=duration)
        assert lock.worst <= LOCKSTEP_V, (ref.kind, lock.worst)
        inputs, voltages = _record(_python(constrained, horizon), ref, duration, horizon)
        out = _replay(exe, folder, inputs, horizon)
        assert len(out) == len(voltages)
        assert np.max(np.abs(out - voltages)) <= LOCKSTEP_V
    if constrained:
        assert py.qp_solves > 0 or horizon == 1  # the bounds were active: the QP ran


@needs_cc
@pytest.mark.parametrize("constrained, horizon", [(False, 10), (True, 1), (True, 40)])
def test_the_state_size_is_reported_by_the_library(tmp_path: Path, constrained: bool,
                                                   horizon: int) -> None:
    """tsmpc_state_size() covers every field of the layout twostage_mpc.h documents: no
    harness guesses it (a 256-byte guess overflowed at N = 40)."""
    c = CController(build_shared(_export(tmp_path, constrained=constrained, horizon=horizon)),
                    horizon)
    N, real, int_ = horizon, 8, 4
    fields = 3 * real + int_  # u_prev, x_prev[2], has_prev
    if constrained:  # plan, and the workspace: kkt, sol, bound, row, v, du, lin, x, work
        fields += real * (N + 2 * N * (2 * N + 1) + 2 * N + 4 * N + N + N + 6 + 3 * N)
        fields += int_ * N
    assert fields <= c.state_size <= fields + 32  # at most alignment padding beyond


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
        assert lock.worst <= LOCKSTEP_V, (ref.kind, lock.worst)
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
        assert abs(c.step(x, r) - py.step(x, r)) < LOCKSTEP_V
    last = c.step(xs[2], r)
    py.step(xs[2], r)
    for bad in ((math.nan, 0.0), (0.0, math.inf)):
        u = c.step(bad, r)
        assert c.status == 1 and u == last
        with pytest.raises(NonFiniteInput):
            py.step(bad, r)
    for x in xs[3:]:  # both carry on from the same memory
        assert abs(c.step(x, r) - py.step(x, r)) < LOCKSTEP_V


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


def test_cli_export_c(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export-c", "--out", str(tmp_path / "c"), "--lam", "0.0005",
                 "--horizon", "12"]) == 0
    assert "#define TSMPC_HORIZON 12 " in (tmp_path / "c" / DATA_FILE).read_text()
    assert (tmp_path / "c" / "twostage_mpc.h").read_text() == static_source("twostage_mpc.h")
    assert (tmp_path / "c" / "export.json").exists()
    assert main(["export-c", "--out", str(tmp_path / "d"), "--constrained", "--float32"]) == 2
    assert "the embedded QP needs double" in capsys.readouterr().err
    assert main(["export-c", "--out", str(tmp_path / "e"), "--constrained", "--horizon",
                 str(MAX_CONSTRAINED_HORIZON + 1)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "accepted [1, 100]" in err


def test_cli_export_c_smoke(tmp_path: Path) -> None:
    """The one real subprocess run of the command."""
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "export-c", "--out",
                           str(tmp_path / "c"), "--constrained"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "#define TSMPC_CONSTRAINED 1 " in (tmp_path / "c" / DATA_FILE).read_text()



@needs_cc
def test_the_voltage_never_leaves_the_rails_even_by_rounding(tmp_path: Path) -> None:
    """The QP meets its bounds to rounding; the exported step (and Python's) clamps the
    voltage itself, so u_out is never above TSMPC_U_MAX_V, not even by an ulp."""
    folder = _export(tmp_path, constrained=True)
    exe = compile_c([folder / "main.c", folder / "twostage_mpc.c"], folder / "replay")
    inputs, voltages = _record(_python(True), SATURATED, 0.4, 10)
    out = _replay(exe, folder, inputs, 10)
    assert np.max(out) <= 1000.0 and np.min(out) >= -200.0
    assert np.max(voltages) <= 1000.0 and np.max(out) == 1000.0  # at the rail, not beyond


@needs_cc
@pytest.mark.parametrize("constrained", [False, True])
def test_inputs_beyond_the_bound_are_refused_alike_in_c_and_python(
        tmp_path: Path, constrained: bool) -> None:
    """TSMPC_INPUT_MAX is the Python bound; inputs whose magnitudes add up to more (or that
    overflow the law's sums, or are NaN) give TSMPC_ERR_NONFINITE with the last voltage, as
    Python raises NonFiniteInput, and the memory of both is unchanged: the next valid
    steps equal those of a controller that never saw them (1e-12 V: the same arithmetic)."""
    from twostage.control.inputs import INPUT_MAX, NonFiniteInput

    folder = _export(tmp_path, constrained=constrained)
    header = (folder / "twostage_mpc.h").read_text()
    assert float(re.search(r"#define TSMPC_INPUT_MAX (\S+)", header).group(1)) == INPUT_MAX
    lib = build_shared(folder)
    c, c_fresh = CController(lib, 10), CController(lib, 10)
    py, py_fresh = _python(constrained), _python(constrained)
    good = [3000.0] * 10
    for ctl in (c, c_fresh, py, py_fresh):
        ctl.step((1e-5, 1e-3), good)
    u = c.step((1e-5, 1e-3), good)
    py.step((1e-5, 1e-3), good)
    for x, r in (((1e308, -1e308), good), ((1e13, 0.0), good), ((0.0, 0.0), [1.1e11] * 10),
                 ((math.nan, 0.0), good), ((0.0, 0.0), [math.inf] + good[1:])):
        assert c.step(x, r) == u and c.status == 1, (x, r[:2])
        with pytest.raises(NonFiniteInput):
            py.step(x, r)
    for ctl in (c_fresh, py_fresh):
        ctl.step((1e-5, 1e-3), good)
    for k in range(5):
        x = (2e-5 * k, 1e-3)
        assert py.step(x, good) == pytest.approx(py_fresh.step(x, good), abs=1e-12)
        assert c.step(x, good) == pytest.approx(c_fresh.step(x, good), abs=1e-12)
        assert c.status == 0


@needs_cc
def test_the_replay_stops_with_an_error_on_a_malformed_row(tmp_path: Path) -> None:
    folder = _export(tmp_path)
    exe = compile_c([folder / "main.c", folder / "twostage_mpc.c"], folder / "replay")
    good = ",".join(["0", "0"] + ["1.25"] * 10)
    for bad, text in (("0,zero," + ",".join(["1.25"] * 10), "line 3: not two numbers"),
                      ("0,0,1.25,1.25", "line 3: fewer than 10 references")):
        (folder / "in.csv").write_text("header\n" + good + "\n" + bad + "\n" + good + "\n")
        proc = subprocess.run([str(exe), str(folder / "in.csv")], capture_output=True,
                              text=True, timeout=60)
        assert proc.returncode == 2 and text in proc.stderr, proc.stderr


@pytest.mark.heavy  # a compile and five replays
@needs_cc
def test_the_replay_reads_a_file_as_its_lines_say(tmp_path: Path) -> None:
    """Issue 31: the replay lost the first row of a CSV without a header, exited 0 on a
    folder, and read a short row on into the next one (naming the wrong row). Here the
    rows without a header give the same voltages as with one (and as many); a short row
    or a long one is named at its own line; a folder is an error."""
    folder = _export(tmp_path)
    exe = compile_c([folder / "main.c", folder / "twostage_mpc.c"], folder / "replay")
    rows = [",".join([f"{1e-6 * k:.17g}", "0"] + ["1.25"] * 10) for k in range(4)]

    def replay(text: str) -> subprocess.CompletedProcess[str]:
        (folder / "in.csv").write_text(text)
        return subprocess.run([str(exe), str(folder / "in.csv")], capture_output=True,
                              text=True, timeout=60)

    with_header = replay("x_m,xdot_m_per_s,r...\n" + "\n".join(rows) + "\n")
    without = replay("\n".join(rows) + "\n\n")
    assert with_header.returncode == without.returncode == 0
    assert with_header.stdout == without.stdout
    assert len(without.stdout.splitlines()) == 1 + len(rows)
    short = ",".join(["0", "0"] + ["1.25"] * 9)
    proc = replay("\n".join([rows[0], short, rows[1]]) + "\n")
    assert proc.returncode == 2 and proc.stderr.strip() == "line 2: fewer than 10 references"
    proc = replay("\n".join([rows[0], rows[1] + ",7"]) + "\n")
    assert proc.returncode == 2 and proc.stderr.startswith("line 2: more than 10 references")
    proc = subprocess.run([str(exe), str(tmp_path)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and "cannot read" in proc.stderr


def test_a_constrained_export_warns_when_its_worst_case_exceeds_the_sample_time(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    assert main(["export-c", "--controller", "constrained-mpc", "--horizon", "10", "--out",
                 str(tmp_path / "a")]) == 0
    assert "warning" not in capsys.readouterr().err  # 0.77 ms at 1e9 multiply-adds/s
    assert main(["export-c", "--controller", "constrained-mpc", "--horizon", "40", "--out",
                 str(tmp_path / "b")]) == 0
    err = capsys.readouterr().err
    assert "worst case (horizon 40: 200 QP iterations" in err and "more than the 1 ms" in err
    data = json.loads((tmp_path / "b" / "export.json").read_text())
    assert data["worst_case_multiply_adds"] == pytest.approx(200 * (80**3 / 3 + 3 * 80**2))
