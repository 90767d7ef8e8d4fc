"""The held-out campaign's third round (issue 31): its reproducers, class by class, each one
line and exit 2 (or a fault with exit 3, or the correct result), never a traceback.

The reproducers are the campaign's own inputs; what makes them independent of the code
under test is that each expected outcome is stated from the limit table (docs/limits.md)
or from arithmetic on the input (a gap's length, a grid's size), not from a run.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from twostage.cli import main
from twostage.errors import DataError, ParameterError
from twostage.limits import MAX_SAMPLES, MAX_SCENARIOS, MAX_SEED

#: Every reproducer under the 8 GiB address-space cap (conftest.memory_cap), as the issue's
#: "done when" asks: one that allocated without bound fails instead of taking the machine.
pytestmark = pytest.mark.usefixtures("memory_cap")


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    code = main(list(args))
    return code, capsys.readouterr().err


def _one_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if ": warning: " not in line]
    assert len(lines) == 1 and lines[0].startswith("twostage"), err
    assert ": error: " in lines[0] and "Traceback" not in err, err
    return lines[0]


# --- 1. unbounded memory from one value ---------------------------------------------------
@pytest.mark.parametrize("command", [
    ["simulate", "--config", "/dev/zero"],
    ["sweep", "/dev/zero"],
    ["robustness", "--set", "/dev/zero"],
])
def test_a_device_is_read_only_to_the_size_limit(command: list[str], tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """/dev/zero says its size is 0; it used to be read whole (24 GB). At most 16 MiB + 1
    bytes are read (``MAX_TEXT_BYTES``), and it is refused in one line."""
    code, err = _cli(capsys, *command, "--out", str(tmp_path / "o")) if command[0] != \
        "simulate" else _cli(capsys, *command)
    assert code == 2
    assert "larger than 16 MiB" in _one_line(err)


def test_a_pipe_that_never_ends_is_refused(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    """``yes | twostage simulate --config /dev/stdin`` hung: a FIFO fed forever by a
    thread is refused after the limit, and the writer sees the pipe close."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)

    def feed() -> None:
        try:
            with open(fifo, "wb") as fh:
                while True:
                    fh.write(b"y\n" * 65536)
        except (BrokenPipeError, OSError):
            return

    writer = threading.Thread(target=feed, daemon=True)
    writer.start()
    code, err = _cli(capsys, "simulate", "--config", str(fifo))
    writer.join(timeout=10)
    assert code == 2 and "larger than 16 MiB" in _one_line(err)
    assert not writer.is_alive()


def _log(t: np.ndarray) -> dict[str, np.ndarray]:
    u = np.where(t > 0.05, 10.0, 0.0)
    return {"t": t, "voltage": u, "force": 100.0 * u}


def test_a_gap_in_a_log_is_missing_data_not_resampled() -> None:
    """A last time stamp of 1e6 s after 200 samples at 1 ms asked for a 1e9-point grid
    (23.8 GB): the gap (1e6 s, 1e9 median intervals, after data row 200) is refused."""
    from twostage.ident.data import prepare_log

    t = np.append(np.arange(200) * 1e-3, 1e6)
    with pytest.raises(DataError, match=r"1e\+06 s without a sample after data row 200 "
                                         r"\(t = 0.199 s\), 1e\+09 times the median"):
        prepare_log(_log(t))


def test_a_resampled_grid_is_held_to_the_longest_run_before_it_is_made() -> None:
    """Gaps of 9.9 median intervals (bridged) over 5e5 samples: the grid would be
    0.6 n + 0.4 n x 9.9 = 4.56 n = 2.28e6 points > MAX_SAMPLES (2e6): refused."""
    from twostage.ident.data import prepare_log

    n = 500_000
    steps = np.where(np.arange(n - 1) % 5 < 3, 1e-3, 9.9e-3)  # 60 % at 1 ms: the median
    t = np.concatenate([[0.0], np.cumsum(steps)])
    expected = (t[-1] - t[0]) / 1e-3 + 1
    assert expected > MAX_SAMPLES
    with pytest.raises(DataError, match=r"2\.2\de\+06 samples on a uniform 0\.001 s grid"):
        prepare_log(_log(t))


def test_a_log_longer_than_the_longest_run_is_refused_whatever_its_reader() -> None:
    """A CSV stops streaming at 2e6 rows; a MAT or MDF4 log (or the Python API) reaches
    prepare_log whole: MAX_SAMPLES + 1 uniform samples are refused there."""
    from twostage.ident.data import prepare_log

    with pytest.raises(DataError, match=rf"{MAX_SAMPLES + 1} samples: accepted up to "
                                         rf"{MAX_SAMPLES}"):
        prepare_log(_log(np.arange(MAX_SAMPLES + 1) * 1e-3))


# --- 1 and 2. one check for a sweep's and a set's scenarios --------------------------------
SCENARIOS = [  # (table, the words of the refusal): the limits of docs/limits.md
    ('kind = "step"\nduration = 1e7', "duration = 10000000.0 is out of range: accepted "
                                      "[0.002, 2000] s"),
    ('kind = "step"\nduration = 1e300', "duration = 1e+300 is out of range"),
    ('kind = "step"\nduration = 2001', "duration = 2001.0 is out of range"),
    ('kind = "sine"\nfreq = 600.0', "freq = 600.0 is out of range: accepted (0, 500] Hz"),
    ('kind = "sine"\nmean_kN = -5.0', "the reference is -6000 N at t = 0 s"),
    ('kind = "sine"\nmean_kN = 1e9', "the reference is 1e+12 N at t = 0 s"),
    ('kind = "step"\nfinal_kN = -1.0', "the reference is -1000 N at t = 0.05 s"),
    ('kind = "engage"\ntarget_kN = 1e9', "target_kN = 1000000000.0 is out of range: "
                                         "accepted (0, 1000] kN"),
    ('kind = "abs"\nspeed_kmh = 1e9', "speed_kmh = 1000000000.0 is out of range: "
                                      "accepted (0, 400] km/h"),
]


@pytest.mark.parametrize(("table", "words"), SCENARIOS)
def test_sweep_and_robustness_refuse_the_same_scenarios_in_the_same_words(
        table: str, words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``robustness`` used to score a 600 Hz sine, a -5 kN mean and a -1 kN step that
    ``sweep`` refused; a 1e7 s duration allocated 74.5 GiB. Both now refuse each with the
    same sentence (only the table's name differs)."""
    spec = tmp_path / "spec.toml"
    spec.write_text('[sweep]\nname = "x"\nsampling = "random"\nsamples = 2\n[parameters]\n'
                    '"piezo.wn" = { low = 900.0, high = 1100.0 }\n[scenario]\n' + table + "\n")
    uset = tmp_path / "set.toml"
    uset.write_text('[set]\nname = "x"\nsamples = 2\ncontrollers = ["mpc"]\nscenarios = ["s"]'
                    '\n[scenarios.s]\n' + table + '\n[parameters]\n'
                    '"piezo.wn" = { dist = "uniform", relative = 0.1 }\n')
    code, err = _cli(capsys, "sweep", str(spec), "--out", str(tmp_path / "sw"))
    swept = _one_line(err)
    assert code == 2 and "[scenario]" in swept
    code, err = _cli(capsys, "robustness", "--set", str(uset), "--out", str(tmp_path / "ro"))
    studied = _one_line(err)
    assert code == 2 and "[scenarios.s]" in studied
    assert words in swept and words in studied
    assert swept.replace("[scenario]", "") == studied.replace("[scenarios.s]", "")
    assert not (tmp_path / "sw").exists() and not (tmp_path / "ro").exists()


@pytest.mark.parametrize(("args", "words"), [
    (["--samples", "99999999999"], f"--samples = 99999999999: expected an integer in "
                                   f"[1, {MAX_SCENARIOS}]"),
    (["--samples", str(MAX_SCENARIOS + 1)], f"--samples = {MAX_SCENARIOS + 1}"),
])
def test_robustness_samples_are_held_to_the_limit(args: list[str], words: str, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """``--samples 99999999999`` was a 745 GiB traceback and 1000001 was accepted past the
    documented 1e6."""
    code, err = _cli(capsys, "robustness", *args, "--out", str(tmp_path / "o"))
    assert code == 2 and words in _one_line(err)


@pytest.mark.parametrize("where", ["sweep", "set"])
def test_a_seed_past_the_limit_is_refused(where: str, tmp_path: Path) -> None:
    """``[set] seed = 2**64`` was an OverflowError: each run's seed is seed x 1000003 +
    index, which must stay below 2**63; MAX_SEED (2**32 - 1) keeps it there:"""
    assert MAX_SEED * 1_000_003 + MAX_SCENARIOS * 2 < 2**63 - 1
    if where == "sweep":
        from twostage.sweep.spec import parse_spec

        data: dict[str, Any] = {"sweep": {"seed": 2**64, "samples": 2, "sampling": "random"},
                                "parameters": {"piezo.wn": {"low": 900.0, "high": 1100.0}}}
        with pytest.raises(ParameterError, match=r"\[sweep\] seed = 18446744073709551616: "
                                                 r"expected an integer in \[0, 4294967295\]"):
            parse_spec(data)
    else:
        from twostage.robust.uncertainty import parse_set

        with pytest.raises(ParameterError, match=r"\[set\] seed = 18446744073709551616"):
            parse_set({"set": {"seed": 2**64}})


# --- 3. an application sweep's summary -------------------------------------------------------
def _table(kind_keys: dict[str, list[float]]) -> Any:
    import pyarrow as pa

    n = len(next(iter(kind_keys.values())))
    return pa.table({"id": list(range(n)), "stable": [True] * n, "meets_spec": [True] * n,
                     "piezo.wn": [900.0 + k for k in range(n)],
                     "piezo.zeta": [0.1 + 0.01 * k for k in range(n)], **kind_keys})


@pytest.mark.heavy  # over a second each: the fast tier stays under 3 minutes
@pytest.mark.parametrize(("kind", "columns"), [
    ("abs", {"stop_ratio_to_ideal": [1.1, 1.2, 1.15], "stopping_distance_m": [40., 41., 42.]}),
    ("clutch-launch", {"engagement_time_s": [1.18, 1.19, 1.2],
                       "peak_jerk_mps3": [88.0, 90.0, 91.0]}),
    ("step", {"rms_error_pct": [1.0, 1.0 + 1e-15, 1.0], "settling_time_s": [0.02] * 3}),
])
def test_every_kind_of_sweep_gets_its_summary(kind: str, columns: dict[str, list[float]]
                                              ) -> None:
    """Every ``abs`` and ``clutch-launch`` sweep ended in a ValueError in the summary's
    histograms, and a metric with a spread below its precision ("Too many bins") too: a
    table written here (not by the simulator) gets its summary, and the headline is the
    median of the column as numpy computes it."""
    from twostage.sim import scenario as scn
    from twostage.sweep.spec import parse_spec
    from twostage.sweep.summary import summary_files

    spec = parse_spec({"sweep": {"samples": 3, "sampling": "random"},
                       "parameters": {"piezo.wn": {"low": 900.0, "high": 1100.0},
                                      "piezo.zeta": {"low": 0.1, "high": 0.2}},
                       "scenario": {"kind": kind}})
    files = summary_files(spec, _table(columns))
    import json

    head = json.loads(files["summary.json"])
    first, second = scn.headlines(kind)
    assert set(columns) == {first, second}
    assert head[first]["median"] == float(np.median(columns[first]))
    assert head[second]["max"] == max(columns[second])
    assert files["figures/histograms.png"].startswith(b"\x89PNG")
    assert files["figures/heatmap.png"].startswith(b"\x89PNG")


# --- 4. degenerate logs -------------------------------------------------------------------
def _csv(path: Path, t: np.ndarray, u: np.ndarray, f_kN: np.ndarray) -> Path:
    path.write_text("time_s,voltage_V,force_kN\n" + "".join(
        f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(t, u, f_kN)))
    return path


T = np.arange(1000) * 1e-3
DEGENERATE = {  # (voltage, force [kN], the refusal's words), written here, not simulated
    "constant": (np.full(1000, 5.0), np.full(1000, 1.0), "the voltage never changes (5 V"),
    "0 V with force steps": (np.zeros(1000), np.where(T > 0.3, 2.0, 1.0),
                             "the voltage never changes (0 V"),
    "first 50 samples of a step": (np.where(T > 0.1, 10.0, 0.0)[:50],
                                   np.where(T > 0.1, 0.3, 0.0)[:50],
                                   "the voltage never changes (0 V"),
    "a sine voltage, a constant force": (5 + 5 * np.sin(2 * np.pi * 5 * T), np.full(1000, 1.0),
                                         "the force never changes (1000 N"),
}


@pytest.mark.heavy  # over a second each: the fast tier stays under 3 minutes
@pytest.mark.parametrize("case", sorted(DEGENERATE))
@pytest.mark.parametrize("as_sine", [False, True])
def test_a_degenerate_log_is_refused_not_fitted(case: str, as_sine: bool, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """A constant log, 0 V with force steps and the first 50 samples of a step were
    ZeroDivisionErrors; a constant ``--sine`` log was "a 99.99999998 % hysteresis fit". As
    the step log and as the sine log (beside a fittable step log), each is one line saying
    what does not change."""
    u, f, words = DEGENERATE[case]
    log = _csv(tmp_path / "log.csv", T[:len(u)], u, f)
    if as_sine:  # beside a step log that is a plain step: the sine log is checked first
        step = _csv(tmp_path / "step.csv", T, np.where(T > 0.1, 10.0, 0.0),
                    np.where(T > 0.1, 0.3, 0.0))
        args = ["identify", "--step", str(step), "--sine", str(log)]
    else:
        args = ["identify", "--step", str(log)]
    code, err = _cli(capsys, *args, "--out", str(tmp_path / "o"))
    line = _one_line(err)
    assert code == 2 and words in line and "log.csv" in line


# --- 4. damaged logs ----------------------------------------------------------------------
def _mat_bytes(tmp_path: Path) -> bytes:
    import scipy.io

    t = np.arange(500) * 1e-3
    u = np.where(t > 0.05, 10.0, 0.0)
    scipy.io.savemat(tmp_path / "whole.mat", {"time_s": t, "voltage_V": u,
                                              "force_kN": 0.03 * u}, do_compression=True)
    return (tmp_path / "whole.mat").read_bytes()


@pytest.mark.parametrize("cut", [0, 10, 100, 0.5, 0.9])
def test_an_empty_or_truncated_mat_log_is_one_line(cut: float, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """An empty or truncated .mat gave MatReadError and zlib.error tracebacks. The bytes
    are scipy's own file cut short (not the simulator's)."""
    data = _mat_bytes(tmp_path)
    n = int(cut * len(data)) if isinstance(cut, float) else cut
    log = tmp_path / "cut.mat"
    log.write_bytes(data[:n])
    code, err = _cli(capsys, "identify", "--step", str(log), "--out", str(tmp_path / "o"))
    assert code == 2 and "not a readable MAT file" in _one_line(err)


@pytest.mark.heavy  # over a second each: the fast tier stays under 3 minutes
def test_a_damaged_mdf4_log_is_one_line_with_nothing_after_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A truncated .mf4 gave a clean error and then asammdf's "Exception ignored in
    MDF4.__del__" traceback; now the one line is all. The file is asammdf's own."""
    asammdf = pytest.importorskip("asammdf")
    t = np.arange(500) * 1e-3
    u = np.where(t > 0.05, 10.0, 0.0)
    mdf = asammdf.MDF(version="4.10")
    mdf.append([asammdf.Signal(u, t, name="voltage_V"),
                asammdf.Signal(0.03 * u, t, name="force_kN")])
    mdf.save(tmp_path / "whole.mf4", overwrite=True)
    mdf.close()
    data = (tmp_path / "whole.mf4").read_bytes()
    log = tmp_path / "cut.mf4"
    log.write_bytes(data[:len(data) // 2])
    import gc

    code, err = _cli(capsys, "identify", "--step", str(log), "--out", str(tmp_path / "o"))
    gc.collect()
    err += capsys.readouterr().err
    assert code == 2 and "not a readable MDF file" in _one_line(err)


@pytest.mark.parametrize("name", ["a.mat", "a.mf4"])
def test_a_binary_log_must_be_a_regular_file(name: str, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """scipy and asammdf read a log whole: /dev/zero behind a .mat name is refused before."""
    link = tmp_path / name
    link.symlink_to("/dev/zero")
    code, err = _cli(capsys, "identify", "--step", str(link), "--out", str(tmp_path / "o"))
    assert code == 2 and "not a regular file" in _one_line(err)


# --- 5. disk and folder errors ------------------------------------------------------------
def test_a_file_size_limit_is_one_line_and_leaves_no_file(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], file_size_limit: Any) -> None:
    """``ulimit -f``: a write past it fails with EFBIG (Python ignores SIGXFSZ). The CSV
    of a 20 s run (about 2 MB) under a 100 kB limit: one line naming the file and the
    limit, and neither the file nor a temporary left."""
    out = tmp_path / "run.csv"
    with file_size_limit(100_000):
        code, err = _cli(capsys, "simulate", "--duration-s", "20", "--csv", str(out), "-q")
    line = _one_line(err)
    assert code == 2 and f"cannot write {str(out)!r}: File too large" in line
    assert "ulimit -f" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", [["sweep", "SPEC"], ["robustness", "--samples", "2"]])
def test_an_out_that_is_a_file_is_refused_before_any_work(
        command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """sweep and robustness died in NotADirectoryError ('afile/parts')."""
    spec = tmp_path / "spec.toml"
    spec.write_text('[sweep]\nname = "x"\nsampling = "random"\nsamples = 2\n[parameters]\n'
                    '"piezo.wn" = { low = 900.0, high = 1100.0 }\n')
    afile = tmp_path / "afile"
    afile.write_text("mine\n")
    args = [str(spec) if a == "SPEC" else a for a in command]
    code, err = _cli(capsys, *args, "--out", str(afile))
    assert code == 2 and "is a file, not a folder for the results" in _one_line(err)
    assert afile.read_text() == "mine\n"


def test_an_os_error_anywhere_is_one_line_naming_its_path() -> None:
    """What main() prints for an OSError no writer caught: the path and the words."""
    import errno

    from twostage.cli import os_error_text

    exc = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "/x/y.parquet")
    assert os_error_text(exc) == "'/x/y.parquet': No space left on device (the disk is full)"


# --- 7. plug-in controllers ----------------------------------------------------------------
PLUGIN = '''
import sys
class Raises:
    horizon = 1
    def __init__(self, rig):
        self.n = 0
    def reset(self):
        self.n = 0
    def step(self, force, reference):
        self.n += 1
        if self.n > 20:
            raise RuntimeError("my bug")
        return 1.0
class Exits(Raises):
    def step(self, force, reference):
        sys.exit(0)
class Huge(Raises):
    horizon = 10**7
class Born:
    horizon = 1
    def __init__(self, rig):
        raise KeyError("no such table")
'''


@pytest.fixture
def plugin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    (tmp_path / "round3_plugin.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


@pytest.mark.parametrize(("name", "words"), [
    ("Raises", "its step() raised RuntimeError: my bug"),
    ("Exits", "its step() raised SystemExit (sys.exit(0))"),
    ("Huge", "horizon = 10000000: expected an integer in [1, 500]"),
    ("Born", "Born(rig) raised KeyError: 'no such table'"),
])
def test_a_plugin_that_raises_or_exits_is_one_line(name: str, words: str, plugin: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """An exception in a plug-in was a traceback; ``sys.exit(0)`` inside one exited 0 with
    no output; a horizon of 10**7 ran past 120 s a step."""
    code, err = _cli(capsys, "simulate", "--controller", f"round3_plugin:{name}", "-q")
    assert code == 2 and words in _one_line(err)


@pytest.mark.heavy  # over a second each: the fast tier stays under 3 minutes
def test_a_sweep_keeps_its_rows_when_a_plugin_raises(plugin: Path, tmp_path: Path) -> None:
    """The failing rows are faults naming the controller; the sweep finishes."""
    import pyarrow.parquet as pq

    from twostage.sweep.run import run_sweep
    from twostage.sweep.spec import parse_spec

    spec = parse_spec({"sweep": {"samples": 2, "sampling": "random"},
                       "parameters": {"piezo.wn": {"low": 900.0, "high": 1100.0}},
                       "scenario": {"kind": "step", "duration": 0.1,
                                    "controller": "round3_plugin:Raises"}})
    path = run_sweep(spec, tmp_path / "o", progress=False)
    faults = pq.read_table(path).column("fault").to_pylist()
    assert faults == ["error: controller 'Raises': its step() raised RuntimeError: my bug"] * 2


def test_a_guarded_plugin_is_still_yours_and_pickles(plugin: Path) -> None:
    """make_controller returns your object; the simulator's guard forwards every attribute,
    keeps reset's signature and survives a pickle round trip (pools, Dask)."""
    import inspect
    import pickle

    import round3_plugin  # type: ignore[import-not-found]

    from twostage.control.catalog import make_controller
    from twostage.control.plugin import Guarded
    from twostage.params import RigParams

    mine = make_controller("round3_plugin:Raises", RigParams())
    assert type(mine) is round3_plugin.Raises
    guarded = Guarded(mine, "x")
    assert guarded.horizon == 1 and "u_prev" not in str(inspect.signature(guarded.reset))
    again = pickle.loads(pickle.dumps(guarded))
    assert again.step(0.0, [0.0]) == 1.0 and again.inner.n == 1


# --- 8. locks and signals -------------------------------------------------------------------
def _contend(folder: str, barrier: Any, results: Any) -> None:
    import time

    from twostage.errors import ScenarioError
    from twostage.runner.folder import FolderLock

    barrier.wait()
    try:
        with FolderLock(folder):
            results.put("won")
            time.sleep(0.05)
    except ScenarioError:
        results.put("refused")


@pytest.mark.heavy  # over a second each: the fast tier stays under 3 minutes
def test_two_runs_never_both_take_a_stale_lock(tmp_path: Path) -> None:
    """Two processes released at once at a folder whose .lock a dead run left: 5 of 100
    synchronised trials let both in before; with flock exactly one wins every trial (the
    other is refused or, having started after the winner left, wins alone later -- never
    two at the same time: the winner holds the lock for 50 ms)."""
    import json
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    for trial in range(20):
        folder = tmp_path / f"t{trial}"
        folder.mkdir()
        (folder / ".lock").write_text(json.dumps({"pid": 999999999, "host": "h"}))
        barrier, results = ctx.Barrier(2), ctx.Queue()
        procs = [ctx.Process(target=_contend, args=(str(folder), barrier, results))
                 for _ in range(2)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(timeout=30)
        got = sorted(results.get(timeout=5) for _ in procs)
        assert got == ["refused", "won"], (trial, got)
        assert not (folder / ".lock").exists()


@pytest.mark.heavy  # over a second each: the fast tier stays under 3 minutes
def test_sigterm_is_an_interrupt(tmp_path: Path) -> None:
    """SIGTERM printed nothing and left the lock: now it is SIGINT's clean stop -- exit
    130, ``interrupted``, the lock released (the command's subprocess smoke test)."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "twostage.cli", "robustness", "--samples",
                             "50", "--out", str(out), "-q"], stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not (out / ".lock").exists():
        time.sleep(0.05)
    assert (out / ".lock").exists()
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err.strip().splitlines()[-1] == "twostage: interrupted"
    assert "Traceback" not in err and not (out / ".lock").exists()


def test_reproduce_is_locked_like_the_others(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """A second ``reproduce`` into a folder another run is writing is refused up front."""
    import fcntl

    out = tmp_path / "report"
    out.mkdir()
    with open(out / ".lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        code, err = _cli(capsys, "reproduce", "--out", str(out))
    assert code == 2 and "is being written by another twostage run" in _one_line(err)


# --- 8. the Dask scheduler lost mid-run ---------------------------------------------------
@pytest.mark.heavy
def test_a_lost_dask_scheduler_is_one_line_and_the_rows_written_are_kept(
        tmp_path: Path) -> None:
    """Killing the scheduler mid-sweep gave a FuturesCancelledError traceback (and the
    client's reconnect traceback in the log). A real scheduler and worker here, killed
    once the first part is written: exit 2, one line, and the parts kept for a resume."""
    import shutil
    import signal
    import socket
    import subprocess
    import sys
    import time

    dask = shutil.which("dask", path=str(Path(sys.executable).parent))
    if dask is None:
        pytest.skip("no dask command (the dask extra)")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    sched = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                              "--no-dashboard"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    worker = None
    try:
        time.sleep(3)
        worker = subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads",
                                   "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        spec = tmp_path / "spec.toml"
        spec.write_text('[sweep]\nname = "x"\nsampling = "random"\nsamples = 20000\n'
                        '[parameters]\n"piezo.wn" = { low = 900.0, high = 1100.0 }\n'
                        '[scenario]\nkind = "step"\nduration = 1.0\n'
                        'controller = "constrained-mpc"\n')
        out = tmp_path / "out"
        run = subprocess.Popen([sys.executable, "-m", "twostage.cli", "sweep", str(spec),
                                "--out", str(out), "--scheduler", address, "-q"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 120
        while time.time() < deadline and not list((out / "parts").glob("part-*.parquet")):
            time.sleep(0.1)
        sched.send_signal(signal.SIGKILL)
        _, err = run.communicate(timeout=120)
    finally:
        for proc in (sched, worker):
            if proc is not None:
                proc.kill()
                proc.wait()
    lines = [line for line in err.splitlines() if line.strip()]
    assert run.returncode == 2 and len(lines) == 1, err
    assert lines[0].startswith("twostage: error: the Dask scheduler") and "resume" in lines[0]
    assert list((out / "parts").glob("part-*.parquet"))


# --- 9. smaller ---------------------------------------------------------------------------
@pytest.mark.parametrize(("args", "words"), [
    (["--clamp-kN", "1e-9"], "is out of range: accepted [0.1, 10000] kN"),
    (["--clamp-kN", "10", "--supply-V", "1e-9"],
     "--supply-V = 1e-09 is out of range: accepted [1, 1000] V"),
])
def test_size_refuses_a_target_below_any_part_up_front(args: list[str], words: str,
                                                       tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    """``size --clamp-kN 1e-9`` or ``--supply-V 1e-9`` (then in range) gave ``max() arg is
    an empty sequence`` after trying 7680 combinations: the ranges now end where the rig's
    do (a clamp of at least 0.1 kN, a supply of at least 1 V), refused before the search."""
    code, err = _cli(capsys, "size", *args, "--apply-time-s", "0.2", "--out",
                     str(tmp_path / "o"))
    assert code == 2 and words in _one_line(err)


def test_size_says_why_when_no_combination_makes_a_rig(monkeypatch: pytest.MonkeyPatch) -> None:
    """Should every combination still fall outside the rig's ranges, the search says so
    with the first reason, not ``max()`` of nothing."""
    from twostage.params import RigParams
    from twostage.sizing import search

    def refuse(*args: Any) -> Any:
        raise ParameterError("load.preload = 0.5 is out of range")

    monkeypatch.setattr(search, "design_rig", refuse)
    spec = search.SizingSpec(clamp=10e3, apply_time=0.2, gaps=(2e-3, 3e-3), supply=48.0)
    with pytest.raises(ParameterError, match=r"no combination of the catalogue makes a valid "
                                             r"rig \(e.g. load.preload = 0.5 is out of range"):
        search.size(spec, RigParams())


def test_a_damaged_parquet_is_one_line(tmp_path: Path) -> None:
    """``--replay`` on a corrupt Parquet was an ArrowInvalid traceback; a damaged part on a
    resume too. The bytes: a real Parquet file (pyarrow's), cut in half."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from twostage.errors import ScenarioError
    from twostage.runner.engine import finished_ids, read_table

    (tmp_path / "parts").mkdir()
    whole = tmp_path / "whole.parquet"
    pq.write_table(pa.table({"id": list(range(100))}), whole)
    data = whole.read_bytes()
    part = tmp_path / "parts" / "part-000000000-000000099.parquet"
    part.write_bytes(data[:len(data) // 2])
    with pytest.raises(ScenarioError, match="not a readable Parquet file"):
        read_table(part)
    with pytest.raises(ScenarioError, match=r"part-000000000-000000099.parquet'"):
        finished_ids(tmp_path)
    assert read_table(whole).num_rows == 100


def test_export_fmu_with_a_compiler_that_writes_nothing(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    """A $CC that exits 0 and writes no library was a FileNotFoundError."""
    fake = tmp_path / "fakecc"
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CC", str(fake))
    code, err = _cli(capsys, "export-fmu", "--what", "plant", "--out", str(tmp_path / "f"))
    assert code == 2 and "exited 0 but wrote no twostage_plant" in _one_line(err)
