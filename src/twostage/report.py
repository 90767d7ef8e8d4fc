"""The HTML report of ``twostage reproduce``, built in memory.

:func:`build_report` returns every file of the report as ``{relative path:
bytes}``; the caller writes them (atomically, through :mod:`twostage.io`).
The HTML embeds its figures, so ``report.html`` is self-contained; the PNGs
are also written beside it.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import __version__, plotting
from .experiments import engage
from .experiments.paper import FIGURES, Figure, extra_metrics, paper_runs
from .experiments.tuning import TuneResult
from .io import csv_text, json_text
from .linear import ForceModel
from .params import RigParams, to_dict
from .sim import SimResult
from .sim.engage import EngagementResult
from .sim.metrics import METRIC_NAMES

_CSS = """
body{font-family:system-ui,sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.9em}
td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f3f3f3} td.l,th.l{text-align:left}
.fig{border-top:1px solid #ddd;margin-top:1.6em;padding-top:0.6em}
.claim{background:#f7f7fb;border-left:4px solid #88a;padding:0.4em 0.8em}
.ok{color:#175c17;font-weight:600} .no{color:#9a1b1b;font-weight:600}
img{max-width:100%} .scroll{overflow-x:auto} .small td,.small th{font-size:0.8em}
"""


def _fmt(value: float | None, digits: int = 4) -> str:
    if value is None:
        return "-"
    return f"{value:.{digits}g}"


def _figure_png(fig: Figure, results: dict[str, SimResult], labels: dict[str, str]) -> bytes:
    runs = {labels.get(k, k): results[k] for k in fig.runs}
    title = f"Fig. {fig.number}: {fig.title}"
    if fig.kind == "loop":
        mpl_fig = plotting.loops(runs, title=title)
    else:
        mpl_fig = plotting.time_series(runs, signal=fig.kind, title=title,
                                       reference=fig.kind == "force", t_max=fig.t_max,
                                       zoom=fig.zoom)
    return plotting.to_png(mpl_fig)


@dataclass(frozen=True, kw_only=True)
class EngagementRuns:
    """The two-stage experiments of :mod:`twostage.experiments.engage`, simulated."""

    timeline: EngagementResult
    grid: list[dict[str, Any]]
    faults: dict[str, EngagementResult]


def run_engagements(rig: RigParams, progress: Callable[[str], None] | None = None
                    ) -> EngagementRuns:
    """Simulate the timeline, the gap x stiffness grid and the fault cases."""
    say = progress or (lambda text: None)
    say("engagement timeline (4 kN, hold, release)")
    timeline = engage.timeline_run(rig)
    say(f"gap x stiffness grid ({len(engage.GAPS) * len(engage.STIFFNESS)} engagements)")
    grid = engage.grid_runs(rig)
    say(f"fault cases ({len(engage.FAULT_CASES)})")
    return EngagementRuns(timeline=timeline, grid=grid, faults=engage.fault_runs(rig))


def _img(png: bytes, alt: str) -> str:
    b64 = base64.b64encode(png).decode("ascii")
    return f"<img alt='{html.escape(alt)}' src='data:image/png;base64,{b64}'>"


def _engagement_section(runs: EngagementRuns) -> tuple[str, dict[str, bytes], dict[str, Any]]:
    """The report's two-stage section: HTML, its files and its metrics.json block."""
    files: dict[str, bytes] = {}
    tl = runs.timeline
    m = tl.metrics()
    png = plotting.to_png(plotting.engagement_timeline(
        tl, title=f"Full engagement to {tl.target / 1e3:g} kN and release (default rig)"))
    files["figures/engage_timeline.png"] = png
    files["runs/engage_timeline.csv"] = csv_text(tl.columns()).encode("utf-8")
    keys = ("contact_time_s", "detection_delay_s", "preload_kN", "engagement_time_s",
            "release_time_s", "fault", "trip_current_A", "final_gap_mm")
    tl_rows = "".join(
        f"<tr><td class='l'>{k}</td>"
        f"<td>{html.escape(m[k] if isinstance(m[k], str) else _fmt(m[k]))}</td></tr>"
        for k in keys)
    tr_rows = "".join(
        f"<tr><td>{tr.time:.3f}</td><td class='l'>{html.escape(tr.source)}</td>"
        f"<td class='l'>{html.escape(tr.target)}</td>"
        f"<td class='l'>{html.escape(tr.cause)}</td></tr>"
        for tr in tl.transitions)
    check = engage.check_grid(runs.grid)
    grid_png = plotting.to_png(plotting.engagement_grid(
        runs.grid, title="Preload, detection delay and engagement time across the true gap and "
                         "contact stiffness (supervisor tuned for the nominal rig)"))
    files["figures/engage_grid.png"] = grid_png
    grid_rows = "".join(
        f"<tr><td>{r['gap_mm']:.1f}</td><td>{100 * (r['stiffness_scale'] - 1):+.0f} %</td>"
        f"<td>{_fmt(r['preload_kN'])}</td><td>{_fmt(r['preload_error_pct'], 3)}</td>"
        f"<td>{_fmt(None if r['detection_delay_s'] is None else 1e3 * r['detection_delay_s'], 3)}"
        f"</td><td>{_fmt(r['engagement_time_s'], 3)}</td><td>{_fmt(r['release_time_s'], 3)}</td>"
        f"<td>{_fmt(r['final_gap_mm'], 3)}</td></tr>" for r in runs.grid)
    fault_rows = []
    fault_summary = {}
    for name, res in runs.faults.items():
        fm = res.metrics()
        safe = res.safe_state()
        fault_summary[name] = {"fault": fm["fault"], "fault_time_s": fm["fault_time_s"],
                               "message": fm["fault_message"], "safe_state": safe}
        files[f"runs/engage_fault_{name}.csv"] = csv_text(res.columns()).encode("utf-8")
        ok = fm["fault"] == name and safe
        fault_rows.append(
            f"<tr><td class='l'>{name}</td><td class='l'>{html.escape(engage.describe_case(name))}"
            f"</td><td class='l {'ok' if ok else 'no'}'>{html.escape(str(fm['fault']))}</td>"
            f"<td>{_fmt(fm['fault_time_s'], 3)}</td><td class='l'>{'yes' if safe else 'no'}</td>"
            f"<td class='l'>{html.escape(str(fm['fault_message']))}</td></tr>")
    shown = runs.faults[engage.REPORT_FAULT]
    fault_png = plotting.to_png(plotting.engagement_timeline(
        shown, title=f"Fault case: {engage.describe_case(engage.REPORT_FAULT)}"))
    files["figures/engage_fault.png"] = fault_png
    verdict = (f"<p class='{'ok' if check.ok else 'no'}'>"
               f"{'Agrees' if check.ok else 'Differs'}: {html.escape(check.text)}</p>")
    page = (
        "<h1 id='engage'>The two-stage engagement: stroke phase, supervisor, force phase</h1>"
        "<p>The DC motor of eq. (1)-(2) drives the nut through a 5:1 gear and a self-locking "
        "Tr10x2 screw; only its current is measured. The supervisor approaches fast, then slowly, "
        "detects contact by the current spike, brakes, squeezes slowly until the current reaches "
        "the trip current that the wanted preload implies, cuts the voltage and lets the screw "
        "latch; then the paper's MPC drives the stack so that the total force tracks the target. "
        "<code>docs/engagement.md</code> derives every step and value.</p>"
        "<div class='fig'><h2>Full engagement: RELEASED -> 4 kN -> RELEASED</h2>"
        f"{_img(png, 'engagement timeline')}"
        f"<p><code>twostage simulate --scenario engage --target-force-kN {tl.target / 1e3:g} "
        "--release</code></p>"
        f"<table><tr><th class='l'>metric</th><th>value</th></tr>{tl_rows}</table>"
        "<table class='small'><tr><th>t [s]</th><th class='l'>from</th><th class='l'>to</th>"
        f"<th class='l'>cause</th></tr>{tr_rows}</table></div>"
        "<div class='fig'><h2>Preload and engagement time across gaps and contact stiffness</h2>"
        f"{_img(grid_png, 'engagement grid')}"
        "<p class='claim'><b>Issue:</b> across gaps 2.0-3.0 mm and contact stiffness +-30 %, the "
        "preload stays within +-10 % of its target and contact is detected within 5 ms of true "
        f"contact.</p>{verdict}"
        "<table><tr><th>gap [mm]</th><th>stiffness</th><th>preload [kN]</th>"
        "<th>preload error [%]</th><th>detection delay [ms]</th><th>engagement [s]</th>"
        f"<th>release [s]</th><th>final gap [mm]</th></tr>{grid_rows}</table></div>"
        "<div class='fig'><h2>Faults</h2>"
        f"{_img(fault_png, 'fault case')}"
        "<p>Every fault is detected, named and driven to the safe state (motor voltage off, "
        "stack at its rest voltage):</p>"
        "<table><tr><th class='l'>case</th><th class='l'>what is simulated</th>"
        "<th class='l'>fault detected</th><th>at [s]</th><th class='l'>safe state</th>"
        "<th class='l'>message</th></tr>" + "".join(fault_rows) + "</table></div>")
    summary = {
        "timeline": {**m, "transitions": tl.transition_log()},
        "grid": runs.grid,
        "grid_check": {"agrees": check.ok, "check": check.text},
        "faults": fault_summary,
    }
    return page, files, summary


@dataclass(frozen=True, kw_only=True)
class ComparisonRuns:
    """The controller comparison (:mod:`twostage.experiments.compare`) and a tuner example."""

    rows: list[dict[str, Any]]
    kept: dict[str, SimResult]
    tune: TuneResult
    tune_check: tuple[float | None, float | None]  #: the tuner's answer, simulated again


#: The tuner example of the report: the paper's requirement, tightened.
TUNE_SPEC = {"settling_time": 0.03, "overshoot_pct": 2.0}
#: Columns of the comparison table: (metric key, heading, digits).
COMPARE_COLUMNS = (("rms_error_pct", "RMS error [%]", 3), ("max_error_kN", "max error [kN]", 3),
                   ("settling_time_s", "settling [s]", 3), ("overshoot_pct", "overshoot [%]", 3),
                   ("hysteresis_width_pct", "loop width [%]", 3),
                   ("peak_du_dt_V_per_s", "peak dU/dt [V/s]", 3),
                   ("constraint_violations", "violations", 3),
                   ("step_time_median_us", "step median [us]", 3),
                   ("step_time_p99_us", "step p99 [us]", 3))


def run_comparison_runs(rig: RigParams, progress: Callable[[str], None] | None = None
                        ) -> ComparisonRuns:
    """Every controller on every scenario, and the tuner on :data:`TUNE_SPEC`."""
    from .experiments.compare import run_comparison
    from .experiments.tuning import step_response, tune_lambda

    rows, kept = run_comparison(rig, progress)
    if progress is not None:
        progress("tuner: settling <= 30 ms, overshoot <= 2 %")
    tune = tune_lambda(rig, settling_time=TUNE_SPEC["settling_time"],
                       overshoot_pct=TUNE_SPEC["overshoot_pct"])
    check = step_response(rig, tune.kind, tune.lam, tune.horizon)
    return ComparisonRuns(rows=rows, kept=kept, tune=tune, tune_check=check)


def comparison_section(rig: RigParams, runs: ComparisonRuns
                       ) -> tuple[str, dict[str, bytes], dict[str, Any]]:
    """The comparison's HTML, its files (figures, CSV) and its JSON block."""
    from .experiments.compare import REFERENCE, SCENARIOS, best_at

    files: dict[str, bytes] = {}
    names = list(dict.fromkeys(r["controller"] for r in runs.rows))
    scen = [(sc.key, sc.label) for sc in SCENARIOS]
    pngs = {}
    for noise in ("noise", "no noise"):
        png = plotting.to_png(plotting.comparison_bars(
            runs.rows, scenarios=scen, controllers=names, noise=noise,
            title=f"RMS tracking error, every controller on the rig ({noise}, amplifier slew "
                  "limit, seed 0)"))
        key = "figures/compare_rms_" + noise.replace(" ", "_") + ".png"
        files[key] = pngs[noise] = png
    shown = {k: runs.kept[k] for k in (REFERENCE, "PID", "constrained MPC + d extrapolation",
                                       "MPSMC", "MPC + inverse PI") if k in runs.kept}
    ts_png = plotting.to_png(plotting.time_series(
        shown, signal="force", title="10 Hz sine, load-cell noise: the paper's MPC against "
                                     "the others", t_max=0.4, zoom=(0.3, 0.4)))
    files["figures/compare_sine10.png"] = ts_png
    csv_cols: dict[str, Any] = {}
    keys = ["controller", "scenario", "noise"] + [k for k, _, _ in COMPARE_COLUMNS]
    for k in keys:
        text = k in ("controller", "scenario", "noise")
        csv_cols[k] = np.array([r[k] if text else (np.nan if r[k] is None else r[k])
                                for r in runs.rows], dtype=object if text else float)
    files["compare.csv"] = csv_text(csv_cols).encode("utf-8")
    best, best_rms, ref_rms = best_at(runs.rows)
    ratio = ref_rms / best_rms if best_rms > 0 else float("inf")
    constrained = [r for r in runs.rows if r["controller"].startswith("constrained MPC")]
    violations = sum(r["constraint_violations"] for r in constrained)
    ok = ratio >= 3.0 and violations == 0
    tune = runs.tune
    t_ts, t_os = runs.tune_check
    tune_ok = tune.feasible and t_ts is not None and t_ts <= TUNE_SPEC["settling_time"] and \
        (t_os or 0.0) <= TUNE_SPEC["overshoot_pct"]

    def table(noise: str) -> str:
        head = "".join(f"<th>{html.escape(label)}</th>" for _, label in scen)
        body = []
        for name in names:
            cells = []
            for key, _ in scen:
                row = next(r for r in runs.rows if r["controller"] == name and
                           r["scenario"] == key and r["noise"] == noise)
                cells.append(f"<td>{_fmt(row['rms_error_pct'], 3)}</td>")
            style = " style='font-weight:600'" if name == REFERENCE else ""
            body.append(f"<tr{style}><td class='l'>{html.escape(name)}</td>{''.join(cells)}</tr>")
        return (f"<table class='small'><tr><th class='l'>RMS error [%] ({noise})</th>{head}</tr>"
                + "".join(body) + "</table>")

    detail_head = "".join(f"<th>{html.escape(h)}</th>" for _, h, _ in COMPARE_COLUMNS)
    detail = []
    for sc_key in ("step", "sine10"):
        for name in names:
            row = next(r for r in runs.rows if r["controller"] == name and
                       r["scenario"] == sc_key and r["noise"] == "noise")
            detail.append(f"<tr><td class='l'>{sc_key}</td><td class='l'>{html.escape(name)}</td>"
                          + "".join(f"<td>{_fmt(row[k], d)}</td>" for k, _, d in COMPARE_COLUMNS)
                          + "</tr>")
    verdict = (f"<p class='{'ok' if ok else 'no'}'>{'Agrees' if ok else 'Differs'}: best at "
               f"10 Hz (with noise): {html.escape(best)}, {best_rms:.2f} % RMS against "
               f"{ref_rms:.2f} % for the paper's MPC at lambda = 0.0005 ({ratio:.1f}x lower; "
               f"target 3x); constrained MPC constraint violations over every run: "
               f"{violations}.</p>")
    tune_html = (f"<p class='{'ok' if tune_ok else 'no'}'>Tuner (<code>twostage tune "
                 f"--settling-ms 30 --overshoot-pct 2</code>): {html.escape(tune.summary())}; "
                 f"simulated again: settling {_fmt(t_ts, 3)} s, overshoot {_fmt(t_os, 3)} %.</p>")
    page = (
        "<h1 id='compare'>Beyond the paper: every controller on the same rig</h1>"
        "<p>Each controller meets the same simulated rig (Bouc-Wen hysteresis, the amplifier's "
        "slew limit), the same references and the same noise seed; the paper's MPC at "
        "lambda = 0.0005 is the reference row (bold). <code>docs/controllers.md</code> describes "
        "each controller and how it was tuned; <code>twostage compare --out DIR</code> runs "
        f"this alone. The whole table is in <code>compare.csv</code>.</p>{verdict}{tune_html}"
        f"<div class='fig'>{_img(pngs['noise'], 'rms bars')}{table('noise')}</div>"
        f"<div class='fig'>{_img(pngs['no noise'], 'rms bars, no noise')}{table('no noise')}"
        "</div>"
        f"<div class='fig'>{_img(ts_png, '10 Hz sine')}</div>"
        "<div class='fig'><h2>Step and 10 Hz sine in detail (with noise)</h2><div class='scroll'>"
        f"<table class='small'><tr><th class='l'>scenario</th><th class='l'>controller</th>"
        f"{detail_head}</tr>{''.join(detail)}</table></div>"
        "<p>Violations: commanded samples outside [-200, 1000] V or moving faster than the "
        "amplifier's 4e4 V/s; the clipped controllers command moves the amplifier cannot make "
        "(it slews anyway), the constrained MPCs never do. Step times are timed in the loop "
        "on this machine.</p></div>")
    summary = {"rows": runs.rows, "best_10hz": {"controller": best, "rms_error_pct": best_rms,
                                                "reference_rms_error_pct": ref_rms,
                                                "ratio": ratio},
               "constrained_violations": violations, "agrees": ok,
               "tune": {"spec": TUNE_SPEC, "feasible": tune.feasible, "lam": tune.lam,
                        "horizon": tune.horizon, "settling_time_s": t_ts,
                        "overshoot_pct": t_os, "meets": tune_ok, "summary": tune.summary()}}
    return page, files, summary


def comparison_report(rig: RigParams, runs: ComparisonRuns) -> dict[str, bytes]:
    """The files of ``twostage compare``: compare.html, compare.csv, compare.json, figures."""
    page, files, summary = comparison_section(rig, runs)
    files["compare.json"] = json_text({"twostage_version": __version__, **summary,
                                       "rig": to_dict(rig)}).encode("utf-8")
    files["compare.html"] = (
        "<!doctype html><html><head><meta charset='utf-8'><title>twostage: controllers "
        f"compared</title><style>{_CSS}</style></head><body>{page}</body></html>\n"
    ).encode()
    return files


def identification_report(idn: Any, toml_name: str) -> dict[str, bytes]:
    """The page of ``twostage identify --report``: fits over data, residuals, the values."""
    files: dict[str, bytes] = {}
    step_png = plotting.to_png(plotting.identification_step(idn.linear))
    files["figures/step_fit.png"] = step_png
    body = [f"<div class='fig'>{_img(step_png, 'step fit')}</div>"]
    for name, fit in idn.hysteresis.items():
        png = plotting.to_png(plotting.identification_loops(fit))
        files[f"figures/loops_{name}.png"] = png
        chosen = " (chosen)" if name == idn.model else ""
        body.append(f"<div class='fig'><h2>{html.escape(name)}{chosen}</h2>"
                    f"{_img(png, name)}</div>")
    rows = []
    for key, value in idn.summary().items():
        if isinstance(value, list):
            rows.append(f"<tr><td class='l'>{html.escape(key)}</td><td>{value[0]:.6g}</td>"
                        f"<td>{value[1]:.3g}</td></tr>")
        elif isinstance(value, dict):
            for p, (v, e) in value["params"].items():
                rows.append(f"<tr><td class='l'>{html.escape(key)}.{p}</td><td>{v:.6g}</td>"
                            f"<td>{e:.3g}</td></tr>")
            rows.append(f"<tr><td class='l'>{html.escape(key)} fit</td>"
                        f"<td>{value['fit_pct']:.3f} %</td><td></td></tr>")
        else:
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
            rows.append(f"<tr><td class='l'>{html.escape(key)}</td><td>{html.escape(text)}"
                        "</td><td></td></tr>")
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in idn.notes)
    files["identify.json"] = json_text({"twostage_version": __version__, **idn.summary(),
                                        "notes": idn.notes, "rig": to_dict(idn.rig)}
                                       ).encode("utf-8")
    files["identify.html"] = (
        "<!doctype html><html><head><meta charset='utf-8'><title>twostage: identification"
        f"</title><style>{_CSS}</style></head><body><h1>Identification from bench logs</h1>"
        f"<p>Step log: <code>{html.escape(idn.linear.log.source)}</code>; configuration "
        f"written to <code>{html.escape(toml_name)}</code>.</p>"
        + (f"<ul>{notes}</ul>" if notes else "")
        + "<table><tr><th class='l'>value</th><th>estimate</th><th>standard error</th></tr>"
        + "".join(rows) + "</table>" + "".join(body) + "</body></html>\n").encode("utf-8")
    return files


def build_report(rig: RigParams, results: dict[str, SimResult],
                 engagements: EngagementRuns | None = None,
                 comparison: ComparisonRuns | None = None) -> dict[str, bytes]:
    """All files of the report: ``report.html``, ``metrics.json``, ``figures/*.png``,
    ``runs/*.csv``; with ``engagements``, the two-stage section too."""
    files: dict[str, bytes] = {}
    labels = {run.key: run.label for run in paper_runs(rig)}
    metrics = {k: {**r.metrics(), **extra_metrics(k, r)} for k, r in results.items()}
    checks: list[dict[str, Any]] = []
    body: list[str] = []
    for fig in FIGURES:
        png = _figure_png(fig, results, labels)
        name = f"figures/fig{int(fig.number):02d}.png"
        files[name] = png
        ok, text = fig.check(metrics) if fig.check else (None, "")
        checks.append({"figure": fig.number, "claim": fig.claim, "agrees": ok, "check": text})
        rows = "".join(
            f"<tr><td class='l'>{html.escape(labels.get(k, k))}</td>"
            + "".join(f"<td>{_fmt(metrics[k][m])}</td>" for m in fig.metrics) + "</tr>"
            for k in fig.runs)
        head = "".join(f"<th>{m}</th>" for m in fig.metrics)
        verdict = "" if ok is None else (
            f"<p class='{'ok' if ok else 'no'}'>{'Agrees' if ok else 'Differs'}: "
            f"{html.escape(text)}</p>")
        b64 = base64.b64encode(png).decode("ascii")
        body.append(
            f"<div class='fig'><h2>Fig. {fig.number}: {html.escape(fig.title)}</h2>"
            f"<img alt='Fig. {fig.number}' src='data:image/png;base64,{b64}'>"
            f"<p class='claim'><b>Paper:</b> {html.escape(fig.claim)}</p>{verdict}"
            f"<table><tr><th class='l'>run</th>{head}</tr>{rows}</table></div>")
    for key, res in results.items():
        files[f"runs/{key}.csv"] = csv_text(res.columns()).encode("utf-8")
    model = ForceModel.from_rig(rig)
    summary = {
        "twostage_version": __version__,
        "runs": {k: {"controller": r.controller, "reference": r.ref.kind,
                     "duration_s": r.info.get("duration_s"), "metrics": metrics[k]}
                 for k, r in results.items()},
        "claims": checks,
        "model": {"A": model.A.tolist(), "B": model.B.tolist(), "C": model.C.tolist(),
                  "output_offset_kN": model.y_offset, "sample_time_s": model.dt},
        "rig": to_dict(rig),
    }
    engage_html = ""
    if engagements is not None:
        engage_html, engage_files, summary["engagement"] = _engagement_section(engagements)
        files.update(engage_files)
    if comparison is not None:
        compare_html, compare_files, summary["comparison"] = comparison_section(rig, comparison)
        files.update(compare_files)
        engage_html += compare_html
    files["metrics.json"] = json_text(summary).encode("utf-8")
    all_rows = "".join(
        f"<tr><td class='l'>{k}</td>"
        + "".join(f"<td>{_fmt(metrics[k][n])}</td>" for n in METRIC_NAMES) + "</tr>"
        for k in results)
    head = "".join(f"<th>{m}</th>" for m in METRIC_NAMES)
    claim_rows = "".join(
        f"<tr><td class='l'>Fig. {c['figure']}</td><td class='l {'ok' if c['agrees'] else 'no'}'>"
        f"{'agrees' if c['agrees'] else 'differs'}</td><td class='l'>{html.escape(c['check'])}"
        "</td></tr>" for c in checks if c["agrees"] is not None)
    agree = sum(1 for c in checks if c["agrees"])
    checked = sum(1 for c in checks if c["agrees"] is not None)
    rig_rows = "".join(
        f"<tr><td class='l'>{html.escape(name)}</td><td>{html.escape(value)}</td></tr>"
        for name, value in (
            ("wn, zeta, beta", f"{rig.piezo.wn:g} rad/s, {rig.piezo.zeta:g}, "
                               f"{rig.piezo.beta:g} m/(V s^2)"),
            ("sample time, horizon", f"{rig.controller.dt:g} s, N = {rig.controller.horizon}"),
            ("voltage range", f"[{rig.piezo.u_min:g}, {rig.piezo.u_max:g}] V"),
            ("preload", f"{rig.load.preload / 1e3:g} kN"),
            ("force per volt", f"{rig.force_per_volt:.4g} N/V ({rig.load.output_map} map)"),
            ("hysteresis", rig.hysteresis.model),
            ("amplifier slew limit", f"{rig.slew_rate:.3g} V/s"
                                     + ("" if rig.amplifier.enabled else " (off)")),
            ("load-cell noise", f"{rig.sensor.noise_std:g} N RMS, seed "
                                f"{rig.simulation.seed}"),
        ))
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>twostage: reproduction of "
        f"the paper's force phase</title><style>{_CSS}</style></head><body>"
        "<h1>Force phase of the two-stage actuator: the paper's MPC on the simulated rig</h1>"
        + ("<p>The whole engagement (stroke phase, supervisor, faults) is in "
           "<a href='#engage'>the second part</a>.</p>" if engagements is not None else "")
        + ("<p>Every controller beyond the paper, compared on the same rig: "
           "<a href='#compare'>the third part</a>.</p>" if comparison is not None else "")
        +
        f"<p>twostage {__version__}. Every figure below is a simulation of the rig described "
        "in <code>docs/parameters.md</code>; beside each is the paper's claim and, where it "
        f"can be checked, whether the simulation agrees ({agree} of {checked} checked claims "
        "agree). The CSV of every run is in <code>runs/</code>, every metric in "
        "<code>metrics.json</code>.</p>"
        f"<h2>Rig</h2><table>{rig_rows}</table>"
        f"<h2>The paper's claims</h2><table><tr><th class='l'>figure</th>"
        f"<th class='l'>verdict</th><th class='l'>what was compared</th></tr>{claim_rows}"
        "</table>" + "".join(body)
        + "<h2>All runs</h2><div class='scroll'><table class='small'><tr><th class='l'>run</th>"
        f"{head}</tr>{all_rows}</table></div>"
        "<p>Controllers: <code>*_lamX</code> runs use the paper's MPC with lambda = X and "
        "N = 10; <code>fig08</code>/<code>fig09</code> are open loop (static inverse of the "
        "nominal gain); <code>*_linear</code> runs use the exact linear plant.</p>"
        + engage_html + "</body></html>\n")
    files["report.html"] = page.encode("utf-8")
    return files


__all__ = ["ComparisonRuns", "EngagementRuns", "build_report", "comparison_report",
           "identification_report",
           "comparison_section", "run_comparison_runs", "run_engagements"]
