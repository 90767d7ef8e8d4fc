"""Section 4: one simulated second, wall and CPU, against the 0.11.0 path; two processes'
throughput against one."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from harness import SINGLE_RUN_TARGET, Section

import twostage as ts
from twostage.linear import continuous_matrices
from twostage.sim.references import Sine


def _one_second(old: bool) -> tuple[float, float]:
    """Wall and CPU time [s] of a design and one simulated second of the default rig (the
    paper's MPC, a 10 Hz sine); ``old``: the 0.11.0 path (module docstring of run.py)."""
    import scipy.linalg

    from twostage.plant import HystereticPlant

    rig = ts.RigParams()
    ref = Sine(mean=3000.0, amplitude=1000.0, freq=10.0)
    p = rig.piezo
    w0, c0 = time.perf_counter(), time.process_time()
    if old:  # 0.11.0's two exponentials by scipy: the design's ZOH block, the plant's FOH one
        Ac, Bc = continuous_matrices(p.wn, p.zeta, p.beta)
        for size, h in ((3, rig.controller.dt), (4, rig.controller.dt / rig.simulation.substeps)):
            M = np.zeros((size, size))
            M[:2, :2], M[:2, 2] = Ac, Bc
            if size == 4:
                M[2, 3] = 1.0
            scipy.linalg.expm(M * h)
    ctl = ts.MPC.from_rig(rig)
    plant = HystereticPlant(rig, closed_form=not old)  # old: the array path of every sample
    ts.simulate(rig, ctl, ref, duration=1.0, plant=plant)
    return time.perf_counter() - w0, time.process_time() - c0


def one_second_times(old: bool, runs: int) -> list[tuple[float, float]]:
    """``runs`` timings of :func:`_one_second` after two untimed ones (warm caches)."""
    _one_second(old)
    _one_second(old)
    return [_one_second(old) for _ in range(runs)]


def _in_child(old: bool, runs: int) -> list[tuple[float, float]]:
    """:func:`one_second_times` in a fresh child process: both paths start from the same
    state (not this process's, which has run every other benchmark), and the OpenBLAS
    threads the 0.11.0 path's scipy ``expm`` wakes spin there and end with it."""
    import json
    import sys

    code = ("import json, sys; sys.path[:0] = [sys.argv[1], sys.argv[1] + '/..']; "
            "import sec_single_run; "
            "print(json.dumps(sec_single_run.one_second_times(sys.argv[3] == 'old', "
            "int(sys.argv[2]))))")
    out = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent), str(runs),
                          "old" if old else "new"],
                         capture_output=True, text=True, check=True).stdout
    return [tuple(x) for x in json.loads(out.splitlines()[-1])]  # type: ignore[misc]


def single_run_sections(quick: bool) -> list[Section]:
    """4: one simulated second, wall and CPU, against the 0.11.0 path, in the same run (the
    CPU section reads the times the wall section's repetition took: keep them in turn)."""
    runs = 3 if quick else 5
    cpu: dict[str, list[list[float]]] = {"new": [], "old": []}

    def measure(which: str) -> Callable[[], list[float]]:
        def run() -> list[float]:
            got = _in_child(which == "old", runs)
            cpu[which].append([c for _, c in got])
            return [w for w, _ in got]
        return run

    new_name = "this tree: numpy expm, the sample in closed form"
    base_name = "the 0.11.0 path: scipy expm, array plant (baseline)"
    inputs = (f"ts.MPC.from_rig + HystereticPlant + simulate(1.0 s), the default rig, a 10 Hz "
              f"sine; {runs} runs per repetition")
    walls = Section("One simulated second: wall time", "ms",
                    {new_name: measure("new"), base_name: measure("old")}, base_name,
                    scale=1e3, inputs=inputs)
    cpus = Section("One simulated second: CPU time", "ms",
                   {new_name: lambda: cpu["new"][-1], base_name: lambda: cpu["old"][-1]},
                   base_name, scale=1e3, inputs=inputs)
    for sec, name in ((walls, "wall"), (cpus, "CPU")):
        def finish(res: dict[str, Any], name: str = name) -> None:
            med = next(r for r in res["rows"] if r["case"] == new_name)["median"]
            verdict = "meets" if med <= SINGLE_RUN_TARGET * 1e3 else "misses"
            res["notes"].append(f"Target: <= {SINGLE_RUN_TARGET * 1e3:g} ms of {name} time; "
                                f"median {med:.2f} ms: {verdict} it.")
            res["notes"].append("Each path runs in a fresh child process a repetition (the "
                                "OpenBLAS threads the 0.11.0 path's scipy expm wakes spin "
                                "there and end with it) and times its runs after two untimed "
                                "ones.")
        sec.finish = finish
    return [walls, cpus]


def _sims(count: int) -> float:
    """Wall time [s] of ``count`` designs and simulated seconds of the default rig: the
    same single-threaded work in every process of :func:`pair_throughput`."""
    t0 = time.perf_counter()
    for _ in range(count):
        _one_second(False)
    return time.perf_counter() - t0


def pair_throughput(count: int, reps: int) -> list[float]:
    """What two processes at once get done against one, ``reps`` times: ``2 t_1 / t_2``,
    ``t_1`` the wall time of :func:`_sims` alone here and ``t_2`` that of the slower of two
    forked copies running it at the same time (2.0: two full cores; 1.0: one)."""
    import multiprocessing

    ratios = []
    _sims(2)  # warm
    with multiprocessing.get_context("fork").Pool(2) as pool:
        pool.map(_sims, [1, 1])
        for _ in range(reps):
            alone = _sims(count)
            pair = max(pool.map(_sims, [count, count]))
            ratios.append(2.0 * alone / pair)
    return ratios
