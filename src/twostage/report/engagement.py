"""The report's two-stage section: the engagement timeline, the robustness grid, the faults."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .. import plotting
from ..htmlpage import fmt, img, render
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
    timeline = [(k, m[k] if isinstance(m[k], str) else fmt(m[k])) for k in TIMELINE_KEYS]
    grid_png = plotting.to_png(plotting.engagement_grid(
        runs.grid, title="Preload, detection delay and engagement time across the true gap and "
                         "contact stiffness (supervisor tuned for the nominal rig)"))
    files["figures/engage_grid.png"] = grid_png
    grid = [(f"{r['gap_mm']:.1f}", f"{100 * (r['stiffness_scale'] - 1):+.0f} %",
             fmt(r["preload_kN"]), fmt(r["preload_error_pct"], 3),
             fmt(None if r["detection_delay_s"] is None else 1e3 * r["detection_delay_s"], 3),
             fmt(r["engagement_time_s"], 3), fmt(r["release_time_s"], 3),
             fmt(r["final_gap_mm"], 3)) for r in runs.grid]
    for name, case in runs.faults.items():
        files[f"runs/engage_fault_{name}.csv"] = csv_text(case.result.columns()).encode("utf-8")
    shown = runs.faults[runs.report_fault]
    fault_png = plotting.to_png(plotting.engagement_timeline(
        shown.result, title=f"Fault case: {shown.description}"))
    files["figures/engage_fault.png"] = fault_png
    screw, gaps = rig.screw, [1e3 * g for g in runs.gaps]
    # the squeeze the rig runs: the force squeeze measures the load cell, the paper's
    # voltage squeeze trips on the current the wanted preload implies
    squeeze = ("squeezes on the motor current while the load cell reads the force, until the "
               "planned preload" if rig.supervisor.squeeze == "force" else
               "squeezes slowly until the current reaches the trip current that the wanted "
               "preload implies, cuts the voltage")
    html = render(
        "engagement.html.j2", gear=f"{screw.gear_ratio:g}",
        screw=f"Tr{1e3 * screw.mean_diameter + 1e3 * screw.lead / 2:g}x{1e3 * screw.lead:g}",
        squeeze=squeeze, target_kN=target_kN, target_value=f"{runs.target / 1e3:g}",
        timeline_png=img(png, "engagement timeline"), timeline=timeline,
        transitions=tl.transitions, grid_png=img(grid_png, "engagement grid"),
        gap_lo=f"{min(gaps):.1f}", gap_hi=f"{max(gaps):.1f}",
        spread=f"{100 * max(abs(s - 1.0) for s in runs.stiffness):.0f}",
        preload_tol=f"{100 * runs.preload_tol:g}", delay_max=f"{1e3 * runs.delay_max:g}",
        grid_ok=runs.grid_check.ok, grid_check=runs.grid_check.text, grid=grid,
        fault_png=img(fault_png, "fault case"), faults=list(runs.faults.items()))
    return html, files, runs.summary()
