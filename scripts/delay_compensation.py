"""What the delay predictor buys: the paper's MPC with and without it, under I/O delay.

For one sample of I/O delay known to the controller (the nominal rig's ``timing.io_delay
= 1``, the truth the same, or the realistic rig with that delay), prints the step's
(1.25 -> 3.5 kN) overshoot and settling time and the 10 Hz sine's RMS error at the
paper's lambda values, for the paper's MPC without delay, with the delay, and with the
delay and the predictor (``mpc-delay-compensated``):

    python scripts/delay_compensation.py

docs/controllers.md quotes its output.
"""

from __future__ import annotations

import twostage as ts
from twostage.control.catalog import make_controller
from twostage.presets import preset_overrides, true_rig
from twostage.sim.references import Sine, Step


def _row(nominal: ts.RigParams, truth: ts.RigParams, name: str, lam: float) -> str:
    step = Step(initial=1250.0, final=3500.0, t_step=0.05)
    sine = Sine(mean=3000.0, amplitude=1000.0, freq=10.0)
    st = ts.simulate(nominal, make_controller(name, nominal, lam=lam), step, duration=0.5,
                     true_rig=truth).metrics()
    sn = ts.simulate(nominal, make_controller(name, nominal, lam=lam), sine, duration=1.0,
                     true_rig=truth).metrics()
    settle = "never" if st["settling_time_s"] is None else f"{1e3 * st['settling_time_s']:.0f} ms"
    return (f"overshoot {st['overshoot_pct']:6.2f} %, settling {settle:>8}, "
            f"10 Hz RMS {sn['rms_error_pct']:6.2f} %")


def main() -> None:
    rig = ts.RigParams()
    late = rig.replace_dotted({"timing.io_delay": 1.0})
    realistic = true_rig(late, preset_overrides("realistic"))
    for lam in (2.5e-4, 5e-4):
        print(f"lambda = {lam:g}")
        print(f"  no delay,         paper MPC          : {_row(rig, rig, 'mpc', lam)}")
        print(f"  1 sample delay,   paper MPC          : {_row(late, late, 'mpc', lam)}")
        print(f"  1 sample delay,   + delay predictor  : "
              f"{_row(late, late, 'mpc-delay-compensated', lam)}")
        print(f"  realistic rig,    paper MPC          : {_row(late, realistic, 'mpc', lam)}")
        print(f"  realistic rig,    + delay predictor  : "
              f"{_row(late, realistic, 'mpc-delay-compensated', lam)}")


if __name__ == "__main__":
    main()
