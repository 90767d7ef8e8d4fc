"""The benchmarks' harness: a case timed beside its baseline, repetition by repetition.

``run.py`` is the script; each ``sec_*.py`` is one section of it (a function returning a
:class:`Section`, or a one-off row built with :func:`once`); ``docs_blocks.py`` renders
the results and rewrites the docs' speed blocks. Every figure is a sample of this run;
nothing is copied from elsewhere.
"""

from __future__ import annotations

import datetime
import gc
import os
import platform
import statistics
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import twostage as ts
from twostage.files import atomic_write_text

Say = Callable[[str], None]
#: The single-run target of issue 19 [s], and reproduce's.
SINGLE_RUN_TARGET = 8e-3
REPRODUCE_TARGET = 5.0


def write_atomic(path: Path, text: str) -> None:
    """``text`` to ``path`` through a temporary file and a rename: never half written."""
    atomic_write_text(path, text)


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


def once(case: str, value: float, base: float | None = None, baseline: bool = False
          ) -> dict[str, Any]:
    """The row of a command timed once (no spread), its speed-up over ``base`` if any."""
    sp = None if base is None else base / value
    return {"case": case, "baseline": baseline, "median": value, "p99": value,
            "samples": 1, "speedup": sp, "speedup_lo": sp, "speedup_hi": sp}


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
