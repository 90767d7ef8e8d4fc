"""The measurements of ``benchmarks/run.py``, its Markdown and the docs' speed blocks.

A helper module (its name starts with ``_``): ``run.py`` is the script. Every figure is a
sample of this run; nothing is copied from elsewhere.
"""

from __future__ import annotations

import datetime
import gc
import os
import platform
import re
import statistics
import subprocess
import tempfile
import time
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np
from _timer import call_times, overhead
from bench_controller import NumpyGain, _states, bench_numpy, bench_osqp
from bench_controllers import _inputs

import twostage as ts
from twostage.control.catalog import FAST_LAM
from twostage.control.inputs import checked_step_inputs
from twostage.control.predictive import PredictiveMPC
from twostage.io import atomic_write_text
from twostage.linear import continuous_matrices
from twostage.sim.references import Sine

Say = Callable[[str], None]
#: The single-run target of issue 19 [s], and reproduce's.
SINGLE_RUN_TARGET = 8e-3
REPRODUCE_TARGET = 5.0


def write_atomic(path: Path, text: str) -> None:
    """``text`` to ``path`` through a temporary file and a rename: never half written."""
    atomic_write_text(path, text)


# --------------------------------------------------------------------------- sections


class Section:
    """A case and its baseline (and other cases), timed repetition by repetition.

    :meth:`repetition` runs every case once, in turn; the speed-up of a case in a
    repetition is the baseline's median over the case's. ``run_all`` interleaves the
    sections' repetitions (the first of every section, then the second ...), so each
    section's spread covers the machine's drift over the whole run, not a few seconds of
    it. ``scale`` turns a sample into ``unit`` (ns -> us by default); ``finish`` adds the
    notes known only after the measurements.
    """

    def __init__(self, title: str, unit: str, cases: dict[str, Callable[[], list[float]]],
                 baseline: str, notes: list[str] | None = None, scale: float = 1e-3,
                 inputs: str = "") -> None:
        self.title, self.unit, self.cases, self.baseline = title, unit, cases, baseline
        self.notes = list(notes or [])
        self.scale, self.inputs = scale, inputs
        self.finish: Callable[[dict[str, Any]], None] | None = None
        self.samples: dict[str, list[float]] = {c: [] for c in cases}
        self.speedups: dict[str, list[float]] = {c: [] for c in cases}

    def repetition(self) -> None:
        """Every case once, each after a full collection and with the collector off while it
        runs (as :mod:`timeit` does): the runner's own garbage does not land in a case."""
        medians = {}
        for case, measure in self.cases.items():
            gc.collect()
            gc.disable()
            try:
                raw = measure()
            finally:
                gc.enable()
            times = [t * self.scale for t in raw]
            self.samples[case] += times
            medians[case] = statistics.median(times)
        for case in self.cases:
            self.speedups[case].append(medians[self.baseline] / medians[case])

    def result(self) -> dict[str, Any]:
        rows = []
        for case in self.cases:
            a = np.array(self.samples[case])
            s = self.speedups[case]
            rows.append({"case": case, "baseline": case == self.baseline,
                         "median": float(np.median(a)), "p99": float(np.percentile(a, 99)),
                         "samples": int(a.size), "speedup": float(statistics.median(s)),
                         "speedup_lo": float(min(s)), "speedup_hi": float(max(s))})
        out = {"title": self.title, "unit": self.unit, "baseline": self.baseline,
               "repeat": len(next(iter(self.speedups.values()))), "rows": rows,
               "notes": list(self.notes), "inputs": self.inputs}
        if self.finish is not None:
            self.finish(out)
        return out


def _once(case: str, value: float, base: float | None = None, baseline: bool = False
          ) -> dict[str, Any]:
    """The row of a command timed once (no spread), its speed-up over ``base`` if any."""
    sp = None if base is None else base / value
    return {"case": case, "baseline": baseline, "median": value, "p99": value,
            "samples": 1, "speedup": sp, "speedup_lo": sp, "speedup_hi": sp}


class DaqpEveryStep(PredictiveMPC):
    """The constrained MPC's own QP solved by DAQP on every step (no feasibility shortcut):
    the same estimate, the same linear term, the same bounds, the same warm-started model."""

    def step(self, x_meas, r_preview):  # type: ignore[no-untyped-def]
        xm0, xm1, rs = checked_step_inputs("DaqpEveryStep", x_meas, r_preview, self.horizon)
        x0, x1, d0, d1 = self.estimator.update((xm0, xm1))
        self._d = (d0, d1)
        u = self._u
        z = self._M.dot(np.array(rs + [x0, x1, u, d0, d1, 0.0, 0.0, 1.0]))
        du = self._solve_qp(z[:self.horizon] / self._du_scale)
        u = min(max(u + du, self.law.u_min), self.law.u_max)
        self._u = u
        self.estimator.commit(u)
        return u


class OsqpEveryStep(DaqpEveryStep):
    """The same QP solved by OSQP on every step (warm-started, eps 1e-10, no polishing)."""

    def __init__(self, law: Any, **options: Any) -> None:
        import osqp
        import scipy.sparse as sp

        super().__init__(law, **options)
        N = self.horizon
        A = sp.csc_matrix(np.vstack([np.eye(N), self.law.cumulative]))
        self._osqp = osqp.OSQP()
        self._osqp.setup(P=sp.csc_matrix(np.triu(self.law.hessian)), q=np.zeros(N), A=A,
                         l=self._bl.copy(), u=self._bu.copy(), eps_abs=1e-10, eps_rel=1e-10,
                         max_iter=50000, polishing=False, verbose=False, warm_starting=True)

    def _solve_qp(self, du_free: Any) -> float:
        N, u = self.horizon, self._u
        bu, bl = self._bu.copy(), self._bl.copy()
        bu[N:] = self.law.u_max - u
        bl[N:] = self.law.u_min - u
        self._osqp.update(q=-self.law.hessian @ du_free, l=bl, u=bu)
        return float(self._osqp.solve(raise_error=False).x[0])


def _replay(ctl: Any, inputs: list[Any]) -> list[float]:
    """The commands of ``ctl`` fed ``inputs`` from a reset."""
    ctl.reset()
    return [ctl.step(x, r) for x, r in inputs]


def controller_section(quick: bool) -> Section:
    """1: the paper's MPC step against the precomputed numpy gain, naive numpy, OSQP."""
    rig = ts.RigParams()
    n = 500 if quick else 2000
    xs, rs = _states(rig, n)
    ctl = ts.MPC.from_rig(rig)
    base = NumpyGain(ctl)
    cost = overhead()

    def closed() -> list[float]:  # fresh controllers a repetition (memory layout varies too)
        c = ts.MPC(ctl.law)
        return call_times(c.step, zip(xs, rs), cost=cost)

    def numpy_gain() -> list[float]:
        b = NumpyGain(ctl)
        return call_times(b.step, zip(xs, rs), cost=cost)

    cases: dict[str, Callable[[], list[float]]] = {
        "paper's MPC (twostage.MPC.step, compiled closed form)": closed,
        "numpy: the same law, precomputed (baseline)": numpy_gain,
        "numpy: the law's arrays rebuilt each step (naive)":
            lambda: bench_numpy(ctl, xs, rs, 1),
    }
    notes = []
    worst = max(abs(a - b) for a, b in zip(_replay(base, list(zip(xs, rs))),
                                           _replay(ctl, list(zip(xs, rs)))))
    notes.append(f"The precomputed numpy gain gives the same U as the closed form to "
                 f"{worst:.1e} V over the {n} inputs.")
    osqp_worst: list[float] = []
    try:
        import osqp  # noqa: F401

        def run_osqp() -> list[float]:
            times, w = bench_osqp(ctl, xs[:n // 4], rs[:n // 4], 1)
            osqp_worst.append(w)
            return times

        cases["OSQP: the same QP with the voltage bounds, warm start"] = run_osqp
    except ImportError:
        notes.append("OSQP is not installed (pip install -e '.[bench]'): its row is missing.")
    closed()  # warm-up
    out = Section("Controller step: the paper's MPC", "us", cases,
                  "numpy: the same law, precomputed (baseline)", notes,
                  inputs=f"{n} closed-loop inputs (a 1 Hz sine), horizon {ctl.horizon}")

    def finish(res: dict[str, Any]) -> None:
        if osqp_worst:
            res["notes"].append(f"OSQP's U agrees with the closed form to "
                                f"{max(osqp_worst):.1e} V (on the first {n // 4} inputs).")

    out.finish = finish
    return out


def _constrained_inputs(rig: ts.RigParams, quick: bool) -> list[Any]:
    """(x_meas, r_preview) logged from closed-loop runs of the constrained MPC: a step (the
    slew and voltage bounds active) and a 10 Hz sine (bench_controllers.py's inputs)."""
    return _inputs(rig, 0.25 if quick else 1.0)


def constrained_section(quick: bool) -> Section:
    """2: the constrained MPC against DAQP and OSQP on its own QP, every step."""
    rig = ts.RigParams()
    inputs = _constrained_inputs(rig, quick)
    law = PredictiveMPC.from_rig(rig, lam=FAST_LAM).law
    ctl = PredictiveMPC(law)
    daqp_every = DaqpEveryStep(law)
    cost = overhead()
    cases: dict[str, Callable[[], list[float]]] = {}

    def timer(make: Callable[[], Any]) -> Callable[[], list[float]]:
        def run() -> list[float]:  # a fresh controller (and solver workspace) a repetition
            c = make()
            c.reset()
            return call_times(c.step, inputs, cost=cost)
        return run

    cases["constrained MPC (twostage: free optimum, check, DAQP when a bound is active)"] = \
        timer(lambda: PredictiveMPC(law))
    cases["DAQP on its QP every step (baseline)"] = timer(lambda: DaqpEveryStep(law))
    ref = _replay(ctl, inputs)
    active = ctl.qp_solves
    notes = [f"Bounds are active on {active} of the {len(inputs)} steps (lambda = "
             f"{FAST_LAM:g}, N = {law.horizon}, voltage [{law.u_min:g}, {law.u_max:g}] V, "
             f"slew {law.du_max:g} V per sample)."]
    worst = max(abs(a - b) for a, b in zip(_replay(daqp_every, inputs), ref))
    notes.append(f"DAQP on every step gives the same U to {worst:.1e} V.")
    try:
        osqp_every = OsqpEveryStep(law)
        cases["OSQP on its QP every step (warm start, eps 1e-10)"] = timer(
            lambda: OsqpEveryStep(law))
        worst = max(abs(a - b) for a, b in zip(_replay(osqp_every, inputs), ref))
        notes.append(f"OSQP on every step gives the same U to {worst:.1e} V (its tolerance).")
    except ImportError:
        notes.append("OSQP is not installed (pip install -e '.[bench]'): its row is missing.")
    timer(lambda: PredictiveMPC(law))()  # warm-up
    return Section("Constrained MPC against its own QP", "us", cases,
                   "DAQP on its QP every step (baseline)", notes,
                   inputs=f"{len(inputs)} closed-loop inputs (a 1.25 -> 3.5 kN step, a 10 Hz "
                          "sine)")


PLAIN_C = r"""
/* The paper's folded law, written out by hand: the physical limit of one step. */
static double plain_u = 0.0, plain_xp0 = 0.0, plain_xp1 = 0.0;
static int plain_first = 1;
static const double G[TSMPC_HORIZON] = {%(gain)s};

static void plain_init(void) { plain_u = 0.0; plain_xp0 = plain_xp1 = 0.0; plain_first = 1; }

static double plain_step(const double *y, const double *r)
{
    double du = -(%(offset)r);
    int i;
    for (i = 0; i < TSMPC_HORIZON; ++i) du += G[i] * r[i];
    if (plain_first) {
        du -= %(kz0)r * y[0] + %(kz1)r * y[1] + %(kz2)r * plain_u;
    } else {
        du -= %(kx0)r * y[0] + %(kx1)r * y[1] + %(ku)r * plain_u;
        du += %(kp0)r * plain_xp0 + %(kp1)r * plain_xp1;
    }
    plain_u += du;
    if (plain_u > %(umax)r) plain_u = %(umax)r;
    else if (plain_u < %(umin)r) plain_u = %(umin)r;
    plain_xp0 = y[0];
    plain_xp1 = y[1];
    plain_first = 0;
    return plain_u;
}
"""

C_DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "twostage_mpc.h"
%(plain)s
static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    FILE *in = argc > 1 ? fopen(argv[1], "r") : NULL;
    int n = 0, cap = 8192, i, k, pass, reps = argc > 2 ? atoi(argv[2]) : 0;
    double *y = malloc(sizeof(double) * 2 * cap), *r = malloc(sizeof(double) * TSMPC_HORIZON * cap);
    double u, sink = 0, worst = 0, t0;
    static tsmpc_state s;
    if (argc < 3 || in == NULL) return 2;
    while (fscanf(in, " %%lf , %%lf", &y[2 * n], &y[2 * n + 1]) == 2) {
        for (k = 0; k < TSMPC_HORIZON; ++k) {
            if (fscanf(in, " , %%lf", &r[TSMPC_HORIZON * n + k]) != 1) return 2;
        }
        if (++n == cap) break;
    }
    tsmpc_init(&s, 0.0);
    plain_init();
    for (i = 0; i < n; ++i) {  /* the two agree on every input */
        tsmpc_step(&s, &y[2 * i], &r[TSMPC_HORIZON * i], &u);
        worst = fmax(worst, fabs(u - plain_step(&y[2 * i], &r[TSMPC_HORIZON * i])));
    }
    printf("agree %%.3g\n", worst);
    for (pass = 0; pass < 9; ++pass) {  /* alternate the two, pass by pass */
        t0 = now();
        for (k = 0; k < reps; ++k) {
            tsmpc_init(&s, 0.0);
            for (i = 0; i < n; ++i) {
                tsmpc_step(&s, &y[2 * i], &r[TSMPC_HORIZON * i], &u);
                sink += u;
            }
        }
        printf("export %%.4f\n", (now() - t0) / ((double)reps * n));
        t0 = now();
        for (k = 0; k < reps; ++k) {
            plain_init();
            for (i = 0; i < n; ++i) sink += plain_step(&y[2 * i], &r[TSMPC_HORIZON * i]);
        }
        printf("plain %%.4f\n", (now() - t0) / ((double)reps * n));
    }
    printf("sink %%g\n", sink);
    return 0;
}
"""


def c_section(quick: bool, stack: ExitStack) -> Section | None:
    """3: the exported C step against a plain C loop of the same arithmetic."""
    from twostage.export import export_c
    from twostage.export.harness import compile_c, find_compiler

    if find_compiler() is None:
        return None
    rig = ts.RigParams()
    law = ts.MPC.from_rig(rig).law
    values = {"gain": ", ".join(repr(float(g)) for g in law.gain), "offset": float(law.offset),
              "kz0": float(law.k_z[0]), "kz1": float(law.k_z[1]), "kz2": float(law.k_z[2]),
              "kx0": float(law.k_x[0]), "kx1": float(law.k_x[1]), "ku": float(law.k_u),
              "kp0": float(law.k_prev[0]), "kp1": float(law.k_prev[1]),
              "umax": float(law.u_max), "umin": float(law.u_min)}
    xs, rs = _states(rig, 500 if quick else 2000)
    agree = 0.0
    folder = Path(stack.enter_context(tempfile.TemporaryDirectory()))
    for name, text in export_c(rig).items():
        (folder / name).write_text(text)
    (folder / "bench.c").write_text(C_DRIVER % {"plain": PLAIN_C % values})
    exe = compile_c([folder / "bench.c", folder / "twostage_mpc.c"], folder / "bench",
                    flags=("-Wno-unused-result", "-Wno-unused-function"))
    path = folder / "inputs.csv"
    path.write_text("".join(",".join(f"{v:.17g}" for v in (*x, *(ri / 1e3 for ri in r)))
                            + "\n" for x, r in zip(xs, rs)))

    def run() -> dict[str, list[float]]:
        out = subprocess.run([str(exe), str(path), "200" if quick else "1000"],
                             capture_output=True, text=True, check=True).stdout
        got: dict[str, list[float]] = {"export": [], "plain": []}
        nonlocal agree
        for line in out.splitlines():
            key, value = line.split()
            if key in got:
                got[key].append(float(value))
            elif key == "agree":
                agree = max(agree, float(value))
        return got

    cache: dict[str, list[float]] = {}

    def export_case() -> list[float]:
        got = run()
        cache["plain"] = got["plain"]
        return got["export"]

    def plain_case() -> list[float]:
        return cache["plain"]  # the same executable's alternate passes

    out = Section("Exported C step against a plain C loop", "ns",
                  {"exported tsmpc_step (double, checks included)": export_case,
                   "plain C: the folded law's multiply-adds, no checks (baseline)":
                       plain_case},
                  "plain C: the folded law's multiply-adds, no checks (baseline)",
                  scale=1.0,
                  inputs=f"{len(xs)} closed-loop inputs (a 1 Hz sine), horizon "
                         f"{law.horizon}")

    def finish(res: dict[str, Any]) -> None:
        res["notes"].append(f"One executable (-O2) times both on the same {len(xs)} inputs, "
                            "alternating 9 passes; a sample is one pass's mean per step. They "
                            f"give the same U to {agree:.1e} V. The exported step adds the "
                            "input-range and finiteness checks of docs/export.md.")

    out.finish = finish
    return out


def fmu_section(quick: bool, stack: ExitStack) -> Section | None:
    """The plant FMU's step in C against the Python plant on the same commands."""
    from bench_fmu import c_ns_per_step, commands, python_ns_per_step

    from twostage.export.harness import find_compiler

    if find_compiler() is None:
        return None
    rig = ts.RigParams()
    u = commands(rig, 0.5 if quick else 2.0)
    tmp = stack.enter_context(tempfile.TemporaryDirectory())
    count = [0]

    def c_case() -> list[float]:
        count[0] += 1
        folder = Path(tmp) / f"rep{count[0]}"
        folder.mkdir()
        return c_ns_per_step(rig, u, folder)

    out = Section("Plant step: the C plant FMU against the Python plant", "ns",
                  {"plant FMU, fmi2DoStep in C (no Python)": c_case,
                   "Python HystereticPlant.advance + force (baseline)":
                       lambda: python_ns_per_step(rig, u)},
                  "Python HystereticPlant.advance + force (baseline)", scale=1.0,
                  notes=["A sample is one pass's mean per step over the commands (5 "
                         "passes per repetition); the C driver is compiled with -O2 "
                         "(bench_fmu.py). scripts/fmu_accuracy.py prints the two plants' "
                         "agreement."],
                  inputs=f"{len(u)} commands of the paper's MPC in a closed-loop 10 Hz "
                         "run, the default rig")
    return out


def robustness_section(quick: bool) -> Section:
    """The batch engine against the single-run loop on the default uncertainty set."""
    from twostage.robust.study import Item, StudyJob, run_items, run_row
    from twostage.robust.uncertainty import load_set

    rigs, single = (48, 4) if quick else (200, 8)
    uset = load_set().with_samples(rigs)
    job = StudyJob.from_set(uset)
    scenarios = ("step", "sine1", "sine10")
    per_rig = sum(uset.scenarios[sc]["duration"] for sc in scenarios)
    seed = [10**6]

    def items(n: int) -> list[Any]:
        seed[0] += 10**4
        return [Item(id=j * n + i, controller="mpc", scenario=sc, sample=i,
                     seed=seed[0] + i, values=job.samples[i])
                for j, sc in enumerate(scenarios) for i in range(n)]

    def batch() -> list[float]:
        t0 = time.perf_counter()
        run_items(uset, items(rigs))
        return [(time.perf_counter() - t0) / (rigs * per_rig)]

    def loop() -> list[float]:
        t0 = time.perf_counter()
        for it in items(single):
            run_row(uset, "mpc", it.scenario, it.values, it.seed)
        return [(time.perf_counter() - t0) / (single * per_rig)]

    run_items(uset, items(4))  # warm-up: first-use imports and compilation untimed
    out = Section("Robustness study: the batch engine against the single-run loop",
                  "ms per scenario-second",
                  {"batch engine, 1 process (twostage.robust.run_items)": batch,
                   "single-run loop, one simulate per rig (run_row, baseline)": loop},
                  "single-run loop, one simulate per rig (run_row, baseline)", scale=1e3)
    out.notes.append(f"The paper's MPC on the default set's step, 1 Hz and 10 Hz sine "
                        f"({per_rig:g} scenario-seconds per rig), {rigs} rigs per batch and "
                        f"{single} per loop repetition; each repetition draws fresh seeds. "
                        "Whole studies on 2 processes: benchmarks/bench_robustness.py.")
    out.inputs = "the shipped default uncertainty set (twostage robustness)"
    return out


def _sweep_spec(n: int, seed: int = 1) -> Any:
    """bench_sweep.py's sweep: one-second 10 Hz scenarios, wn, zeta and alpha perturbed."""
    from twostage.sweep.spec import parse_spec

    return parse_spec({
        "sweep": {"name": "bench", "sampling": "lhs", "samples": n, "seed": seed},
        "parameters": {"piezo.wn": {"low": 800.0, "high": 1400.0},
                       "piezo.zeta": {"low": 0.5, "high": 1.0},
                       "hysteresis.bouc_wen.alpha": {"low": 0.1, "high": 0.4}},
        "scenario": {"kind": "sine", "freq": 10.0, "duration": 1.0},
    })


def sweep_section(quick: bool) -> Section:
    """A sweep (Parquet parts written) by the batch engine against the single-run engine."""
    from twostage.sweep.run import run_sweep

    batch_n, single_n = (100, 12) if quick else (400, 40)
    seed = [1]

    def timed(engine: str, n: int) -> Callable[[], list[float]]:
        def run() -> list[float]:
            seed[0] += 1
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                run_sweep(_sweep_spec(n, seed[0]), Path(tmp) / "out", progress=False,
                          engine=engine)
                return [(time.perf_counter() - t0) / n]
        return run

    for engine in ("single", "batch"):  # first-use imports (pyarrow, the compiled loop)
        timed(engine, 4)()
    out = Section("Sweep: the batch engine against the single-run engine", "ms per scenario",
                  {"batch engine, 1 process (twostage sweep)": timed("batch", batch_n),
                   "single-run engine, 1 process (baseline)": timed("single", single_n)},
                  "single-run engine, 1 process (baseline)", scale=1e3)
    out.notes.append(f"One-second 10 Hz scenarios of the paper's MPC, wn, zeta and alpha "
                        f"perturbed (Latin hypercube), the rows written as Parquet parts; "
                        f"{batch_n} scenarios per batch repetition, {single_n} per single-run "
                        "one, fresh seeds each (benchmarks/bench_sweep.py adds 2 processes "
                        "and Dask).")
    out.inputs = "run_sweep in this process, a fresh folder each repetition"
    return out


def sweep_10k_section(say: Say) -> dict[str, Any]:
    """``twostage sweep benchmarks/sweep_10k.toml --workers 2``, once."""
    from twostage.cli import main as cli

    spec = Path(__file__).parent / "sweep_10k.toml"
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        cli(["sweep", str(spec), "--out", str(Path(tmp) / "out"), "--workers", "2", "-q"])
        wall = time.perf_counter() - t0
    say(f"  sweep of 10,000: {wall:.1f} s")
    return {"title": "twostage sweep of 10,000 one-second scenarios", "unit": "s",
            "baseline": None, "repeat": 1,
            "rows": [_once("twostage sweep benchmarks/sweep_10k.toml --workers 2, wall", wall)],
            "notes": ["A Latin hypercube over wn, zeta and alpha, 10 Hz sine, the paper's "
                      "MPC; one run, in-process after the imports."],
            "inputs": "one run"}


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
    plant = HystereticPlant(rig)
    if old:
        plant._map = None  # the array path of every sample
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

    code = ("import json, sys; sys.path.insert(0, sys.argv[1]); import _speed; "
            "print(json.dumps(_speed.one_second_times(sys.argv[3] == 'old', "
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


def _import_cpu() -> float:
    """CPU time [s] of a fresh interpreter importing what ``twostage reproduce`` needs."""
    import sys

    code = ("import time; c = time.process_time(); import twostage.cli, "
            "twostage.pipelines.reproduce, twostage.report, twostage.plotting; "
            "print(time.process_time() - c)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    return float(out.split()[-1])


def reproduce_parts() -> dict[str, float]:
    """CPU time [s] of each part of the report in this process, run and drawn
    (:func:`twostage.pipelines.reproduce.report_parts`, the application drawn once after
    its controllers): the work the default pool shares out."""
    from twostage.experiments.application import ApplicationRuns
    from twostage.pipelines.reproduce import report_parts, run_part
    from twostage.report import draw_part

    cpu: dict[str, float] = {}
    applied = []
    for part in report_parts(ts.RigParams()):
        c0 = time.process_time()
        runs, _ = run_part(part, draw=part.key != "application")  # as a worker does
        if part.key == "application":
            applied.append(runs)
        cpu[part.key] = cpu.get(part.key, 0.0) + time.process_time() - c0
    c0 = time.process_time()
    draw_part("application", ApplicationRuns.merge(applied))
    cpu["application"] += time.process_time() - c0
    return cpu


def reproduce_section(say: Say) -> dict[str, Any]:
    """5: ``twostage reproduce`` on the defaults with its default pool, against the same
    command in one process (``--workers 1``), in this process (imports already done); the
    parts' work and this machine's two-process throughput, which bound it from below."""
    from twostage.cli import main as cli

    def cpu_all() -> float:  # this process and its finished children (the pool's workers)
        t = os.times()
        return t.user + t.system + t.children_user + t.children_system

    def run(workers: int) -> tuple[float, float]:
        with tempfile.TemporaryDirectory() as tmp:
            w0, c0 = time.perf_counter(), cpu_all()
            cli(["reproduce", "--out", str(Path(tmp) / "report"), "-q",
                 "--workers", str(workers)])
            return time.perf_counter() - w0, cpu_all() - c0

    workers = max(1, os.cpu_count() or 1)
    wall, cpu = run(workers)
    wall1, cpu1 = run(1)
    say(f"  reproduce: {wall:.1f} s (--workers 1: {wall1:.1f} s)")
    parts = reproduce_parts()
    imports = _import_cpu()
    pair = pair_throughput(60, 3)
    work = sum(parts.values())
    bound = imports + work / (statistics.median(pair) if workers >= 2 else 1.0)
    say(f"  reproduce's parts: {work:.1f} s of CPU; two processes at once: "
        f"{statistics.median(pair):.2f}x one")
    verdict = "meets" if wall <= REPRODUCE_TARGET else "misses"
    rows = [_once(f"twostage reproduce (defaults, --workers {workers}), wall", wall, wall1),
            _once("twostage reproduce --workers 1 (baseline), wall", wall1, wall1, True),
            _once(f"--workers {workers}: CPU of all its processes", cpu),
            _once("--workers 1: CPU", cpu1),
            _once("imports of a fresh process, CPU", imports)]
    rows += [_once(f"part: {key}, run and drawn, CPU", value) for key, value in parts.items()]
    rows.append(_once("the parts together, CPU", work))
    return {"title": "twostage reproduce", "unit": "s", "baseline": None, "repeat": 1,
            "rows": rows,
            "pair_throughput": pair,
            "notes": [f"Target: <= {REPRODUCE_TARGET:g} s; {wall:.1f} s: {verdict} it.",
                      f"--workers {workers} (the default): every part a job in a forked "
                      "pool of that many processes, each part drawn in the worker that ran "
                      "it. One run each: no spread (not compared by --against).",
                      "Two processes at once on this machine get "
                      f"{statistics.median(pair):.2f}x the work of one done "
                      f"(range {min(pair):.2f}-{max(pair):.2f}x, {len(pair)} tries; the same "
                      "single-threaded simulations alone and in two forked copies).",
                      f"On {workers} cores a second of wall time holds at most {workers} s "
                      f"of CPU: the command's processes used {cpu:.1f} s, so it cannot take "
                      f"less than {cpu / workers:.1f} s; {REPRODUCE_TARGET:g} s needs its work "
                      f"below {workers * REPRODUCE_TARGET:g} s of CPU, "
                      f"{cpu / (workers * REPRODUCE_TARGET):.1f}x less. Where the work goes: "
                      "the parts' rows (each run and drawn in this process after the "
                      f"command, {work:.1f} s together; about {bound:.1f} s of wall time with "
                      "the imports, shared perfectly at the throughput above)."],
            "inputs": "one run each, in-process after the imports"}


def machine() -> dict[str, str]:
    """The machine, the versions and the date of the run."""
    import scipy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {"python": platform.python_version(), "numpy": np.__version__,
                "scipy": scipy.__version__, "twostage": ts.__version__}
    from importlib.metadata import PackageNotFoundError, version

    for dist in ("daqp", "osqp"):
        try:
            versions[dist] = version(dist)
        except PackageNotFoundError:
            versions[dist] = "not installed"
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, cwd=Path(__file__).parent).stdout.strip()
    except OSError:
        commit = ""
    return {"date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
            "cpu": cpu, "cores": str(os.cpu_count()), "system": platform.platform(),
            "commit": commit or "unknown",
            "load": " ".join(f"{v:.2f}" for v in os.getloadavg()),
            **versions}


def run_all(*, repeat: int, quick: bool, say: Say) -> dict[str, Any]:
    """Every section; the JSON ``run.py`` writes. The sections' repetitions are interleaved
    (:class:`Section`); the one-off commands (the 10,000-scenario sweep, reproduce) last."""
    t0 = time.perf_counter()
    info = machine()
    with ExitStack() as stack:
        sections: list[Section] = [controller_section(quick), constrained_section(quick)]
        for extra in (c_section(quick, stack), fmu_section(quick, stack)):
            if extra is not None:
                sections.append(extra)
        sections += single_run_sections(quick)
        sections += [robustness_section(quick), sweep_section(quick)]
        for rep in range(repeat):
            for sec in sections:
                sec.repetition()
            say(f"  repetition {rep + 1}/{repeat} of {len(sections)} sections "
                f"({time.perf_counter() - t0:.0f} s)")
        results = [sec.result() for sec in sections]
    if not quick:
        results.append(sweep_10k_section(say))
        results.append(reproduce_section(say))
    return {"machine": info, "quick": quick, "repeat": repeat, "sections": results,
            "duration_s": time.perf_counter() - t0}


# --------------------------------------------------------------------------- output


def _fmt(v: float) -> str:
    return f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"


def render(results: dict[str, Any]) -> str:
    """docs/speed.md."""
    m = results["machine"]
    lines = ["# Speed", "",
             "Generated by `python benchmarks/run.py" + (" --quick" if results["quick"] else "")
             + "`; do not edit by hand. Each case is timed beside its baseline in the same "
             "repetition of the same process (the garbage collector off while a case runs, as "
             "timeit does), and the sections' repetitions are interleaved "
             "over the run (the first of every section, then the second, ...), so a spread "
             "covers the machine's drift over the whole run. *Speed-up* = the baseline's "
             "median time / the "
             "case's, per repetition: the table gives the median over the repetitions and "
             "their range (the spread); two runs agree when their speed-ups differ by no "
             "more than the spread the earlier run reports (`run.py --against`).", "",
             "| machine | |", "| --- | --- |"]
    lines += [f"| {k} | {v} |" for k, v in m.items()]
    lines += ["", f"{results['repeat']} repetitions per section; the whole run took "
              f"{results['duration_s']:.0f} s.", ""]
    for sec in results["sections"]:
        u = sec["unit"]
        lines += [f"## {sec['title']}", "", sec.get("inputs", "") + ".", "",
                  f"| case | median [{u}] | p99 [{u}] | speed-up | spread | samples |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for r in sec["rows"]:
            if r["speedup"] is None:
                su = spread = "-"
            elif r["baseline"]:
                su, spread = "1 (baseline)", "-"
            else:
                su = f"{r['speedup']:.2f}x"
                spread = f"{r['speedup_lo']:.2f}-{r['speedup_hi']:.2f}x"
            lines.append(f"| {r['case']} | {_fmt(r['median'])} | {_fmt(r['p99'])} | {su} | "
                         f"{spread} | {r['samples']} |")
        lines += [""] + [f"- {n}" for n in sec["notes"]] + [""]
    return "\n".join(lines)


def _row(results: dict[str, Any], title: str, start: str) -> dict[str, Any] | None:
    for sec in results["sections"]:
        if sec["title"] == title:
            for r in sec["rows"]:
                if r["case"].startswith(start):
                    return dict(r, unit=sec["unit"])
    return None


def headline(results: dict[str, Any]) -> list[str]:
    """The README's figures: each with its ratio to its baseline."""
    out = []
    spec = [("Controller step: the paper's MPC", "paper's MPC",
             "the paper's MPC step", "the same law as a precomputed numpy gain"),
            ("Controller step: the paper's MPC", "OSQP", "OSQP on the same QP",
             "the precomputed numpy gain"),
            ("Constrained MPC against its own QP", "constrained MPC", "the constrained MPC step",
             "DAQP solving its QP on every step"),
            ("Constrained MPC against its own QP", "OSQP", "OSQP on the same QP",
             "DAQP on every step"),
            ("Exported C step against a plain C loop", "exported", "the exported C step",
             "a plain C loop of the same multiply-adds"),
            ("One simulated second: wall time", "this tree", "one simulated second (design "
             "included), wall", "the 0.11.0 path"),
            ("One simulated second: CPU time", "this tree", "the same, CPU", "the 0.11.0 path"),
            ("Plant step: the C plant FMU against the Python plant", "plant FMU",
             "the plant FMU's step in C", "the Python plant"),
            ("Robustness study: the batch engine against the single-run loop", "batch",
             "a robustness study's batch engine (1 process)", "the single-run loop"),
            ("Sweep: the batch engine against the single-run engine", "batch",
             "a sweep's batch engine (1 process, Parquet written)", "the single-run engine")]
    for title, start, what, base in spec:
        r = _row(results, title, start)
        if r is None:
            continue
        sp, lo, hi = r["speedup"], r["speedup_lo"], r["speedup_hi"]
        if sp >= 1:
            rel = f"{sp:.2f}x faster than {base} (range {lo:.2f}-{hi:.2f}x)"
        else:
            rel = f"{1 / sp:.2f}x slower than {base} (range {1 / hi:.2f}-{1 / lo:.2f}x)"
        out.append(f"- {what}: {_fmt(r['median'])} {r['unit']} median, {rel}")
    r = _row(results, "twostage reproduce", "twostage reproduce (defaults")
    if r is not None and r["speedup"] is not None:
        out.append(f"- `twostage reproduce` on the defaults: {r['median']:.1f} s, "
                   f"{r['speedup']:.2f}x faster than the same command with --workers 1 "
                   f"(one run each; target <= {REPRODUCE_TARGET:g} s)")
    return out


def _section_table(results: dict[str, Any], title: str) -> list[str]:
    """One section of speed.md as a block for another page (empty if the run had none)."""
    chosen = [s for s in results["sections"] if s["title"] == title]
    if not chosen:
        return [f"(This run has no section \"{title}\".)"]
    text = render({**results, "sections": chosen})
    return text.split(f"## {title}", 1)[1].strip().splitlines()


def blocks(results: dict[str, Any]) -> dict[str, list[str]]:
    """The generated blocks, by name."""
    stamp = (f"From `docs/speed.md` ({results['machine']['date']}, commit "
             f"{results['machine']['commit']}; `python benchmarks/run.py` regenerates both).")
    return {
        "headline": [stamp, ""] + headline(results),
        "controllers": [stamp, ""] + _section_table(results, "Controller step: the paper's MPC")
        + [""] + _section_table(results, "Constrained MPC against its own QP"),
        "export": [stamp, ""] + _section_table(results, "Exported C step against a plain C loop"),
        "robustness": [stamp, ""] + _section_table(
            results, "Robustness study: the batch engine against the single-run loop"),
        "sweep": [stamp, ""] + _section_table(
            results, "Sweep: the batch engine against the single-run engine")
        + [""] + _section_table(results, "twostage sweep of 10,000 one-second scenarios"),
    }


BLOCK = re.compile(r"(<!-- speed:(?P<name>[a-z]+) -->\n)(?P<body>.*?)(<!-- /speed -->)", re.S)
PAGES = ("README.md", "docs/controllers.md", "docs/export.md", "docs/robustness.md",
         "docs/sweeps.md")


def update_blocks(root: Path, results: dict[str, Any]) -> list[Path]:
    """Rewrite every ``<!-- speed:NAME -->`` block of :data:`PAGES`; the pages changed."""
    made = blocks(results)
    changed = []
    for page in PAGES:
        path = root / page
        text = path.read_text()

        def fill(m: re.Match[str]) -> str:
            name = m.group("name")
            if name not in made:
                return m.group(0)
            return m.group(1) + "\n".join(made[name]) + "\n" + m.group(4)

        new = BLOCK.sub(fill, text)
        if new != text:
            write_atomic(path, new)
            changed.append(path)
    return changed


def agreement(old: dict[str, Any], new: dict[str, Any]) -> tuple[list[str], bool]:
    """Every speed-up of ``new`` against ``old``'s: the difference within the spread ``old``
    reports (its range over the repetitions), as issue 19 asks of two runs."""
    lines, ok = ["agreement with the earlier run (|difference| <= the spread it reports):"], True
    for sec in new["sections"]:
        before = next((s for s in old["sections"] if s["title"] == sec["title"]), None)
        if before is None:
            continue
        for r in sec["rows"]:
            b = next((x for x in before["rows"] if x["case"] == r["case"]), None)
            if b is None or r["speedup"] is None or r["baseline"] or r["samples"] < 2:
                continue
            spread = b["speedup_hi"] - b["speedup_lo"]
            diff = abs(r["speedup"] - b["speedup"])
            agree = diff <= spread
            ok &= agree
            lines.append(f"  {sec['title']} / {r['case']}: {b['speedup']:.3g}x then "
                         f"({b['speedup_lo']:.3g}-{b['speedup_hi']:.3g}x), {r['speedup']:.3g}x "
                         f"now, difference {diff:.2g} {'<=' if agree else '>'} spread "
                         f"{spread:.2g}: {'agrees' if agree else 'DIFFERS'}")
    return lines, ok
