"""Running a sweep: one row per scenario, streamed to Parquet, resumable, on any backend.

Each scenario is simulated with the ordinary single-run engine (:func:`twostage.simulate`
or :func:`twostage.simulate_engagement`): the controller designed for the nominal rig,
the plant with the scenario's values (:func:`rigs`). Its metrics become one row: ``id``,
``seed``, every swept parameter, the metrics, ``stable``
(every force finite and within 10x the range of the reference) and ``meets_spec`` (the
``[criteria]``).

Scenarios run in chunks. Each finished chunk is written as its own Parquet file under
``DIR/parts/`` -- to a temporary name, then renamed -- so a sweep killed at any moment
leaves only whole chunks. :func:`run_sweep` reads the finished parts first and schedules
only the missing ids, so a restarted sweep repeats nothing and loses nothing; when every
id is present it writes ``DIR/results.parquet`` (sorted by id) and checks that it holds
exactly the specified set.

Backends: ``"local"`` (a process pool of ``workers``; 1 runs in this process) and
``"dask"`` (``dask.distributed``: a scheduler address, or a local cluster of ``workers``).
Every scenario is deterministic in its seed, so all backends give identical rows.
"""

from __future__ import annotations

import itertools
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ..errors import Range, ScenarioError, TwostageError, check_range
from ..params import RigParams
from .folder import SweepFolder, spec_record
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


def _write_atomic(table: Any, path: Path) -> None:
    """Parquet through the project's one atomic writer (temp file, fsync, rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..io import atomic_write_bytes

    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    atomic_write_bytes(path, sink.getvalue().to_pybytes())


def finished_ids(out: Path) -> set[int]:
    """Ids already in the finished parts of ``out``."""
    import pyarrow.parquet as pq

    done: set[int] = set()
    for part in sorted((out / "parts").glob("part-*.parquet")):
        done.update(int(i) for i in pq.read_table(part, columns=["id"]).column("id").to_pylist())
    return done


class Progress:
    """A one-line progress report on stderr: done / total, rate, ETA."""

    def __init__(self, total: int, done: int, stream: Any = None, label: str = "sweep") -> None:
        self.total, self.done, self.start_done = total, done, done
        self.label = label
        self.t0 = time.perf_counter()
        self.stream = stream if stream is not None else sys.stderr
        self._last = 0.0

    def update(self, n: int) -> None:
        """``n`` more scenarios done."""
        self.done += n
        now = time.perf_counter()
        if now - self._last < 0.5 and self.done < self.total:
            return
        self._last = now
        rate = (self.done - self.start_done) / max(now - self.t0, 1e-9)
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        bar = "#" * int(30 * self.done / self.total)
        self.stream.write(f"\r[{self.label}] [{bar:<30s}] {self.done}/{self.total} "
                          f"{rate:7.1f} runs/s, ETA {eta:6.1f} s")
        if self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def _windowed(chunks: Iterator[list[Scenario]], submit: Callable[[list[Scenario]], Any],
              wait_some: Callable[[set[Any]], tuple[set[Any], set[Any]]], window: int,
              store: Callable[[list[dict[str, Any]]], None]) -> None:
    """Run ``chunks`` through ``submit`` with at most ``window`` in flight, storing each
    result as it finishes (``wait_some``: the finished futures and the rest; a local
    pool's or Dask's), so that a large sweep's chunks are made as they are needed."""
    pending: set[Any] = set()
    for c in chunks:
        pending.add(submit(c))
        if len(pending) >= window:
            finished, pending = wait_some(pending)
            for f in finished:
                store(f.result())
    while pending:
        finished, pending = wait_some(pending)
        for f in finished:
            store(f.result())


def _dask_client(scheduler: str | None, workers: int) -> tuple[Any, Any]:
    """A Dask client: to ``scheduler``, or to a local cluster of ``workers``; a
    :class:`ScenarioError` naming the address when it cannot be reached."""
    from dask.distributed import Client, LocalCluster

    if scheduler is None:
        cluster = LocalCluster(n_workers=max(workers, 1), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        return Client(cluster), cluster
    from distributed.comm.addressing import get_address_host_port

    try:
        get_address_host_port(scheduler)
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"--scheduler {scheduler!r}: not a scheduler address ({exc}); "
                            "expected tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786") from None
    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT), None
    except (OSError, TimeoutError) as exc:
        raise ScenarioError(f"--scheduler {scheduler!r}: no Dask scheduler answered within "
                            f"{SCHEDULER_TIMEOUT:g} s ({type(exc).__name__}: {exc}); check that "
                            "it runs ('dask scheduler'), the host and port, and the firewall") \
            from None
    except Exception as exc:  # something answered, but not in Dask's protocol
        text = str(exc)
        text = text if len(text) <= 120 else text[:117] + "..."
        raise ScenarioError(f"--scheduler {scheduler!r}: what answered there is not a Dask "
                            f"scheduler ({type(exc).__name__}: {text}); check the host and "
                            "port ('dask scheduler' prints its address)") from None


#: How long to wait for a Dask scheduler to answer [s].
SCHEDULER_TIMEOUT = 10.0


def exit_with_parent(parent: int) -> None:
    """In a worker process: exit as soon as the process that started it (``parent``) dies.

    A killed sweep (``kill -9``) must not leave its workers -- and through them the
    resource tracker -- running. On Linux the kernel sends SIGKILL at the parent's death
    (``prctl(PR_SET_PDEATHSIG)``); elsewhere, and for the parent that died before this
    ran, a daemon thread checks the parent every 0.5 s.
    """
    import signal
    import threading

    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # not Linux: the thread below does it
        pass

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(0.5)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, name="twostage-exit-with-parent", daemon=True).start()


class Job(Protocol):
    """Work the engine runs: ``size`` rows with ids 0 .. size - 1, made and run in chunks.

    A sweep (:class:`SweepJob`) and a robustness study
    (:class:`twostage.robust.study.StudyJob`) are both jobs: the same parts, resume and
    SIGKILL guarantees. A job must pickle (it travels to worker processes).
    """

    @property
    def size(self) -> int:
        """How many rows."""

    @property
    def chunk_limit(self) -> int:
        """The most rows per chunk."""

    def record(self) -> dict[str, Any]:
        """What the folder's fingerprint is taken of."""

    def items(self, ids: Iterator[int]) -> Iterator[Any]:
        """The work items of ``ids``, made one at a time, each with an ``id``."""

    def run(self, chunk: Sequence[Any]) -> list[dict[str, Any]]:
        """The rows of a chunk of items (what a worker runs)."""

    def table(self, rows: list[dict[str, Any]]) -> Any:
        """The rows as a pyarrow Table, sorted by id."""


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


def _run_job(job: Job, chunk: Sequence[Any]) -> list[dict[str, Any]]:
    """A worker's call (a module-level function: it pickles)."""
    return job.run(chunk)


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


def run_job(job: Job, out: str | Path, *, backend: str = "local", workers: int = 1,
            scheduler: str | None = None, chunk: int | None = None, progress: bool = True,
            stop_after: int | None = None, final_name: str = "results.parquet",
            label: str = "sweep", then: Callable[[Path], None] | None = None) -> Path:
    """Run (or resume) ``job`` into ``out`` (locked and fingerprinted, :class:`SweepFolder`);
    returns ``out/final_name``, written once every id is present. ``then(final)`` runs
    after that, still holding the folder's lock (a study's summary and report)."""
    check_range("workers", workers, Range(1, None, integer=True))
    out = Path(out)
    with SweepFolder(out, job.record()):
        final = _run_locked(job, out, backend=backend, workers=workers, scheduler=scheduler,
                            chunk=chunk, progress=progress, stop_after=stop_after,
                            final_name=final_name, label=label)
        if then is not None and final.exists():
            then(final)
        return final


def _run_locked(job: Job, out: Path, *, backend: str, workers: int, scheduler: str | None,
                chunk: int | None, progress: bool, stop_after: int | None, final_name: str,
                label: str) -> Path:
    """:func:`run_job` inside its locked, fingerprinted folder."""
    import pyarrow.parquet as pq

    total = job.size
    done = finished_ids(out)
    size = chunk or max(1, min(job.chunk_limit, math.ceil(total / (4 * max(workers, 1)))))
    bar = Progress(total, len(done), label=label) if progress else None

    def store(rows: list[dict[str, Any]]) -> None:
        ids = [r["id"] for r in rows]
        _write_atomic(job.table(rows), out / "parts" / f"part-{min(ids):09d}-{max(ids):09d}"
                                                         ".parquet")
        if bar is not None:
            bar.update(len(rows))

    def chunks() -> Iterator[list[Any]]:
        """The missing items, made chunk by chunk (a large job never sits in memory)."""
        todo = job.items(i for i in range(total) if i not in done)
        made = 0
        while stop_after is None or made < stop_after:
            batch = list(itertools.islice(todo, size))
            if not batch:
                return
            made += 1
            yield batch

    if backend == "dask" or workers > 1:
        one_blas_thread()
    window = 2 * max(workers, 1)  #: chunks in flight at once
    if backend == "local":
        if workers <= 1:
            for c in chunks():
                store(job.run(c))
        else:
            with worker_pool(workers) as pool:
                from concurrent.futures import FIRST_COMPLETED, wait

                _windowed(chunks(), lambda c: pool.submit(_run_job, job, c),
                          lambda fs: wait(fs, return_when=FIRST_COMPLETED), window, store)
    elif backend == "dask":
        client, cluster = _dask_client(scheduler, workers)
        try:
            from dask.distributed import wait as dask_wait

            def dask_some(fs: set[Any]) -> tuple[set[Any], set[Any]]:
                result = dask_wait(list(fs), return_when="FIRST_COMPLETED")
                return set(result.done), set(result.not_done)

            _windowed(chunks(), lambda c: client.submit(_run_job, job, c, pure=False),
                      dask_some, window, store)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    else:
        raise ScenarioError(f"backend = {backend!r}: accepted 'local', 'dask'")
    final = out / final_name
    present = finished_ids(out)
    expected = set(range(total))
    if present == expected:
        import pyarrow as pa

        tables = [pq.read_table(p) for p in sorted((out / "parts").glob("part-*.parquet"))]
        table = pa.concat_tables(tables).sort_by("id")
        ids = table.column("id").to_pylist()
        if len(ids) != len(set(ids)) or set(ids) != expected:
            raise TwostageError(f"{out}: the parts hold {len(ids)} rows for {len(expected)} "
                                "ids: a part was written twice")
        _write_atomic(table, final)
    return final


def one_blas_thread() -> None:
    """One BLAS thread per worker process (read by the processes started after): with
    several, their thread pools fight over the cores (measured here: 2 processes 0.9x
    one, against 1.3x with this)."""
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def worker_pool(workers: int, *, fork: bool = False) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes that exit with this one.

    By default they are spawned: fresh interpreters, each importing what its jobs need
    (about a second of CPU each here, ``benchmarks/run.py``), with one BLAS thread each
    (set in the environment they start from). With ``fork``, on Linux, they are copies of
    this process, started in milliseconds with everything it imported, and with its BLAS
    threads (a design wakes none of them: ``tests/test_linear.py``):
    for a caller whose jobs are its own functions and data (``twostage reproduce``).
    Elsewhere ``fork`` is ignored (macOS's system libraries are not fork-safe; Windows
    cannot fork).
    """
    import multiprocessing

    one_blas_thread()
    # spawn: fresh interpreters that read the thread limits set before at import
    method = "fork" if fork and sys.platform.startswith("linux") else "spawn"
    context = multiprocessing.get_context(method)
    return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=exit_with_parent, initargs=(os.getpid(),))
