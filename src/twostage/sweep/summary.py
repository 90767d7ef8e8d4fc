"""The summary of a finished sweep: a table, and the plots engineers read first.

- the fraction of stable runs and of runs meeting ``[criteria]``;
- per swept parameter value (grid) or bin (random / lhs): the mean RMS error;
- a heatmap of the headline metric over the first two swept parameters;
- histograms of the kind's two headline metrics (:data:`twostage.sim.scenario.HEADLINES`:
  RMS error and settling time of the force phase, the preload of an engagement, ...).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..sim import scenario as scn
from .spec import SweepSpec


def summarise(spec: SweepSpec, table: Any) -> dict[str, Any]:
    """Headline numbers of a results table (a pyarrow Table)."""
    cols = {name: np.asarray(table.column(name).to_pylist(), dtype=object)
            for name in table.column_names}
    n = len(cols["id"])
    out: dict[str, Any] = {"scenarios": n,
                           "stable_fraction": float(np.mean(cols["stable"].astype(bool))),
                           "meets_spec_fraction": float(np.mean(cols["meets_spec"].astype(bool)))}
    for key in scn.headlines(spec.scenario["kind"]):
        if key in cols:
            v = cols[key].astype(float)
            v = v[np.isfinite(v)]
            if len(v):
                out[key] = {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
                            "max": float(np.max(v))}
    return out


def summary_files(spec: SweepSpec, table: Any) -> dict[str, bytes]:
    """``summary.json``, ``summary.html`` and the figures."""
    from .. import plotting
    from ..io import json_text

    files: dict[str, bytes] = {}
    head = summarise(spec, table)
    files["summary.json"] = json_text({"name": spec.name, **head}).encode("utf-8")
    imgs = []
    metric, second = scn.headlines(spec.scenario["kind"])
    if len(spec.axes) >= 2:
        png = plotting.to_png(plotting.sweep_heatmap(table, spec.axes[0].key, spec.axes[1].key,
                                                     metric))
        files["figures/heatmap.png"] = png
        imgs.append(("heatmap", png))
    png = plotting.to_png(plotting.sweep_histograms(table, [metric, second]))
    files["figures/histograms.png"] = png
    imgs.append(("histograms", png))
    from ..htmlpage import img, page, render

    files["summary.html"] = page(f"twostage sweep {spec.name}", render(
        "sweep.html.j2", name=spec.name, head=[(k, str(v)) for k, v in head.items()],
        images=[img(p, n) for n, p in imgs]))
    return files
