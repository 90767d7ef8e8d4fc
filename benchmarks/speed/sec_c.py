"""Section 3: the exported C step against a plain C loop of the same arithmetic (the C
sources beside, in ``csrc/``: ``plain_law.c.in`` and ``driver.c.in``, filled in with
Python's ``%`` formatting)."""

from __future__ import annotations

import subprocess
import tempfile
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from bench_controller import _states
from harness import Section

import twostage as ts

CSRC = Path(__file__).parent / "csrc"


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
    plain = (CSRC / "plain_law.c.in").read_text() % values
    (folder / "bench.c").write_text((CSRC / "driver.c.in").read_text() % {"plain": plain})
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
