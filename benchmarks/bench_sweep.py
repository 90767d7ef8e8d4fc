"""Sweep throughput: scenario-seconds simulated per wall second, by backend, in one run.

Runs the same sweep of one-second force-phase scenarios (10 Hz sine, the paper's MPC,
wn and zeta perturbed) three ways: local with 1 process (the single-run baseline), local
with 2 processes, and a Dask local cluster of 2 workers; prints the rate of each and the
speed-up over the baseline:

    python benchmarks/bench_sweep.py [--scenarios 60]

The vectorised batch engine of the sweeps issue is not built yet; this measures the
process-level parallelism that exists.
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
    parser.add_argument("--scenarios", type=int, default=60)
    args = parser.parse_args()
    spec = parse_spec({
        "sweep": {"name": "bench", "sampling": "random", "samples": args.scenarios, "seed": 1},
        "parameters": {"piezo.wn": {"low": 900.0, "high": 1300.0},
                       "piezo.zeta": {"low": 0.5, "high": 1.0}},
        "scenario": {"kind": "sine", "freq": 10.0, "duration": 1.0},
    })
    print(f"{spec.size} one-second scenarios (10 Hz sine, paper's MPC, hysteretic rig)")
    base = None
    for label, backend, workers in (("local, 1 process", "local", 1),
                                    ("local, 2 processes", "local", 2),
                                    ("Dask local cluster, 2 workers", "dask", 2)):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            run_sweep(spec, Path(tmp) / "out", backend=backend, workers=workers, progress=False)
            wall = time.perf_counter() - t0
        rate = spec.size / wall
        base = base or rate
        print(f"  {label:32s} {wall:6.2f} s   {rate:6.1f} scenario-s per wall-s   "
              f"({rate / base:4.2f}x)")


if __name__ == "__main__":
    main()
