"""The report's section on the actuator in its application: ABS stops and clutch launches."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .. import plotting
from ..htmlpage import esc, fmt, img

if TYPE_CHECKING:
    from ..experiments.application import ApplicationRuns


def _cell(value: Any, digits: int = 4) -> str:
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return esc(str(value))
    return fmt(value, digits)


def section(runs: ApplicationRuns) -> tuple[str, dict[str, bytes], dict[str, Any]]:
    """The section's HTML, its figures and its JSON block."""
    from ..experiments.application import ABS_COLUMNS, LAUNCH_COLUMNS
    from ..vehicle.tyre import ROLLING_SLIP

    abs_head = "".join(f"<th>{esc(k)}</th>" for k in ABS_COLUMNS)
    abs_rows = "".join(
        f"<tr><td class='l'>{esc(r['controller'])}</td><td class='l'>{esc(r['road'])}</td>"
        + "".join(f"<td>{_cell(r[k])}</td>" for k in ABS_COLUMNS) + "</tr>"
        for r in runs.abs_rows)
    launch_head = "".join(f"<th>{esc(k)}</th>" for k in LAUNCH_COLUMNS)
    launch_rows = "".join(
        f"<tr><td class='l'>{esc(r['controller'])}</td>"
        + "".join(f"<td>{_cell(r[k])}</td>" for k in LAUNCH_COLUMNS) + "</tr>"
        for r in runs.launch_rows)
    # one note per road (mu-jump's second half is ice: its note is ice's, said once)
    notes = "".join(f"<li>{esc(n)}</li>" for n in dict.fromkeys(
        n for ns in runs.notes.values() for n in ns))
    abs_png = plotting.to_png(plotting.application_overlay(
        runs.abs_kept, kind="abs", title="ABS stop on dry asphalt from 100 km/h, brake preset"))
    launch_png = plotting.to_png(plotting.application_overlay(
        runs.launch_kept, kind="launch", title="Clutch launch from rest, clutch preset"))
    html = (
        "<h1 id='application'>The actuator in its application: ABS and a clutch launch</h1>"
        "<p>Every force-phase controller that can take over from the stroke phase, inside "
        "the whole actuator (supervisor, stroke phase, faults) driving a vehicle: an ABS "
        "stop of a quarter car from 100 km/h on the brake preset "
        "(<code>twostage simulate --scenario abs --preset brake --road R</code>), and a "
        "launch from rest on the clutch preset (<code>twostage simulate --scenario "
        "clutch-launch</code>); <code>docs/application.md</code> derives both models. The "
        "stopping distance counts from the brake command, so it includes the stroke "
        "phase's dead time; the ideal one brakes every wheel at its road's rolling limit "
        f"(the largest friction at slips up to {ROLLING_SLIP:g}: the peak, or ice's value "
        f"there) from the first instant. Snow and mu-jump (20-30 s of braking each) run with the "
        "paper's MPC only.</p>"
        f"<table class='small'><tr><th class='l'>controller</th><th class='l'>road</th>"
        f"{abs_head}</tr>{abs_rows}</table>"
        + (f"<p>Where the actuator is the limit:</p><ul>{notes}</ul>" if notes else "")
        + f"<div class='fig'>{img(abs_png, 'ABS stops')}</div>"
        f"<table class='small'><tr><th class='l'>controller</th>{launch_head}</tr>"
        f"{launch_rows}</table><div class='fig'>{img(launch_png, 'launches')}</div>")
    return html, {"figures/application_abs.png": abs_png,
                  "figures/application_launch.png": launch_png}, runs.summary()
