"""The report's two-stage section: the engagement timeline, the robustness grid, the faults."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .. import plotting
from ..htmlpage import esc, fmt, img, verdict
from ..io import csv_text

if TYPE_CHECKING:
    from ..experiments.engage import EngagementRuns

#: The timeline's metrics shown in its table.
TIMELINE_KEYS = ("contact_time_s", "detection_delay_s", "preload_kN", "engagement_time_s",
                 "release_time_s", "fault", "trip_current_A", "final_gap_mm")


def section(runs: EngagementRuns) -> tuple[str, dict[str, bytes], dict[str, Any]]:
    """The section's HTML, its files (figures, CSVs) and its ``metrics.json`` block."""
    rig, files = runs.rig, {}
    tl = runs.timeline
    m = tl.metrics()
    target_kN = f"{runs.target / 1e3:g} kN"
    png = plotting.to_png(plotting.engagement_timeline(
        tl, title=f"Full engagement to {target_kN} and release (the report's rig)"))
    files["figures/engage_timeline.png"] = png
    files["runs/engage_timeline.csv"] = csv_text(tl.columns()).encode("utf-8")
    tl_rows = "".join(
        f"<tr><td class='l'>{k}</td>"
        f"<td>{esc(m[k] if isinstance(m[k], str) else fmt(m[k]))}</td></tr>"
        for k in TIMELINE_KEYS)
    tr_rows = "".join(
        f"<tr><td>{tr.time:.3f}</td><td class='l'>{esc(tr.source)}</td>"
        f"<td class='l'>{esc(tr.target)}</td><td class='l'>{esc(tr.cause)}</td></tr>"
        for tr in tl.transitions)
    grid_png = plotting.to_png(plotting.engagement_grid(
        runs.grid, title="Preload, detection delay and engagement time across the true gap and "
                         "contact stiffness (supervisor tuned for the nominal rig)"))
    files["figures/engage_grid.png"] = grid_png
    grid_rows = "".join(
        f"<tr><td>{r['gap_mm']:.1f}</td><td>{100 * (r['stiffness_scale'] - 1):+.0f} %</td>"
        f"<td>{fmt(r['preload_kN'])}</td><td>{fmt(r['preload_error_pct'], 3)}</td>"
        f"<td>{fmt(None if r['detection_delay_s'] is None else 1e3 * r['detection_delay_s'], 3)}"
        f"</td><td>{fmt(r['engagement_time_s'], 3)}</td><td>{fmt(r['release_time_s'], 3)}</td>"
        f"<td>{fmt(r['final_gap_mm'], 3)}</td></tr>" for r in runs.grid)
    fault_rows = []
    for name, case in runs.faults.items():
        files[f"runs/engage_fault_{name}.csv"] = csv_text(case.result.columns()).encode("utf-8")
        fault_rows.append(
            f"<tr><td class='l'>{name}</td><td class='l'>{esc(case.description)}</td>"
            f"<td class='l {'ok' if case.ok else 'no'}'>{esc(str(case.fault))}</td>"
            f"<td>{fmt(case.fault_time_s, 3)}</td>"
            f"<td class='l'>{'yes' if case.safe_state else 'no'}</td>"
            f"<td class='l'>{esc(str(case.message))}</td></tr>")
    shown = runs.faults[runs.report_fault]
    fault_png = plotting.to_png(plotting.engagement_timeline(
        shown.result, title=f"Fault case: {shown.description}"))
    files["figures/engage_fault.png"] = fault_png
    screw, gaps = rig.screw, [1e3 * g for g in runs.gaps]
    spread = max(abs(s - 1.0) for s in runs.stiffness)
    page = (
        "<h1 id='engage'>The two-stage engagement: stroke phase, supervisor, force phase</h1>"
        f"<p>The DC motor of eq. (1)-(2) drives the nut through a {screw.gear_ratio:g}:1 gear "
        f"and a self-locking Tr{1e3 * screw.mean_diameter + 1e3 * screw.lead / 2:g}"
        f"x{1e3 * screw.lead:g} screw; only its current is measured. The supervisor approaches "
        "fast, then slowly, detects contact by the current spike, brakes, squeezes slowly until "
        "the current reaches the trip current that the wanted preload implies, cuts the voltage "
        "and lets the screw latch; then the paper's MPC drives the stack so that the total "
        "force tracks the target. <code>docs/engagement.md</code> derives every step and "
        "value.</p>"
        f"<div class='fig'><h2>Full engagement: RELEASED -> {target_kN} -> RELEASED</h2>"
        f"{img(png, 'engagement timeline')}"
        f"<p><code>twostage simulate --scenario engage --target-force-kN {runs.target / 1e3:g} "
        "--release</code></p>"
        f"<table><tr><th class='l'>metric</th><th>value</th></tr>{tl_rows}</table>"
        "<table class='small'><tr><th>t [s]</th><th class='l'>from</th><th class='l'>to</th>"
        f"<th class='l'>cause</th></tr>{tr_rows}</table></div>"
        "<div class='fig'><h2>Preload and engagement time across gaps and contact stiffness</h2>"
        f"{img(grid_png, 'engagement grid')}"
        f"<p class='claim'><b>Issue:</b> across gaps {min(gaps):.1f}-{max(gaps):.1f} mm and "
        f"contact stiffness +-{100 * spread:.0f} %, the preload stays within "
        f"+-{100 * runs.preload_tol:g} % of its target and contact is detected within "
        f"{1e3 * runs.delay_max:g} ms of true contact.</p>"
        f"{verdict(runs.grid_check.ok, runs.grid_check.text)}"
        "<table><tr><th>gap [mm]</th><th>stiffness</th><th>preload [kN]</th>"
        "<th>preload error [%]</th><th>detection delay [ms]</th><th>engagement [s]</th>"
        f"<th>release [s]</th><th>final gap [mm]</th></tr>{grid_rows}</table></div>"
        "<div class='fig'><h2>Faults</h2>"
        f"{img(fault_png, 'fault case')}"
        "<p>Every fault is detected, named and driven to the safe state (motor voltage off, "
        "stack at its rest voltage):</p>"
        "<table><tr><th class='l'>case</th><th class='l'>what is simulated</th>"
        "<th class='l'>fault detected</th><th>at [s]</th><th class='l'>safe state</th>"
        "<th class='l'>message</th></tr>" + "".join(fault_rows) + "</table></div>")
    return page, files, runs.summary()
