"""Every controller on the same rig, scenarios and seeds: the comparison of ``twostage compare``.

Controllers (:data:`COMPARED`, names of :mod:`twostage.control.catalog`; the paper's
MPC at the paper's lambda is the reference row): open loop, the tuned PID, the
paper's MPC, the constrained MPC (QP, voltage and slew bounds) with the paper's
estimate, with a Kalman filter, with the disturbance extrapolated, with inverse
Prandtl-Ishlinskii feedforward (identified from open-loop data of the rig), MPSMC,
and the paper's and the constrained MPC without reference preview.

Scenarios (:data:`SCENARIOS`): the 1.25 -> 3.5 kN step, sines 2-4 kN at 1, 10,
25 and 50 Hz, and a 2 <-> 4 kN square wave at 5 Hz, each with the load cell's
noise (5 N) and without it, always with the amplifier's slew limit, all with
the same seed. These are the held-out scenarios: every tuned default was chosen on the
training set (:mod:`twostage.experiments.training`), which shares none of them, and
:func:`training_vs_held_out` puts each controller's scores on both side by side.
Metrics: the standard ones (:mod:`twostage.sim.metrics`), the
peak |dU/dt| of the command, constraint violations (commands outside the rails
or moving faster than the slew limit, per sample) and the controller's time
per step (median and 99th percentile, timed in the loop).

:func:`run_comparison_runs` also runs the tuner on :data:`TUNE_SPEC` and judges the
comparison against :data:`RATIO_TARGET`; it returns a :class:`ComparisonRuns` that
:mod:`twostage.report` renders without computing anything.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.catalog import CATALOG, entry, make_controller
from ..control.compensation import PIModel
from ..errors import ParameterError
from ..params import RigParams
from ..progress import Counted
from ..rows import bench_model, run
from ..sim import SimResult
from ..sim import scenario as scn
from ..sim.references import Reference
from .paper import BEST_LAM
from .tuning import TuneResult, step_response, tune_lambda

#: The compared controllers (catalog names), in the table's order.
COMPARED = ("open-loop", "pid", "mpc", "mpc-no-preview", "constrained-mpc",
            "constrained-mpc-kalman", "constrained-mpc-extrapolated", "mpc-inverse-pi",
            "constrained-mpc-no-preview", "mpsmc")
#: lambda of the rows that run the paper's own MPC: the paper's choice.
PAPER_ROWS_LAM = {"mpc": BEST_LAM, "mpc-no-preview": BEST_LAM}
REFERENCE = entry("mpc").label  #: the reference row: the paper's MPC
#: The headline cell: the scenario and noise condition the verdict is taken at.
HEADLINE = ("sine10", "noise")
#: The target of the comparison: the best controller's headline RMS error at least this
#: many times lower than the paper's MPC's (the controllers issue).
RATIO_TARGET = 3.0
#: The tuner example of the report: the paper's requirement, tightened.
TUNE_SPEC = {"settling_time": 0.03, "overshoot_pct": 2.0}
#: The controllers drawn in the report's 10 Hz time-series figure.
SHOWN = ("mpc", "pid", "constrained-mpc-extrapolated", "mpsmc", "mpc-inverse-pi")
#: Columns of the comparison table: (metric key, heading, digits).
COLUMNS = (("rms_error_pct", "RMS error [%]", 3), ("max_error_kN", "max error [kN]", 3),
           ("settling_time_s", "settling [s]", 3), ("overshoot_pct", "overshoot [%]", 3),
           ("hysteresis_width_pct", "loop width [%]", 3),
           ("peak_du_dt_V_per_s", "peak dU/dt [V/s]", 3),
           ("constraint_violations", "violations", 3),
           ("step_time_median_us", "step median [us]", 3),
           ("step_time_p99_us", "step p99 [us]", 3))


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A reference and how long to run it."""

    key: str
    label: str
    reference: Reference
    duration: float


def scenarios_for(rig: RigParams) -> tuple[Scenario, ...]:
    """The comparison's scenarios at ``rig``'s force levels: the scenario model's
    force-phase built-ins (:data:`twostage.sim.scenario.BUILTIN`), the paper's (clutch)
    levels mapped by ``rig.experiments`` (:meth:`~twostage.params.ExperimentParams.force`)."""
    return tuple(Scenario(key=key, label=scn.label(key, table),
                          reference=scn.reference(table, rig), duration=scn.duration(table))
                 for key, table in scn.builtin(rig).items()
                 if scn.kind_of(table) in scn.FORCE_KINDS)


#: The scenarios at the paper's (clutch) levels.
SCENARIOS: tuple[Scenario, ...] = scenarios_for(RigParams())
SCENARIO_KEYS = tuple(sc.key for sc in SCENARIOS)
NOISE = (("noise", None), ("no noise", 0.0))  #: (label, load-cell noise override [N])


def pi_model_from_bench(rig: RigParams, bench: RigParams | None = None) -> PIModel:
    """The inverse-PI model as a user would get it: an open-loop run on the ``bench`` (the
    true rig), the preload fitted from the data with the operator, and the weights scaled by
    the nominal force per volt (the controller's own model), never the bench's
    (:func:`twostage.rows.bench_model`)."""
    model: PIModel = bench_model("mpc-inverse-pi", rig, bench or rig)
    return model


def paper_lam(name: str, rig: RigParams) -> float | None:
    """lambda of a row that runs the paper's own MPC (:data:`PAPER_ROWS_LAM`, for the paper's
    forces, times ``experiments.force_scale`` squared); None for the others (their
    entry's default)."""
    lam = PAPER_ROWS_LAM.get(name)
    return None if lam is None else lam * rig.experiments.force_scale**2


def controllers(rig: RigParams, names: Sequence[str] = COMPARED,
                bench: RigParams | None = None, model: PIModel | None = None
                ) -> dict[str, Callable[[RigParams], Any]]:
    """Row label -> factory(nominal rig) of the compared controllers; the inverse-PI model
    (``model``, when the caller identified it) is identified once, from an open-loop run on
    ``bench`` (the true rig, default ``rig``)."""
    if model is None and any(entry(n).bench_model for n in names):
        model = pi_model_from_bench(rig, bench or rig)

    def factory(name: str) -> Callable[[RigParams], Any]:
        def make(r: RigParams) -> Any:
            return make_controller(name, r, lam=paper_lam(name, r), pi_model=model)
        return make

    return {entry(name).label: factory(name) for name in names}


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


def run_comparison(rig: RigParams, progress: Callable[[str], None] | None = None, *,
                   names: Sequence[str] = COMPARED, scenarios: Sequence[str] = SCENARIO_KEYS,
                   true_rig: RigParams | None = None, model: PIModel | None = None
                   ) -> tuple[list[dict[str, Any]], dict[str, SimResult]]:
    """Every controller x scenario x noise condition: (table rows, kept results).

    Each cell is the one row runner's (:func:`twostage.rows.run`): every controller
    designed from the nominal ``rig`` as it is (its noise too: a Kalman filter designed for
    the noise it will meet), the runs on ``true_rig`` (default ``rig``), in the "no noise"
    condition with the true load cell's noise zeroed, all at the nominal seed. The
    inverse-PI model (``model``, when the caller identified it) is identified once, on the
    true rig with its noise. Kept results:
    every controller's run in the :data:`HEADLINE` cell (the 10 Hz sine with the load
    cell's noise), for the plots.
    """
    rows: list[dict[str, Any]] = []
    kept: dict[str, SimResult] = {}
    tables = scn.builtin(rig)
    chosen = [sc for sc in scenarios_for(rig) if sc.key in scenarios]
    truth = rig if true_rig is None else true_rig
    if model is None and any(entry(n).bench_model for n in names):
        model = pi_model_from_bench(rig, truth)
    seed = rig.simulation.seed
    counted = Counted(progress, len(names)) if progress is not None else None
    for name in names:
        label = entry(name).label
        if counted is not None:
            counted.step(label)
        for noise_label, noise in NOISE:
            t = truth if noise is None else truth.replace_dotted({"sensor.noise_std": noise})
            for sc in chosen:
                out = run(tables[sc.key], name, rig, t, seed, lam=paper_lam(name, rig),
                          model=model, name=label, time_steps=True)
                res = out.result
                m = res.metrics()
                times = res.info["step_times_s"]
                rows.append({
                    "controller": label, "scenario": sc.key, "scenario_label": sc.label,
                    "noise": noise_label, **m, **command_metrics(res, rig),
                    "step_time_median_us": float(np.median(times) * 1e6),
                    "step_time_p99_us": float(np.percentile(times, 99) * 1e6),
                })
                if (sc.key, noise_label) == HEADLINE:
                    kept[label] = res
    return rows, kept


def best_at(rows: list[dict[str, Any]], scenario: str = HEADLINE[0],
            noise: str = HEADLINE[1]) -> tuple[str, float, float]:
    """(best controller, its RMS error %, the reference row's) for one scenario."""
    sel = [r for r in rows if r["scenario"] == scenario and r["noise"] == noise]
    ref = next(r["rms_error_pct"] for r in sel if r["controller"] == REFERENCE)
    best = min(sel, key=lambda r: r["rms_error_pct"])
    return best["controller"], best["rms_error_pct"], ref


@dataclass(frozen=True, kw_only=True)
class Verdict:
    """The comparison against :data:`RATIO_TARGET` at :data:`HEADLINE`."""

    best: str  #: the best controller's label
    best_rms_pct: float  #: its RMS error [%]
    reference_rms_pct: float  #: the paper's MPC's [%]
    ratio: float  #: reference / best
    violations: int  #: constraint violations of the constrained MPCs over every run
    agrees: bool  #: ratio >= RATIO_TARGET and no violation
    constrained_runs: int = 0  #: the runs of constrained MPCs (0: none ran, no check)


@dataclass(frozen=True, kw_only=True)
class TuneCheck:
    """The tuner on :data:`TUNE_SPEC`, and its answer simulated again."""

    spec: dict[str, float]
    result: TuneResult
    settling_time_s: float | None
    overshoot_pct: float | None
    meets: bool


@dataclass(frozen=True, kw_only=True)
class ComparisonRuns:
    """The comparison's results, with everything the report states about them.

    Attributes
    ----------
    rig
        the nominal rig every controller was designed for
    true_rig
        the rig simulated (the nominal one unless a true rig was given)
    rows
        one dict per controller x scenario x noise condition
    kept
        each controller's run in the :data:`HEADLINE` cell, by label
    labels
        the controllers' labels, in the table's order
    shown
        the labels of :data:`SHOWN` that were run, for the time-series figure
    scenarios
        the scenarios run
    reference_lam
        lambda of the paper's MPC's rows
    verdict
        the headline comparison, or None when the reference or the headline
        scenario was not run
    tune
        the tuner example, or None when not run
    training
        per controller label, its scores on the training set (what the tuned
        defaults were chosen on, :mod:`twostage.experiments.training`) and on the held-out
        scenarios of this comparison, side by side (:func:`training_vs_held_out`)
    """

    rig: RigParams
    true_rig: RigParams
    rows: list[dict[str, Any]]
    kept: dict[str, SimResult]
    labels: tuple[str, ...]
    shown: tuple[str, ...]
    scenarios: tuple[Scenario, ...]
    reference_lam: float
    verdict: Verdict | None
    tune: TuneCheck | None
    training: dict[str, dict[str, Any]] | None = None

    def summary(self) -> dict[str, Any]:
        """The JSON block of the comparison (``compare.json``, ``metrics.json``)."""
        out: dict[str, Any] = {"rows": self.rows}
        if self.verdict is not None:
            v = self.verdict
            out.update({"best_10hz": {"controller": v.best, "rms_error_pct": v.best_rms_pct,
                                      "reference_rms_error_pct": v.reference_rms_pct,
                                      "ratio": v.ratio},
                        "constrained_violations": v.violations, "agrees": v.agrees})
        if self.training is not None:
            out["training_vs_held_out"] = self.training
        if self.tune is not None:
            t = self.tune
            out["tune"] = {"spec": t.spec, "feasible": t.result.feasible, "lam": t.result.lam,
                           "horizon": t.result.horizon,
                           "training_settling_time_s": t.result.settling_time_s,
                           "training_overshoot_pct": t.result.overshoot_pct,
                           "settling_time_s": t.settling_time_s,
                           "overshoot_pct": t.overshoot_pct, "meets": t.meets,
                           "summary": t.result.summary()}
        return out


#: The held-out counterparts of the training scores: the step, and the sines averaged.
HELD_OUT_SINES = ("sine1", "sine10")


def training_vs_held_out(rig: RigParams, names: Sequence[str], rows: list[dict[str, Any]],
                         bench: RigParams | None = None,
                         makers: dict[str, Callable[[RigParams], Any]] | None = None
                         ) -> dict[str, dict[str, Any]]:
    """Per controller label: ``training`` (:func:`~twostage.experiments.training.run_training`:
    worst training-step settling and overshoot over the training rigs, mean training-sine
    RMS) and ``held_out`` (this comparison's step, with noise, and its 1 Hz and 10 Hz sines'
    mean RMS), for the scenarios that were run; ``makers`` as :func:`run_comparison`'s."""
    from .training import run_training

    out: dict[str, dict[str, Any]] = {}
    for label, make in (makers or controllers(rig, names, bench)).items():
        t = run_training(rig, make)
        sel = {r["scenario"]: r for r in rows if r["controller"] == label
               and r["noise"] == "noise"}
        held: dict[str, Any] = {}
        if "step" in sel:
            held.update(settling_time_s=sel["step"]["settling_time_s"],
                        overshoot_pct=sel["step"]["overshoot_pct"] or 0.0)
        sines = [sel[k]["rms_error_pct"] for k in HELD_OUT_SINES if k in sel]
        if sines:
            held["rms_error_pct"] = float(np.mean(sines))
        out[label] = {"training": t, "held_out": held}
    return out


def run_comparison_runs(rig: RigParams, progress: Callable[[str], None] | None = None, *,
                        names: Sequence[str] = COMPARED,
                        scenarios: Sequence[str] = SCENARIO_KEYS,
                        tune: bool = True, true_rig: RigParams | None = None,
                        training: bool = True) -> ComparisonRuns:
    """The comparison of ``names`` on ``scenarios``, its verdict, and (``tune``) the tuner;
    controllers from the nominal ``rig``, runs on ``true_rig`` (default ``rig``)."""
    for name in names:
        entry(name)  # a clear error for an unknown name
    for key in scenarios:
        if key not in SCENARIO_KEYS:
            raise ParameterError(f"scenario = {key!r}: accepted " + ", ".join(SCENARIO_KEYS))
    # the factories once (the inverse-PI model is identified once, on the bench)
    bench = rig if true_rig is None else true_rig
    model = pi_model_from_bench(rig, bench) if any(entry(n).bench_model for n in names) \
        else None
    makers = controllers(rig, names, bench, model)
    rows, kept = run_comparison(rig, progress, names=names, scenarios=scenarios,
                                true_rig=true_rig, model=model)
    labels = tuple(entry(name).label for name in names)
    verdict = None
    if REFERENCE in labels and HEADLINE[0] in scenarios:
        best, best_rms, ref_rms = best_at(rows)
        ratio = ref_rms / best_rms if best_rms > 0 else float("inf")
        constrained = {entry(n).label for n in names if entry(n).constrained}
        violations = sum(r["constraint_violations"] for r in rows
                         if r["controller"] in constrained)
        verdict = Verdict(best=best, best_rms_pct=best_rms, reference_rms_pct=ref_rms,
                          ratio=ratio, violations=violations,
                          constrained_runs=sum(r["controller"] in constrained for r in rows),
                          agrees=ratio >= RATIO_TARGET and violations == 0)
    check = None
    if tune:
        if progress is not None:
            progress(f"tuner: settling <= {1e3 * TUNE_SPEC['settling_time']:g} ms, overshoot "
                     f"<= {TUNE_SPEC['overshoot_pct']:g} %")
        result = tune_lambda(rig, settling_time=TUNE_SPEC["settling_time"],
                             overshoot_pct=TUNE_SPEC["overshoot_pct"])
        # tuned on the training set; judged on the held-out step
        t_ts, t_os = step_response(rig, result.kind, result.lam, result.horizon)
        meets = result.feasible and t_ts is not None and \
            t_ts <= TUNE_SPEC["settling_time"] and (t_os or 0.0) <= TUNE_SPEC["overshoot_pct"]
        check = TuneCheck(spec=dict(TUNE_SPEC), result=result, settling_time_s=t_ts,
                          overshoot_pct=t_os, meets=meets)
    trained = None
    if training:
        if progress is not None:
            progress("training set (what the tuned defaults were chosen on)")
        trained = training_vs_held_out(rig, names, rows, true_rig, makers)
    # the report's figure draws SHOWN and every controller of the user's
    shown = tuple(entry(n).label for n in (*SHOWN, *(n for n in names if n not in CATALOG))
                  if n in names)
    return ComparisonRuns(rig=rig, true_rig=rig if true_rig is None else true_rig, rows=rows,
                          kept=kept, labels=labels, shown=shown,
                          scenarios=tuple(sc for sc in scenarios_for(rig)
                                          if sc.key in scenarios),
                          reference_lam=BEST_LAM, verdict=verdict, tune=check,
                          training=trained)
