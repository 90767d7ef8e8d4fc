"""The campaign's families where the held-out campaign (issue 31) went and the project's
own did not: robustness and size command lines, robustness set files, MAT and MDF4 bytes,
FMU call sequences, disk faults under a file-size limit, plug-ins that raise or exit.

The promise is ``tests/test_campaign.py``'s (exit 0, 1, 3, or 2 with one line; never a
traceback; no input modified), checked by its ``run_case``; every case runs under an 8 GiB
address-space cap (``RLIMIT_AS``, set for this module), so a regression that allocates
without bound fails here with a MemoryError instead of taking the machine. Outcomes are
counted per family (:data:`OUTCOMES`); ``python -m pytest -m heavy -p no:xdist -s
tests/test_campaign_held_out.py`` prints the table the closing note quotes.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_campaign import NUMBERS, SETTINGS, WORDS, _arg, _toml_value, run_case

#: Heavy, and every case under the 8 GiB address-space cap (conftest.memory_cap).
pytestmark = [pytest.mark.heavy, pytest.mark.usefixtures("memory_cap")]

#: This module's own scratch folder (test_campaign.py removes its own when it ends).
WORK = Path(tempfile.mkdtemp(prefix="twostage-held-out-"))
#: family -> outcome -> count: "clean error" (exit 2, one line), "result" (0 or 3), ...
OUTCOMES: dict[str, dict[str, int]] = {}


@pytest.fixture(autouse=True, scope="module")
def _scratch() -> Any:
    yield
    shutil.rmtree(WORK, ignore_errors=True)


def case(family: str, args: list[str], inputs: list[Path] = (),  # type: ignore[assignment]
         allowed: tuple[int, ...] = (0, 2, 3)) -> tuple[int, str]:
    """``run_case``, its outcome counted under ``family``."""
    code, err = run_case(family, args, list(inputs), allowed)
    kind = "clean error" if code == 2 else "result"
    tally = OUTCOMES.setdefault(family, {})
    tally[kind] = tally.get(kind, 0) + 1
    return code, err


# --- robustness set files and command lines ------------------------------------------------
BASE_SET = {
    "set": {"name": "c", "samples": 1, "controllers": ["open-loop"], "scenarios": ["s"]},
    "scenarios.s": {"kind": "step", "duration": 0.05, "t_step": 0.01},
    "parameters": {},
}
SET_KEYS = [("set", k) for k in ("samples", "seed", "sampling", "controllers", "name")] + \
    [("scenarios.s", k) for k in ("kind", "duration", "freq", "t_step", "final_kN",
                                  "initial_kN", "mean_kN", "amplitude_kN", "target_kN",
                                  "hold_s", "speed_kmh", "road", "x")]
DISTRIBUTIONS = st.one_of(
    st.fixed_dictionaries({"dist": st.sampled_from(["uniform", "normal", "log-uniform",
                                                    "choice", "beta"])},
                          optional={"relative": NUMBERS, "low": NUMBERS, "high": NUMBERS,
                                    "relative_std": NUMBERS,
                                    "values": st.lists(NUMBERS, max_size=3)}),
    NUMBERS, WORDS)
PARAMETER_KEYS = st.sampled_from(["piezo.wn", "piezo.zeta", "load.preload", "timing.io_delay",
                                  "controller.lam", "simulation.seed", "nope.x"])


def _set_text(data: dict[str, dict[str, Any]], params: dict[str, Any]) -> str:
    out = []
    for table, values in data.items():
        if table == "parameters":
            continue
        out.append(f"[{table}]\n" + "".join(f"{k} = {_toml_value(v)}\n"
                                            for k, v in values.items()))
    lines = []
    for key, dist in params.items():
        if isinstance(dist, dict):
            inner = ", ".join(f"{k} = {_toml_value(v)}" for k, v in dist.items())
            lines.append(f'"{key}" = {{ {inner} }}\n')
        else:
            lines.append(f'"{key}" = {_toml_value(dist)}\n')
    return "".join(out) + "[parameters]\n" + "".join(lines)


@settings(max_examples=30, **SETTINGS)
@given(changes=st.lists(st.tuples(st.sampled_from(SET_KEYS),
                                  st.one_of(NUMBERS, WORDS, st.lists(WORDS, max_size=2))),
                        max_size=2),
       params=st.dictionaries(PARAMETER_KEYS, DISTRIBUTIONS, max_size=2))
def test_set_files(changes: list[tuple[tuple[str, str], Any]], params: dict[str, Any]) -> None:
    """A small valid set (one open-loop sample, a 50 ms step) with random values in its
    [set], its scenario table and its [parameters]: sizes, kinds, distributions."""
    data = {k: dict(v) for k, v in BASE_SET.items()}
    for (table, key), value in changes:
        data[table][key] = value
    path = WORK / "set.toml"
    path.write_text(_set_text(data, params or {"piezo.wn": {"dist": "uniform",
                                                             "relative": 0.1}}))
    shutil.rmtree(WORK / "study", ignore_errors=True)
    case("robustness set file", ["robustness", "--set", str(path), "--out",
                                 str(WORK / "study"), "--workers", "1", "-q"], [path])


ROBUSTNESS_OPTIONS = {
    "--samples": st.one_of(st.integers(-2, 3), st.integers(10**6, 10**12), WORDS),
    "--workers": st.one_of(st.integers(-1, 2), WORDS),
    "--controller": st.sampled_from(["open-loop", "pid", "nope", "mpc", ""]),
    "--replay": st.one_of(st.integers(-2, 5), WORDS),
    "--seed": st.one_of(st.integers(-1, 2**65), WORDS),
}


@settings(max_examples=24, **SETTINGS)
@given(options=st.dictionaries(st.sampled_from(sorted(ROBUSTNESS_OPTIONS)), st.just(None),
                               max_size=3).flatmap(
    lambda keys: st.fixed_dictionaries({k: ROBUSTNESS_OPTIONS[k] for k in keys})))
def test_robustness_command_lines(options: dict[str, Any]) -> None:
    """Random options of ``robustness`` on the small set (sizes, workers, replays)."""
    path = WORK / "base_set.toml"
    path.write_text(_set_text(BASE_SET, {"piezo.wn": {"dist": "uniform", "relative": 0.1}}))
    args = ["robustness", "--set", str(path), "--out", str(WORK / "study_cli"), "-q"]
    for flag, value in options.items():
        if flag == "--samples" and isinstance(value, int) and 1 <= value <= 3:
            value = 1  # a valid count runs: keep it to one sample
        args += [flag, _arg(value)]
    if "--workers" not in options:
        args += ["--workers", "1"]
    case("robustness command line", args, [path])


SIZE_OPTIONS = {
    "--clamp-kN": st.one_of(NUMBERS, st.sampled_from([1e-9, 0.05, 0.1, 1e4, 2e4])),
    "--apply-time-s": st.one_of(NUMBERS, st.sampled_from([1e-9, 0.01])),
    "--supply-V": st.one_of(NUMBERS, st.sampled_from([1e-9, 0.5, 1.0])),
    "--gap-mm": st.lists(NUMBERS, min_size=1, max_size=3),
    "--max-verify": st.one_of(st.integers(-1, 1), WORDS),
}


@settings(max_examples=16, **SETTINGS)
@given(options=st.fixed_dictionaries({"--clamp-kN": SIZE_OPTIONS["--clamp-kN"]},
                                     optional={k: v for k, v in SIZE_OPTIONS.items()
                                               if k != "--clamp-kN"}))
def test_size_command_lines(options: dict[str, Any]) -> None:
    """Random targets of ``size`` (tiny, huge, NaN, in range); one verification at most."""
    args = ["size", "--out", str(WORK / "size")]
    options.setdefault("--apply-time-s", 0.2)
    options.setdefault("--max-verify", 1)
    for flag, value in options.items():
        args += [flag, *[_arg(v) for v in value]] if isinstance(value, list) else \
            [flag, _arg(value)]
    case("size command line", args)


# --- MAT and MDF4 bytes --------------------------------------------------------------------
def _step_log() -> dict[str, np.ndarray]:
    t = np.arange(400) * 1e-3
    u = np.where(t > 0.05, 10.0, 0.0)
    return {"time_s": t, "voltage_V": u, "force_kN": 0.03 * u}


def _mat_bytes() -> bytes:
    import io as _io

    import scipy.io

    buf = _io.BytesIO()
    scipy.io.savemat(buf, _step_log(), do_compression=True)
    return buf.getvalue()


def _mdf_bytes() -> bytes:
    asammdf = pytest.importorskip("asammdf")
    log = _step_log()
    mdf = asammdf.MDF(version="4.10")
    mdf.append([asammdf.Signal(log["voltage_V"], log["time_s"], name="voltage_V"),
                asammdf.Signal(log["force_kN"], log["time_s"], name="force_kN")])
    path = WORK / "whole.mf4"
    mdf.save(path, overwrite=True)
    mdf.close()
    return path.read_bytes()


@settings(max_examples=40, **SETTINGS)
@given(kind=st.sampled_from(["mat", "mf4"]), cut=st.floats(0.0, 1.0),
       flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 255)), max_size=8),
       junk=st.binary(max_size=64))
def test_mat_and_mdf4_bytes(kind: str, cut: float, flips: list[tuple[float, int]],
                            junk: bytes) -> None:
    """A real MAT (scipy's) or MDF4 (asammdf's) log, truncated, with bytes changed, or
    junk appended: ``identify`` reads it, refuses it in one line, or fits it."""
    data = bytearray(_mat_bytes() if kind == "mat" else _mdf_bytes())
    for where, value in flips:
        data[min(len(data) - 1, int(where * len(data)))] = value
    data = data[:max(0, int(cut * len(data)))] + bytearray(junk) if cut < 0.999 else \
        data + bytearray(junk)
    path = WORK / f"log.{kind}"
    path.write_bytes(bytes(data))
    import gc

    case("MAT/MDF4 bytes", ["identify", "--step", str(path), "--out", str(WORK / "id"), "-q"],
         [path])
    gc.collect()  # what a damaged file left is collected inside the case's family


# --- FMU call sequences --------------------------------------------------------------------
@pytest.fixture(scope="module")
def fmu_paths(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    pytest.importorskip("fmpy")
    from twostage.export.fmu import build_fmu
    from twostage.params import RigParams

    folder = tmp_path_factory.mktemp("campaign-fmus")
    out = {}
    for what in ("plant", "actuator", "controller"):
        out[what] = folder / f"{what}.fmu"
        out[what].write_bytes(build_fmu(what, RigParams()))  # type: ignore[arg-type]
    return out


CALLS = st.lists(st.one_of(
    st.tuples(st.just("set"), st.integers(0, 3), st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from([math.nan, math.inf, -math.inf, 1e308, 1.0, 5.0, 0.0]))),
    st.tuples(st.just("step"), st.sampled_from(["next", "same", "back", "nan", "big", "zero",
                                                "negative", "half"]), st.just(0.0))),
    min_size=1, max_size=12)


@settings(max_examples=40, **SETTINGS)
@given(what=st.sampled_from(["plant", "actuator", "controller"]), calls=CALLS)
def test_fmu_call_sequences(fmu_paths: dict[str, Path], what: str,
                            calls: list[tuple[str, Any, Any]]) -> None:
    """Random fmi2SetReal / fmi2DoStep sequences through FMPy: NaN and huge inputs, frozen,
    backward, NaN, zero and huge steps. Every call returns fmi2OK or fmi2Error (raised
    by FMPy), never a crash; after any of them the outputs are finite numbers."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    OUTCOMES.setdefault("FMU call sequence", {})
    md = read_model_description(str(fmu_paths[what]))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu_paths[what])),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    outputs = [v.valueReference for v in md.modelVariables
               if v.causality == "output" and v.type == "Real"]
    t, dt = 0.0, 1e-3
    try:
        for call, a, value in calls:
            try:
                if call == "set":
                    fmu.setReal([inputs[a % len(inputs)]], [float(value)])
                else:
                    start, h = {"next": (t, dt), "same": (t - dt, dt), "back": (t - 5 * dt, dt),
                                "nan": (math.nan, dt), "big": (t, 1e6), "zero": (t, 0.0),
                                "negative": (t, -dt), "half": (t, dt / 2)}[a]
                    fmu.doStep(start, h)
                    t = start + h
                outcome = "result"
            except FMICallException:
                outcome = "clean error"
            tally = OUTCOMES["FMU call sequence"]
            tally[outcome] = tally.get(outcome, 0) + 1
            values = fmu.getReal(outputs)
            assert all(math.isfinite(v) for v in values), (what, calls, values)
    finally:
        fmu.terminate()
        fmu.freeInstance()


# --- disk faults ---------------------------------------------------------------------------
@settings(max_examples=16, **SETTINGS)
@given(limit=st.sampled_from([0, 1, 100, 4096, 50_000, 10**6]),
       command=st.sampled_from(["csv", "json", "out", "identify", "sweep"]))
def test_disk_faults_under_a_file_size_limit(file_size_limit: Any, limit: int,
                                             command: str) -> None:
    """``ulimit -f`` at random sizes: each command finishes or says which file it could not
    write, and leaves no temporary (``.NAME.XXXXXXXX.part``) and no truncated file."""
    from twostage.files import TEMPORARY

    out = WORK / "disk"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    spec = WORK / "disk_spec.toml"
    spec.write_text('[sweep]\nname = "d"\nsampling = "random"\nsamples = 2\n[parameters]\n'
                    '"piezo.wn" = { low = 900.0, high = 1100.0 }\n[scenario]\n'
                    'kind = "step"\nduration = 0.05\nt_step = 0.01\n')
    log = WORK / "disk_log.csv"
    t = np.arange(400) * 1e-3
    log.write_text("time_s,voltage_V,force_kN\n" + "".join(
        f"{a!r},{10.0 if a > 0.05 else 0.0},{0.3 if a > 0.05 else 0.0}\n" for a in t))
    args = {"csv": ["simulate", "--duration-s", "0.2", "--csv", str(out / "run.csv")],
            "json": ["simulate", "--duration-s", "0.2", "--json", str(out / "run.json")],
            "out": ["simulate", "--duration-s", "0.2", "--out", str(out / "o")],
            "identify": ["identify", "--step", str(log), "--out", str(out / "id")],
            "sweep": ["sweep", str(spec), "--out", str(out / "sw"), "--workers", "1"]}[command]
    with file_size_limit(limit):
        case("disk fault (ulimit -f)", [*args, "-q"], [spec, log])
    left = [p for p in out.rglob("*") if TEMPORARY.match(p.name)]
    assert not left, left
    for p in out.rglob("*.json"):
        import json

        json.loads(p.read_text())  # a JSON file that is there is whole


# --- plug-ins that raise or exit -----------------------------------------------------------
BEHAVIOURS = st.sampled_from([
    "raise RuntimeError('boom')", "raise KeyError('k')", "raise ZeroDivisionError",
    "raise SystemExit(0)", "raise SystemExit(3)", "import sys; sys.exit('bye')",
    "raise ValueError", "return float('nan')", "return 'volts'", "return None",
    "return 1e308", "raise RecursionError", "raise NotImplementedError"])


@settings(max_examples=20, **SETTINGS)
@given(behaviour=BEHAVIOURS, where=st.sampled_from(["step", "reset", "init"]),
       after=st.integers(0, 30), command=st.sampled_from(["simulate", "engage", "sweep"]))
def test_plugins_that_raise_or_exit(behaviour: str, where: str, after: int,
                                    command: str) -> None:
    """A plug-in whose step, reset or constructor raises, exits or returns nonsense after a
    few calls: one line (or a fault row in a sweep), never a traceback or a silent exit."""
    import importlib
    import sys

    body = {"step": f"        self.n += 1\n        if self.n > {after}:\n"
                    f"            {behaviour}\n        return 1.0\n",
            "reset": "        return 1.0\n", "init": "        return 1.0\n"}[where]
    code = ("class P:\n    horizon = 2\n"
            "    def __init__(self, rig):\n        self.n = 0\n"
            + (f"        {behaviour}\n" if where == "init" else "")
            + "    def reset(self):\n        self.n = 0\n"
            + (f"        {behaviour}\n" if where == "reset" else "")
            + "    def step(self, force, reference):\n" + body)
    folder = WORK / "plugins"
    folder.mkdir(exist_ok=True)
    (folder / "campaign_plugin.py").write_text(code)
    if str(folder) not in sys.path:
        sys.path.insert(0, str(folder))
    sys.modules.pop("campaign_plugin", None)
    importlib.invalidate_caches()
    from twostage.control.plugin import plugin_entry

    plugin_entry.cache_clear()  # the module is new each case
    name = "campaign_plugin:P"
    spec = WORK / "plugin_spec.toml"
    spec.write_text('[sweep]\nname = "p"\nsampling = "random"\nsamples = 2\n[parameters]\n'
                    '"piezo.wn" = { low = 900.0, high = 1100.0 }\n[scenario]\nkind = "step"'
                    f'\nduration = 0.05\nt_step = 0.01\ncontroller = "{name}"\n')
    shutil.rmtree(WORK / "plugin_sweep", ignore_errors=True)
    args = {"simulate": ["simulate", "--controller", name, "--duration-s", "0.05"],
            "engage": ["simulate", "--scenario", "engage", "--target-force-kN", "3",
                       "--controller", name],
            "sweep": ["sweep", str(spec), "--out", str(WORK / "plugin_sweep"),
                      "--workers", "1"]}[command]
    case("plug-in that raises or exits", [*args, "-q"], [spec])


def test_the_held_out_families_and_their_outcomes() -> None:
    """The table of the closing note: the cases each family declares, and (run in one
    process, ``-p no:xdist``) what they gave. Every outcome is a clean error or a result:
    a traceback, a wrong exit or a modified input fails its case above."""
    declared = {name: fn._hypothesis_internal_use_settings.max_examples
                for name, fn in globals().items()
                if name.startswith("test_") and hasattr(fn, "_hypothesis_internal_use_settings")}
    print("\nheld-out families declared:", declared, "total", sum(declared.values()))
    print(f"{'family':34s} {'cases':>6s} {'clean error':>12s} {'result':>7s}")
    for family, tally in sorted(OUTCOMES.items()):
        print(f"{family:34s} {sum(tally.values()):6d} {tally.get('clean error', 0):12d} "
              f"{tally.get('result', 0):7d}")
    assert sum(declared.values()) >= 180, declared
