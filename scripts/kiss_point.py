"""The learned kiss point: ten engagements in a row from clearances of 0.05 to 3 mm.

    python scripts/kiss_point.py [--preset brake] [--count 10] [--wear-um 20]

One supervisor engages the preset to its target ``count`` times
(:func:`twostage.sim.engage.simulate_engagements`): each plant starts at the gap the last
release left, plus the pads' wear per engagement. Printed per engagement: the true gap, the
command-to-contact time, the apply time, the stroke phase's largest force over the latched
preload (1.000: no impact above it), where the fast step handed over to the slow approach
and the kiss point the supervisor predicts for the next engagement.
The first engagement knows nothing (the whole clearance slowly on the brakes, the clutch's
1 mm fast travel); the next ones run fast to the learned kiss point less its margin
(docs/engagement.md, "The learned kiss point").
"""

from __future__ import annotations

import argparse

from twostage.presets import RIG_PRESETS, rig_from_preset
from twostage.sim.engage import simulate_engagements

GAPS_MM = (0.05, 0.1, 0.3, 1.0, 3.0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="brake", choices=tuple(RIG_PRESETS))
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--wear-um", type=float, default=20.0)
    args = ap.parse_args(argv)
    rig = rig_from_preset(args.preset)
    target = rig.experiments.engage_target
    worst = 0.0
    for gap_mm in GAPS_MM:
        runs = simulate_engagements(rig, target, args.count, wear=args.wear_um * 1e-6,
                                    truth=rig.replace_dotted({"load.gap": gap_mm * 1e-3}))
        print(f"\n{args.preset}, first clearance {gap_mm:g} mm, wear {args.wear_um:g} um per "
              "engagement")
        print(f"{'#':>3} {'gap mm':>7} {'slow from mm':>12} {'contact s':>9} {'apply s':>8} "
              f"{'peak/preload':>12} {'next kiss mm':>12} {'fault':>6}")
        for k, res in enumerate(runs, 1):
            m = res.metrics()
            touch = m["contact_time_s"]
            peak = m["stroke_peak_kN"] / m["preload_kN"] if m["preload_kN"] else float("nan")
            worst = max(worst, peak)
            nxt = res.supervisor["next_kiss"]
            print(f"{k:3d} {res.truth['gap'] * 1e3:7.3f} "
                  f"{res.supervisor['slow_point'] * 1e3:12.3f} "
                  f"{'-' if touch is None else format(touch - m['command_time_s'], '.4f'):>9} "
                  f"{m['apply_time_s'] if m['apply_time_s'] is not None else '-':>8} "
                  f"{peak:12.3f} {'-' if nxt is None else format(nxt * 1e3, '.3f'):>12} "
                  f"{m['fault'] or '':>6}")
    print(f"\nlargest stroke-phase force over the preload, every run: {worst:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
