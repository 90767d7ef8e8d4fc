"""Tuning of the PID baseline and of MPSMC: grid searches on the default rig.

Each PID (kp, ti, td) -- and each MPSMC (settling time of the surface, lam) -- is
simulated on the 1.25 -> 3.5 kN step and on 1 Hz and 10 Hz sines (the paper's
scenarios). Among the settings whose step overshoot is at most 5 % and which
settle (2 %) within 0.2 s -- the paper's requirement -- the one with the
smallest sum of the two sine RMS errors wins. Prints the best eight of each:

    python scripts/tune_baselines.py

docs/controllers.md quotes its output; ``twostage.control.pid.DEFAULT_GAINS`` and
the defaults of ``MPSMC.from_rig`` hold the winners. The budget (a few hundred
simulations of the rig) is the same kind of information the MPC tuner uses
(``twostage tune``).
"""

from __future__ import annotations

import itertools

import twostage as ts
from twostage.control.mpsmc import MPSMC
from twostage.control.pid import PID
from twostage.sim.references import Sine, Step


def score(rig: ts.RigParams, make) -> tuple | None:  # type: ignore[no-untyped-def, type-arg]
    """(sum of sine RMS errors, settling, overshoot, 1 Hz RMS, 10 Hz RMS), or None if the
    step overshoots more than 5 % or does not settle within 0.2 s."""
    step = Step(initial=1250.0, final=3500.0, t_step=0.05)
    m = ts.simulate(rig, make(), step, duration=0.5).metrics()
    if (m["overshoot_pct"] or 0.0) > 5.0 or m["settling_time_s"] is None \
            or m["settling_time_s"] > 0.2:
        return None
    e1 = ts.simulate(rig, make(), Sine(mean=3000.0, amplitude=1000.0, freq=1.0),
                     duration=2.0).metrics()["rms_error_pct"]
    e10 = ts.simulate(rig, make(), Sine(mean=3000.0, amplitude=1000.0, freq=10.0),
                      duration=1.0).metrics()["rms_error_pct"]
    return (e1 + e10, m["settling_time_s"], m["overshoot_pct"], e1, e10)


def main() -> None:
    rig = ts.RigParams()
    rows = []
    for gains in itertools.product((0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0),
                                   (0.001, 0.002, 0.004, 0.008, 0.016, 0.032),
                                   (0.0, 0.0002, 0.0005)):
        s = score(rig, lambda g=gains: PID.from_rig(rig, gains=g))
        if s is not None:
            rows.append((s, f"kp {gains[0]:5.3f} V/N  ti {gains[1]:6.4f} s  td {gains[2]:6.4f} s"))
    report("PID (static feedforward, back-calculation anti-windup)", rows)
    rows = []
    for t_s, lam in itertools.product((0.003, 0.005, 0.01, 0.02, 0.04),
                                      (3e-6, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3)):
        s = score(rig, lambda a=t_s, b=lam: MPSMC.from_rig(rig, settling_time=a, lam=b))
        if s is not None:
            rows.append((s, f"surface t_s {1e3 * t_s:4.0f} ms  lam {lam:7.0e}"))
    report("MPSMC (surface settling time, reaching-law lam)", rows)


def report(title: str, rows: list) -> None:  # type: ignore[type-arg]
    rows.sort(key=lambda r: r[0][0])
    print(f"{title}: {len(rows)} settings meet overshoot <= 5 % and settling <= 0.2 s; best 8:")
    for (_, ts_, os_, e1, e10), label in rows[:8]:
        print(f"  {label}   step {1e3 * ts_:4.0f} ms, {os_:5.2f} %   1 Hz {e1:5.2f} %   "
              f"10 Hz {e10:5.2f} %")


if __name__ == "__main__":
    main()
