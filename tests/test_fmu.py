"""FMUs of ``twostage export-fmu``: validated by FMPy (a real FMI client, not ours), the
controller FMU in closed loop with the Python plant against ``twostage.simulate``, the
plant FMU under the Python controller against the Python plant, refusals, determinism."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import twostage as ts
from twostage.cli import main
from twostage.control.predictive import PredictiveMPC
from twostage.control.supervisor import PAPER_STRATEGY
from twostage.errors import ParameterError
from twostage.export.fmu import build_fmu, fmu_files
from twostage.plant import LoadCell, StateSensor
from twostage.sim.loop import make_plant
from twostage.sim.references import Sine, Step

fmpy = pytest.importorskip("fmpy")  # the test extra brings it; the FMUs need only a C compiler
pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                reason="no C compiler on this machine")
#: The issue's tolerances: the controller FMU against simulate [V], the plant FMU against
#: the Python plant [N]. Measured: 2.3e-13 V and 7e-12 N (the order of the sums differs).
U_TOL, F_TOL = 1e-9, 1e-6
#: The actuator FMU's sensors are ideal: the Python engagement it is checked against too.
#: It implements both stroke strategies: the force squeeze (the default) and the paper's
#: voltage squeeze (PAPER_STRATEGY).
NO_NOISE = {"sensor.noise_std": 0.0, "sensor.current_noise_std": 0.0}
QUIET = ts.RigParams().replace_dotted(NO_NOISE)
RUNS = ((Step(initial=1250.0, final=3500.0, t_step=0.05), 0.3),
        (Sine(mean=3000.0, amplitude=1000.0, freq=1.0), 1.0),
        (Sine(mean=3000.0, amplitude=1000.0, freq=10.0), 0.5))


class Slave:
    """An FMU instantiated and initialised by FMPy, its variables by name."""

    def __init__(self, path: Path, name: str = "t") -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(path))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}

    def set(self, values: dict[str, float | bool]) -> None:
        """Real variables by setReal, Boolean ones (the actuator's engage and release) by
        setBoolean, as an importer must: FMI keeps a value-reference space per type."""
        booleans = {k: bool(v) for k, v in values.items() if self.types[k] == "Boolean"}
        reals = {k: float(v) for k, v in values.items() if k not in booleans}
        if reals:
            self.fmu.setReal([self.vr[k] for k in reals], list(reals.values()))
        if booleans:
            self.fmu.setBoolean([self.vr[k] for k in booleans], list(booleans.values()))

    def get(self, name: str) -> float:
        return float(self.fmu.getReal([self.vr[name]])[0])

    def get_int(self, name: str) -> int:
        return int(self.fmu.getInteger([self.vr[name]])[0])

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("fmus")
    rig = ts.RigParams()
    out = {}
    for key, what, r, options in (
            ("controller", "controller", rig, {}),
            ("constrained", "controller", rig.replace_dotted({"controller.lam": 1e-5}),
             {"constrained": True}),
            ("plant", "plant", rig, {}),
            ("plant-pi", "plant", rig.replace_dotted({"hysteresis.model": "prandtl-ishlinskii"}),
             {}),
            ("plant-ideal", "plant", rig.replace_dotted({"hysteresis.model": "none",
                                                         "amplifier.enabled": False}), {}),
            ("actuator", "actuator", QUIET, {})):
        path = folder / f"{key}.fmu"
        path.write_bytes(build_fmu(what, r, **options))  # type: ignore[arg-type]
        out[key] = path
    return out


def test_fmpy_validates_every_fmu_and_every_real_has_a_unit(fmus: dict[str, Path]) -> None:
    from fmpy.validation import validate_fmu

    for key, path in fmus.items():
        assert validate_fmu(str(path)) == [], key
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
            names = set(z.namelist())
        units = {u.get("name") for u in root.iter("Unit")}
        for var in root.iter("ScalarVariable"):
            real = var.find("Real")
            assert (var.get("description") or "").strip(), var.get("name")
            if real is not None:
                assert real.get("unit") in units, (key, var.get("name"))
        sources = {f.get("name") for f in root.iter("File")}
        assert sources and all(f"sources/{s}" in names for s in sources)
        assert any(n.startswith("binaries/") for n in names)


def _closed_loop(slave: Slave, rig: ts.RigParams, ref: Any, duration: float) -> np.ndarray:
    """``twostage.simulate``'s loop with the controller FMU in the controller's place:
    the same plant, load cell and noise; the inputs at t_k, a step, U_k over the step."""
    dt, n, horizon = rig.controller.dt, int(round(duration / rig.controller.dt)), \
        rig.controller.horizon
    plant, cell = make_plant(rig), LoadCell.from_rig(rig)
    noise = np.random.default_rng(rig.simulation.seed).standard_normal(n) * rig.sensor.noise_std
    r_all = ref(np.arange(n + horizon) * dt)
    plant.reset()
    cell.reset()
    out = []
    for k in range(n):
        reading = cell.read(plant.force, noise[k])
        slave.set({"force_measured_kN": reading / 1e3,
                   **{f"r_{i}_kN": r_all[k + 1 + i] / 1e3 for i in range(horizon)}})
        slave.fmu.doStep(k * dt, dt)
        u = slave.get("u_V")
        out.append(u)
        plant.advance(u)
    return np.array(out)


@pytest.mark.parametrize("key", ["controller", "constrained"])
def test_the_controller_fmu_reproduces_simulate(fmus: dict[str, Path], key: str) -> None:
    rig = ts.RigParams().replace_dotted({"controller.lam": 1e-5}) if key == "constrained" \
        else ts.RigParams()
    for ref, duration in RUNS:
        slave = Slave(fmus[key])
        ctl = PredictiveMPC.from_rig(rig) if key == "constrained" else ts.MPC.from_rig(rig)
        expected = ts.simulate(rig, ctl, ref, duration=duration).voltage
        got = _closed_loop(slave, rig, ref, duration)
        slave.close()
        assert np.max(np.abs(got - expected)) <= U_TOL, (key, ref.kind)


def test_the_controller_fmu_refuses_another_step_size(fmus: dict[str, Path],
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    from fmpy.fmi1 import FMICallException

    slave = Slave(fmus["controller"])
    with pytest.raises(FMICallException):
        slave.fmu.doStep(0.0, 0.0005)
    slave.close()
    assert "this controller samples at T = 0.001" in capsys.readouterr().out  # FMPy's logger


@pytest.mark.parametrize("key", ["plant", "plant-pi", "plant-ideal"])
def test_the_plant_fmu_reproduces_the_python_plant(fmus: dict[str, Path], key: str) -> None:
    rig = ts.RigParams()
    if key == "plant-pi":
        rig = rig.replace_dotted({"hysteresis.model": "prandtl-ishlinskii"})
    if key == "plant-ideal":
        rig = rig.replace_dotted({"hysteresis.model": "none", "amplifier.enabled": False})
    dt, horizon = rig.controller.dt, rig.controller.horizon
    for ref, duration in RUNS:
        for split in (1, 5):  # a sample in one communication step, or in five
            slave = Slave(fmus[key])
            py = make_plant(rig)
            py.reset()
            mpc = ts.MPC.from_rig(rig)
            sensor = StateSensor(mode="difference", preload=rig.load.preload, dt=dt,
                                 force_per_displacement=rig.force_per_displacement)
            n = int(round(duration / dt))
            r_all = ref(np.arange(n + horizon) * dt)
            worst = worst_v = 0.0
            for k in range(n):
                worst = max(worst, abs(py.force - 1e3 * slave.get("force_kN")),
                            abs(py.state[0] - slave.get("x_m")) * rig.force_per_displacement)
                worst_v = max(worst_v, abs(py.voltage - slave.get("voltage_applied_V")))
                u = mpc.step(sensor.measure(py.force, py.state), list(r_all[k + 1:k + 1 + horizon]))
                py.advance(u)
                slave.set({"u_V": u})
                for j in range(split):
                    slave.fmu.doStep(k * dt + j * dt / split, dt / split)
            slave.close()
            assert worst <= F_TOL, (key, ref.kind, split, worst)
            assert worst_v <= 1e-9, (key, ref.kind, split, worst_v)


def test_the_plant_fmu_refuses_a_step_that_is_not_whole_substeps(
        fmus: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    from fmpy.fmi1 import FMICallException

    slave = Slave(fmus["plant"])
    slave.fmu.doStep(0.0, 0.0003)  # three substeps of 1e-4 s: accepted
    with pytest.raises(FMICallException):
        slave.fmu.doStep(0.0003, 0.00015)
    slave.close()
    assert "whole number of integration substeps" in capsys.readouterr().out


@pytest.mark.parametrize(("key", "inputs"), [
    ("plant", {"u_V": math.nan}), ("plant", {"u_V": math.inf}),
    ("actuator", {"force_reference_kN": math.nan}),
    ("actuator", {"approach_voltage_V": math.nan}),
    ("actuator", {"kiss_margin_m": -math.inf})])
def test_a_non_finite_input_is_refused_and_the_state_stays_finite(
        fmus: dict[str, Path], key: str, inputs: dict[str, float],
        capsys: pytest.CaptureFixture[str]) -> None:
    """The plant FMU took NaN with fmi2OK and gave NaN forever after; the actuator's NaN
    inputs were silently ignored. Now fmi2SetReal refuses them (fmi2Error, the reason
    logged), the input keeps its last value, and the next steps run on finite numbers."""
    from fmpy.fmi1 import FMICallException

    slave = Slave(fmus[key])
    dt = 1e-3
    name = next(iter(inputs))
    before = slave.get(name)
    with pytest.raises(FMICallException):
        slave.set(inputs)
    assert "is not a finite number; the input keeps its last value" in capsys.readouterr().out
    assert slave.get(name) == before
    for k in range(5):
        slave.fmu.doStep(k * dt, dt)
    assert math.isfinite(slave.get("force_kN"))
    slave.close()


@pytest.mark.parametrize(("key", "t", "h", "words"), [
    ("actuator", math.nan, 1e-3, "both must be finite and the step > 0"),
    ("actuator", 0.002, 1e-3, "the last step ended at 0.0030000000000000001 s"),  # frozen
    ("actuator", 0.003, -1e-3, "both must be finite and the step > 0"),
    ("plant", 0.003, 1e6, "communicationStepSize = 1000000 s: accepted up to 2000"),
    ("controller", 0.0, 1e-3, "the last step ended at 0.0030000000000000001 s"),
])
def test_doStep_refuses_bad_time_stamps_and_an_unbounded_step(
        fmus: dict[str, Path], key: str, t: float, h: float, words: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    """The actuator FMU with NaN or frozen time stamps stayed in the stroke phase and raised
    no fault; one 1e6 s plant doStep ran for over a minute. Three steps of 1 ms first; then
    the bad one is fmi2Error with its reason, and the FMU still takes the right next step."""
    from fmpy.fmi1 import FMICallException

    slave = Slave(fmus[key])
    for k in range(3):
        slave.fmu.doStep(k * 1e-3, 1e-3)
    with pytest.raises(FMICallException):
        slave.fmu.doStep(t, h)
    assert words in capsys.readouterr().out
    slave.fmu.doStep(3e-3, 1e-3)
    slave.close()


def test_the_same_options_give_the_same_sources() -> None:
    rig = ts.RigParams().replace_dotted(PAPER_STRATEGY)
    for what in ("controller", "plant", "actuator"):
        assert fmu_files(what, rig) == fmu_files(what, rig)
    a, b = fmu_files("controller", rig), fmu_files("controller",
                                                    rig.replace_dotted({"controller.lam": 1e-3}))
    assert a["modelDescription.xml"] != b["modelDescription.xml"]  # another design, another GUID


@pytest.mark.parametrize("change, message", [
    ({"hysteresis.model": "preisach"}, "hysteresis.model = 'preisach': the plant FMU models"),
    ({"hysteresis.creep.gamma": 0.01}, "hysteresis.creep.gamma = 0.01: the plant FMU has no creep"),
    ({"load.force_law": "contact"}, "load.force_law = 'contact'"),
])
def test_what_the_plant_fmu_does_not_model_is_refused(change: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
        fmu_files("plant", ts.RigParams().replace_dotted(change))


def test_cli_export_fmu(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export-fmu", "--what", "controller", "--lam", "1e-3", "--out",
                 str(tmp_path)]) == 0
    path = tmp_path / "twostage_controller.fmu"
    with zipfile.ZipFile(path) as z:
        text = z.read("modelDescription.xml").decode()
    assert "lambda = 0.001" in text
    # the actuator with its plant apart: the plant's numbers from --true-config only
    truth = tmp_path / "t.toml"
    truth.write_text("[load]\ngap = 0.002\n")
    assert main(["export-fmu", "--what", "actuator", "--true-config", str(truth), "--out",
                 str(tmp_path / "a")]) == 0
    with zipfile.ZipFile(tmp_path / "a" / "twostage_actuator.fmu") as z:
        data = z.read("sources/fmu_actuator_data.h").decode()
    nominal = fmu_files("actuator", ts.RigParams())["sources/fmu_actuator_data.h"]
    assert "#define ACT_GAP 0.002\n" in data and "#define ACT_GAP 0.0025\n" in nominal
    sup = [line for line in data.splitlines() if line.startswith("#define SUP_")]
    assert sup == [line for line in nominal.splitlines() if line.startswith("#define SUP_")]
    capsys.readouterr()
    for args, message in (
            (["--what", "actuator", "--constrained"], "its force phase is the paper's MPC"),
            (["--what", "controller", "--fmi", "3"], "--fmi 3: FMI 3.0 is not built yet"),
            (["--what", "plant", "--lam", "1e-3"], "--lam configures the controller"),
            (["--what", "plant", "--constrained"], "--constrained does not apply"),
            (["--what", "plant", "--true-preset", "realistic"],
             "--true-preset apply to --what actuator only")):
        assert main(["export-fmu", *args, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err


def test_cli_export_fmu_smoke(tmp_path: Path) -> None:
    """The one real subprocess run of ``export-fmu``."""
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "export-fmu", "--what", "plant",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(tmp_path / "twostage_plant.fmu")) == []


def test_the_docs_closed_loop_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    """docs/fmi.md's FMPy script, as a user copies it: both FMUs in closed loop. Its force
    is twostage.simulate's on the noise-free rig (an ideal load cell in both), to 1e-6 N."""
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "fmi.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S)
    assert code is not None
    monkeypatch.chdir(tmp_path)
    scope: dict[str, Any] = {}
    exec(compile(code.group(1), "docs/fmi.md", "exec"), scope)  # noqa: S102
    assert "RMS error after the first 0.1 s" in capsys.readouterr().out
    quiet = ts.RigParams().replace_dotted({"sensor.noise_std": 0.0})
    res = ts.simulate(quiet, ts.MPC.from_rig(quiet),
                      Sine(mean=3000.0, amplitude=1000.0, freq=10.0), duration=0.5)
    assert np.max(np.abs(np.array(scope["force"]) * 1e3 - res.force)) <= F_TOL


PHASES = ("RELEASED", "STROKE", "FORCE", "HOLD", "RELEASE", "FAULT")
STEPS = ("", "fast", "approach", "brake", "squeeze", "settle", "unload", "back_off")
FAULTS = ("", "no_contact", "stall", "current_sensor", "force_sensor", "unreachable_reference",
          "open_winding", "overtemperature", "supply")


def _engagement(path: Path, rig: ts.RigParams, target: float, *,
                plant_rig: ts.RigParams | None = None,
                tunables: dict[str, float] | None = None, **options: Any) -> None:
    """The actuator FMU against ``twostage.simulate_engagement`` on the same rigs (the
    nominal, and the simulated ``plant_rig``), sample by sample: the same phase and step after
    every supervisor sample, the same force (to 1e-6 N), the same fault. ``tunables``: the
    FMU's parameters set before the first step (``rig`` then has them as its own)."""
    res = ts.simulate_engagement(rig, target, plant_rig=plant_rig, **options)
    slave = Slave(path)
    if tunables:
        slave.set(tunables)
    dt = rig.controller.dt
    k_cmd = int(round(res.command_time / dt))
    k_rel = None if res.release_command_time is None else int(round(res.release_command_time / dt))
    worst, phases = 0.0, []
    for k in range(len(res.t)):
        slave.set({"force_reference_kN": target / 1e3, "engage": k >= k_cmd,
                   "release": k_rel is not None and k >= k_rel})
        worst = max(worst, abs(1e3 * slave.get("force_kN") - res.force[k]))  # at t_k
        slave.fmu.doStep(k * dt, dt)
        step = STEPS[slave.get_int("step")]
        phases.append(PHASES[slave.get_int("phase")] + (f"/{step}" if step else ""))
    expected = [f"{p}/{s}" if s else str(p) for p, s in zip(res.phase, res.step)]
    fault = FAULTS[slave.get_int("fault")]
    if res.supervisor.get("preload") is not None:
        assert slave.get("preload_kN") == pytest.approx(res.supervisor["preload"] / 1e3,
                                                        abs=1e-9)
    slave.close()
    assert phases == expected  # phase by phase, sample by sample
    assert worst <= F_TOL, worst
    assert fault == (res.metrics()["fault"] or "")


def test_the_actuator_fmu_reproduces_an_engagement_phase_by_phase(fmus: dict[str, Path]) -> None:
    _engagement(fmus["actuator"], QUIET, 3000.0, hold_time=0.1, release=True)
    _engagement(fmus["actuator"], QUIET, 3000.0, hold_time=0.2, release=False)


def test_the_actuator_fmus_tunable_parameters_act_as_the_supervisors_own(
        fmus: dict[str, Path]) -> None:
    """The FMU exported from the default rig, its tunables set (a slower approach, a wider
    preload tolerance, a shorter fast travel), runs phase by phase, sample by sample and to
    1e-6 N as the Python supervisor built from a rig with those values -- an independent
    export would be a second FMU; this is one FMU retuned. The modelDescription declares
    them tunable parameters starting at the rig's values, and engage/release discrete
    Booleans; a Real write to engage, and a tunable out of range, are refused."""
    from fmpy.fmi1 import FMICallException

    md_vars = {v.name: v for v in Slave(fmus["actuator"]).md.modelVariables}
    for name in ("engage", "release"):
        v = md_vars[name]
        assert (v.type, v.causality, v.variability) == ("Boolean", "input", "discrete")
    sp = QUIET.supervisor
    for name, field in (("fast_travel_m", "fast_travel"), ("kiss_margin_m", "kiss_margin"),
                        ("approach_voltage_V", "approach_voltage"),
                        ("release_voltage_V", "release_voltage"),
                        ("preload_tolerance", "preload_tolerance")):
        v = md_vars[name]
        assert (v.type, v.causality, v.variability) == ("Real", "parameter", "tunable")
        assert float(v.start) == getattr(sp, field)
    tuned = {"approach_voltage_V": 6.0, "preload_tolerance": 0.08, "fast_travel_m": 0.6e-3}
    rig = QUIET.replace_dotted({"supervisor.approach_voltage": 6.0,
                                "supervisor.preload_tolerance": 0.08,
                                "supervisor.fast_travel": 0.6e-3})
    _engagement(fmus["actuator"], rig, 3000.0, tunables=tuned, hold_time=0.1, release=True)
    slave = Slave(fmus["actuator"])
    with pytest.raises(FMICallException):
        slave.fmu.setReal([slave.vr["engage"]], [1.0])  # a Boolean: no Real of that name
    with pytest.raises(FMICallException):
        slave.set({"preload_tolerance": 1.5})
    assert slave.get("preload_tolerance") == sp.preload_tolerance
    # each tunable accepts exactly what its Python parameter accepts (the reference:
    # RigParams.replace_dotted's own check), at both ends of the range and just beyond
    for name, field in (("fast_travel_m", "fast_travel"), ("kiss_margin_m", "kiss_margin"),
                        ("approach_voltage_V", "approach_voltage"),
                        ("release_voltage_V", "release_voltage"),
                        ("preload_tolerance", "preload_tolerance")):
        v = md_vars[name]
        lo, hi = float(v.min), float(v.max)
        for value in (lo, hi):
            QUIET.replace_dotted({f"supervisor.{field}": value})  # Python accepts it
            slave.set({name: value})
            assert slave.get(name) == value
        for value in (lo - 1e-3 * max(abs(lo), 1.0), hi * (1 + 1e-3)):
            with pytest.raises(ts.ParameterError):
                QUIET.replace_dotted({f"supervisor.{field}": value})
            with pytest.raises(FMICallException):
                slave.set({name: value})
            assert slave.get(name) == hi  # the last accepted value is kept
    slave.close()


def test_the_docs_actuator_script_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """docs/fmi.md's second script, as a user copies it: Boolean commands, a tunable set in
    initialisation. It holds the 3 kN target (within the supervisor's +-2 % engaged band,
    as the Python engagement does) and ends RELEASED."""
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "fmi.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 2
    monkeypatch.chdir(tmp_path)
    scope: dict[str, Any] = {}
    exec(compile(blocks[1], "docs/fmi.md", "exec"), scope)  # noqa: S102
    assert "phase at the end 0 (0 = RELEASED)" in capsys.readouterr().out
    assert scope["held_kN"] == pytest.approx(3.0, rel=0.02)
    assert 2 in scope["phases"] and 4 in scope["phases"]  # FORCE, then RELEASE


def test_the_actuator_fmu_learns_the_kiss_point_as_the_supervisor_does(
        fmus: dict[str, Path]) -> None:
    """Two engagements in a row in one FMU instance against
    :func:`twostage.sim.engage.simulate_engagements` (one supervisor, the second plant at the
    gap the first release left): the second engagement's fast step ends at the learned kiss
    point in both, on the same sample (the C learns as the Python does), and later than the
    first's (1 mm, the clutch's fast_travel, before anything is learned). The plant's
    hysteresis carries its state on in the FMU and starts afresh in Python, so the samples
    spent in each step are compared, not the forces."""
    from twostage.sim.engage import simulate_engagements

    first, second = simulate_engagements(QUIET, 3000.0, 2, hold_time=0.1)
    slave = Slave(fmus["actuator"])
    dt = QUIET.controller.dt
    steps: list[list[str]] = [[], []]
    n = 0  # the FMU's samples: its time runs on
    for run, res in enumerate((first, second)):
        k_cmd = int(round(res.command_time / dt))
        assert res.release_command_time is not None
        k_rel = int(round(res.release_command_time / dt))
        for k in range(len(res.t)):
            slave.set({"force_reference_kN": 3.0, "engage": k_cmd <= k < k_rel,
                       "release": k >= k_rel})
            slave.fmu.doStep(n * dt, dt)
            n += 1
            steps[run].append(STEPS[slave.get_int("step")])
        assert PHASES[slave.get_int("phase")] == "RELEASED"
        slave.set({"engage": False, "release": False})
    slave.close()
    for run, res in enumerate((first, second)):
        assert steps[run].count("fast") == list(res.step).count("fast"), run
    assert list(second.step).count("fast") > list(first.step).count("fast")
    fast_end = [tr.time for tr in second.transitions if tr.source == "STROKE/fast"][0]
    assert float(np.interp(fast_end, second.t, second.position)) > 1.5e-3


#: The simulated plant apart from the nominal rig (``plant_rig``), each case a path of the
#: force squeeze: what ``simulate_engagement`` reports for it is asserted beside the FMU.
PLANT_CASES = {
    "cold-winding": ({"thermal.winding_temperature": -40.0}, None),
    "hot-winding": ({"thermal.winding_temperature": 125.0}, None),
    "screw-mu-0.08": ({"screw.friction_coefficient": 0.08}, None),
    "screw-mu-0.20": ({"screw.friction_coefficient": 0.20}, None),
    "impact-back-off": ({"load.gap": 0.3e-3}, "backing off"),  # contact in the fast stroke
    "squeezed-again": ({"screw.friction_coefficient": 0.03}, "again"),  # far below the envelope
    "backstop": ({"screw.gear_efficiency": 0.5}, "backstop"),
    "supply-limited": ({"motor.supply_voltage": 14.0, "load.preload": 2500.0}, "supply limit"),
    "open-winding": ({"motor.resistance": 500.0}, "open_winding"),
    "overtemperature": ({"thermal.winding_temperature": 175.0}, "overtemperature"),
    "supply-fault": ({"motor.supply_voltage": 10.0}, "supply"),
}


@pytest.mark.parametrize("case", ["brake", "paper-strategy", "paper-strategy-brake",
                                  "no-contact", "unreachable", "prandtl-ishlinskii"])
def test_the_actuator_fmu_on_other_rigs_and_its_faults(tmp_path: Path, case: str) -> None:
    from twostage.presets import rig_from_preset

    rig, target = QUIET, 3000.0
    if case.endswith("brake"):
        rig, target = rig_from_preset("brake").replace_dotted(NO_NOISE), 9000.0
    if case.startswith("paper-strategy"):
        rig = rig.replace_dotted(PAPER_STRATEGY)
    if case == "no-contact":  # the pad 6 mm away: beyond the stroke's travel limit
        rig = QUIET.replace_dotted({"load.gap": 6e-3})
    if case == "unreachable":
        target = 9000.0
    if case == "prandtl-ishlinskii":
        rig = QUIET.replace_dotted({"hysteresis.model": "prandtl-ishlinskii"})
    path = tmp_path / "a.fmu"
    path.write_bytes(build_fmu("actuator", rig))
    _engagement(path, rig, target, hold_time=0.1, release=True)


@pytest.mark.parametrize("case", list(PLANT_CASES))
@pytest.mark.heavy
def test_the_actuator_fmu_with_a_plant_apart_from_its_design(tmp_path: Path, case: str) -> None:
    # The supervisor designed from the nominal rig, the plant simulated from another: the
    # FMU against simulate_engagement(plant_rig=...) sample by sample, on each path of the
    # force squeeze (the winding measured, the learned force per ampere, a squeeze again,
    # the back-off after an over-clamp, the backstop, the supply limit, the faults).
    change, path_mark = PLANT_CASES[case]
    rig = QUIET.replace_dotted({k: v for k, v in change.items() if k == "load.preload"})
    plant = rig.replace_dotted(change)
    res = ts.simulate_engagement(rig, 3000.0 if rig.load.preload < 2000 else 4000.0,
                                 plant_rig=plant, hold_time=0.1, release=True)
    text = " ".join(tr.cause for tr in res.transitions)
    fault = res.metrics()["fault"] or ""
    if path_mark in ("open_winding", "overtemperature", "supply"):
        assert fault == path_mark, fault
    elif path_mark is not None:
        assert path_mark in text and fault == "", (fault, text)
    else:  # inside the envelope: no fault, the preload within its 5 % tolerance
        assert fault == "" and abs(res.supervisor["preload"] / rig.load.preload - 1) < 0.05
    fmu = tmp_path / "a.fmu"
    fmu.write_bytes(build_fmu("actuator", rig, plant_rig=plant))
    _engagement(fmu, rig, res.target, plant_rig=plant, hold_time=0.1, release=True)


def test_what_the_actuator_fmu_does_not_model_is_refused() -> None:
    paper = ts.RigParams().replace_dotted(PAPER_STRATEGY)
    for change, message in (({"thermal.model": True}, "thermal.model = true"),
                            ({"timing.io_delay": 0.5}, "timing.io_delay = 0.5"),
                            ({"hysteresis.model": "preisach"}, "hysteresis.model = 'preisach'"),
                            ({"motor.sag_voltage": 9.0}, "motor.sag_voltage = 9.0"),
                            ({"sensor.offset": 5.0}, "sensor.offset = 5.0"),
                            ({"screw.seized": True}, "screw.seized = true")):
        with pytest.raises(ParameterError, match=re.escape(message)):
            fmu_files("actuator", paper.replace_dotted(change))
        with pytest.raises(ParameterError, match=re.escape(message)):  # in the plant too
            fmu_files("actuator", paper, plant_rig=paper.replace_dotted(change))
    with pytest.raises(ParameterError, match=r"plant_rig: only the actuator FMU"):
        fmu_files("plant", paper, plant_rig=paper)
    with pytest.raises(ts.TwostageError, match=r"controller.dt = 0.002 s differs"):
        fmu_files("actuator", paper, plant_rig=paper.replace_dotted({"controller.dt": 2e-3}))


def test_the_fmpy_functions_the_docs_name_exist() -> None:
    """Issue 33: docs/fmi.md named ``fmpy.util.compile_platform_binary``, an ImportError. Every
    ``fmpy.MODULE.FUNCTION`` the page names is importable from the installed FMPy."""
    import importlib
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "fmi.md").read_text()
    names = set(re.findall(r"`(fmpy(?:\.[a-z_0-9]+)+)", text))
    assert "fmpy.build.build_platform_binary" in names
    for name in sorted(names):
        module, _, attr = name.rpartition(".")
        try:
            obj = importlib.import_module(name)
        except ImportError:
            obj = getattr(importlib.import_module(module), attr, None)
        assert obj is not None, name
