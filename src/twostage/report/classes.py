"""The report's section on the actuator classes: the shipped presets side by side."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .. import plotting
from ..htmlpage import esc, fmt, img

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
    head = "".join(f"<th>{esc(n)}</th>" for n in names)
    body = "".join(
        f"<tr><td class='l'>{esc(label)}</td>" + "".join(
            f"<td>{esc(str(r[key])) if digits == 0 else fmt(r[key], digits)}</td>"
            for r in runs.rows) + "</tr>" for key, label, digits in ROWS)
    png = plotting.to_png(plotting.class_tracking(
        runs.kept, title="10 Hz tracking of each preset at its own levels (paper MPC)"))
    html = (
        "<h1 id='classes'>Actuator classes: the clutch and the brake side by side</h1>"
        "<p>Each shipped preset (<code>--preset clutch</code>, <code>--preset brake</code>; "
        "<code>docs/parameters.md</code>) with the paper's MPC at its own lambda. The sines "
        "are the paper's 3 +- 1 kN mapped onto each preset's force range by its "
        "<code>[experiments]</code> map, so each uses the same share of its stack; the "
        "engagement is one full engagement to the preset's target on its nominal gap, "
        "released. These rows are the shipped designs whatever <code>--preset</code> or "
        "<code>--config</code> the report was run with. The brake's force phase is the "
        "clutch's scaled by two (two stacks' area, twice the pad stiffness, a load cell of "
        "twice the range and noise, lambda x 4), so the same voltages give twice the force "
        "and its tracking errors in per cent equal the clutch's: the two differ in the "
        "stroke phase (48 V motor, 10:1 gear, Tr16x4 screw) and in newtons.</p>"
        f"<table><tr><th class='l'>figure</th>{head}</tr>{body}</table>"
        f"<div class='fig'>{img(png, 'tracking per preset')}</div>")
    return html, {"figures/classes_sine10.png": png}, runs.summary()
