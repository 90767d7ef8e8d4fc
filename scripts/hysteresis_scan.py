"""Calibration of the hysteresis defaults against the paper's "approximately 10-15%".

Prints the open-loop loop width of the paper's Fig. 9 experiment (1 Hz sine,
2-4 kN reference, static-inverse voltage) and of the quasi-static full-range
loop (-200 <-> 1000 V) for Bouc-Wen alpha, Prandtl-Ishlinskii r_max and Preisach width
values:

    python scripts/hysteresis_scan.py
"""

from __future__ import annotations

import numpy as np

import twostage as ts
from twostage.hysteresis import make_hysteresis
from twostage.sim.metrics import hysteresis_width_pct
from twostage.sim.references import Sine


def widths(rig: ts.RigParams) -> tuple[float, float]:
    res = ts.simulate(rig, ts.OpenLoop.from_rig(rig),
                      Sine(mean=3000.0, amplitude=1000.0, freq=1.0), duration=2.0)
    h = make_hysteresis(rig)
    cycle = [np.linspace(1000, -200, 600), np.linspace(-200, 1000, 600)]
    v = np.concatenate([np.linspace(0, 1000, 500)] + cycle * 6)
    y = h.response(v)
    return res.metrics()["hysteresis_width_pct"] or 0.0, hysteresis_width_pct(
        v[-1200:], y[-1200:]) or 0.0


def main() -> None:
    base = ts.RigParams()
    print("model               value    Fig. 9 width [%]   full-range width [%]")
    for alpha in (0.25, 0.3, 0.35, 0.4):
        rig = base.replace_dotted({"hysteresis.model": "bouc-wen",
                                   "hysteresis.bouc_wen.alpha": alpha})
        fig9, full = widths(rig)
        print(f"bouc-wen alpha     {alpha:6.2f}    {fig9:8.1f}           {full:8.1f}")
    for r_max in (80.0, 100.0, 110.0, 120.0, 140.0, 180.0):
        rig = base.replace_dotted({"hysteresis.model": "prandtl-ishlinskii",
                                   "hysteresis.prandtl_ishlinskii.r_max": r_max})
        fig9, full = widths(rig)
        print(f"PI r_max [V]       {r_max:6.0f}    {fig9:8.1f}           {full:8.1f}")
    for width in (0.15, 0.2, 0.25, 0.3):
        rig = base.replace_dotted({"hysteresis.model": "preisach",
                                   "hysteresis.preisach.width": width})
        fig9, full = widths(rig)
        print(f"Preisach width     {width:6.2f}    {fig9:8.1f}           {full:8.1f}")


if __name__ == "__main__":
    main()
