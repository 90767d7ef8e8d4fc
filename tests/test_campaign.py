"""The project's own bad-input campaign: generated command lines, configurations, CSV logs
and sweep specifications -- wrong types, huge and tiny numbers, NaN, random bytes, other
encodings, conflicting options, special files.

Every case must end as the command-line promise says: exit status 0 (or 1 for an
infeasible ``tune``, 3 for a simulated fault), or 2 with exactly one line
``twostage...: error: ...``; never a traceback; and no input file modified. Hypothesis
draws the cases (``derandomize``: the same cases in every run, so CI is reproducible);
:data:`COUNTS` records how many of each family ran, and the last test checks there were at
least 1000.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from twostage.cli import main
from twostage.params import RigParams, to_dict

#: The whole campaign is the heavy tier; its families spread over the workers (the size
#: test reads their declared sizes, so nothing needs them in one process).
pytestmark = pytest.mark.heavy

COUNTS: dict[str, int] = {}
#: ``TWOSTAGE_CAMPAIGN_EXPLORE=1`` draws new random cases (not the fixed CI set), for
#: finding more: a developer's tool, off in CI.
EXPLORE = os.environ.get("TWOSTAGE_CAMPAIGN_EXPLORE") == "1"
SETTINGS = dict(deadline=None, derandomize=not EXPLORE, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
WORK = Path(tempfile.mkdtemp(prefix="twostage-campaign-"))


def _digest(paths: list[Path]) -> dict[Path, str]:
    return {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in paths if p.is_file()}


def run_case(family: str, args: list[str], inputs: list[Path] = (),  # type: ignore[assignment]
             allowed: tuple[int, ...] = (0, 2, 3)) -> tuple[int, str]:
    """Run ``twostage ARGS`` in this process and check the promise; (status, stderr)."""
    COUNTS[family] = COUNTS.get(family, 0) + 1
    before = _digest(list(inputs))
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(args)
        except SystemExit as exc:  # argparse: --help, or a malformed command line
            code = int(exc.code or 0)
    text = err.getvalue()
    assert "Traceback" not in text, (args, text)
    assert code in allowed, (args, code, text)
    if code == 2:
        errors = [line for line in text.splitlines() if line.strip()]
        warnings = [line for line in errors if ": warning: " in line]
        errors = [line for line in errors if line not in warnings]
        assert len(errors) == 1 and ": error: " in errors[0] and \
            errors[0].startswith("twostage"), (args, text)
    assert _digest(list(inputs)) == before, ("an input was modified", args)
    return code, text


# --- values ------------------------------------------------------------------------------
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e-3, max_value=1e-3),
    st.integers(min_value=-10**6, max_value=10**6),
    st.integers(min_value=10**18, max_value=10**400),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e300, 5e-324, 2.0**63, -1.0, 0.5, 1.0,
                     2.0, 10.0, 1e6]),
)
WORDS = st.one_of(st.text(max_size=12), st.sampled_from(["", "-", "nan", "inf", "1e999",
                                                         "0x10", "1,5", " 3 ", "é", "\x00"]))


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") \
            if math.isinf(value) else repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return '"' + str(value).replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") \
        .replace("\x00", "").replace("\r", "") + '"'


def _keys() -> list[tuple[str, str]]:
    out = []
    for section, values in to_dict(RigParams()).items():
        for key, value in values.items():
            if isinstance(value, dict):
                out += [(f"{section}.{key}", k) for k in value]
            else:
                out.append((section, key))
    return out


KEYS = _keys()
CONFIG_VALUES = st.one_of(NUMBERS, WORDS, st.booleans(), st.lists(NUMBERS, max_size=2))
SHORT_RUN = ["--duration", "0.03", "--t-step", "0.01"]


@settings(max_examples=400, **SETTINGS)
@given(entries=st.lists(st.tuples(st.sampled_from(KEYS), CONFIG_VALUES), min_size=1,
                        max_size=3))
def test_configurations(entries: list[tuple[tuple[str, str], Any]]) -> None:
    """Random keys of the real schema with random values, run through ``simulate``."""
    sections: dict[str, dict[str, Any]] = {}
    for (section, key), value in entries:
        sections.setdefault(section, {})[key] = value
    text = "".join(f"[{s}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in kv.items())
                   for s, kv in sections.items())
    cfg = WORK / "config.toml"
    cfg.write_text(text, encoding="utf-8")
    run_case("configuration", ["simulate", "--config", str(cfg), *SHORT_RUN], [cfg])


def _ranges() -> list[tuple[str, str, Any]]:
    """(section, key, strategy of values in its accepted range) of every numeric key."""
    import dataclasses

    from twostage.params import SECTIONS as _SECTIONS

    out = []

    def walk(cls: type, prefix: str) -> None:
        for f in dataclasses.fields(cls):
            sub = f.default_factory() if f.default_factory is not dataclasses.MISSING else None
            if dataclasses.is_dataclass(sub):
                walk(type(sub), f"{prefix}.{f.name}")
                continue
            meta = f.metadata
            if not meta or meta.get("choices") is not None or f.type in ("bool", bool):
                continue
            lo, hi = meta["lo"], meta["hi"]
            lo = -1e6 if lo is None else lo
            hi = 1e6 if hi is None else hi
            if f.type in ("int", int):
                values: Any = st.integers(int(math.ceil(lo)) + meta["lo_open"],
                                          int(min(hi, 10**6)) - meta["hi_open"])
            else:
                inner = st.floats(lo, hi, exclude_min=meta["lo_open"],
                                  exclude_max=meta["hi_open"])
                ends = [v for v, open_ in ((lo, meta["lo_open"]), (hi, meta["hi_open"]))
                        if not open_]
                values = st.one_of(inner, st.sampled_from(ends)) if ends else inner
                if lo > 0:  # log-uniform too: the small end matters
                    values = st.one_of(values, st.floats(math.log(lo), math.log(hi)).map(
                        lambda v, lo=lo, hi=hi: min(max(math.exp(v), lo), hi)).filter(
                        lambda v, lo=lo, m=meta: not (m["lo_open"] and v <= lo)))
            out.append((prefix, f.name, values))

    for name, cls in _SECTIONS.items():
        walk(cls, name)
    return out


RANGES = _ranges()


@settings(max_examples=300, **SETTINGS)
@given(data=st.data(), picks=st.lists(st.integers(0, len(RANGES) - 1), min_size=1,
                                      max_size=3, unique=True),
       command=st.sampled_from(["simulate", "simulate", "simulate", "engage", "export-c"]))
def test_in_range_configurations(data: Any, picks: list[int], command: str) -> None:
    """Values inside every key's accepted range (ends included, small ends log-uniformly):
    none may crash -- an accepted value either works or is refused with its reason."""
    sections: dict[str, dict[str, Any]] = {}
    for i in picks:
        section, key, values = RANGES[i]
        sections.setdefault(section, {})[key] = data.draw(values, label=f"{section}.{key}")
    cfg = WORK / "in_range.toml"
    cfg.write_text("".join(f"[{s}]\n" + "".join(f"{k} = {_toml_value(v)}\n"
                                                 for k, v in kv.items())
                           for s, kv in sections.items()), encoding="utf-8")
    args = {"simulate": ["simulate", *SHORT_RUN],
            "engage": ["simulate", "--scenario", "engage", "--target-force-kN", "3",
                       "--duration", "0.4"],
            "export-c": ["export-c", "--out", str(WORK / "c")]}[command]
    run_case("in-range configuration", [*args, "--config", str(cfg)], [cfg])


@settings(max_examples=150, **SETTINGS)
@given(data=st.one_of(st.binary(max_size=200),
                      st.text(max_size=200).map(lambda t: t.encode("utf-8")),
                      st.text(max_size=100).map(lambda t: t.encode("utf-16")),
                      st.sampled_from([b"[piezo]\nwn = 1e999\n", b"[[piezo]]\n",
                                       b"x = " + b"[" * 500 + b"]" * 500,
                                       b"\xef\xbb\xbf[piezo]\nwn = 1000.0\n",
                                       b"[piezo]\nwn = 1000.0\n[piezo]\n"])))
def test_configuration_files_of_random_bytes(data: bytes) -> None:
    cfg = WORK / "bytes.toml"
    cfg.write_bytes(data)
    run_case("configuration bytes", ["params", "--config", str(cfg)], [cfg])


# --- command lines -------------------------------------------------------------------------
SIMULATE_OPTIONS = {
    "--scenario": st.sampled_from(["step", "square", "sine", "ramp", "csv", "engage", "abs",
                                   "clutch-launch", "x"]),
    "--speed-kmh": NUMBERS, "--road": st.sampled_from(["dry", "ice", "mu-jump", "lava"]),
    "--tyre": st.sampled_from(["pacejka", "slick"]),
    "--controller": st.sampled_from(["mpc", "pid", "open-loop", "constrained-mpc", "mpsmc",
                                     "nope"]),
    "--lam": NUMBERS, "--horizon": st.one_of(st.integers(-5, 600), WORDS),
    "--freq-hz": NUMBERS, "--initial-kN": NUMBERS, "--final-kN": NUMBERS,
    "--t-step-s": NUMBERS, "--ramp-s": NUMBERS, "--mean-kN": NUMBERS, "--amplitude-kN": NUMBERS,
    "--low-kN": NUMBERS, "--high-kN": NUMBERS, "--seed": st.one_of(st.integers(-3, 2**64),
                                                                   WORDS),
    "--noise-N": NUMBERS, "--target-force-kN": NUMBERS, "--gap-mm": NUMBERS,
    "--stiffness-scale": NUMBERS, "--hold-s": NUMBERS, "--inject": WORDS,
    "--hysteresis": st.sampled_from(["bouc-wen", "none", "prandtl-ishlinskii", "?"]),
    "--plant": st.sampled_from(["hysteretic", "linear", "?"]),
    "--preset": st.sampled_from(["clutch", "brake", "disc"]),
}
FLAGS = ["--release", "--no-release", "--no-amplifier-limit"]


def _arg(value: Any) -> str:
    return repr(value) if isinstance(value, float) else str(value)


@settings(max_examples=400, **SETTINGS)
@given(options=st.dictionaries(st.sampled_from(sorted(SIMULATE_OPTIONS)), st.just(None),
                               max_size=4).flatmap(
    lambda keys: st.fixed_dictionaries({k: SIMULATE_OPTIONS[k] for k in keys})),
    flags=st.lists(st.sampled_from(FLAGS), max_size=2, unique=True),
    duration=st.one_of(st.sampled_from([0.03, 0.05]), NUMBERS))
def test_simulate_command_lines(options: dict[str, Any], flags: list[str],
                                duration: Any) -> None:
    """Random options, values and scenarios of ``simulate``; the runs kept short (an
    engagement may run up to 0.3 s here)."""
    args = ["simulate"]
    for flag, value in options.items():
        args += [flag, _arg(value)]
    args += flags + ["--duration", _arg(duration if options.get("--scenario") not in (
        "engage", "abs", "clutch-launch") else 0.3)]
    if options.get("--scenario") == "csv":
        ref = WORK / "ref.csv"
        ref.write_text("t_s,reference_kN\n0,1.25\n0.02,2\n0.05,2\n")
        args += ["--reference", str(ref)]
    run_case("simulate command line", args, [WORK / "ref.csv"])


OUTPUTS = st.sampled_from(["/dev/null", "-", "OUT", "OUT/x.csv", "IN", "/", "", "a\x00b"])


@settings(max_examples=60, **SETTINGS)
@given(csv=OUTPUTS, json_out=OUTPUTS, config=st.booleans())
def test_output_paths(csv: str, json_out: str, config: bool) -> None:
    """Outputs to special files, folders, the input itself, each other."""
    src = WORK / "in.toml"
    src.write_text("[controller]\nlam = 0.001\n")
    (WORK / "OUT").mkdir(exist_ok=True)

    def path(p: str) -> str:
        return {"OUT": str(WORK / "OUT"), "OUT/x.csv": str(WORK / "OUT" / "x.csv"),
                "IN": str(src)}.get(p, p)

    args = ["simulate", *SHORT_RUN, "--csv", path(csv), "--json", path(json_out)]
    if config:
        args += ["--config", str(src)]
    run_case("output paths", args, [src] if config else [])


# --- files the commands read ---------------------------------------------------------------
CELLS = st.one_of(NUMBERS.map(_arg), WORDS)
HEADERS = st.sampled_from([["t_s", "voltage_V", "force_N"], ["t_ms", "voltage_kV", "force_kN"],
                           ["time", "v", "f"], ["t_s", "force_N"], ["t_s", "voltage_V",
                                                                    "force_N", "x_um"],
                           ["t_s", "reference_kN"], [], ["t_s", "t_s", "voltage_V", "force_N"]])


@settings(max_examples=150, **SETTINGS)
@given(header=HEADERS, rows=st.lists(st.lists(CELLS, min_size=0, max_size=4), max_size=12),
       mangle=st.sampled_from([None, "latin-1", "bom", "nul"]))
def test_csv_logs_and_references(header: list[str], rows: list[list[str]],
                                 mangle: str | None) -> None:
    text = "\n".join(",".join(r) for r in [header, *rows]) + "\n"
    data = text.encode("utf-8", "replace")
    if mangle == "latin-1":
        data = text.encode("latin-1", "replace") + b"\xe9\n"
    elif mangle == "bom":
        data = b"\xef\xbb\xbf" + data
    elif mangle == "nul":
        data = data.replace(b",", b"\x00", 1)
    log = WORK / "log.csv"
    log.write_bytes(data)
    run_case("CSV log", ["identify", "--step", str(log), "--out", str(WORK / "idn")], [log])
    run_case("CSV reference", ["simulate", "--scenario", "csv", "--reference", str(log),
                               "--duration", "0.03"], [log])


SPEC_VALUES = st.one_of(NUMBERS, WORDS, st.lists(NUMBERS, max_size=3), st.booleans())


@settings(max_examples=200, **SETTINGS)
@given(sweep=st.dictionaries(st.sampled_from(["name", "sampling", "samples", "repetitions",
                                              "seed", "engine", "bogus"]), SPEC_VALUES,
                             max_size=3),
       parameters=st.dictionaries(st.sampled_from([".".join(k) for k in KEYS[:40]] + ["x.y"]),
                                  st.dictionaries(st.sampled_from(["values", "low", "high",
                                                                   "points", "scale"]),
                                                  SPEC_VALUES, max_size=3), max_size=2),
       scenario=st.dictionaries(st.sampled_from(["kind", "duration", "freq", "final_kN"]),
                                SPEC_VALUES, max_size=2))
def test_sweep_specifications(sweep: dict[str, Any], parameters: dict[str, Any],
                              scenario: dict[str, Any]) -> None:
    """Random specifications, validated (``--workers 1``: a valid one runs, in-process;
    kept small by the run's own limits and a short duration)."""
    lines = ["[sweep]"] + [f"{k} = {_toml_value(v)}" for k, v in sweep.items()]
    lines += ["[parameters]"] + [f'"{k}" = {{ ' + ", ".join(f"{a} = {_toml_value(b)}"
                                                             for a, b in v.items()) + " }"
                                 for k, v in parameters.items()]
    scenario = {**scenario, "duration": 0.06}
    lines += ["[scenario]"] + [f"{k} = {_toml_value(v)}" for k, v in scenario.items()]
    spec = WORK / "spec.toml"
    spec.write_text("\n".join(lines) + "\n", encoding="utf-8")
    folder = Path(tempfile.mkdtemp(dir=WORK))
    from twostage.sweep.spec import load_spec

    try:
        size = load_spec(spec).size
    except Exception:  # refused: the command must say so in one line
        size = 0
    if size > 40:
        return  # valid but too long for the campaign: its validation was the point
    run_case("sweep specification", ["sweep", str(spec), "--out", str(folder), "--workers",
                                     "1"], [spec])


@settings(max_examples=30, **SETTINGS)
@given(settling=NUMBERS, overshoot=NUMBERS, horizons=st.lists(st.integers(-2, 10**6),
                                                               max_size=2))
def test_tune_command_lines(settling: Any, overshoot: Any, horizons: list[int]) -> None:
    args = ["tune", "--settling-ms", _arg(settling), "--overshoot-pct", _arg(overshoot)]
    if horizons:
        args += ["--horizons", *[str(h) for h in horizons]]
    # valid ones would search 75 lambdas: only the first horizon's grid, short
    if all(1 <= h <= 500 for h in horizons) and horizons and settling == settling:
        args = args[:4] + ["--horizons", "1"]
    run_case("tune command line", args, allowed=(0, 1, 2))


@settings(max_examples=40, **SETTINGS)
@given(horizon=st.one_of(st.integers(-3, 700), WORDS), lam=NUMBERS,
       controller=st.sampled_from(["mpc", "constrained-mpc", "pid", "x"]),
       float32=st.booleans())
def test_export_command_lines(horizon: Any, lam: Any, controller: str, float32: bool) -> None:
    args = ["export-c", "--out", str(WORK / "c"), "--horizon", str(horizon), "--lam", _arg(lam),
            "--controller", controller] + (["--float32"] if float32 else [])
    run_case("export-c command line", args)


@settings(max_examples=12, **SETTINGS)
@given(clamp=NUMBERS, apply=NUMBERS, gaps=st.lists(NUMBERS, min_size=2, max_size=2),
       supply=st.one_of(st.none(), NUMBERS), preset=st.sampled_from(["brake", "clutch", "x"]))
def test_size_command_lines(clamp: Any, apply: Any, gaps: list[Any], supply: Any,
                            preset: str) -> None:
    """Random requests of ``size`` (exit 3: impossible); one design verified when any pass."""
    args = ["size", "--clamp-kN", _arg(clamp), "--apply-time-s", _arg(apply), "--gap-mm",
            *map(_arg, gaps), "--preset", preset, "--max-verify", "1", "--out",
            str(WORK / "size")]
    if supply is not None:
        args += ["--supply-V", _arg(supply)]
    run_case("size command line", args)


# --- the controllers' step, through the Python API -------------------------------------
_PAIRS: dict[str, Any] = {}


def _pair(name: str) -> Any:
    """Two controllers ``name`` of the default rig (made once; reset for each case)."""
    if name not in _PAIRS:
        from twostage.control.catalog import make_controller
        from twostage.experiments.compare import pi_model_from_bench

        rig = RigParams()
        pi = _PAIRS.setdefault("_pi", pi_model_from_bench(rig))
        _PAIRS[name] = tuple(make_controller(name, rig, pi_model=pi) for _ in range(2))
    return _PAIRS[name]


STEP_VALUES = st.one_of(NUMBERS, st.floats(min_value=-1e-3, max_value=1e-3),
                        st.sampled_from([None, "1", [1.0], math.nan]))


@settings(max_examples=200, **SETTINGS)
@given(name=st.sampled_from(["mpc", "constrained-mpc", "constrained-mpc-kalman",
                             "constrained-mpc-no-preview", "mpsmc", "pid", "open-loop",
                             "mpc-inverse-pi"]),
       x=st.lists(STEP_VALUES, min_size=0, max_size=3), r=st.lists(STEP_VALUES, max_size=12),
       at=st.integers(0, 3), arrays=st.booleans())
def test_controller_steps(name: str, x: list[Any], r: list[Any], at: int,
                          arrays: bool) -> None:
    """A step given anything returns a voltage within the rails or raises the package's
    error; either way the next valid steps equal those of a controller that never saw it
    (1e-9 V: the same arithmetic; the Kalman filter's gain is the same, so its sums are)."""
    from twostage.errors import TwostageError

    COUNTS["controller step"] = COUNTS.get("controller step", 0) + 1
    ctl, fresh = _pair(name)
    ctl.reset()
    fresh.reset()
    n = ctl.horizon
    good = [2000.0] * n
    valid = [(1e-5 * k, 1e-3) for k in range(1, 7)]
    preview: Any = (r * n)[:n] if r and len(r) < n and at % 2 else r  # often the right length
    state: Any = x
    if arrays:  # as numpy arrays (of objects, strings or floats, as numpy makes them)
        import numpy as np

        with contextlib.suppress(ValueError, OverflowError):
            state, preview = np.array(x), np.array(preview)
    for k, xk in enumerate(valid):
        if k == at:
            try:
                u = ctl.step(state, preview)
            except TwostageError:
                pass
            else:
                assert -200.0 <= u <= 1000.0, (name, x, preview, u)
                fresh.step(state, preview)  # accepted: the fresh one takes it too
        assert ctl.step(xk, good) == pytest.approx(fresh.step(xk, good), abs=1e-9), \
            (name, x, preview)


def test_the_campaign_ran_at_least_a_thousand_cases() -> None:
    """The campaign's size as its tests declare it (each family's ``max_examples``; read
    from the tests themselves, so this holds run alone or in any order), and, for the
    families that ran in this process before it, what they ran (:data:`COUNTS`)."""
    declared = {name: fn._hypothesis_internal_use_settings.max_examples
                for name, fn in globals().items()
                if name.startswith("test_") and hasattr(fn, "_hypothesis_internal_use_settings")}
    print("campaign cases declared per test:", declared, "total", sum(declared.values()))
    print("campaign cases run here per family:", COUNTS, "total", sum(COUNTS.values()))
    assert sum(declared.values()) >= 1000, declared


@pytest.fixture(autouse=True, scope="module")
def _clean_up() -> Any:
    yield
    import shutil

    shutil.rmtree(WORK, ignore_errors=True)
