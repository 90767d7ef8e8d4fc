"""Issue 30's two wrong copies, before and after, on the realistic bench:

    python scripts/row_agreement.py

1. ``mpc-inverse-pi`` under ``sweep``: its inverse-PI model was identified on the nominal rig
   (the old sweep), now on the truth -- the bench, as ``robustness``, ``simulate`` and
   ``compare`` always did. The built-ins' step, 1 Hz and 10 Hz sines, the realistic bench
   (``--true-preset realistic``), the nominal seed.
2. The Kalman MPC in ``compare``'s "no noise" cells: it was designed on a nominal rig whose
   load-cell noise was zeroed with the truth's; now it is designed from the nominal rig as
   it is (5 N) and only the truth is quiet.

Each "before" is rebuilt here from the public pieces the old code used; each "after" is
what the commands run now (the one row runner, ``twostage.rows``).
"""

from __future__ import annotations

import twostage as ts
from twostage.control.catalog import make_controller
from twostage.control.compensation import identification_run, identify_pi
from twostage.presets import preset_overrides, true_rig
from twostage.rows import force_row, row
from twostage.sim import scenario as scn


def _inverse_pi(nominal: ts.RigParams, truth: ts.RigParams, where: str, old_model: object,
                seed: int) -> None:
    print(f"1. mpc-inverse-pi, {where}, RMS error [%]:")
    for key in ("step", "sine1", "sine10"):
        table = scn.builtin(nominal)[key]
        ctl = make_controller("mpc-inverse-pi", nominal, pi_model=old_model)
        old = force_row(ts.simulate(nominal, ctl, scn.reference(table, nominal),
                                    duration=scn.duration(table), truth=truth, seed=seed))
        new = row(table, "mpc-inverse-pi", nominal, truth, seed)
        print(f"   {key:7s} sweep before (model from the nominal rig): "
              f"{old['rms_error_pct']:6.2f}   every command now (from the truth): "
              f"{new['rms_error_pct']:6.2f}")


def main() -> None:
    nominal = ts.RigParams()
    truth = true_rig(nominal, preset_overrides("realistic"))
    seed = nominal.simulation.seed
    # 1. the inverse-PI model identified on the nominal rig (the old sweep) or the truth
    data = identification_run(nominal)
    old_model = identify_pi(data["voltage"], data["force"], preload=None,
                            force_per_volt=nominal.force_per_volt)
    hysteretic = truth.replace_dotted({"hysteresis.bouc_wen.alpha": 0.4})
    for bench, where in ((truth, "realistic bench"),
                         (hysteretic, "realistic bench, Bouc-Wen alpha 0.4 (0.3 nominal)")):
        _inverse_pi(nominal, bench, where, old_model, seed)

    # 2. the Kalman MPC in a quiet cell
    quiet_truth = truth.replace_dotted({"sensor.noise_std": 0.0})
    quiet_nominal = nominal.replace_dotted({"sensor.noise_std": 0.0})
    name = "constrained-mpc-kalman"
    print("2. constrained-mpc-kalman, compare's 'no noise' cells, realistic bench, RMS [%]:")
    for key in ("step", "sine1", "sine10"):
        table = scn.builtin(nominal)[key]
        before = row(table, name, quiet_nominal, quiet_truth, seed)["rms_error_pct"]
        after = row(table, name, nominal, quiet_truth, seed)["rms_error_pct"]
        print(f"   {key:7s} designed for 0 N (before): {before:6.2f}   "
              f"for the nominal 5 N (now): {after:6.2f}")


if __name__ == "__main__":
    main()
