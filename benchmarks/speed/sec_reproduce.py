"""Section 6: ``twostage reproduce`` on the defaults against ``--workers 1``, its parts'
work and the machine's two-process throughput."""

from __future__ import annotations

import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from harness import REPRODUCE_TARGET, Say, once
from sec_single_run import pair_throughput

import twostage as ts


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
    rows = [once(f"twostage reproduce (defaults, --workers {workers}), wall", wall, wall1),
            once("twostage reproduce --workers 1 (baseline), wall", wall1, wall1, True),
            once(f"--workers {workers}: CPU of all its processes", cpu),
            once("--workers 1: CPU", cpu1),
            once("imports of a fresh process, CPU", imports)]
    rows += [once(f"part: {key}, run and drawn, CPU", value) for key, value in parts.items()]
    rows.append(once("the parts together, CPU", work))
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
