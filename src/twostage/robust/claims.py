"""What a robustness study says: percentiles per metric, and how often each claim holds.

Per controller and scenario, every metric's ``p5``, ``p50``, ``p95`` (numpy's linear
percentiles over the samples where the metric exists) and ``worst`` (the largest -- for
a signed error the largest in magnitude, for the preload the furthest from the nominal),
with ``n`` (samples where it exists) and ``missing`` (where it does not: a step that
never settles, an engagement that faulted).

Claims are judged per sample, each from that sample's rows; a claim holds on the
fraction k / n of the samples, reported with the Wilson score 95 % interval (the
binomial proportion's interval that stays inside [0, 1] and is accurate for small n and
for k near 0 or n). A sample whose row faulted, or whose metric is missing, counts as
the claim failing there.

=====================  =====  ==============================================================
claim                  kind   holds on a sample when
=====================  =====  ==============================================================
``settling``           both   the step settles (2 %) in less than ``[specs] settling_time_s``
                              (the paper's requirement, Fig. 10: 0.2 s)
``offset_free``        both   the step's |steady-state error| < ``[specs] offset_free_kN``
                              (Fig. 10, "offset-free"; 0.01 kN)
``fig13_deteriorates`` paper  the 10 Hz sine's RMS error exceeds the 1 Hz sine's (Fig. 13:
                              "performance deteriorates as the frequency increases")
``fig16_linearises``   paper  the closed loop's reference-to-force loop width at 10 Hz is
                              below the open loop's at 1 Hz on the same rig (Fig. 16, judged
                              as ``twostage reproduce`` judges it)
``rms_10hz``           spec   the 10 Hz sine's RMS error <= ``[specs] rms_10hz_pct``
``preload``            spec   the engagement latches a preload within
                              +-``[specs] preload_tolerance_pct`` of the target, no fault
``engaged``            spec   the engagement reaches the target +-2 % for good within
                              ``[specs] engagement_time_s`` of the command (0.5 s), no fault
``no_fault``           spec   every scenario of the sample: no fault, forces stable
=====================  =====  ==============================================================

The paper's lambda claims (Fig. 10-15: rise time, overshoot and tracking against
lambda) compare three designs and are not a property of one controller:
``twostage reproduce`` checks them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..sim.scenario import keys_of
from .study import REFERENCE_CONTROLLER, REFERENCE_SCENARIO
from .uncertainty import UncertaintySet

#: z of a two-sided 95 % interval (scipy.stats.norm.ppf(0.975)).
Z95 = 1.959963984540054
#: Claims: key -> (kind, text, scenarios it needs).
CLAIMS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "settling": ("paper+spec", "the step settles (2 %) within settling_time_s (paper: 0.2 s)",
                 ("step",)),
    "offset_free": ("paper+spec", "offset-free: |steady-state error| of the step below "
                                  "offset_free_kN", ("step",)),
    "fig13_deteriorates": ("paper", "Fig. 13: the 10 Hz RMS error exceeds the 1 Hz one",
                           ("sine1", "sine10")),
    "fig16_linearises": ("paper", "Fig. 16: closed-loop loop width at 10 Hz below the open "
                                  "loop's at 1 Hz on the same rig", ("sine10",)),
    "rms_10hz": ("spec", "10 Hz RMS error at most rms_10hz_pct", ("sine10",)),
    "preload": ("spec", "preload within +-preload_tolerance_pct of the target, no fault",
                ("engage",)),
    "engaged": ("spec", "the engagement reaches the target +-2 % for good within "
                        "engagement_time_s, no fault", ("engage",)),
    "no_fault": ("spec", "no fault and stable forces in every scenario", ()),
}
#: Metrics whose worst value is the largest magnitude (signed errors).
SIGNED = ("steady_state_error_kN", "preload_error_pct")


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of k successes in n trials (0 <= k <= n, n >= 1)."""
    if n <= 0 or not 0 <= k <= n:
        raise ValueError(f"wilson: k = {k}, n = {n}: expected 0 <= k <= n and n >= 1")
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _num(v: Any) -> float:
    return float("nan") if v is None else float(v)


def percentiles(values: Sequence[Any], key: str, nominal: float = 0.0) -> dict[str, Any]:
    """``p5``, ``p50``, ``p95``, ``worst``, ``n``, ``missing`` of one metric's values."""
    v = np.asarray([_num(x) for x in values], dtype=float)
    ok = v[np.isfinite(v)]
    out: dict[str, Any] = {"n": int(ok.size), "missing": int(v.size - ok.size)}
    if ok.size == 0:
        return {**out, "p5": None, "p50": None, "p95": None, "worst": None}
    p5, p50, p95 = np.percentile(ok, [5, 50, 95])
    if key in SIGNED:
        worst = ok[np.argmax(np.abs(ok))]
    elif key == "preload_kN":
        worst = ok[np.argmax(np.abs(ok - nominal))]
    elif key == "min_engine_speed_rad_s":  # the lowest engine speed is the worst
        worst = np.min(ok)
    else:
        worst = np.max(ok)
    return {**out, "p5": float(p5), "p50": float(p50), "p95": float(p95), "worst": float(worst)}


def metric_table(uset: UncertaintySet, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """controller -> scenario -> metric -> :func:`percentiles` (scored rows only)."""
    out: dict[str, Any] = {}
    nominal_kN = uset.nominal().load.preload / 1e3
    for c in uset.controllers:
        out[c] = {}
        for s, spec in uset.scenarios.items():
            sel = [r for r in rows if r["controller"] == c and r["scenario"] == s
                   and r.get("role", "scored") == "scored"]
            keys = keys_of(spec["kind"])
            out[c][s] = {k: percentiles([r.get(k) for r in sel], k, nominal_kN) for k in keys}
            out[c][s]["fault_fraction"] = float(np.mean([bool(r.get("fault")) for r in sel])) \
                if sel else None
    return out


def _judge(claim: str, by: Mapping[str, Mapping[str, Any]], ref: Mapping[str, Any] | None,
           specs: Mapping[str, float]) -> bool | None:
    """Whether ``claim`` holds on one sample (``by``: scenario -> its row); None when the
    set lacks a scenario it needs."""
    needs = CLAIMS[claim][2]
    if any(s not in by for s in needs):
        return None
    rows = [by[s] for s in needs]
    if any(r.get("fault") for r in rows):
        return False
    if claim == "settling":
        v = _num(by["step"].get("settling_time_s"))
        return bool(np.isfinite(v) and v < specs["settling_time_s"])
    if claim == "offset_free":
        v = _num(by["step"].get("steady_state_error_kN"))
        return bool(np.isfinite(v) and abs(v) < specs["offset_free_kN"])
    if claim == "fig13_deteriorates":
        a, b = _num(by["sine10"].get("rms_error_pct")), _num(by["sine1"].get("rms_error_pct"))
        return bool(np.isfinite(a) and np.isfinite(b) and a > b)
    if claim == "fig16_linearises":
        if ref is None or ref.get("fault"):
            return None if ref is None else False
        a, b = _num(by["sine10"].get("hysteresis_width_pct")), \
            _num(ref.get("hysteresis_width_pct"))
        return bool(np.isfinite(a) and np.isfinite(b) and a < b)
    if claim == "rms_10hz":
        v = _num(by["sine10"].get("rms_error_pct"))
        return bool(np.isfinite(v) and v <= specs["rms_10hz_pct"])
    if claim == "preload":
        v = _num(by["engage"].get("preload_error_pct"))
        return bool(np.isfinite(v) and abs(v) <= specs["preload_tolerance_pct"])
    if claim == "engaged":
        v = _num(by["engage"].get("engagement_time_s"))
        return bool(np.isfinite(v) and v <= specs["engagement_time_s"])
    # no_fault
    return all(not r.get("fault") and bool(r.get("stable")) for r in by.values())


def references(rows: Sequence[Mapping[str, Any]]) -> dict[int, Mapping[str, Any]]:
    """sample -> its open-loop reference row (Fig. 16's comparison)."""
    return {r["sample"]: r for r in rows if r.get("role") == "reference"
            and r["controller"] == REFERENCE_CONTROLLER and r["scenario"] == REFERENCE_SCENARIO}


def by_sample(rows: Sequence[Mapping[str, Any]], controller: str
              ) -> dict[int, dict[str, Mapping[str, Any]]]:
    """sample -> scenario -> the scored row of ``controller``."""
    per: dict[int, dict[str, Mapping[str, Any]]] = {}
    for r in rows:
        if r["controller"] == controller and r.get("role", "scored") == "scored":
            per.setdefault(int(r["sample"]), {})[r["scenario"]] = r
    return per


def claim_table(uset: UncertaintySet, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """controller -> claim -> {kind, claim, holds, of, fraction, wilson95}; claims whose
    scenarios the set lacks are left out."""
    refs = references(rows)
    out: dict[str, Any] = {}
    for c in uset.controllers:
        per = by_sample(rows, c)
        out[c] = {}
        for claim, (kind, text, _) in CLAIMS.items():
            verdicts = [_judge(claim, by, refs.get(k), uset.specs) for k, by in sorted(per.items())]
            judged = [v for v in verdicts if v is not None]
            if not judged:
                continue
            k, n = sum(judged), len(judged)
            lo, hi = wilson(k, n)
            out[c][claim] = {"kind": kind, "claim": text, "holds": int(k), "of": int(n),
                             "fraction": k / n, "wilson95": [lo, hi]}
    return out


def best_controller(claims: Mapping[str, Any], metrics: Mapping[str, Any]) -> str | None:
    """The controller whose claims hold most often (summed fractions), ties broken by the
    lower median 10 Hz RMS error (or the first in the set's order)."""
    if not claims:
        return None

    def key(c: str) -> tuple[float, float]:
        total = sum(v["fraction"] for v in claims[c].values())
        rms = metrics.get(c, {}).get("sine10", {}).get("rms_error_pct", {}).get("p50")
        return (-total, rms if rms is not None else math.inf)

    return min(claims, key=key)
