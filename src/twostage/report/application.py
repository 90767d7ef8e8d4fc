"""The report's section on the actuator in its application: ABS stops and clutch launches."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .. import plotting
from ..htmlpage import fmt, img, render

if TYPE_CHECKING:
    from ..experiments.application import ApplicationRuns


def _cell(value: Any, digits: int = 4) -> str:
    """A table cell's text (the template escapes it)."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return str(value)
    return fmt(value, digits)


def section(runs: ApplicationRuns) -> tuple[str, dict[str, bytes], dict[str, Any]]:
    """The section's HTML (``application.html.j2``), its figures and its JSON block."""
    from ..experiments.application import ABS_COLUMNS, LAUNCH_COLUMNS
    from ..vehicle.tyre import ROLLING_SLIP

    abs_rows = [{"controller": r["controller"], "road": r["road"],
                 "cells": [_cell(r[k]) for k in ABS_COLUMNS]} for r in runs.abs_rows]
    launch_rows = [{"controller": r["controller"], "cells": [_cell(r[k]) for k in LAUNCH_COLUMNS]}
                   for r in runs.launch_rows]
    # one note per road (mu-jump's second half is ice: its note is ice's, said once)
    notes = list(dict.fromkeys(n for ns in runs.notes.values() for n in ns))
    abs_png = plotting.to_png(plotting.application_overlay(
        runs.abs_kept, kind="abs", title="ABS stop on dry asphalt from 100 km/h, brake preset"))
    launch_png = plotting.to_png(plotting.application_overlay(
        runs.launch_kept, kind="launch", title="Clutch launch from rest, clutch preset"))
    html = render("application.html.j2", rolling_slip=f"{ROLLING_SLIP:g}",
                  abs_columns=ABS_COLUMNS, abs_rows=abs_rows, notes=notes,
                  abs_png=img(abs_png, "ABS stops"), launch_columns=LAUNCH_COLUMNS,
                  launch_rows=launch_rows, launch_png=img(launch_png, "launches"))
    return html, {"figures/application_abs.png": abs_png,
                  "figures/application_launch.png": launch_png}, runs.summary()
