"""Why a claim fails: the parameters that drive it, ranked, and where it starts to fail.

For every controller and every claim that fails on some samples but not all, the
sample-by-sample verdict (1: fails) is set against each uncertain parameter's values:

- ``drivers``: the parameters ranked by the magnitude of Spearman's rank correlation
  ``rho`` between the parameter and failing (``scipy.stats.spearmanr``; a positive rho:
  the claim fails more often at high values), with its two-sided p-value;
- ``threshold``: on the first driver, the single cut ``value`` that best separates the
  failing samples from the others (the failing ones ``above`` or ``below`` it) and the
  fraction of the samples it classifies right (``explains``); None when no cut explains
  more samples than "always holds" does;
- ``worst``: the failing sample whose claim metric is furthest out (for ``no_fault``, the
  first faulted one), its row and the ``--replay`` command that writes its configs;
- ``line``: one line for the report, e.g.
  ``"no_fault: thermal.winding_temperature, rho = 0.86; fails above 38"``.

A claim that fails everywhere or nowhere has no attribution (nothing varies with it).
Rank correlation finds monotone drivers; a claim that fails in the middle of a range, or
only where two parameters meet, shows a weak rho on each -- the report says "no single
parameter" when the first rho is below :data:`WEAK`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .claims import CLAIMS, _judge, by_sample, references
from .uncertainty import UncertaintySet

#: Below this |rho| the first driver is reported as no single parameter.
WEAK = 0.3
#: Drivers listed per claim.
TOP = 3
#: The metric that says how far out a failing sample is, per claim (larger magnitude:
#: worse); claims without one take their first failing sample.
_METRIC = {"settling": ("step", "settling_time_s"), "offset_free": ("step",
                                                                    "steady_state_error_kN"),
           "rms_10hz": ("sine10", "rms_error_pct"), "preload": ("engage", "preload_error_pct"),
           "engaged": ("engage", "engagement_time_s")}


def _threshold(x: np.ndarray, fails: np.ndarray) -> dict[str, Any] | None:
    """The cut on ``x`` that classifies ``fails`` best (fails above or below it)."""
    order = np.argsort(x, kind="stable")
    xs, fs = x[order], fails[order].astype(int)
    n = len(xs)
    base = max(int(fs.sum()), n - int(fs.sum()))  # the better constant verdict
    best: tuple[int, float, str] | None = None
    below_fail = np.concatenate([[0], np.cumsum(fs)])  # failing among the first j
    for j in range(1, n):
        if xs[j] == xs[j - 1]:
            continue
        cut = 0.5 * (xs[j] + xs[j - 1])
        above_fail = int(fs.sum()) - int(below_fail[j])
        # "fails above": the first j hold, the rest fail
        right_above = (j - int(below_fail[j])) + above_fail
        right_below = int(below_fail[j]) + ((n - j) - above_fail)
        for right, side in ((right_above, "above"), (right_below, "below")):
            if right > base and (best is None or right > best[0]):
                best = (right, float(cut), side)
    if best is None:
        return None
    return {"value": best[1], "side": best[2], "explains": best[0] / n}


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def attribute(uset: UncertaintySet, rows: Sequence[Mapping[str, Any]],
              samples: Sequence[Mapping[str, float]], out: str = "DIR") -> dict[str, Any]:
    """controller -> claim -> attribution (see the module docstring) of a finished study.

    Parameters
    ----------
    uset
        the study's set
    rows
        its rows (``controller``, ``scenario``, ``sample``, ``id``, metrics)
    samples
        the drawn samples: parameter key -> true value, one mapping per sample
    out
        what the replay command names as the study's folder: ``DIR`` by default, so that
        ``summary.json`` does not depend on where the study ran (add ``--set SET.toml`` for
        a set of your own)
    """
    from scipy.stats import spearmanr

    keys = [p.key for p in uset.parameters]
    refs = references(rows)
    result: dict[str, Any] = {}
    for c in uset.controllers:
        per = by_sample(rows, c)
        result[c] = {}
        for claim in CLAIMS:
            ks, verdicts = [], []
            for k, by in sorted(per.items()):
                v = _judge(claim, by, refs.get(k), uset.specs)
                if v is not None:
                    ks.append(k)
                    verdicts.append(not v)
            fails = np.asarray(verdicts, dtype=bool)
            n_fail = int(fails.sum())
            if n_fail == 0 or n_fail == len(fails):
                continue
            drivers: list[dict[str, Any]] = []
            for key in keys:
                x = np.asarray([float(samples[k][key]) for k in ks])
                if np.ptp(x) == 0.0:
                    continue
                rho, p = spearmanr(x, fails.astype(float))
                if math.isfinite(rho):
                    drivers.append({"parameter": key, "rho": float(rho), "p": float(p)})
            drivers.sort(key=lambda d: -abs(d["rho"]))
            threshold = None
            if drivers:
                first = str(drivers[0]["parameter"])
                x = np.asarray([float(samples[k][first]) for k in ks])
                threshold = _threshold(x, fails)
                if threshold is not None:
                    threshold = {"parameter": first, **threshold}
            worst = _worst(claim, [k for k, f in zip(ks, fails) if f], per, out)
            result[c][claim] = {"fails": n_fail, "of": len(fails), "drivers": drivers[:TOP],
                                "threshold": threshold, "worst": worst,
                                "line": _line(claim, drivers, threshold)}
    return result


def _worst(claim: str, failing: list[int], per: Mapping[int, Mapping[str, Mapping[str, Any]]],
           out: str) -> dict[str, Any]:
    """The failing sample furthest out, its row id and its replay command."""
    metric = _METRIC.get(claim)

    def badness(k: int) -> float:
        if metric is None:
            return 0.0
        row = per[k].get(metric[0], {})
        v = row.get(metric[1])
        if row.get("fault") or v is None or not math.isfinite(float(v)):
            return math.inf  # a faulted or missing metric is the worst
        return abs(float(v))

    k = max(failing, key=badness) if metric is not None else failing[0]
    by = per[k]
    scenario = metric[0] if metric is not None and metric[0] in by else next(
        (s for s, r in by.items() if r.get("fault") or not r.get("stable", True)),
        next(iter(by)))
    row_id = int(by[scenario]["id"])
    return {"sample": k, "scenario": scenario, "row": row_id,
            "fault": by[scenario].get("fault") or None,
            "replay": f"twostage robustness --out {out} --replay {row_id}"}


def _line(claim: str, drivers: Sequence[Mapping[str, Any]],
          threshold: Mapping[str, Any] | None) -> str:
    """``claim: parameter, rho = r; fails above v`` (or "no single parameter")."""
    if not drivers or abs(drivers[0]["rho"]) < WEAK:
        best = "" if not drivers else (f" (strongest {drivers[0]['parameter']}, rho = "
                                       f"{drivers[0]['rho']:.2f})")
        return f"{claim}: no single parameter{best}"
    d = drivers[0]
    text = f"{claim}: {d['parameter']}, rho = {d['rho']:.2f}"
    if threshold is not None and threshold["parameter"] == d["parameter"]:
        text += (f"; fails {threshold['side']} {_fmt(threshold['value'])} "
                 f"(the cut classifies {100 * threshold['explains']:.0f} % of the samples)")
    return text
