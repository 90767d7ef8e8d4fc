"""The report's comparison section, and the pages of ``twostage compare``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .. import plotting
from .._version import __version__
from ..experiments.compare import COLUMNS, HEADLINE, RATIO_TARGET, REFERENCE
from ..htmlpage import fmt, img, page, render
from ..io import csv_text, json_text
from ..params import to_dict
from ..presets import differences

if TYPE_CHECKING:
    from ..experiments.compare import ComparisonRuns


def section(runs: ComparisonRuns) -> tuple[str, dict[str, bytes], dict[str, Any]]:
    """The comparison's HTML, its files (figures, CSV) and its JSON block."""
    rig, files = runs.rig, {}
    names = list(runs.labels)
    scen = [(sc.key, sc.label) for sc in runs.scenarios]
    seed = rig.simulation.seed
    pngs = {}
    for noise in ("noise", "no noise"):
        png = plotting.to_png(plotting.comparison_bars(
            runs.rows, scenarios=scen, controllers=names, noise=noise,
            title=f"RMS tracking error, every controller on the rig ({noise}, amplifier slew "
                  f"limit, seed {seed})"))
        key = "figures/compare_rms_" + noise.replace(" ", "_") + ".png"
        files[key] = pngs[noise] = png
    headline = next((sc.label for sc in runs.scenarios if sc.key == HEADLINE[0]), HEADLINE[0])
    shown = {label: runs.kept[label] for label in runs.shown if label in runs.kept}
    ts_png = b""
    if shown:
        ts_png = plotting.to_png(plotting.time_series(
            shown, signal="force", title=f"{headline}, with {HEADLINE[1]}: the paper's MPC "
                                         "against the others", t_max=0.4, zoom=(0.3, 0.4)))
        files["figures/compare_sine10.png"] = ts_png
    csv_cols: dict[str, Any] = {}
    for k in ["controller", "scenario", "noise"] + [k for k, _, _ in COLUMNS]:
        text = k in ("controller", "scenario", "noise")
        csv_cols[k] = np.array([r[k] if text else (np.nan if r[k] is None else r[k])
                                for r in runs.rows], dtype=object if text else float)
    files["compare.csv"] = csv_text(csv_cols).encode("utf-8")

    def row(name: str, key: str, noise: str) -> dict[str, Any]:
        return next(r for r in runs.rows if r["controller"] == name and r["scenario"] == key
                    and r["noise"] == noise)

    rms = {noise: [(name, [fmt(row(name, key, noise)["rms_error_pct"], 3) for key, _ in scen])
                   for name in names] for noise in ("noise", "no noise")}
    detail = [(sc_key, name, [fmt(row(name, sc_key, "noise")[k], d) for k, _, d in COLUMNS])
              for sc_key, _ in scen if sc_key in ("step", HEADLINE[0]) for name in names]
    training = [(name, [fmt(tv["training"]["settling_time_s"], 3),
                        fmt(tv["training"]["overshoot_pct"], 3),
                        fmt(tv["training"]["rms_error_pct"], 3),
                        fmt(tv["held_out"].get("settling_time_s"), 3),
                        fmt(tv["held_out"].get("overshoot_pct"), 3),
                        fmt(tv["held_out"].get("rms_error_pct"), 3)])
                for name, tv in (runs.training or {}).items()]
    t, v = runs.tune, runs.verdict
    html = render(
        "comparison.html.j2",
        truth=differences(runs.rig, runs.true_rig),
        hysteresis=rig.hysteresis.model, seed=seed, reference_lam=f"{runs.reference_lam:g}",
        result=v, headline=headline, headline_noise=HEADLINE[1],
        ratio_target=f"{RATIO_TARGET:g}", tune=t,
        tune_settling_ms=None if t is None else f"{1e3 * t.spec['settling_time']:g}",
        tune_overshoot_pct=None if t is None else f"{t.spec['overshoot_pct']:g}",
        tune_summary=None if t is None else t.result.summary(),
        bars=[("noise", img(pngs["noise"], "rms bars")),
              ("no noise", img(pngs["no noise"], "rms bars, no noise"))],
        scenarios=scen, rms=rms, reference=REFERENCE,
        series_png=img(ts_png, headline) if shown else None, training=training,
        detail_head=[h for _, h, _ in COLUMNS], detail=detail,
        u_min=f"{rig.piezo.u_min:g}", u_max=f"{rig.piezo.u_max:g}",
        slew=f"{rig.slew_rate:.3g}",
        # the constrained MPCs' claim only where the run shows it
        constrained_clean=v is not None and v.constrained_runs and v.violations == 0)
    return html, files, runs.summary()


def render_comparison(runs: ComparisonRuns, applied: Any = None) -> dict[str, bytes]:
    """The files of ``twostage compare``: compare.html, compare.csv, compare.json, figures;
    with ``applied`` (:class:`~twostage.experiments.application.ApplicationRuns`) its
    section and its ``application`` block too."""
    html, files, summary = section(runs)
    if applied is not None:
        from . import application

        more_html, more_files, summary["application"] = application.section(applied)
        html += more_html
        files.update(more_files)
    files["compare.json"] = json_text({
        "twostage_version": __version__, **summary, "rig": to_dict(runs.rig),
        "true_rig_differences": {k: {"nominal": v[0], "true": v[1]}
                                 for k, v in differences(runs.rig, runs.true_rig).items()},
    }).encode("utf-8")
    files["compare.html"] = page("twostage: controllers compared", html, toc=True)
    return files
