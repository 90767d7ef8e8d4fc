"""Time of ``import twostage`` in fresh interpreters, against ``import numpy`` in the same run.

Each import is timed by ``python -X importtime`` (its cumulative microseconds for the
top-level module) in a new interpreter, 9 times; the median is printed with the
baseline ``import numpy`` (which twostage needs anyway) measured the same way:

    python benchmarks/bench_import.py
"""

from __future__ import annotations

import statistics
import subprocess
import sys


def import_us(module: str) -> int:
    """Cumulative import time of ``module`` in a fresh interpreter [us]."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-c", f"import {module}"],
                          capture_output=True, text=True, check=True)
    for line in proc.stderr.splitlines():
        parts = [p.strip() for p in line.split("|")]
        if len(parts) == 3 and parts[2] == module:
            return int(parts[1])
    raise RuntimeError(f"no importtime line for {module}")


def main() -> None:
    rounds = 9
    medians = {}
    for module in ("numpy", "twostage"):
        import_us(module)  # warm the file cache
        medians[module] = statistics.median(import_us(module) for _ in range(rounds))
    print(f"import time, median of {rounds} fresh interpreters (python -X importtime):")
    for module, us in medians.items():
        print(f"  import {module:9s} {us / 1e3:7.1f} ms")
    print(f"  twostage / numpy: {medians['twostage'] / medians['numpy']:.2f}x "
          "(target: import twostage <= 250 ms)")


if __name__ == "__main__":
    main()
