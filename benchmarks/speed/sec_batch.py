"""Section 5: a robustness study's and a sweep's batch engine against the single-run loop;
the 10,000-scenario sweep, once."""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from harness import Say, Section, once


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

    spec = Path(__file__).resolve().parent.parent / "sweep_10k.toml"
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        cli(["sweep", str(spec), "--out", str(Path(tmp) / "out"), "--workers", "2", "-q"])
        wall = time.perf_counter() - t0
    say(f"  sweep of 10,000: {wall:.1f} s")
    return {"title": "twostage sweep of 10,000 one-second scenarios", "unit": "s",
            "baseline": None, "repeat": 1,
            "rows": [once("twostage sweep benchmarks/sweep_10k.toml --workers 2, wall", wall)],
            "notes": ["A Latin hypercube over wn, zeta and alpha, 10 Hz sine, the paper's "
                      "MPC; one run, in-process after the imports."],
            "inputs": "one run"}
