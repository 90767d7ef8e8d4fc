"""Bouc-Wen (n = 1) ratchets under small reversals; Prandtl-Ishlinskii and Preisach do not.

Open loop, amplifier ideal: the stack is driven to 500 V, then the voltage dithers with
white noise of 1 V RMS around 500 V for 3 s, then returns to exactly 500 V. A
rate-independent operator with return-point memory (PI, Preisach) ends where it started;
Bouc-Wen with n = 1 drifts a little on every small reversal (its minor loops do not
close), so the static force after the dither differs. Then the closed loop: the paper's
MPC holds 3 kN with the default 5 N load-cell noise for 1.3 s; the noise makes the
command reverse every few samples and the hold voltage drifts with Bouc-Wen.

    python scripts/ratcheting.py [--figure docs/figures/ratcheting.png]

docs/model.md quotes its output and shows the figure.
"""

from __future__ import annotations

import argparse

import numpy as np

import twostage as ts
from twostage.sim.loop import make_plant
from twostage.sim.references import Step

MODELS = ("bouc-wen", "prandtl-ishlinskii", "preisach")


def dither(model: str, rms: float = 1.0, seconds: float = 3.0) -> tuple[float, np.ndarray]:
    """Static force shift [N] after the dither, and the force during it [N]."""
    rig = ts.RigParams().replace_dotted({"hysteresis.model": model, "amplifier.enabled": False})
    plant = make_plant(rig)
    plant.reset()
    for _ in range(300):
        plant.advance(500.0)
    before = plant.force
    rng = np.random.default_rng(0)
    trace = []
    for _ in range(int(seconds / rig.controller.dt)):
        plant.advance(500.0 + rms * float(rng.standard_normal()))
        trace.append(plant.force)
    for _ in range(300):
        plant.advance(500.0)
    return plant.force - before, np.array(trace)


def hold_drift(model: str) -> tuple[float, np.ndarray, np.ndarray]:
    """The MPC's hold voltage at 3 kN: its change from 0.2 s to 1.5 s [V], and the trace."""
    rig = ts.RigParams().replace_dotted({"hysteresis.model": model})
    res = ts.simulate(rig, ts.MPC.from_rig(rig), Step(initial=1250.0, final=3000.0, t_step=0.01),
                      duration=1.5)
    u = res.voltage
    window = 50
    start = float(np.mean(u[(res.t >= 0.2) & (res.t < 0.2 + window * 1e-3)]))
    end = float(np.mean(u[-window:]))
    return end - start, res.t, u


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figure", help="write the figure (PNG) here")
    args = ap.parse_args()
    shifts, holds = {}, {}
    for model in MODELS:
        shifts[model] = dither(model)
        holds[model] = hold_drift(model)
        print(f"{model:20s}: static force after 3 s of 1 V RMS dither at 500 V: "
              f"{shifts[model][0]:+8.1f} N;  MPC hold voltage at 3 kN, 0.2 -> 1.5 s: "
              f"{holds[model][0]:+7.1f} V")
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
        for model in MODELS:
            trace = shifts[model][1]
            a.plot(np.arange(len(trace)) * 1e-3, trace - trace[0], label=model)
            _, t, u = holds[model]
            b.plot(t, u, label=model)
        a.set(xlabel="time [s]", ylabel="force change [N]",
              title="open loop, 500 V + 1 V RMS dither")
        b.set(xlabel="time [s]", ylabel="MPC command [V]", title="closed loop, hold 3 kN",
              ylim=(300, 700))
        a.legend()
        b.legend()
        fig.tight_layout()
        from twostage.io import atomic_write_bytes
        from twostage.plotting import to_png

        atomic_write_bytes(args.figure, to_png(fig))


if __name__ == "__main__":
    main()
