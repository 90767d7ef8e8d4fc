"""The report's comparison section, and the pages of ``twostage compare``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .. import plotting
from .._version import __version__
from ..experiments.compare import COLUMNS, HEADLINE, RATIO_TARGET, REFERENCE
from ..htmlpage import esc, fmt, img, page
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
    ts_html = ""
    if shown:
        ts_png = plotting.to_png(plotting.time_series(
            shown, signal="force", title=f"{headline}, with {HEADLINE[1]}: the paper's MPC "
                                         "against the others", t_max=0.4, zoom=(0.3, 0.4)))
        files["figures/compare_sine10.png"] = ts_png
        ts_html = f"<div class='fig'>{img(ts_png, headline)}</div>"
    csv_cols: dict[str, Any] = {}
    for k in ["controller", "scenario", "noise"] + [k for k, _, _ in COLUMNS]:
        text = k in ("controller", "scenario", "noise")
        csv_cols[k] = np.array([r[k] if text else (np.nan if r[k] is None else r[k])
                                for r in runs.rows], dtype=object if text else float)
    files["compare.csv"] = csv_text(csv_cols).encode("utf-8")
    verdict_html = ""
    if runs.verdict is not None:
        v = runs.verdict
        verdict_html = (
            f"<p class='{'ok' if v.agrees else 'no'}'>{'Agrees' if v.agrees else 'Differs'}: "
            f"best at {esc(headline)} (with {HEADLINE[1]}): {esc(v.best)}, "
            f"{v.best_rms_pct:.2f} % RMS against {v.reference_rms_pct:.2f} % for the paper's "
            f"MPC at lambda = {runs.reference_lam:g} ({v.ratio:.1f}x lower; target "
            f"{RATIO_TARGET:g}x); "
            + (f"constrained MPC constraint violations over every run: {v.violations}."
               if v.constrained_runs else "no constrained MPC ran (no constraint check).")
            + "</p>")
    tune_html = ""
    if runs.tune is not None:
        t = runs.tune
        tune_html = (
            f"<p class='{'ok' if t.meets else 'no'}'>Tuner (<code>twostage tune --settling-ms "
            f"{1e3 * t.spec['settling_time']:g} --overshoot-pct {t.spec['overshoot_pct']:g}"
            f"</code>, tuned on the training step and rigs): {esc(t.result.summary())}; on the "
            "held-out step (preload -> 3.5 kN): settling "
            f"{fmt(t.settling_time_s, 3)} s, overshoot {fmt(t.overshoot_pct, 3)} %.</p>")

    train_html = ""
    if runs.training:
        cells = []
        for name, tv in runs.training.items():
            t, h = tv["training"], tv["held_out"]
            cells.append(
                f"<tr><td class='l'>{esc(name)}</td><td>{fmt(t['settling_time_s'], 3)}</td>"
                f"<td>{fmt(t['overshoot_pct'], 3)}</td><td>{fmt(t['rms_error_pct'], 3)}</td>"
                f"<td>{fmt(h.get('settling_time_s'), 3)}</td>"
                f"<td>{fmt(h.get('overshoot_pct'), 3)}</td>"
                f"<td>{fmt(h.get('rms_error_pct'), 3)}</td></tr>")
        train_html = (
            "<div class='fig'><h2>Training against held-out</h2><p>Every tuned default (PID "
            "gains, MPSMC, the constrained MPC's lambda, the tuner) was chosen on the "
            "training set only: a step from the preload to 3.0 kN and 2.75 +- 0.75 kN sines "
            "at 2 and 7 Hz, on the nominal rig and two (wn, zeta) variations with their own "
            "seeds (<code>twostage.experiments.training</code>). The held-out columns are "
            "this comparison's step and the mean of its 1 Hz and 10 Hz sines (with noise); "
            "the paper's MPC keeps the paper's lambda.</p><table class='small'><tr>"
            "<th class='l'>controller</th><th>training step settling [s] (worst rig)</th>"
            "<th>training overshoot [%]</th><th>training sines RMS [%]</th>"
            "<th>held-out step settling [s]</th><th>held-out overshoot [%]</th>"
            f"<th>held-out sines RMS [%]</th></tr>{''.join(cells)}</table></div>")

    def row(name: str, key: str, noise: str) -> dict[str, Any]:
        return next(r for r in runs.rows if r["controller"] == name and r["scenario"] == key
                    and r["noise"] == noise)

    def table(noise: str) -> str:
        head = "".join(f"<th>{esc(label)}</th>" for _, label in scen)
        body = []
        for name in names:
            cells = "".join(f"<td>{fmt(row(name, key, noise)['rms_error_pct'], 3)}</td>"
                            for key, _ in scen)
            style = " style='font-weight:600'" if name == REFERENCE else ""
            body.append(f"<tr{style}><td class='l'>{esc(name)}</td>{cells}</tr>")
        return (f"<table class='small'><tr><th class='l'>RMS error [%] ({noise})</th>{head}</tr>"
                + "".join(body) + "</table>")

    detail_head = "".join(f"<th>{esc(h)}</th>" for _, h, _ in COLUMNS)
    detail = []
    for sc_key, _ in scen:
        if sc_key not in ("step", HEADLINE[0]):
            continue
        for name in names:
            r = row(name, sc_key, "noise")
            detail.append(f"<tr><td class='l'>{sc_key}</td><td class='l'>{esc(name)}</td>"
                          + "".join(f"<td>{fmt(r[k], d)}</td>" for k, _, d in COLUMNS)
                          + "</tr>")
    diff = differences(runs.rig, runs.true_rig)
    truth_html = "<p>The simulated rig is the nominal rig the controllers were designed for.</p>" \
        if not diff else (
            "<p><b>Nominal versus true.</b> Every controller is designed from the nominal rig; "
            "the simulated rig differs in: " + ", ".join(
                f"<code>{esc(k)}</code> {esc(str(v[0]))} -> {esc(str(v[1]))}"
                for k, v in diff.items()) + ".</p>")
    html = (
        "<h1 id='compare'>Beyond the paper: every controller on the same rig</h1>"
        f"{truth_html}"
        f"<p>Each controller meets the same simulated rig ({rig.hysteresis.model} hysteresis, "
        "the amplifier's slew "
        f"limit), the same references and the same noise seed ({seed}); the paper's MPC at "
        f"lambda = {runs.reference_lam:g} is the reference row (bold). "
        "<code>docs/controllers.md</code> describes each controller and how it was tuned; "
        "<code>twostage compare --out DIR</code> runs this alone. The whole table is in "
        f"<code>compare.csv</code>.</p>{verdict_html}{tune_html}"
        f"<div class='fig'>{img(pngs['noise'], 'rms bars')}{table('noise')}</div>"
        f"<div class='fig'>{img(pngs['no noise'], 'rms bars, no noise')}{table('no noise')}"
        f"</div>{ts_html}{train_html}"
        "<div class='fig'><h2>In detail (with noise)</h2><div class='scroll'>"
        f"<table class='small'><tr><th class='l'>scenario</th><th class='l'>controller</th>"
        f"{detail_head}</tr>{''.join(detail)}</table></div>"
        f"<p>Violations: commanded samples outside [{rig.piezo.u_min:g}, {rig.piezo.u_max:g}] "
        f"V or moving faster than the amplifier's {rig.slew_rate:.3g} V/s; the clipped "
        "controllers command moves the amplifier cannot make (it slews anyway), the "
        "constrained MPCs never do. Step times are timed in the loop on this machine.</p>"
        "</div>")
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
