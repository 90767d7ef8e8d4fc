"""Why the constrained MPC misses the 10 Hz spec on the softest pads: the stack's reach.

    python scripts/pad_reach.py

For the clutch with its pad stiffness scaled (the default set spans 0.7-1.3 x), prints the
force per volt (the pad in series with the stack), the largest force the stack reaches at
u_max from the nominal preload, the voltage the 10 Hz sine's 4 kN peak needs, and the
constrained MPC's 10 Hz RMS error (the robustness study's sine10: 3 +- 1 kN, one sample of
delay declared and simulated) designed on the nominal rig and on the true pad. Where 4 kN
needs more than u_max no controller follows the peak; docs/robustness.md quotes it.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import twostage as ts  # noqa: E402
from twostage.control.catalog import make_controller  # noqa: E402
from twostage.sim.references import Sine  # noqa: E402


def main() -> int:
    nominal = ts.RigParams().replace_dotted({"timing.io_delay": 1.0})
    ref = Sine(mean=3000.0, amplitude=1000.0, freq=10.0)
    print("| pad x nominal | force per volt [N/V] | reach at u_max [kN] | volts for 4 kN | "
          "10 Hz RMS, designed nominal | designed on the true pad |")
    print("| --- | --- | --- | --- | --- | --- |")
    for factor in (0.6, 0.7, 0.8, 0.83, 0.9, 1.0, 1.3):
        truth = nominal.replace_dotted(
            {"load.pad_stiffness": nominal.load.pad_stiffness * factor})
        kv = truth.force_per_volt
        reach = truth.load.preload + kv * truth.piezo.u_max
        cells = []
        for design in (nominal, truth):
            m = ts.simulate(design, make_controller("constrained-mpc", design), ref,
                            duration=1.0, true_rig=truth, seed=1).metrics()
            cells.append(f"{m['rms_error_pct']:.2f} %")
        print(f"| {factor:g} | {kv:.3f} | {reach / 1e3:.3f} | "
              f"{(4000.0 - truth.load.preload) / kv:.0f} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
