"""The brake's ABS stop on dry asphalt: with and without the pre-fill, and over the pads'
friction with and without the relatch up.

    python scripts/abs_brake.py [--preset brake]

First the pre-fill (``vehicle.prefill_time``, the preset's 0.1 s, against 0): the dead time
from the brake command to the first latch and the stop over the ideal.

The slip loop and the supervisor are designed for the nominal pad (``vehicle.pad_friction``
0.4); the true pad's friction is 0.30 (green or hot) to 0.45 (RIG.md). A weaker pad needs
more clamp for the same brake torque: the road's peak on dry asphalt takes
``m g mu_peak r / (2 mu_pad r_eff)``, 15.4 kN at 0.3 against the brake's 12.3 kN range top.
Printed per pad: that need, the stop over the ideal with ``vehicle.relatch_up`` (the
default: the measured force at the range's top squeezes on to a higher preload) and without,
and the relatches.
"""

from __future__ import annotations

import argparse

from twostage.presets import RIG_PRESETS, rig_from_preset
from twostage.vehicle.abs import needed_force, simulate_abs
from twostage.vehicle.tyre import peak, tyre

PADS = (0.30, 0.325, 0.35, 0.375, 0.40, 0.45)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="brake", choices=tuple(RIG_PRESETS))
    args = ap.parse_args(argv)
    rig = rig_from_preset(args.preset)
    print(f"{'prefill s':>9} {'dead time s':>11} {'stop / ideal':>12}")
    for lead in (0.0, rig.vehicle.prefill_time):
        m = simulate_abs(rig.replace_dotted({"vehicle.prefill_time": lead}),
                         road="dry").metrics()
        print(f"{lead:9.3f} {m['dead_time_s']:11.3f} {m['stop_ratio_to_ideal']:12.3f}")
    print()
    print(f"{'pad mu':>6} {'need kN':>8} {'relatch up':>10} {'cycles':>6} {'without':>8}")
    for mu in PADS:
        truth = rig.replace_dotted({"vehicle.pad_friction": mu})
        need = needed_force(truth, peak(tyre("dry")))
        on = simulate_abs(rig, road="dry", truth=truth).metrics()
        off_rig = rig.replace_dotted({"vehicle.relatch_up": False})
        off = simulate_abs(off_rig, road="dry", truth=off_rig.replace_dotted(
            {"vehicle.pad_friction": mu})).metrics()
        print(f"{mu:6.3f} {need / 1e3:8.2f} {on['stop_ratio_to_ideal']:10.3f} "
              f"{on['actuator_cycles']:6d} {off['stop_ratio_to_ideal']:8.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
