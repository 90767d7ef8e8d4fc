"""Nanoseconds per ``tsmpc_step`` of the exported C controllers, against Python in the same run.

Exports the paper's MPC (double and float32) and the constrained MPC, compiles each with
``-O2`` together with a small timing driver, and replays the inputs of closed-loop runs
(a step and a 10 Hz sine; for the constrained MPC also a saturated step, where the QP
runs on most samples) many times, timing with ``clock_gettime``:

    python benchmarks/bench_export_c.py

Needs a C compiler (cc, gcc or clang).
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import twostage as ts
from twostage.control.predictive import PredictiveMPC
from twostage.export import export_c
from twostage.export.c import (
    ASSUMED_MADDS_PER_S,
    MAX_CONSTRAINED_HORIZON,
    QP_MAX_ITER,
    worst_case_madds,
)
from twostage.export.harness import compile_c, find_compiler
from twostage.sim.references import Sine, Step

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "twostage_mpc.h"

int main(int argc, char **argv)
{
    FILE *in = argc > 1 ? fopen(argv[1], "r") : NULL;
    int n = 0, cap = 4096, i, k, rep, reps = argc > 2 ? atoi(argv[2]) : 0;
    double *y = malloc(sizeof(double) * 2 * cap), *r = malloc(sizeof(double) * TSMPC_HORIZON * cap);
    double best = 1e30, u, sink = 0;
    static tsmpc_state s;  /* static: the constrained state holds the QP workspace */
    struct timespec t0, t1;
    if (argc < 3 || in == NULL) return 2;
    while (fscanf(in, " %lf , %lf", &y[2 * n], &y[2 * n + 1]) == 2) {
        for (k = 0; k < TSMPC_HORIZON; ++k) {
            if (fscanf(in, " , %lf", &r[TSMPC_HORIZON * n + k]) != 1) return 2;
        }
        if (++n == cap) break;
    }
    for (rep = 0; rep < 7; ++rep) {
        double ns;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (k = 0; k < reps; ++k) {
            tsmpc_init(&s, 0.0);
            for (i = 0; i < n; ++i) {
                tsmpc_step(&s, &y[2 * i], &r[TSMPC_HORIZON * i], &u);
                sink += u;
            }
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        ns = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec))
             / ((double)reps * n);
        if (ns < best) best = ns;
    }
    printf("%.2f %d %g\n", best, n, sink);
    return 0;
}
"""


def inputs_csv(folder: Path, controller: object, runs: list[tuple[object, float]],
               rig: ts.RigParams | None = None) -> Path:
    """The (x_meas, r_preview [kN]) of closed-loop runs of ``controller``, as a CSV."""
    rig = rig or ts.RigParams()
    rows: list[str] = []

    class Record:
        horizon, disturbance = rig.controller.horizon, None
        measurement = "state"  # the built-in interface: X_k in

        def reset(self) -> None:
            controller.reset()  # type: ignore[attr-defined]

        def step(self, x, r):  # type: ignore[no-untyped-def]
            rows.append(",".join(f"{v:.17g}" for v in (*x, *(ri / 1e3 for ri in r))))
            return controller.step(x, r)  # type: ignore[attr-defined]

    for ref, duration in runs:
        ts.simulate(rig, Record(), ref, duration=duration)  # type: ignore[arg-type]
    path = folder / "inputs.csv"
    path.write_text("\n".join(rows) + "\n")
    return path


def python_ns(controller: object, path: Path) -> float:
    """Median Python step time on the same inputs [ns]."""
    data = [list(map(float, line.split(","))) for line in path.read_text().split()]
    xs = [(d[0], d[1]) for d in data]
    rs = [[v * 1e3 for v in d[2:]] for d in data]
    times = []
    for _ in range(3):
        controller.reset()  # type: ignore[attr-defined]
        for x, r in zip(xs, rs):
            t0 = time.perf_counter_ns()
            controller.step(x, r)  # type: ignore[attr-defined]
            times.append(time.perf_counter_ns() - t0)
    return float(np.median(times))


def main() -> None:
    if find_compiler() is None:
        print("no C compiler found: nothing to measure")
        return
    rig = ts.RigParams()
    normal = [(Step(initial=1250.0, final=3500.0, t_step=0.05), 0.5),
              (Sine(mean=3000.0, amplitude=1000.0, freq=10.0), 1.0)]
    saturated = [(Step(initial=1250.0, final=9000.0, t_step=0.05), 0.5)]
    cases = [
        ("paper's MPC, double", {}, lambda: ts.MPC.from_rig(rig), normal),
        ("paper's MPC, float32", {"float32": True}, lambda: ts.MPC.from_rig(rig), normal),
        ("constrained MPC, double", {"constrained": True, "lam": 3e-5},
         lambda: PredictiveMPC.from_rig(rig, lam=3e-5), normal),
        ("constrained MPC, saturated step", {"constrained": True, "lam": 3e-5},
         lambda: PredictiveMPC.from_rig(rig, lam=3e-5), saturated),
    ]
    print("exported C controller, ns per tsmpc_step (best of 7 passes, -O2), and the same "
          "Python controller's median on the same inputs:")
    with tempfile.TemporaryDirectory() as tmp:
        for name, options, make, runs in cases:
            folder = Path(tmp) / name.replace(" ", "_").replace(",", "").replace("'", "")
            folder.mkdir()
            for fname, text in export_c(rig, **options).items():  # type: ignore[arg-type]
                (folder / fname).write_text(text)
            (folder / "bench.c").write_text(DRIVER)
            exe = compile_c([folder / "bench.c", folder / "twostage_mpc.c"], folder / "bench",
                            flags=("-Wno-unused-result",))
            path = inputs_csv(folder, make(), runs)
            out = subprocess.run([str(exe), str(path), "200"], capture_output=True, text=True,
                                 check=True).stdout.split()
            ns, n = float(out[0]), int(out[1])
            py = python_ns(make(), path)
            print(f"  {name:34s} {ns:8.1f} ns per step over {n} inputs   "
                  f"(Python {py / 1e3:6.2f} us, {py / ns:5.0f}x)")
        print("constrained MPC on the saturated step at longer horizons (the QP on most "
              "samples; its dense active set costs O(N^3) per iteration):")
        for horizon, reps in ((10, 50), (40, 5), (100, 1)):
            hrig = rig.replace_dotted({"controller.horizon": horizon})
            folder = Path(tmp) / f"horizon{horizon}"
            folder.mkdir()
            for fname, text in export_c(hrig, constrained=True, lam=3e-5).items():
                (folder / fname).write_text(text)
            (folder / "bench.c").write_text(DRIVER)
            exe = compile_c([folder / "bench.c", folder / "twostage_mpc.c"], folder / "bench",
                            flags=("-Wno-unused-result",))
            path = inputs_csv(folder, PredictiveMPC.from_rig(hrig, lam=3e-5), saturated, hrig)
            out = subprocess.run([str(exe), str(path), str(reps)], capture_output=True,
                                 text=True, check=True).stdout.split()
            py = python_ns(PredictiveMPC.from_rig(hrig, lam=3e-5), path)
            bound = worst_case_madds(horizon) / ASSUMED_MADDS_PER_S
            print(f"  N = {horizon:3d}: {float(out[0]) / 1e3:9.1f} us per step over {out[1]} "
                  f"inputs   (Python, DAQP: {py / 1e3:7.1f} us); worst-case bound "
                  f"{1e3 * bound:8.2f} ms ({QP_MAX_ITER} iterations at "
                  f"{ASSUMED_MADDS_PER_S:.0e} multiply-adds/s)")
        fits = max(n for n in range(1, MAX_CONSTRAINED_HORIZON + 1)
                   if worst_case_madds(n) / ASSUMED_MADDS_PER_S <= rig.controller.dt)
        print(f"the longest horizon whose worst-case bound fits the {1e3 * rig.controller.dt:g} "
              f"ms sample time: N = {fits} (export-c warns beyond it)")


if __name__ == "__main__":
    main()
