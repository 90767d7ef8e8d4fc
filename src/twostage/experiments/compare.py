"""Every controller on the same rig, scenarios and seeds: the comparison of ``twostage compare``.

Controllers (:data:`CONTROLLERS`; the paper's MPC at lambda = 0.0005 is the
reference row): open loop, the tuned PID, the paper's MPC, the constrained MPC
(QP, voltage and slew bounds) with the paper's estimate, with a Kalman filter,
with the disturbance extrapolated, with inverse Prandtl-Ishlinskii feedforward
(identified from open-loop data of the rig), MPSMC, and the paper's and the
constrained MPC without reference preview.

Scenarios (:data:`SCENARIOS`): the 1.25 -> 3.5 kN step, sines 2-4 kN at 1, 10,
25 and 50 Hz, and a 2 <-> 4 kN square wave at 5 Hz, each with the load cell's
noise (5 N) and without it, always with the amplifier's slew limit, all with
the same seed. Metrics: the standard ones (:mod:`twostage.sim.metrics`), the
peak |dU/dt| of the command, constraint violations (commands outside the rails
or moving faster than the slew limit, per sample) and the controller's time
per step (median and 99th percentile, timed in the loop).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import MPC, OpenLoop
from ..control.compensation import Compensated, PIModel, identification_run, identify_pi
from ..control.mpsmc import MPSMC
from ..control.pid import PID
from ..control.predictive import PredictiveMPC
from ..params import RigParams
from ..sim import SimResult, simulate
from ..sim.references import Reference, Sine, Square, Step

REFERENCE = "paper MPC"  #: the reference row
FAST_LAM = 3e-5  #: lambda of the constrained MPCs (docs/controllers.md: scan)


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A reference and how long to run it."""

    key: str
    label: str
    reference: Reference
    duration: float


SCENARIOS: tuple[Scenario, ...] = (
    Scenario(key="step", label="step 1.25 -> 3.5 kN",
             reference=Step(initial=1250.0, final=3500.0, t_step=0.05), duration=0.5),
    Scenario(key="sine1", label="sine 1 Hz", reference=Sine(mean=3000.0, amplitude=1000.0,
                                                            freq=1.0), duration=2.0),
    Scenario(key="sine10", label="sine 10 Hz", reference=Sine(mean=3000.0, amplitude=1000.0,
                                                              freq=10.0), duration=1.0),
    Scenario(key="sine25", label="sine 25 Hz", reference=Sine(mean=3000.0, amplitude=1000.0,
                                                              freq=25.0), duration=0.5),
    Scenario(key="sine50", label="sine 50 Hz", reference=Sine(mean=3000.0, amplitude=1000.0,
                                                              freq=50.0), duration=0.5),
    Scenario(key="square5", label="square 5 Hz", reference=Square(low=2000.0, high=4000.0,
                                                                  freq=5.0), duration=1.0),
)
NOISE = (("noise", None), ("no noise", 0.0))  #: (label, load-cell noise override [N])


def _pi_model(rig: RigParams) -> PIModel:
    data = identification_run(rig)
    return identify_pi(data["voltage"], data["force"], preload=rig.load.preload,
                       force_per_volt=rig.force_per_volt)


def controllers(rig: RigParams) -> dict[str, Callable[[RigParams], Any]]:
    """Name -> factory(rig) of every compared controller (the PI model identified once)."""
    model = _pi_model(rig)
    lam = FAST_LAM
    return {
        "open loop": lambda r: OpenLoop.from_rig(r),
        "PID": lambda r: PID.from_rig(r),
        REFERENCE: lambda r: MPC.from_rig(r, lam=5e-4),
        "paper MPC without preview": lambda r: PredictiveMPC.from_rig(
            r, lam=5e-4, constrained=False, slew=False, preview="hold"),
        "constrained MPC": lambda r: PredictiveMPC.from_rig(r, lam=lam),
        "constrained MPC + Kalman": lambda r: PredictiveMPC.from_rig(r, lam=lam,
                                                                     estimator="kalman"),
        "constrained MPC + d extrapolation": lambda r: PredictiveMPC.from_rig(r, lam=lam,
                                                                              d_order=1),
        "MPC + inverse PI": lambda r: Compensated.from_rig(
            r, PredictiveMPC.from_rig(r, lam=lam, constrained=False, slew=False), model),
        "constrained MPC without preview": lambda r: PredictiveMPC.from_rig(
            r, lam=lam, preview="extrapolate"),
        "MPSMC": lambda r: MPSMC.from_rig(r),
    }


def command_metrics(res: SimResult, rig: RigParams) -> dict[str, float]:
    """Peak |dU/dt| [V/s] and constraint violations (samples) of the commanded voltage."""
    u = res.voltage
    du = np.diff(u)
    dt = rig.controller.dt
    slew = rig.slew_rate if rig.amplifier.enabled else np.inf
    tol = 1e-9
    rails = int(np.sum((u < rig.piezo.u_min - tol) | (u > rig.piezo.u_max + tol)))
    rate = int(np.sum(np.abs(du) > slew * dt * (1 + 1e-9) + tol))
    return {"peak_du_dt_V_per_s": float(np.max(np.abs(du)) / dt) if len(du) else 0.0,
            "rail_violations": rails, "slew_violations": rate,
            "constraint_violations": rails + rate}


def run_comparison(rig: RigParams, progress: Callable[[str], None] | None = None
                   ) -> tuple[list[dict[str, Any]], dict[str, SimResult]]:
    """Every controller x scenario x noise condition: (table rows, kept results).

    Kept results: the noisy 10 Hz runs of every controller (for the plots).
    """
    rows: list[dict[str, Any]] = []
    kept: dict[str, SimResult] = {}
    factories = controllers(rig)
    for name, make in factories.items():
        if progress is not None:
            progress(name)
        for noise_label, noise in NOISE:
            r = rig if noise is None else rig.replace_dotted({"sensor.noise_std": noise})
            for sc in SCENARIOS:
                res = simulate(r, make(r), sc.reference, duration=sc.duration, name=name,
                               time_steps=True)
                m = res.metrics()
                times = res.info["step_times_s"]
                rows.append({
                    "controller": name, "scenario": sc.key, "scenario_label": sc.label,
                    "noise": noise_label, **m, **command_metrics(res, r),
                    "step_time_median_us": float(np.median(times) * 1e6),
                    "step_time_p99_us": float(np.percentile(times, 99) * 1e6),
                })
                if sc.key == "sine10" and noise is None:
                    kept[name] = res
    return rows, kept


def best_at(rows: list[dict[str, Any]], scenario: str = "sine10",
            noise: str = "noise") -> tuple[str, float, float]:
    """(best controller, its RMS error %, the reference row's) for one scenario."""
    sel = [r for r in rows if r["scenario"] == scenario and r["noise"] == noise]
    ref = next(r["rms_error_pct"] for r in sel if r["controller"] == REFERENCE)
    best = min(sel, key=lambda r: r["rms_error_pct"])
    return best["controller"], best["rms_error_pct"], ref
