"""Running a sweep: one row per scenario, on the job engine (:mod:`twostage.runner`).

Each scenario is simulated with the ordinary single-run engine (:func:`twostage.simulate`
or :func:`twostage.simulate_engagement`): the controller designed for the nominal rig,
the plant with the scenario's values (:func:`rigs`). Its metrics become one row: ``id``,
``seed``, every swept parameter, the metrics, ``stable``
(every force finite and within 10x the range of the reference) and ``meets_spec`` (the
``[criteria]``).

The job engine runs the scenarios in chunks written as Parquet parts under ``DIR/parts/``,
resumable and locked (:func:`twostage.runner.run_job`), locally or on Dask. Every
scenario is deterministic in its seed, so all backends give identical rows.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ScenarioError, TwostageError
from ..params import RigParams
from ..runner.engine import (  # noqa: F401  (the engine's names, as sweep.run had them)
    SCHEDULER_TIMEOUT,
    Job,
    Progress,
    exit_with_parent,
    finished_ids,
    one_blas_thread,
    run_job,
    worker_pool,
    write_parquet,
)
from .folder import spec_record
from .spec import Scenario, SweepSpec, iter_scenarios

METRIC_KEYS = ("rms_error_pct", "rms_error_kN", "max_error_kN", "settling_time_s",
               "overshoot_pct", "rise_time_s", "steady_state_error_kN", "hysteresis_width_pct")
ENGAGE_KEYS = ("contact_time_s", "detection_delay_s", "preload_kN", "preload_error_pct",
               "engagement_time_s", "release_time_s")
#: The row metrics of an ABS stop and of a clutch launch (twostage.vehicle).
ABS_KEYS = ("stopping_distance_m", "ideal_stopping_distance_m", "stop_ratio_to_ideal",
            "braking_distance_m", "slip_rms", "wheel_locked_s", "actuator_cycles")
LAUNCH_KEYS = ("engagement_time_s", "peak_jerk_mps3", "friction_energy_J",
               "min_engine_speed_rad_s")
#: The scenario kinds that run the whole actuator in its application.
APPLICATION_KINDS = ("abs", "clutch-launch")


def keys_of(kind: str) -> tuple[str, ...]:
    """The row metrics of a scenario ``kind``."""
    return {"engage": ENGAGE_KEYS, "abs": ABS_KEYS, "clutch-launch": LAUNCH_KEYS}.get(
        kind, METRIC_KEYS)


def application_row(s: Mapping[str, Any], nominal: RigParams, true: RigParams, seed: int,
                    factory: Any = None) -> dict[str, Any]:
    """The metrics, ``fault`` and ``stable`` of an ``abs`` or ``clutch-launch`` scenario
    table (``road``, ``speed_kmh`` for abs) on the true rig, designed from the nominal one;
    a stalled engine is the fault ``engine_stalled``."""
    from ..vehicle.abs import simulate_abs
    from ..vehicle.launch import simulate_launch

    if s["kind"] == "abs":
        res: Any = simulate_abs(nominal, road=str(s.get("road", "dry")),
                                speed=float(s.get("speed_kmh", 100.0)) / 3.6, plant_rig=true,
                                controller_factory=factory, seed=seed)
        m = res.metrics()
        fault = m["fault"] or ""
    else:
        res = simulate_launch(nominal, plant_rig=true, controller_factory=factory, seed=seed)
        m = res.metrics()
        fault = m["fault"] or ("engine_stalled" if m["engine_stalled"] else "")
    out = {k: m[k] for k in keys_of(s["kind"])}
    out["fault"] = fault
    out["stable"] = not fault
    return out


def rigs(spec: SweepSpec, sc: Scenario) -> tuple[RigParams, RigParams]:
    """(nominal, true) rigs of a scenario.

    The swept values change the simulated rig -- the truth the controller meets. The
    controller (and the supervisor) are designed for the nominal rig, the ``[rig]``
    section over the defaults, except for swept ``controller.*`` keys, which configure
    the controller itself. The seed is the scenario's.
    """
    base = RigParams().replace_dotted(spec.base) if spec.base else RigParams()
    values: dict[str, Any] = {"simulation.seed": sc.seed}
    for key, v in sc.values.items():
        node: Any = base
        for part in key.split("."):
            node = getattr(node, part)
        values[key] = int(round(v)) if isinstance(node, int) and not isinstance(node, bool) \
            else float(v)
    true = base.replace_dotted(values)
    nominal = base.replace_dotted({k: v for k, v in values.items()
                                   if k.startswith("controller.") or k == "simulation.seed"})
    return nominal, true


def run_scenario(spec: SweepSpec, sc: Scenario) -> dict[str, Any]:
    """Simulate one scenario; its row (plain Python values)."""
    from ..control.catalog import make_controller
    from ..sim import simulate, simulate_engagement

    s = spec.scenario
    kind = s.get("kind", "step")
    row: dict[str, Any] = {"id": sc.id, "seed": sc.seed, **sc.values}
    kN = 1e3
    try:  # an invalid combination of swept values is a fault row, never a failed sweep
        nominal, true = rigs(spec, sc)
        name = spec.controller

        def factory(r: RigParams) -> Any:  # the controller from the nominal rig
            return make_controller(name, r)

        if kind in APPLICATION_KINDS:
            row.update(application_row(s, nominal, true, sc.seed, factory))
            return _criteria(spec, row)
        if kind == "engage":
            target = s["target_kN"] * kN if "target_kN" in s else \
                nominal.experiments.engage_target
            eng = simulate_engagement(nominal, target, plant_rig=true, controller_factory=factory,
                                      hold_time=0.1, release=True, seed=sc.seed)
            m = eng.metrics()
            row.update({k: m[k] for k in ENGAGE_KEYS})
            row["fault"] = m["fault"] or ""
            forces = eng.force
            span = eng.target
        else:
            ref = _reference(spec, nominal)
            # The controller and the state estimate from the nominal rig; the plant, the
            # load-cell chain, the noise and the I/O delay of the true one.
            res = simulate(nominal, factory(nominal), ref, duration=s.get("duration", 1.0),
                           true_rig=true, seed=sc.seed, name=name)
            m = res.metrics()
            row.update({k: m[k] for k in METRIC_KEYS})
            row["fault"] = ""
            forces = res.force
            span = _span(res.reference)
        stable = _stable(forces, span)
    except TwostageError as exc:  # a bad combination of parameters: recorded, not fatal
        return _fault_row(spec, row, exc)
    row["stable"] = stable
    return _criteria(spec, row)


def _fault_row(spec: SweepSpec, row: dict[str, Any], exc: TwostageError) -> dict[str, Any]:
    """The row of a scenario that could not run: its values, the error, not stable."""
    row["fault"] = f"error: {exc}"
    row["stable"] = False
    return _criteria(spec, row)


def batchable(spec: SweepSpec) -> bool:
    """Whether the sweep's scenarios can run on the batch engine (force phase, hysteretic
    plant, the 'difference' state estimate, one horizon, nothing
    :func:`~twostage.sweep.batch.not_vectorised` names)."""
    if spec.scenario.get("kind", "step") in ("engage", *APPLICATION_KINDS) or \
            spec.controller != "mpc":  # the batch engine runs the paper's MPC only
        return False
    keys = {a.key for a in spec.axes}
    if keys & {"controller.horizon", "controller.dt", "simulation.substeps"}:
        return False
    from .batch import NOT_VECTORISED_KEYS, not_vectorised

    base = RigParams().replace_dotted(spec.base) if spec.base else RigParams()
    return base.simulation.plant == "hysteretic" and base.sensor.state_estimate == "difference" \
        and not_vectorised(base) is None \
        and not any(k.startswith(("simulation.plant", "sensor.state_estimate",
                                  *NOT_VECTORISED_KEYS)) for k in keys)


def _reference(spec: SweepSpec, nominal: RigParams) -> Any:
    """The sweep scenario's reference [N] (:func:`scenario_reference`)."""
    return scenario_reference(spec.scenario, nominal)


def scenario_reference(s: Mapping[str, Any], nominal: RigParams) -> Any:
    """The reference [N] of a force-phase scenario table (``kind`` step, sine or square, in
    kN; the step starts at ``initial_kN``, by default the nominal preload; a level not
    given is the paper's mapped by the nominal's ``[experiments]``). A sweep's
    ``[scenario]`` and a robustness set's scenarios share it."""
    from ..sim.references import Sine, Square, Step

    kN = 1e3
    ex = nominal.experiments  # a level not given: the paper's, mapped to the rig's class

    def level(key: str, paper: float) -> float:
        return s[key] * kN if key in s else ex.force(paper)

    kind = s.get("kind", "step")
    if kind == "step":
        initial = s["initial_kN"] * kN if "initial_kN" in s else nominal.load.preload
        return Step(initial=initial, final=level("final_kN", 3500.0), t_step=0.05)
    if kind == "sine":
        amplitude = s["amplitude_kN"] * kN if "amplitude_kN" in s else ex.span(1000.0)
        return Sine(mean=level("mean_kN", 3000.0), amplitude=amplitude,
                    freq=s.get("freq", 1.0))
    return Square(low=level("low_kN", 2000.0), high=level("high_kN", 4000.0),
                  freq=s.get("freq", 1.0))


def run_chunk_batch(spec: SweepSpec, chunk: Sequence[Scenario]) -> list[dict[str, Any]]:
    """Rows of a chunk, all simulated together by :func:`twostage.sweep.batch.simulate_batch`;
    the same rows as :func:`run_scenario` gives (to rounding)."""
    from .batch import simulate_batch

    rows = []
    valid, pairs = [], []
    for sc in chunk:
        try:
            pairs.append(rigs(spec, sc))
            valid.append(sc)
        except TwostageError as exc:  # an invalid combination: a fault row
            rows.append(_fault_row(spec, {"id": sc.id, "seed": sc.seed, **sc.values}, exc))
    if not valid:
        return rows
    noms = [nominal for nominal, _ in pairs]
    trues = [true for _, true in pairs]
    refs = [_reference(spec, nominal) for nominal in noms]
    duration = spec.scenario.get("duration", 1.0)
    res = simulate_batch(trues, noms, refs, duration=duration, seeds=[sc.seed for sc in valid])
    for sc, (m, stable) in zip(valid, batch_metrics(res, refs)):
        row: dict[str, Any] = {"id": sc.id, "seed": sc.seed, **sc.values,
                               **{k: m[k] for k in METRIC_KEYS}, "fault": "",
                               "stable": stable}
        rows.append(_criteria(spec, row))
    return rows


def batch_metrics(res: Any, refs: Sequence[Any]) -> list[tuple[dict[str, Any], bool]]:
    """(metrics, stable) of each scenario of a :class:`~twostage.sweep.batch.BatchResult`,
    computed as :meth:`twostage.SimResult.metrics` computes them for a single run."""
    from ..sim.result import SimResult

    zeros = np.zeros(len(res.t))
    out = []
    for i, ref in enumerate(refs):
        one = SimResult(t=res.t, reference=res.reference[i], force=res.force[i],
                        force_measured=zeros, voltage=res.voltage[i], voltage_applied=zeros,
                        disturbance=np.zeros((len(res.t), 2)), ref=ref, controller="MPC")
        out.append((one.metrics(), _stable(res.force[i], _span(one.reference))))
    return out


def _span(reference: Any) -> float:
    """The reference's range (its size for a constant one) [N]."""
    return float(np.ptp(reference)) or float(np.max(np.abs(reference)))


def _stable(forces: Any, span: float) -> bool:
    """Every force finite and within 10x the reference's range (plus 100 kN)."""
    return bool(np.all(np.isfinite(forces)) and np.max(np.abs(forces)) < 10 * max(span, 1.0)
                + 1e5)


def _criteria(spec: SweepSpec, row: dict[str, Any]) -> dict[str, Any]:
    meets = row["stable"] and not row.get("fault")
    for key, limit in spec.criteria.items():
        value = row.get(key)
        meets = meets and value is not None and not (isinstance(value, float)
                                                     and math.isnan(value)) \
            and abs(value) <= limit
    row["meets_spec"] = bool(meets)
    return row


def run_chunk(spec: SweepSpec, chunk: Sequence[Scenario],
              engine: str = "single") -> list[dict[str, Any]]:
    """Rows of a chunk of scenarios (what a worker runs), one by one or batched."""
    if engine == "batch":
        return run_chunk_batch(spec, chunk)
    return [run_scenario(spec, sc) for sc in chunk]


def _columns(spec: SweepSpec) -> list[str]:
    keys = keys_of(spec.scenario.get("kind", "step"))
    return ["id", "seed", *[a.key for a in spec.axes], *keys, "fault", "stable", "meets_spec"]


def _table(spec: SweepSpec, rows: list[dict[str, Any]]) -> Any:
    import pyarrow as pa

    cols = _columns(spec)
    data: dict[str, list[Any]] = {c: [] for c in cols}
    for row in sorted(rows, key=lambda r: r["id"]):
        for c in cols:
            v = row.get(c)
            if c not in ("id", "seed", "fault", "stable", "meets_spec") and v is None:
                v = float("nan")
            data[c].append(v)
    types = {c: (pa.int64() if c in ("id", "seed") else pa.string() if c == "fault"
                 else pa.bool_() if c in ("stable", "meets_spec") else pa.float64())
             for c in cols}
    return pa.table({c: pa.array(data[c], type=types[c]) for c in cols})


@dataclass(frozen=True)
class SweepJob:
    """A sweep as a :class:`Job`."""

    spec: SweepSpec
    engine: str

    @property
    def size(self) -> int:
        """The sweep's scenarios."""
        return self.spec.size

    @property
    def chunk_limit(self) -> int:
        """Batches want many scenarios per chunk."""
        return 1000 if self.engine == "batch" else 50

    def record(self) -> dict[str, Any]:
        """The specification, the engine and the version."""
        return spec_record(self.spec, self.engine)

    def items(self, ids: Iterator[int]) -> Iterator[Scenario]:
        """The scenarios of ``ids``."""
        return iter_scenarios(self.spec, ids)

    def run(self, chunk: Sequence[Any]) -> list[dict[str, Any]]:
        """The chunk's rows."""
        return run_chunk(self.spec, chunk, self.engine)

    def table(self, rows: list[dict[str, Any]]) -> Any:
        """The rows as a Table."""
        return _table(self.spec, rows)


def run_sweep(spec: SweepSpec, out: str | Path, *, backend: str = "local", workers: int = 1,
              scheduler: str | None = None, chunk: int | None = None,
              progress: bool = True, stop_after: int | None = None,
              engine: str | None = None) -> Path:
    """Run (or resume) the sweep into ``out``; returns ``out/results.parquet``.

    ``engine``: ``"batch"`` (scenarios of a chunk advanced together), ``"single"`` (one
    :func:`twostage.simulate` each) or ``"auto"`` (batch when :func:`batchable`); default
    the specification's.
    ``stop_after`` (for tests) stops after that many chunks, like an interruption.

    Parameters
    ----------
    spec : SweepSpec
        The specification (:func:`twostage.sweep.load_spec`).
    out : str or Path
        The folder of the results (resumed if it holds finished parts).
    backend : str
        ``"local"`` or ``"dask"``.
    workers : int
        Processes (local) or Dask workers.
    scheduler : str, optional
        A Dask scheduler's address.
    chunk : int, optional
        Scenarios per part (default: 1000 batched, 50 single).
    progress : bool
        A progress line on stderr.
    stop_after : int, optional
        Stop after that many chunks.
    engine : str, optional
        ``"batch"``, ``"single"`` or ``"auto"``.
    """
    engine = engine or spec.engine
    if engine not in ("auto", "batch", "single"):
        raise ScenarioError(f"engine = {engine!r}: accepted 'auto', 'batch', 'single'")
    if engine == "auto":
        engine = "batch" if batchable(spec) else "single"
    if engine == "batch" and not batchable(spec):
        raise ScenarioError("engine = 'batch': this sweep (engagement, a swept horizon, plant "
                            "or estimator, Preisach, rate-dependent hysteresis or the "
                            "contact force law) needs engine = 'single'")
    return run_job(SweepJob(spec, engine), out, backend=backend, workers=workers,
                   scheduler=scheduler, chunk=chunk, progress=progress, stop_after=stop_after)

