"""The report's first part: the paper's figures (Fig. 8-16), each beside its claim."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .. import plotting
from ..experiments.paper import FIGURES, METRIC_NAMES, Figure
from ..htmlpage import esc, fmt, img, verdict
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


def figures(runs: PaperRuns) -> tuple[str, dict[str, bytes]]:
    """One block per figure (image, claim, verdict, metrics) and the files (PNGs, CSVs)."""
    files: dict[str, bytes] = {}
    labels, metrics = runs.labels, runs.metrics
    body = []
    for fig, claim in zip(FIGURES, runs.claims):
        png = _figure_png(fig, runs)
        files[f"figures/fig{int(fig.number):02d}.png"] = png
        rows = "".join(
            f"<tr><td class='l'>{esc(labels.get(k, k))}</td>"
            + "".join(f"<td>{fmt(metrics[k][m])}</td>" for m in fig.metrics) + "</tr>"
            for k in fig.runs)
        head = "".join(f"<th>{m}</th>" for m in fig.metrics)
        judged = "" if claim.agrees is None else verdict(claim.agrees, claim.check)
        if claim.realistic_agrees is not None:
            judged += verdict(claim.realistic_agrees,
                              "on the realistic rig: " + claim.realistic_check)
        body.append(
            f"<div class='fig'><h2>Fig. {fig.number}: {esc(fig.title)}</h2>"
            f"{img(png, f'Fig. {fig.number}')}"
            f"<p class='claim'><b>Paper:</b> {esc(fig.claim)}</p>{judged}"
            f"<table><tr><th class='l'>run</th>{head}</tr>{rows}</table></div>")
    if runs.scan:
        body.append(_scan_block(runs))
    for key, res in runs.results.items():
        files[f"runs/{key}.csv"] = csv_text(res.columns()).encode("utf-8")
    return "".join(body), files


def _scan_block(runs: PaperRuns) -> str:
    """The Fig. 8 / Fig. 10 slew-rate scan: one row per rate, and its verdict."""
    claim = next(c for c in runs.claims if c.figure == "8+10")
    rows = "".join(
        f"<tr><td>{row['slew_rate_V_per_s']:.0e}</td><td>{fmt(row['fig08_overshoot_pct'])}</td>"
        f"<td>{'yes' if row['fig08_holds'] else 'no'}</td>"
        f"<td>{fmt(row['fig10_overshoot_lam0.00025_pct'])}</td>"
        f"<td>{fmt(row['fig10_overshoot_lam0.0005_pct'])}</td>"
        f"<td>{'yes' if row['fig10_holds'] else 'no'}</td></tr>" for row in runs.scan)
    return (f"<div class='fig'><h2>Fig. 8 and Fig. 10: one amplifier for both?</h2>"
            f"<p class='claim'><b>Paper:</b> {esc(claim.claim)}</p>"
            f"{verdict(bool(claim.agrees), claim.check)}"
            "<table><tr><th>slew rate [V/s]</th><th>Fig. 8 overshoot [%]</th>"
            "<th>Fig. 8 holds</th><th>Fig. 10 overshoot, lambda 2.5e-4 [%]</th>"
            "<th>lambda 5e-4 [%]</th><th>Fig. 10 holds</th></tr>"
            f"{rows}</table></div>")


def _word(ok: bool | None) -> str:
    if ok is None:
        return "<td class='l'>-</td>"
    return f"<td class='l {'ok' if ok else 'no'}'>{'agrees' if ok else 'differs'}</td>"


def claims_table(runs: PaperRuns) -> str:
    """The summary table of every checkable claim, one row each: the claim (its figure), what
    the paper says, what was measured (the check's numbers), the verdict in one word; then
    the same check on the realistic rig."""
    head = ("<tr><th class='l'>claim</th><th class='l'>paper</th><th class='l'>measured</th>"
            "<th class='l'>verdict</th><th class='l'>realistic rig</th>"
            "<th class='l'>measured there</th></tr>")
    return head + "".join(
        f"<tr><td class='l'>Fig. {c.figure}</td><td class='l'>{esc(c.claim)}</td>"
        f"<td class='l'>{esc(c.check)}</td>{_word(c.agrees)}"
        f"{_word(c.realistic_agrees)}<td class='l'>{esc(c.realistic_check)}</td></tr>"
        for c in runs.claims if c.agrees is not None)


def all_runs_table(runs: PaperRuns) -> str:
    """Every run's standard metrics, one row each."""
    head = "".join(f"<th>{m}</th>" for m in METRIC_NAMES)
    rows = "".join(
        f"<tr><td class='l'>{k}</td>"
        + "".join(f"<td>{fmt(runs.metrics[k][n])}</td>" for n in METRIC_NAMES) + "</tr>"
        for k in runs.results)
    return (f"<div class='scroll'><table class='small'><tr><th class='l'>run</th>{head}</tr>"
            f"{rows}</table></div>")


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
