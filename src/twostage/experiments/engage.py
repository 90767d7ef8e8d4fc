"""The two-stage experiments of the report: a full engagement, a robustness grid, faults.

- :func:`timeline_run` -- RELEASED -> 4 kN clamp -> RELEASED on the default rig;
- :func:`grid_runs` -- the true gap (2.0, 2.5, 3.0 mm) against the contact stiffness
  (-30 %, 0, +30 %), the supervisor designed for the nominal rig; with
  :func:`check_grid`: preload within +-10 % of its target, contact detected
  within 5 ms of the true contact;
- :func:`fault_runs` -- every fault the supervisor detects, each driven to its
  safe state.

Nothing here writes files or plots; :func:`run_engagements` returns an
:class:`EngagementRuns` that :mod:`twostage.report` renders as it is.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..params import RigParams
from ..sim.engage import (
    INJECTIONS,
    EngagementResult,
    inject,
    simulate_engagement,
    with_contact_stiffness,
)

TARGET = 4000.0  #: the clamp force of the engagement experiments [N] ("4 kN" for a clutch)
GAPS = (2.0e-3, 2.5e-3, 3.0e-3)  #: true gaps of the clutch's grid [m] (the paper's 2-3 mm)


def grid_gaps(rig: RigParams) -> tuple[float, float, float]:
    """The grid's true gaps about ``rig``'s nominal one: ``g - d, g, g + d`` with ``d =
    min(0.5 mm, g / 2)`` -- the clutch's 2.0, 2.5, 3.0 mm (:data:`GAPS`), a brake's running
    clearance of 0.1, 0.2, 0.3 mm [m]."""
    g = rig.load.gap
    d = min(0.5e-3, 0.5 * g)
    return (round(g - d, 12), g, round(g + d, 12))
STIFFNESS = (0.7, 1.0, 1.3)  #: contact-stiffness scales of the grid
PRELOAD_TOL = 0.10  #: the issue's preload tolerance, a fraction of the target preload
DELAY_MAX = 5e-3  #: the issue's bound on the contact-detection delay [s]
#: The fault cases: name -> (injection or None, target [N]).
FAULT_CASES: dict[str, tuple[str | None, float]] = {
    "no_contact": ("pad-missing", TARGET),
    "stall": ("seized-screw", TARGET),
    "current_sensor": ("current-sensor", TARGET),
    "force_sensor": ("force-sensor", TARGET),
    "unreachable_reference": (None, 5000.0),
    "open_winding": ("open-winding", TARGET),
    "overtemperature": ("hot-winding", TARGET),
    "supply": ("supply-low", TARGET),
}
REPORT_FAULT = "stall"  #: the fault case drawn in the report


def fault_cases(rig: RigParams) -> dict[str, tuple[str | None, float]]:
    """:data:`FAULT_CASES` at ``rig``'s levels: the engagements to
    ``experiments.engage_target``, the unreachable one to the paper's 5 kN mapped by
    ``rig.experiments`` (the clutch: 4 and 5 kN)."""
    ex = rig.experiments
    return {name: (injection, ex.engage_target if injection else ex.force(target))
            for name, (injection, target) in FAULT_CASES.items()}


def timeline_run(rig: RigParams, true_rig: RigParams | None = None) -> EngagementResult:
    """A full engagement to ``experiments.engage_target`` (4 kN), 0.3 s hold, release: the
    supervisor from ``rig``, the plant ``true_rig`` (default ``rig``)."""
    return simulate_engagement(rig, rig.experiments.engage_target, truth=true_rig,
                               hold_time=0.3, release=True)


def grid_runs(rig: RigParams, true_rig: RigParams | None = None) -> list[dict[str, Any]]:
    """One engagement per (true gap, stiffness scale) of ``true_rig`` (default ``rig``): its
    metrics, with the grid point."""
    rows = []
    base = rig if true_rig is None else true_rig
    for gap, scale in itertools.product(grid_gaps(rig), STIFFNESS):
        true = with_contact_stiffness(base.replace_dotted({"load.gap": gap}), scale)
        res = simulate_engagement(rig, rig.experiments.engage_target, truth=true,
                                  hold_time=0.1, release=True)
        rows.append({"gap_mm": gap * 1e3, "stiffness_scale": scale, **res.metrics()})
    return rows


@dataclass(frozen=True, kw_only=True)
class GridCheck:
    """The grid against the issue's bounds."""

    ok: bool
    preload_error_pct: tuple[float, float]  #: (min, max) over the grid
    detection_delay_ms: tuple[float, float]  #: (min, max) over the grid
    text: str


def check_grid(rows: list[dict[str, Any]]) -> GridCheck:
    """Preload within +-10 % of target and detection within 5 ms, in every grid case."""
    errors = [r["preload_error_pct"] for r in rows]
    delays = [r["detection_delay_s"] for r in rows]
    complete = all(e is not None for e in errors) and all(d is not None for d in delays) \
        and all(r["fault"] is None for r in rows)
    if not complete:
        return GridCheck(ok=False, preload_error_pct=(float("nan"),) * 2,
                         detection_delay_ms=(float("nan"),) * 2,
                         text="some grid runs did not complete: " + ", ".join(
                             f"{r['gap_mm']:g} mm x {r['stiffness_scale']:g}: {r['fault']}"
                             for r in rows if r["fault"] is not None))
    pe = (min(errors), max(errors))
    dd = (1e3 * min(delays), 1e3 * max(delays))
    ok = max(abs(pe[0]), abs(pe[1])) <= 100 * PRELOAD_TOL and 0.0 <= dd[0] and \
        dd[1] <= 1e3 * DELAY_MAX
    text = (f"preload error {pe[0]:+.1f} to {pe[1]:+.1f} % (bound +-{100 * PRELOAD_TOL:g} %); "
            f"detection delay {dd[0]:.2f} to {dd[1]:.2f} ms (bound {1e3 * DELAY_MAX:g} ms), "
            f"over {len(rows)} cases")
    return GridCheck(ok=ok, preload_error_pct=pe, detection_delay_ms=dd, text=text)


def fault_runs(rig: RigParams, true_rig: RigParams | None = None
               ) -> dict[str, EngagementResult]:
    """One run per fault case (injected into ``true_rig``, default ``rig``), keyed by the
    fault it should end in."""
    out = {}
    base = rig if true_rig is None else true_rig
    for name, (injection, target) in fault_cases(rig).items():
        plant_rig, faults = inject(injection, base) if injection else (base, ())
        out[name] = simulate_engagement(rig, target, truth=plant_rig, faults=faults,
                                        hold_time=0.3, release=True)
    return out


def describe_case(name: str, rig: RigParams | None = None) -> str:
    """What the fault case ``name`` simulates (at ``rig``'s levels), for the report."""
    injection, target = fault_cases(rig or RigParams())[name]
    if injection is None:
        return f"target {target / 1e3:g} kN, above what the stack adds to the preload"
    return INJECTIONS[injection]


@dataclass(frozen=True, kw_only=True)
class FaultCase:
    """One fault case, simulated: what it injects and what the supervisor made of it."""

    name: str  #: the fault it should end in (one of the supervisor's FAULTS)
    description: str  #: what is simulated
    result: EngagementResult
    fault: str | None  #: the fault detected
    fault_time_s: float | None
    message: str | None
    safe_state: bool  #: motor off, stack at rest at the end
    ok: bool  #: the expected fault, in the safe state


@dataclass(frozen=True, kw_only=True)
class EngagementRuns:
    """The two-stage experiments, simulated, with the bounds they are judged by.

    Attributes
    ----------
    rig
        the nominal rig (the supervisor's)
    target
        the clamp force of the experiments [N]
    gaps, stiffness
        the grid's true gaps [m] and contact-stiffness scales
    preload_tol
        the preload tolerance, a fraction of its target
    delay_max
        the bound on the contact-detection delay [s]
    timeline
        the full engagement on the default rig
    grid
        one row of metrics per grid point
    grid_check
        the grid against the bounds
    faults
        every fault case, by name
    report_fault
        the case drawn in the report
    """

    rig: RigParams
    target: float
    gaps: tuple[float, ...]
    stiffness: tuple[float, ...]
    preload_tol: float
    delay_max: float
    timeline: EngagementResult
    grid: list[dict[str, Any]]
    grid_check: GridCheck
    faults: dict[str, FaultCase]
    report_fault: str

    def summary(self) -> dict[str, Any]:
        """The ``engagement`` block of ``metrics.json``."""
        return {
            "timeline": {**self.timeline.metrics(), "transitions": self.timeline.transition_log()},
            "grid": self.grid,
            "grid_check": {"agrees": self.grid_check.ok, "check": self.grid_check.text},
            "faults": {name: {"fault": c.fault, "fault_time_s": c.fault_time_s,
                              "message": c.message, "safe_state": c.safe_state}
                       for name, c in self.faults.items()},
        }


def run_engagements(rig: RigParams, progress: Callable[[str], None] | None = None, *,
                    true_rig: RigParams | None = None) -> EngagementRuns:
    """Simulate the timeline, the gap x stiffness grid and the fault cases, and judge them:
    the supervisor from the nominal ``rig``, the plant ``true_rig`` (default ``rig``)."""
    say = progress or (lambda text: None)
    target = rig.experiments.engage_target
    say(f"engagement timeline ({target / 1e3:g} kN, hold, release)")
    timeline = timeline_run(rig, true_rig)
    say(f"gap x stiffness grid ({len(grid_gaps(rig)) * len(STIFFNESS)} engagements)")
    grid = grid_runs(rig, true_rig)
    say(f"fault cases ({len(FAULT_CASES)})")
    faults = {}
    for name, res in fault_runs(rig, true_rig).items():
        m, safe = res.metrics(), res.safe_state()
        faults[name] = FaultCase(name=name, description=describe_case(name, rig), result=res,
                                 fault=m["fault"], fault_time_s=m["fault_time_s"],
                                 message=m["fault_message"], safe_state=safe,
                                 ok=m["fault"] == name and safe)
    return EngagementRuns(rig=rig, target=target, gaps=grid_gaps(rig), stiffness=STIFFNESS,
                          preload_tol=PRELOAD_TOL, delay_max=DELAY_MAX, timeline=timeline,
                          grid=grid, grid_check=check_grid(grid), faults=faults,
                          report_fault=REPORT_FAULT)
