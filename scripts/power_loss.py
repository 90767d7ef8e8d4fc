"""What the wheel keeps when the board net is lost, for every preset and phase.

    python scripts/power_loss.py

Each preset engages to its own target (``experiments.engage_target``) at its nominal gap;
the board net is lost as ``twostage simulate --scenario engage --inject power-loss
--inject-at WHEN`` loses it (:data:`twostage.sim.engage.POWER_LOSS_AT`). Printed per run:
when the power went, the clamp force and brake torque at the run's end, the time from the
loss to the clamp below 100 N for good (``-``: never) and the fault. The brakes carry a
0.1 F reserve (``motor.reserve_capacitance``), the clutch none (docs/engagement.md, "Power
loss and the release path").
"""

from __future__ import annotations

from twostage.presets import RIG_PRESETS, rig_from_preset
from twostage.sim.engage import POWER_LOSS_AT, PowerLoss, simulate_engagement


def main() -> int:
    print(f"{'preset':12} {'when':8} {'lost at':>8} {'clamp kN':>9} {'torque N m':>10} "
          f"{'released after':>14}  fault")
    for name in RIG_PRESETS:
        rig = rig_from_preset(name)
        for when in POWER_LOSS_AT:
            res = simulate_engagement(rig, rig.experiments.engage_target,
                                      power_loss=PowerLoss.at(when), hold_time=0.3)
            m = res.metrics()
            after = m["release_after_power_loss_s"]
            print(f"{name:12} {when:8} {m['power_loss_time_s']:8.3f} "
                  f"{m['residual_clamp_kN']:9.3f} {m['residual_brake_torque_Nm']:10.1f} "
                  f"{'-' if after is None else format(after, '.3f') + ' s':>14}  "
                  f"{m['fault'] or ''}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
