"""The constrained MPC with and without the delay predictor: steady-state error of the
report's step on each preset, the nominal rig declaring one sample of I/O delay.

    python scripts/delay_bias.py

It measured a defect, now fixed: the predictor's first form added the one-step residual
``X_k - A X_{k-1} - B U`` to every predicted step; on the brake it limit-cycled against the
QP's slew bound and settled 77 N low at one sample of true delay. The Smith-predictor form
(``control/delay.py``) settles within a few newtons on both presets, as the plain constrained
MPC does. ``constrained-mpc`` predicts over the nominal delay because without it the
engagement's force phase limit-cycled on one sample of true delay (docs/robustness.md).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import twostage as ts  # noqa: E402
from twostage.control.catalog import FAST_LAM  # noqa: E402
from twostage.control.delay import DelayCompensated  # noqa: E402
from twostage.control.predictive import PredictiveMPC  # noqa: E402
from twostage.presets import rig_from_preset  # noqa: E402
from twostage.sim.references import Step  # noqa: E402


def main() -> int:
    print("| preset | true delay [samples] | plain constrained MPC | with the delay predictor |")
    print("| --- | --- | --- | --- |")
    for preset in ("clutch", "brake"):
        nominal = rig_from_preset(preset).replace_dotted({"timing.io_delay": 1.0})
        ex = nominal.experiments
        ref = Step(initial=ex.force(1250.0), final=ex.force(3500.0), t_step=0.05)
        for delay in (0.0, 0.5, 1.0):
            true = nominal.replace_dotted({"timing.io_delay": delay})
            cells = []
            for wrap in (False, True):
                inner = PredictiveMPC.from_rig(nominal, lam=FAST_LAM)
                ctl = DelayCompensated.from_rig(nominal, inner) if wrap else inner
                m = ts.simulate(nominal, ctl, ref, duration=0.5, true_rig=true,
                                seed=3).metrics()
                cells.append(f"{1e3 * m['steady_state_error_kN']:+.1f} N")
            print(f"| {preset} | {delay:g} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
