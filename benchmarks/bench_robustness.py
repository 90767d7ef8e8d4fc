"""Robustness throughput: scenario-seconds per wall second on the default uncertainty set.

The paper's MPC on the default set's force-phase scenarios (the step, 0.5 s; the 1 Hz
sine, 2 s; the 10 Hz sine, 1 s: 3.5 scenario-seconds per rig) over rigs drawn from the
shipped default set (fractional I/O delay, load-cell bandwidth, creep on half the rigs,
the slew-limited amplifier, Bouc-Wen), as a study runs them (each rig built once, the
metrics of every row computed), measured in the same run:

- the plain single-run loop (``run_row``: one ``twostage.simulate`` per rig), the baseline;
- the batch engine in one process, and on 2 processes (the rigs split in two);
- every other controller of the set on the single-run engine (they are not vectorised).

With ``--study`` it also times the whole default study (``twostage robustness``, 2
workers, the worst-case search included):

    python benchmarks/bench_robustness.py [--rigs 800] [--single 20] [--repeat 3] [--study]

The batch figures are the median of ``--repeat`` runs, each on fresh rigs (this VM's speed
varies by up to 2x from one minute to the next; the ratio to the baseline varies less).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the study's workers run

from twostage.robust.study import Item, StudyJob, run_items, run_row  # noqa: E402
from twostage.robust.uncertainty import load_set  # noqa: E402
from twostage.runner import run_chunk_of, worker_pool  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rigs", type=int, default=800, help="rigs for the batch engine")
    parser.add_argument("--single", type=int, default=20, help="rigs for the single runs")
    parser.add_argument("--repeat", type=int, default=3, help="batch runs (median)")
    parser.add_argument("--study", action="store_true", help="time the whole default study")
    args = parser.parse_args()
    uset = load_set().with_samples(max(args.rigs, args.single))
    job = StudyJob.from_set(uset)
    scenarios = ("step", "sine1", "sine10")
    duration = sum(uset.scenarios[s]["duration"] for s in scenarios)  # per rig

    def items(controller: str, n: int, first: int = 0) -> list[Item]:
        return [Item(id=j * n + i, controller=controller, scenario=sc, sample=i,
                     seed=first + i, values=job.samples[i])
                for j, sc in enumerate(scenarios) for i in range(n)]

    run_items(uset, items("mpc", 8, 10**6))  # warm-up: first-use imports untimed
    print(f"default set, the paper MPC on {', '.join(scenarios)} ({duration:g} scenario-s "
          f"per rig), this machine ({os.cpu_count()} cores)")
    t0 = time.perf_counter()
    for it in items("mpc", args.single, 2 * 10**6):
        run_row(uset, "mpc", it.scenario, it.values, it.seed)
    base = args.single * duration / (time.perf_counter() - t0)
    print(f"  {'paper MPC, single-run loop':42s} {base:8.1f} scenario-s per wall-s   (1.00x)")
    rates = []
    for rep in range(args.repeat):
        t0 = time.perf_counter()
        run_items(uset, items("mpc", args.rigs, (5 + rep) * 10**6))
        rates.append(args.rigs * duration / (time.perf_counter() - t0))
    one = statistics.median(rates)
    print(f"  {'paper MPC, batch engine, 1 process':42s} {one:8.1f} scenario-s per wall-s   "
          f"({one / base:5.1f}x; median of {args.repeat})")
    with worker_pool(2) as pool:
        warm = [pool.submit(run_chunk_of, job, items("mpc", 32, 3 * 10**6 + 100 * j))
                for j in range(4)]
        for f in warm:  # both workers started and warmed (imports) before the timing
            f.result()
        rates = []
        for rep in range(args.repeat):
            work = [items("mpc", args.rigs, (20 + rep) * 10**6)[i::2] for i in range(2)]
            t0 = time.perf_counter()
            futures = [pool.submit(run_chunk_of, job, w) for w in work]
            for f in futures:
                f.result()
            rates.append(args.rigs * duration / (time.perf_counter() - t0))
        two = statistics.median(rates)
    print(f"  {'paper MPC, batch engine, 2 processes':42s} {two:8.1f} scenario-s per wall-s   "
          f"({two / base:5.1f}x; median of {args.repeat}, range {min(rates):.0f}-"
          f"{max(rates):.0f})   target 3000: {'met' if two >= 3000 else 'NOT met'}")
    for c in uset.controllers:
        if c == "mpc":
            continue
        n = max(2, args.single // 4)
        t0 = time.perf_counter()
        run_items(uset, items(c, n, 6 * 10**6))
        rate = n * duration / (time.perf_counter() - t0)
        print(f"  {c + ', single-run engine, 1 process':42s} {rate:8.1f} scenario-s per wall-s")
    if args.study:
        from twostage.robust.report import run_study

        full = load_set()
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            data = run_study(full, tmp, workers=2, progress=False)
            wall = time.perf_counter() - t0
        assert data is not None
        print(f"  the default study ({data['rows']} rows, worst cases included, 2 workers): "
              f"{wall:.1f} s   target 300 s: {'met' if wall <= 300 else 'NOT met'}")


if __name__ == "__main__":
    main()
