"""Sweep throughput: scenario-seconds simulated per wall second, by engine and backend.

Runs the same sweep of one-second force-phase scenarios (10 Hz sine, the paper's MPC,
wn, zeta and the Bouc-Wen alpha perturbed, Latin hypercube) with the single-run engine in
one process (the baseline), the batch engine in one process, the batch engine on 2 local
processes, and the batch engine on a Dask local cluster of 2 workers; prints each rate and
its speed-up over the baseline:

    python benchmarks/bench_sweep.py [--scenarios 1000] [--single 200]

The single-run baseline runs on ``--single`` scenarios (it is slow) and is scaled by rate.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from twostage.sweep.run import run_sweep
from twostage.sweep.spec import parse_spec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=1000)
    parser.add_argument("--single", type=int, default=200)
    args = parser.parse_args()

    def spec(n: int):  # type: ignore[no-untyped-def]
        return parse_spec({
            "sweep": {"name": "bench", "sampling": "lhs", "samples": n, "seed": 1},
            "parameters": {"piezo.wn": {"low": 800.0, "high": 1400.0},
                           "piezo.zeta": {"low": 0.5, "high": 1.0},
                           "hysteresis.bouc_wen.alpha": {"low": 0.1, "high": 0.4}},
            "scenario": {"kind": "sine", "freq": 10.0, "duration": 1.0},
        })

    print("one-second scenarios (10 Hz sine, paper's MPC, hysteretic rig), this machine")
    for engine in ("single", "batch"):  # warm-up: first-use imports (scipy, pyarrow) untimed
        with tempfile.TemporaryDirectory() as tmp:
            run_sweep(spec(4), Path(tmp) / "out", progress=False, engine=engine)
    base = None
    for label, n, backend, workers, engine in (
            ("single-run engine, 1 process", args.single, "local", 1, "single"),
            ("batch engine, 1 process", args.scenarios, "local", 1, "batch"),
            ("batch engine, 2 processes", args.scenarios, "local", 2, "batch"),
            ("batch engine, Dask local cluster (2)", args.scenarios, "dask", 2, "batch")):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            run_sweep(spec(n), Path(tmp) / "out", backend=backend, workers=workers,
                      progress=False, engine=engine)
            wall = time.perf_counter() - t0
        rate = n / wall
        base = base or rate
        print(f"  {label:38s} {n:6d} scenarios in {wall:6.2f} s   {rate:7.1f} scenario-s per "
              f"wall-s   ({rate / base:5.2f}x)")


if __name__ == "__main__":
    main()
