"""The report's section on the actuator classes: the shipped presets side by side."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .. import plotting
from ..htmlpage import fmt, img, render

if TYPE_CHECKING:
    from ..experiments.classes import ClassRuns

#: (row key, label, digits) of the table.
ROWS = (("preload_kN", "preload [kN]", 4), ("force_per_volt_N_per_V", "force per volt [N/V]", 4),
        ("supply_V", "motor supply [V]", 3), ("lam", "lambda", 3),
        ("sine_mean_kN", "sine mean [kN]", 4), ("sine_amplitude_kN", "sine amplitude [kN]", 4),
        ("sine1_rms_error_pct", "1 Hz: RMS error [% of amplitude]", 3),
        ("sine1_rms_error_kN", "1 Hz: RMS error [kN]", 3),
        ("sine1_max_error_kN", "1 Hz: max error [kN]", 3),
        ("sine10_rms_error_pct", "10 Hz: RMS error [% of amplitude]", 3),
        ("sine10_rms_error_kN", "10 Hz: RMS error [kN]", 3),
        ("sine10_max_error_kN", "10 Hz: max error [kN]", 3),
        ("sine10_hysteresis_width_pct", "10 Hz: loop width [%]", 3),
        ("engage_target_kN", "engagement target [kN]", 4),
        ("engage_apply_time_s", "apply time, command to target +-2 % [s]", 3),
        ("engage_preload_error_pct", "preload error [%]", 3),
        ("engage_force_overshoot_pct", "force overshoot [%]", 3),
        ("engage_peak_current_A", "peak motor current [A]", 3),
        ("engage_motor_energy_J", "motor energy per engagement [J]", 3),
        ("engage_release_time_s", "release time [s]", 3),
        ("engage_fault", "fault", 0))


def section(runs: ClassRuns) -> tuple[str, dict[str, bytes], dict[str, Any]]:
    """The section's HTML, its figure and its ``metrics.json`` block."""
    names = [r["preset"] for r in runs.rows]
    table = [(label, [str(r[key]) if digits == 0 else fmt(r[key], digits) for r in runs.rows])
             for key, label, digits in ROWS]
    png = plotting.to_png(plotting.class_tracking(
        runs.kept, title="10 Hz tracking of each preset at its own levels (paper MPC)"))
    base = runs.rows[0]  # the clutch, the paper's scale
    scaled = [r for r in runs.rows[1:] if r.get("force_scale", 1.0) != base.get("force_scale")]
    html = render("classes.html.j2", names=names, rows=runs.rows, scaled=scaled,
                  base=base, table=table, png=img(png, "tracking per preset"))
    return html, {"figures/classes_sine10.png": png}, runs.summary()
