"""How well identification recovers a known rig: simulated bench tests, several noise seeds.

For each seed: a step test (1.25 -> 3.5 kN, open loop) and a 1 Hz sine test on the
default rig (Bouc-Wen, slew-limited amplifier, 5 N load-cell noise, a 2 nm RMS
displacement sensor), identified with ``twostage.ident.identify``; prints the
relative errors of wn, zeta, beta and the force per volt, and the Fig. 9 loop
width of the identified rig against the true one:

    python scripts/identify_accuracy.py [--seeds 3]

Then the same step test alone (no sine, no displacement sensor) on four rigs -- the default,
without hysteresis, with an ideal amplifier, with neither -- to show where a step-only
estimate of wn goes wrong; and the default rig's step with a sine test of another rig, to
show what the acceptance criteria catch. docs/identification.md quotes its output.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import twostage as ts
from twostage.ident import identify, prepare_log
from twostage.ident.data import TestLog
from twostage.sim.references import Reference, Sine, Step


def width(rig: ts.RigParams) -> float:
    res = ts.simulate(rig, ts.OpenLoop.from_rig(rig), Sine(mean=3000.0, amplitude=1000.0,
                                                             freq=1.0), duration=2.0)
    return float(res.metrics()["hysteresis_width_pct"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    true = ts.RigParams()
    w_true = width(true)
    print(f"true: wn {true.piezo.wn:g}, zeta {true.piezo.zeta:g}, beta {true.piezo.beta:g}, "
          f"{true.force_per_volt:.4f} N/V, loop width {w_true:.2f} %")
    for seed in range(1, args.seeds + 1):
        rng = np.random.default_rng(100 + seed)
        logs = []
        for ref, duration in ((Step(initial=1250.0, final=3500.0, t_step=0.05), 0.3),
                              (Sine(mean=3000.0, amplitude=1000.0, freq=1.0), 2.0)):
            res = ts.simulate(true, ts.OpenLoop.from_rig(true), ref, duration=duration,
                              seed=seed)
            logs.append(prepare_log({
                "t": res.t, "voltage": res.voltage_applied, "force": res.force_measured,
                "displacement": res.displacement + 2e-9 * rng.standard_normal(len(res.t))}))
        t0 = time.perf_counter()
        idn = identify(logs[0], [logs[1]])
        got = idn.rig
        errs = [100 * (getattr(got.piezo, k) / getattr(true.piezo, k) - 1)
                for k in ("wn", "zeta", "beta")]
        gain = 100 * (got.force_per_volt / true.force_per_volt - 1)
        print(f"seed {seed}: wn {errs[0]:+.3f} %, zeta {errs[1]:+.3f} %, beta {errs[2]:+.3f} %, "
              f"force per volt {gain:+.3f} %, {idn.model}, loop width {width(got):.2f} % "
              f"({width(got) - w_true:+.2f} points), {idn.rounds} rounds, "
              f"{time.perf_counter() - t0:.1f} s")
    print("a step alone (force and voltage only; seed 1):")
    for name, changes in (("default rig", {}),
                          ("no hysteresis", {"hysteresis.model": "none"}),
                          ("ideal amplifier", {"amplifier.enabled": False}),
                          ("neither", {"hysteresis.model": "none", "amplifier.enabled": False})):
        rig = true.replace_dotted(changes)
        idn = identify(_log(rig, Step(initial=1250.0, final=3500.0, t_step=0.05), 0.3),
                       base=true)
        lin = idn.linear
        print(f"  {name:16s} wn {100 * (lin.wn / rig.piezo.wn - 1):+6.1f} % "
              f"(standard error {100 * lin.stderr['wn'] / lin.wn:.1f} %), zeta "
              f"{100 * (lin.zeta / rig.piezo.zeta - 1):+6.1f} %, fit {lin.fit_pct:.1f} %, "
              f"{len(idn.warnings)} warning(s)")
    print("the default rig's step with a sine of another rig (force and voltage only; seed 1):")
    step = _log(true, Step(initial=1250.0, final=3500.0, t_step=0.05), 0.3)
    for name, changes in (("the same rig", {}), ("wn 600 rad/s", {"piezo.wn": 600.0}),
                          ("zeta 0.3", {"piezo.zeta": 0.3}),
                          ("preload 2 kN", {"load.preload": 2000.0}),
                          ("Bouc-Wen b x3", {"hysteresis.bouc_wen.b": 6e-3}),
                          ("no hysteresis", {"hysteresis.model": "none"})):
        sine = _log(true.replace_dotted(changes), Sine(mean=3000.0, amplitude=1000.0,
                                                       freq=1.0), 2.0)
        try:
            idn = identify(step, [sine], base=true)
        except ts.TwostageError as exc:
            print(f"  {name:14s} refused: {exc}")
            continue
        fits = ", ".join(f"{k} {h.fit_pct:.1f} %" for k, h in idn.hysteresis.items())
        print(f"  {name:14s} wn {100 * (idn.rig.piezo.wn / true.piezo.wn - 1):+6.1f} %, sine fits "
              f"{fits}; {len(idn.warnings)} warning(s)")


def _log(rig: ts.RigParams, ref: Reference, duration: float) -> TestLog:
    res = ts.simulate(rig, ts.OpenLoop.from_rig(rig), ref, duration=duration, seed=1)
    return prepare_log({"t": res.t, "voltage": res.voltage_applied,
                        "force": res.force_measured})


if __name__ == "__main__":
    main()
