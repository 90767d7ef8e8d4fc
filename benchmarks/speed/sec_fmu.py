"""Section 3b: the plant FMU's step in C against the Python plant."""

from __future__ import annotations

import tempfile
from contextlib import ExitStack
from pathlib import Path

from harness import Section

import twostage as ts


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
