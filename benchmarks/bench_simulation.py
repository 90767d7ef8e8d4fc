"""Closed-loop simulation speed: simulated seconds per wall second.

Times one run of 1 simulated second (1000 samples) of the paper's MPC on the
default hysteretic rig (Bouc-Wen, amplifier limit, load-cell noise), for each
hysteresis model, the realistic rig (``--true-preset realistic``: delay, load-cell filter,
ADC, creep, contact law), and the exact linear plant as the baseline in the same run;
then a whole two-stage engagement (stroke phase, supervisor, force phase):

    python benchmarks/bench_simulation.py
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import twostage as ts
from twostage.sim.references import Sine


def time_run(rig: ts.RigParams, repeat: int, truth: ts.RigParams | None = None) -> list[float]:
    ref = Sine(mean=3000.0, amplitude=1000.0, freq=10.0)
    times = []
    for _ in range(repeat):
        ctl = ts.MPC.from_rig(rig)
        t0 = time.perf_counter()
        ts.simulate(rig, ctl, ref, duration=1.0, true_rig=truth)
        times.append(time.perf_counter() - t0)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    base = ts.RigParams()
    cases = {
        "hysteretic, bouc-wen (default)": base,
        "hysteretic, prandtl-ishlinskii": base.replace_dotted(
            {"hysteresis.model": "prandtl-ishlinskii"}),
        "hysteretic, no hysteresis": base.replace_dotted({"hysteresis.model": "none"}),
        "linear plant (baseline)": base.replace_dotted({"simulation.plant": "linear"}),
    }
    from twostage.presets import preset_overrides, true_rig

    truths = {"realistic rig (true preset)": true_rig(base, preset_overrides("realistic"))}
    time_run(base, 2)  # warm-up
    print(f"1 simulated second (1000 samples, {base.simulation.substeps} substeps), "
          f"median of {args.repeat} runs")
    medians = {name: float(np.median(time_run(rig, args.repeat)))
               for name, rig in cases.items()}
    medians.update({name: float(np.median(time_run(base, args.repeat, truth)))
                    for name, truth in truths.items()})
    baseline = medians["linear plant (baseline)"]
    for name, med in medians.items():
        print(f"  {name:32s} {med * 1e3:7.1f} ms per run  {1.0 / med:7.1f} sim-s per wall-s  "
              f"({med / baseline:.2f}x the linear plant)")
    # A whole engagement: motor, screw and contact (20 substeps) plus the force phase.
    runs, sim_s = [], 0.0
    for _ in range(max(3, args.repeat // 4)):
        t0 = time.perf_counter()
        res = ts.simulate_engagement(base, 4000.0, hold_time=0.3, release=True)
        runs.append(time.perf_counter() - t0)
        sim_s = float(res.t[-1])
    med = float(np.median(runs))
    print(f"engagement RELEASED -> 4 kN -> RELEASED ({sim_s:.2f} s simulated, "
          f"{base.simulation.motor_substeps} motor substeps), median of {len(runs)} runs")
    print(f"  {'two-stage rig + supervisor':32s} {med * 1e3:7.1f} ms per run  "
          f"{sim_s / med:7.1f} sim-s per wall-s  "
          f"({med / sim_s / baseline:.2f}x the linear plant per simulated second)")


if __name__ == "__main__":
    main()
