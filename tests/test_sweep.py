"""Sweeps: specification checks, expansion, rows equal to single runs, kill-and-resume, Dask."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import twostage as ts
from twostage.errors import ParameterError
from twostage.sim.loop import make_plant
from twostage.sim.references import Sine
from twostage.sweep.run import rigs, run_scenario, run_sweep
from twostage.sweep.spec import parse_spec, scenarios

SPEC = {
    "sweep": {"name": "t", "sampling": "grid", "repetitions": 2, "seed": 4},
    "parameters": {"piezo.wn": {"low": 900.0, "high": 1300.0, "points": 3},
                   "sensor.noise_std": {"values": [1.0, 10.0]}},
    "scenario": {"kind": "sine", "freq": 10.0, "duration": 0.2},
    "criteria": {"rms_error_pct": 22.0},
}


@pytest.mark.parametrize("change, message", [
    ({"extra": {}}, "unknown sections"),
    ({"sweep": {"sampling": "sobol"}}, "sampling = 'sobol': accepted grid, random, lhs"),
    ({"parameters": {"piezo.nope": {"values": [1.0]}}}, "the rig has no such parameter"),
    ({"parameters": {"piezo.wn": {"low": 2.0, "high": 1.0, "points": 3}}},
     "low = 2.0 must be below high = 1.0"),
    ({"parameters": {"piezo.zeta": {"values": [-1.0]}}}, "piezo.zeta = -1.0 is out of range"),
    ({"parameters": {"piezo.wn": {"low": 1.0, "high": 2.0}}}, "a grid needs values"),
    ({"parameters": {"piezo.wn": {"values": ["fast"]}}}, "expected a finite number"),
    ({"scenario": {"kind": "chirp"}}, "kind = 'chirp': accepted"),
    ({"criteria": {"speed": 1.0}}, "'speed': accepted"),
])
def test_bad_specifications_name_the_key(change, message) -> None:  # type: ignore[no-untyped-def]
    data = {k: dict(v) for k, v in SPEC.items()}
    for section, value in change.items():
        data[section] = value
    with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
        parse_spec(data)


def test_expansion_grid_and_latin_hypercube() -> None:
    spec = parse_spec(SPEC)
    sc = scenarios(spec)
    assert spec.size == len(sc) == 3 * 2 * 2
    assert [s.id for s in sc] == list(range(12))
    assert len({s.seed for s in sc}) == 12  # every repetition its own noise
    lhs = parse_spec({**SPEC, "sweep": {"sampling": "lhs", "samples": 20, "seed": 7},
                      "parameters": {"piezo.wn": {"low": 900.0, "high": 1300.0}}})
    a, b = scenarios(lhs), scenarios(lhs)
    assert [s.values for s in a] == [s.values for s in b]  # deterministic in the seed
    wn = np.sort([s.values["piezo.wn"] for s in a])
    strata = np.floor((wn - 900.0) / 400.0 * 20).astype(int)
    assert list(strata) == list(range(20))  # one sample per stratum: a Latin hypercube


def test_a_row_equals_the_single_run_it_stands_for() -> None:
    spec = parse_spec(SPEC)
    sc = scenarios(spec)[7]
    row = run_scenario(spec, sc)
    nominal, true = rigs(spec, sc)
    assert true.piezo.wn == sc.values["piezo.wn"] and nominal.piezo.wn == 1113.0
    import dataclasses

    meas = dataclasses.replace(nominal, sensor=true.sensor, simulation=true.simulation)
    res = ts.simulate(meas, ts.MPC.from_rig(nominal), Sine(mean=3000.0, amplitude=1000.0,
                                                            freq=10.0), duration=0.2,
                      plant=make_plant(true), seed=sc.seed)
    m = res.metrics()
    assert row["rms_error_pct"] == m["rms_error_pct"]  # the same engine: identical
    assert row["meets_spec"] == (m["rms_error_pct"] <= 22.0)


def _write_spec(path: Path, duration: float, points: int, engine: str = "single") -> Path:
    path.write_text(f"""
[sweep]
name = "kill"
sampling = "grid"
seed = 2
engine = "{engine}"
[parameters]
"piezo.zeta" = {{ low = 0.5, high = 1.0, points = {points} }}
[scenario]
kind = "step"
duration = {duration}
""")
    return path


@pytest.mark.heavy
def test_a_killed_sweep_resumes_with_every_scenario_exactly_once(tmp_path: Path) -> None:
    spec_path = _write_spec(tmp_path / "spec.toml", duration=0.3, points=40)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "twostage.cli", "sweep", str(spec_path),
                             "--out", str(out), "--workers", "1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "parts").glob("part-*.parquet"))) < 3:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)  # mid-way, possibly inside a write
    proc.wait()
    assert not (out / "results.parquet").exists()
    before = {p.name for p in (out / "parts").glob("part-*.parquet")}
    assert 3 <= len(before) < 40
    from twostage.sweep.spec import load_spec

    final = run_sweep(load_spec(spec_path), out, progress=False)
    ids = pq.read_table(final).column("id").to_pylist()
    assert ids == list(range(40))  # every scenario, exactly once, in order
    assert before <= {p.name for p in (out / "parts").glob("part-*.parquet")}  # kept
    assert not list((out / "parts").glob(".part-*"))


@pytest.mark.heavy
def test_dask_local_cluster_gives_identical_parquet(tmp_path: Path) -> None:
    from twostage.sweep.spec import load_spec

    spec = load_spec(_write_spec(tmp_path / "spec.toml", duration=0.15, points=6,
                                 engine="batch"))
    local = pq.read_table(run_sweep(spec, tmp_path / "local", progress=False, chunk=2))
    dask = pq.read_table(run_sweep(spec, tmp_path / "dask", backend="dask", workers=2,
                                   progress=False, chunk=2))
    assert local.schema.equals(dask.schema) and local.num_rows == dask.num_rows == 6
    for name in local.column_names:  # identical values, NaN where a metric does not apply
        a, b = local.column(name).to_pylist(), dask.column(name).to_pylist()
        if local.schema.field(name).type == "double":
            assert np.array_equal(np.array(a, float), np.array(b, float), equal_nan=True), name
        else:
            assert a == b, name


@pytest.mark.heavy
def test_cli_sweep_writes_results_and_summary(tmp_path: Path) -> None:
    spec = tmp_path / "spec.toml"
    import tomllib  # noqa: F401  (the spec is TOML; written by hand here)

    spec.write_text("""
[sweep]
sampling = "grid"
[parameters]
"piezo.wn" = { values = [1000.0, 1200.0] }
"piezo.zeta" = { values = [0.6, 0.9] }
[scenario]
kind = "sine"
freq = 5.0
duration = 0.2
""")
    from twostage.cli import main

    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "2"]) == 0
    for name in ("results.parquet", "summary.html", "summary.json", "figures/heatmap.png",
                 "figures/histograms.png"):
        assert (tmp_path / "o" / name).stat().st_size > 100
    assert pq.read_table(tmp_path / "o" / "results.parquet").num_rows == 4


def test_batch_engine_equals_single_runs() -> None:
    # Twelve scenarios with every hysteresis model, the amplifier on and off, steps and
    # sines, simulated together: forces and voltages equal the single runs to rounding
    # (measured 2e-12 N and 6e-13 V; required 1e-9).
    from twostage.sim.batch import simulate_batch
    from twostage.sim.references import Step

    nom = ts.RigParams()
    rng = np.random.default_rng(0)
    rigs_ = [nom.replace_dotted({
        "piezo.wn": float(rng.uniform(900, 1300)), "piezo.zeta": float(rng.uniform(0.5, 1.0)),
        "hysteresis.model": ["bouc-wen", "none", "prandtl-ishlinskii"][i % 3],
        "amplifier.enabled": bool(i % 4 != 1)}) for i in range(12)]
    refs = [Sine(mean=3000.0, amplitude=1000.0, freq=10.0) if i % 2 else
            Step(initial=1250.0, final=3500.0, t_step=0.05) for i in range(12)]
    batch = simulate_batch(rigs_, [nom] * 12, refs, duration=0.3, seeds=list(range(12)))
    for i in range(12):
        one = ts.simulate(nom, ts.MPC.from_rig(nom), refs[i], duration=0.3,
                          plant=make_plant(rigs_[i]), seed=i)
        assert np.max(np.abs(one.force - batch.force[i])) < 1e-9
        assert np.max(np.abs(one.voltage - batch.voltage[i])) < 1e-9


def test_batch_rows_equal_single_rows() -> None:
    from twostage.sweep.run import run_chunk

    spec = parse_spec({"sweep": {"sampling": "random", "samples": 16, "seed": 3},
                       "parameters": {"piezo.wn": {"low": 900.0, "high": 1300.0},
                                      "hysteresis.bouc_wen.alpha": {"low": 0.1, "high": 0.4},
                                      "sensor.noise_std": {"low": 1.0, "high": 20.0}},
                       "scenario": {"kind": "sine", "freq": 10.0, "duration": 0.3}})
    sc = scenarios(spec)
    single, batch = run_chunk(spec, sc, "single"), run_chunk(spec, sc, "batch")
    for a, b in zip(single, batch):
        assert a.keys() == b.keys()
        for key, value in a.items():
            if isinstance(value, float) and not np.isnan(value):
                assert b[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
            elif isinstance(value, float):
                assert np.isnan(b[key]), key
            else:
                assert b[key] == value, key


def test_an_engagement_sweep_runs_on_the_single_engine(tmp_path: Path) -> None:
    # Pad wear: the true gap 2.0 and 3.0 mm; the supervisor is built for the nominal 2.5 mm.
    spec = parse_spec({"sweep": {"sampling": "grid"},
                       "parameters": {"load.gap": {"values": [2.0e-3, 3.0e-3]}},
                       "scenario": {"kind": "engage", "target_kN": 4.0},
                       "criteria": {"preload_error_pct": 10.0}})
    table = pq.read_table(run_sweep(spec, tmp_path / "o", progress=False))
    assert table.column("fault").to_pylist() == [None, None]  # no fault: a missing value
    preloads = table.column("preload_kN").to_pylist()
    assert all(abs(p - 1.25) < 0.125 for p in preloads)
    assert table.column("meets_spec").to_pylist() == [True, True]


def _small(**sweep_changes: object) -> dict:  # type: ignore[type-arg]
    spec = {"sweep": {"name": "fp", "sampling": "grid", "seed": 1, "engine": "batch"},
            "parameters": {"piezo.wn": {"low": 900.0, "high": 1000.0, "points": 2}},
            "scenario": {"kind": "step", "duration": 0.08}}
    for section, values in sweep_changes.items():
        spec[section] = values  # type: ignore[assignment]
    return spec


@pytest.mark.parametrize("change, named", [
    ({"parameters": {"piezo.wn": {"low": 1200.0, "high": 1300.0, "points": 2}}},
     "spec.axes.piezo.wn.low: 900.0 -> 1200.0"),
    ({"parameters": {"piezo.wn": {"low": 900.0, "high": 1000.0, "points": 3}}},
     "spec.axes.piezo.wn.points: 2 -> 3"),
    ({"parameters": {"piezo.zeta": {"low": 0.6, "high": 0.8, "points": 2}}},
     "spec.axes.piezo.wn: removed; spec.axes.piezo.zeta: added"),
    ({"sweep": {"name": "fp", "sampling": "grid", "seed": 2, "engine": "batch"}},
     "spec.seed: 1 -> 2"),
    ({"sweep": {"name": "fp", "sampling": "random", "samples": 2, "seed": 1,
                "engine": "batch"}}, "spec.sampling: 'grid' -> 'random'"),
])
def test_another_specification_in_a_used_folder_is_refused(tmp_path: Path, change: dict,  # type: ignore[type-arg]
                                                           named: str) -> None:
    """Results of two sweeps are never mixed: a resume must be the same sweep."""
    first = run_sweep(parse_spec(_small()), tmp_path, progress=False)
    before = first.read_bytes()
    with pytest.raises(ts.ScenarioError, match="holds another sweep's results") as err:
        run_sweep(parse_spec(_small(**change)), tmp_path, progress=False)
    assert named in str(err.value)
    assert first.read_bytes() == before  # untouched
    # the same sweep again resumes: nothing to do, the same results
    assert run_sweep(parse_spec(_small()), tmp_path, progress=False).read_bytes() == before


def test_results_without_a_fingerprint_are_refused(tmp_path: Path) -> None:
    run_sweep(parse_spec(_small()), tmp_path, progress=False)
    (tmp_path / "sweep.json").unlink()
    with pytest.raises(ts.ScenarioError, match="holds results without sweep.json"):
        run_sweep(parse_spec(_small()), tmp_path, progress=False)


def test_a_second_writer_is_refused_and_a_dead_runs_lock_is_taken_over(tmp_path: Path) -> None:
    """A live writer holds the flock on .lock: refused, naming its process. A lock file a
    dead run left (its JSON names a pid that is gone; nobody holds the flock) is taken."""
    import fcntl
    import json
    import socket

    lock = tmp_path / ".lock"
    tmp_path.mkdir(exist_ok=True)
    with open(lock, "w") as held:  # a live writer: this process, through another open file
        fcntl.flock(held, fcntl.LOCK_EX)
        held.write(json.dumps({"pid": 4242, "host": socket.gethostname()}))
        held.flush()
        with pytest.raises(ts.ScenarioError, match=r"being written by another twostage run "
                                                   r"\(process 4242 on host"):
            run_sweep(parse_spec(_small()), tmp_path, progress=False)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # its pid is now free
    lock.write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(), "start": "1"}))
    assert run_sweep(parse_spec(_small()), tmp_path, progress=False).exists()
    assert not lock.exists()  # released at the end


def _tagged_processes(tag: str) -> list[int]:
    """Processes whose environment carries ``TWOSTAGE_TEST_TAG=tag``."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            env = (proc / "environ").read_bytes()
        except OSError:
            continue
        if f"TWOSTAGE_TEST_TAG={tag}".encode() in env.split(b"\0"):
            found.append(int(proc.name))
    return found


@pytest.mark.skipif(not Path("/proc/self/environ").exists(),
                    reason="needs /proc to find the workers (Linux)")
@pytest.mark.heavy
def test_a_killed_sweep_leaves_no_worker_running(tmp_path: Path) -> None:
    """SIGKILL the sweep with two workers: the workers and the resource tracker exit too."""
    import uuid

    tag = uuid.uuid4().hex
    spec_path = _write_spec(tmp_path / "spec.toml", duration=0.3, points=200)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "twostage.cli", "sweep", str(spec_path),
                             "--out", str(out), "--workers", "2"],
                            env={**os.environ, "TWOSTAGE_TEST_TAG": tag},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not list((out / "parts").glob("part-*.parquet")):
        time.sleep(0.05)
    assert len(_tagged_processes(tag)) >= 3  # the sweep, its workers, the resource tracker
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10  # measured: gone within a second
    while time.time() < deadline and _tagged_processes(tag):
        time.sleep(0.1)
    assert _tagged_processes(tag) == []
