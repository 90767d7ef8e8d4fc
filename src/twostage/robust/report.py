"""Running a robustness study into a folder, and what it writes there.

``DIR/robustness.parquet`` (every row, :mod:`twostage.robust.study`), ``DIR/summary.json``
(:func:`summary`: percentiles, claims with Wilson intervals, the worst cases, the best
controller), ``DIR/worst_case.json`` (the searches, kept so that a resumed study does not
search again), ``DIR/report.html`` and ``DIR/figures/*.png``. Nothing in ``summary.json``
depends on the wall clock: the same set and seed give the same file.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .._version import __version__
from .claims import CLAIMS, best_controller, claim_table, metric_table
from .study import StudyJob, slew_rates
from .uncertainty import UncertaintySet

#: The report's box-plot panels: (scenario, metric).
PANELS = (("step", "settling_time_s"), ("step", "overshoot_pct"), ("sine1", "rms_error_pct"),
          ("sine10", "rms_error_pct"), ("engage", "preload_error_pct"),
          ("engage", "engagement_time_s"))


#: The panel metric of another scenario: the first of these its rows have.
KIND_METRICS = ("stop_ratio_to_ideal", "peak_jerk_mps3", "engagement_time_s", "rms_error_pct",
                "settling_time_s")


def panels_of(data: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The (scenario, metric) panels of a summary: :data:`PANELS` of its built-in
    scenarios, then one per other scenario (its first metric of :data:`KIND_METRICS`)."""
    out = [(s, m) for s, m in PANELS if s in data["scenarios"]]
    named = {s for s, _ in out}
    first: Mapping[str, Any] = next(iter(data["metrics"].values()), {})
    for s in data["scenarios"]:
        if s not in named:
            m = next((k for k in KIND_METRICS if k in first.get(s, {})), None)
            if m is not None:
                out.append((s, m))
    return out


def summary(uset: UncertaintySet, job: StudyJob, rows: Sequence[Mapping[str, Any]],
            worst: Mapping[str, Any] | None, out: str = "DIR") -> dict[str, Any]:
    """The ``summary.json`` of a finished study (``out``: the folder the replay commands of
    ``attribution`` name; ``DIR`` keeps the file independent of where the study ran)."""
    from .attribution import attribute

    metrics = metric_table(uset, rows)
    claims = claim_table(uset, rows)
    slew = [v for v in slew_rates(uset, job.samples) if v == v]
    return {
        "name": uset.name, "twostage_version": __version__, "samples": len(job.samples),
        "seed": uset.seed, "sampling": uset.sampling, "controllers": list(uset.controllers),
        "scenarios": list(uset.scenarios), "rows": len(rows), "specs": dict(uset.specs),
        "parameters": {p.key: {"dist": p.dist, "bounds": list(p.bounds)}
                       for p in uset.parameters},
        "slew_rate_V_per_s": {"min": min(slew), "max": max(slew)} if slew else None,
        "notes": uset.notes(), "metrics": metrics, "claims": claims,
        "attribution": attribute(uset, rows, job.samples, out),
        "best_controller": best_controller(claims, metrics),
        "worst_case": dict(worst) if worst is not None else None,
    }


def _claims_html(data: Mapping[str, Any], labels: Mapping[str, str]) -> str:
    from ..htmlpage import esc

    ctl = data["controllers"]
    head = "".join(f"<th>{esc(labels.get(c, c))}</th>" for c in ctl)
    body = []
    for claim, (kind, text, _) in CLAIMS.items():
        cells = []
        for c in ctl:
            v = data["claims"].get(c, {}).get(claim)
            if v is None:
                cells.append("<td>-</td>")
                continue
            lo, hi = v["wilson95"]
            cells.append(f"<td>{v['holds']}/{v['of']} = {100 * v['fraction']:.0f} %<br>"
                         f"<small>[{100 * lo:.0f}, {100 * hi:.0f}] %</small></td>")
        body.append(f"<tr><td class='l'><b>{esc(claim)}</b> ({esc(kind)})<br><small>"
                    f"{esc(text)}</small></td>{''.join(cells)}</tr>")
    return (f"<table><tr><th class='l'>claim</th>{head}</tr>{''.join(body)}</table>"
            "<p>Fraction of the samples on which the claim holds, with its Wilson 95 % "
            "interval.</p>")


def _attribution_html(data: Mapping[str, Any], labels: Mapping[str, str]) -> str:
    """One line per failing claim: its driving parameter, and the worst sample's replay."""
    from ..htmlpage import esc

    items = []
    for c in data["controllers"]:
        for a in data.get("attribution", {}).get(c, {}).values():
            items.append(f"<li><b>{esc(labels.get(c, c))}</b>: {esc(a['line'])} "
                         f"({a['fails']}/{a['of']} fail; worst: <code>"
                         f"{esc(a['worst']['replay'])}</code>)</li>")
    if not items:
        return "<p>Every claim holds on every sample, or on none (nothing to attribute).</p>"
    return ("<ul>" + "".join(items) + "</ul><p>The parameter whose rank correlation with "
            "failing is the strongest (Spearman's rho), and the cut on it that best separates "
            "the failing samples (<code>summary.json</code>, <code>attribution</code>: the "
            "next drivers and p-values).</p>")


def _percentile_html(data: Mapping[str, Any], labels: Mapping[str, str]) -> str:
    from ..htmlpage import esc, fmt

    out = ["<table class='small'><tr><th class='l'>controller</th><th class='l'>scenario</th>"
           "<th class='l'>metric</th><th>p5</th><th>p50</th><th>p95</th><th>worst</th>"
           "<th>missing</th></tr>"]
    for scenario, metric in panels_of(data):
        for c in data["controllers"]:
            m = data["metrics"].get(c, {}).get(scenario, {}).get(metric)
            if m is None:
                continue
            out.append(f"<tr><td class='l'>{esc(labels.get(c, c))}</td><td class='l'>"
                       f"{esc(scenario)}</td><td class='l'>{esc(metric)}</td>"
                       + "".join(f"<td>{fmt(m[k])}</td>" for k in ("p5", "p50", "p95",
                                                                    "worst"))
                       + f"<td>{m['missing']}</td></tr>")
    return "".join(out) + "</table>"


def _worst_html(data: Mapping[str, Any], labels: Mapping[str, str]) -> str:
    from ..htmlpage import esc, fmt

    worst = data.get("worst_case")
    if not worst:
        return "<p>Not searched (--no-worst-case).</p>"
    out = ["<table class='small'><tr><th class='l'>controller</th><th class='l'>objective</th>"
           "<th>found</th><th>re-simulated</th><th class='l'>combination</th></tr>"]
    for c, per in worst.items():
        for obj, w in per.items():
            combo = ", ".join(f"{k} = {fmt(w['values'][k])}" for k in w["searched"])
            out.append(f"<tr><td class='l'>{esc(labels.get(c, c))}</td><td class='l'>"
                       f"{esc(obj)}</td><td>{fmt(w['found'])}</td><td>{fmt(w['resimulated'])}"
                       f"</td><td class='l'><small>{esc(combo)}</small></td></tr>")
    return "".join(out) + "</table>"


def report_files(data: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> dict[str, bytes]:
    """``report.html`` and ``figures/boxes.png``."""
    from .. import plotting
    from ..control.catalog import entry
    from ..htmlpage import esc, img, page

    labels = {c: entry(c).label for c in data["controllers"]}
    panels = panels_of(data)
    png = plotting.to_png(plotting.robustness_boxes(rows, controllers=data["controllers"],
                                                     panels=panels, labels=labels))
    params = "".join(f"<tr><td class='l'>{esc(k)}</td><td class='l'>{esc(v['dist'])}</td>"
                     f"<td>{v['bounds'][0]:.4g}</td><td>{v['bounds'][1]:.4g}</td></tr>"
                     for k, v in data["parameters"].items())
    best = data.get("best_controller")
    body = (
        f"<h1>Robustness: {esc(data['name'])}</h1>"
        f"<p>{data['samples']} samples ({esc(data['sampling'])}, seed {data['seed']}) x "
        f"{len(data['scenarios'])} scenarios x {len(data['controllers'])} controllers = "
        f"{data['rows']} rows (with the open-loop reference runs). Every controller is "
        "designed from the nominal rig; each sample is a true rig. Best controller (claims "
        f"held most often): <b>{esc(labels.get(best, str(best)))}</b>.</p>"
        "<h2>Distributions</h2>" + img(png, "box plots per controller")
        + "<p>Boxes: quartiles and median; whiskers: 5th and 95th percentiles.</p>"
        "<h2>Claims</h2>" + _claims_html(data, labels)
        + "<h2>Why claims fail</h2>" + _attribution_html(data, labels)
        + "<h2>Worst cases</h2>" + _worst_html(data, labels)
        + "<h2>Percentiles</h2>" + _percentile_html(data, labels)
        + "<h2>The set</h2><table><tr><th class='l'>parameter</th><th class='l'>distribution"
          f"</th><th>low</th><th>high</th></tr>{params}</table>"
        "<p>Every row: <code>robustness.parquet</code>; every number: "
        "<code>summary.json</code>.</p>")
    return {"report.html": page(f"twostage robustness {data['name']}", body, toc=True),
            "figures/boxes.png": png}


def run_study(uset: UncertaintySet, out: str | Path, *, backend: str = "local",
              workers: int = 1, scheduler: str | None = None, worst: bool = True,
              popsize: int = 4, maxiter: int = 5, progress: bool = True,
              stop_after: int | None = None,
              say: Callable[[str], None] | None = None) -> dict[str, Any] | None:
    """Run (or resume) the study of ``uset`` into ``out`` and write its summary and report;
    the summary, or None when stopped early (``stop_after`` chunks, for tests).

    Parameters
    ----------
    uset : UncertaintySet
        The set (:func:`twostage.robust.uncertainty.load_set`).
    out : str or Path
        The folder of the results.
    backend : str
        ``"local"`` or ``"dask"``.
    workers : int
        Processes (local) or Dask workers.
    scheduler : str, optional
        A Dask scheduler's address.
    worst : bool
        Run the worst-case search.
    popsize : int
        Population per searched parameter of the search.
    maxiter : int
        Generations of the search.
    progress : bool
        A progress line on stderr.
    stop_after : int, optional
        Stop after that many chunks.
    say : callable, optional
        Told each stage.
    """
    import json

    from ..io import atomic_write_bytes, json_text, write_json
    from ..runner import fingerprint, run_job
    from ..runner.engine import read_table
    from .worst import worst_cases

    job = StudyJob.from_set(uset)
    out = Path(out)
    data: dict[str, Any] | None = None

    def finish(final: Path) -> None:  # inside the folder's lock
        nonlocal data
        rows = read_table(final).to_pylist()
        found = None
        if worst:
            key = fingerprint({**job.record(), "popsize": popsize, "maxiter": maxiter})
            path = out / "worst_case.json"
            if path.exists():
                try:
                    stored = json.loads(path.read_text(encoding="utf-8"))
                    found = stored["cases"] if stored.get("fingerprint") == key else None
                except (OSError, ValueError, KeyError):
                    found = None
            if found is None:
                found = worst_cases(uset, popsize=popsize, maxiter=maxiter,
                                    workers=workers if backend == "local" else 1,
                                    progress=say)
                write_json(path, {"fingerprint": key, "cases": found})
        data = summary(uset, job, rows, found)
        for name, blob in report_files(data, rows).items():
            atomic_write_bytes(out / name, blob)
        atomic_write_bytes(out / "summary.json", json_text(data).encode("utf-8"))

    run_job(job, out, backend=backend, workers=workers, scheduler=scheduler,
            progress=progress, stop_after=stop_after, final_name="robustness.parquet",
            label="robustness", then=finish)
    return data
