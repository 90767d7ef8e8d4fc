"""The paper's force-phase experiments (Fig. 8-16) on the simulated rig.

Each run is a :class:`Run` (controller, lambda, reference, duration); each
figure a :class:`Figure` naming its runs, what it plots and the paper's
claim, with a check that compares the claim to the measured metrics where
the claim is checkable. :func:`run_all` simulates every run; nothing here
writes files or plots (see :mod:`twostage.report`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import rows
from ..params import RigParams
from ..sim import SimResult
from ..sim import scenario as scn
from ..sim.metrics import METRIC_NAMES, SETTLING_BAND, overshoot_pct, settling_time
from ..sim.references import Reference, Step

LAMBDAS = (0.00025, 0.0005, 0.001)  #: the paper's lambda values (Fig. 10-15)
BEST_LAM = 0.0005  #: the paper's choice
__all__ = ["BEST_LAM", "FIGURES", "LAMBDAS", "METRIC_NAMES", "SLEW_SCAN", "Claim", "Figure",
           "PaperRuns", "Run", "extra_metrics", "onset_metrics", "paper_runs",
           "response_step_metrics", "run_all", "run_one", "run_paper", "slew_claim",
           "slew_scan", "transient_metrics"]
#: "Overshoot is present" means an overshoot above this [%] (Fig. 10's claim).
OVERSHOOT_PRESENT_PCT = 2.0
#: The paper's requirement: settling in less than this for a step [s].
SETTLING_REQUIRED_S = 0.2
#: "Offset-free": a steady-state error within this [kN].
OFFSET_FREE_KN = 0.01
#: The paper's open-loop hysteresis estimate, "approximately 10-15%" [%].
HYSTERESIS_RANGE_PCT = (10.0, 15.0)
#: Fig. 8 "follows a second order system with overshoot": an overshoot above this [%].
FIG8_OVERSHOOT_PCT = 1.0


@dataclass(frozen=True, kw_only=True)
class Run:
    """One simulation of the report: a scenario table (:mod:`twostage.sim.scenario`, its
    levels at the rig's) and its reference on the rig the runs were made for."""

    key: str
    label: str
    controller: str  # "mpc" or "open-loop"
    scenario: dict[str, Any]
    reference: Reference
    lam: float | None = None
    plant: str = "rig"  # "rig", "linear" (the exact linear model) or "ideal-amplifier"

    @property
    def duration(self) -> float:
        """The run's length [s] (its table's)."""
        return scn.duration(self.scenario)


def paper_runs(rig: RigParams) -> list[Run]:
    """Every run behind Fig. 8-16, on forces relative to ``rig``'s preload: tables of the
    scenario model at the paper's levels, mapped to ``rig``'s class."""
    pre = rig.load.preload
    volts = rig.force_per_volt

    def run(key: str, label: str, controller: str, table: dict[str, Any],
            **options: Any) -> Run:
        at_rig = scn.mapped(table, rig)
        return Run(key=key, label=label, controller=controller, scenario=at_rig,
                   reference=scn.reference(at_rig, rig), **options)

    # Fig. 8: open-loop square wave of voltage, -200 <-> 900 V after the preload (levels in
    # volts of the rig: not mapped)
    fig8 = {"kind": "square", "low_kN": (pre - 200.0 * volts) / 1e3,
            "high_kN": (pre + 900.0 * volts) / 1e3, "freq": 1.0, "duration": 2.0}
    fig8_run = Run(key="fig08_openloop_square", label="open loop, -200 <-> 900 V",
                   controller="open-loop", scenario=fig8, reference=scn.reference(fig8, rig))
    runs = [
        fig8_run,
        dataclasses.replace(fig8_run, key="fig08_openloop_square_ideal_amp",
                            label="same, ideal amplifier", plant="ideal-amplifier"),
        # Fig. 9: open-loop sine "to track a sinusoidal reference force", 1 Hz.
        run("fig09_openloop_sine_1hz", "open loop, 1 Hz", "open-loop",
            {"kind": "sine", "freq": 1.0, "duration": 2.0}),
    ]
    for lam in LAMBDAS:
        runs.append(run(f"step_lam{lam:g}", f"lambda = {lam:g}", "mpc",
                        {"kind": "step", "duration": 0.5}, lam=lam))
    for freq, duration in ((1.0, 2.0), (10.0, 1.0)):
        for lam in LAMBDAS:
            runs.append(run(f"sine{freq:g}hz_lam{lam:g}", f"lambda = {lam:g}, {freq:g} Hz",
                            "mpc", {"kind": "sine", "freq": freq, "duration": duration},
                            lam=lam))
    # The same 10 Hz case on the exact linear plant: what the cost alone costs.
    runs.append(run(f"sine10hz_lam{BEST_LAM:g}_linear",
                    f"lambda = {BEST_LAM:g}, 10 Hz, linear plant", "mpc",
                    {"kind": "sine", "freq": 10.0, "duration": 1.0}, lam=BEST_LAM,
                    plant="linear"))
    # Fig. 16's condition in open loop: the loop width at 10 Hz without feedback.
    runs.append(run("fig16_openloop_sine_10hz", "open loop, 10 Hz", "open-loop",
                    {"kind": "sine", "freq": 10.0, "duration": 1.0}))
    return runs


def run_one(rig: RigParams, run: Run, true_rig: RigParams | None = None) -> SimResult:
    """Simulate one run with the one row runner (:func:`twostage.rows.run`): the controller
    from ``rig`` (nominal), the plant ``true_rig`` (default ``rig``), with the nominal
    seed."""
    truth = rig if true_rig is None else true_rig
    if run.plant == "linear":
        rig = rig.replace_dotted({"simulation.plant": "linear"})
        truth = truth.replace_dotted({"simulation.plant": "linear"})
    elif run.plant == "ideal-amplifier":
        rig = rig.replace_dotted({"amplifier.enabled": False})
        truth = truth.replace_dotted({"amplifier.enabled": False})
    lam = None
    if run.controller == "mpc":
        # The paper's lambda for the paper's forces: on a rig whose forces are force_scale
        # times the clutch's, the same closed loop in volts is force_scale^2 lambda.
        scale = rig.experiments.force_scale**2
        lam = None if run.lam is None else run.lam * scale
        horizon = rig.controller.horizon
        name = f"MPC (lambda = {run.lam:g}, N = {horizon})" if scale == 1.0 else \
            f"MPC (lambda = {run.lam:g} x {scale:g}, N = {horizon})"
    else:
        name = "open loop"
    result: SimResult = rows.run(run.scenario, run.controller, rig, truth,
                                 rig.simulation.seed, lam=lam, name=name).result
    return result


def run_all(rig: RigParams, progress: Callable[[int, int, Run], None] | None = None,
            true_rig: RigParams | None = None) -> dict[str, SimResult]:
    """Every run of :func:`paper_runs`, keyed by run key (controllers from ``rig``, the
    plant ``true_rig``, default ``rig``)."""
    runs = paper_runs(rig)
    out: dict[str, SimResult] = {}
    for i, run in enumerate(runs):
        if progress is not None:
            progress(i, len(runs), run)
        out[run.key] = run_one(rig, run, true_rig)
    return out


Metrics = dict[str, dict[str, float | None]]
#: A figure's check: (metrics of every run, the rig) -> (agrees, what was compared).
Check = Callable[[Metrics, RigParams], tuple[bool, str]]


@dataclass(frozen=True, kw_only=True)
class Figure:
    """One of the paper's figures, reproduced."""

    number: str
    title: str
    kind: str  # "force", "voltage" or "loop"
    runs: tuple[str, ...]
    claim: str
    metrics: tuple[str, ...]
    check: Check | None = None
    t_max: float | None = None
    zoom: tuple[float, float] | None = None  # a second panel over this time window [s]


def _lam_keys(prefix: str) -> tuple[str, ...]:
    return tuple(f"{prefix}_lam{lam:g}" for lam in LAMBDAS)


def response_step_metrics(res: SimResult) -> dict[str, float | None]:
    """Open-loop step metrics relative to the response's own final value (Fig. 8).

    For the last complete rising edge: ``response_overshoot_pct`` and the 2 %
    ``response_settling_time_s`` around the force reached at the end of the edge.
    """
    window = res.step_window()
    if window is None:
        return {"response_overshoot_pct": None, "response_settling_time_s": None}
    t_step, _, _, t_until = window
    keep = (res.t >= t_step - 1e-12) & (res.t < t_until - 1e-12)
    t, f = res.t[keep], res.force[keep]
    before = res.force[res.t < t_step - 1e-12]
    initial, final = float(before[-1]), float(f[-1])
    return {"response_overshoot_pct": overshoot_pct(t, f, t_step, initial, final),
            "response_settling_time_s": settling_time(t, f, t_step, final,
                                                      abs(final - initial))}


def onset_metrics(res: SimResult) -> dict[str, float | None]:
    """When a step's force starts to move, and the settling time counted from then.

    ``onset_time_s``: the first time the force leaves the 2 % band around its initial value
    (with N samples of reference preview the MPC moves the force before the step time);
    ``settling_time_from_onset_s``: from that moment to the end of settling (the standard
    ``settling_time_s`` counts from the step time).
    """
    ref = res.ref
    if not isinstance(ref, Step):
        return {}
    size = abs(ref.final - ref.initial)
    moved = np.abs(res.force - ref.initial) > SETTLING_BAND * size
    onset = float(res.t[int(np.argmax(moved))]) if moved.any() else None
    settle = settling_time(res.t, res.force, ref.t_step, ref.final, size)
    return {"onset_time_s": onset,
            "settling_time_from_onset_s": None if settle is None or onset is None
            else ref.t_step + settle - onset}


def transient_metrics(res: SimResult) -> dict[str, float | None]:
    """The initial transient of a sine run: over its first period, the RMS of reference -
    force (``transient_rms_error_kN``) and the largest excess of force over the reference
    (``transient_overshoot_kN``, the overshoot of the pull-in)."""
    freq = getattr(res.ref, "freq", None)
    if res.ref.kind != "sine" or not freq:
        return {}
    first = res.t < 1.0 / freq - 1e-12
    err = res.reference[first] - res.force[first]
    return {"transient_rms_error_kN": float(np.sqrt(np.mean(err**2)) / 1e3),
            "transient_overshoot_kN": float(max(0.0, -float(np.min(err))) / 1e3)}


def extra_metrics(key: str, res: SimResult) -> dict[str, float | None]:
    """Figure-specific metrics beside the standard ones."""
    if key.startswith("fig08_"):
        return response_step_metrics(res)
    return {**onset_metrics(res), **transient_metrics(res)}


def _check_fig8(m: Metrics, rig: RigParams) -> tuple[bool, str]:
    over = m["fig08_openloop_square"]["response_overshoot_pct"] or 0.0
    over_ideal = m["fig08_openloop_square_ideal_amp"]["response_overshoot_pct"] or 0.0
    # Closed form for the ideal step of a second-order system with the rig's zeta:
    zeta = rig.piezo.zeta
    ideal = 100.0 * math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2)) if zeta < 1 else 0.0
    ok = over > FIG8_OVERSHOOT_PCT
    return ok, (f"open-loop overshoot {over:.2f} % of the force step on the rig; "
                f"{over_ideal:.2f} % with an ideal amplifier (zeta = {zeta:g} alone: "
                f"{ideal:.2f} %): the amplifier's slew limit turns the step into a ramp and "
                "hides the overshoot")


def _check_step(m: Metrics, rig: RigParams) -> tuple[bool, str]:
    ts = [m[k]["rise_time_s"] for k in _lam_keys("step")]
    os_ = [m[k]["overshoot_pct"] or 0.0 for k in _lam_keys("step")]
    best = m[f"step_lam{BEST_LAM:g}"]
    faster = all(a is not None and b is not None and a <= b for a, b in zip(ts, ts[1:]))
    settle = best["settling_time_s"] is not None and best["settling_time_s"] < SETTLING_REQUIRED_S
    offset_free = abs(best["steady_state_error_kN"] or 0.0) < OFFSET_FREE_KN
    overshoot_low_lam = os_[0] > OVERSHOOT_PRESENT_PCT and os_[1] <= OVERSHOOT_PRESENT_PCT
    ok = faster and settle and offset_free and overshoot_low_lam
    rise = ", ".join(f"{_num(t, 1e3, '.1f')} ms" for t in ts)
    over = ", ".join(f"{o:.1f} %" for o in os_)
    text = (f"rise time (10-90 %) at lambda = {', '.join(f'{lam:g}' for lam in LAMBDAS)}: "
            f"{rise}, faster as lambda decreases: {'yes' if faster else 'no'}; overshoot "
            f"{over}, above {OVERSHOOT_PRESENT_PCT:g} % only at lambda = {LAMBDAS[0]:g}: "
            f"{'yes' if overshoot_low_lam else 'no'}; lambda = {BEST_LAM:g} settles in "
            f"{_num(best['settling_time_s'], 1e3, '.1f')} ms from the step time "
            f"({_num(best.get('settling_time_from_onset_s'), 1e3, '.1f')} ms from the onset "
            f"of motion at {_num(best.get('onset_time_s'), 1e3, '.0f')} ms: the preview moves "
            f"the force before the step), under {SETTLING_REQUIRED_S:g} s: "
            f"{'yes' if settle else 'no'}; steady-state error "
            f"{_num(best['steady_state_error_kN'], 1e3, '.2f')} N, offset-free "
            f"(|e_ss| < {OFFSET_FREE_KN:g} kN): {'yes' if offset_free else 'no'}")
    return ok, text


def _num(value: float | None, scale: float = 1.0, spec: str = ".3g") -> str:
    """A number for a verdict's text, or "none" when the metric did not apply."""
    return "none" if value is None else format(value * scale, spec)


def _check_sine(freq: float) -> Check:
    def check(m: Metrics, rig: RigParams) -> tuple[bool, str]:
        keys = _lam_keys(f"sine{freq:g}hz")
        rms = [m[k]["rms_error_pct"] or 0.0 for k in keys]
        better = all(a <= b for a, b in zip(rms, rms[1:]))
        text = (f"steady-state RMS error at lambda = {', '.join(f'{lam:g}' for lam in LAMBDAS)}: "
                f"{', '.join(f'{r:.2f} %' for r in rms)}, falls as lambda decreases: "
                f"{'yes' if better else 'no'}")
        if freq == 1:
            # "transients worsen as lambda decreases": the first period's RMS error and the
            # pull-in's overshoot must both grow as lambda falls.
            tr = [m[k].get("transient_rms_error_kN") or 0.0 for k in keys]
            ov = [m[k].get("transient_overshoot_kN") or 0.0 for k in keys]
            worse = all(a > b for a, b in zip(tr, tr[1:]))
            text += (f"; transient (first period) RMS error {', '.join(f'{v:.3f}' for v in tr)}"
                     f" kN and pull-in overshoot {', '.join(f'{v:.3f}' for v in ov)} kN, worse "
                     f"as lambda decreases: {'yes' if worse else 'no'}")
            better = better and worse
        if freq > 1:
            worse = all((m[f"sine{freq:g}hz_lam{lam:g}"]["rms_error_pct"] or 0.0)
                        > (m[f"sine1hz_lam{lam:g}"]["rms_error_pct"] or 0.0) for lam in LAMBDAS)
            text += f"; worse than at 1 Hz for every lambda: {'yes' if worse else 'no'}"
            rig_rms = m[f"sine{freq:g}hz_lam{BEST_LAM:g}"]["rms_error_pct"] or 0.0
            lin_rms = m[f"sine{freq:g}hz_lam{BEST_LAM:g}_linear"]["rms_error_pct"] or 0.0
            text += (f"; at lambda = {BEST_LAM:g} the RMS error is {rig_rms:.1f} % on the rig "
                     f"and {lin_rms:.1f} % on the exact linear plant, so most of it is the lag "
                     "that the dU penalty of eq. (19) imposes, not the disturbance estimate")
            better = better and worse
        return better, text
    return check


def _check_hysteresis(m: Metrics, rig: RigParams) -> tuple[bool, str]:
    w = m["fig09_openloop_sine_1hz"]["hysteresis_width_pct"] or 0.0
    lo, hi = HYSTERESIS_RANGE_PCT
    ok = lo <= w <= hi
    return ok, f"open-loop loop width {w:.1f} % (paper: about {lo:g}-{hi:g} %)"


def _check_closed_loop(m: Metrics, rig: RigParams) -> tuple[bool, str]:
    """Fig. 16 at its own condition: 10 Hz, lambda = 5e-4, against the open loop."""
    closed = m[f"sine10hz_lam{BEST_LAM:g}"]["hysteresis_width_pct"] or 0.0
    opened = m["fig09_openloop_sine_1hz"]["hysteresis_width_pct"] or 0.0
    opened10 = m["fig16_openloop_sine_10hz"]["hysteresis_width_pct"] or 0.0
    linear = m[f"sine10hz_lam{BEST_LAM:g}_linear"]["hysteresis_width_pct"] or 0.0
    slow = m[f"sine1hz_lam{BEST_LAM:g}"]["hysteresis_width_pct"] or 0.0
    ok = closed < opened
    return ok, (f"at 10 Hz, lambda = {BEST_LAM:g}: closed-loop reference-to-force loop width "
                f"{closed:.1f} % against {opened:.1f} % in open loop at 1 Hz (Fig. 9; "
                f"{opened10:.1f} % in open loop at 10 Hz): the MPC "
                f"{'narrows' if ok else 'does not narrow'} the loop at the figure's condition. "
                f"On the exact linear plant the same loop is {linear:.1f} % wide, so it is the "
                f"closed loop's phase lag, not hysteresis; at 1 Hz the closed loop is "
                f"{slow:.1f} % wide")


FIGURES: tuple[Figure, ...] = (
    Figure(number="8", title="Open-loop step response, -200 <-> 900 V (square wave)",
           t_max=None, zoom=(0.49, 0.56),
           kind="force", runs=("fig08_openloop_square", "fig08_openloop_square_ideal_amp"),
           claim="\"the system follows the response of a second order system with both "
                 "overshoot and oscillations\"; Table 1's wn and zeta were read from it",
           metrics=("response_overshoot_pct", "response_settling_time_s",
                    "steady_state_error_kN"), check=_check_fig8),
    Figure(number="9", title="Open-loop hysteresis at 1 Hz", kind="loop",
           runs=("fig09_openloop_sine_1hz",),
           claim="\"Hysteresis in piezoelectric actuators is estimated to be approximately "
                 "10-15%\"; \"the large hysteresis effects give rise to poor tracking\"",
           metrics=("hysteresis_width_pct", "rms_error_pct", "max_error_kN"),
           check=_check_hysteresis),
    Figure(number="10", title="Step tracking: force", kind="force", runs=_lam_keys("step"),
           claim="\"the response time decreases as the value of lambda decreases\"; \"for "
                 "lambda = 0.00025, overshoot is present\"; \"a response time of less than "
                 "0.1 s ... lambda = 0.0005 is excellent\"; requirement: settling under 0.2 s, "
                 "offset-free",
           metrics=("rise_time_s", "settling_time_s", "onset_time_s",
                    "settling_time_from_onset_s", "overshoot_pct", "steady_state_error_kN"),
           check=_check_step, t_max=0.25),
    Figure(number="11", title="Step tracking: voltage", kind="voltage", runs=_lam_keys("step"),
           claim="the voltage that produces Fig. 10; lower lambda allows faster, larger "
                 "voltage changes", metrics=("settling_time_s",), t_max=0.25),
    Figure(number="12", title="1 Hz sine tracking: force", kind="force",
           runs=_lam_keys("sine1hz"),
           claim="\"the steady state tracking performance improves as the lambda is "
                 "decreased\"; transients worsen as lambda decreases",
           metrics=("rms_error_pct", "rms_error_kN", "max_error_kN", "transient_rms_error_kN",
                    "transient_overshoot_kN"), check=_check_sine(1.0)),
    Figure(number="13", title="1 Hz sine tracking: voltage", kind="voltage",
           runs=_lam_keys("sine1hz"), claim="the voltage that produces Fig. 12",
           metrics=("rms_error_pct",)),
    Figure(number="14", title="10 Hz sine tracking: force", kind="force",
           runs=(*_lam_keys("sine10hz"), f"sine10hz_lam{BEST_LAM:g}_linear"),
           claim="\"the controller performance deteriorates as the frequency increases\" "
                 "(attributed to the disturbance estimate); satisfactory tracking up to "
                 "5-10 Hz is the requirement",
           metrics=("rms_error_pct", "rms_error_kN", "max_error_kN"), check=_check_sine(10.0),
           t_max=0.4),
    Figure(number="15", title="10 Hz sine tracking: voltage", kind="voltage",
           runs=_lam_keys("sine10hz"), claim="the voltage that produces Fig. 14",
           metrics=("rms_error_pct",), t_max=0.4),
    Figure(number="16", title="Closed loop, reference against force, lambda = 0.0005",
           kind="loop", runs=(f"sine10hz_lam{BEST_LAM:g}", "fig16_openloop_sine_10hz",
                              f"sine10hz_lam{BEST_LAM:g}_linear", f"sine1hz_lam{BEST_LAM:g}"),
           claim="the MPC linearises the closed-loop response: reference against force at "
                 "10 Hz, lambda = 0.0005 (judged there; shown with the open loop at 10 Hz, "
                 "the linear plant and the 1 Hz loop)",
           metrics=("hysteresis_width_pct", "rms_error_pct"), check=_check_closed_loop),
)


@dataclass(frozen=True, kw_only=True)
class Claim:
    """A paper claim, and where the simulation stands on it: on the rig of the runs, and on
    the realistic rig (:data:`twostage.presets.TRUE_PRESETS`, controllers still nominal)."""

    figure: str
    claim: str
    agrees: bool | None  #: None: not checkable from the simulation
    check: str  #: what was compared, with the numbers
    realistic_agrees: bool | None = None  #: the same check on the realistic rig (None: not run)
    realistic_check: str = ""  #: its numbers


#: The slew rates of the Fig. 8 / Fig. 10 scan [V/s].
SLEW_SCAN = (1e4, 2e4, 4e4, 1e5, 2e5, 4e5)


def slew_scan(rig: RigParams, rates: Sequence[float] = SLEW_SCAN,
              true_rig: RigParams | None = None) -> list[dict[str, float | bool]]:
    """For each amplifier slew rate of the simulated rig (``true_rig``, default ``rig``; the
    controllers from the nominal ``rig``): Fig. 8's open-loop overshoot and Fig. 10's step
    overshoot at lambda = 2.5e-4 and 5e-4, and whether each figure's claim holds there
    (Fig. 8: an overshoot above 1 %; Fig. 10: above 2 % at 2.5e-4 and at most 2 % at 5e-4)."""
    truth = rig if true_rig is None else true_rig
    runs = {r.key: r for r in paper_runs(rig)}
    out: list[dict[str, float | bool]] = []
    for rate in rates:
        t = truth.replace_dotted({"amplifier.enabled": True, "amplifier.current_limit":
                                  rate * truth.piezo.effective_capacitance})
        f8 = response_step_metrics(run_one(rig, runs["fig08_openloop_square"], t))[
            "response_overshoot_pct"] or 0.0
        steps = {lam: run_one(rig, runs[f"step_lam{lam:g}"], t).metrics()["overshoot_pct"] or 0.0
                 for lam in LAMBDAS[:2]}
        ok8 = f8 > FIG8_OVERSHOOT_PCT
        ok10 = steps[LAMBDAS[0]] > OVERSHOOT_PRESENT_PCT and \
            steps[LAMBDAS[1]] <= OVERSHOOT_PRESENT_PCT
        out.append({"slew_rate_V_per_s": rate, "fig08_overshoot_pct": f8,
                    "fig10_overshoot_lam0.00025_pct": steps[LAMBDAS[0]],
                    "fig10_overshoot_lam0.0005_pct": steps[LAMBDAS[1]],
                    "fig08_holds": ok8, "fig10_holds": ok10})
    return out


def slew_claim(scan: list[dict[str, float | bool]]) -> Claim:
    """Fig. 8 and Fig. 10 from one amplifier: is there a slew rate at which both hold?"""
    both = [row["slew_rate_V_per_s"] for row in scan if row["fig08_holds"] and row["fig10_holds"]]
    r8 = [row["slew_rate_V_per_s"] for row in scan if row["fig08_holds"]]
    r10 = [row["slew_rate_V_per_s"] for row in scan if row["fig10_holds"]]
    rates = ", ".join(f"{row['slew_rate_V_per_s']:.0e}" for row in scan)
    text = (f"slew rates scanned: {rates} V/s; Fig. 8's overshoot (> {FIG8_OVERSHOOT_PCT:g} %) "
            f"at {', '.join(f'{r:.0e}' for r in r8) or 'none'}; Fig. 10's (overshoot only at "
            f"lambda = {LAMBDAS[0]:g}) at {', '.join(f'{r:.0e}' for r in r10) or 'none'}: "
            + ("both at " + ", ".join(f"{r:.0e}" for r in both) if both else
               "no single slew rate reproduces both figures"))
    return Claim(figure="8+10", claim="Fig. 8 (open-loop overshoot) and Fig. 10 (closed-loop "
                 "step overshoot only at the lowest lambda) come from one rig, so one amplifier "
                 "slew rate should reproduce both", agrees=bool(both), check=text)


@dataclass(frozen=True, kw_only=True)
class PaperRuns:
    """The paper's experiments (Fig. 8-16), simulated and judged.

    Attributes
    ----------
    rig
        the nominal rig the controllers were designed for
    true_rig
        the rig the runs simulated
    runs
        the run definitions, in order
    results
        every run's result, by key
    metrics
        every run's metrics (the standard ones and the figure's own), by key
    claims
        one per figure of :data:`FIGURES`, in order, then the slew-rate scan's claim
        (when it was run); each with its verdict on the realistic rig when that was run
    scan
        the Fig. 8 / Fig. 10 slew-rate scan (:func:`slew_scan`), or empty
    realistic_metrics
        every run's metrics on the realistic rig, or empty
    """

    rig: RigParams
    true_rig: RigParams
    runs: tuple[Run, ...]
    results: dict[str, SimResult]
    metrics: dict[str, dict[str, float | None]]
    claims: tuple[Claim, ...]
    scan: tuple[dict[str, float | bool], ...] = ()
    realistic_metrics: dict[str, dict[str, float | None]] | None = None

    @property
    def labels(self) -> dict[str, str]:
        """Run key -> its label in tables and legends."""
        return {run.key: run.label for run in self.runs}


def run_paper(rig: RigParams, progress: Callable[[int, int, Run], None] | None = None, *,
              true_rig: RigParams | None = None, realistic: RigParams | None = None,
              scan: bool = False) -> PaperRuns:
    """Simulate every run of :func:`paper_runs` and judge every figure's claim.

    Controllers from ``rig``; the runs on ``true_rig`` (default ``rig``); with ``realistic``
    (a true rig), every check again on it, in the claims' second column; with ``scan``, the
    Fig. 8 / Fig. 10 slew-rate scan and its claim.
    """
    truth = rig if true_rig is None else true_rig
    results = run_all(rig, progress, truth)
    metrics = {k: {**r.metrics(), **extra_metrics(k, r)} for k, r in results.items()}
    real_metrics = None
    if realistic is not None:
        real = run_all(rig, None, realistic)
        real_metrics = {k: {**r.metrics(), **extra_metrics(k, r)} for k, r in real.items()}
    claims = []
    for fig in FIGURES:
        ok, text = fig.check(metrics, truth) if fig.check else (None, "")
        r_ok, r_text = (fig.check(real_metrics, realistic)
                        if fig.check and real_metrics is not None and realistic is not None
                        else (None, ""))
        claims.append(Claim(figure=fig.number, claim=fig.claim, agrees=ok, check=text,
                            realistic_agrees=r_ok, realistic_check=r_text))
    rows: tuple[dict[str, float | bool], ...] = ()
    if scan:
        rows = tuple(slew_scan(rig, true_rig=truth))
        claim = slew_claim(list(rows))
        if realistic is not None:
            r_claim = slew_claim(slew_scan(rig, true_rig=realistic))
            claim = Claim(figure=claim.figure, claim=claim.claim, agrees=claim.agrees,
                          check=claim.check, realistic_agrees=r_claim.agrees,
                          realistic_check=r_claim.check)
        claims.append(claim)
    return PaperRuns(rig=rig, true_rig=truth, runs=tuple(paper_runs(rig)), results=results,
                     metrics=metrics, claims=tuple(claims), scan=rows,
                     realistic_metrics=real_metrics)
