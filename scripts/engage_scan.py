"""How the supervisor's approach and force-ramp settings were chosen.

For each setting, engages the default rig to 4 kN over the report's grid
(true gap 2.0 / 2.5 / 3.0 mm x contact stiffness -30 / 0 / +30 %, noise seeds
0-3) and prints the worst cases: contact-detection delay, preload error, the
force the approach's hit leaves before the squeeze ("hit", which must stay
below the 1.25 kN preload for the squeeze, not the rotor's kinetic energy, to
set the preload), engagement time and the overshoot of the clamp force:

    python scripts/engage_scan.py            # all tables
    python scripts/engage_scan.py approach   # one table: approach | travel | rate | constant

docs/engagement.md quotes its output.
"""

from __future__ import annotations

import argparse
import itertools
from typing import Any

import numpy as np

import twostage as ts
from twostage.sim.engage import simulate_engagement

GRID = list(itertools.product((2.0e-3, 2.5e-3, 3.0e-3), (0.7, 1.0, 1.3)))


def grid_summary(overrides: dict[str, Any], seeds: int = 4) -> dict[str, float]:
    rig = ts.RigParams().replace_dotted(overrides)
    delay, err, hit, eng, over, faults = [], [], [], [], [], 0
    for seed, (gap, scale) in itertools.product(range(seeds), GRID):
        true = rig.replace_dotted({"load.gap": gap, "load.contact_k1": 5e6 * scale,
                                   "load.contact_k3": 5e14 * scale})
        res = simulate_engagement(rig, 4000.0, plant_rig=true, hold_time=0.2, release=False,
                                  seed=seed)
        m = res.metrics()
        faults += m["fault"] is not None
        if m["detection_delay_s"] is None or m["preload_error_pct"] is None:
            continue
        delay.append(1e3 * m["detection_delay_s"])
        err.append(m["preload_error_pct"])
        squeeze = next((tr.time for tr in res.transitions if tr.target == "STROKE/squeeze"),
                       None)
        hit.append(float(np.interp(squeeze, res.t, res.force)) if squeeze else np.nan)
        eng.append(m["engagement_time_s"] if m["engagement_time_s"] is not None else np.nan)
        over.append(100.0 * (res.force.max() - 4000.0) / 4000.0)
    if not delay:
        return {"faults": float(faults)}
    return {"delay_min": min(delay), "delay_max": max(delay), "err_min": min(err),
            "err_max": max(err), "hit_max": float(np.nanmax(hit)),
            "eng_max": float(np.nanmax(eng)) if np.any(np.isfinite(eng)) else np.nan,
            "over_max": max(over), "faults": float(faults)}


def row(label: str, s: dict[str, float]) -> str:
    if "delay_max" not in s:
        return f"  {label:28s} no run reached the force phase"
    why = " (unreachable: preload too high)" if s["faults"] and s["err_max"] > 50 else ""
    return (f"  {label:28s} delay {s['delay_min']:4.2f}-{s['delay_max']:4.2f} ms  "
            f"preload {s['err_min']:+5.1f}..{s['err_max']:+5.1f} %  hit <= {s['hit_max']:5.0f} N  "
            f"engaged <= {s['eng_max']:.3f} s  overshoot <= {s['over_max']:4.1f} %  "
            f"faults {s['faults']:.0f}{why}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("table", nargs="?", default="all",
                        choices=("all", "approach", "travel", "rate", "constant"))
    args = parser.parse_args()
    n = 4 * len(GRID)
    if args.table in ("all", "constant"):
        print("Constant voltage all the way (no slow approach): fast_travel beyond the gap")
        for volts in (24.0, 12.0):
            s = grid_summary({"supervisor.fast_voltage": volts,
                              "supervisor.fast_travel": 3.4e-3}, seeds=1)
            print(row(f"{volts:g} V", s))
    if args.table in ("all", "approach"):
        print(f"Slow-approach voltage (fast_travel 1.0 mm), worst of {n} runs")
        for volts in (7.0, 8.0, 9.0, 10.0, 11.0, 12.0):
            print(row(f"approach_voltage {volts:g} V",
                      grid_summary({"supervisor.approach_voltage": volts})))
    if args.table in ("all", "travel"):
        print(f"End of the fast approach (approach 9 V), worst of {n} runs")
        for travel in (0.8e-3, 1.0e-3, 1.2e-3, 1.5e-3):
            print(row(f"fast_travel {travel * 1e3:g} mm",
                      grid_summary({"supervisor.fast_travel": travel})))
    if args.table in ("all", "rate"):
        print(f"Force-reference ramp in the force phase, worst of {n} runs")
        for rate in (30e3, 60e3, 100e3, 120e3, 150e3, 1e9):
            label = "step (no ramp)" if rate >= 1e9 else f"force_rate {rate / 1e3:g} kN/s"
            print(row(label, grid_summary({"supervisor.force_rate": rate})))


if __name__ == "__main__":
    main()
