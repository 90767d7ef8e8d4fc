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


def report_files(data: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> dict[str, bytes]:
    """``report.html`` (the template ``robustness.html.j2``) and ``figures/boxes.png``."""
    from .. import plotting
    from ..control.catalog import entry
    from ..htmlpage import fmt, img, page, render

    labels = {c: entry(c).label for c in data["controllers"]}
    ctl = data["controllers"]
    panels = panels_of(data)
    png = plotting.to_png(plotting.robustness_boxes(rows, controllers=ctl,
                                                     panels=panels, labels=labels))
    claims = [(claim, kind, text, [data["claims"].get(c, {}).get(claim) for c in ctl])
              for claim, (kind, text, _) in CLAIMS.items()]
    attribution = [(labels.get(c, c), a) for c in ctl
                   for a in data.get("attribution", {}).get(c, {}).values()]
    found = data.get("worst_case")
    worst = None if not found else [
        (labels.get(c, c), obj, w, ", ".join(f"{k} = {fmt(w['values'][k])}"
                                             for k in w["searched"]))
        for c, per in found.items() for obj, w in per.items()]
    percentiles = [(labels.get(c, c), scenario, metric, m) for scenario, metric in panels
                   for c in ctl
                   if (m := data["metrics"].get(c, {}).get(scenario, {}).get(metric))
                   is not None]
    best = data.get("best_controller")
    body = render("robustness.html.j2", name=data["name"], samples=data["samples"],
                  sampling=data["sampling"], seed=data["seed"],
                  n_scenarios=len(data["scenarios"]), n_rows=data["rows"],
                  controllers=[labels.get(c, c) for c in ctl],
                  best=labels.get(best, str(best)), boxes=img(png, "box plots per controller"),
                  claims=claims, attribution=attribution, worst=worst,
                  percentiles=percentiles, parameters=list(data["parameters"].items()))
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
