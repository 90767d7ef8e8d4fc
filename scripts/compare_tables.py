"""The comparison on the nominal rig and on the realistic rig, as Markdown tables.

Every controller is designed from the nominal rig in both; the second table simulates the
realistic rig (``--true-preset realistic``: one sample of I/O delay, a 500 Hz load cell, a
16-bit ADC, creep, the stiffening pad). RMS errors [%] with the load cell's noise, the step's
settling time and overshoot:

    python scripts/compare_tables.py

docs/controllers.md quotes its output; ``twostage compare [--true-preset realistic]`` writes
the full tables.
"""

from __future__ import annotations

import twostage as ts
from twostage.experiments.compare import run_comparison
from twostage.presets import preset_overrides, true_rig


def table(rows: list[dict]) -> str:  # type: ignore[type-arg]
    head = ("| controller | step | 1 Hz | 10 Hz | 25 Hz | 50 Hz | square 5 Hz | "
            "step settling [ms] | overshoot [%] |\n| --- " + "| --- " * 8 + "|")
    lines = [head]
    names: list[str] = []
    for r in rows:
        if r["controller"] not in names:
            names.append(r["controller"])
    for name in names:
        cell = {r["scenario"]: r for r in rows if r["controller"] == name and r["noise"] == "noise"}
        st = cell["step"]
        settle = "-" if st["settling_time_s"] is None else f"{1e3 * st['settling_time_s']:.0f}"
        rms = " | ".join(f"{cell[k]['rms_error_pct']:.2f}" for k in
                         ("step", "sine1", "sine10", "sine25", "sine50", "square5"))
        lines.append(f"| {name} | {rms} | {settle} | {st['overshoot_pct']:.2f} |")
    return "\n".join(lines)


def main() -> None:
    rig = ts.RigParams()
    print("nominal rig (the truth is the nominal rig)\n")
    print(table(run_comparison(rig)[0]))
    print("\nrealistic rig (controllers still designed from the nominal rig)\n")
    print(table(run_comparison(rig, true_rig=true_rig(rig, preset_overrides("realistic")))[0]))


if __name__ == "__main__":
    main()
