"""The worst case of each controller over an uncertainty set, by differential evolution.

For each controller and each objective of :data:`OBJECTIVES` -- the 10 Hz sine's RMS error,
the step's overshoot -- :func:`worst_case` searches the box of the set's force-phase
parameters (each distribution's support; a ``choice`` as an integer index; the
stroke-phase-only keys, which a force-phase run cannot see, at their nominal values) for
the combination that maximises it, with scipy's ``differential_evolution`` (seeded,
``updating="deferred"``, ``vectorized=True``: each generation is one call that runs the
whole population -- the paper's MPC on the batch engine, the others one by one on a
process pool). The best combination is then simulated again on its own with
:func:`twostage.robust.study.run_row` (the single-run engine), and the two values are
reported side by side: ``resimulated`` must equal ``found`` (to rounding).

The noise seed of every evaluation is that of the set's sample 0, so the search looks
for the worst rig, not for the worst noise.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .study import Item, StudyJob, run_row
from .uncertainty import UncertaintySet, force_phase_keys, sample_seed

#: (scenario, metric) pairs the search maximises.
OBJECTIVES = (("sine10", "rms_error_pct"), ("step", "overshoot_pct"))
#: What an evaluation scores when the metric does not exist (a fault, an unstable run):
#: larger than any real error, so the search keeps such a combination as the worst.
MISSING = 1e6


def _box(uset: UncertaintySet) -> tuple[list[str], list[tuple[float, float]], list[bool]]:
    keys = list(force_phase_keys(uset))
    dist = {p.key: p for p in uset.parameters}
    bounds, integral = [], []
    for k in keys:
        p = dist[k]
        if p.dist == "choice":
            bounds.append((0.0, float(len(p.values) - 1)))
            integral.append(True)
        else:
            bounds.append(p.bounds)
            integral.append(p.integer)
    return keys, bounds, integral


def _values(uset: UncertaintySet, keys: Sequence[str], x: Sequence[float]) -> dict[str, float]:
    """The sample of point ``x`` of the box: the box's keys from ``x``, the rest nominal."""
    from ..sweep.spec import getattr_dotted

    dist = {p.key: p for p in uset.parameters}
    nominal = uset.nominal()
    out = {k: float(getattr_dotted(nominal, k)) for k in uset.keys}
    for k, v in zip(keys, x):
        p = dist[k]
        out[k] = float(p.values[int(round(v))]) if p.dist == "choice" else float(v)
    return out


def _score(m: dict[str, Any], metric: str) -> float:
    v = m.get(metric)
    if m.get("fault") or not m.get("stable", True):
        return MISSING
    if v is None or not np.isfinite(v):
        return 0.0 if metric == "overshoot_pct" else MISSING  # no overshoot: 0 %
    return float(v)


def worst_case(uset: UncertaintySet, controller: str, scenario: str, metric: str, *,
               popsize: int = 4, maxiter: int = 5, pool: Any = None, workers: int = 1,
               progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The combination of the set's force-phase parameters that maximises ``metric`` of
    ``controller`` on ``scenario``; the search's value and the re-simulated one.

    ``pool`` (a ``concurrent.futures`` executor) with ``workers`` > 1 spreads each
    generation over its processes.
    """
    from scipy.optimize import differential_evolution

    keys, bounds, integral = _box(uset)
    seed = sample_seed(uset, 0)
    job = StudyJob(uset, ())
    evaluations = 0

    def evaluate(xs: Any) -> Any:
        nonlocal evaluations
        pts = np.atleast_2d(np.asarray(xs).T) if np.ndim(xs) == 2 else np.atleast_2d(xs)
        items = [Item(id=i, controller=controller, scenario=scenario, sample=0, seed=seed,
                      values=_values(uset, keys, x)) for i, x in enumerate(pts)]
        evaluations += len(items)
        if pool is not None and workers > 1 and len(items) > 1:
            from ..runner import run_chunk_of

            parts = [items[i::workers] for i in range(workers)]
            futures = [pool.submit(run_chunk_of, job, p) for p in parts if p]
            rows = [r for f in futures for r in f.result()]
        else:
            rows = job.run(items)
        score = {r["id"]: _score(r, metric) for r in rows}
        return -np.array([score[i] for i in range(len(items))])

    result = differential_evolution(
        evaluate, bounds, popsize=popsize, maxiter=maxiter, seed=uset.seed, polish=False,
        vectorized=True, updating="deferred", integrality=integral, tol=0.0)
    found = float(-result.fun)
    values = _values(uset, keys, result.x)
    again = run_row(uset, controller, scenario, values, seed)
    resimulated = _score(again, metric)
    if progress is not None:
        progress(f"worst case of {controller}: {scenario} {metric} = {found:.4g} "
                 f"({evaluations} runs)")
    return {"controller": controller, "scenario": scenario, "metric": metric,
            "found": found, "resimulated": resimulated,
            "agrees": bool(abs(found - resimulated) <= 1e-9 * max(1.0, abs(found))),
            "values": values, "searched": keys, "seed": seed, "evaluations": evaluations,
            "fault": again.get("fault")}


def worst_cases(uset: UncertaintySet, *, popsize: int = 4, maxiter: int = 5,
                workers: int = 1, progress: Callable[[str], None] | None = None
                ) -> dict[str, dict[str, Any]]:
    """controller -> ``"scenario.metric"`` -> :func:`worst_case`, for every controller of
    the set and every objective of :data:`OBJECTIVES`."""
    import contextlib

    out: dict[str, dict[str, Any]] = {}
    with contextlib.ExitStack() as stack:
        pool = None
        if workers > 1:
            from ..runner import worker_pool

            pool = stack.enter_context(worker_pool(workers))
        for c in uset.controllers:
            out[c] = {}
            for scenario, metric in OBJECTIVES:
                out[c][f"{scenario}.{metric}"] = worst_case(
                    uset, c, scenario, metric, popsize=popsize, maxiter=maxiter, pool=pool,
                    workers=workers, progress=progress)
    return out
