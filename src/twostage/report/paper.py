"""The report's first part: the paper's figures (Fig. 8-16), each beside its claim."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .. import plotting
from ..experiments.paper import FIGURES, METRIC_NAMES, Figure
from ..htmlpage import fmt, img
from ..io import csv_text
from ..presets import TRUE_PRESETS

if TYPE_CHECKING:
    from ..experiments.paper import PaperRuns


def _figure_png(fig: Figure, runs: PaperRuns) -> bytes:
    labels = runs.labels
    shown = {labels.get(k, k): runs.results[k] for k in fig.runs}
    title = f"Fig. {fig.number}: {fig.title}"
    if fig.kind == "loop":
        mpl_fig = plotting.loops(shown, title=title)
    else:
        mpl_fig = plotting.time_series(shown, signal=fig.kind, title=title,
                                       reference=fig.kind == "force", t_max=fig.t_max,
                                       zoom=fig.zoom)
    return plotting.to_png(mpl_fig)


def figures(runs: PaperRuns) -> tuple[dict[str, Any], dict[str, bytes]]:
    """What the template draws of each figure (image, claim, verdicts, metrics) and of the
    slew-rate scan, and the files (PNGs, CSVs)."""
    files: dict[str, bytes] = {}
    labels, metrics = runs.labels, runs.metrics
    shown = []
    for fig, claim in zip(FIGURES, runs.claims):
        png = _figure_png(fig, runs)
        files[f"figures/fig{int(fig.number):02d}.png"] = png
        shown.append({
            "number": fig.number, "title": fig.title, "png": img(png, f"Fig. {fig.number}"),
            "claim": fig.claim, "agrees": claim.agrees, "check": claim.check,
            "realistic_agrees": claim.realistic_agrees,
            "realistic_check": claim.realistic_check, "metrics": list(fig.metrics),
            "rows": [(labels.get(k, k), [fmt(metrics[k][m]) for m in fig.metrics])
                     for k in fig.runs]})
    scan = None
    if runs.scan:
        c = next(c for c in runs.claims if c.figure == "8+10")
        scan = {"claim": c.claim, "agrees": bool(c.agrees), "check": c.check, "rows": [
            (f"{row['slew_rate_V_per_s']:.0e}", fmt(row["fig08_overshoot_pct"]),
             "yes" if row["fig08_holds"] else "no", fmt(row["fig10_overshoot_lam0.00025_pct"]),
             fmt(row["fig10_overshoot_lam0.0005_pct"]), "yes" if row["fig10_holds"] else "no")
            for row in runs.scan]}
    for key, res in runs.results.items():
        files[f"runs/{key}.csv"] = csv_text(res.columns()).encode("utf-8")
    return {"figures": shown, "scan": scan}, files


def all_runs(runs: PaperRuns) -> list[tuple[str, list[str]]]:
    """Every run's standard metrics (:data:`METRIC_NAMES`), one row each, as text."""
    return [(k, [fmt(runs.metrics[k][n]) for n in METRIC_NAMES]) for k in runs.results]


def summary(runs: PaperRuns) -> dict[str, Any]:
    """The ``runs`` and ``claims`` blocks of ``metrics.json``."""
    return {
        "runs": {k: {"controller": r.controller, "reference": r.ref.kind,
                     "duration_s": r.info.get("duration_s"), "metrics": runs.metrics[k]}
                 for k, r in runs.results.items()},
        "claims": [{"figure": c.figure, "claim": c.claim, "agrees": c.agrees, "check": c.check,
                    "realistic_agrees": c.realistic_agrees,
                    "realistic_check": c.realistic_check}
                   for c in runs.claims],
        "slew_scan": list(runs.scan),
        "realistic_rig": {"preset": "realistic", "overrides": TRUE_PRESETS["realistic"]},
    }
