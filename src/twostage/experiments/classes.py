"""The actuator classes side by side: every shipped preset on the same experiments.

:func:`run_classes` builds each preset of :data:`twostage.presets.RIG_PRESETS` as
shipped (the clutch, the brake) and runs, with the paper's MPC designed from it at its
own ``controller.lam``:

- the 1 Hz and 10 Hz sines of Fig. 14/15 at the preset's levels -- the paper's
  3 +- 1 kN mapped by its ``[experiments]`` map (the brake: 9.5 +- 2 kN) -- so that
  each runs the same share of its stack's range;
- one full engagement to its ``experiments.engage_target`` on its nominal gap, with
  the release: apply time (command to the target +-2 %), preload, peak current, energy.

The result does not depend on ``--preset``/``--config``: it is the shipped designs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..control import MPC
from ..sim import simulate, simulate_engagement
from ..sim.references import Sine
from ..sim.result import SimResult

#: (key, frequency [Hz], duration [s]) of the tracking runs.
TRACKING = (("sine1", 1.0, 2.0), ("sine10", 10.0, 1.0))
#: The tracking metrics shown.
TRACKING_KEYS = ("rms_error_pct", "rms_error_kN", "max_error_kN", "hysteresis_width_pct")
#: The engagement metrics shown.
ENGAGE_COLUMNS = ("apply_time_s", "preload_kN", "preload_error_pct", "force_overshoot_pct",
               "peak_current_A", "motor_energy_J", "release_time_s", "fault")


@dataclass(frozen=True, kw_only=True)
class ClassRuns:
    """Each preset's figures, and the 10 Hz runs for the plot.

    Attributes
    ----------
    rows
        one row per preset: its name, design summary, tracking and engagement figures
    kept
        preset name -> its 10 Hz run
    """

    rows: list[dict[str, Any]]
    kept: dict[str, SimResult]

    def summary(self) -> dict[str, Any]:
        """The ``classes`` block of ``metrics.json``."""
        return {"presets": self.rows}


def run_classes(progress: Callable[[str], None] | None = None) -> ClassRuns:
    """Every shipped preset on the tracking runs and one engagement (module docstring)."""
    from ..presets import RIG_PRESETS, rig_from_preset

    rows, kept = [], {}
    for name in RIG_PRESETS:
        if progress is not None:
            progress(name)
        rig = rig_from_preset(name)
        ex = rig.experiments
        lo, hi = rig.force_per_volt * rig.piezo.u_min, rig.force_per_volt * rig.piezo.u_max
        row: dict[str, Any] = {
            "preset": name, "preload_kN": rig.load.preload / 1e3,
            "force_per_volt_N_per_V": rig.force_per_volt,
            "force_range_kN": [(rig.load.preload + lo) / 1e3, (rig.load.preload + hi) / 1e3],
            "supply_V": rig.motor.supply_voltage, "lam": rig.controller.lam,
            "gear_ratio": rig.screw.gear_ratio,
            "screw": f"Tr{1e3 * rig.screw.mean_diameter + 1e3 * rig.screw.lead / 2:g}"
                     f"x{1e3 * rig.screw.lead:g}",
            "force_scale": ex.force_scale,
            "sine_mean_kN": ex.force(3000.0) / 1e3, "sine_amplitude_kN": ex.span(1000.0) / 1e3,
            "engage_target_kN": ex.engage_target / 1e3,
        }
        for key, freq, duration in TRACKING:
            ref = Sine(mean=ex.force(3000.0), amplitude=ex.span(1000.0), freq=freq)
            res = simulate(rig, MPC.from_rig(rig), ref, duration=duration, name=name)
            m = res.metrics()
            row.update({f"{key}_{k}": m[k] for k in TRACKING_KEYS})
            if key == "sine10":
                kept[name] = res
        eng = simulate_engagement(rig, ex.engage_target, hold_time=0.1, release=True)
        m = eng.metrics()
        row.update({f"engage_{k}": m[k] for k in ENGAGE_COLUMNS})
        rows.append(row)
    return ClassRuns(rows=rows, kept=kept)
